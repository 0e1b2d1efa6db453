"""Models between two surface points (issue 28, item 4): ``Model.exitance_between`` and
``Model.exitance`` on a sphere.

- On the plane (x_i = 0, n_i = n_o = +z, x_o = (x, y, 0)) the two-point evaluation is ``rd``,
  to 1e-12 relative, for every model that has one (the directional dipole's n_i*, x_v, ω_v and
  μ0 all reduce to the plane's there: the strongest check of its general geometry).
- R -> ∞: on a sphere of radius 1e6 mean free paths every model gives its plane values; the
  radial ones to 1e-6 relative. The directional dipole depends on the exit normal, which tilts
  by ρ/R, so its difference is first order in 1/R: measured |rel| R = 18 mean free paths at
  worst (θi = 80°, x = -2.5, next to where it clamps), held as |rel| R <= 40 at R = 1e6 and 1e7,
  falling tenfold between them.
- The directional dipole's back-lit branch (μ0 = -n_o·ω12 <= 0, the far side of a sphere) is
  finite and positive, and is the branch taken there: it alone depends on the unreduced σt.
- Its degenerate case (x parallel to n_i, the antipode) is finite (n_i* = n_i, a stated choice).
- v -> -v symmetry on the sphere; a plane-only model (a plug-in written against ``rd``) is
  refused on a sphere in one line, and still works on the plane.
"""

import math
import warnings

import numpy as np
import pytest

from bssrdf_ref import Medium
from bssrdf_ref.fresnel import refracted_direction
from bssrdf_ref.geometry import Slab, Sphere
from bssrdf_ref.models import Model, RadialModel, builtin_model_names, get_model
from bssrdf_ref.models.base import beam_entry
from bssrdf_ref.models.standard_dipole import MODEL as STANDARD_DIPOLE

TWO_POINT = [n for n in builtin_model_names() if get_model(n).has_exitance_between]
DD = get_model("directional-dipole")


@pytest.fixture(autouse=True)
def _quiet():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # DomainWarning of media outside a model's claims
        yield


def _plane_points(x, y):
    return np.stack(np.broadcast_arrays(x, y, 0.0), axis=-1)


def test_every_builtin_model_but_single_scattering_has_a_two_point_evaluation():
    """Single scattering is exact in a convex body (issue 28, item 3) and is not approximated at the chord."""
    assert set(builtin_model_names()) - set(TWO_POINT) == {"single-scattering"}


@pytest.mark.parametrize("eta", [1.0, 1.3, 1.5, 0.8])
@pytest.mark.parametrize("theta_i", [0.0, 30.0, 60.0, 85.0])
def test_directional_dipole_on_the_plane_is_rd(theta_i, eta):
    """n_i* = n_o = n_i: the general geometry reproduces the plane code to 1e-12 (clamped zeros as zeros)."""
    m = Medium(1.0, 0.02, g=0.3, eta=eta)
    x, y = np.meshgrid(np.linspace(-16.0, 16.0, 65), np.linspace(-8.0, 8.0, 17))
    xi, ni, wi = beam_entry(theta_i)
    two = DD.exitance_between(m, xi, ni, wi, _plane_points(x, y), ni)
    plane = DD.rd(m, x, y, theta_i)
    assert np.array_equal(two == 0.0, plane == 0.0)
    np.testing.assert_allclose(two, plane, rtol=1e-12, atol=0.0)


@pytest.mark.parametrize("name", TWO_POINT)
@pytest.mark.parametrize("theta_i", [0.0, 45.0])
def test_every_two_point_model_on_the_plane_is_rd(name, theta_i):
    model, m = get_model(name), Medium(1.0, 0.05, eta=1.3)
    x, y = np.meshgrid(np.linspace(-8.0, 8.0, 17), [-2.0, 0.0, 0.5, 3.0])
    xi, ni, wi = beam_entry(theta_i)
    np.testing.assert_allclose(model.exitance_between(m, xi, ni, wi, _plane_points(x, y), ni),
                               model.rd(m, x, y, theta_i), rtol=1e-12, atol=0.0)


