"""Slab totals by adding-doubling (bssrdf_ref.adding_doubling.slab_totals) against exact physics.

A published benchmark (van de Hulst 1980), energy conservation without absorption, the exact first
order of a finite slab with Fresnel faces (computed here independently, by a direction integral),
the closed-form unscattered light, the half-space limit, and error estimates that cover the
difference to a much finer rule. Every quantity is a fraction of the incident power.
"""

import math
import sys

import numpy as np
import pytest
from scipy import integrate

from bssrdf_ref import Medium
from bssrdf_ref import adding_doubling as ad
from bssrdf_ref.adding_doubling import SLAB_BENCHMARK_MEDIA, ConvergenceError, adding_doubling_total, \
    quadrature_rule, slab_quadrature_rule, slab_totals, unscattered_slab
from bssrdf_ref.fresnel import fresnel_reflectance, refracted_cos


@pytest.fixture(scope="module")
def iad():
    return pytest.importorskip("iadpython")


def _sum(s):
    return s.specular + s.R + s.T + s.unscattered_R + s.unscattered_T


# ---- independent references ---------------------------------------------------------------
def _classical_first_order(albedo: float, b: float, mu0: float) -> tuple[float, float]:
    """First-order R1, T1 of an isotropic slab of optical thickness b, matched index (Chandrasekhar
    1960 §; van de Hulst 1980): R1 = (α/2) ∫ μ/(μ + μ0) (1 - e^(-b/μ0 - b/μ)) dμ,
    T1 = (α/2) ∫ μ/(μ - μ0) (e^(-b/μ) - e^(-b/μ0)) dμ over μ in (0, 1)."""
    r = integrate.quad(lambda m: m / (m + mu0) * -math.expm1(-b / mu0 - b / m), 0.0, 1.0, epsabs=0, epsrel=1e-12)[0]
    t = integrate.quad(lambda m: m / (m - mu0) * (math.exp(-b / m) - math.exp(-b / mu0)) if m != mu0
                       else b / mu0 * math.exp(-b / mu0), 0.0, 1.0, points=[mu0] if mu0 < 1.0 else None, epsabs=0,
                       epsrel=1e-12)[0]
    return 0.5 * albedo * r, 0.5 * albedo * t


def _azimuthal_hg(mu: float, s: float, c: float, g: float, m: int = 4096) -> float:
    """∫_0^2π p_HG(s sqrt(1 - μ²) cos φ - c μ) dφ for the beam (s, 0, -c), by the midpoint rule
    (periodic integrand: exponentially accurate)."""
    phi = (np.arange(m) + 0.5) * (2.0 * math.pi / m)
    cos_theta = s * math.sqrt(max(0.0, 1.0 - mu * mu)) * np.cos(phi) - c * mu
    p = (1.0 - g * g) / (4.0 * math.pi * (1.0 + g * g - 2.0 * g * cos_theta) ** 1.5)
    return float(p.sum() * (2.0 * math.pi / m))


