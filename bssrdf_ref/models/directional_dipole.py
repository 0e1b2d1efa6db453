"""Directional dipole of Frisvad, Hachisuka & Kjeldsen 2014, as published.

The full directional form: ray-source diffusion S'_d, the modified tangent plane n_i*, the
virtual ray source mirrored in it, the corrected distance to the real source, and the clamp
max(0, .) of the published model.

The published BSSRDF (TOG §3, slides 7-8 and 18) is

    S(xi, ωi; xo, ωo) = T12(ωi) [S_δE + S_d(xi, ωi; xo)] T21(ωo),

    S_d = max(0, S'_d(xo - xi, ω12, d_r) - S'_d(xo - xv, ωv, d_v)),

    S'_d(x, ω, r) = 1/(4 C_φ(1/η)) · e^{-σtr r} / (4π² r³) ·
        { C_φ(η) [r²/D + 3(1 + σtr r)(x·ω)]
          - C_E(η) [3D(1 + σtr r)(ω·n_o) - ((1 + σtr r) + 3D(3(1 + σtr r) + (σtr r)²)(x·ω)/r²)(x·n_o)] }

(slide 13), with x the offset vector (its own length) and r the corrected distance:

* ω12: the refracted incident direction (slide 18); here :func:`bssrdf_ref.fresnel.refracted_direction`.
* n_i* = x̂ × (n_i × x)/|n_i × x|, or n_i where xo = xi (slide 15). We also use n_i where
  n_i × x vanishes for xo ≠ xi (|n_i × x| <= 1e-12 |x|: xo straight above/below xi, the
  antipode of a sphere's entry point; never on our plane): a stated choice, as the slides and
  the authors' code leave n_i* undefined there (a zero vector normalised).
* xv = xi + 2A d_e n_i*, d_v = |xo - xv|, ωv = ω12 - 2(ω12·n_i*) n_i* (slides 15, 18).
* d_r (slides 16-18): μ0 = -n_o·ω12; front-lit (μ0 > 0)
  d_r² = r² + Dμ0(Dμ0 - 2 d_e cos β), cos β = -sqrt((r² - (x·ω12)²)/(r² + d_e²));
  back-lit d_r² = r² + 1/(3σt)², σt the *unreduced* extinction (as in the authors' code).
* d_e = 2.131 D/sqrt(α') (slide 14: 2.131 D/sqrt(1 - 3Dσa), the same number; TOG eq. 21 as
  cited by appleseed), D = 1/(3σt') classical, σtr = sqrt(σa/D).
* C_φ = (1 - 2C1)/4, C_E = (1 - 3C2)/2, A = (1 - C_E)/(2C_φ) from d'Eon's polynomial fits of
  C1, C2 (:func:`bssrdf_ref.fresnel.boundary_coefficients` with ``"fit"``), at η = n_medium/n_outside;
  the norm 1/(4 C_φ(1/η)) = 1/(1 - 2C1_fit(1/η)).

These agree term by term with the slides, REFERENCES.md and the authors' sample code
``dirpole.cpp`` (read, not copied). The sample code does not guard xo = xi; we follow the slide.

Single scattering: the paper puts the single-scattering part into S_d through the reduced
coefficients (it "includes single scattering without a separate Monte Carlo simulation");
the δ-Eddington reduced-intensity term S_δE (TOG eq. 12), which is a δ-function in xo - xi,
is *not* included here. The curve therefore holds all orders as the paper models them
(``orders = "all"``), minus that δ term.

Conversion to Rd (DESIGN §1)
----------------------------
For a beam of unit power, the radiance leaving xo is T12(θi) S_d T21(ωo), so

    Rd(x, y) = T12(θi) · S_d(0, ωi; (x, y, 0)) · ∫_{2π} T21(ωo) cos θo dωo
             = T12(θi) · S_d · π (1 - 2 C1(1/η))                       [C1 exact]

with the exact Fresnel T21 that the published BSSRDF is rendered with (the authors' code uses
the exact Fresnel formula for T12 and T21). The norm 1/(4C_φ(1/η)) was designed to cancel this
exit integral, so Rd = T12 (C_φ φ - C_E D n_o·∇φ) up to the ratio
(1 - 2C1_exact(1/η))/(1 - 2C1_fit(1/η)), which we keep (it is part of the published model as
rendered): 1.000207 at η = 1, 0.999983 at η = 1.3, 0.999996 at η = 1.5 (|ratio - 1| <= 2.1e-4
for η in [1, 2]). At η = 1 (T12 = 1, exit integral π) Rd = π S_d, the quantity of the paper's
profile figure (REFERENCES.md).

On a curved surface (:meth:`Model.exitance_between`, the sphere) the same S_d is taken between
the two points with their own normals, and the exit-direction integral is about n_o:

    E(xo) = T12(θi) · π(1 - 2C1_exact(1/η)) · S_d(xi, ωi; xo),

θi the incidence to n_i, ω12 refracted about n_i (:func:`bssrdf_ref.fresnel.refracted_vector`),
n_i*, xv, ωv and μ0 = -n_o·ω12 as above, both branches of d_r (a point on the far side of a
sphere sees μ0 <= 0). On the plane this is :meth:`DirectionalDipole.rd` (tests hold 1e-12).

Scene (DESIGN §1): xi = origin, n_i = n_o = (0, 0, 1), xo = (x, y, 0). Then n_i* = n_i
everywhere, μ0 = cos θt > 0 (always front-lit), d_v² = r² + (2A d_e)².

Where it clamps (measured, lengths in mean free paths 1/σt'; see :meth:`rd_unclamped` and the
tests): S'_d(real) - S'_d(virtual) < 0 never at normal incidence and never on the forward side
x >= 0; only on the backward side x < 0 at oblique incidence, where the terms in x·ω (negative
there for the real source) outweigh the rest. At η = 1 and high albedo (α' >= 0.9) only for θi >~ 70°, in a
band -4 < x < 0 next to the entry point; at low albedo (α' <= 0.1) from θi = 45° on, over the whole
backward far field (x < -2.3 at 45°, x < -0.02 at 89°); α' = 0.5 from θi = 60°. A denser
boundary moves it outward and to larger θi (η = 1.3: from 60° at α' <= 0.1, x < -2 to -6;
η = 1.5: from 75°). There Rd is exactly 0.

Energy (measured with :func:`bssrdf_ref.integrate.plane_integral`, η = 1, g = 0, θi = 0):
∫Rd dA = 0.350, 0.712, 1.089, 1.254 at α' = 0.5, 0.9, 0.99, 0.999 against the exact plane albedos
0.115, 0.415, 0.753, 0.913: the published model is not energy conserving at high albedo. The
excess (~0.34 at high α') sits within about one mean free path of the entry point, where the
ray source's dipole term -3D(1 + σtr r)(ω·n_o)/d_r³ is regularised only by the distance
correction (d_r = Dμ0 at r = 0); the far field agrees with the standard dipole (σs = 1,
σa = 0.01, θi = 0: ratio 1.06 at r = 8, 1.01 at r = 32).

No closed-form plane integral exists; :func:`bssrdf_ref.integrate.plane_integral` works numerically.

References
----------
Frisvad, Hachisuka, Kjeldsen 2014, "Directional dipole model for subsurface scattering",
ACM TOG 34(1), 5:1-5:12; Frisvad, "Directional Subsurface Scattering" (slides, 2020), slides 10-18.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..fresnel import (boundary_coefficients, entry_transmittance, fresnel_moment, fresnel_transmittance,
                       refracted_direction, refracted_vector)
from ..medium import Medium
from .base import Model

__all__ = ["DirectionalDipole", "MODEL", "directional_dipole_sd"]

_INV_4PI2 = 1.0 / (4.0 * math.pi * math.pi)


# ---- kernels (scalar, numba) -----------------------------------------------------------------
@njit(cache=True, inline="always")
def _sp_d(xx, xy, xz, wx, wy, wz, r, nx, ny, nz, c_phi, c_e, D, sigma_tr):
    """Ray-source profile S'_d(x, ω, r) without the norm 1/(4C_φ(1/η)) (slide 13)."""
    s = sigma_tr * r
    s1 = 1.0 + s
    r2 = r * r
    xw = xx * wx + xy * wy + xz * wz
    xn = xx * nx + xy * ny + xz * nz
    wn = wx * nx + wy * ny + wz * nz
    t0 = _INV_4PI2 * math.exp(-s) / (r2 * r)
    t1 = r2 / D + 3.0 * s1 * xw
    t2 = 3.0 * D * s1 * wn
    t3 = (s1 + 3.0 * D * (3.0 * s1 + s * s) / r2 * xw) * xn
    return t0 * (c_phi * t1 - c_e * (t2 - t3))