def test_a_tilted_plane_is_the_plane():
    """The two-point evaluation depends on the configuration only: the plane scene rotated about
    the y axis by 40° and shifted gives the same values."""
    m, th = Medium(1.0, 0.02, eta=1.3), 45.0
    a = math.radians(40.0)
    rot = np.array([[math.cos(a), 0.0, math.sin(a)], [0.0, 1.0, 0.0], [-math.sin(a), 0.0, math.cos(a)]])
    shift = np.array([0.3, -1.0, 2.0])
    x, y = np.meshgrid(np.linspace(-6.0, 6.0, 13), [-1.0, 0.0, 2.0])
    xi, ni, wi = beam_entry(th)
    for name in ("directional-dipole", "photon-beam-diffusion", "standard-dipole"):
        model = get_model(name)
        moved = model.exitance_between(m, rot @ xi + shift, rot @ ni, rot @ wi, _plane_points(x, y) @ rot.T + shift,
                                       rot @ ni)
        np.testing.assert_allclose(moved, model.rd(m, x, y, th), rtol=1e-9)


@pytest.mark.parametrize("name", [n for n in TWO_POINT if n != "directional-dipole"])
def test_huge_sphere_is_the_plane(name):
    model = get_model(name)
    u, v = np.meshgrid(np.linspace(-8.0, 8.0, 17), [-3.0, 0.0, 1.0])
    for m in (Medium(1.0, 0.05), Medium(0.9, 0.1, eta=1.3)):
        for th in (0.0, 45.0, 80.0):
            np.testing.assert_allclose(model.exitance(m, u, v, th, Sphere(1e6)), model.rd(m, u, v, th), rtol=1e-6)


def test_directional_dipole_converges_to_the_plane_at_first_order_in_one_over_r():
    u, v = np.meshgrid(np.linspace(-8.0, 8.0, 33), [-3.0, 0.0, 1.0])
    worst = {}
    for radius in (1e6, 1e7):
        w = 0.0
        for m in (Medium(1.0, 0.05), Medium(1.0, 0.05, eta=1.3)):
            for th in (0.0, 45.0, 80.0):
                plane = DD.rd(m, u, v, th)
                curved = DD.exitance(m, u, v, th, Sphere(radius))
                assert np.array_equal(curved == 0.0, plane == 0.0)
                on = plane > 0
                w = max(w, float(np.max(np.abs(curved[on] / plane[on] - 1.0))))
        worst[radius] = w
        assert w * radius <= 40.0, (radius, w)
    assert 0.08 <= worst[1e7] / worst[1e6] <= 0.12, worst


@pytest.mark.parametrize("name", TWO_POINT)
def test_mirror_symmetry_v_to_minus_v(name):
    model, m, sphere = get_model(name), Medium(0.9, 0.1, eta=1.3), Sphere(3.0)
    u, v = np.meshgrid(np.linspace(-8.0, 8.0, 13), [0.2, 1.0, 4.0])
    np.testing.assert_allclose(model.exitance(m, u, -v, 45.0, sphere), model.exitance(m, u, v, 45.0, sphere),
                               rtol=1e-13, atol=0.0)


def _far_side(sphere, theta_i, eta):
    """Chart points of the sphere (a grid over the whole surface) and μ0 = -n_o·ω12 there."""
    s = sphere.arc_max
    u, v = np.meshgrid(np.linspace(-s, s, 41), np.linspace(0.0, s, 21))
    keep = np.hypot(u, v) <= s
    u, v = u[keep], v[keep]
    mu0 = -sphere.normal(u, v) @ refracted_direction(theta_i, eta)
    return u, v, mu0


@pytest.mark.parametrize("theta_i", [0.0, 45.0])
@pytest.mark.parametrize("radius", [1.0, 2.0, 4.0])
def test_back_lit_branch_is_finite_and_positive_on_the_far_side(radius, theta_i):
    sphere = Sphere(radius)
    for m in (Medium(0.99, 0.01, eta=1.3), Medium(0.5, 0.5, eta=1.3), Medium(0.9, 0.1)):
        u, v, mu0 = _far_side(sphere, theta_i, m.eta)
        far = mu0 <= 0.0
        assert far.sum() > 100
        e = DD.exitance(m, u, v, theta_i, sphere)
        assert np.all(np.isfinite(e)) and np.all(e[far] > 0.0)


