"""The diffuse-emergence shape (pbrt's S_w) and the distances to it (bssrdf_ref.emergence).

Checks: S_w is normalised (∫ S_w cos θo dωo = 1 with the exact moment; within the moment fit's
error with pbrt's polynomial), is 1/π at η = 1, and its numerator 1 - F_r(μo; η) is T21 at the
refracted inside angle (reciprocity, the form the single-scattering kernel uses); the binned
shape against its closed form at η = 1 and under bin merging; the L1 distance on cases worked by
hand; the bootstrap error bar against the spread over independent noisy copies (z-scores); the
"diffuse beyond" distance on worked cases, its never/everywhere answers and bad input.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import integrate

from bssrdf_ref.emergence import (L1Distance, bin_distances, diffuse_beyond, diffuse_shape, l1_to_diffuse, sw,
                                  sw_normalization)
from bssrdf_ref.fresnel import fresnel_transmittance
from bssrdf_ref.models.first_order import _t21_inside
from bssrdf_ref.models.single_scattering_angles import PlaneBins, RadialBins, inside_cosine

MU = np.linspace(0.0, 1.0, 11)
PHI = np.linspace(-math.pi, math.pi, 13)
W = np.diff(MU)[:, None] * np.diff(PHI)[None, :]


@pytest.mark.parametrize("eta", [1.0, 1.3, 1.5, 0.8])
def test_sw_is_normalised_over_the_hemisphere(eta):
    val, _ = integrate.quad(lambda m: float(sw(m, eta)) * m, 0.0, 1.0, epsabs=0.0, epsrel=1e-12, limit=200,
                            points=[math.sqrt(1 - eta * eta)] if eta < 1 else None)
    assert 2.0 * math.pi * val == pytest.approx(1.0, abs=1e-9)


@pytest.mark.parametrize("eta", [1.3, 1.5])
def test_sw_with_pbrts_moment_fit_is_normalised_to_the_fits_accuracy(eta):
    val, _ = integrate.quad(lambda m: float(sw(m, eta, moment="fit")) * m, 0.0, 1.0, epsrel=1e-12)
    # 2C1 fit error < 0.005 (bssrdf_ref.fresnel), so c is off by < 0.005 of c ~ 0.9
    assert abs(2.0 * math.pi * val - 1.0) < 0.006
    assert 2.0 * math.pi * val != pytest.approx(1.0, abs=1e-9)  # it is the fit, not the exact moment


def test_sw_without_a_boundary_is_lambertian():
    # (at μo = 0 exactly the Fresnel functions reflect everything: grazing light, any η)
    np.testing.assert_allclose(sw(np.linspace(0.01, 1, 7), 1.0), 1.0 / math.pi, rtol=1e-12)


@pytest.mark.parametrize("eta", [1.3, 1.5])
def test_sw_numerator_is_t21_at_the_refracted_inside_angle(eta):
    mu_o = np.linspace(0.01, 1.0, 50)
    mu_in = inside_cosine(mu_o, eta)
    t21 = np.array([_t21_inside(m, eta) for m in mu_in])
    np.testing.assert_allclose(fresnel_transmittance(mu_o, eta), t21, rtol=1e-10)


def test_diffuse_shape_at_eta_1_is_mu_over_pi():
    q = diffuse_shape(MU, PHI, 1.0)
    want = 0.5 * (MU[:-1] + MU[1:]) / math.pi  # bin average of μ/π
    np.testing.assert_allclose(q, np.repeat(want[:, None], 12, axis=1), rtol=1e-12)


@pytest.mark.parametrize("eta", [1.3, 0.8])
def test_diffuse_shape_sums_to_one_and_merges(eta):
    q = diffuse_shape(MU, PHI, eta)
    assert np.sum(q * W) == pytest.approx(1.0, abs=1e-10)
    coarse = diffuse_shape(MU[::2], PHI[::3], eta)
    fine_merged = (q * W).reshape(5, 2, 4, 3).sum(axis=(1, 3)) / (np.diff(MU[::2])[:, None] * np.diff(PHI[::3]))
    np.testing.assert_allclose(coarse, fine_merged, rtol=1e-10)


def test_l1_is_zero_for_the_diffuse_shape_and_two_minus_twice_the_bin_mass_for_one_lit_bin():
    q = diffuse_shape(MU, PHI, 1.3)
    v = np.stack([7.0 * q, np.zeros_like(q)])
    v[1, 9, 6] = 2.0  # all light in one bin
    r = l1_to_diffuse(v, np.zeros_like(v), MU, PHI, 1.3)
    assert r.distance[0] < 1e-12
    # |1/w_b - q_b| w_b + (1 - q_b w_b) = 2 (1 - q_b w_b)
    assert r.distance[1] == pytest.approx(2.0 * (1.0 - q[9, 6] * W[9, 6]), rel=1e-12)
    assert np.all(r.stderr < 1e-12)


def test_l1_of_a_bin_without_light_is_nan():
    v = np.zeros((1, 10, 12))
    r = l1_to_diffuse(v, np.zeros_like(v), MU, PHI, 1.3)
    assert np.isnan(r.distance[0])


def test_l1_bootstrap_error_bar_matches_the_spread_of_independent_copies():
    """A distribution far from diffuse (D ~ 0.3) with 3% noise per bin: 200 independent noisy
    copies give the true spread of D; the bootstrap's standard error from one copy must agree
    with it to 25% (the bootstrap's own relative error with 400 draws is ~4%, the spread's with
    200 copies ~5%), and the copies' z-scores against the mean have unit spread. Fixed seeds."""
    q = diffuse_shape(MU, PHI, 1.3)
    p = q * (1.0 + 0.6 * np.cos(np.linspace(-math.pi, math.pi, 12)))[None, :]
    se = 0.03 * p
    rng = np.random.default_rng(7)
    copies = p[None] + se[None] * rng.standard_normal((200,) + p.shape)
    truth = l1_to_diffuse(copies, np.broadcast_to(se, copies.shape), MU, PHI, 1.3, n_boot=2)
    spread = np.std(truth.distance, ddof=1)
    one = l1_to_diffuse(copies[:1], se[None], MU, PHI, 1.3, n_boot=400, seed=3)
    assert one.stderr[0] == pytest.approx(spread, rel=0.25)
    z = (truth.distance - truth.distance.mean()) / one.stderr[0]
    assert 0.75 < np.std(z) < 1.25