@njit(cache=True, inline="always")
def _sd_terms(xix, xiy, xiz, nix, niy, niz, wx, wy, wz, xox, xoy, xoz, nox, noy, noz,
              c_phi, c_e, A, D, sigma_tr, sigma_t, d_e):
    """(S'_d real, S'_d virtual) without the norm, for general xi, n_i, ω12, xo, n_o (slide 18)."""
    # offset from the entry point
    px = xox - xix
    py = xoy - xiy
    pz = xoz - xiz
    r2 = px * px + py * py + pz * pz
    r = math.sqrt(r2)
    # modified tangent plane normal n_i* = x̂ × (n_i × x)/|n_i × x| (slide 15)
    tx = niy * pz - niz * py
    ty = niz * px - nix * pz
    tz = nix * py - niy * px
    tl = math.sqrt(tx * tx + ty * ty + tz * tz)
    if r > 0.0 and tl > 1e-12 * r:
        inv = 1.0 / (r * tl)
        nsx = (py * tz - pz * ty) * inv
        nsy = (pz * tx - px * tz) * inv
        nsz = (px * ty - py * tx) * inv
    else:  # xo = xi (or x parallel to n_i): n_i* = n_i
        nsx, nsy, nsz = nix, niy, niz
    # corrected distance to the real source (slides 16-18)
    xw = px * wx + py * wy + pz * wz
    mu0 = -(nox * wx + noy * wy + noz * wz)
    if mu0 > 0.0:  # front-lit
        cos_beta = -math.sqrt(max(r2 - xw * xw, 0.0) / (r2 + d_e * d_e))
        dmu = D * mu0
        dr = math.sqrt(r2 + dmu * (dmu - 2.0 * d_e * cos_beta))
    else:  # back-lit
        z = 1.0 / (3.0 * sigma_t)
        dr = math.sqrt(r2 + z * z)
    # virtual source at xv = xi + 2A d_e n_i*, direction ωv = ω12 - 2(ω12·n_i*) n_i*
    h = 2.0 * A * d_e
    vx = px - h * nsx
    vy = py - h * nsy
    vz = pz - h * nsz
    dv = math.sqrt(vx * vx + vy * vy + vz * vz)
    wn = wx * nsx + wy * nsy + wz * nsz
    wvx = wx - 2.0 * wn * nsx
    wvy = wy - 2.0 * wn * nsy
    wvz = wz - 2.0 * wn * nsz
    s_real = _sp_d(px, py, pz, wx, wy, wz, dr, nox, noy, noz, c_phi, c_e, D, sigma_tr)
    s_virt = _sp_d(vx, vy, vz, wvx, wvy, wvz, dv, nox, noy, noz, c_phi, c_e, D, sigma_tr)
    return s_real, s_virt


