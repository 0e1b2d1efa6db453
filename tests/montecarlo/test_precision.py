"""Precision: batch means, the heavy-tail flag, and runs that stop at a precision target."""

import math
import os
import signal
import threading
import time

import numba
import numpy as np
import pytest
from scipy import stats

from bssrdf_ref import Medium
from montecarlo import PlaneNEE, PlaneStrip, Radial, Result, Target, TallySpec, TargetNotMet, simulate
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
    expected flags; failing above 20 (Poisson tail 2e-9) or the critical value's own check
    against a simulated quantile would be a wrong formula."""
    rng = np.random.default_rng(1)
    s = rng.normal(10.0, 1.0, (64, 40_000))
    flags = heavy_tail(s, np.full(64, 100.0))[2]
    assert flags.sum() <= 20
    # at the 1e-2 level the rate is measurable: 400 expected of 40,000, |z| < 5 (two-sided 5.7e-7)
    g = heavy_tail(s, np.full(64, 100.0))[1]
    rate = np.mean(g > grubbs_critical(64, 1e-2))
    assert abs(rate - 1e-2) < 5 * math.sqrt(1e-2 / 40_000)


def test_vov_flag_has_its_nominal_rate_on_exponential_batch_sums():
    """The flag's null: batch sums from an exponential law (skewness 2) are flagged at
    HEAVY_TAIL_ALPHA = 1e-2 per bin: 400 expected of 40,000 bins, |z| < 5 (two-sided 5.7e-7), for
    64 and for 200 batches (interpolated in the table). Normal batch sums (skewness 0) are flagged
    far less: at most 5 of 40,000 (measured 0; the VOV of 64 normal batch sums exceeds 0.10 once
    in 10,000 and the critical value is 0.30)."""
    from montecarlo.precision import HEAVY_TAIL_ALPHA, vov, vov_critical

    rng = np.random.default_rng(11)
    for b in (64, 200):
        s = rng.standard_exponential((b, 40_000)) * 3.0 + 7.0  # the flag does not see location or scale
        rate = heavy_tail(s, np.full(b, 100.0))[2].mean()
        assert abs(rate - HEAVY_TAIL_ALPHA) < 5 * math.sqrt(HEAVY_TAIL_ALPHA / 40_000), (b, rate)
    normal = rng.normal(10.0, 1.0, (64, 40_000))
    assert heavy_tail(normal, np.full(64, 100.0))[2].sum() <= 5
    assert vov_critical(2) == math.inf and vov(normal[:, :3], np.full(64, 1.0)).shape == (3,)


def test_heavy_tail_flag_fires_on_heavy_tailed_batches():
    """Batch sums of 50 Pareto(1.2) contributions each (infinite variance: a few batches hold
    most of a bin's sum) are flagged in about half of the bins (measured 0.50 over these 1,000;
    benchmarks/bench_heavy_tail.py: 0.50-0.64 over the Pareto cases, one test of 64 batches cannot
    tell a heavier tail from a lucky draw more often); failing below 0.4 is a 6-sigma binomial
    excursion from 0.50 (false-failure rate < 1e-9). Normal ones are almost never flagged."""
    rng = np.random.default_rng(2)
    sums = rng.pareto(1.2, (64, 1000, 50)).sum(axis=2)
    share, g, flag = heavy_tail(sums, np.full(64, 50.0))
    assert flag.mean() > 0.4
    assert np.median(share[flag]) > 3 / 64  # the largest batch holds several times its share
    # one batch holding most of a bin, the others alike: flagged, share recorded
    one = np.full((64, 1), 1.0)
    one[17] = 200.0
    s1, _, f1 = heavy_tail(one, np.full(64, 1.0))
    assert f1[0] and s1[0] == pytest.approx(200.0 / 263.0)


def test_one_outlier_batch_is_flagged():
    """Normal batch sums with one batch raised by 16 batch standard deviations (the bin's mean
    moves by 2 of its standard errors): flagged in at least 99% of 2,000 bins (VOV about
    (16⁴ + 3 · 63) / (16² + 63)² - 1/64 = 0.64 against the critical 0.30; measured 1.000); by 10
    sd (1.25 standard errors, VOV about 0.36) in most (measured 0.77, failing below 0.6 is an
    18-sigma binomial excursion); by 6 sd (0.75 standard errors) rarely (measured 0.008)."""
    rng = np.random.default_rng(12)
    for k, lo, hi in ((16.0, 0.99, 1.0), (10.0, 0.6, 1.0), (6.0, 0.0, 0.2)):
        s = rng.normal(10.0, 1.0, (64, 2000))
        s[rng.integers(0, 64, 2000), np.arange(2000)] += k
        rate = heavy_tail(s, np.full(64, 1.0))[2].mean()
        assert lo <= rate <= hi, (k, rate)


@pytest.mark.slow
def test_honest_tracer_error_bars_are_flagged_at_most_at_the_nominal_rate(batch_sums):
    """Fresh runs of the pair test's scene (σa = 0.05, 45°, the default estimator: next-event
    mixture with splitting), 16 seeds of 128,000 photons: of the counted bins (|x| <= 12, Rd >=
    1e-8) with a run's own relative error <= 5%, the VOV flag marks at most 1% + 5 sigma of a
    binomial (false-failure rate 3e-7 if the honest rate were the nominal 1%; measured 0 of 326
    here, 0.31% over 6,125 bin-runs of five scenes in benchmarks/heavy_tail.md); Grubbs' test at
    1e-4, the flag before, marks over 2% of the same bins (measured 8% here, 9.6% there): their
    batch sums are skewed (a far bin's score comes from rare photons), not wrong (se² over the
    spread of the runs' values is 1.0 in the mean over the classes of relative error there). The
    second assertion fails with a false-failure rate below 1e-5 (binomial: 26 expected at 8%,
    6 or fewer)."""
    from montecarlo.precision import HEAVY_TAIL_ALPHA

    m = Medium(1.0, 0.05)
    est = choose(m, 45.0, r_max=12.0)
    spec = TallySpec(plane_nee=PlaneNEE((-12.25, 12.25, 49), 0.5, method=est["nee_method"]))
    new, old = [], []
    for seed in range(300, 316):
        sums, n_b = batch_sums(m, 45.0, 128_000, seed, spec, variance=est["variance"])
        s = sums["plane_nee/all"]
        v, e = batch_means(s, n_b)
        use = (v >= 1e-8) & (e <= 0.05 * v)
        share, g, flag = heavy_tail(s, n_b)
        new.append(flag[use])
        old.append((g > grubbs_critical(64, 1e-4))[use])
    new, old = np.concatenate(new), np.concatenate(old)
    bound = HEAVY_TAIL_ALPHA + 5 * math.sqrt(HEAVY_TAIL_ALPHA / new.size)
    print(f"{new.size} bin-runs: new flag {new.mean():.4f}, Grubbs 1e-4 {old.mean():.4f}")
    assert new.size > 250 and new.mean() <= bound
    assert old.mean() > 0.02


def test_unequal_batches_are_not_flagged_for_their_size():
    """A round stopped by a time limit leaves batches of different photon counts; batch sums that
    scale with their photons are not outliers."""
    rng = np.random.default_rng(3)
    n = np.where(np.arange(64) < 32, 8.0, 1.0) * 1000
    s = rng.normal(n[:, None], np.sqrt(n)[:, None], (64, 20_000))
    share, _, flag = heavy_tail(s, n)
    assert flag.sum() <= 12  # 2 expected; Poisson(2) exceeds 12 with probability 2e-7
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


def test_target_run_meets_its_target_and_is_bit_identical_across_threads(tmp_path):
    """1 and 2 numba threads, even on one CPU (tests/conftest.py sets 2 threads)."""
    assert numba.config.NUMBA_NUM_THREADS >= 2, "tests/conftest.py sets NUMBA_NUM_THREADS=2 before numba loads"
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
    """A 0.1% target in every bin out to 16 stopped by a 1.5 s limit (the target needs over 1e9
    photons: the 1% paper panel at 45 deg took 2.3e7 with splitting, and 100 times that is hours here).
    The 60 s bound is generous on purpose (no timing claim, the machine may be loaded): a run that
    ignored the limit would go on for hours."""
    m = Medium(1.0, 0.01)
    t0 = time.perf_counter()
    with pytest.warns(TargetNotMet, match=r"time limit stopped the run before its target: not met: the counted "
                                          r"bins \(.* against 0\.100%") as caught:
        res = simulate(m, 45.0, None, 2, tallies=TallySpec(plane_nee=PlaneNEE((-16.25, 16.25, 65))),
                       progress=False, target=Target(0.001, time_limit=1.5))
    assert time.perf_counter() - t0 < 60.0
    assert "the total" not in str(caught[0].message)  # the target asks nothing of the total
    tg = res.stats["target"]
    assert tg["stopped_by"] == "time_limit" and not tg["met"] and not res.partial
    assert "time limit" in res.target_line()
    assert math.isfinite(res.total()[0])


def test_target_validates_the_total_error():
    for bad in (0.0, 1.0, -0.1, math.nan, math.inf, "x", True):
        with pytest.raises(ValueError, match="total_error"):
            Target(0.01, total_error=bad)
    assert "total_error" not in Target(0.01).inputs()  # runs without a total target keep their inputs hash
    t = Target(0.01, total_error=0.002)
    assert t.inputs()["total_error"] == 0.002 and Target.from_inputs(t.inputs()) == t


def test_a_total_target_keeps_the_run_going_until_the_total_meets_it():
    """A target that the bins meet in the first round (90% in half the bins out to 3 mean free
    paths), with a total at 0.3%: the run goes on until the total's error is at 0.3% (about 50
    times the first round's photons), and stops then; the bins' target alone stops it after one
    round. The total's relative error is the standard error of the stored total over its value,
    recorded as ``total_reached``."""
    bins = Target(0.9, fraction=0.5, r_max=3.0)
    alone = simulate(M, 30.0, 6400, 5, tallies=SPEC, progress=False, target=bins)
    both = simulate(M, 30.0, 6400, 5, tallies=SPEC, progress=False,
                    target=Target(0.9, fraction=0.5, r_max=3.0, total_error=0.003))
    assert len(alone.stats["rounds"]) == 1 and len(both.stats["rounds"]) > 1
    t, te = both.total()
    tg = both.stats["target"]
    assert tg["met"] and tg["stopped_by"] == "target" and tg["total_error"] == 0.003
    assert tg["total_reached"] == pytest.approx(te / t, rel=1e-12) and te / t <= 0.003
    t0, te0 = alone.total()
    assert te0 / t0 > 0.003 and both.photons > alone.photons  # the total is what kept it going
    assert "the total 0.2" in both.target_line() or "the total 0.3" in both.target_line()


def test_a_total_target_not_met_by_the_time_limit_is_named():
    """The bins are met at once (50% in half the bins), the total at 1e-5 is out of reach in 1 s:
    the warning names the total and not the bins."""
    with pytest.warns(TargetNotMet, match=r"not met: the total \(") as caught:
        res = simulate(M, 30.0, 6400, 5, tallies=SPEC, progress=False,
                       target=Target(0.5, fraction=0.5, total_error=1e-5, time_limit=1.0))
    assert "counted bins" not in str(caught[0].message)
    tg = res.stats["target"]
    assert not tg["met"] and tg["stopped_by"] == "time_limit" and tg["error_reached"] <= 0.5


def test_ctrl_c_stops_a_long_run_early():
    """SIGINT 1 s into a run of 5e7 long walks (α' = 0.999, ~900 scatterings a photon: 2.5 h here)
    stops it with a small share of its photons traced. The 60 s bound is generous on purpose (no
    timing claim on a loaded machine): an interrupt that was not served would leave the run going
    for hours. How fast Ctrl-C is served is a figure for benchmarks/, not a test."""
    m = Medium(sigma_s=10.0, sigma_a=0.001, g=0.9)
    timer = threading.Timer(1.0, lambda: os.kill(os.getpid(), signal.SIGINT))
    t0 = time.perf_counter()
    timer.start()
    try:
        res = simulate(m, 0.0, 50_000_000, seed=3, tallies=TallySpec(radial=Radial((0, 4, 8))), progress=False)
    finally:
        timer.cancel()
    assert time.perf_counter() - t0 < 60.0
    assert res.partial and 0 < res.photons < 0.01 * res.photons_requested


#: false-failure rate of the pair test, over its three distance ranges together
PAIR_ALPHA = 1e-3


def _pair_band(per_pair: np.ndarray, bins: int, alpha: float) -> tuple[float, float, float]:
    """Symmetric chi-square quantile band (lo, hi) of chi-square/dof, and the effective degrees of
    freedom, for ``per_pair`` sums of z² over ``bins`` bin differences in all. The bins of one run
    are correlated and far bins' z² are heavier-tailed than chi-square(1), which widens the spread
    of the per-pair sums: their variance over the (independent) pairs is c times the 2 k of k
    independent z², and chi-square/dof is held against chi-square(bins / c) / (bins / c), c >= 1
    (Satterthwaite 1946, "An approximate distribution of estimates of variance components",
    Biometrics Bulletin 2(6))."""
    k = bins / per_pair.size
    c = max(1.0, float(per_pair.var(ddof=1)) / (2.0 * k))
    nu = bins / c
    lo, hi = stats.chi2.ppf([alpha / 2, 1 - alpha / 2], nu) / nu
    return float(lo), float(hi), nu


@pytest.mark.slow
def test_error_bars_are_honest_near_middle_and_far(batch_sums):
    """Independent seeds: the differences of 50 pairs of runs (128,000 photons, 64 batches), in
    units of their combined batch-means standard errors, have chi-square/dof inside the symmetric
    chi-square band of :func:`_pair_band` in each distance range (near |x| < 2, middle 2-6, far
    >= 6), over every bin both runs reach. False-failure rate 1e-3 for the three ranges together
    (3.3e-4 each, two-sided).

    Measured (these seeds): 0.98 / 1.02 / 1.07 on 350 / 800 / 1300 bins; 0.90 / 1.03 / 1.05 with
    seeds 200-299. The far range's old 1.22 (401 bins) was its unflagged bins alone: the
    heavy-tail flag is computed from the same batches, and a far bin goes unflagged when its
    run drew none of the rare large next-event scores, so its error bar is small too (unflagged
    far 1.22 / 1.13, flagged 1.00 / 1.01, for the two sets of seeds). The far error bars are not
    too small on average: se² over the variance of the 200 runs' values is 0.98 in the mean
    (1.01 for these 100). It is skewed (median 0.54, 10% quantile 0.25; batch means of skewness
    1.9, excess kurtosis 4.4), so a single far z-score is heavier-tailed than normal; with 256
    batches of the same photons the far chi-square/dof is 0.99 (200 runs) against 1.06 with 64
    (Student's t on 63 dof alone gives 1.03). A split by the flag is printed, not tested:
    selecting on the batches themselves has no stated rate. Error bars 10% too small would put
    the middle and far ranges at 1.26 and 1.32, outside their bands (upper ends 1.24 and 1.21);
    10% too large, at 0.84 and 0.88, just inside (the lower ends 0.83 and 0.87): the test has
    less power against error bars that are too large."""
    from montecarlo.precision import batch_means, heavy_tail

    m = Medium(1.0, 0.05)
    est = choose(m, 45.0, r_max=12.0)  # the default plane estimator; the references use lateral splitting
    est = {**est, "variance": "splitting"}  # (profiles/scenes.toml [defaults])
    assert est["plane_estimator"] == "nee"
    spec = TallySpec(plane_nee=PlaneNEE((-12.25, 12.25, 49), 0.5, method=est["nee_method"]))
    runs = []
    for seed in range(100, 200):  # batch_sums gives simulate's numbers (tests/montecarlo/test_batch_sums.py)
        sums, n_b = batch_sums(m, 45.0, 128_000, seed, spec, variance=est["variance"])
        s = sums["plane_nee/all"]
        runs.append((*batch_means(s, n_b), heavy_tail(s, n_b)[2]))
    v, e, fl = (np.array(a) for a in zip(*runs))
    va, vb, ea, eb, fl = v[0::2], v[1::2], e[0::2], e[1::2], fl[0::2] | fl[1::2]
    both = (va > 0) & (vb > 0)
    z2 = np.where(both, (va - vb) ** 2 / np.where(both, ea**2 + eb**2, 1.0), 0.0)
    x = 0.5 * (spec.plane_nee.x.edges[1:] + spec.plane_nee.x.edges[:-1])
    ranges = {"near": np.abs(x) < 2, "middle": (np.abs(x) >= 2) & (np.abs(x) < 6), "far": np.abs(x) >= 6}
    for name, sel in ranges.items():
        use = both & sel
        bins = int(use.sum())
        assert bins >= 300, (name, bins)
        q = float(z2[use].sum()) / bins
        lo, hi, nu = _pair_band((z2 * use).sum(axis=1), bins, PAIR_ALPHA / len(ranges))
        split = {lab: (float(z2[use & f].mean()), int((use & f).sum()))
                 for lab, f in (("unflagged", ~fl), ("flagged", fl)) if (use & f).any()}
        print(f"{name}: chi2/dof = {q:.3f} over {bins} bins, band [{lo:.3f}, {hi:.3f}] (nu = {nu:.0f}); "
              f"by flag {split}")
        assert lo <= q <= hi, (name, q, bins, lo, hi)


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


def test_target_validates_max_flagged_and_rounds_the_allowance_down():
    for bad in (-0.01, 1.0, math.nan, math.inf, "x", True):
        with pytest.raises(ValueError, match="max_flagged"):
            Target(0.01, max_flagged=bad)
    assert "max_flagged" not in Target(0.01).inputs()  # runs without a flag target keep their inputs hash
    t = Target(0.01, max_flagged=0.02)
    assert t.inputs()["max_flagged"] == 0.02 and Target.from_inputs(t.inputs()) == t
    assert [t.flags_allowed(n) for n in (0, 33, 49, 50, 64, 100)] == [0, 0, 0, 1, 1, 2]
    assert Target(0.01).flags_allowed(64) is None


def test_flags_above_the_allowance_leave_a_target_unmet_and_double_the_next_round():
    """Every bin at its error, one of four flagged: met without ``max_flagged``, met at 25%,
    not met at 24% (none allowed of 4); the next round then doubles the photons (and no more
    when the errors are far from met; a tenth more where only the errors size it), and ``unmet``
    names the flags alone."""
    from montecarlo.precision import next_round, target_status

    spec = TallySpec(plane_strip=PlaneStrip((-2.0, 2.0, 4), 0.5))
    values = {"plane_strip": (np.ones(4), np.full(4, 0.01), np.array([False, True, False, False]))}
    loose, strict = Target(0.05, max_flagged=0.25), Target(0.05, max_flagged=0.24)
    st = target_status(strict, spec, values)
    assert st.is_met(Target(0.05)) and st.is_met(loose) and not st.is_met(strict)
    assert st.bins_met(strict) and not st.flags_met(strict)
    assert next_round(10_000, st.sizing_ratio(strict), strict) == 10_000
    assert next_round(10_000, st.sizing_ratio(Target(0.05)), Target(0.05)) == 1_000
    (why,) = st.unmet(strict)
    assert why.startswith("the flags (1 of the 4 counted bins flagged heavy-tailed against at most 0)")
    far = target_status(strict, spec, {"plane_strip": (np.ones(4), np.full(4, 0.15), values["plane_strip"][2])})
    assert next_round(10_000, far.sizing_ratio(strict), strict) == 70_000  # the errors size it, not the flags


def test_a_flag_target_keeps_the_run_going_until_the_flags_clear():
    """A loose target (90% in half the bins) is met by the first round of 100 photons a batch,
    whose far bins' batch sums are skewed: 2-5 of 11-13 counted bins flagged (seeds 1-7, checked).
    With none allowed the run traces on, doubling, and stops only when no counted bin is flagged
    (4-7 rounds for those seeds); without it, it stops after the first."""
    loose = Target(0.9, fraction=0.5)
    alone = simulate(M, 30.0, 6400, 3, tallies=SPEC, progress=False, target=loose)
    waits = simulate(M, 30.0, 6400, 3, tallies=SPEC, progress=False, target=Target(0.9, fraction=0.5, max_flagged=0.0))
    assert len(alone.stats["rounds"]) == 1 and alone.stats["target"]["bins_flagged"] > 0
    tg = waits.stats["target"]
    assert tg["met"] and tg["stopped_by"] == "target" and tg["bins_flagged"] == 0 and tg["max_flagged"] == 0.0
    rounds = waits.stats["rounds"]
    assert len(rounds) > 2 and all(b == sum(rounds[:i]) for i, b in enumerate(rounds) if i >= 2)
    rel, flag = _counted_errors(waits, loose)
    assert not flag.any()
    assert "at most 0 allowed" in waits.target_line()


def test_the_next_round_follows_the_inverse_square_root_law_with_a_small_top_up():
    """A round sized from error ratio r brings N to r² N, so an error falling as 1/sqrt(N) lands
    on the target; a run just short of it adds a tenth, a far one at most seven times the photons
    done, and an unknown error three times; the photon cap holds."""
    from montecarlo.precision import next_round

    t = Target(0.01)
    for r in (1.2, 1.7, 2.5):
        n = next_round(1_000_000, r, t)
        assert 0.01 * r / math.sqrt((1_000_000 + n) / 1_000_000) == pytest.approx(0.01, rel=1e-6)
    assert next_round(1_000_000, 1.01, t) == 100_000
    assert next_round(1_000_000, 40.0, t) == 7_000_000
    assert next_round(1_000_000, math.inf, t) == 3_000_000
    assert next_round(1_000_000, 2.0, Target(0.01, max_photons=2_500_000)) == 1_500_000
