"""Fresnel reflectance of a smooth dielectric boundary, its hemispherical moments, and the
boundary coefficients that diffusion models build from them.

Conventions
-----------
* ``fresnel_reflectance(cos_i, eta)``: light arrives at the boundary with cosine ``cos_i`` from
  the side of index n_i and would enter the side of index n_t; ``eta = n_t / n_i``. Entering
  the medium from outside uses ``eta = medium.eta``; leaving it from inside uses ``1 / eta``
  (total internal reflection when eta < 1 and the angle is past critical).
* The moments follow d'Eon & Irving 2011 (§5.3) and Frisvad et al. 2014 (§3): with
  eta = n_inside / n_outside,

      C_i(eta) = ∫_0^1 F_r(mu; 1/eta) mu^i dmu,   i.e. moments for light *inside* hitting the boundary,

  so 2 C_1(eta) is the internal diffuse reflectance (0.444 at eta = 1.3) and 2 C_1(1/eta) the
  external one.
* Derived coefficients (d'Eon & Irving 2011, eq. 22-24; Frisvad et al. 2014, §3):
  C_phi = (1 - 2 C_1)/4, C_E = (1 - 3 C_2)/2, A = (1 - C_E)/(2 C_phi) = (1 + 3 C_2)/(1 - 2 C_1).

References
----------
Born & Wolf, Principles of Optics, §1.5 (unpolarized Fresnel equations).
d'Eon & Irving 2011, "A quantized-diffusion model for rendering translucent materials", eq. 36-37
(polynomial fits of 2 C_1 and 3 C_2, as printed in REFERENCES.md).
Groenhuis, Ferwerda, Ten Bosch 1983 (via Jensen et al. 2001, eq. 5): F_dr polynomial.
"""

from __future__ import annotations

import math
from functools import lru_cache
from typing import NamedTuple

import numpy as np

from .validation import require_finite

__all__ = [
    "fresnel_reflectance",
    "fresnel_transmittance",
    "refracted_cos",
    "refracted_direction",
    "refracted_vector",
    "entry_transmittance",
    "fresnel_moment",
    "fresnel_moment_fit",
    "diffuse_reflectance_groenhuis",
    "classical_A",
    "BoundaryCoefficients",
    "boundary_coefficients",
]


def _check_eta(eta) -> float:
    e = require_finite("eta", eta, "eta > 0")
    if e <= 0:
        raise ValueError(f"eta must be > 0; got {e}")
    return e


def refracted_cos(cos_i, eta):
    """Cosine of the refracted angle for incidence cosine ``cos_i`` and ``eta = n_t/n_i``.

    Returns NaN-free values: 0 where the ray is totally internally reflected.
    """
    cos_i = np.clip(np.asarray(cos_i, dtype=np.float64), 0.0, 1.0)
    # cos_t^2 = 1 - (1 - cos_i^2)/eta^2, written to keep precision at grazing incidence
    return np.sqrt(np.clip(eta * eta - 1.0 + cos_i * cos_i, 0.0, None)) / eta


def fresnel_reflectance(cos_i, eta):
    """Exact unpolarized Fresnel reflectance of a smooth dielectric boundary.

    Parameters
    ----------
    cos_i : array_like
        Cosine of the angle of incidence, in [0, 1].
    eta : float
        n_t / n_i, the index of the side being entered over that of the side arrived from.

    Returns
    -------
    ndarray
        (R_s + R_p)/2; 1 under total internal reflection.

    Examples
    --------
    >>> round(float(fresnel_reflectance(1.0, 1.5)), 6)   # ((1.5-1)/(1.5+1))^2
    0.04
    >>> float(fresnel_reflectance(0.1, 1 / 1.5))          # past the critical angle
    1.0
    """
    eta = _check_eta(eta)
    ci = np.clip(np.asarray(cos_i, dtype=np.float64), 0.0, 1.0)
    cos2_t_eta2 = eta * eta - 1.0 + ci * ci  # eta^2 cos_t^2, precise at grazing incidence
    tir = cos2_t_eta2 <= 0.0
    ct = np.sqrt(np.clip(cos2_t_eta2, 0.0, None)) / eta
    with np.errstate(divide="ignore", invalid="ignore"):
        rs = (ci - eta * ct) / (ci + eta * ct)
        rp = (eta * ci - ct) / (eta * ci + ct)
        r = 0.5 * (rs * rs + rp * rp)
    # grazing incidence (cos_i = 0, no TIR) reflects fully; so does TIR
    r = np.where(tir | (ci <= 0.0), 1.0, r)
    return r if r.ndim else r[()]


