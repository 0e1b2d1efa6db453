"""Exact first-order (single) scattering of the pencil beam in a half-space (DESIGN §1), and in
a slab (:mod:`bssrdf_ref.models.single_scattering_slab`: the same integral over every reflected
stretch of the beam and every internally reflected path out, by images in the two faces).

The beam (unit power) hits the origin at θi, enters with the Fresnel transmittance T12(θi) and
travels along the refracted direction ω12 = (s, 0, -c), s = sin θt, c = cos θt. At distance t
along it (depth t c) a fraction σs dt e^{-σt t} is scattered once, with the Henyey-Greenstein
phase function normalised over the sphere,

    p(cos θ) = (1 - g²) / (4π (1 + g² - 2 g cos θ)^{3/2}),

and travels in a straight line to the surface point (x, y, 0), a distance
d = sqrt((x - t s)² + y² + t² c²), attenuated by e^{-σt d}; it leaves with the exit
transmittance T21(μ) = 1 - F_r(μ; 1/η) (zero under total internal reflection), μ = t c / d
being the cosine of the inside direction ω = ((x - ts)/d, y/d, tc/d) with the normal. The surface
element dA at (x, y, 0) subtends the solid angle dω = μ dA / d² at the scattering point, so the
radiant exitance (power per unit area, all exit directions) is

    Rd1(x, y) = T12(θi) ∫_{t_lo}^∞ σs e^{-σt t} p(ω12·ω) e^{-σt d} T21(μ) μ / d² dt,    (1)

with ω12·ω = (s x - t)/d. t_lo > 0 removes the stretch of beam from which every exit is past
the critical angle: μ >= μc = sqrt(1 - 1/η²) holds for t >= t_lo, the positive root of
(c² - μc²) t² + 2 μc² s x t - μc² r² = 0 (t_lo = 0 for η <= 1). This is the single-scattering
term of Jensen et al. 2001 (their L^(1), after Hanrahan & Krueger 1993) integrated over exit
directions, and the one Habel et al. 2013 use in photon beam diffusion (it is exactly the
authors' ``single_scattering_profile`` at normal incidence; see
:mod:`bssrdf_ref.models.photon_beam_diffusion`).

Conversion to Rd: (1) is already an exitance per unit incident power (T12 included, T21 and the
cosine at exit included); nothing else is applied. All parameters are the *unreduced* σs, σt, g.

Behaviour at r -> 0
-------------------
The integrand peaks at the foot t* = s x of the perpendicular from (x, y, 0) to the beam line,
with width h = sqrt(y² + c² x²). As r -> 0,

    Rd1 ~ K(φ) / r,   at normal incidence K = T12 σs ∫_{μc}^1 p(-μ) T21(μ) μ/sqrt(1 - μ²) dμ,

a 1/r divergence, not a logarithmic one (it is integrable: ∫ Rd1 dA is finite). ``rd`` returns
finite numbers everywhere: a point closer to the entry point than R_FLOOR = 1e-9 mean free paths
(1/σt) is moved radially out to that distance, and the entry point itself to (R_FLOOR, 0). So
``rd(medium, 0, 0)`` is the (large, about K · 1e9 σt) value at x = 1e-9/σt, y = 0.

Quadrature (numba, one thread)
------------------------------
Substitution t = t* + h sinh u (so d = h cosh u, dt = d du) removes the near-singular 1/d² peak
for every r; the u-range [u_lo, u_hi] ends where the attenuation exponent σt (t + d) has grown
by L = 20 beyond its value at t_lo (t + d is monotone in t). It is cut into panels of width <= W
in u whose exponent variation is <= DE; each panel gets an n-point Gauss-Legendre rule. When
total internal reflection is possible, T21 ~ sqrt(μ - μc) at t_lo: the first panel (width
<= W1) uses u = u_lo + w v² to make the integrand smooth. Defaults n = 16, W = 5, W1 = 2.5,
DE = 24: about 17 integrand evaluations per point in the usual range (|x|, |y| <= 16 mfp), 35 at
r ~ 1e-5 mfp. Measured relative error against adaptive quadrature of (1): <= 7e-7 (median 1e-9)
over θi in [0, 89°], η in {1, 1.3, 1.5}, g in [-0.5, 0.95], σa/σs in [0, 0.5],
r in [1e-9, 30] mfp, grazing forward points included; doubling n changes Rd by < 1e-6 (tests).

Total (independent of the profile)
----------------------------------
Integrating (1) over the plane is the same as integrating over exit directions ω (dA = d² dω/μ)
and then over t analytically:

    ∫ Rd1 dA = T12 α ∫_0^1 dμ T21(μ) μ/(μ + c) Φ(μ),   Φ(μ) = ∫_0^{2π} p(c_s) dφ,
    c_s = s sqrt(1 - μ²) cos φ - c μ,

and Φ has a closed form in the complete elliptic integral E:
∫_0^{2π} (A - B cos φ)^{-3/2} dφ = 4 E(2B/(A+B)) / ((A - B) sqrt(A + B)). For η = 1, g = 0
this is Chandrasekhar's first-order plane albedo (α/2)(1 - μ0 ln((1 + μ0)/μ0)).

References
----------
Hanrahan & Krueger 1993, "Reflection from layered surfaces due to subsurface scattering" (first
order); Jensen, Marschner, Levoy, Hanrahan 2001 (single-scattering term L^(1)).
Habel, Christensen, Jarosz 2013, "Photon beam diffusion" (single-scattering term) and the
authors' supplemental MATLAB code (single_scattering_profile.m).
Chandrasekhar 1960, Radiative Transfer (first-order plane albedo of a semi-infinite atmosphere).

Examples
--------
>>> from bssrdf_ref import Medium
>>> m = Medium(sigma_s=1.0, sigma_a=0.01)
>>> v = MODEL.rd(m, [0.5, 1.0], 0.0)
>>> bool(v[0] > v[1] > 0)
True
>>> round(MODEL.total(m) / m.albedo, 5)   # (1 - ln 2)/2 at normal incidence
0.15343
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from scipy import integrate

from ..fresnel import entry_transmittance, refracted_direction
from ..medium import Medium
from .base import Model
from .first_order import (_DE, _INV_4PI, _L, _ORDER, _W, _W1, R_FLOOR, _azimuthal_hg, _beam_integrand,  # noqa: F401
                          _clamp_point, _gauss_legendre, _hg_backward, _t21_inside)
from .single_scattering_slab import slab_first_order_exitance, slab_first_order_total
from .single_scattering_sphere import sphere_single_exitance, sphere_single_total

__all__ = ["SingleScattering", "MODEL", "R_FLOOR", "first_order_exitance"]


@njit(cache=True)
def _ss_point(x, y, s, c, sigma_s, sigma_t, g, eta, mu_c, a_tir, xg, wg, w_max, w1_max, de, el):
    """Integral (1) without the factor T12 at one surface point (already clamped, r > 0)."""
    t_star = s * x
    h = math.sqrt(y * y + c * c * x * x)
    tir = mu_c > 0.0
    if tir:
        b = mu_c * mu_c * t_star
        k = mu_c * mu_c * (x * x + y * y)
        disc = math.sqrt(b * b + a_tir * k)
        t_lo = k / (b + disc) if b >= 0.0 else (-b + disc) / a_tir
    else:
        t_lo = 0.0
    fresnel = eta != 1.0
    iso = g == 0.0
    # t + d - t* = h e^u along the beam, so the exponent sigma_t (t + d) is monotone in u and the
    # break where it has grown by a given amount is explicit: e^u' = e^u + amount / (sigma_t h)
    u = math.asinh((t_lo - t_star) / h)
    eu_lo = math.exp(u)
    if sigma_t * (t_star + h * eu_lo) > 745.0:
        return 0.0
    u_hi = math.log(eu_lo + el / (sigma_t * h))
    de_h = de / (sigma_t * h)
    n = xg.shape[0]
    total = 0.0
    first = True
    while u < u_hi:
        # next break: exponent grown by de, or the width limits
        u_next = math.log(math.exp(u) + de_h)
        sqrt_map = first and tir
        u_next = min(u_next, u + (w1_max if sqrt_map else w_max), u_hi)
        width = u_next - u
        acc = 0.0
        for j in range(n):
            v = 0.5 * (xg[j] + 1.0)
            if sqrt_map:
                uu = u + width * v * v
                wj = width * v * wg[j]
            else:
                uu = u + width * v
                wj = 0.5 * width * wg[j]
            acc += wj * _beam_integrand(uu, t_star, h, c, sigma_t, eta, g, fresnel, iso)
        total += acc
        first = False
        u = u_next
    p_iso = 1.0 if not iso else _INV_4PI
    return sigma_s * c * p_iso * total


@njit(cache=True)
def _ss_kernel(x, y, s, c, sigma_s, sigma_t, g, eta, r_floor, xg, wg, w_max, w1_max, de, el, out):
    mu_c = math.sqrt(1.0 - 1.0 / (eta * eta)) if eta > 1.0 else 0.0
    a_tir = c * c - mu_c * mu_c
    for i in range(x.shape[0]):
        xi, yi = _clamp_point(x[i], y[i], r_floor)
        out[i] = _ss_point(xi, yi, s, c, sigma_s, sigma_t, g, eta, mu_c, a_tir, xg, wg, w_max, w1_max,
                           de, el)
    return out


def first_order_exitance(medium: Medium, x: np.ndarray, y: np.ndarray, theta_i: float,
                         order: int = _ORDER) -> np.ndarray:
    """Integral (1) per unit power *entering* the medium (i.e. without T12), on float arrays.

    Shared with photon beam diffusion, whose single-scattering term is this integral.
    """
    x = np.asarray(x, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64)
    shape = np.broadcast(x, y).shape
    xf = np.ascontiguousarray(np.broadcast_to(x, shape), dtype=np.float64).ravel()
    yf = np.ascontiguousarray(np.broadcast_to(y, shape), dtype=np.float64).ravel()
    out = np.empty(xf.shape[0])
    if medium.sigma_s == 0.0:
        out[:] = 0.0
        return out.reshape(shape)
    w12 = refracted_direction(theta_i, medium.eta)
    s, c = float(w12[0]), float(-w12[2])
    xg, wg = _gauss_legendre(order)
    r_floor = R_FLOOR / medium.sigma_t
    _ss_kernel(xf, yf, s, c, medium.sigma_s, medium.sigma_t, medium.g, medium.eta, r_floor, xg, wg,
               _W, _W1, _DE, _L, out)
    return out.reshape(shape)


def first_order_total(medium: Medium, theta_i: float) -> float:
    """∫ Rd1 dA per unit power entering (without T12), by the direction integral (module docstring)."""
    if medium.sigma_s == 0.0:
        return 0.0
    w12 = refracted_direction(theta_i, medium.eta)
    s, c = float(w12[0]), float(-w12[2])
    eta, g = medium.eta, medium.g
    mu_c = math.sqrt(1.0 - 1.0 / (eta * eta)) if eta > 1.0 else 0.0

    def f(mu):
        t21 = 1.0 if eta == 1.0 else float(_t21_inside(mu, eta))
        return t21 * mu / (mu + c) * float(_azimuthal_hg(mu, s, c, g))

    # break points: the critical angle (T21 ~ sqrt), mu ~ c (scale of mu/(mu+c)), and the
    # forward HG peak, which the upper hemisphere meets near mu = 0 when the beam is grazing
    pts = sorted({p for p in (c, 0.5 * c, 2.0 * c, 1.0 - g * g, 0.1, 0.5) if mu_c < p < 1.0})
    edges = [mu_c] + pts + [1.0]
    val = 0.0
    for lo, hi in zip(edges[:-1], edges[1:]):
        v, _ = integrate.quad(f, lo, hi, epsabs=0.0, epsrel=1e-12, limit=400)
        val += v
    return medium.albedo * val


class SingleScattering(Model):
    """Exact first-order scattering of the oblique pencil beam, HG phase, Fresnel in and out.

    ``order`` is the Gauss-Legendre order per panel (default 16); see the module docstring for
    the equation, the r -> 0 behaviour and the quadrature, and
    :mod:`bssrdf_ref.models.single_scattering_slab` for a slab's faces.
    """

    name = "single-scattering"
    label = "single scattering (exact, 1st order)"
    reference = "first-order RTE solution (Hanrahan & Krueger 1993; Jensen et al. 2001 L^(1)), exit-integrated"
    orders = "single"
    directional = True
    geometries = ("halfspace", "slab", "sphere")

    def __init__(self, order: int = _ORDER):
        self.order = int(order)

    def _rd(self, medium, x, y, theta_i):
        t12 = entry_transmittance(theta_i, medium.eta)
        if t12 <= 0.0:
            return np.zeros(np.broadcast(x, y).shape)
        return t12 * first_order_exitance(medium, x, y, theta_i, self.order)

    def _total(self, medium, theta_i):
        t12 = entry_transmittance(theta_i, medium.eta)
        if t12 <= 0.0:
            return 0.0
        return t12 * first_order_total(medium, theta_i)

    def _exitance_on(self, medium, x, y, theta_i, geometry, side):
        if geometry.kind == "sphere":  # (x, y) are the chart's (u, v)
            return sphere_single_exitance(medium, geometry, x, y, theta_i)
        t12 = entry_transmittance(theta_i, medium.eta)
        if t12 <= 0.0:
            return np.zeros(np.broadcast(x, y).shape)
        return t12 * slab_first_order_exitance(medium, geometry, side, x, y, theta_i, self.order)

    def _total_on(self, medium, theta_i, geometry, side):
        if geometry.kind == "sphere":
            return sphere_single_total(medium, geometry, theta_i)
        t12 = entry_transmittance(theta_i, medium.eta)
        if t12 <= 0.0:
            return 0.0
        return t12 * slab_first_order_total(medium, geometry, side, theta_i)


MODEL = SingleScattering()
