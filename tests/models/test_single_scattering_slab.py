"""Exact first-order scattering in a slab (bssrdf_ref.models.single_scattering_slab, through
SingleScattering.exitance and total_on on a Slab).

Checks: a slab of 1000 mean free paths is the half-space to 1e-9; at η = 1, g = 0 the totals are
van de Hulst's first-order reflection and transmission of a homogeneous slab; at η = 1 the profile
equals a direct adaptive quadrature of the defining integral, and with index mismatch an
adaptive quadrature of the image series built independently (reflected images of the exit point,
the library's Fresnel); the closed-form totals against the plane integral of the profile; the
truncation of the series; energy, signs, symmetry, the floor at the points where the beam meets
a face, and what the index below changes; finite and non-negative for any medium and slab
(property-based).
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st
from scipy import integrate, optimize

from bssrdf_ref import Medium
from bssrdf_ref.fresnel import entry_transmittance, fresnel_reflectance, refracted_direction
from bssrdf_ref.geometry import Slab
from bssrdf_ref.integrate import gauss_panels
from bssrdf_ref.models import single_scattering as ssm
from bssrdf_ref.models import single_scattering_slab as sss

MODEL = ssm.MODEL
SIDES = ("reflect", "transmit")


def hg(cos_t, g):
    return (1.0 - g * g) / (4.0 * math.pi * (1.0 + g * g - 2.0 * g * cos_t) ** 1.5)


def _quad(f, edges, rel=1e-11):
    with warnings.catch_warnings():  # roundoff warnings at the tight request are harmless here
        warnings.simplefilter("ignore", integrate.IntegrationWarning)
        return sum(integrate.quad(f, a, b, epsabs=0.0, epsrel=rel, limit=500)[0] for a, b in zip(edges[:-1], edges[1:]))


def direct_matched(medium, thickness, side, x, y, theta_i):
    """η = 1 everywhere: no reflection, one stretch of beam, one path per scattering point. The
    defining integral ∫_0^{T/c} σs e^{-σt t} p e^{-σt d} μ/d² dt in plain geometry, by scipy."""
    w = refracted_direction(theta_i, 1.0)
    s, c = w[0], -w[2]
    z_exit = 0.0 if side == "reflect" else -thickness

    def f(t):
        v = np.array([x - t * s, y, z_exit + t * c])  # scattering point (ts, 0, -tc) to the exit point
        d = math.sqrt(v @ v)
        return (medium.sigma_s * math.exp(-medium.sigma_t * (t + d)) * hg((s * v[0] - c * v[2]) / d, medium.g)
                * abs(v[2]) / d**3)

    L = thickness / c
    # nearest approach of the beam to the exit point, and the scales around it
    t_near = min(max(s * x + c * (-z_exit), 0.0), L)  # the foot of the perpendicular, clipped to the stretch
    pts = {t_near + k for k in (-1, -0.1, -0.01, -1e-4, 1e-4, 0.01, 0.1, 1)}
    return _quad(f, sorted({0.0, L, *[p for p in pts if 0.0 < p < L]}))


def reflectance(mu, eta):
    return 0.0 if eta == 1.0 else float(fresnel_reflectance(mu, 1.0 / eta))


def image_series(medium, slab, side, x, y, theta_i, eps=1e-13):
    """The image series by adaptive quadrature, built on its own: the beam folded at the faces
    (weights by the library's Fresnel), the exit point reflected in the faces (the opposite one
    first, going back from the exit), every stretch and path integrated by scipy, critical-angle
    crossings found by root finding; terms added until their weights fall below ``eps``."""
    w = refracted_direction(theta_i, medium.eta)
    s, c = w[0], -w[2]
    T, st, g = slab.thickness, medium.sigma_t, medium.g
    eta = {0.0: medium.eta, -T: slab.eta_of_side(medium.eta, "transmit")}
    z_face = 0.0 if side == "reflect" else -T
    planes = [-T, 0.0] if side == "reflect" else [0.0, -T]
    L, total, weight, j = T / c, 0.0, 1.0, 0
    while weight > 0.0 and weight * math.exp(-st * j * L) > eps:
        down = j % 2 == 0
        beam = np.array([s, 0.0, -c if down else c])

        def point(t, j=j, down=down):
            return np.array([t * s, 0.0, -(t * c - j * T) if down else -((j + 1) * T - t * c)])

        m = 0
        while True:
            img, faces = np.array([x, y, z_face]), []
            for k in range(m):
                img[2] = 2.0 * planes[k % 2] - img[2]
                faces.append(eta[planes[k % 2]])
            if any(e == 1.0 for e in faces):
                break

            def geom(t, img=img):
                v = img - point(t)
                d = math.sqrt(v @ v)
                return v / d, d, abs(v[2]) / d

            def f(t, faces=faces, beam=beam, geom=geom, weight=weight):
                om, d, mu = geom(t)
                out = 1.0 - reflectance(mu, eta[z_face])
                for e in faces:
                    out *= reflectance(mu, e)
                return medium.sigma_s * math.exp(-st * (t + d)) * weight * hg(beam @ om, g) * out * mu / d**2

            t0, t1 = j * L, (j + 1) * L
            # d(t)² is quadratic on the stretch: its minimum t* and h = d(t*) from three samples
            tm = 0.5 * (t0 + t1)
            q0, qm, q1 = (geom(t)[1] ** 2 for t in (t0, tm, t1))
            a = 2.0 * (q0 - 2.0 * qm + q1) / (t1 - t0) ** 2  # d² = a (t - t*)² + h²
            t_star = tm - (q1 - q0) / (2.0 * a * (t1 - t0))
            h = math.sqrt(max(qm - a * (tm - t_star) ** 2, 1e-300))
            grid = np.linspace(t0, t1, 161)
            pts = set()
            for e in {eta[z_face], *faces}:
                if e > 1.0:
                    mc = math.sqrt(1.0 - 1.0 / e**2)
                    val = [geom(t)[2] - mc for t in grid]
                    for a, b, va, vb in zip(grid[:-1], grid[1:], val[:-1], val[1:]):
                        if va * vb < 0.0:
                            pts.add(optimize.brentq(lambda t, mc=mc: geom(t)[2] - mc, a, b, xtol=1e-300, rtol=1e-15))
            # in φ, t = t* + h tan φ: the 1/d² peak spread over φ (as the half-space's reference does);
            # next to a critical crossing φ_c, φ = φ_c ± v² (the Fresnel factors go as √|φ - φ_c|)
            lo, hi = math.atan((t0 - t_star) / h), math.atan((t1 - t_star) / h)
            crossings = {math.atan((p - t_star) / h) for p in pts if t0 < p < t1}
            scales = [t_star + q * k / st for k in (1e-3, 0.01, 0.1, 0.3, 1, 3, 10, 30) for q in (-1, 1)]
            scales += [t + k / st for t in (t0, *pts) for k in (1e-3, 0.01, 0.1, 1, 3, 10)]
            cuts = {math.atan((t - t_star) / h) for t in scales} | set(np.linspace(-1.5, 1.5, 13))
            edges = sorted({lo, hi, *crossings, *[v for v in cuts if lo < v < hi]})

            def f_phi(ph, f=f, t_star=t_star, h=h):
                return f(t_star + h * math.tan(ph)) * h / math.cos(ph) ** 2

            for a, b in zip(edges[:-1], edges[1:]):
                if a in crossings or b in crossings:
                    c0, sgn = (a, 1.0) if a in crossings else (b, -1.0)
                    total += _quad(lambda v, c0=c0, sgn=sgn: 2.0 * v * f_phi(c0 + sgn * v * v),
                                   [0.0, math.sqrt(0.5 * (b - a)), math.sqrt(b - a)], rel=1e-10)
                else:
                    total += _quad(f_phi, [a, b], rel=1e-10)
            if m >= 1 and math.exp(-st * m * T) < eps:
                break
            m += 1
        weight *= reflectance(c, eta[-T] if down else eta[0.0])
        j += 1
    return total


def plane_integral(medium, slab, side, theta_i, centre, r_panels, order, az):
    """∫ exitance dA in polar coordinates about (centre, 0) (the point where the exitance is
    singular), panels growing geometrically out to 40 free paths 1/σt; y -> -y symmetric."""
    ell = 1.0 / medium.sigma_t
    r, wr = gauss_panels(np.concatenate([[0.0], np.geomspace(1e-7 * ell, 40.0 * ell, r_panels)]), order)
    phi, wphi = gauss_panels(np.linspace(0.0, math.pi, az[0] + 1), az[1])
    X = centre + r[None, :] * np.cos(phi)[:, None]
    Y = r[None, :] * np.sin(phi)[:, None]
    v = MODEL.exitance(medium, X, Y, theta_i, slab, side)
    return float(2.0 * np.sum(wphi[:, None] * wr[None, :] * r[None, :] * v))


def test_flags():
    assert MODEL.geometries == ("halfspace", "slab", "sphere") and MODEL.derived_for(Slab(1.0))
    assert MODEL.supports(Slab(1.0), "transmit") and MODEL.has_total_on(Slab(1.0))


HALF_MEDIA = [Medium(1.0, 0.1), Medium(1.0, 0.1, 0.9, 1.3), Medium(2.0, 0.5, -0.3, 1.5), Medium(1.0, 0.3, 0.5, 0.8)]


@pytest.mark.parametrize("theta_i", [0.0, 45.0, 80.0])
def test_a_slab_of_1000_mean_free_paths_is_the_halfspace(theta_i):
    x = np.concatenate([np.linspace(-8, 8, 17), [1e-9, 1e-4, 30.0]])
    y = np.concatenate([np.full(17, 0.3), [0.0, 0.0, 2.0]])
    for m in HALF_MEDIA:
        for eb in (None, 1.0, 1.6):
            slab = Slab(1000.0 / m.sigma_t, eb)
            np.testing.assert_allclose(MODEL.exitance(m, x, y, theta_i, slab), MODEL.rd(m, x, y, theta_i),
                                       rtol=1e-9, atol=0)
            assert MODEL.total_on(m, theta_i, slab) == pytest.approx(MODEL.total(m, theta_i), rel=1e-9)


def _van_de_hulst(albedo, tau, mu0):
    """First-order reflection and transmission (flux) of a homogeneous slab of optical thickness τ,
    isotropic scattering, collimated light at μ0 (van de Hulst 1980, Vol. 1; Chandrasekhar 1960):
    R1 = 2 ∫ R1(μ, μ0) μ dμ with R1(μ, μ0) = ω/(4(μ + μ0)) (1 - e^{-τ(1/μ + 1/μ0)}), and
    T1 = 2 ∫ T1(μ, μ0) μ dμ with T1(μ, μ0) = ω/(4(μ - μ0)) (e^{-τ/μ} - e^{-τ/μ0})."""
    R = 0.5 * albedo * _quad(lambda mu: mu / (mu + mu0) * -math.expm1(-tau * (1 / mu + 1 / mu0)), [0.0, mu0, 1.0])

    def t_fn(mu):
        if abs(mu - mu0) < 1e-9 * mu0:
            return tau / mu0 * math.exp(-tau / mu0) * mu
        return mu / (mu - mu0) * (math.exp(-tau / mu) - math.exp(-tau / mu0))

    T = 0.5 * albedo * _quad(t_fn, sorted({0.0, mu0, 1.0}))
    return R, T


@pytest.mark.parametrize("theta_i", [0.0, 30.0, 60.0, 85.0])
def test_matched_isotropic_totals_are_van_de_hulst_s(theta_i):
    mu0 = math.cos(math.radians(theta_i))
    for albedo in (0.3, 0.99, 1.0):
        m = Medium(albedo, 1.0 - albedo)
        for tau in (0.05, 0.5, 2.0, 10.0):
            R, T = _van_de_hulst(albedo, tau, mu0)
            assert MODEL.total_on(m, theta_i, Slab(tau), "reflect") == pytest.approx(R, rel=1e-9)
            assert MODEL.total_on(m, theta_i, Slab(tau), "transmit") == pytest.approx(T, rel=1e-9)


MATCHED = [  # (sigma_s, sigma_a, g, T, theta_i, x, y)
    (1.0, 0.1, 0.0, 2.0, 0.0, 0.7, 0.0),
    (1.0, 0.1, 0.9, 0.5, 0.0, 1e-4, 2e-4),
    (1.0, 0.0, -0.5, 1.0, 45.0, 3.0, 2.0),
    (1.0, 0.1, 0.95, 2.0, 45.0, 2.1, 0.05),
    (2.0, 0.5, 0.0, 3.0, 60.0, -1.0, 0.3),
    (1.0, 0.01, 0.5, 0.2, 89.0, 9.2, 1.9),
]


@pytest.mark.parametrize("case", MATCHED)
def test_matched_against_the_defining_integral(case):
    ss, sa, g, T, th, x, y = case
    m = Medium(ss, sa, g, 1.0)
    for side in SIDES:
        want = direct_matched(m, T, side, x, y, th)
        assert float(MODEL.exitance(m, x, y, th, Slab(T), side)) == pytest.approx(want, rel=1e-7), side


MISMATCHED = [  # (sigma_s, sigma_a, g, eta, T, eta_below, theta_i, x, y)
    (1.0, 0.1, 0.0, 1.3, 2.0, None, 0.0, 0.7, 0.0),
    (1.0, 0.1, 0.5, 1.3, 1.0, None, 0.0, 0.3, 0.2),
    (1.0, 0.1, 0.9, 1.5, 2.0, 1.0, 45.0, 2.0, 0.5),
    (1.0, 0.05, 0.0, 1.0, 1.0, 1.5, 30.0, 0.4, 0.1),
    (1.0, 0.1, 0.0, 1.5, 3.0, 1.3, 80.0, 4.0, -1.0),
    (1.0, 0.2, -0.3, 0.8, 1.5, 1.5, 20.0, -0.5, 0.5),
    # 2e-5 from where the reflected beam meets the top face at grazing incidence: the exit-critical
    # crossings of that stretch lie 5e-4 apart (a near-double root), 1e-5 from the foot t*
    (1.0, 0.1, 0.0, 1.3, 8.0 / 1.1, None, 80.0, 16.87976968053315, 1.909519225521319e-05),
]


@pytest.mark.parametrize("case", MISMATCHED)
def test_mismatched_against_an_independent_image_series(case):
    ss, sa, g, eta, T, eb, th, x, y = case
    m, slab = Medium(ss, sa, g, eta), Slab(T, eb)
    t12 = entry_transmittance(th, eta)
    for side in SIDES:
        want = t12 * image_series(m, slab, side, x, y, th)
        assert float(MODEL.exitance(m, x, y, th, slab, side)) == pytest.approx(want, rel=1e-7), side


@pytest.mark.parametrize("medium, thickness, eta_below", [
    (Medium(1.0, 0.1, 0.0, 1.0), 2.0, None),
    (Medium(1.0, 0.1, 0.5, 1.3), 1.0, None),
    (Medium(1.0, 0.05, 0.0, 1.3), 1.0, 1.5),
    (Medium(1.0, 0.01, 0.9, 1.5), 0.5, 1.0),
])
def test_total_equals_the_plane_integral_of_the_profile_at_normal_incidence(medium, thickness, eta_below):
    slab = Slab(thickness, eta_below)
    ell = 1.0 / medium.sigma_t  # radially symmetric: 2π ∫ E r dr, out to 40 free paths (e^-40 beyond)
    r, wr = gauss_panels(np.concatenate([[0.0], np.geomspace(1e-9 * ell, 40.0 * ell, 200)]), 16)
    for side in SIDES:
        num = 2.0 * math.pi * float(np.sum(wr * r * MODEL.exitance(medium, r, 0.0, 0.0, slab, side)))
        assert num == pytest.approx(MODEL.total_on(medium, 0.0, slab, side), rel=1e-6), side


def test_total_equals_the_plane_integral_of_the_profile_at_oblique_incidence():
    """About the point where the exitance is singular: the entry point on the top face, the beam's
    exit on the bottom. With mismatch the reflected beam meets the faces further on, off the
    centre of the polar grid; there (σt T = 3, so it is weak) 1e-5."""
    th = 45.0
    for m, slab, rel in ((Medium(1.0, 0.1, 0.9, 1.0), Slab(2.0), 1e-6),
                         (Medium(1.0, 0.1, 0.0, 1.3), Slab(3.0, 1.5), 1e-5)):
        w = refracted_direction(th, m.eta)
        exit_x = slab.thickness * w[0] / -w[2]
        for side, centre in (("reflect", 0.0), ("transmit", exit_x)):
            num = plane_integral(m, slab, side, th, centre=centre, r_panels=60, order=12, az=(6, 8))
            assert num == pytest.approx(MODEL.total_on(m, th, slab, side), rel=rel), side


def test_truncation_leaves_out_at_most_the_tolerance():
    """The series with a bound of 1e-14 instead of 1e-9 on what it leaves out: every value moves by
    at most 1e-9, and it takes more terms. The cut is live: with a bound of 1e-3 some value moves by
    more than 1e-9 (measured: 2e-6; the bound is about 1000 times what it leaves out)."""
    x = np.array([1e-6, 0.3, 1.0, 3.0, -2.0, 8.0, 20.0])
    y = np.array([0.0, 0.1, 0.0, 1.0, 0.5, 0.0, 3.0])
    more_terms, loose_moved = 0, 0.0
    for m, slab, th in ((Medium(1.0, 0.1, 0.5, 1.3), Slab(1.0), 0.0),
                        (Medium(1.0, 0.05, 0.0, 1.3), Slab(0.5, 1.5), 60.0),
                        (Medium(1.0, 0.01, 0.9, 1.5), Slab(2.0, 1.0), 45.0)):
        for side in SIDES:
            a, na = sss.slab_first_order_exitance(m, slab, side, x, y, th, counts=True)
            b, nb = sss.slab_first_order_exitance(m, slab, side, x, y, th, tol=1e-14, counts=True)
            np.testing.assert_allclose(a, b, rtol=1e-9, atol=0)
            assert np.all(nb >= na)
            more_terms += int(np.sum(nb > na))
            loose = sss.slab_first_order_exitance(m, slab, side, x, y, th, tol=1e-3)
            loose_moved = max(loose_moved, float(np.max(np.abs(loose - b) / np.where(b > 0, b, 1.0))))
    assert more_terms > 10 and loose_moved > 1e-9


def test_the_documented_term_counts():
    """The module docstring's segments and paths per point on the profile |x| <= 16 at normal incidence."""
    x = np.linspace(-16, 16, 321)
    for m, slab, segments, paths in ((Medium(1.0, 0.01, 0.9, 1.3), Slab(0.5, 1.5), (7, 23), (5, 222)),
                                     (Medium(1.0, 0.01, 0.0, 1.3), Slab(2.0), (4, 6), (1, 23)),
                                     (Medium(1.0, 0.01), Slab(2.0), (1, 1), (0, 0))):
        n = np.concatenate([sss.slab_first_order_exitance(m, slab, side, x, 0.0, 0.0, counts=True)[1]
                            for side in SIDES])
        assert (n[:, 0].min(), n[:, 0].max()) == segments and (n[:, 1].min(), n[:, 1].max()) == paths


