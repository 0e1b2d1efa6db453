"""The lit sphere in the tracer (issue 28): a distant light travelling -z over the sphere's whole
disk (:class:`bssrdf_ref.geometry.Sphere` with ``light="distant"``), each photon entering at its
own point of the lit half (:func:`montecarlo.geometry.sphere_distant_entry`).

The exact checks average the pencil beam's exact results over the disk: a photon entering at
polar angle γ from P meets the sphere at incidence θi = γ, and by the sphere's symmetry its fate
depends on θi alone, so a per-photon total of the lit sphere is ∫_0^1 f(arccos μ) 2μ dμ (the disk
point at radius R sqrt(ξ) has μ = sqrt(1 - ξ)). False-failure rates are stated per test; a fixed
seed makes each test deterministic.
"""

import math

import numpy as np
import pytest
from scipy import stats

from bssrdf_ref import Medium
from bssrdf_ref.fresnel import fresnel_reflectance
from bssrdf_ref.geometry import Sphere
from bssrdf_ref.models.single_scattering_sphere import sphere_single_total
from montecarlo import Map2D, Radial, TallySpec, simulate


def _lit(radius: float) -> Sphere:
    return Sphere(radius, light="distant")


def _disk_average(f, nodes: int = 24) -> float:
    """∫_0^1 f(μ) 2μ dμ by Gauss-Legendre."""
    t, w = np.polynomial.legendre.leggauss(nodes)
    mu = 0.5 * (t + 1.0)
    return float(sum(0.5 * wk * 2.0 * m * f(m) for m, wk in zip(mu, w)))


def _radial(sphere: Sphere, bins: int = 16) -> TallySpec:
    return TallySpec(radial=Radial((0.0, sphere.arc_max, bins)))


def test_without_absorption_everything_that_enters_leaves():
    """σa = 0, analog: escaped + specular = 1 to round-off, nothing absorbed."""
    sp = _lit(2.0)
    res = simulate(Medium(1.0, 0.0, g=0.3, eta=1.3), 0.0, 20_000, 3, tallies=_radial(sp), geometry=sp,
                   progress=False)
    en = res.energy()
    assert en["absorbed"][0] == 0.0
    assert abs(en["escaped"][0] + en["specular"][0] - 1.0) < 1e-12
    assert math.isclose(res.total()[0] + en["unscattered"][0], en["escaped"][0], rel_tol=1e-12)


def test_the_specular_part_is_fresnel_averaged_over_the_disk():
    """Each photon's specular part is F(cos θi, η) at its own entry point: their mean is
    ∫ F(μ, η) 2μ dμ. |z| <= 4 (false-failure rate 6e-5)."""
    m, sp = Medium(1.0, 0.1, eta=1.5), _lit(1.0)
    res = simulate(m, 0.0, 64_000, 4, tallies=_radial(sp), geometry=sp, progress=False)
    want = _disk_average(lambda mu: float(fresnel_reflectance(mu, m.eta)), nodes=64)
    v, se = res.energy()["specular"]
    assert 0.0 < se < 0.02 * v
    assert abs(v - want) < 4 * se, (v, want, se)


def test_the_unscattered_light_is_the_beam_averaged_over_the_disk():
    """σs = 0: no bin holds anything, and the light that crosses unscattered is the pencil beam's
    T12 T21 e^(-σa L) / (1 - R21 e^(-σa L)) (L = 2R cos θt) averaged over the disk. |z| <= 4
    (false-failure rate 6e-5)."""
    m, radius = Medium(0.0, 0.3, eta=1.4), 2.0
    sp = _lit(radius)
    res = simulate(m, 0.0, 64_000, 5, tallies=_radial(sp), geometry=sp, progress=False)
    assert res.total()[0] == 0.0 and not np.any(res.value("radial")[0])

    def beam(ci):
        ct = math.sqrt(1.0 - (1.0 - ci * ci) / m.eta ** 2)
        r21 = float(fresnel_reflectance(ct, 1.0 / m.eta))
        a = math.exp(-m.sigma_a * 2.0 * radius * ct)
        return (1.0 - float(fresnel_reflectance(ci, m.eta))) * (1.0 - r21) * a / (1.0 - r21 * a)

    want = _disk_average(beam, nodes=64)
    v, se = res.energy()["unscattered"]
    assert abs(v - want) < 4 * se, (v, want, se)