def _first_order_slab(medium: Medium, b: float, theta: float, eta_below=None) -> tuple[float, float]:
    """First-order R1, T1 of a slab of optical thickness b with Fresnel faces (top: η; bottom:
    ``eta_below``, None: η), HG phase function.

    The unscattered beam (cosine c inside, attenuation E = e^(-b/c)) runs down and up with every
    face reflection (G = 1/(1 - r_t r_b E²)); at depth τ it scatters α/c per unit depth; light
    scattered into the cosine μ reaches the top with e^(-τ/μ) or the bottom with e^(-(b-τ)/μ) and
    bounces between the faces (G_μ) until it leaves. The depth integrals are closed forms
    I1 = μ(1 - e^(-b/c - b/μ))/(μ + c) and I2 = μ(e^(-b/μ) - e^(-b/c))/(μ - c); the μ integral is
    numerical.
    """
    eta, g = medium.eta, medium.g
    eta_b = eta if eta_below is None else eta_below
    mu0 = math.cos(math.radians(theta))
    c = float(refracted_cos(mu0, eta))
    s = math.sqrt(1.0 - c * c)
    entered = 1.0 - float(fresnel_reflectance(mu0, eta))

    def r_top(m):
        return float(fresnel_reflectance(m, 1.0 / eta))

    def r_bot(m):
        return float(fresnel_reflectance(m, 1.0 / eta_b))

    e_beam = math.exp(-b / c)
    g_beam = 1.0 / (1.0 - r_top(c) * r_bot(c) * e_beam**2)
    up_beam = r_bot(c) * e_beam  # the beam after its reflection at the bottom, relative to the first pass

    def exits(m):
        i1 = m * -math.expm1(-b / c - b / m) / (m + c)
        x = b / c - b / m
        i2 = (b / c) * math.exp(-b / c) * (math.expm1(x) / x if x != 0.0 else 1.0)
        f_up, f_down = _azimuthal_hg(m, s, c, g), _azimuthal_hg(-m, s, c, g)
        e = math.exp(-b / m)
        rt, rb = r_top(m), r_bot(m)
        bounce = 1.0 / (1.0 - rt * rb * e * e)
        top = (1 - rt) * bounce * (f_up * i1 + f_down * i2 * rb * e + up_beam * (f_down * i2 + f_up * i1 * rb * e))
        bottom = (1 - rb) * bounce * (f_up * i1 * rt * e + f_down * i2 + up_beam * (f_down * i2 * rt * e + f_up * i1))
        return top, bottom

    critical = [math.sqrt(1.0 - 1.0 / e**2) for e in (eta, eta_b) if e > 1.0]
    edges = [0.0] + sorted({p for p in critical + [c, 0.5 * c, 0.1, 0.5] if 0.0 < p < 1.0}) + [1.0]
    r1 = t1 = 0.0
    for lo, hi in zip(edges[:-1], edges[1:]):
        r1 += integrate.quad(lambda m: exits(m)[0], lo, hi, epsabs=0, epsrel=1e-11, limit=200)[0]
        t1 += integrate.quad(lambda m: exits(m)[1], lo, hi, epsabs=0, epsrel=1e-11, limit=200)[0]
    scale = medium.albedo * entered * g_beam
    return scale * r1, scale * t1


def _unscattered_by_bounces(eta, b, mu0, eta_below):
    """The unscattered light by following the beam through 200 face reflections."""
    eta_b = eta if eta_below is None else eta_below
    c = float(refracted_cos(mu0, eta))
    spec = float(fresnel_reflectance(mu0, eta))
    rt, rb = float(fresnel_reflectance(c, 1 / eta)), float(fresnel_reflectance(c, 1 / eta_b))
    power, up, down = 1.0 - spec, 0.0, 0.0
    for _ in range(200):
        power *= math.exp(-b / c)  # down across
        down += power * (1 - rb)
        power *= rb * math.exp(-b / c)  # reflected, up across
        up += power * (1 - rt)
        power *= rt
    return spec, up, down


# ---- the published benchmark and conservation ----------------------------------------------
def test_van_de_hulst_benchmark(iad):
    """α = 0.9, g = 0.75, σt·T = 2, matched index, normal incidence: van de Hulst (1980) tabulates
    Rd = 0.09739 and Tt = 0.66096 (diffuse plus the unscattered e^-2), to 5 decimals. Measured
    0.0973946 and 0.6609577, both within the table's rounding (5e-6)."""
    s = slab_totals(Medium(sigma_s=0.9, sigma_a=0.1, g=0.75), 2.0)
    assert s.specular == 0.0 and s.unscattered_R == 0.0
    assert s.unscattered_T == pytest.approx(math.exp(-2.0), rel=1e-14)
    assert s.R_error < 1e-6 and s.T_error < 1e-6
    assert abs(s.R - 0.09739) <= 5e-6 + s.R_error
    assert abs(s.T + s.unscattered_T - 0.66096) <= 5e-6 + s.T_error


@pytest.mark.parametrize("g, eta, tau, theta, eta_below", [
    (0.0, 1.0, 0.1, 0.0, None), (0.5, 1.3, 2.0, 30.0, None), (0.9, 1.5, 2.0, 0.0, None), (0.9, 1.5, 16.0, 45.0, None),
    (0.75, 1.0, 4.0, 60.0, None), (0.5, 1.5, 1.0, 45.0, 1.2), (0.3, 1.0, 1.0, 0.0, 1.5), (0.5, 1.4, 2.0, 20.0, 0.9)])
def test_no_absorption_conserves_energy(iad, g, eta, tau, theta, eta_below):
    """α = 1: all light is reflected or transmitted, specular, unscattered or diffuse; the sum is 1
    within the diffuse totals' error estimates (measured |1 - sum| <= 4e-11, estimates 4e-10 to 3e-6)."""
    s = slab_totals(Medium(sigma_s=1.0, sigma_a=0.0, g=g, eta=eta), tau, theta, eta_below=eta_below)
    assert s.R > 0 and s.T > 0
    assert abs(1.0 - _sum(s)) <= s.R_error + s.T_error
    assert abs(s.absorbed) <= s.R_error + s.T_error