@njit(cache=True)
def _plane_rd(x, y, wx, wz, scale, c_phi, c_e, A, D, sigma_tr, sigma_t, d_e, out):
    """Clamped Rd on the plane scene: xi = 0, n_i = n_o = (0, 0, 1), xo = (x, y, 0)."""
    for k in range(x.size):
        a, b = _sd_terms(0.0, 0.0, 0.0, 0.0, 0.0, 1.0, wx, 0.0, wz, x[k], y[k], 0.0, 0.0, 0.0, 1.0,
                         c_phi, c_e, A, D, sigma_tr, sigma_t, d_e)
        d = a - b
        out[k] = scale * d if d > 0.0 else 0.0


@njit(cache=True)
def _plane_terms(x, y, wx, wz, scale, c_phi, c_e, A, D, sigma_tr, sigma_t, d_e, real, virt):
    for k in range(x.size):
        a, b = _sd_terms(0.0, 0.0, 0.0, 0.0, 0.0, 1.0, wx, 0.0, wz, x[k], y[k], 0.0, 0.0, 0.0, 1.0,
                         c_phi, c_e, A, D, sigma_tr, sigma_t, d_e)
        real[k] = scale * a
        virt[k] = scale * b


@njit(cache=True)
def _general_terms(xi, ni, w12, xo, no, c_phi, c_e, A, D, sigma_tr, sigma_t, d_e, real, virt):
    for k in range(real.size):
        a, b = _sd_terms(xi[k, 0], xi[k, 1], xi[k, 2], ni[k, 0], ni[k, 1], ni[k, 2],
                         w12[k, 0], w12[k, 1], w12[k, 2], xo[k, 0], xo[k, 1], xo[k, 2],
                         no[k, 0], no[k, 1], no[k, 2], c_phi, c_e, A, D, sigma_tr, sigma_t, d_e)
        real[k] = a
        virt[k] = b


