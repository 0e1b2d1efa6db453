"""Single-scattering exitance by exit direction and position bin
(bssrdf_ref.models.single_scattering_angles).

Checks: summed over the direction bins it is the bin average of the single-scattering model's
Rd (profiles.bin_average, the project's bin averaging); over position bins that cover the plane
each direction bin holds the direction-space total α p(ω12·ω) T21 μ/(μ + c) of
bssrdf_ref.models.single_scattering, by an independent 2D quadrature (phase function, Fresnel,
the μo <-> μ mapping and the φ convention all enter); doubling the quadrature; at normal
incidence the rotational symmetry (a bin at -x is the bin at +x turned by π, light of a
narrow strip only at φo = 0, annuli against narrow plane bins); bad input.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
from scipy import integrate

from bssrdf_ref import Medium
from bssrdf_ref.fresnel import entry_transmittance, fresnel_transmittance, refracted_direction
from bssrdf_ref.models.single_scattering import MODEL
from bssrdf_ref.models.single_scattering_angles import PlaneBins, RadialBins, inside_cosine, single_scattering_angles
from profiles.bin_average import BinAverageWarning, bin_averages

MU = np.linspace(0.0, 1.0, 11)
PHI = np.linspace(-math.pi, math.pi, 13)
W = np.diff(MU)[:, None] * np.diff(PHI)[None, :]
X_EDGES = np.array([-2.0, -0.25, 0.25, 1.0, 3.0])
SCENES = [(th, eta, g) for th in (0.0, 60.0, 80.0) for eta in (1.0, 1.3) for g in (0.0, 0.8)]


def medium(eta, g):
    return Medium(sigma_s=1.0, sigma_a=0.1, g=g, eta=eta)


def totals(v):
    """Σ value Δμ Δφ per position bin: the exitance bin average."""
    return np.einsum("kij,ij->k", v, W)


@pytest.mark.parametrize("theta_i, eta, g", SCENES)
def test_direction_sum_is_the_bin_average_of_rd(theta_i, eta, g):
    m = medium(eta, g)
    v = single_scattering_angles(m, theta_i, PlaneBins(X_EDGES, 0.5), MU, PHI)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", BinAverageWarning)  # 1e-9 is past its budget at the entry point
        ref = bin_averages(lambda x, y: MODEL.rd(m, x, y, theta_i), X_EDGES, 0.25, rtol=1e-9, se_frac=0.0)
    # bins below 1e-12 of the peak (behind grazing light, ~e^-40) are below any tally's reach
    big = ref.values > 1e-12 * ref.values.max()
    assert big.sum() >= 3
    np.testing.assert_allclose(totals(v)[big], ref.values[big], rtol=1e-6, atol=0)


@pytest.mark.parametrize("eta, g", [(1.0, 0.0), (1.3, 0.8)])
def test_annuli_sum_to_the_annulus_average_of_rd(eta, g):
    m = medium(eta, g)
    edges = np.array([0.0, 0.3, 1.0, 2.5])
    v = single_scattering_angles(m, 0.0, RadialBins(edges), MU, PHI)
    for k, (a, b) in enumerate(zip(edges[:-1], edges[1:])):
        f = lambda r: 2.0 * math.pi * r * float(MODEL.rd(m, r, 0.0, 0.0))  # noqa: E731
        ref, _ = integrate.quad(f, a, b, epsabs=0.0, epsrel=1e-11, limit=200)
        assert totals(v)[k] == pytest.approx(ref / (math.pi * (b * b - a * a)), rel=1e-6)


def direction_total(m, theta_i, mu0, mu1, ph0, ph1):
    """∫ over the direction bin (outside μo in [mu0, mu1], φo in [ph0, ph1]) of the plane-integrated
    single scattering, T12 α p(ω12·ω) T21(μ) μ / (μ + c), dμ = μo dμo / (η² μ) (Snell)."""
    w = refracted_direction(theta_i, m.eta)
    s, c = w[0], -w[2]
    eta, g = m.eta, m.g

    def f(phi, mu_o):
        mu = float(inside_cosine(mu_o, eta))
        if mu <= 0.0:
            return 0.0
        cos_t = s * math.sqrt(1.0 - mu * mu) * math.cos(phi) - c * mu
        p = (1.0 - g * g) / (4.0 * math.pi * (1.0 + g * g - 2.0 * g * cos_t) ** 1.5)
        t21 = float(fresnel_transmittance(mu_o, eta))  # = T21 at the inside angle (reciprocity)
        return p * t21 * mu / (mu + c) * mu_o / (eta * eta * mu)

    val, _ = integrate.dblquad(f, mu0, mu1, ph0, ph1, epsabs=0.0, epsrel=1e-10)
    return entry_transmittance(theta_i, eta) * m.albedo * val


@pytest.mark.parametrize("theta_i, eta, g", [(60.0, 1.3, 0.8), (80.0, 1.0, 0.0), (80.0, 1.3, 0.5)])
def test_plane_covering_bins_hold_the_direction_space_total(theta_i, eta, g):
    m = medium(eta, g)
    mu, ph = np.linspace(0.0, 1.0, 5), np.linspace(-math.pi, math.pi, 7)
    edges = np.array([-30.0, -3.0, -0.5, 0.5, 3.0, 30.0])  # e^{-σt 30} ~ 1e-14: the whole plane
    bins = PlaneBins(edges, 60.0)
    # 32 panels: bins this wide hold the exponential tail on coarse outer panels (16 give 5e-5)
    v = single_scattering_angles(m, theta_i, bins, mu, ph, area_panels=32)
    w = np.diff(mu)[:, None] * np.diff(ph)[None, :]
    got = np.einsum("k,kij->ij", bins.areas, v) * w
    want = np.array([[direction_total(m, theta_i, mu[i], mu[i + 1], ph[j], ph[j + 1]) for j in range(ph.size - 1)]
                     for i in range(mu.size - 1)])
    # measured: <= 1.7e-6 of a direction bin's own total (80°, η = 1.3, the bins at a μ edge and a φ edge)
    np.testing.assert_allclose(got, want, rtol=5e-6, atol=1e-9 * want.max())
    # forward light (φo near 0, +x) outweighs backward light at oblique incidence with g > 0
    if g > 0:
        assert want[:, 3].sum() > want[:, 0].sum()


def largest_change_on_doubling(theta_i, eta, g, x_edges):
    """Largest change of a bin (× Δμ Δφ) when the area panels and the depth order are doubled, as a
    fraction of its position bin's total."""
    m = medium(eta, g)
    bins = PlaneBins(x_edges, 0.5)
    v = single_scattering_angles(m, theta_i, bins, MU, PHI)
    v2 = single_scattering_angles(m, theta_i, bins, MU, PHI, area_panels=32, depth_order=32)
    return np.max(np.abs(v2 - v) * W, axis=(1, 2)) / totals(v2)


