"""Precision: batch means, the heavy-tail flag, and runs that stop at a precision target."""

import math
import os
import signal
import threading
import time

import numba
import numpy as np
import pytest

from bssrdf_ref import Medium
from montecarlo import PlaneNEE, PlaneStrip, Radial, Result, Target, TallySpec, simulate
from montecarlo.estimators import choose
from montecarlo.precision import batch_means, grubbs_critical, heavy_tail

M = Medium(1.0, 0.3)
SPEC = TallySpec(plane_strip=PlaneStrip((-4.25, 4.25, 17), 0.5))


def test_batch_means_equal_batches_is_the_spread_of_the_batch_means():
    rng = np.random.default_rng(0)
    s = rng.normal(5.0, 1.0, (64, 3))
    n = np.full(64, 10.0)
    m, se = batch_means(s, n)
    np.testing.assert_allclose(m, s.mean(axis=0) / 10.0)
    np.testing.assert_allclose(se, s.std(axis=0, ddof=1) / 10.0 / 8.0)


def test_grubbs_critical_has_its_nominal_rate():
    """Normal batch sums: the flag fires at the stated rate (1e-4 per bin). 40,000 bins give ~4
    expected flags; failing above 20 (Poisson tail 3e-8) or the critical value's own check
    against a simulated quantile would be a wrong formula."""
    rng = np.random.default_rng(1)
    s = rng.normal(10.0, 1.0, (64, 40_000))
    flags = heavy_tail(s, np.full(64, 100.0))[2]
    assert flags.sum() <= 20
    # at the 1e-2 level the rate is measurable: 400 expected of 40,000, |z| < 5
    g = heavy_tail(s, np.full(64, 100.0))[1]
    rate = np.mean(g > grubbs_critical(64, 1e-2))
    assert abs(rate - 1e-2) < 5 * math.sqrt(1e-2 / 40_000)


def test_heavy_tail_flag_fires_on_heavy_tailed_batches():
    """Batch sums of 50 Pareto(1.2) contributions each (infinite variance: a few batches hold
    most of a bin's sum) are flagged in most bins (measured 83%), normal ones almost never."""
    rng = np.random.default_rng(2)
    sums = rng.pareto(1.2, (64, 1000, 50)).sum(axis=2)
    share, g, flag = heavy_tail(sums, np.full(64, 50.0))
    assert flag.mean() > 0.6
    assert np.median(share[flag]) > 3 / 64  # the largest batch holds several times its share
    # one batch holding most of a bin, the others alike: flagged, share recorded
    one = np.full((64, 1), 1.0)
    one[17] = 200.0
    s1, _, f1 = heavy_tail(one, np.full(64, 1.0))
    assert f1[0] and s1[0] == pytest.approx(200.0 / 263.0)


def test_unequal_batches_are_not_flagged_for_their_size():
    """A round stopped by a time limit leaves batches of different photon counts; batch sums that
    scale with their photons are not outliers."""
    rng = np.random.default_rng(3)
    n = np.where(np.arange(64) < 32, 8.0, 1.0) * 1000
    s = rng.normal(n[:, None], np.sqrt(n)[:, None], (64, 20_000))
    share, _, flag = heavy_tail(s, n)
    assert flag.sum() <= 12  # 2 expected
    # the largest batch's share per photon: near 1/64, not the 8/(32 * 9) share of its photons
    assert np.median(share) < 1.2 / 64


@pytest.mark.parametrize("kw, match", [
    (dict(error=0.0), "target error"), (dict(error=1.0), "target error"), (dict(error=float("nan")), "target error"),
    (dict(error=0.1, floor=0.0), "floor"), (dict(error=0.1, floor=-1e-8), "floor"),
    (dict(error=0.1, time_limit=-5), "time limit"), (dict(error=0.1, fraction=0.0), "fraction"),
    (dict(error=0.1, r_min=3.0, r_max=2.0), "range"),
])
def test_bad_targets(kw, match):
    with pytest.raises(ValueError, match=match):
        Target(**kw)


def test_target_needs_a_spatial_tally():
    with pytest.raises(ValueError, match="spatial tally"):
        simulate(M, 0.0, None, 1, tallies=TallySpec(), progress=False, target=Target(0.05))
    with pytest.raises(ValueError, match="photons"):
        simulate(M, 0.0, None, 1, tallies=SPEC, progress=False)


