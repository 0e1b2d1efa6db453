"""The sphere's bin areas (bssrdf_ref.geometry.Sphere): the whole sphere is 4πR², and at huge R an
annulus of arc lengths [r0, r1] is the plane's π(r1² - r0²) (no cancellation in cos(r0/R) - cos(r1/R))."""

import math

import numpy as np

from bssrdf_ref.geometry import Sphere


def test_annulus_areas_add_up_to_the_sphere():
    s = Sphere(2.0)
    edges = np.linspace(0.0, s.arc_max, 9)
    assert math.isclose(float(np.sum(s.annulus_area(edges[:-1], edges[1:]))), 4.0 * math.pi * 4.0, rel_tol=1e-14)


def test_annulus_area_at_huge_radius_is_the_planes():
    r0, r1 = np.array([0.0, 0.5, 6.7]), np.array([0.5, 1.0, 8.0])
    np.testing.assert_allclose(Sphere(1e6).annulus_area(r0, r1), math.pi * (r1 ** 2 - r0 ** 2), rtol=1e-9)