def test_quadrature_convergence_doubling_order():
    fine = ssm.SingleScattering(order=32)
    rng = np.random.default_rng(4)
    x, y = rng.uniform(-6, 6, 40), rng.uniform(-3, 3, 40)
    for m, slab, th in ((Medium(1.0, 0.1, 0.9, 1.3), Slab(1.0), 45.0),
                        (Medium(1.0, 0.02, 0.0, 1.5), Slab(0.5, 1.0), 80.0)):
        for side in SIDES:
            a, b = MODEL.exitance(m, x, y, th, slab, side), fine.exitance(m, x, y, th, slab, side)
            mask = b > 1e-250
            np.testing.assert_allclose(a[mask], b[mask], rtol=1e-6)


@pytest.mark.parametrize("theta_i", [0.0, 45.0, 89.0])
def test_finite_nonnegative_everywhere_and_the_floor_where_the_beam_meets_a_face(theta_i):
    for m, slab in ((Medium(1.0, 0.1, 0.9, 1.3), Slab(1.0)), (Medium(1.0, 0.0, 0.0, 1.5), Slab(0.3, 1.0)),
                    (Medium(1.0, 0.5, -0.5, 0.8), Slab(2.0, 1.5))):
        if entry_transmittance(theta_i, m.eta) == 0.0:  # η < 1 past the critical angle: no light enters
            assert np.all(MODEL.exitance(m, [0.0, 1.0], 0.0, theta_i, slab, "transmit") == 0.0)
            continue
        w = refracted_direction(theta_i, m.eta)
        step = slab.thickness * w[0] / -w[2]
        hits = step * np.arange(0, 4)
        x = np.concatenate([np.linspace(-10, 10, 21), hits, hits + 1e-12, hits - 1e-3])
        X, Y = np.meshgrid(x, [0.0, 1e-9, 0.5])
        for side in SIDES:
            v = MODEL.exitance(m, X, Y, theta_i, slab, side)
            assert np.all(np.isfinite(v)) and np.all(v >= 0.0)
        # the beam leaves the bottom at x = step: finite there, the value at the floor's distance
        # on one side (which side, the rounding of step decides; the two differ at oblique incidence)
        r0 = ssm.R_FLOOR / m.sigma_t
        at, plus, minus = MODEL.exitance(m, [step, step + r0, step - r0], 0.0, theta_i, slab, "transmit")
        assert at > 0 and (at == pytest.approx(plus, rel=1e-6) or at == pytest.approx(minus, rel=1e-6))


