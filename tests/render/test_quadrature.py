"""Answer (a), the quadrature image: exact against closed forms, energy (Fubini), limits, convergence."""

import math

import numpy as np
import pytest
from scipy import stats

from bssrdf_ref import Medium
from bssrdf_ref.integrate import gauss_panels
from bssrdf_ref.models import get_model
from bssrdf_ref.render import Frame, Light, exitance, exitance_image, expected_power, light_total

M = Medium(1.0, 0.1)


class Gaussian:
    """A test 'model': a normalised 2D Gaussian of width s centred at (shift sin θ, 0), scaled by T(θ)."""

    def __init__(self, s, shift=0.0, directional=True, angular=lambda t: 1.0, lobe=0.0):
        self.s, self.shift, self.directional, self.angular, self.lobe = s, shift, directional, angular, lobe

    def rd(self, medium, x, y, theta_i=0.0):
        x, y = np.asarray(x, float), np.asarray(y, float)
        st = math.sin(math.radians(theta_i))
        x0 = self.shift * st
        g = np.exp(-((x - x0) ** 2 + y ** 2) / (2 * self.s ** 2)) / (2 * math.pi * self.s ** 2)
        if self.lobe:  # a cos ψ lobe: changes Rd but not its azimuthal average about the origin
            r = np.hypot(x, y)
            g = g * (1.0 + self.lobe * st * np.where(r > 0, x / np.where(r > 0, r, 1.0), 0.0))
        return self.angular(theta_i) * g


def disk_probability(x, y, centre_x, s, radius):
    """P(|xo - u| <= R) for u ~ N((centre_x, 0), s² I): a non-central chi-square cdf."""
    lam = ((np.asarray(x) - centre_x) ** 2 + np.asarray(y) ** 2) / s ** 2
    return stats.ncx2.cdf(radius ** 2 / s ** 2, 2, lam)


PTS_X = np.array([0.0, 0.3, 0.99, 1.0, 1.01, 1.5, 2.5, -1.2, 0.0])
PTS_Y = np.array([0.0, 0.2, 0.0, 0.05, -0.3, 0.7, 0.0, 0.1, 1.0])


@pytest.mark.parametrize("directional", [False, True])
def test_disk_image_of_a_gaussian_is_the_noncentral_chi_square(directional):
    g = Gaussian(0.3, shift=0.5 if directional else 0.0, directional=directional)
    light = Light("disk", 1.0, 45.0)
    want = disk_probability(PTS_X, PTS_Y, 0.5 * math.sin(math.radians(45)) if directional else 0.0, 0.3, 1.0)
    got = exitance(g, M, light, PTS_X, PTS_Y)
    assert np.allclose(got, want, rtol=1e-9, atol=0)


def test_sky_averages_the_cosine_weighted_hemisphere():
    # T(θ) = cos θ: ∫_0^1 2μ μ dμ = 2/3 of the Gaussian's disk probability
    g = Gaussian(0.4, directional=False, angular=lambda t: math.cos(math.radians(t)))
    got = exitance(g, M, Light("sky", 1.0), PTS_X, PTS_Y)
    assert np.allclose(got, 2.0 / 3.0 * disk_probability(PTS_X, PTS_Y, 0.0, 0.4, 1.0), rtol=1e-9)


def test_sky_averages_azimuth_of_a_directional_model():
    # a cos ψ lobe averages out over the sky's azimuths: the radial Gaussian's image remains
    g = Gaussian(0.4, directional=True, lobe=0.8)
    got = exitance(g, M, Light("sky", 1.0), PTS_X, PTS_Y)
    assert np.allclose(got, disk_probability(PTS_X, PTS_Y, 0.0, 0.4, 1.0), rtol=1e-9)


def _plane_integral_of_image(model, medium, light, rmax):
    """∫ M dA over |xo| < rmax in polar coordinates (Gauss in d: fine panels over the disk and its rim,
    geometric beyond; Gauss in α over [0, π], M being even in y)."""
    edges = np.unique(np.concatenate([np.linspace(0.0, 2 * light.radius, 31), np.geomspace(2 * light.radius, rmax, 16)]))
    d, wd = gauss_panels(edges, 8)
    a, wa = gauss_panels(np.linspace(0.0, math.pi, 5), 6)
    D, A = np.meshgrid(d, a, indexing="ij")
    vals = exitance(model, medium, light, D * np.cos(A), D * np.sin(A))
    return 2.0 * float(np.sum(vals * (wd * d)[:, None] * wa[None, :]))