@pytest.mark.parametrize("eta, tau, theta, eta_below", [
    (1.0, 2.0, 0.0, None), (1.5, 0.1, 45.0, None), (1.3, 2.0, 75.0, None), (1.5, 1.0, 60.0, 1.2), (1.0, 0.5, 30.0, 1.5),
    (1.4, 1.0, 0.0, 0.8), (1.2, 1.0, 40.0, 2.0)])
def test_without_scattering_only_the_closed_form_remains(iad, eta, tau, theta, eta_below):
    """α = 0: iadpython's UR1 and UT1 are the specular reflection and the unscattered beam with all
    its face reflections, so the diffuse remainders are 0 within their error estimates (measured
    |R|, |T| <= 1.5e-10); the closed form equals the beam followed bounce by bounce (1e-15). The
    last case has a totally reflecting bottom (θt = 32.4° past its critical 30°): nothing leaves
    below."""
    mu0 = math.cos(math.radians(theta))
    closed = unscattered_slab(eta, tau, mu0, eta_below)
    assert closed == pytest.approx(_unscattered_by_bounces(eta, tau, mu0, eta_below), rel=1e-13, abs=1e-15)
    s = slab_totals(Medium(sigma_s=0.0, sigma_a=1.0, eta=eta), tau, theta, eta_below=eta_below)
    assert (s.specular, s.unscattered_R, s.unscattered_T) == closed
    assert abs(s.R) <= s.R_error <= 1e-9 and abs(s.T) <= s.T_error <= 1e-9
    if eta_below == 2.0:
        assert s.unscattered_T == 0.0 and s.T == 0.0 and s.unscattered_R > 0.0


# ---- the first order ----------------------------------------------------------------------
def test_first_order_reference_is_the_classical_one_at_matched_index():
    """The general first order with Fresnel faces reduces to the classical isotropic slab at η = 1,
    g = 0 (to 1e-9 relative), at normal and oblique incidence."""
    for b, theta in ((1.0, 0.0), (0.3, 45.0), (4.0, 70.0)):
        m = Medium(sigma_s=0.5, sigma_a=0.5)
        general = _first_order_slab(m, b, theta)
        classical = _classical_first_order(0.5, b, math.cos(math.radians(theta)))
        assert general == pytest.approx(classical, rel=1e-9)


@pytest.mark.parametrize("g, eta, tau, theta, eta_below", [
    (0.0, 1.0, 1.0, 0.0, None), (0.0, 1.0, 0.3, 45.0, None), (0.5, 1.5, 1.0, 45.0, None), (0.5, 1.3, 2.0, 0.0, 1.1),
    (0.3, 1.0, 1.0, 30.0, 1.5), (0.5, 1.5, 1.0, 60.0, 0.8), (0.9, 1.3, 0.5, 0.0, None)])
def test_first_order_is_the_exact_first_order_of_the_slab(iad, g, eta, tau, theta, eta_below):
    """As α -> 0, R = R1 + O(α²) and T = T1 + O(α²): (AD - X1)/α² is the same positive number at
    α = 1e-2 and 1e-3 (measured to 0.2-1.0%; bound 2.5%), X1 the first order computed above. A
    first order off by a relative 1e-4 moves them apart by 7-40% (measured on three cases). The first two
    cases are the classical isotropic slab (η = 1, g = 0); the others check refraction, the faces'
    reflections, oblique incidence, g and a semi-infinite medium of another index below."""
    ratios = []
    for a in (1e-2, 1e-3):
        m = Medium(sigma_s=a, sigma_a=1.0 - a, g=g, eta=eta)
        r1, t1 = (_classical_first_order(a, tau, math.cos(math.radians(theta))) if eta == 1.0 and g == 0.0
                  and eta_below is None else _first_order_slab(m, tau, theta, eta_below))
        s = slab_totals(m, tau, theta, eta_below=eta_below, rtol=1e-8, atol=0.0, strict=False)
        assert s.R_error < 1e-3 * a**2 and s.T_error < 1e-3 * a**2
        ratios.append(((s.R - r1) / a**2, (s.T - t1) / a**2))
    for k in (0, 1):
        assert ratios[0][k] > 0 and ratios[1][k] > 0
        assert ratios[1][k] == pytest.approx(ratios[0][k], rel=0.025)


