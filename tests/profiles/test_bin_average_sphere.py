"""Bin averages on the sphere's chart bins (issue 28, item 2): avg = ∫ f J du dv / ∫ J du dv.

- A constant averages to itself on strips, annuli and map cells (to its estimated error).
- The area element is right: the annulus average of cos γ (γ = ρ/R, the polar angle from the
  entry point) is (cos γ0 + cos γ1)/2 exactly (∫ cos γ sin γ dγ / ∫ sin γ dγ); a strip bin and a
  map cell agree with a dense tensor Gauss-Legendre rule of f·J over the sphere's cell area.
- R = 1e6: the sphere's strip averages of a model are the plane's (profiles.bin_average.bin_averages),
  and the annulus average of 1/ρ is the plane's 2(ρ1 - ρ0)/(ρ1² - ρ0²).
- The strip and the map cells over the same rectangle agree (two code paths, one quantity).
- Bins reaching past the antipode (ρ > πR) never ask the model for points off the sphere; a bin
  wholly beyond is a ValueError.
"""

import math
import warnings

import numpy as np
import pytest

from bssrdf_ref import Medium
from bssrdf_ref.geometry import Sphere
from bssrdf_ref.models import get_model
from profiles.bin_average import (RTOL, bin_averages, sphere_annulus_averages, sphere_cell_averages,
                                  sphere_strip_averages)


def _const(c):
    return lambda u, v: np.full(np.broadcast(u, v).shape, c)


@pytest.mark.parametrize("radius", [1.0, 3.0, 1e6])
def test_a_constant_averages_to_itself(radius):
    s = Sphere(radius)
    rmax = min(s.arc_max, 8.0)
    strip = sphere_strip_averages(_const(2.5), s, np.linspace(-rmax, rmax, 9), 0.25)
    ann = sphere_annulus_averages(_const(2.5), s, np.linspace(0.0, rmax, 7))
    cell = sphere_cell_averages(_const(2.5), s, np.linspace(-rmax, rmax, 5), np.linspace(-0.7 * rmax, 0.7 * rmax, 4))
    for res in (strip, ann, cell):
        err = np.abs(res.values - 2.5)
        assert np.all(err <= res.errors + 1e-12) and np.all(err <= RTOL * 2.5) and res.converged.all()


@pytest.mark.parametrize("radius", [0.7, 2.0])
def test_annulus_average_of_cos_gamma_is_exact(radius):
    """The area element J = sin γ/γ: the mean of cos γ over γ in [γ0, γ1] is (cos γ0 + cos γ1)/2."""
    s = Sphere(radius)
    edges = np.linspace(0.0, s.arc_max, 8)
    f = lambda u, v: np.cos(np.hypot(u, v) / radius)  # noqa: E731
    res = sphere_annulus_averages(f, s, edges, rtol=1e-9)
    g = edges / radius
    exact = 0.5 * (np.cos(g[:-1]) + np.cos(g[1:]))
    np.testing.assert_allclose(res.values, exact, rtol=1e-8, atol=1e-9)


def _dense(f, s, u0, u1, v0, v1, n=400):
    t, w = np.polynomial.legendre.leggauss(n)
    u = u0 + (u1 - u0) * 0.5 * (t + 1.0)
    v = v0 + (v1 - v0) * 0.5 * (t + 1.0)
    uu, vv = np.meshgrid(u, v, indexing="ij")
    integral = np.einsum("ij,i,j->", f(uu, vv) * s.jacobian(uu, vv), w, w) * 0.25 * (u1 - u0) * (v1 - v0)
    return integral / float(s.cell_area(u0, u1, v0, v1))