def fresnel_transmittance(cos_i, eta):
    """1 - :func:`fresnel_reflectance` (no absorption at the boundary)."""
    return 1.0 - fresnel_reflectance(cos_i, eta)


def refracted_direction(theta_i_deg: float, eta: float) -> np.ndarray:
    """Direction ω12 of the beam inside the medium (DESIGN §1): (sin θt, 0, -cos θt).

    The beam travels along (sin θi, 0, -cos θi) outside and refracts by Snell's law with
    eta = n_medium / n_outside.
    """
    eta = _check_eta(eta)
    s = math.sin(math.radians(theta_i_deg)) / eta
    if s >= 1.0:
        raise ValueError("theta_i is past the critical angle for this eta: no light enters")
    return np.array([s, 0.0, -math.sqrt(1.0 - s * s)])


def refracted_vector(w, n, eta: float) -> np.ndarray:
    """Snell's law in vector form: the direction ω12 inside of a ray travelling along the unit
    vector ``w`` into a surface of outward unit normal ``n``, ``eta`` = n_medium / n_outside.

    ω12 = w_t / η - cos θt n, with w_t = w + cos θi n the tangential part of ``w`` (cos θi = -w·n)
    and cos θt = sqrt(1 - |w_t / η|²); on DESIGN §1's plane (n = +z, w = (sin θi, 0, -cos θi)) it
    is :func:`refracted_direction` to round-off. ``ValueError`` past the critical angle.

    Examples
    --------
    >>> refracted_vector([0.0, 0.0, -1.0], [0.0, 0.0, 1.0], 1.3)
    array([ 0.,  0., -1.])
    """
    eta = _check_eta(eta)
    w, n = np.asarray(w, dtype=np.float64), np.asarray(n, dtype=np.float64)
    cos_i = -float(np.dot(w, n))
    s = (w + cos_i * n) / eta
    s2 = float(np.dot(s, s))
    if s2 >= 1.0:
        raise ValueError("the ray is past the critical angle for this eta: no light enters")
    return s - math.sqrt(1.0 - s2) * n


def entry_transmittance(theta_i_deg: float, eta: float) -> float:
    """Fresnel transmittance T12(θi) of the collimated beam entering the medium."""
    return float(fresnel_transmittance(math.cos(math.radians(theta_i_deg)), eta))


@lru_cache(maxsize=4096)
def _moment_quad(i: int, eta: float) -> float:
    from scipy import integrate  # here, not at module level: the CLI's models load without scipy

    f = lambda mu: float(fresnel_reflectance(mu, 1.0 / eta)) * mu**i  # noqa: E731
    if eta > 1.0:
        mu_c = math.sqrt(1.0 - 1.0 / (eta * eta))  # below mu_c light inside is totally reflected
        # ∫_0^mu_c mu^i dmu exactly, the smooth rest by adaptive quadrature
        inner = mu_c ** (i + 1) / (i + 1)
        rest, _ = integrate.quad(f, mu_c, 1.0, epsabs=1e-13, epsrel=1e-12, limit=200)
        return inner + rest
    val, _ = integrate.quad(f, 0.0, 1.0, epsabs=1e-13, epsrel=1e-12, limit=200)
    return val


def fresnel_moment(i: int, eta) -> float | np.ndarray:
    """Exact hemispherical Fresnel moment C_i(eta) = ∫_0^1 F_r(mu; 1/eta) mu^i dmu by quadrature.

    ``eta = n_inside / n_outside``; see the module docstring. Accepts a scalar or an array of eta.

    Examples
    --------
    >>> round(2 * fresnel_moment(1, 1.3), 4)    # internal diffuse reflectance at eta = 1.3
    0.4445
    >>> fresnel_moment(1, 1.0)
    0.0
    """
    if i not in (0, 1, 2, 3):
        raise ValueError(f"moment order i must be 0, 1, 2 or 3; got {i}")
    etas = np.asarray(eta, dtype=np.float64)
    out = np.array([_moment_quad(i, _check_eta(e)) for e in etas.ravel()]).reshape(etas.shape)
    return float(out) if out.ndim == 0 else out