def test_y_symmetry_and_radial_symmetry_at_normal_incidence():
    rng = np.random.default_rng(2)
    x, y = rng.uniform(-6, 6, 50), rng.uniform(0, 4, 50)
    m, slab = Medium(1.0, 0.05, 0.7, 1.4), Slab(1.5, 1.2)
    for side in SIDES:
        np.testing.assert_array_equal(MODEL.exitance(m, x, y, 50.0, slab, side),
                                      MODEL.exitance(m, x, -y, 50.0, slab, side))
        r = np.geomspace(1e-5, 8, 20)
        ref = MODEL.exitance(m, r, 0.0, 0.0, slab, side)
        for phi in (0.4, 2.0, math.pi):
            np.testing.assert_allclose(MODEL.exitance(m, r * math.cos(phi), r * math.sin(phi), 0.0, slab, side), ref,
                                       rtol=1e-9)


def test_energy_what_leaves_is_at_most_what_is_scattered_once():
    """R1 + T1 <= T12 α Σ_j W_j (e^{-σt jL} - e^{-σt (j+1) L}): every once-scattered photon at most
    leaves once; equality would need no absorption after the scattering and no trapping."""
    for th in (0.0, 60.0):
        for m, slab in ((Medium(1.0, 0.0, 0.0, 1.0), Slab(1.0)), (Medium(1.0, 0.1, 0.9, 1.5), Slab(0.5)),
                        (Medium(1.0, 0.0, 0.5, 1.3), Slab(2.0, 1.6))):
            w = refracted_direction(th, m.eta)
            c = -w[2]
            L = slab.thickness / c
            rb, rt = reflectance(c, slab.eta_of_side(m.eta, "transmit")), reflectance(c, m.eta)
            q = rb * rt * math.exp(-2 * m.sigma_t * L)
            once = -math.expm1(-m.sigma_t * L) * (1 + rb * math.exp(-m.sigma_t * L)) / (1 - q)
            out = sum(MODEL.total_on(m, th, slab, s) for s in SIDES)
            assert 0.0 < out <= entry_transmittance(th, m.eta) * m.albedo * once