def test_l1_rejects_bad_input():
    q = diffuse_shape(MU, PHI, 1.3)[None]
    with pytest.raises(ValueError, match="shape"):
        l1_to_diffuse(q[:, :5], np.zeros_like(q[:, :5]), MU, PHI, 1.3)
    with pytest.raises(ValueError, match="stderr"):
        l1_to_diffuse(q, -np.ones_like(q), MU, PHI, 1.3)
    with pytest.raises(ValueError, match="n_boot"):
        l1_to_diffuse(q, np.zeros_like(q), MU, PHI, 1.3, n_boot=1)
    with pytest.raises(ValueError, match="mu_edges"):
        diffuse_shape([0.0, 2.0], PHI, 1.3)
    with pytest.raises(ValueError, match="eta"):
        sw(0.5, -1.0)


def exact(d):
    d = np.asarray(d, dtype=float)
    return L1Distance(d, np.zeros_like(d), np.zeros_like(d), np.tile(d, (5, 1)))


def test_diffuse_beyond_worked_cases():
    r = np.array([0.25, 0.75, 1.25, 1.75])
    res = diffuse_beyond(r, exact([0.5, 0.2, 0.04, 0.01]))
    assert res.status == "crossing"
    assert res.distance == pytest.approx(0.75 + (0.2 - 0.05) / (0.2 - 0.04) * 0.5, rel=1e-12)
    assert res.stderr == 0.0 and res.never_fraction == 0.0
    # a bin failing again farther out moves the answer beyond it
    res = diffuse_beyond(r, exact([0.5, 0.04, 0.06, 0.01]))
    assert res.distance == pytest.approx(1.25 + (0.06 - 0.05) / (0.06 - 0.01) * 0.5, rel=1e-12)
    never = diffuse_beyond(r, exact([0.5, 0.2, 0.04, 0.09]))
    assert never.status == "never" and math.isinf(never.distance)
    every = diffuse_beyond(r, exact([0.01, 0.02, 0.03, 0.04]))
    assert every.status == "everywhere" and every.distance == 0.25