@pytest.mark.parametrize("theta_i, eta, g", [(60.0, 1.3, 0.8), (80.0, 1.0, 0.0), (0.0, 1.3, 0.0)])
def test_doubling_the_quadrature_changes_no_bin_beyond_1e_6(theta_i, eta, g):
    # the bins at and next to the entry point, where the 1/r corner and every kink ray meet
    assert largest_change_on_doubling(theta_i, eta, g, [-0.25, 0.25, 1.0]).max() < 1e-6


@pytest.mark.slow
@pytest.mark.parametrize("theta_i, eta, g", SCENES)
def test_doubling_the_quadrature_every_scene(theta_i, eta, g):
    # measured: largest change 5.4e-7 (80°, η = 1.3), most scenes below 1e-7
    assert largest_change_on_doubling(theta_i, eta, g, X_EDGES).max() < 1e-6


@pytest.mark.parametrize("eta", [1.0, 1.3])
def test_normal_incidence_bin_at_minus_x_is_the_bin_at_plus_x_turned_by_pi(eta):
    m = medium(eta, 0.8)
    v = single_scattering_angles(m, 0.0, PlaneBins([-1.5, -0.5, 0.5, 1.5], 0.6), MU, PHI)
    # φ bins of 30°: turning by π moves bin j to bin j + 6 (mod 12)
    np.testing.assert_allclose(v[0], np.roll(v[2], 6, axis=1), rtol=1e-9, atol=1e-14 * v.max())
    assert np.all(v[2] >= 0)