# ---- constants -------------------------------------------------------------------------------
def _constants(medium: Medium):
    """(c_phi, c_e, A, D, sigma_tr, sigma_t, d_e, norm) of the published model."""
    bc = boundary_coefficients(medium.eta, "fit")
    norm = 1.0 / (4.0 * boundary_coefficients(1.0 / medium.eta, "fit").c_phi)
    D = medium.diffusion_coefficient
    d_e = 2.131 * D / math.sqrt(medium.albedo_reduced)
    return bc.c_phi, bc.c_e, bc.A, D, medium.sigma_tr, medium.sigma_t, d_e, norm


def exit_integral(eta: float) -> float:
    """∫ T21(ωo) cos θo dωo over the outgoing hemisphere = π(1 - 2 C1(1/η)), exact Fresnel."""
    return math.pi * (1.0 - 2.0 * fresnel_moment(1, 1.0 / eta))


def directional_dipole_sd(medium: Medium, xi, ni, w12, xo, no, clamp: bool = True) -> np.ndarray:
    """The paper's S_d(xi, ωi; xo) in general geometry (TOG §4, slide 18), vectorized.

    Parameters
    ----------
    medium : Medium
    xi, ni, w12, xo, no : array_like, shape (..., 3)
        Entry point, its outward unit normal, refracted direction ω12 (unit, into the medium),
        exit point and its outward unit normal; broadcast against each other.
    clamp : bool
        ``True`` (published): max(0, real - virtual); ``False``: the difference unclamped.

    Returns
    -------
    ndarray of shape (...): S_d in 1/(area·sr) per unit power entering (no T12, T21).

    Examples
    --------
    >>> m = Medium(1.0, 0.01)
    >>> z = [0.0, 0.0, 1.0]
    >>> float(directional_dipole_sd(m, [0, 0, 0], z, [0, 0, -1], [1, 0, 0], z)) > 0
    True
    """
    if not isinstance(medium, Medium):
        raise ValueError(f"medium must be a bssrdf_ref.Medium; got {type(medium).__name__}")
    arrs = np.broadcast_arrays(*(np.asarray(v, dtype=np.float64) for v in (xi, ni, w12, xo, no)))
    shape = arrs[0].shape
    if shape[-1:] != (3,):
        raise ValueError("xi, ni, w12, xo, no must have a last axis of length 3")
    if not all(np.all(np.isfinite(a)) for a in arrs):
        raise ValueError("xi, ni, w12, xo, no must be finite")
    flat = [np.ascontiguousarray(a.reshape(-1, 3)) for a in arrs]
    n = flat[0].shape[0]
    real, virt = np.empty(n), np.empty(n)
    if medium.albedo_reduced <= 0.0:
        return np.zeros(shape[:-1])
    c_phi, c_e, A, D, sigma_tr, sigma_t, d_e, norm = _constants(medium)
    _general_terms(*flat, c_phi, c_e, A, D, sigma_tr, sigma_t, d_e, real, virt)
    out = norm * (real - virt)
    if clamp:
        out = np.maximum(out, 0.0)
    return out.reshape(shape[:-1])