def test_back_lit_branch_is_the_one_taken_on_the_far_side():
    """The back-lit distance d_r² = r² + 1/(3σt)² uses the unreduced σt; the front-lit one only
    reduced quantities. Two media with the same σs' = σs(1 - g) and σa agree where μ0 > 0 and
    differ where μ0 <= 0."""
    a, b = Medium(0.9, 0.1, g=0.0, eta=1.3), Medium(1.8, 0.1, g=0.5, eta=1.3)
    assert a.sigma_s_reduced == b.sigma_s_reduced
    sphere = Sphere(2.0)
    for th in (0.0, 45.0):
        u, v, mu0 = _far_side(sphere, th, 1.3)
        ea, eb = DD.exitance(a, u, v, th, sphere), DD.exitance(b, u, v, th, sphere)
        np.testing.assert_allclose(ea[mu0 > 0], eb[mu0 > 0], rtol=1e-13)
        assert np.all(np.abs(ea[mu0 <= 0] / eb[mu0 <= 0] - 1.0) > 1e-4)


@pytest.mark.parametrize("radius", [1.0, 4.0])
def test_degenerate_case_x_parallel_to_ni_is_finite(radius):
    """At the antipode x = x_o - x_i = -2R n_i: n_i × x = 0, n_i* = n_i (the stated choice)."""
    m, z = Medium(0.9, 0.1, eta=1.3), np.array([0.0, 0.0, 1.0])
    exact = DD.exitance_between(m, np.zeros(3), z, -z, np.array([0.0, 0.0, -2.0 * radius]), -z)
    assert np.isfinite(exact) and exact > 0.0
    sphere = Sphere(radius)
    s = sphere.arc_max
    chart = DD.exitance(m, [s, -s, 0.0], [0.0, 0.0, s], 0.0, sphere)  # the antipode, three ways
    np.testing.assert_allclose(chart, exact, rtol=1e-12)
    near = DD.exitance(m, s * (1.0 - np.geomspace(1e-12, 1e-2, 6)), 0.0, 45.0, sphere)
    assert np.all(np.isfinite(near) & (near > 0.0))


def test_entry_point_itself_is_finite():
    for name in TWO_POINT:
        e = get_model(name).exitance(Medium(1.0, 0.02, eta=1.3), 0.0, 0.0, 30.0, Sphere(2.0))
        assert np.isfinite(e) and e > 0.0, name


class PlaneOnly(Model):
    """A plug-in written against the plane interface alone."""

    name = "plane-only"

    def _rd(self, medium, x, y, theta_i):
        return STANDARD_DIPOLE._rd(medium, x, y, theta_i)


class ChordPlugin(RadialModel):
    name = "chord-plugin"

    def _rd_radial(self, medium, r, theta_i):
        return STANDARD_DIPOLE._rd_radial(medium, r, theta_i)


def test_plane_plugin_works_on_the_plane_and_is_refused_on_a_sphere():
    p, m = PlaneOnly(), Medium(1.0, 0.02)
    x = np.linspace(-4.0, 4.0, 9)
    np.testing.assert_array_equal(p.exitance(m, x, 0.5, 30.0), STANDARD_DIPOLE.rd(m, x, 0.5, 30.0))
    with pytest.warns(UserWarning, match="ignores the slab's thickness"):  # the slab as before: half-space values
        warnings.simplefilter("always")
        np.testing.assert_array_equal(p.exitance(m, x, 0.5, 30.0, Slab(2.0)), STANDARD_DIPOLE.rd(m, x, 0.5, 30.0))
    assert not p.has_exitance_between and not p.supports(Sphere(2.0)) and p.supports(Slab(2.0))
    with pytest.raises(ValueError) as err:
        p.exitance(m, x, 0.0, 30.0, Sphere(2.0))
    msg = str(err.value)
    assert "\n" not in msg and "plane-only" in msg and "sphere R=2" in msg
    with pytest.raises(ValueError, match="^model plane-only has no evaluation between two surface points"):
        p.exitance_between(m, *beam_entry(30.0), [1.0, 0.0, 0.0], [0.0, 0.0, 1.0])


def test_single_scattering_on_a_sphere_is_its_own_exact_result():
    """Single scattering is derived for the sphere (the chord to the exit point and the internally
    reflected chords): its exitance there is the exact module's, not a plane curve at the chord."""
    from bssrdf_ref.models.single_scattering_sphere import sphere_single_exitance

    m, sphere, u = Medium(1.0, 0.02, eta=1.3), Sphere(2.0), np.array([-3.0, 1.0, 4.0])
    model = get_model("single-scattering")
    assert model.derived_for(sphere)
    np.testing.assert_allclose(model.exitance(m, u, 0.0, 30.0, sphere), sphere_single_exitance(m, sphere, u, 0.0, 30.0),
                               rtol=1e-12)