def _counted_errors(res, target):
    x, v, e = res.plane_profile(tally="plane_strip")
    use = (v >= target.floor) & (np.abs(x) >= target.r_min) & (np.abs(x) <= target.r_max)
    return (e / v)[use], res.heavy_tail("plane_strip")[use]


@pytest.mark.skipif(numba.config.NUMBA_NUM_THREADS < 2, reason="needs 2 numba threads")
def test_target_run_meets_its_target_and_is_bit_identical_across_threads(tmp_path):
    target = Target(0.04, r_max=3.0)
    a = simulate(M, 30.0, 6400, 5, tallies=SPEC, threads=1, progress=False, target=target)
    b = simulate(M, 30.0, 6400, 5, tallies=SPEC, threads=2, progress=False, target=target)
    assert a.stats["rounds"] == b.stats["rounds"] and len(a.stats["rounds"]) > 1
    for k in a.arrays:
        assert np.array_equal(a.arrays[k], b.arrays[k], equal_nan=True), k
    rel, flag = _counted_errors(a, target)
    assert rel.size == 13 and rel.max() <= 0.04 and not flag.any()
    tg = a.stats["target"]
    assert tg["met"] and tg["stopped_by"] == "target" and tg["error_reached"] == pytest.approx(rel.max())
    assert a.photons == sum(a.stats["rounds"]) and not a.partial
    back = Result.load(a.save(tmp_path / "run"))
    assert back.stats["target"] == tg and back.options["target"]["error"] == 0.04


def test_fraction_target_stops_sooner():
    """95% of the bins at 4% needs no more photons than all of them."""
    full = simulate(M, 30.0, 6400, 5, tallies=SPEC, progress=False, target=Target(0.04))
    part = simulate(M, 30.0, 6400, 5, tallies=SPEC, progress=False, target=Target(0.04, fraction=0.8))
    assert part.photons <= full.photons
    rel, flag = _counted_errors(part, Target(0.04))
    assert np.mean((rel <= 0.04) & ~flag) >= 0.8


def test_time_limit_stops_and_says_so():
    m = Medium(1.0, 0.01)
    t0 = time.perf_counter()
    res = simulate(m, 45.0, None, 2, tallies=TallySpec(plane_nee=PlaneNEE((-16.25, 16.25, 65))), progress=False,
                   target=Target(0.001, time_limit=1.5))
    assert time.perf_counter() - t0 < 4.0
    tg = res.stats["target"]
    assert tg["stopped_by"] == "time_limit" and not tg["met"] and not res.partial
    assert "time limit" in res.target_line()
    assert math.isfinite(res.total()[0])


def test_ctrl_c_stops_within_about_a_second():
    m = Medium(sigma_s=10.0, sigma_a=0.001, g=0.9)
    timer = threading.Timer(1.0, lambda: os.kill(os.getpid(), signal.SIGINT))
    t0 = time.perf_counter()
    timer.start()
    try:
        res = simulate(m, 0.0, 50_000_000, seed=3, tallies=TallySpec(radial=Radial((0, 4, 8))), progress=False)
    finally:
        timer.cancel()
    assert time.perf_counter() - t0 < 2.5
    assert res.partial and 0 < res.photons < res.photons_requested


@pytest.mark.slow
def test_error_bars_are_honest_near_middle_and_far():
    """Independent seeds: the differences of pairs of runs, in units of their combined standard
    errors, have chi-square/dof in [0.7, 1.4] in each distance range, over the bins flagged in
    neither run and (where they are 250 or more) over the bins flagged heavy-tailed in either.
    At least 250 degrees of freedom per set (50 pairs): chi-square/dof has sd <= 0.09, so the
    band is beyond -3.3 / +4.4 sd (false-failure rate below 1e-3 per set). Measured: unflagged
    0.96 / 1.05 / 1.22 (345 / 430 / 401 bins), flagged 0.98 / 1.00 in the middle and far ranges
    (370 / 899): the flag marks skewed batch sums, not error bars that are too small."""
    m = Medium(1.0, 0.05)
    est = choose(m, 45.0, r_max=12.0)  # the default estimator: the one the references use
    assert est["plane_estimator"] == "nee"
    spec = TallySpec(plane_nee=PlaneNEE((-12.25, 12.25, 49), 0.5, method=est["nee_method"]))
    runs = [simulate(m, 45.0, 128_000, seed, tallies=spec, progress=False, splitting=True if est["splitting"] else None)
            for seed in range(100, 200)]
    x = runs[0].plane_profile()[0]
    ranges = {"near": np.abs(x) < 2, "middle": (np.abs(x) >= 2) & (np.abs(x) < 6), "far": np.abs(x) >= 6}
    for name, sel in ranges.items():
        for flagged in (False, True):
            chi2, dof = 0.0, 0
            for a, b in zip(runs[::2], runs[1::2]):
                _, va, ea = a.plane_profile()
                _, vb, eb = b.plane_profile()
                fl = a.heavy_tail("plane_nee") | b.heavy_tail("plane_nee")
                ok = sel & (fl if flagged else ~fl) & (va > 0) & (vb > 0)
                d = (va - vb)[ok] / np.hypot(ea, eb)[ok]
                chi2 += float(np.sum(d * d))
                dof += int(ok.sum())
            print(f"{name} {'flagged' if flagged else 'unflagged'}: chi2/dof = {chi2 / max(dof, 1):.3f} over {dof} bins")
            if flagged and dof < 250:
                continue
            assert dof >= 250, (name, dof)
            assert 0.7 <= chi2 / dof <= 1.4, (name, flagged, chi2 / dof, dof)