def test_the_index_below():
    m = Medium(1.0, 0.05, 0.5, 1.3)
    x = np.array([0.0, 0.4, 2.0, 6.0])
    for side in SIDES:
        assert np.array_equal(MODEL.exitance(m, x, 0.1, 30.0, Slab(1.0, 1.3), side),
                              MODEL.exitance(m, x, 0.1, 30.0, Slab(1.0), side))
    # more index mismatch below: less transmitted, more reflected back up
    R = [MODEL.total_on(m, 30.0, Slab(1.0, eb), "reflect") for eb in (1.0, 1.3, 1.6, 2.0)]
    T = [MODEL.total_on(m, 30.0, Slab(1.0, eb), "transmit") for eb in (1.0, 1.3, 1.6, 2.0)]
    assert np.all(np.diff(R) > 0) and np.all(np.diff(T) < 0)
    # a far bottom face: the reflectance does not see it
    far = [MODEL.exitance(m, x, 0.1, 30.0, Slab(1000.0, eb)) for eb in (1.0, 2.0)]
    np.testing.assert_allclose(far[0], far[1], rtol=1e-12)


@settings(max_examples=25, deadline=None)
@given(ss=st.floats(1e-3, 1e2), albedo=st.floats(1e-3, 1.0), g=st.floats(-0.9, 0.95), eta=st.floats(0.7, 2.0),
       mfp=st.floats(0.05, 50.0), eta_below=st.one_of(st.none(), st.floats(0.7, 2.0)), theta=st.floats(0.0, 89.9),
       xy=st.lists(st.floats(-30.0, 30.0), min_size=2, max_size=2))
