"""The per-batch sums of tests/conftest.py are the ones ``simulate`` reduces, and the covariance
of a mean and Hotelling's test built on them have their stated properties."""

import numpy as np
import pytest
from scipy import stats

from bssrdf_ref import Medium
from montecarlo import PlaneNEE, PlaneStrip, Radial, TallySpec, simulate
from montecarlo.precision import batch_covariance, batch_means, correlation_of

SPEC = TallySpec(plane_strip=PlaneStrip((-3.25, 3.25, 13), 0.5), plane_nee=PlaneNEE((-3.25, 3.25, 13), 0.5),
                 orders=2)


@pytest.mark.parametrize("variance, options", [(None, {}), ("splitting", {}),
                                               (None, dict(absorption="implicit", boundary="split"))])
def test_batch_sums_reduce_to_what_simulate_reports(batch_sums, variance, options):
    m = Medium(1.0, 0.2, 0.3, 1.3)
    res = simulate(m, 30.0, 6_403, seed=8, tallies=SPEC, progress=False, variance=variance, **options)
    sums, n_b = batch_sums(m, 30.0, 6_403, 8, SPEC, variance=variance, **options)
    views = {k for k in res.arrays if k.count("/") == 1 and "edges" not in k and not k.startswith("energy")}
    assert n_b.sum() == 6_403 and set(sums) == views
    for key, s in sums.items():
        v, e = batch_means(s, n_b)
        np.testing.assert_allclose(v, res.arrays[key], rtol=1e-12, atol=0, err_msg=key)
        np.testing.assert_allclose(e, res.arrays[key + "/stderr"], rtol=1e-9, atol=0, err_msg=key)


def test_batch_covariance_diagonal_is_batch_means():
    rng = np.random.default_rng(4)
    n = rng.integers(50, 150, 64).astype(float)
    s = rng.normal(1.0, 1.0, (64, 5)) * n[:, None]
    m, cov = batch_covariance(s, n)
    m1, se = batch_means(s, n)
    np.testing.assert_allclose(m, m1)
    np.testing.assert_allclose(np.sqrt(np.diag(cov)), se, rtol=1e-12)
    np.testing.assert_allclose(cov, cov.T)
    with pytest.raises(ValueError, match="sums"):
        batch_covariance(np.zeros((64, 2, 2)), n)


def test_correlation_of_a_batch_covariance():
    """Two bins fed by the same scores (exactly correlated), one independent and one that never
    scores: unit diagonal, 1 between the twins, near 0 for the independent bin (4,000 batches:
    |r| < 4.5/sqrt(4000), false-failure rate 7e-6), and the silent bin uncorrelated."""
    rng = np.random.default_rng(5)
    n = np.full(4000, 100.0)
    a = rng.normal(1.0, 1.0, 4000) * n
    s = np.column_stack([a, 2 * a, rng.normal(1.0, 1.0, 4000) * n, np.zeros(4000)])
    r = correlation_of(batch_covariance(s, n)[1])
    np.testing.assert_allclose(np.diag(r), 1.0)
    assert r[0, 1] == pytest.approx(1.0) and abs(r[0, 2]) < 4.5 / np.sqrt(4000)
    np.testing.assert_array_equal(r[3], [0, 0, 0, 1])


def test_hotelling_has_its_nominal_rate_on_correlated_bins(hotelling):
    """Strongly correlated normal bins (rho = 0.8): Hotelling's p is uniform (it counts the
    correlation); a diagonal chi-square on the same data is not (its rate at 1e-2 is several
    times too high or too low). 4,000 trials, 64 batches, 20 bins; the measured rate at the 5%
    level within 5 binomial sd of 5% (false failure ~1e-6)."""
    rng = np.random.default_rng(5)
    k, b, trials = 20, 64, 4000
    corr = 0.8 * np.ones((k, k)) + 0.2 * np.eye(k)
    chol = np.linalg.cholesky(corr)
    p_h, p_diag = np.empty(trials), np.empty(trials)
    n = np.full(b, 1.0)
    for i in range(trials):
        s = rng.standard_normal((b, k)) @ chol.T
        m, cov = batch_covariance(s, n)
        p_h[i] = hotelling(m, cov, b)
        p_diag[i] = stats.chi2.sf(np.sum(m * m / np.diag(cov)), k)
    sd = np.sqrt(0.05 * 0.95 / trials)
    assert abs(np.mean(p_h < 0.05) - 0.05) < 5 * sd
    assert abs(np.mean(p_diag < 0.05) - 0.05) > 5 * sd  # the reason for counting the correlation


def test_a_run_file_keeps_the_batch_sums_and_they_give_its_errors_and_flags_again(tmp_path):
    """The stored per-batch sums (of the total and of the tallies a target counts) give the run's
    values, errors and heavy-tail flags again, bit for bit, after a round trip through the run
    file; a tally no target counts keeps none."""
    from montecarlo import Result, Target

    spec = TallySpec(plane_nee=PlaneNEE((-6.25, 6.25, 25), 0.5), radial=Radial((0, 6, 12)))
    res = simulate(Medium(1.0, 0.05), 0.0, 6_400, seed=3, tallies=spec, progress=False,
                   target=Target(0.1, fraction=0.9, r_max=4.0), variance="splitting")
    assert len(res.stats["rounds"]) > 1  # sums over several rounds (a 20% target is met in the first since
    # splitting's windows meet photons at checkpoints on plane faces too)
    back = Result.load(res.save(tmp_path / "run"))
    sums, n_b = back.batch_sums("plane_nee")
    assert sums.shape == (64, 25) and n_b.sum() == back.photons
    for tally in ("total", "plane_nee"):
        again = back.batch_precision(tally)
        assert np.array_equal(again["value"], back.arrays[f"{tally}/all"]), tally
        assert np.array_equal(again["stderr"], back.arrays[f"{tally}/all/stderr"]), tally
    again = back.batch_precision("plane_nee")
    assert np.array_equal(again["heavy_tail"], back.heavy_tail("plane_nee"))
    assert np.array_equal(again["max_share"], back.max_share("plane_nee"))
    assert back.batch_sums("radial") is None  # the target counts the plane tally only


def test_a_run_file_from_before_the_batch_sums_still_loads(tmp_path):
    from montecarlo import Result

    res = simulate(Medium(1.0, 0.3), 0.0, 3_200, seed=1, tallies=SPEC, progress=False)
    res.arrays = {k: v for k, v in res.arrays.items() if not k.endswith("batch_sums") and k != "batch_photons"}
    back = Result.load(res.save(tmp_path / "old"))
    assert back.batch_sums("plane_nee") is None and back.batch_precision("total") is None
    assert back.total() == res.total()