def test_diffuse_beyond_takes_the_worse_side_of_the_entry_point():
    bins = PlaneBins([-2.0, -1.0, 0.0, 1.0, 2.0], 0.5)
    r = bin_distances(bins)
    np.testing.assert_allclose(r, [1.5, 0.5, 0.5, 1.5])
    res = diffuse_beyond(r, exact([0.01, 0.2, 0.03, 0.08]))  # the forward bin at 1.5 fails
    assert res.status == "never"
    res = diffuse_beyond(r, exact([0.01, 0.2, 0.03, 0.02]))
    assert res.distance == pytest.approx(0.5 + (0.2 - 0.05) / (0.2 - 0.02), rel=1e-12)
    np.testing.assert_allclose(bin_distances(RadialBins([0.0, 1.0, 3.0])), [0.5, 2.0])


def test_diffuse_beyond_error_bar_from_the_bootstrap_draws():
    """The crossing r* = r1 + f Δr, f = (D1 - tol)/(D1 - D2), moves with the two bins around it:
    dr*/dD1 = Δr (1 - f)/(D1 - D2), dr*/dD2 = Δr f/(D1 - D2). With noise 0.005 on each D the
    spread of r* over the draws must be that linear propagation (10%: 2000 draws, and the
    linearisation over ±0.005 on a difference of 0.07)."""
    r = np.array([0.5, 1.5, 2.5, 3.5])
    d = np.array([0.3, 0.1, 0.03, 0.01])
    rng = np.random.default_rng(11)
    draws = d + 0.005 * rng.standard_normal((2000, 4))
    res = diffuse_beyond(r, L1Distance(d, np.full(4, 0.005), np.zeros(4), draws))
    slope = (d[1] - d[2]) / (r[2] - r[1])
    predicted = 0.005 * math.hypot(1.0 - 5 / 7, 5 / 7) / slope  # linear error propagation at the crossing
    assert res.stderr == pytest.approx(predicted, rel=0.1)


def test_diffuse_beyond_rejects_bad_input():
    with pytest.raises(ValueError, match="distances"):
        diffuse_beyond([0.5, -1.0], exact([0.1, 0.1]))
    with pytest.raises(ValueError, match="tolerance"):
        diffuse_beyond([0.5, 1.0], exact([0.1, 0.1]), tolerance=0.0)


def test_diffuse_beyond_over_the_draws_at_once_is_the_one_by_one_answer():
    """The vectorised bootstrap construction gives what the scalar one gives per draw: gaps (NaN),
    both sides at one distance, every position failing, none failing, no light."""
    from bssrdf_ref.emergence import _beyond, _beyond_draws

    rng = np.random.default_rng(5)
    r = np.abs(np.arange(-6, 7) * 0.5)
    d = np.exp(-r)[None] * rng.uniform(0.02, 0.6, (300, r.size))
    d[rng.uniform(size=d.shape) < 0.15] = np.nan
    d[0] = 0.5  # never
    d[1] = 0.01  # everywhere
    d[2] = np.nan  # no light
    d[3, :-1] = np.nan  # one position only
    want = np.array([_beyond(r, row, 0.05)[0] for row in d])
    got = _beyond_draws(r, d, 0.05)
    assert np.array_equal(np.isnan(got), np.isnan(want)) and np.array_equal(np.isinf(got), np.isinf(want))
    ok = np.isfinite(want)
    assert np.allclose(got[ok], want[ok], rtol=1e-12, atol=0)


def test_l1_bootstrap_draws_are_the_one_by_one_draws():
    """All draws at once use the generator's deviates in the order of one draw after another."""
    rng = np.random.default_rng(9)
    v = rng.uniform(0.5, 1.5, (4, MU.size - 1, PHI.size - 1))
    se = 0.1 * v
    got = l1_to_diffuse(v, se, MU, PHI, 1.3, n_boot=20, seed=3)
    q = diffuse_shape(MU, PHI, 1.3)
    q = q / np.sum(q * W)
    g = np.random.default_rng(3)
    for b in range(20):
        p = v + se * g.standard_normal(v.shape)
        p = p / np.einsum("kij,ij->k", p, W)[:, None, None]
        assert np.allclose(got.draws[b], np.einsum("kij,ij->k", np.abs(p - q), W), rtol=1e-12)