def fresnel_moment_fit(i: int, eta):
    """d'Eon's polynomial fits of C_1 and C_2 (d'Eon & Irving 2011, eq. 36-37).

    2C_1 uses one polynomial for eta <= 1 and another for eta > 1; 3C_2 one polynomial for
    eta < 1 and a polynomial plus inverse powers for eta >= 1. Measured accuracy against
    quadrature (tests): |error| < 0.005 (2C_1) and < 0.007 (3C_2) for eta in [0.25, 2]; the
    eta >= 1 expressions diverge above eta ~ 2.5 and the 3C_2 one below 1.
    """
    n = np.asarray(eta, dtype=np.float64)
    if i == 1:
        hi = -9.23372 + n * (22.2272 + n * (-20.9292 + n * (10.2291 + n * (-2.54396 + n * 0.254913))))
        lo = 0.919317 + n * (-3.4793 + n * (6.75335 + n * (-7.80989 + n * (4.98554 - n * 1.36881))))
        two_c1 = np.where(n <= 1.0, lo, hi)
        out = 0.5 * two_c1
    elif i == 2:
        with np.errstate(divide="ignore"):
            hi = (
                -1641.1 + n * (1213.67 + n * (-568.556 + n * (164.798 + n * (-27.0181 + n * 1.91826))))
                + (1376.53 + (-656.175 + 135.926 / n) / n) / n
            )
        lo = 0.828421 + n * (-2.62051 + n * (3.36231 + n * (-1.95284 + n * (0.236494 + n * 0.145787))))
        # at eta = 1 exactly the eta >= 1 expression is used, as in REFERENCES.md's constants table
        out = np.where(n < 1.0, lo, hi) / 3.0
    else:
        raise ValueError(f"fits exist for moment order 1 and 2 only; got {i}")
    return float(out) if out.ndim == 0 else out


def diffuse_reflectance_groenhuis(eta):
    """Internal diffuse Fresnel reflectance F_dr(eta) = -1.440/eta^2 + 0.710/eta + 0.668 + 0.0636 eta.

    Groenhuis et al. 1983, as used by Jensen et al. 2001 (eq. 5); eta = n_inside / n_outside.
    """
    n = np.asarray(eta, dtype=np.float64)
    out = -1.440 / (n * n) + 0.710 / n + 0.668 + 0.0636 * n
    return float(out) if out.ndim == 0 else out


def classical_A(eta):
    """Jensen et al. 2001 boundary mismatch A = (1 + F_dr)/(1 - F_dr) with Groenhuis' F_dr."""
    fdr = diffuse_reflectance_groenhuis(eta)
    return (1.0 + fdr) / (1.0 - fdr)


class BoundaryCoefficients(NamedTuple):
    """A, C_phi, C_E of one boundary (see module docstring)."""

    A: float
    c_phi: float
    c_e: float


def boundary_coefficients(eta: float, moments: str = "fit") -> BoundaryCoefficients:
    """A(eta), C_phi(eta), C_E(eta) from the Fresnel moments C_1, C_2 at eta = n_inside/n_outside.

    ``moments="fit"`` uses d'Eon's polynomials (as the directional dipole and better dipole papers
    do); ``moments="exact"`` uses quadrature.

    Examples
    --------
    >>> round(boundary_coefficients(1.0, "exact").A, 12)
    1.0
    """
    eta = _check_eta(eta)
    if moments == "fit":
        c1, c2 = fresnel_moment_fit(1, eta), fresnel_moment_fit(2, eta)
    elif moments == "exact":
        c1, c2 = fresnel_moment(1, eta), fresnel_moment(2, eta)
    else:
        raise ValueError(f"moments must be 'fit' or 'exact'; got {moments!r}")
    c_phi = (1.0 - 2.0 * c1) / 4.0
    c_e = (1.0 - 3.0 * c2) / 2.0
    return BoundaryCoefficients(A=(1.0 - c_e) / (2.0 * c_phi), c_phi=c_phi, c_e=c_e)
