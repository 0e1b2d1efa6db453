"""Weight windows kept compactly in a run file (montecarlo.variance.compact_windows, issue 29 item 7):
a window the run's technique computes again is kept as its configuration and a fingerprint, a
learnt one as float32 bounds; the tallies are untouched, the windows read back, and a window
that no longer matches is refused instead of read as another."""

import json

import numpy as np
import pytest

from bssrdf_ref import Medium
from bssrdf_ref.geometry import Slab
from montecarlo import PlaneNEE, Result, TallySpec, simulate, variance
from montecarlo.variance import AdjointWindows, PilotWindows, StoredWindows

M = Medium(1.0, 0.1)
SPEC = TallySpec(plane_nee=PlaneNEE((-4.25, 4.25, 17)))


@pytest.fixture(scope="module")
def pilot_run():
    return simulate(M, 30.0, 32_000, 7, tallies=SPEC, progress=False, variance=PilotWindows(relearn=1))


def test_a_compact_run_file_reads_back_the_same_run_and_windows(pilot_run, tmp_path):
    """Every tally array is kept bit for bit; the prior is rebuilt with its digest, the learnt
    windows come back within float32 rounding (relative 6e-8) of the ones the run used; the file
    is smaller and a run with a learnt window traces again."""
    full = pilot_run.save(tmp_path / "full")
    small = pilot_run.with_compact_windows(PilotWindows(relearn=1)).save(tmp_path / "small")
    a, b = Result.load(full), Result.load(small)
    assert small.stat().st_size < 0.75 * full.stat().st_size
    tallies = [k for k in a.arrays if not k.startswith("windows/")]
    assert tallies and all(np.array_equal(a.arrays[k], b.arrays[k]) for k in tallies)
    wa, wb = a.windows(), b.windows()
    assert [r for r, _ in wa] == [r for r, _ in wb] and len(wa) == 3
    assert wb[0][1].digest() == wa[0][1].digest()  # the prior, computed again
    recs = b.stats["windows"]
    assert "configuration" in recs[0] and all(r.get("bounds") == "float32" for r in recs[1:])
    for (_, x), (_, y) in zip(wa[1:], wb[1:]):
        assert x.close_to(y, rtol=1e-7) and not x.close_to(y, rtol=1e-12)
    again = simulate(M, 30.0, 3200, 8, tallies=SPEC, progress=False, variance=StoredWindows(wb[-1][1]))
    assert again.options["variance"]["windows"] == wb[-1][1].digest()


def test_compact_windows_on_a_slab_rebuild_from_the_slab_configuration(tmp_path):
    slab = Slab(2.0)
    cfg = AdjointWindows(max_tracks=65536, far_step=1.0)
    res = simulate(M, 0.0, 6400, 3, tallies=SPEC, progress=False, variance=cfg, geometry=slab)
    back = Result.load(res.with_compact_windows(cfg).save(tmp_path / "s"))
    assert not any(k.startswith("windows/") for k in back.arrays)
    assert back.windows()[0][1].digest() == res.windows()[0][1].digest()


def test_a_changed_configuration_or_window_is_refused(pilot_run, tmp_path):
    """A rebuilt window that neither gives the recorded digest nor matches the fingerprint (the
    configuration edited in the file) is a ValueError; a fingerprint tells a window from the same
    one with one cell's bound moved by 1e-7 (a sampled cell, and one between the samples)."""
    path = pilot_run.with_compact_windows(PilotWindows(relearn=1)).save(tmp_path / "c")
    man = json.loads(path.with_suffix(".json").read_text())
    rec = man["stats"]["windows"][0]
    rec["configuration"]["total_weight"] = 0.5
    res = Result.load(path)
    res.stats["windows"][0] = rec
    with pytest.raises(ValueError, match="no longer gives"):
        res.windows()
    ww = pilot_run.windows()[0][1]
    fp = ww.fingerprint()
    assert ww.matches(fp)
    for cell in (fp["cells"][3], fp["cells"][3] + 1):  # a sampled cell, and one between the samples
        lower = ww.lower_bounds.copy()
        lower[cell] *= 1 + 1e-7
        assert not ww.with_bounds(lower, upper_bound_ratio=float(ww.upper_bounds[0] / ww.lower_bounds[0])).matches(fp)


def test_the_staleness_check_uses_the_fingerprint(pilot_run):
    """record_matches on a compact record: the run's own configuration matches; a fingerprint of
    other windows (its log sum moved by 1e-6) does not."""
    small = pilot_run.with_compact_windows(PilotWindows(relearn=1))
    rec = small.options["variance"]
    first = variance.first_stored_window(small.stats, small.arrays, rec["windows"])
    assert isinstance(first, dict)
    assert variance.record_matches(PilotWindows(relearn=1), M, SPEC, 30.0, rec, first)
    moved = {**first, "lower_log_sum": first["lower_log_sum"] + 1e-6}
    assert not variance.record_matches(PilotWindows(relearn=1), M, SPEC, 30.0, rec, moved)


def test_an_analog_run_is_unchanged(tmp_path):
    res = simulate(M, 0.0, 3200, 2, tallies=SPEC, progress=False)
    assert res.with_compact_windows(None).stats == res.stats
