"""The next-event plane tally (``PlaneNEE``) is unbiased: it agrees with the analog count of exits in
the same rectangles (``PlaneStrip``), in one run, and the default method (``"mixture"``) agrees with
the method of the stored references (``"per-bin"``).

Scenes: g = 0, eta = 1 at 45 deg; g = 0.9, eta = 1.5 (peaked phase function, total internal
reflection); grazing incidence (80 deg, eta = 1.5); eta = 1.3 with g = 0.5, split by order.

A unit test holds the estimator for one fixed vertex against a quadrature of its kernel.

Statistics, over the bins whose relative standard errors are both < 0.3, failing when the
survival probability is < 1e-4 (false-failure rate 1e-4 per test), plus |z| < 4 on three bins near
the beam (6.3e-5 each): < 3e-4 per test in all. Fixed seeds.

* Two tallies of one run score the same photons: their difference is taken batch by batch
  (tests/conftest.py ``paired``), and Hotelling's T² over the bins uses the covariance of the
  differences, which holds both the correlation of the two estimators (positive: treating them
  as independent overstates the error of the difference and loses power) and that between bins.
  Measured (8 seeds, 100,000 photons, sigma_a = 0.1, 45 deg): the paired error of the difference
  is 0.94 (0.77-1.03) of the independent one; NEE scaled by 0.95 fails 88% of the paired tests
  and 62% of the independent ones, and at 0.97, 12% of both.
* Independent runs of the same number of batches: batch b of one differenced with batch b of
  the other (tests/conftest.py ``independent``), Hotelling's T² again, so that the correlation
  between the bins of each run is counted.
"""

import numpy as np
import pytest
from numba import njit
from scipy import stats

from bssrdf_ref import Medium
from bssrdf_ref.fresnel import fresnel_reflectance
from montecarlo import PlaneNEE, PlaneStrip, TallySpec
from montecarlo.rng import batch_states
from montecarlo.tallies import nee_point

X = (-6.25, 6.25, 25)
NEAR = [10, 12, 14]  # bins centred at -1, 0, 1


def _resolved(sums, n_b, key_a, key_b):
    """Bins whose relative standard errors are both < 0.3 (the batch means close to Gaussian)."""
    from montecarlo.precision import batch_means

    (a, ea), (b, eb) = batch_means(sums[0][key_a], n_b[0]), batch_means(sums[1][key_b], n_b[1])
    return (a > 0) & (b > 0) & (ea < 0.3 * a) & (eb < 0.3 * b)


def _agree(run_a, run_b, df_min, independent, key="plane_nee/all"):
    """Two independent runs (``batch_sums`` results) agree: Hotelling over the resolved bins, and
    |z| < 4 in the three bins near the beam."""
    from montecarlo.precision import batch_covariance

    (sa, na), (sb, nb) = run_a, run_b
    ok = _resolved((sa, sb), (na, nb), key, key)
    p, df = independent(sa[key], na, sb[key], nb, ok)
    assert df >= df_min and p > 1e-4, (p, df)
    m, cov = batch_covariance((sa[key] / na[:, None] - sb[key] / nb[:, None])[:, NEAR], np.ones(len(na)))
    z = m / np.sqrt(np.diag(cov))
    assert np.all(np.abs(z) < 4), z


#: batches of the paired runs: the covariance of k <= 25 bins is estimated on B - 1 = 127 dof
PAIRED_BATCHES = 128


def _paired_agree(sums, n_b, order, df_min, paired, near=True):
    """NEE against the analog strip of the same photons, batch by batch (module docstring)."""
    from montecarlo.precision import batch_covariance, batch_means

    s, n = sums[f"plane_strip/{order}"], sums[f"plane_nee/{order}"]
    (a, ea), (b, eb) = batch_means(s, n_b), batch_means(n, n_b)
    ok = (a > 0) & (b > 0) & (ea < 0.3 * a) & (eb < 0.3 * b)
    p, df = paired(s, n, n_b, ok)
    assert df >= df_min and p > 1e-4, (order, p, df)
    if near:
        _, cov = batch_covariance((s - n)[:, NEAR], n_b)
        z = (a - b)[NEAR] / np.sqrt(np.diag(cov))
        assert np.all(np.abs(z) < 4), z


@pytest.mark.parametrize("medium, theta, photons, df_min", [
    (Medium(1.0, 0.1), 45.0, 100_000, 15),
    (Medium(10.0, 0.1, 0.9, 1.5), 0.0, 40_000, 12),
    (Medium(1.0, 0.1, 0.0, 1.5), 80.0, 100_000, 15),
], ids=["g0-eta1-45deg", "g0.9-eta1.5", "grazing-80deg-eta1.5"])
def test_mixture_agrees_with_analog_strip(medium, theta, photons, df_min, batch_sums, paired):
    spec = TallySpec(plane_strip=PlaneStrip(X, 0.5), plane_nee=PlaneNEE(X, 0.5))
    sums, n_b = batch_sums(medium, theta, photons, 21, spec, batches=PAIRED_BATCHES)
    _paired_agree(sums, n_b, "all", df_min, paired)


def test_mixture_agrees_with_analog_strip_by_order(batch_sums, paired):
    """eta = 1.3, g = 0.5: single scattering, second order and the rest each agree."""
    spec = TallySpec(plane_strip=PlaneStrip(X, 0.5), plane_nee=PlaneNEE(X, 0.5), orders=2)
    sums, n_b = batch_sums(Medium(1.0, 0.1, 0.5, 1.3), 30.0, 100_000, 22, spec, batches=PAIRED_BATCHES)
    for order, df_min in (("all", 15), ("single", 3), ("order_2", 5), ("order_gt_2", 12)):
        _paired_agree(sums, n_b, order, df_min, paired, near=False)


