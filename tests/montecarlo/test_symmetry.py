"""Symmetries of the tallies: Rd(x, y) = Rd(x, -y) at any incidence, radial symmetry at normal incidence.

Each check is a chi-square test of the differences between mirrored bins (both with relative
standard error < 0.3, so the batch means are close to Gaussian), df = number of bin pairs;
it fails if the chi-square survival probability is below 1e-4 (false-failure rate 1e-4 per test).
Mirrored bins of one analog tally are nearly independent: a photon exits once, so two bins'
counts covary by -N p_i p_j (multinomial), which raises the variance of their difference by the
share p_j of one bin (at most 2.5% here, next to the beam) over the sum of their variances, so
the bins are compared as independent. The strip against the radial profile is a paired test (two tallies of the same
exits), done batch by batch.
"""

import numpy as np
import pytest
from scipy import stats

from bssrdf_ref import Medium
from montecarlo import Map2D, PlaneStrip, Radial, TallySpec, simulate

P_MIN = 1e-4


def _chi2_pairs(a, ea, b, eb):
    ok = (a > 0) & (b > 0) & (ea < 0.3 * a) & (eb < 0.3 * b)
    d = (a - b)[ok] / np.hypot(ea, eb)[ok]
    return float(np.sum(d * d)), int(ok.sum())


def test_mirror_symmetry_oblique():
    """theta_i = 45, eta = 1.4, g = 0.5: the map is symmetric under y -> -y."""
    m = Medium(sigma_s=2.0, sigma_a=0.05, g=0.5, eta=1.4)
    spec = TallySpec(map2d=Map2D((-3, 5, 16), (-4, 4, 16)))
    res = simulate(m, 45.0, 60_000, seed=21, tallies=spec, progress=False)
    x, y, v, e = res.map2d()
    half = len(y) // 2
    chi2, df = _chi2_pairs(v[:, :half], e[:, :half], v[:, ::-1][:, :half], e[:, ::-1][:, :half])
    assert df > 60
    assert stats.chi2.sf(chi2, df) > P_MIN, (chi2, df)
    # the oblique beam is NOT symmetric under x -> -x: forward side brighter at |x| = 1..2
    fwd = v[(x > 1) & (x < 2)][:, half - 1:half + 1].sum()
    back = v[(x > -2) & (x < -1)][:, half - 1:half + 1].sum()
    assert fwd > 1.2 * back


def _rect_annulus_weights(x_edges, half_width, r_edges, n=400):
    """W[k, j] = |rectangle k ∩ annulus j| / |rectangle k| for the strip's rectangles
    [x_k, x_k+1] x [-half_width, half_width] (midpoint rule on n x n points: exact to ~1/n²
    per unit of the boundary's length inside a rectangle)."""
    w = np.zeros((len(x_edges) - 1, len(r_edges) - 1))
    u = (np.arange(n) + 0.5) / n
    for k in range(len(x_edges) - 1):
        xs = x_edges[k] + (x_edges[k + 1] - x_edges[k]) * u
        ys = half_width * (2 * u - 1)
        r = np.hypot(xs[:, None], ys[None, :]).ravel()
        w[k] = np.histogram(r, bins=r_edges)[0] / r.size
    return w


def test_radial_symmetry_normal_incidence():
    """theta_i = 0: the map equals its transpose and its x-mirror; the strip profile is even in x."""
    m = Medium(sigma_s=1.0, sigma_a=0.05, g=0.0, eta=1.3)
    spec = TallySpec(map2d=Map2D((-4, 4, 16), (-4, 4, 16)), plane_strip=PlaneStrip((-6, 6, 24), 0.5),
                     radial=Radial((0, 6, 12)))
    res = simulate(m, 0.0, 60_000, seed=22, tallies=spec, progress=False)
    _, _, v, e = res.map2d()
    iu = np.triu_indices(16, 1)
    chi2, df = _chi2_pairs(v[iu], e[iu], v.T[iu], e.T[iu])
    assert df > 60 and stats.chi2.sf(chi2, df) > P_MIN, (chi2, df)
    chi2, df = _chi2_pairs(v[:8], e[:8], v[::-1][:8], e[::-1][:8])
    assert df > 60 and stats.chi2.sf(chi2, df) > P_MIN, (chi2, df)
    x, s, se = res.plane_profile(tally="plane_strip")
    chi2, df = _chi2_pairs(s[:12], se[:12], s[::-1][:12], se[::-1][:12])
    assert df >= 8 and stats.chi2.sf(chi2, df) > P_MIN, (chi2, df)


def test_strip_agrees_with_the_radial_profile(batch_sums, paired):
    """theta_i = 0, Rd(x, y) = Rd(r): each strip bin equals the radial profile averaged over the
    bin's rectangle, sum_j W_kj Rd_j with W_kj the share of rectangle k inside annulus j. Fine
    annuli (0.05 wide: Rd taken flat across one moves a prediction by far less than its error)
    out to r = 6 cover the bins |x| <= 5.5. Both tallies score the same photons, so prediction
    and strip are differenced batch by batch and held by Hotelling's T² (false-failure rate
    1e-4). A radial profile scaled by 0.95 fails (checked below on the same batches)."""
    m = Medium(sigma_s=1.0, sigma_a=0.05, g=0.0, eta=1.3)
    spec = TallySpec(plane_strip=PlaneStrip((-5.5, 5.5, 22), 0.5), radial=Radial((0, 6, 120)))
    sums, n_b = batch_sums(m, 0.0, 200_000, 23, spec, batches=128)
    strip = spec.plane_strip
    w = _rect_annulus_weights(strip.x.edges, 0.5 * strip.width, spec.radial.r.edges)
    assert np.allclose(w.sum(axis=1), 1.0)  # every rectangle lies inside r = 6
    s = sums["plane_strip/all"]
    pred = sums["radial/all"] @ w.T  # per batch, as the radial tally predicts each rectangle
    from montecarlo.precision import batch_means

    v, e = batch_means(s, n_b)
    use = (v > 0) & (e < 0.3 * v)
    p, df = paired(s, pred, n_b, use)
    assert df >= 18 and p > P_MIN, (p, df)
    assert paired(s, 0.95 * pred, n_b, use)[0] < P_MIN


def test_radial_profile_mirrors_at_normal_incidence():
    res = simulate(Medium(1.0, 0.1), 0.0, 3200, seed=1, tallies=TallySpec(radial=Radial((0, 4, 8))), progress=False)
    x, v, e = res.plane_profile()
    assert np.array_equal(x, -x[::-1]) and np.array_equal(v, v[::-1])
    res45 = simulate(Medium(1.0, 0.1), 45.0, 3200, seed=1, tallies=TallySpec(radial=Radial((0, 4, 8))),
                     progress=False)
    with pytest.raises(ValueError, match="theta_i"):
        res45.plane_profile(tally="radial")