def test_target_counts_flagged_bins_at_their_own_error():
    """A flagged bin is met when its error is (a single batch moves its mean by at most one
    standard error), and the status says how many were flagged."""
    from montecarlo.precision import target_status

    spec = TallySpec(plane_strip=PlaneStrip((-2.0, 2.0, 4), 0.5))
    v = np.ones(4)
    e = np.array([0.01, 0.02, 0.03, 0.2])
    flag = np.array([False, True, False, False])
    st = target_status(Target(0.05, fraction=0.75), spec, {"plane_strip": (v, e, flag)})
    assert (st.counted, st.met, st.flagged) == (4, 3, 1)
    assert st.reached == pytest.approx(0.03) and st.is_met(Target(0.05, fraction=0.75))
    assert st.unflagged == pytest.approx(0.2)  # 75% quantile of the 3 unflagged bins: the 3rd
    every = target_status(Target(0.05), spec, {"plane_strip": (v, e, flag)})
    assert every.reached == pytest.approx(0.2) and not every.is_met(Target(0.05))


def test_one_batch_moves_a_mean_by_at_most_its_standard_error():
    """The bound behind counting flagged bins: leaving out any one of B equal batches moves the
    mean by G sqrt(B) / (B - 1) <= 1 standard errors, G Grubbs' statistic."""
    rng = np.random.default_rng(9)
    n = np.full(64, 100.0)
    s = rng.pareto(1.1, (64, 2000)) * 100
    s[5, 0] = 1e9  # one batch holding almost all of a bin
    m, se = batch_means(s, n)
    _, g, _ = heavy_tail(s, n)
    for b in range(64):
        keep = np.arange(64) != b
        m_b = s[keep].sum(axis=0) / n[keep].sum()
        moved = np.abs(m - m_b) / se
        assert np.all(moved <= 1.0 + 1e-9)
    top = np.argmax(s, axis=0)
    m_top = (s.sum(axis=0) - s[top, np.arange(2000)]) / (n.sum() - 100.0)
    np.testing.assert_allclose(np.abs(m - m_top) / se, g * 8.0 / 63.0, rtol=1e-9)


def test_a_target_met_when_the_time_limit_stops_the_run_says_both():
    """The time limit cuts the first round short; the loose target is met by what was traced."""
    res = simulate(M, 0.0, 64 * 200_000, 3, tallies=SPEC, progress=False,
                   target=Target(0.9, fraction=0.2, time_limit=0.2))
    tg = res.stats["target"]
    assert tg["stopped_by"] == "time_limit" and tg["met"] and tg["error_reached"] <= 0.9
    assert res.target_line().startswith("target met when the time limit stopped the run: ")
    assert res.photons < 64 * 200_000


@pytest.mark.parametrize("df", [1, 2, 3, 10, 30, 62, 126, 1000])
def test_student_t_quantile_is_scipys(df):
    """The tracer's own Student-t quantile (no scipy.stats at run time) is scipy's to 1e-9
    relative over the tail probabilities the heavy-tail test uses (alpha / batches >= 1e-7) and
    beyond; measured worst 5e-11 (round-off of 1 - P(|T| < t) in the far tail)."""
    from scipy import stats

    from montecarlo.precision import student_t_isf

    for q in (0.4, 0.1, 1e-2, 1e-4 / 64, 1e-6, 1e-7):
        assert student_t_isf(q, df) == pytest.approx(stats.t.isf(q, df), rel=1e-9, abs=0.0), q