def test_finite_and_non_negative_for_any_slab(ss, albedo, g, eta, mfp, eta_below, theta, xy):
    m = Medium(sigma_s=ss, sigma_a=ss * (1.0 / albedo - 1.0), g=g, eta=eta)
    slab = Slab(mfp / m.sigma_t, eta_below)
    scale = 1.0 / m.sigma_t
    x = np.array([xy[0], xy[0] * 1e-6, 0.0]) * scale
    y = np.array([xy[1], xy[1] * 1e-6, 0.0]) * scale
    for side in SIDES:
        v = MODEL.exitance(m, x, y, theta, slab, side)
        assert np.all(np.isfinite(v)) and np.all(v >= 0.0), (side, v)
        total = MODEL.total_on(m, theta, slab, side)
        assert math.isfinite(total) and 0.0 <= total <= 1.0


@pytest.mark.slow
def test_accuracy_over_a_grid_of_slabs():
    """The module docstring's measurement: 110 points over θi, η, the index below, g and σt T
    (a seeded third of the grid), anywhere, near the entry point and near where the beam meets a
    face; every one within 5e-7 of the adaptive image series (measured: <= 1.9e-7). The reference
    is the slow part: 4 min on the project's 2-core machine when idle, 23 min under load."""
    import itertools

    rng = np.random.default_rng(5)
    worst, n = 0.0, 0
    for th, eta, eb, g, tau in itertools.product((0.0, 45.0, 80.0), (1.0, 1.3, 1.5), (None, 1.0, 1.5), (0.0, 0.9),
                                                 (0.5, 2.0, 8.0)):
        if rng.uniform() > 0.35:
            continue
        m = Medium(1.0, 0.1, g, eta)
        slab = Slab(tau / m.sigma_t, eb)
        sin_t = math.sin(math.radians(th)) / eta
        step = slab.thickness * sin_t / math.sqrt(1.0 - sin_t * sin_t)
        for side in SIDES:
            kind = rng.integers(3)
            if kind == 0:
                x, y = rng.uniform(-8, 8), rng.uniform(-3, 3)
            elif kind == 1:
                x, y = 10 ** rng.uniform(-6, 0), 0.0
            else:
                x, y = step * (1 if side == "transmit" else 2) + 10 ** rng.uniform(-5, -1), 10 ** rng.uniform(-5, -1)
            got = float(sss.slab_first_order_exitance(m, slab, side, x, y, th))
            want = image_series(m, slab, side, x, y, th)
            worst = max(worst, abs(got / want - 1.0) if want > 0 else abs(got))
            n += 1
    assert n == 110 and worst <= 5e-7, worst