def test_radial_plugin_is_taken_at_the_chord():
    m, sphere = Medium(1.0, 0.02), Sphere(2.0)
    u = np.linspace(0.0, sphere.arc_max, 9)
    chord = np.linalg.norm(sphere.point(u, 0.0), axis=-1)
    np.testing.assert_array_equal(ChordPlugin().exitance(m, u, 0.0, 30.0, sphere),
                                  STANDARD_DIPOLE.rd(m, chord, 0.0, 30.0))


def test_no_half_space_total_on_a_sphere():
    sd, sphere = get_model("standard-dipole"), Sphere(2.0)
    assert sd.has_total and not sd.has_total_on(sphere)
    with pytest.raises(NotImplementedError):
        sd.total_on(Medium(1.0, 0.02), 0.0, sphere)


@pytest.mark.parametrize("args, match", [
    (([0, 0, 0], [0, 0, 2.0], [0, 0, -1.0]), "ni must be a unit vector"),
    (([0, 0, 0], [0, 0, 1.0], [0, 0, 1.0]), "wi must travel into the surface"),
    (([0, 0, np.nan], [0, 0, 1.0], [0, 0, -1.0]), "xi must be one finite 3-vector"),
])
def test_bad_entry_is_a_value_error(args, match):
    with pytest.raises(ValueError, match=match):
        DD.exitance_between(Medium(1.0, 0.02), *args, [1.0, 0.0, 0.0], [0.0, 0.0, 1.0])


def test_bad_exit_is_a_value_error():
    m, entry = Medium(1.0, 0.02), beam_entry(0.0)
    with pytest.raises(ValueError, match="no must hold unit vectors"):
        DD.exitance_between(m, *entry, [1.0, 0.0, 0.0], [0.0, 0.0, 3.0])
    with pytest.raises(ValueError, match="xo must be finite"):
        DD.exitance_between(m, *entry, [1.0, 0.0], [0.0, 0.0, 1.0])
    with pytest.raises(ValueError, match="within the arc length"):
        DD.exitance(m, 7.0, 0.0, 0.0, Sphere(2.0))


def _random_pairs(n: int, seed: int):
    """Entry and exit points on a sphere of radius 3, each entry with its own oblique beam."""
    rng = np.random.default_rng(seed)
    sphere = Sphere(3.0)
    u, v = rng.uniform(-4.0, 4.0, (2, n)), rng.uniform(-6.0, 6.0, (2, n))
    xi, ni = sphere.point(*u), sphere.normal(*u)
    w = rng.normal(size=(n, 3))
    w /= np.linalg.norm(w, axis=1)[:, None]
    w = np.where((np.sum(w * ni, axis=1) < -0.05)[:, None], w, -ni)  # into the surface, else along -n
    return xi, ni, w, sphere.point(*v), sphere.normal(*v)


@pytest.mark.parametrize("name", [n for n in builtin_model_names() if get_model(n).has_exitance_between])
def test_pairs_are_the_calls_one_by_one(name):
    """exitance_pairs over N pairs, each its own entry, is N calls of exitance_between (to 1e-12)."""
    model, m = get_model(name), Medium(1.0, 0.05, g=0.2, eta=1.3)
    xi, ni, wi, xo, no = _random_pairs(60, 3)
    got = model.exitance_pairs(m, xi, ni, wi, xo, no)
    want = np.array([model.exitance_between(m, xi[k], ni[k], wi[k], xo[k], no[k]) for k in range(len(xi))])
    np.testing.assert_allclose(got, want, rtol=1e-12, atol=0.0)
    shared = model.exitance_pairs(m, xi[0], ni[0], wi[0], xo, no)  # one entry broadcast over the exits
    np.testing.assert_allclose(shared, model.exitance_between(m, xi[0], ni[0], wi[0], xo, no), rtol=1e-12, atol=0.0)


def test_pairs_refuse_bad_input():
    xi, ni, wi, xo, no = _random_pairs(4, 5)
    m = Medium(1.0, 0.05)
    with pytest.raises(ValueError, match="wi must travel into the surface"):
        DD.exitance_pairs(m, xi, ni, ni, xo, no)
    with pytest.raises(ValueError, match="no must hold unit vectors"):
        DD.exitance_pairs(m, xi, ni, wi, xo, 2.0 * no)
    with pytest.raises(ValueError, match="broadcast"):
        DD.exitance_pairs(m, xi, ni, wi, xo[:3], no[:3])