# ---- limits and errors --------------------------------------------------------------------
@pytest.mark.parametrize("sigma_s, sigma_a, g, eta, theta", [
    (1.0, 0.1, 0.0, 1.3, 0.0), (1.0, 0.1, 0.9, 1.5, 45.0), (0.9, 0.1, 0.0, 1.0, 0.0), (0.99, 0.01, 0.5, 1.4, 60.0)])
def test_thick_slab_is_the_half_space(iad, sigma_s, sigma_a, g, eta, theta):
    """T = 1000 mean free paths (ℓ = 1/σt'): R is the half-space total within the two error
    estimates (measured |difference| <= 3e-12), and nothing gets through (T < 1e-30)."""
    m = Medium(sigma_s=sigma_s, sigma_a=sigma_a, g=g, eta=eta)
    s = slab_totals(m, 1000.0 * m.mean_free_path, theta)
    half = adding_doubling_total(m, theta)
    assert abs(s.R - half.value) <= s.R_error + half.error
    assert abs(s.T) < 1e-30 and s.unscattered_T < 1e-30 and s.unscattered_R < 1e-30
    assert s.specular == pytest.approx(half.specular, rel=1e-15)


@pytest.mark.parametrize("albedo, g, eta, tau, theta, eta_below", [
    (0.9, 0.75, 1.0, 2.0, 0.0, None), (0.9, 0.0, 1.5, 0.1, 45.0, None), (0.99, 0.9, 1.5, 2.0, 45.0, None),
    (0.99, 0.9, 1.0, 32.0, 45.0, None), (0.9, 0.9, 1.3, 0.1, 45.0, None), (0.9, 0.5, 1.5, 1.0, 60.0, 1.2),
    (0.999, 0.0, 1.5, 8.0, 0.0, None)])
def test_error_estimate_covers_a_much_finer_rule(iad, albedo, g, eta, tau, theta, eta_below):
    """The default rule's R and T lie within their error estimates of a rule with 144-176 points
    converged to 1e-8 (the two estimates added). Measured: the differences are at most 0.07 of the
    summed estimates, except for α = 0.999, g = 0 (5e-11, round-off: 0.27 of the estimates, which are
    the 1e-10 floor)."""
    m = Medium(sigma_s=albedo, sigma_a=1.0 - albedo, g=g, eta=eta)
    default = slab_totals(m, tau, theta, eta_below=eta_below)
    fine = slab_totals(m, tau, theta, eta_below=eta_below, quadrature=(144, 160, 176), rtol=1e-8, atol=1e-10)
    assert default.converged and fine.converged
    assert abs(default.R - fine.R) <= default.R_error + fine.R_error
    assert abs(default.T - fine.T) <= default.T_error + fine.T_error


def test_starting_layer_step_is_counted_where_the_spread_cannot_see_it(iad):
    """With iadpython's own starting layer (largest σt·T/2^k <= the smallest cosine), 96, 112 and 128
    points at η = 1.5 give the same totals (their smallest cosines share k): a spread below 1e-12
    while a first layer 8 times thinner moves them by 4e-10. The slab's rule adds the step, so a
    tight request on those sizes still has an honest error against a finer rule."""
    m = Medium(sigma_s=0.95, sigma_a=0.05, eta=1.5)
    iad_start = [ad._slab_collimated(iad, m, 0.5, 1.0, None, n, 0) for n in (96, 112, 128)]
    thinner = ad._slab_collimated(iad, m, 0.5, 1.0, None, 128, 3)
    for k in (0, 1):
        values = [v[k] for v in iad_start]
        assert max(values) - min(values) < 1e-12
        assert abs(thinner[k] - values[-1]) > 2e-10
    tight = slab_totals(m, 0.5, quadrature=(96, 112, 128), rtol=1e-10, atol=0.0, strict=False)
    fine = slab_totals(m, 0.5, quadrature=(144, 160, 176), rtol=1e-8, atol=1e-10)
    assert abs(tight.R - fine.R) <= tight.R_error + fine.R_error
    assert abs(tight.T - fine.T) <= tight.T_error + fine.T_error


