"""The stored angular runs of the stability grid (profiles.emergence_runs): they cover the grid, are
up to date with their definitions, lie on the map references' bins, fit the store's budget; a
stale definition, a broken checksum and a NaN are refused; the store resumes.

The statistical checks of what they hold are in tests/profiles/test_emergence_statistics.py.
"""

import json
import shutil

import numpy as np
import pytest

import profiles
from bssrdf_ref.storage import array_manifest
from profiles import emergence_runs as er
from reports.stability_maps import map_scenes

#: the store's budget (issue 31, part 3)
MAX_BYTES = 2_000_000


@pytest.fixture(scope="module")
def runs():
    return er.stored_cells()


def test_the_cells_are_the_stability_maps_cells():
    assert sorted(er.cells()) == sorted(map_scenes())


def test_every_cell_is_stored_and_up_to_date(runs):
    bad = {n: r for n, r in runs.items() if isinstance(r, str)}
    assert not bad, f"{len(bad)} cells missing or stale (python -m profiles.emergence_runs): {bad}"
    assert set(runs) == set(er.cells())


def test_a_run_is_its_definition_and_its_own_seed(runs):
    seeds = {r.definition["seed"] for r in runs.values()}
    assert len(seeds) == len(runs)
    for n, r in runs.items():
        assert r.definition == er.definition(n)
        assert r.record["photons"] == r.definition["photons"]
        sc = profiles.scene(n)
        assert r.definition["medium"] == sc.medium.as_dict() and r.definition["theta_i"] == sc.theta_i


@pytest.mark.parametrize("name", ["map-ap0p1-t0-eta1", "map-ap0p9-t45-eta1p3", "map-ap0p99-t85-eta1p3"])
def test_the_bins_are_the_map_references_bins(runs, name):
    """Like with like: a model's bin averages on the map reference are its exitance on the run's bins."""
    ref = profiles.load(name)
    a = runs[name].angles("all")
    assert np.array_equal(a.position_edges, ref.x_edges)
    assert a.width == ref.strip_width


def test_the_store_fits_its_budget():
    files = sorted(er.EMERGENCE_DIR.iterdir())
    assert len(files) == len(er.cells()) and all(p.suffix == ".npz" for p in files)
    assert sum(p.stat().st_size for p in files) <= MAX_BYTES


def test_the_grid_costs_at_most_25_minutes_on_2_cores(runs):
    cpu = sum(r.record["cpu_s"] for r in runs.values())
    assert cpu <= 25 * 60 * 2, f"{cpu:.0f} CPU s"


def _rewrite(path, arrays, man):
    """Write a run file with ``arrays`` and manifest ``man`` (the checksums made again)."""
    man = dict(man, arrays=array_manifest(arrays))
    np.savez_compressed(path, **arrays,
                        __manifest__=np.frombuffer(json.dumps(man, sort_keys=True).encode(), dtype=np.uint8))


def _read(path):
    with np.load(path) as z:
        arrays = {k: z[k] for k in z.files}
    return arrays, json.loads(arrays.pop("__manifest__").tobytes().decode())


NAME = "map-ap0p9-t45-eta1p3"


def test_a_nan_in_a_stored_array_is_refused(tmp_path):
    shutil.copy(er.run_path(NAME), tmp_path)
    arrays, man = _read(er.run_path(NAME, tmp_path))
    arrays["all/value"][3, 2, 1] = np.nan
    _rewrite(er.run_path(NAME, tmp_path), arrays, man)  # checksums made again: only the finiteness check sees it
    with pytest.raises(ValueError, match="non-finite"):
        er.load(NAME, tmp_path)


def test_a_changed_array_is_refused_by_its_checksum(tmp_path):
    arrays, man = _read(er.run_path(NAME))
    arrays["single/stderr"] = arrays["single/stderr"] * np.float32(1.01)
    payload = dict(arrays, __manifest__=np.frombuffer(json.dumps(man, sort_keys=True).encode(), dtype=np.uint8))
    np.savez_compressed(er.run_path(NAME, tmp_path), **payload)
    with pytest.raises(ValueError, match="checksums"):
        er.load(NAME, tmp_path)


def test_a_run_of_another_definition_is_refused(monkeypatch):
    monkeypatch.setitem(er.PHOTONS, "0p9", er.PHOTONS["0p9"] + 1_000_000)
    with pytest.raises(ValueError, match="photons differ"):
        er.load(NAME)


def test_bad_input_is_one_clear_error(tmp_path, capsys):
    with pytest.raises(ValueError, match="map scene"):
        er.definition("paper-sa0p1-t0-eta1")
    with pytest.raises(ValueError, match="no stored emergence run"):
        er.load(NAME, tmp_path)
    assert er.main(["--only", "map-nope", "--dir", str(tmp_path)]) == 2
    assert er.main(["--scale", "0.5"]) == 2  # a scaled run never goes into the store
    assert "error:" in capsys.readouterr().err


def test_the_store_checks_up_to_date():
    assert er.main(["--check"]) == 0


def test_the_store_resumes_and_keeps_what_is_up_to_date(tmp_path):
    lines = []
    done = er.regenerate([NAME], tmp_path, threads=1, scale=1e-4, log=lines.append)
    assert done == [NAME] and er.load(NAME, tmp_path, 1e-4).record["photons"] == er.definition(NAME, 1e-4)["photons"]
    assert er.regenerate([NAME], tmp_path, threads=1, scale=1e-4, log=lines.append) == []
    assert "up to date, kept" in lines[-1]
