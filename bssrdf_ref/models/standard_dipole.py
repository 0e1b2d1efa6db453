"""The classical dipole of Jensen, Marschner, Levoy & Hanrahan 2001 ("standard dipole").

Formula (Jensen et al. 2001, §2.4, eq. 4; D and sigma_tr as in §2.3)
--------------------------------------------------------------------
A positive isotropic point source of power alpha' at depth z_r = 1/sigma_t' and a negative image
at height z_v = z_r + 4 A D above the surface, classical diffusion D = 1/(3 sigma_t'),
sigma_tr = sqrt(3 sigma_a sigma_t'). The diffuse reflectance is the outward flux -D dphi/dz:

    Rd_J(r) = alpha'/(4 pi) [ z_r (1 + sigma_tr d_r) e^{-sigma_tr d_r} / d_r^3
                            + z_v (1 + sigma_tr d_v) e^{-sigma_tr d_v} / d_v^3 ],

d_{r,v} = sqrt(r^2 + z_{r,v}^2), with the classical boundary mismatch A = (1 + F_dr)/(1 - F_dr)
and Groenhuis' polynomial F_dr(eta) (Jensen et al. 2001, eq. 5), eta = n_medium / n_outside
(:func:`bssrdf_ref.fresnel.classical_A`). Integrated over the plane (2 pi ∫ Rd_J r dr, exact):

    Rd_J,total = (alpha'/2) (1 + e^{-(4/3) A sqrt(3(1 - alpha'))}) e^{-sqrt(3(1 - alpha'))},

the total diffuse reflectance formula of Jensen et al. 2001 (the one their measured-parameter
table's Rd column is computed with; appleseed cites it as eq. 15 of Jensen & Buhler 2002).

Conversion to DESIGN §1
-----------------------
Rd_J(r) is the exitance for unit power *entering* the medium at the origin (Jensen's S_d =
(1/pi) F_t(omega_i) Rd_J F_t(omega_o), with the exit lobe read as normalised), so

    Rd(x, y) = T12(theta_i) Rd_J(sqrt(x^2 + y^2)),   total = T12(theta_i) Rd_J,total.

(Integrating Jensen's S_d literally over exit directions would add a factor 1 - F_dr,external
= 1 - 2 C_1(1/eta), 0.909 at eta = 1.3; that reading is not used here.) The beam direction enters
only through T12: the source stays at depth 1/sigma_t' below the entry point at every theta_i.

Orders: the dipole is the diffusion (multiple-scattering) term of Jensen et al. 2001; their single
scattering term is separate, so ``orders = "multiple"``. Rd_J > 0 everywhere, finite at r = 0
(d_r >= z_r > 0), and finite for sigma_a = 0 (sigma_tr = 0: power-law tail, total = alpha' = 1).

References
----------
Jensen, Marschner, Levoy, Hanrahan 2001, "A practical model for subsurface light transport",
SIGGRAPH, §2.3-2.4 (eq. 4-5) and the total diffuse reflectance used for their Table of measured
parameters.

Examples
--------
>>> from bssrdf_ref import Medium
>>> m = Medium.from_material("marble", "r")
>>> round(total_diffuse_reflectance(m.albedo_reduced, m.eta), 2)   # the paper's Rd column
0.83
"""

from __future__ import annotations

import math

import numpy as np

from ..fresnel import classical_A, entry_transmittance
from . import dipole_geometry
from .base import RadialModel

__all__ = ["StandardDipole", "total_diffuse_reflectance", "MODEL"]


def total_diffuse_reflectance(alpha_prime: float, eta: float) -> float:
    """Jensen et al. 2001 total diffuse reflectance Rd_J,total(alpha', eta), per unit power entering.

    (alpha'/2) (1 + exp(-(4/3) A sqrt(3 (1 - alpha')))) exp(-sqrt(3 (1 - alpha'))),
    A = classical_A(eta). No entry Fresnel factor: this is the paper's quantity.
    """
    a = float(alpha_prime)
    s = math.sqrt(3.0 * max(1.0 - a, 0.0))
    A = float(classical_A(eta))
    return 0.5 * a * (1.0 + math.exp(-(4.0 / 3.0) * A * s)) * math.exp(-s)


class StandardDipole(RadialModel):
    """Jensen et al. 2001 classical dipole, classical A(eta), times the entry transmittance T12."""

    name = "standard-dipole"
    label = "standard dipole (Jensen 2001)"
    reference = "Jensen, Marschner, Levoy, Hanrahan 2001, §2.4 eq. 4-5 and the total Rd formula"
    orders = "multiple"
    directional = False

    @staticmethod
    def configuration(medium):
        """(alpha', z_r, z_v, sigma_tr) of the dipole for ``medium``."""
        st = medium.sigma_t_reduced
        A = float(classical_A(medium.eta))
        z_r = 1.0 / st
        z_v = z_r + 4.0 * A / (3.0 * st)  # z_r + 4 A D, D = 1/(3 sigma_t')
        sigma_tr = math.sqrt(3.0 * medium.sigma_a * st)
        return medium.albedo_reduced, z_r, z_v, sigma_tr

    def _rd_radial(self, medium, r, theta_i):
        alpha_p, z_r, z_v, sigma_tr = self.configuration(medium)
        scale = alpha_p * entry_transmittance(theta_i, medium.eta)
        flux = dipole_geometry.dipole_flux(r, z_r, z_v, sigma_tr)
        flux *= scale
        return flux

    def _total(self, medium, theta_i):
        return entry_transmittance(theta_i, medium.eta) * total_diffuse_reflectance(
            medium.albedo_reduced, medium.eta
        )


MODEL = StandardDipole()