def test_normal_incidence_narrow_strip_light_only_at_phi_zero():
    """At normal incidence all light reaching (x, y) comes from the beam below the entry point:
    it leaves with φo = atan2(y, x). A strip [1, 2] x [-w/2, w/2] sees |φo| <= atan(w/2): only
    the two bins next to φo = 0 get light, in equal halves (y -> -y)."""
    m = medium(1.3, 0.0)
    ph = np.linspace(-math.pi, math.pi, 25)  # 15° bins
    v = single_scattering_angles(m, 0.0, PlaneBins([1.0, 2.0], 0.1), MU, ph)[0]
    lit = [11, 12]  # [-15°, 0] and [0, 15°]; atan(0.05) = 2.9°
    dark = np.delete(v, lit, axis=1)
    assert np.all(dark == 0.0)
    np.testing.assert_allclose(v[:, 11], v[:, 12], rtol=1e-10)
    assert np.all(v[:, lit].sum(axis=1) > 0)


def test_normal_incidence_annulus_matches_narrow_plane_bins_in_mu():
    """At normal incidence the μo distribution at a point depends on r alone: a thin annulus and
    a narrow strip over the same r range agree in μo (to O(w²))."""
    m = medium(1.3, 0.8)
    ann = single_scattering_angles(m, 0.0, RadialBins([1.0, 1.002]), MU, PHI)[0]
    strip = single_scattering_angles(m, 0.0, PlaneBins([1.0, 1.002], 0.001), MU, PHI)[0]
    a_mu, s_mu = ann @ np.diff(PHI), strip @ np.diff(PHI)
    # the annulus weighs r by r, the strip uniformly: the shapes differ by O(Δr/r) d(shape)/d ln r
    np.testing.assert_allclose(s_mu / s_mu.sum(), a_mu / a_mu.sum(), rtol=1e-3)
    # and the annulus spreads its light evenly over the azimuth
    np.testing.assert_allclose(ann, ann[:, :1] * np.ones((1, PHI.size - 1)), rtol=1e-12)


def test_no_scattering_or_no_entry_gives_zeros():
    v = single_scattering_angles(Medium(sigma_s=0.0, sigma_a=1.0), 30.0, PlaneBins([0.0, 1.0], 0.5), MU, PHI)
    assert v.shape == (1, 10, 12) and np.all(v == 0.0)


@pytest.mark.parametrize("kwargs, word", [
    (dict(mu_edges=[0.0, 1.5]), "mu_edges"),
    (dict(mu_edges=[0.5, 0.2]), "mu_edges"),
    (dict(phi_edges=[-4.0, 0.0]), "phi_edges"),
    (dict(theta_i=90.0), "theta_i"),
    (dict(theta_i=30.0, bins=RadialBins([0.0, 1.0])), "radial"),
    (dict(area_panels=0), "area_panels"),
    (dict(bins=[0.0, 1.0]), "bins"),
])
def test_bad_input_raises_naming_the_parameter(kwargs, word):
    args = dict(medium=medium(1.3, 0.0), theta_i=0.0, bins=PlaneBins([0.0, 1.0], 0.5), mu_edges=MU, phi_edges=PHI)
    args.update(kwargs)
    with pytest.raises(ValueError, match=word):
        single_scattering_angles(**args)


def test_bad_bins_raise():
    with pytest.raises(ValueError, match="x_edges"):
        PlaneBins([1.0, 0.0], 0.5)
    with pytest.raises(ValueError, match="width"):
        PlaneBins([0.0, 1.0], 0.0)
    with pytest.raises(ValueError, match="r_edges"):
        RadialBins([-1.0, 1.0])