@pytest.mark.parametrize("theta", [0.0, 20.0])
def test_index_below_equal_to_the_top_is_continuous(iad, theta):
    """A semi-infinite medium below of relative index η(1 ± 1e-9) gives the totals of the same
    outside index on both faces (the general two-face path against iadpython's add_same_slides),
    within the error estimates (measured differences <= 7e-10, as the slopes 0.2 and -0.3 per unit of
    eta_below predict; a convention error in the two-face path would show at once)."""
    m = Medium(sigma_s=0.9, sigma_a=0.1, g=0.5, eta=1.4)
    same = slab_totals(m, 1.0, theta)
    for eta_below in (1.4 * (1 + 1e-9), 1.4 * (1 - 1e-9)):
        s = slab_totals(m, 1.0, theta, eta_below=eta_below)
        assert abs(s.R - same.R) <= s.R_error + same.R_error
        assert abs(s.T - same.T) <= s.T_error + same.T_error
        assert s.unscattered_T == pytest.approx(same.unscattered_T, rel=1e-6)
    assert slab_totals(m, 1.0, theta, eta_below=1.4) == same


def test_slab_quadrature_rule_with_two_critical_cosines():
    """Top face η = 1.5 and a bottom face of relative index 1.2: both critical cosines are break
    points; the rule holds the nodes 1 and cos θt, and integrates polynomials and sqrt(ν - c) times
    polynomials above each critical cosine c to 1e-13. One critical cosine: quadrature_rule."""
    eta, eta_below, mu0 = 1.5, 1.2, math.cos(math.radians(50.0))
    nu, w, nu_c, nu_c_below, nu_t = slab_quadrature_rule(36, eta, mu0, eta_below)
    assert len(nu) == 36 and np.all(np.diff(nu) > 0) and nu[0] > 0
    assert nu_c == pytest.approx(math.sqrt(1 - 1 / eta**2)) and nu_c_below == pytest.approx(math.sqrt(1 - 1 / 1.2**2))
    assert np.isclose(nu, 1.0, atol=1e-15).any() and np.isclose(nu, nu_t, atol=1e-15).any()
    for k in range(6):
        assert np.sum(w * nu**k) == pytest.approx(1 / (k + 1), abs=1e-13)
        for c in (nu_c, nu_c_below):
            above = nu > c
            got = np.sum(w[above] * (nu[above] - c) ** (k + 0.5))
            assert got == pytest.approx((1 - c) ** (k + 1.5) / (k + 1.5), abs=1e-13)
    for below in (None, 1.5, 0.9):
        one = slab_quadrature_rule(36, eta, mu0, below)
        ref = quadrature_rule(36, eta, mu0)
        assert np.array_equal(one[0], ref[0]) and np.array_equal(one[1], ref[1]) and one[4] == ref[3]


# ---- the tracer's benchmark media -----------------------------------------------------------
def test_benchmark_media_cover_the_stated_ranges(iad):
    """At least 12 slabs over τ = 0.1-32, η = 1, 1.3, 1.5, g = 0-0.9, θi = 0 and 45°, α = 0.5-0.99;
    every diffuse total converged and >= 0.03 (0.1% within reach of an analog tracer: about
    (1 - p)/(p 1e-6) <= 3.3e7 photons)."""
    cases = SLAB_BENCHMARK_MEDIA
    assert len(cases) >= 12 and len({c.name for c in cases}) == len(cases)
    assert min(c.thickness for c in cases) == 0.1 and max(c.thickness for c in cases) == 32.0
    assert {c.eta for c in cases} == {1.0, 1.3, 1.5} and {c.theta_i for c in cases} == {0.0, 45.0}
    assert min(c.g for c in cases) == 0.0 and max(c.g for c in cases) == 0.9
    assert min(c.albedo for c in cases) == 0.5 and max(c.albedo for c in cases) == 0.99
    totals = ad.slab_benchmark_totals()
    assert list(totals) == [c.name for c in cases]
    for c in cases:
        s = totals[c.name]
        assert s.converged and min(s.R, s.T) >= 0.03, c.name
        assert s.R_error <= 1e-5 * s.R and s.T_error <= 1e-5 * s.T
        assert c.medium.sigma_t == 1.0 and c.geometry.thickness == c.thickness