def test_strip_and_cell_match_a_dense_rule_of_a_smooth_function():
    s = Sphere(1.5)
    f = lambda u, v: np.exp(-0.3 * (u - 0.5) ** 2 - 0.2 * v * v) * (1.0 + 0.1 * u)  # noqa: E731
    strip = sphere_strip_averages(f, s, np.array([-3.0, -1.0, 0.5, 2.0, 4.0]), 0.4, rtol=1e-10)
    for k, (a, b) in enumerate([(-3.0, -1.0), (-1.0, 0.5), (0.5, 2.0), (2.0, 4.0)]):
        assert strip.values[k] == pytest.approx(_dense(f, s, a, b, -0.4, 0.4), rel=1e-9)
    cell = sphere_cell_averages(f, s, [-1.0, 0.7, 3.0], [-2.0, -0.3, 1.1], rtol=1e-10)
    for i, (a, b) in enumerate([(-1.0, 0.7), (0.7, 3.0)]):
        for j, (c, d) in enumerate([(-2.0, -0.3), (-0.3, 1.1)]):
            assert cell.values[i, j] == pytest.approx(_dense(f, s, a, b, c, d), rel=1e-9)


@pytest.mark.parametrize("name, theta_i", [("standard-dipole", 0.0), ("directional-dipole", 45.0),
                                           ("burley", 45.0)])
def test_huge_sphere_strip_averages_are_the_planes(name, theta_i):
    model, m = get_model(name), Medium(1.0, 0.02, eta=1.3)
    edges, half = np.linspace(-8.0, 8.0, 33), 0.25
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        plane = bin_averages(lambda x, y: model.rd(m, x, y, theta_i), edges, half)
        sphere = sphere_strip_averages(lambda u, v: model.exitance(m, u, v, theta_i, Sphere(1e6)), Sphere(1e6),
                                       edges, half)
    # the radial models differ by 2e-11 point by point, the directional dipole by <= 2e-5 (first order in 1/R)
    np.testing.assert_allclose(sphere.values, plane.values, rtol=1e-6 if name != "directional-dipole" else 4e-5)


def test_huge_sphere_annulus_average_of_inverse_rho_is_the_planes():
    edges = np.array([0.0, 0.5, 1.0, 4.0, 8.0])
    res = sphere_annulus_averages(lambda u, v: 1.0 / np.hypot(u, v), Sphere(1e6), edges)
    exact = 2.0 * np.diff(edges) / np.diff(edges ** 2)
    np.testing.assert_allclose(res.values, exact, rtol=RTOL)


def test_strip_and_cells_over_the_same_rectangle_agree():
    s, m = Sphere(2.0), Medium(0.9, 0.1, eta=1.3)
    dd = get_model("directional-dipole")
    f = lambda u, v: dd.exitance(m, u, v, 45.0, s)  # noqa: E731
    edges = np.array([-3.0, -1.0, 0.0, 0.5, 2.0, 5.0])
    strip = sphere_strip_averages(f, s, edges, 0.5, rtol=1e-6)
    cell = sphere_cell_averages(f, s, edges, [-0.5, 0.5], rtol=1e-6)
    np.testing.assert_allclose(cell.values[:, 0], strip.values, rtol=1e-5)


def test_bins_past_the_antipode():
    s = Sphere(1.0)
    dd, m = get_model("directional-dipole"), Medium(0.9, 0.1)
    seen = []

    def f(u, v):
        seen.append(float(np.max(np.hypot(u, v))))
        return dd.exitance(m, u, v, 0.0, s)  # raises for a point off the sphere

    res = sphere_strip_averages(f, s, np.array([2.5, 3.0, math.pi]), 0.3)  # corners of the last bin past πR
    assert np.all(np.isfinite(res.values) & (res.values > 0)) and max(seen) <= s.arc_max * (1 + 1e-12)
    with pytest.raises(ValueError, match="within the arc length"):
        sphere_annulus_averages(_const(1.0), s, np.array([3.5, 4.0]))


def test_map_stderr_shape_is_checked():
    with pytest.raises(ValueError, match="one value per map cell"):
        sphere_cell_averages(_const(1.0), Sphere(1.0), [0.0, 1.0], [0.0, 1.0], stderr=np.ones(3))