def _single_order_check(eta: float, nodes: int) -> None:
    m, sp = Medium(0.9, 0.1, g=0.5, eta=eta), _lit(2.0)
    res = simulate(m, 0.0, 400_000, 6, tallies=_radial(sp), geometry=sp, progress=False)
    v, se = res.total("single")

    def single(mu):
        return sphere_single_total(m, Sphere(2.0), math.degrees(math.acos(min(mu, 1.0))), epsrel=1e-5)

    want = _disk_average(single, nodes=nodes)
    assert abs(want - _disk_average(single, nodes=nodes // 2)) < 0.05 * se
    assert abs(v - want) < 4 * se, (v, want, se)


def test_the_single_order_total_is_the_exact_one_averaged_over_the_disk():
    """The single-order escaped fraction against the exact single scattering of a pencil beam at
    θi = arccos μ (:func:`sphere_single_total`: every exit) averaged over the disk, at η = 1 (where
    the light enters unrefracted); 12 and 6 nodes agree far below the error bar. |z| <= 4
    (false-failure rate 6e-5)."""
    _single_order_check(1.0, 12)


@pytest.mark.slow
def test_the_single_order_total_is_exact_with_refraction():
    """As above at η = 1.3: each photon refracts at its own entry point and the internally reflected
    chords count (24 and 12 nodes; about 2 minutes)."""
    _single_order_check(1.3, 24)


def test_the_exitance_is_symmetric_about_the_light():
    """The scene is symmetric about the z axis, so the map's bin (u, v) and its mirror (v, u) hold
    the same exitance: chi-square of their differences over the pairs of bins off the diagonal
    below its 1 - 1e-4 quantile (false-failure rate 1e-4; the multinomial covariance of two bins
    of one run is negative and makes the test conservative). The map is lit off its centre when
    the light is tilted, which this test would see."""
    m, sp = Medium(0.9, 0.1, g=0.3, eta=1.3), _lit(2.0)
    h = 0.5 * sp.arc_max
    res = simulate(m, 0.0, 300_000, 7, tallies=TallySpec(map2d=Map2D((-h, h, 8), (-h, h, 8))), geometry=sp,
                   progress=False)
    v, se = (np.asarray(a).reshape(8, 8) for a in res.value("map2d"))
    iu = np.triu_indices(8, 1)
    d = (v - v.T)[iu]
    s2 = (se ** 2 + se.T ** 2)[iu]
    assert np.all(s2 > 0)
    chi2 = float(np.sum(d * d / s2))
    assert chi2 < stats.chi2.ppf(1 - 1e-4, len(d)), (chi2, len(d))


@pytest.mark.parametrize("kwargs, theta, eta, needle", [
    ({}, 30.0, 1.3, "theta_i must be 0"),
    ({}, 0.0, 0.8, "eta must be >= 1"),
    ({"variance": "splitting"}, 0.0, 1.3, "cannot serve a sphere R=2 lit by a distant light"),
])
def test_a_lit_sphere_refuses_what_it_cannot_do(kwargs, theta, eta, needle):
    sp = _lit(2.0)
    with pytest.raises(ValueError, match=needle):
        simulate(Medium(1.0, 0.1, eta=eta), theta, 6400, 1, tallies=_radial(sp), geometry=sp, progress=False,
                 **kwargs)


def test_the_light_is_named():
    with pytest.raises(ValueError, match="light must be one of beam, distant"):
        Sphere(1.0, light="sky")
    assert Sphere(1.0, light="distant").to_dict() == {"kind": "sphere", "radius": 1.0, "light": "distant"}
    assert Sphere(1.0).to_dict() == {"kind": "sphere", "radius": 1.0}


def test_render_mc_sphere_is_the_stored_lit_sphere():
    """``render mc --sphere R``'s trace (another seed, fewer photons) against the stored lit-sphere
    reference of the same medium, at the bin centres where its reading is the bin itself:
    chi-square of the differences with both standard errors below its 1 - 1e-4 quantile
    (false-failure rate 1e-4)."""
    from bssrdf_ref import Medium as _Medium
    from montecarlo.cli import render_mc_sphere
    from profiles import lit_spheres

    stored = lit_spheres.load(10.0, "g")
    v_ref, se_ref = stored.exitance("all")
    centres = 0.5 * (stored.edges[1:] + stored.edges[:-1]) / stored.radius
    out = render_mc_sphere(_Medium(**stored.definition["medium"]), stored.radius, centres, 400_000, 11)
    z2 = (out["profile"] - v_ref) ** 2 / (out["stderr"] ** 2 + se_ref ** 2)
    assert np.all(np.isfinite(z2)) and len(z2) == lit_spheres.BINS
    assert float(np.sum(z2)) < stats.chi2.ppf(1 - 1e-4, len(z2)), float(np.sum(z2))