# ---- iadpython's own quadrature, as docs/exact-totals.md reports it ----------------------------
def test_iadpython_own_quadrature_moves_as_the_docs_state(iad):
    """iadpython's own rule (``Sample.rt()``) on van de Hulst's slab: 16 points within 2e-5 of this
    module's totals, 32 points 2e-4 to 1e-3 off in T (its Radau weights lose accuracy), 128 points
    not a number or off by more than 1%; and it does not compute oblique incidence (``rt_matrices``
    means to return an empty layer for ``nu_0 != 1`` and raises AttributeError in 0.5.3). An
    iadpython that mends its rule fails here: measure again (benchmarks/bench_slab_quadrature.py
    --write) and reword docs/exact-totals.md."""
    ref = slab_totals(Medium(sigma_s=0.9, sigma_a=0.1, g=0.75), 2.0)
    ref_t = ref.T + ref.unscattered_T

    def own(n):
        with np.errstate(all="ignore"):
            return iad.Sample(a=0.9, b=2.0, g=0.75, n=1.0, quad_pts=n).rt()[:2]

    r16, t16 = own(16)
    assert abs(r16 - ref.R) < 2e-5 and abs(t16 - ref_t) < 2e-5
    assert 2e-4 < abs(own(32)[1] - ref_t) < 1e-3
    r128, t128 = own(128)
    assert not (math.isfinite(t128) and abs(t128 - ref_t) < 0.01 * ref_t)
    oblique = iad.Sample(a=0.9, b=2.0, g=0.75, n=1.5, quad_pts=16)
    oblique.nu_0 = 0.7
    with pytest.raises(AttributeError):
        oblique.rt()


# ---- input ----------------------------------------------------------------------------------
def test_bad_input_names_the_parameter(iad):
    m = Medium(sigma_s=1.0, sigma_a=0.1, eta=1.3)
    for bad in (0.0, -1.0, math.nan, math.inf, "thick"):
        with pytest.raises(ValueError, match="thickness"):
            slab_totals(m, bad)
    with pytest.raises(ValueError, match="thickness must be at most"):
        slab_totals(m, 1e7)
    for bad in (0.0, -1.3, math.nan):
        with pytest.raises(ValueError, match="eta_below"):
            slab_totals(m, 1.0, eta_below=bad)
    with pytest.raises(ValueError, match="eta must be >= 1"):
        slab_totals(Medium(sigma_s=1.0, sigma_a=0.1, eta=0.8), 1.0)
    with pytest.raises(ValueError, match="theta_i"):
        slab_totals(m, 1.0, 90.0)
    with pytest.raises(ValueError, match="medium must be"):
        slab_totals((1.0, 0.1), 1.0)
    with pytest.raises(ValueError, match="quadrature"):
        slab_totals(m, 1.0, quadrature=(24, 32))
    with pytest.raises(ValueError, match="quadrature"):
        slab_totals(m, 1.0, quadrature=(4, 24, 32))
    for kwargs, name in ((dict(eta=0.0), "eta"), (dict(optical_thickness=-1.0), "optical_thickness"),
                         (dict(mu0=0.0), "mu0"), (dict(mu0=math.nan), "mu0"), (dict(eta_below=-1.0), "eta_below")):
        args = dict(eta=1.5, optical_thickness=1.0, mu0=1.0) | kwargs
        with pytest.raises(ValueError, match=name):
            unscattered_slab(**args)


def test_unconverged_quadrature_raises_or_flags(iad):
    """g = 0.9 with 24-48 points cannot reach 1e-9: ConvergenceError, or converged=False."""
    m = Medium(sigma_s=1.0, sigma_a=0.1, g=0.9, eta=1.5)
    with pytest.raises(ConvergenceError, match="did not converge"):
        slab_totals(m, 2.0, quadrature=(24, 32, 48), rtol=1e-9)
    s = slab_totals(m, 2.0, quadrature=(24, 32, 48), rtol=1e-9, strict=False)
    assert not s.converged and s.sizes == (24, 32, 48) and max(s.R_error / s.R, s.T_error / s.T) > 1e-9


def test_a_broken_down_evaluation_is_never_silent(iad, monkeypatch):
    """A non-finite UR1 or UT1 at any quadrature size raises, even where later sizes would agree."""
    real = ad._slab_collimated

    def nan_at_32(iad_, medium, b, mu0, eta_below, n, halvings):
        ur, ut = real(iad_, medium, b, mu0, eta_below, n, halvings)
        return ur, (math.nan if n == 32 else ut)

    monkeypatch.setattr(ad, "_slab_collimated", nan_at_32)
    with pytest.raises(ConvergenceError, match="broke down .* at 32 quadrature points"):
        slab_totals(Medium(sigma_s=0.9, sigma_a=0.1, g=0.75), 2.0, strict=False)


def test_missing_iadpython_names_the_extra(monkeypatch):
    monkeypatch.setitem(sys.modules, "iadpython", None)  # makes `import iadpython` fail
    with pytest.raises(ImportError, match=r"bssrdf-ref\[adding-doubling\]"):
        slab_totals(Medium(sigma_s=1.0, sigma_a=0.1, eta=1.3), 1.0)
