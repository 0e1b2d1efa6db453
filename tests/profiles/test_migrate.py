"""profiles.migrate: the stored references brought to today's format once, without tracing (issue 29
item 6). A file in the old form (a per-bin plane_nee tally recorded without its method, float64
windows, full array digests) is readable only through the migration; after it, it loads, holds
every tally bit for bit, and a second migration changes nothing. Other old forms are refused by
name."""

import json

import numpy as np
import pytest

import profiles
import profiles.catalogue as scenes_mod
from montecarlo import variance
from montecarlo.result import read_run_files
from bssrdf_ref.storage import array_digest
from profiles import migrate
from profiles.store import reference_path

CATALOGUE = """
[defaults]
seed = 5
batches = 32
x_max = 3.0
bin_width = 0.5

[scene.tiny-w]
regime = "oblique"
theta_i = 30.0
medium = { sigma_s = 1.0, sigma_a = 0.3, g = 0.0, eta = 1.0 }
target = { error = 0.2, fraction = 0.9, x_min = 0.5 }
total_error = 0.05
nee_method = "per-bin"
variance = "adjoint"
"""


@pytest.fixture()
def data(tmp_path, monkeypatch):
    cat = tmp_path / "scenes.toml"
    cat.write_text(CATALOGUE)
    monkeypatch.setattr(scenes_mod, "CATALOGUE", cat)
    monkeypatch.setattr(migrate, "DATA_DIR", tmp_path / "data")
    scenes_mod._load.cache_clear()
    profiles.regenerate(data_dir=tmp_path / "data", progress=False, log=lambda s: None)
    yield tmp_path / "data"
    scenes_mod._load.cache_clear()


def _write_old_form(path, edit=None) -> dict:
    """Rewrite a stored run as the store held it before the migration: the per-bin method left
    out of the manifest, the windows as float64 arrays, every array's whole SHA-256; ``edit``
    changes the manifest further. Returns the arrays."""
    man, arrays = read_run_files(path)
    res = profiles.load(path.stem, path.parent).result
    arrays = {k: v for k, v in arrays.items() if not k.startswith("windows/")}
    used = res.windows()
    arrays.update(variance.window_arrays(used))
    man["stats"]["windows"] = variance.window_stats(used)
    del man["tallies"]["plane_nee"]["method"]
    man["arrays"] = {k: {"shape": list(v.shape), "dtype": v.dtype.str, "sha256": array_digest(v)}
                     for k, v in sorted(arrays.items())}
    if edit:
        edit(man)
    text = json.dumps(man, indent=1, sort_keys=True)
    np.savez_compressed(path, **arrays, __manifest__=np.frombuffer(text.encode(), dtype=np.uint8))
    path.with_suffix(".json").write_text(text)
    return arrays


def test_an_old_file_is_migrated_once_and_keeps_its_tallies(data):
    path = reference_path("tiny-w", data)
    old = _write_old_form(path)
    with pytest.raises(ValueError):  # no reader of the old form is left
        profiles.load("tiny-w", data)
    changes = migrate.migrate_file("tiny-w", data)
    assert any("per-bin" in c for c in changes) and any("configuration" in c for c in changes)
    ref = profiles.load("tiny-w", data)
    assert ref.result.tallies.plane_nee.method == "per-bin"
    kept = [k for k in old if not k.startswith("windows/")]
    assert all(np.array_equal(ref.result.arrays[k], old[k]) for k in kept)
    assert not any(k.startswith("windows/") for k in ref.result.arrays)
    assert len(ref.result.windows()) == 1
    assert migrate.migrate_file("tiny-w", data) == []


@pytest.mark.parametrize("edit, named", [
    (lambda m: m["options"].update(splitting=m["options"].pop("variance")), "options.splitting"),
    (lambda m: m["options"]["target"].pop("total_error"), "before totals"),
])
def test_other_old_forms_are_refused_by_name(data, edit, named):
    _write_old_form(reference_path("tiny-w", data), edit)
    with pytest.raises(ValueError, match=named):
        migrate.migrate_file("tiny-w", data)
    assert migrate.main([]) == 2