# ---- the model -------------------------------------------------------------------------------
class DirectionalDipole(Model):
    """Directional dipole (Frisvad, Hachisuka & Kjeldsen 2014), as published, on DESIGN §1's Rd.

    Rd = T12(θi) · π(1 - 2C1_exact(1/η)) · max(0, S'_d(real) - S'_d(virtual)); see the module
    docstring for the equations, the conventions chosen and the clamp.

    Examples
    --------
    >>> from bssrdf_ref import Medium
    >>> m = Medium(1.0, 0.01)
    >>> rd = MODEL.rd(m, [-2.0, 2.0], 0.0, theta_i=45.0)
    >>> bool(rd[1] > rd[0])          # more light on the forward side
    True
    """

    name = "directional-dipole"
    label = "directional dipole"
    reference = ("Frisvad, Hachisuka & Kjeldsen 2014, ACM TOG 34(1) 5:1-5:12, §3-4 "
                 "(ray-source S'_d, modified tangent plane, virtual ray source, distance correction)")
    orders = "all"
    directional = True
    curved_rule = ("its own geometry: the modified tangent plane n_i*, the virtual source mirrored in it, "
                   "and the real-source distance with mu0 = -n_o.w12")

    def domain_issues(self, medium: Medium, theta_i: float = 0.0) -> list[str]:
        issues = []
        if medium.albedo_reduced <= 0.0:
            issues.append("no scattering (sigma_s' = 0): d_e is infinite; Rd returned as 0")
        elif medium.albedo_reduced < 0.01:
            issues.append(f"reduced albedo {medium.albedo_reduced:.3g} < 0.01: far outside diffusion")
        if not 0.5 <= medium.eta <= 2.0:
            issues.append(f"eta = {medium.eta} outside [0.5, 2], where the moment fits at eta and 1/eta hold")
        return issues

    # -- the published, clamped model --
    def _rd(self, medium, x, y, theta_i):
        out = np.empty(x.shape)
        if medium.albedo_reduced <= 0.0 or entry_transmittance(theta_i, medium.eta) == 0.0:
            out.fill(0.0)  # no scattering, or (eta < 1) the beam is totally reflected at entry
            return out
        args = self._args(medium, theta_i)
        _plane_rd(np.ascontiguousarray(x).ravel(), np.ascontiguousarray(y).ravel(), *args, out.reshape(-1))
        return out

    def _exitance_between(self, medium, xi, ni, wi, xo, no, theta_i):
        """T12(θi) · π(1 - 2C1_exact(1/η)) · S_d(xi, ωi; xo) with the paper's general geometry
        (module docstring); the exit-direction integral about ``no``."""
        t12 = entry_transmittance(theta_i, medium.eta)
        xo, no = np.broadcast_arrays(xo, no)
        if medium.albedo_reduced <= 0.0 or t12 == 0.0:
            return np.zeros(xo.shape[:-1])
        w12 = refracted_vector(wi, ni, medium.eta)
        c_phi, c_e, A, D, sigma_tr, sigma_t, d_e, norm = _constants(medium)
        scale = t12 * exit_integral(medium.eta) * norm
        flat_o = np.ascontiguousarray(xo.reshape(-1, 3))
        flat_n = np.ascontiguousarray(no.reshape(-1, 3))
        n = flat_o.shape[0]
        real, virt = np.empty(n), np.empty(n)
        _general_terms(np.broadcast_to(xi, (n, 3)), np.broadcast_to(ni, (n, 3)), np.broadcast_to(w12, (n, 3)),
                       flat_o, flat_n, c_phi, c_e, A, D, sigma_tr, sigma_t, d_e, real, virt)
        d = real - virt
        return np.where(d > 0.0, scale * d, 0.0).reshape(xo.shape[:-1])

    def _pairs(self, medium, xi, ni, wi, xo, no, theta):
        """:meth:`_exitance_between` for every pair at once (each its own T12, ω12 by Snell's law
        in vector form, and n_i*), in one call of the same kernel."""
        n = xi.shape[0]
        if medium.albedo_reduced <= 0.0 or n == 0:
            return np.zeros(n)
        cos_i = np.minimum(-np.sum(wi * ni, axis=-1), 1.0)
        t12 = fresnel_transmittance(cos_i, medium.eta)
        tangent = (wi + cos_i[:, None] * ni) / medium.eta
        cos_t = np.sqrt(np.maximum(1.0 - np.sum(tangent * tangent, axis=-1), 0.0))
        w12 = np.ascontiguousarray(tangent - cos_t[:, None] * ni)
        c_phi, c_e, A, D, sigma_tr, sigma_t, d_e, norm = _constants(medium)
        real, virt = np.empty(n), np.empty(n)
        _general_terms(xi, ni, w12, xo, no, c_phi, c_e, A, D, sigma_tr, sigma_t, d_e, real, virt)
        d = real - virt
        return np.where(d > 0.0, t12 * exit_integral(medium.eta) * norm * d, 0.0)

    def _args(self, medium, theta_i):
        w = refracted_direction(theta_i, medium.eta)
        c_phi, c_e, A, D, sigma_tr, sigma_t, d_e, norm = _constants(medium)
        scale = entry_transmittance(theta_i, medium.eta) * exit_integral(medium.eta) * norm
        return float(w[0]), float(w[2]), scale, c_phi, c_e, A, D, sigma_tr, sigma_t, d_e

    # -- diagnostics --
    def rd_components(self, medium: Medium, x, y=0.0, theta_i: float = 0.0):
        """(real, virtual): the two ray-source terms converted to Rd units, so that
        ``rd = max(0, real - virtual)``. Shapes as :meth:`rd`."""
        from ..validation import as_float_arrays, check_theta_i

        self._check_medium(medium)
        theta_i = check_theta_i(theta_i)
        xa, ya = as_float_arrays(x, y)
        self._warn_domain(medium, theta_i)
        real, virt = np.empty(xa.shape), np.empty(xa.shape)
        if medium.albedo_reduced <= 0.0:
            real.fill(0.0)
            virt.fill(0.0)
            return real, virt
        _plane_terms(np.ascontiguousarray(xa).ravel(), np.ascontiguousarray(ya).ravel(),
                     *self._args(medium, theta_i), real.reshape(-1), virt.reshape(-1))
        return real, virt

    def rd_unclamped(self, medium: Medium, x, y=0.0, theta_i: float = 0.0) -> np.ndarray:
        """real - virtual before the published clamp; negative where the model clamps."""
        real, virt = self.rd_components(medium, x, y, theta_i)
        return real - virt


MODEL = DirectionalDipole()