@pytest.mark.parametrize("name, light", [
    ("standard-dipole", Light("disk", 1.5, 30.0)),
    ("standard-dipole", Light("sky", 1.5)),
    ("directional-dipole", Light("disk", 1.5, 45.0)),
])
def test_image_power_is_total_times_lit_area(name, light):
    """Fubini: ∫ M dA = ∫ Rd dA x πR² (the light beyond 25 diffusion lengths is < 1e-9 of it)."""
    medium = Medium(1.0, 0.3, eta=1.3)
    model = get_model(name)
    got = _plane_integral_of_image(model, medium, light, light.radius + 25.0 / medium.sigma_tr)
    assert got == pytest.approx(expected_power(model, medium, light), rel=1e-7)


def test_point_source_limit():
    """A tiny disk far from the exit point: M -> πR² Rd(xo)."""
    model = get_model("directional-dipole")
    light = Light("disk", 1e-3, 45.0)
    x, y = np.array([2.0, -2.0, 0.5]), np.array([0.0, 1.0, -1.5])
    want = light.area * model.rd(M, x, y, 45.0)
    assert np.allclose(exitance(model, M, light, x, y), want, rtol=1e-5)


@pytest.mark.parametrize("name", ["standard-dipole", "better-dipole", "directional-dipole"])
def test_large_disk_centre_sees_the_plane_albedo(name):
    """At the centre of a disk of 30 diffusion lengths, M = ∫ Rd dA to < 1e-9."""
    model = get_model(name)
    medium = Medium(1.0, 0.3)
    light = Light("disk", 30.0 / medium.sigma_tr, 30.0)
    assert float(exitance(model, medium, light, 0.0, 0.0)) == pytest.approx(light_total(model, medium, light),
                                                                           rel=1e-6)


@pytest.mark.parametrize("name, light", [("standard-dipole", Light("disk", 1.0, 0.0)),
                                         ("directional-dipole", Light("disk", 1.0, 60.0)),
                                         ("quantized-diffusion", Light("sky", 1.0))])
def test_refining_every_order_changes_little(name, light):
    model = get_model(name)
    fr = Frame(2.5, 10)
    a = exitance_image(model, M, light, fr)
    b = exitance_image(model, M, light, fr, refine=2)
    assert np.max(np.abs(a - b) / b) < 2e-6


def test_fast_orders_stay_close():
    model = get_model("directional-dipole")
    light, fr = Light("disk", 1.0, 45.0), Frame(2.5, 10)
    a = exitance_image(model, M, light, fr)
    assert np.max(np.abs(exitance_image(model, M, light, fr, fast=True) / a - 1)) < 1e-5


def test_directional_image_is_even_in_y_and_leans_forward():
    model = get_model("directional-dipole")
    img = exitance_image(model, M, Light("disk", 1.0, 60.0), Frame(3.0, 12))
    assert np.array_equal(img, img[::-1, :])
    assert img[6, 10] > img[6, 1]  # x > 0 is the forward side (DESIGN §1)


def test_bad_input():
    model = get_model("standard-dipole")
    with pytest.raises(ValueError, match="refine"):
        exitance(model, M, Light("disk", 1.0), 0.0, 0.0, refine=0)
    with pytest.raises(ValueError, match="finite"):
        exitance(model, M, Light("disk", 1.0), np.nan, 0.0)


@pytest.mark.parametrize("name", [n for n in __import__("bssrdf_ref.models", fromlist=["x"]).builtin_model_names()
                                  if get_model(n).directional])
@pytest.mark.parametrize("medium", [M, Medium(1.0, 0.01, g=0.5, eta=1.3)])
def test_every_directional_model_is_radial_at_normal_incidence(name, medium):
    """What the disk light's radial kernel at θi = 0 stands on: a vertical beam on the half-space is
    axially symmetric, so Rd(r cos ψ, r sin ψ; 0) = Rd(r, 0; 0)."""
    model = get_model(name)
    r = np.geomspace(0.05, 8.0, 9)[:, None]
    psi = np.array([0.3, 1.0, 1.9, 2.8])[None, :]
    on_axis = model.rd(medium, r[:, 0], 0.0, 0.0)[:, None]
    assert np.allclose(model.rd(medium, r * np.cos(psi), r * np.sin(psi), 0.0), on_axis, rtol=1e-9, atol=0)


def test_a_directional_model_at_normal_incidence_gets_the_radial_image():
    g = Gaussian(0.3, shift=0.5, directional=True)  # centred on the entry point at θi = 0
    got = exitance(g, M, Light("disk", 1.0, 0.0), PTS_X, PTS_Y)
    assert np.allclose(got, disk_probability(PTS_X, PTS_Y, 0.0, 0.3, 1.0), rtol=1e-9, atol=0)
