"""The tracer in a sphere of radius R (issue 28): the energy balance, the unscattered beam and the
single order against exact results, the half-space as the limit R -> infinity, and the refusals.

The sphere is centred at (0, 0, -R) and the beam enters at the origin (DESIGN §1); its tallies bin
the surface chart of :class:`bssrdf_ref.geometry.Sphere`. False-failure rates are stated per test;
a fixed seed makes each test deterministic.
"""

import math

import numpy as np
import pytest
from scipy import stats

from bssrdf_ref import Medium
from bssrdf_ref.fresnel import fresnel_reflectance
from bssrdf_ref.geometry import Sphere
from bssrdf_ref.models.single_scattering_sphere import sphere_single_total, sphere_strip_averages
from montecarlo import Map2D, PlaneNEE, PlaneStrip, Radial, TallySpec, simulate


def _strip(sphere: Sphere, reach: float = 8.0) -> PlaneStrip:
    """Bins of 0.5 centred on the entry point, out to ``reach`` or the antipode."""
    k = int((min(reach + 0.25, sphere.arc_max) - 0.25) // 0.5)
    return PlaneStrip((-0.25 - 0.5 * k, 0.25 + 0.5 * k, 2 * k + 1), 0.5)


@pytest.mark.parametrize("radius, theta, options", [
    (2.0, 45.0, {}),
    (0.5, 0.0, {}),
    (3.0, 70.0, {"boundary": "split", "absorption": "implicit"}),
])
def test_without_absorption_everything_that_enters_leaves(radius, theta, options):
    """sigma_a = 0: every photon that enters leaves again (escaped + specular = 1 to round-off in
    analog mode); with split boundaries and implicit capture the roulette's balance, booked as
    absorbed, closes it to round-off too."""
    m = Medium(1.0, 0.0, g=0.3, eta=1.3)
    res = simulate(m, theta, 20_000, 3, tallies=TallySpec(plane_strip=_strip(Sphere(radius))),
                   geometry=Sphere(radius), progress=False, **options)
    en = res.energy()
    if not options:
        assert en["absorbed"][0] == 0.0
        assert abs(en["escaped"][0] + en["specular"][0] - 1.0) < 1e-12
    assert abs(en["escaped"][0] + en["absorbed"][0] + en["cut_off"][0] + en["specular"][0] - 1.0) < 1e-12
    assert math.isclose(res.total()[0] + en["unscattered"][0], en["escaped"][0], rel_tol=1e-12)


def test_the_unscattered_beam_is_its_own_total_and_exact():
    """sigma_s = 0: no bin holds anything; the beam crosses the chord L = 2R cos(theta_t) again and
    again at the same angle, so it leaves as T12 T21 e^(-sigma_a L) / (1 - R21 e^(-sigma_a L)).
    |z| <= 4 (false-failure rate 6e-5)."""
    m, radius, theta = Medium(0.0, 0.3, eta=1.4), 2.0, 35.0
    res = simulate(m, theta, 64_000, 5, tallies=TallySpec(plane_strip=_strip(Sphere(radius))),
                   geometry=Sphere(radius), progress=False)
    assert res.total()[0] == 0.0 and not np.any(res.value("plane_strip")[0])
    ci = math.cos(math.radians(theta))
    ct = math.sqrt(1.0 - (1.0 - ci * ci) / m.eta ** 2)
    t12 = 1.0 - float(fresnel_reflectance(ci, m.eta))
    r21 = float(fresnel_reflectance(ct, 1.0 / m.eta))
    a = math.exp(-m.sigma_a * 2.0 * radius * ct)
    want = t12 * (1.0 - r21) * a / (1.0 - r21 * a)
    v, se = res.energy()["unscattered"]
    assert abs(v - want) < 4 * se, (v, want, se)


# (radius, theta_i, eta, g): normal and oblique light, matched and mismatched index
SINGLE_SCENES = [(1.0, 0.0, 1.3, 0.0), (2.0, 45.0, 1.3, 0.0), (4.0, 0.0, 1.0, 0.5), (4.0, 45.0, 1.3, 0.5)]


@pytest.fixture(scope="module")
def single_order_runs():
    out = []
    for radius, theta, eta, g in SINGLE_SCENES:
        m, sp = Medium(0.9, 0.1, g=g, eta=eta), Sphere(radius)
        strip = _strip(sp)
        res = simulate(m, theta, 1_000_000, 11, tallies=TallySpec(plane_strip=strip), geometry=sp, progress=False)
        out.append((m, sp, theta, strip, res))
    return out


def test_the_single_order_is_exact_bin_by_bin(single_order_runs):
    """The tracer's single-order great-circle bins against the exact single scattering of a sphere
    (the refracted beam, the straight chord to the exit point, Fresnel at the exit normal, and the
    internally reflected chords), every bin with a relative error under 10%: pooled chi-square
    below its 1 - 1e-4 quantile and every |z| <= 5 (false-failure rate about 1e-4)."""
    z = []
    for m, sp, theta, strip, res in single_order_runs:
        v, se = res.value("plane_strip", "single")
        want = sphere_strip_averages(m, sp, strip.x.edges, strip.width, theta)
        ok = (se > 0) & (se < 0.1 * np.abs(v))
        z.append((v[ok] - want[ok]) / se[ok])
    z = np.concatenate(z)
    assert len(z) > 40
    assert np.max(np.abs(z)) <= 5.0, np.max(np.abs(z))
    assert np.sum(z * z) < stats.chi2.ppf(1 - 1e-4, len(z)), (np.sum(z * z), len(z))


def test_the_single_order_total_is_exact(single_order_runs):
    """The single-order total (every exit, off the strip too) against the exact escaped fraction:
    |z| <= 4 on each scene (false-failure rate 6e-5 each)."""
    for m, sp, theta, _strip_bins, res in single_order_runs:
        v, se = res.total("single")
        want = sphere_single_total(m, sp, theta, epsrel=1e-7)
        assert abs(v - want) < 4 * se, (sp, theta, v, want, se)


def test_a_large_sphere_is_the_half_space():
    """At R = 1000 mean free paths the great-circle profile is the half-space's plane-of-incidence
    profile (the chart's curvature changes a bin by (x / R)^2 ~ 1e-4 of itself at 8 mfp): two
    independent runs, chi-square of their difference over the bins below 10% relative error under
    its 1 - 1e-4 quantile (false-failure rate 1e-4)."""
    m, theta = Medium(0.8, 0.2, g=0.5, eta=1.3), 45.0
    strip = PlaneStrip((-6.25, 6.25, 25), 0.5)
    tallies = TallySpec(plane_strip=strip, radial=Radial((0.0, 6.0, 12)))
    sphere = simulate(m, theta, 1_500_000, 21, tallies=tallies, geometry=Sphere(1000.0), progress=False)
    plane = simulate(m, theta, 1_500_000, 22, tallies=tallies, progress=False)
    z = []
    for t in ("plane_strip", "radial"):
        (a, sa), (b, sb) = sphere.value(t), plane.value(t)
        ok = (sa < 0.1 * a) & (sb < 0.1 * b)
        z.append((a[ok] - b[ok]) / np.hypot(sa[ok], sb[ok]))
    z = np.concatenate(z)
    assert len(z) > 25
    assert np.sum(z * z) < stats.chi2.ppf(1 - 1e-4, len(z)), (np.sum(z * z), len(z))
    (ta, sea), (tb, seb) = sphere.total(), plane.total()
    assert abs(ta - tb) < 4 * math.hypot(sea, seb)


def test_a_sphere_run_round_trips_through_its_files(tmp_path):
    from montecarlo import Result

    sp = Sphere(3.0)
    res = simulate(Medium(1.0, 0.1, eta=1.3), 45.0, 3200, 1, tallies=TallySpec(plane_strip=_strip(sp)),
                   geometry=sp, progress=False)
    back = Result.load(res.save(tmp_path / "sphere"))
    assert back.geometry == sp
    assert np.array_equal(back.value("plane_strip")[0], res.value("plane_strip")[0])
    assert back.energy() == res.energy()


@pytest.mark.parametrize("tallies, match", [
    (TallySpec(plane_nee=PlaneNEE((-2.25, 2.25, 9))), "tally plane_nee cannot serve a sphere"),
    (TallySpec(plane_strip=PlaneStrip((-8.25, 8.25, 33))), "beyond the sphere R=2's chart"),
    (TallySpec(map2d=Map2D((-7.0, 7.0, 14), (-7.0, 7.0, 14))), "beyond the sphere R=2's chart"),
])
def test_a_tally_a_sphere_cannot_hold_is_refused_in_one_line(tallies, match):
    with pytest.raises(ValueError, match=match) as exc:
        simulate(Medium(1.0, 0.1), 0.0, 3200, 1, tallies=tallies, geometry=Sphere(2.0), progress=False)
    assert "\n" not in str(exc.value)


def test_a_technique_that_cannot_serve_a_sphere_is_refused_in_one_line():
    with pytest.raises(ValueError, match="variance dwivedi cannot serve a sphere") as exc:
        simulate(Medium(1.0, 0.1), 0.0, 3200, 1, geometry=Sphere(2.0), variance="dwivedi", progress=False)
    assert "\n" not in str(exc.value)


@pytest.mark.parametrize("bad", [0.0, -1.0, float("nan"), float("inf")])
def test_a_bad_radius_is_refused(bad):
    with pytest.raises(ValueError, match="radius"):
        Sphere(bad)
