"""Pieces of the exact first-order (single-scattering) exitance that the half-space and the slab
kernels share (:mod:`bssrdf_ref.models.single_scattering` describes the integral, the quadrature
and these defaults): the exit Fresnel transmittance, the Henyey-Greenstein phase function at the
beam's scattering angle, the floor near the entry point, Gauss-Legendre nodes, and the azimuthal
integral of the phase function in closed form.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from scipy import special

#: points closer than this many mean free paths (1/sigma_t) to the entry point are moved out to it
R_FLOOR = 1e-9

_INV_4PI = 1.0 / (4.0 * math.pi)

# quadrature defaults (the docstring of bssrdf_ref.models.single_scattering)
_ORDER = 16
_W = 5.0  # max panel width in u
_W1 = 2.5  # max width of the first (sqrt-mapped) panel under total internal reflection
_DE = 24.0  # max variation of the attenuation exponent sigma_t (t + d) per panel
_L = 20.0  # the range ends where sigma_t (t + d) exceeds its value at t_lo by this much


@njit(cache=True)
def _t21_inside(mu, eta):
    """Fresnel transmittance 1 - F_r(mu; 1/eta) for light inside (index eta) leaving the medium.

    Written as T = 2 η μ ct [1/(η μ + ct)² + 1/(μ + η ct)²], ct the cosine outside, so that it
    goes to 0 without cancellation at the critical angle; 0 under total internal reflection.
    """
    if mu <= 0.0:
        return 0.0
    if mu > 1.0:
        mu = 1.0
    ct2 = 1.0 - eta * eta * (1.0 - mu * mu)
    if ct2 <= 0.0:
        return 0.0
    ct = math.sqrt(ct2)
    b1 = eta * mu + ct
    b2 = mu + eta * ct
    b1s = b1 * b1
    b2s = b2 * b2
    return 2.0 * eta * mu * ct * (b1s + b2s) / (b1s * b2s)


@njit(cache=True)
def _hg_backward(eu, g):
    """HG phase function at cos θ = -tanh(u), given e^u.

    1 + g² - 2 g cos θ = (1 - g)² + 2 g (1 + tanh u), with 1 + tanh u = 2 e^{2u}/(1 + e^{2u}),
    which keeps the forward peak (u -> -inf) free of cancellation.
    """
    e2 = eu * eu
    b = (1.0 - g) * (1.0 - g) + 4.0 * g * e2 / (1.0 + e2)
    return (1.0 - g * g) * _INV_4PI / (b * math.sqrt(b))


@njit(cache=True, inline="always")
def _beam_integrand(uu, t_star, h, c, sigma_t, eta, g, fresnel, iso):
    """The first-order integrand along the refracted beam at u = ``uu`` of the map
    t = t* + h sinh u, d = h cosh u (dt = d du): e^{-σt (t + d)} t / d², times T21 at the exit
    cosine t c / d where ``fresnel`` and the HG phase function where not ``iso``; 0 where t <= 0
    (the map's part above the surface)."""
    eu = math.exp(uu)
    ieu = 1.0 / eu
    t = t_star + 0.5 * h * (eu - ieu)
    if t <= 0.0:
        return 0.0
    d = 0.5 * h * (eu + ieu)
    f = math.exp(-sigma_t * (t + d)) * t / (d * d)
    if fresnel:
        f *= _t21_inside(t * c / d, eta)
    if not iso:
        f *= _hg_backward(eu, g)
    return f


@njit(cache=True)
def _clamp_point(x, y, r_floor):
    r2 = x * x + y * y
    if r2 >= r_floor * r_floor:
        return x, y
    if r2 == 0.0:
        return r_floor, 0.0
    f = r_floor / math.sqrt(r2)
    return x * f, y * f



def _gauss_legendre(order: int):
    xg, wg = np.polynomial.legendre.leggauss(int(order))
    return np.ascontiguousarray(xg), np.ascontiguousarray(wg)


def _azimuthal_hg(mu, s, c, g):
    """Φ(μ) = ∫_0^{2π} p(s sqrt(1-μ²) cos φ - c μ) dφ in closed form (complete elliptic integral)."""
    mu = np.asarray(mu, dtype=np.float64)
    if g == 0.0:
        return np.full_like(mu, 0.5)
    a = 1.0 + g * g + 2.0 * g * c * mu
    b = np.abs(2.0 * g * s * np.sqrt(np.clip(1.0 - mu * mu, 0.0, None)))
    m = 2.0 * b / (a + b)
    return (1.0 - g * g) / (4.0 * math.pi) * 4.0 * special.ellipe(m) / ((a - b) * np.sqrt(a + b))
