"""Point-source dipole pieces shared by the standard dipole, better dipole and photon beam
diffusion (one place, DESIGN §5).

Geometry: a positive isotropic point source at depth ``z_real`` > 0 below the surface point
(0, 0, 0), and a negative image at height ``z_virtual`` > 0 above it (the mirror image in the
extrapolated boundary at height z_b: z_virtual = z_real + 2 z_b). Surface point at distance r.

Infinite-medium diffusion Green's function (Jensen et al. 2001, eq. 3-4):
    phi(d) = exp(-sigma_tr d) / (4 pi D d)   for unit source power.

Exitance through the boundary (d'Eon & Irving 2011, eq. 22; d'Eon 2012):
    E(r) = C_phi * phi(r) + C_E * D * (-dphi/dz)(r)
with
    phi(r)        = phi(d_r) - phi(d_v)
    D (-dphi/dz)  = [z_r (1 + sigma_tr d_r) e^{-sigma_tr d_r} / d_r^3
                     + z_v (1 + sigma_tr d_v) e^{-sigma_tr d_v} / d_v^3] / (4 pi),
d_r = sqrt(r^2 + z_r^2), d_v = sqrt(r^2 + z_v^2).
The standard dipole of Jensen et al. 2001 (eq. 4) is the flux term alone (C_phi = 0, C_E = 1).
The flux term is linear in each pole's height and its distance depends on the height squared, so
signed heights are accepted: a positive source at signed depth zeta_r and a negative one at signed
depth zeta_v below the surface (either may lie above it) is ``z_real = zeta_r``,
``z_virtual = -zeta_v`` (the multipole of a slab sums such pairs: :mod:`bssrdf_ref.models.multipole`).
"""

from __future__ import annotations

import numpy as np

__all__ = ["point_source_fluence", "dipole_fluence", "dipole_flux", "dipole_exitance"]

_INV_4PI = 1.0 / (4.0 * np.pi)


def point_source_fluence(d, sigma_tr, D):
    """Fluence exp(-sigma_tr d)/(4 pi D d) of a unit isotropic point source in infinite medium."""
    d = np.asarray(d, dtype=np.float64)
    return np.exp(-sigma_tr * d) * _INV_4PI / (D * d)


def _exitance(rho2, z_real, z_virtual, sigma_tr, D, c_phi, c_e):
    """C_phi phi + C_E D(-dphi/dz) at squared lateral distances ``rho2``: the one formula behind
    every function here, vectorized numpy (no numba: the models load at once)."""
    d_r = np.sqrt(rho2 + z_real * z_real)
    d_v = np.sqrt(rho2 + z_virtual * z_virtual)
    e_r = np.exp(-sigma_tr * d_r) / d_r
    e_v = np.exp(-sigma_tr * d_v) / d_v
    out = 0.0
    if c_phi != 0.0:
        out = out + c_phi * (_INV_4PI / D) * (e_r - e_v)
    if c_e != 0.0:
        # z (1 + sigma_tr d) e^{-sigma_tr d} / d^3, with products (d**3 goes through pow: slow)
        out = out + c_e * _INV_4PI * (z_real * (1.0 + sigma_tr * d_r) * e_r / (d_r * d_r)
                                      + z_virtual * (1.0 + sigma_tr * d_v) * e_v / (d_v * d_v))
    return out + np.zeros_like(d_r)


def _rho2(r):
    r = np.asarray(r, dtype=np.float64)
    return r * r


def dipole_fluence(r, z_real, z_virtual, sigma_tr, D):
    """Fluence at the surface, phi(d_r) - phi(d_v), of the source-image pair."""
    return _exitance(_rho2(r), z_real, z_virtual, sigma_tr, D, 1.0, 0.0)


def dipole_flux(r, z_real, z_virtual, sigma_tr):
    """Outward normal flux -D dphi/dz at the surface of the source-image pair (Jensen 2001 eq. 4 / alpha')."""
    return _exitance(_rho2(r), z_real, z_virtual, sigma_tr, 1.0, 0.0, 1.0)


def dipole_exitance(r, z_real, z_virtual, sigma_tr, D, c_phi, c_e):
    """Exitance C_phi phi + C_E D (-dphi/dz) at the surface, for unit source power."""
    return _exitance(_rho2(r), z_real, z_virtual, sigma_tr, D, c_phi, c_e)