def test_mixture_agrees_with_per_bin(batch_sums, independent):
    """The two next-event methods, independent runs (g = 0, eta = 1, 45 deg: per-bin is well behaved)."""
    m = Medium(1.0, 0.1)
    new = batch_sums(m, 45.0, 60_000, 23, TallySpec(plane_nee=PlaneNEE(X, 0.5)))
    old = batch_sums(m, 45.0, 30_000, 24, TallySpec(plane_nee=PlaneNEE(X, 0.5, method="per-bin")))
    _agree(new, old, 20, independent)


def test_mixture_roulette_and_cone_change_only_the_variance(batch_sums, independent):
    """A short reach (most vertices rouletted) against no roulette at all, eta = 1.5 (cone culling on)."""
    m = Medium(1.0, 0.1, 0.0, 1.5)
    a = batch_sums(m, 30.0, 60_000, 25, TallySpec(plane_nee=PlaneNEE(X, 0.5, reach=0.5)))
    b = batch_sums(m, 30.0, 60_000, 26, TallySpec(plane_nee=PlaneNEE(X, 0.5, reach=float("inf"))))
    _agree(a, b, 20, independent)


def test_every_method_is_written_out_and_reads_back():
    """A manifest writes every next-event tally's method (the store holds no manifest without it:
    profiles.migrate wrote the per-bin runs' out), and reads back the same tally."""
    for method in ("per-bin", "mixture"):
        spec = TallySpec(plane_nee=PlaneNEE((-1.0, 1.0, 4), method=method))
        assert spec.to_dict()["plane_nee"]["method"] == method
        assert TallySpec.from_dict(spec.to_dict()) == spec
    assert TallySpec(plane_nee=PlaneNEE((-1.0, 1.0, 4))).plane_nee.method == "mixture"
    with pytest.raises(ValueError, match="nee method"):
        PlaneNEE((-1.0, 1.0, 4), method="bins")


# ---- one vertex: the estimator's mean against a quadrature of the kernel ------------------------
@njit
def _vertex_scores(v, u, sigma_t, g, eta, geo, n_bins, n, rng):
    s1 = np.zeros(n_bins)
    s2 = np.zeros(n_bins)
    for _ in range(n):
        k, val = nee_point(v[0], v[1], v[2], u[0], u[1], u[2], sigma_t, g, eta, geo, rng, 0.0, 0, 0.0, 0)
        if k >= 0:
            s1[k] += val
            s2[k] += val * val
    return s1 / n, np.sqrt(np.maximum(s2 / n - (s1 / n) ** 2, 0.0) / n)


def _kernel_bin_average(v, u, sigma_t, g, eta, x0, dx, n_bins, hw, m=96):
    """(1/|B|) ∫_B p exp(-sigma_t R) T(mu) mu / R^2 dQ per bin, Gauss-Legendre m x m per bin."""
    t, wq = np.polynomial.legendre.leggauss(m)
    out = np.zeros(n_bins)
    ys = hw * t
    for k in range(n_bins):
        xs = x0 + dx * (k + 0.5 + 0.5 * t)
        X, Y = np.meshgrid(xs, ys, indexing="ij")
        rx, ry, d = X - v[0], Y - v[1], -v[2]
        r = np.sqrt(rx * rx + ry * ry + d * d)
        mu = d / r
        cos_s = (rx * u[0] + ry * u[1] + d * u[2]) / r
        p = (1 - g * g) / (4 * np.pi * (1 + g * g - 2 * g * cos_s) ** 1.5)
        tr = 1.0 - np.asarray(fresnel_reflectance(mu, 1.0 / eta))
        f = p * np.exp(-sigma_t * r) * tr * mu / r**2
        out[k] = 0.25 * np.einsum("i,j,ij->", wq, wq, f)  # mean over the bin
    return out


@pytest.mark.parametrize("v, u, sigma_t, g, eta, reach", [
    ((0.1, 0.05, -0.3), (0.6, 0.0, -0.8), 1.0, 0.0, 1.0, 3.0),        # shallow, below the strip
    ((-0.7, 0.9, -1.2), (0.0, 0.6, 0.8), 1.0, 0.0, 1.0, 0.5),         # beside the strip, rouletted
    ((0.1, -0.1, -0.5), (0.6, 0.0, 0.8), 2.0, 0.9, 1.5, 3.0),         # phase peak on a bin edge, cone
    ((1.1, 0.4, -0.8), (-0.36, 0.48, -0.8), 1.0, 0.5, 1.3, 3.0),      # lateral, eta = 1.3
], ids=["shallow", "lateral-roulette", "g0.9-eta1.5", "g0.5-eta1.3"])
def test_one_vertex_mean_is_the_bin_average_of_the_kernel(v, u, sigma_t, g, eta, reach):
    """For a fixed vertex, the mean score per bin equals the bin average of K (quadrature): the
    mixture's sampling and its densities agree, for every component, with roulette and cone.
    Chi-square over the bins with a non-zero value (false-failure rate 1e-4)."""
    x0, dx, n_bins, hw = -2.0, 0.5, 8, 0.25
    u = np.array(u) / np.linalg.norm(u)
    rng = batch_states(31, 1)[0, 4:].copy()
    mean, se = _vertex_scores(np.array(v), u, sigma_t, g, eta, (x0, dx, n_bins, hw, reach), n_bins, 1_000_000, rng)
    ref = _kernel_bin_average(v, u, sigma_t, g, eta, x0, dx, n_bins, hw)
    ok = ref > 1e-4 * ref.max()
    assert ok.sum() >= 3
    chi2 = np.sum(((mean - ref)[ok] / se[ok]) ** 2)
    assert stats.chi2.sf(chi2, ok.sum()) > 1e-4, (mean / ref, se / ref)
