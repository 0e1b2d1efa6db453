"""Photon beam diffusion (Habel, Christensen & Jarosz 2013): dipoles integrated along the beam,
plus the exact single-scattering term.

Multiple scattering ([PBD] eq. 5, 12; [CID] eq. 16, 23, 26-27, Table 2, §4.1)
--------------------------------------------------------------------------------
Reduced coefficients σs' = σs(1-g), σt' = σs' + σa, α' = σs'/σt'. Grosjean's diffusion
coefficient D = (2σa + σs')/(3σt'²) [CID eq. 16], σtr = sqrt(σa/D). Boundary: A = (1 + 3C2)/(1 - 2C1)
with d'Eon & Irving's polynomial fits of 2C1, 3C2 at η = n_inside/n_outside [CID eq. 9, §4.1],
extrapolation distance z_b = 2AD, C_φ = (1 - 2C1)/4, C_E = (1 - 3C2)/2 [CID Table 2].

The refracted (reduced) beam is a line source Q(t) = α' σt' e^{-σt' t} per unit length [CID eq. 23].
The source at distance t along the beam, x_r = t ω12 (depth z_r = t cos θt, lateral offset t sin θt),
gets a dipole: its image sits at height z_v = z_r + 2 z_b above the surface on the same vertical
(dipole_geometry's convention), and its exitance at (x, y, 0), a lateral distance ρ away, is
[PBD eq. 5]

    R(ρ, t) = α' [C_φ φ(ρ) + C_E D(-∂φ/∂z)(ρ)]      (dipole_geometry.dipole_exitance times α')

Each dipole is multiplied by κ = 1 - exp(-2σt'(d_r + t)), d_r = |x_r - (x, y, 0)| [PBD eq. 12, a
near-source correction, with the factor 2 as in the authors' code]. Per unit power entering the
medium,

    Rd_ms(x, y) = ∫_0^∞ Q(t) κ(t) R(ρ(t), t) dt.                                          (2)

Oblique incidence: the paper integrates dipoles "along either a normally incident or oblique
beam" ([PBD] Fig. 1b, c); the authors' supplemental code is written for normal incidence
(z_r = t). We place the sources on the refracted beam as above and keep t, the distance along
the beam, in Q and κ. Hence Rd depends on θi beyond T12 (``directional = True``). [UNCERTAIN: the
paper's oblique equations were not available to us; this is the natural reading of Fig. 1c and
of the line-source integral.]

Single scattering ([PBD], the "diffuse exact single-scattering term")
---------------------------------------------------------------------
The paper's single-scattering term is the exact first-order exitance with the *unreduced* σs, σt
and the HG phase function, integrated along the refracted beam from the critical-angle depth on
(identical, at normal incidence, to the authors' ``single_scattering_profile``). It is computed
by the same kernel as the ``single-scattering`` model
(:func:`bssrdf_ref.models.single_scattering.first_order_exitance`).

Conversion to Rd: (2) and the single-scattering integral are per unit power entering; both are
multiplied by the entry transmittance T12(θi). The dipole exitance is already an exitance (all
exit directions, Fresnel in C_φ, C_E). ``rd`` returns T12 (Rd_ms + Rd_ss); ``rd_multiple`` and
``rd_single`` return the two parts.

Quadrature (deterministic instead of the paper's MIS of exponential and equiangular samples,
[PBD] eq. 10-11): t = t* + h sinh u, t* = s x the foot of the perpendicular from (x, y, 0) on the
beam line, h its length, so d_r = h cosh u and dt = d_r du (the deterministic analogue of
equiangular sampling: it flattens the 1/d_r peak for every r). Along the beam the attenuation
exponent σt' t + σtr d_r = σt' t* + P e^u + M e^{-u} (P = (σt' + σtr) h/2, M = (σtr - σt') h/2) is
convex in u, so the range (where it lies within L + ln(1 + r/h) of its minimum over t >= 0,
L = 18) and the panel breaks (a change of DE = 20 per panel, the analogue of exponential
sampling) are explicit roots of a quadratic in e^u; panels are also at most W = 3 wide in u,
at most 2 wide where the exponent changes by more than 3 across them (far from t* the map
makes the exponential doubly exponential in u), and the κ exponent changes by at most 40 per
panel. Each panel gets n = 14 Gauss-Legendre nodes: one or two panels per point for
|x|, |y| <= 16 mfp. Measured relative error of Rd_ms <= 1e-7 against adaptive quadrature
(scipy, on dipole_geometry.dipole_exitance) over θi in [0, 89°], η in {1, 1.3, 1.5},
α' in [0.01, 1], g in {0, 0.9}, r in [1e-5, 16] mfp, grazing forward points included; the tests
check that doubling n changes Rd_ms by < 1e-6.

Behaviour at r -> 0: with κ, Rd_ms diverges logarithmically (κ ~ 4σt' t removes one power of
1/t from the 1/t² flux of the real source); Rd_ss diverges as 1/r (see the single-scattering
module). As there, points closer than R_FLOOR = 1e-9/σt to the entry point are moved out to that
distance, so every value is finite.

Boundary constants: the fits are bssrdf_ref.fresnel.fresnel_moment_fit (the same polynomials as
the authors' QC1x2/QC2x3); at η = 1 exactly ours takes the η <= 1 branch of 2C1 (0.0002) where
QC1x2 takes the η > 1 one (0.0043), a 0.4% difference in C_φ and z_b.

Measured (η = 1, g = 0, θi = 0): ∫ Rd dA = 0.1281, 0.4748, 0.8414, 1.0056 for α = 0.5, 0.9, 0.99,
0.999, against the exact plane albedo 0.1152, 0.4150, 0.7527, 0.9129 (+10% to +14%; above 1 at
α = 0.999). The κ-corrected dipole integral alone (0.0514, 0.3367, 0.6895, 0.8524) exceeds the
exact multiple-scattering part (0.0385, 0.2769, 0.6008, 0.7596); without κ it would be 0.0627,
0.3815, 0.7483, 0.9129, nearly the whole albedo, so κ does not remove the single scattering the
dipoles already hold and the exact single-scattering term is counted twice, in part.

On a curved surface (:meth:`Model.exitance_between`) the model is evaluated at the chord: its
plane Rd(x, y) at the chord length |x_o - x_i| and the chord's azimuth from the plane of
incidence (:meth:`Model._rd_at_chord`), single scattering included; the papers give no rule of
their own for a curved surface.

Total: ∫ Rd dA has no closed form because of κ, but each dipole's plane integral depends only
on its depth, and the κ-free and real-source parts are elementary (∫ e^{-βd}/d² etc.); the one
cross term (κ times the image) is a 1D radial integral. :meth:`total` evaluates this
(t, radius) double integral (independent of the surface quadrature of ``rd``) plus the exact
single-scattering total.

References
----------
[PBD] Habel, Christensen, Jarosz 2013, "Photon beam diffusion: a hybrid Monte Carlo method for
subsurface scattering", CGF 32(4) (EGSR), eq. 5, 10-12 and the single-scattering term; the
authors' supplemental MATLAB code (PBD_profile.m, single_scattering_profile.m, improved_dipole.m,
QC1x2.m, QC2x3.m), whose equation references are the ones cited here. (Pixar's page notes "Equation
13 amended July 2013"; we could not see which version the code follows.)
[CID] Habel, Christensen, Jarosz 2013, "Classical and improved diffusion theory for subsurface
scattering", Disney Research technical report, eq. 9, 16, 23, 26-27, Table 2.

Examples
--------
>>> from bssrdf_ref import Medium
>>> m = Medium(sigma_s=1.0, sigma_a=0.01)
>>> ms = MODEL.rd_multiple(m, [1.0, 4.0])
>>> bool(ms[0] > ms[1] > 0)
True
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from scipy import integrate, special

from ..fresnel import boundary_coefficients, entry_transmittance, refracted_direction
from ..medium import Medium
from ..validation import as_float_arrays, check_theta_i
from .base import Model
from .single_scattering import R_FLOOR, _clamp_point, first_order_exitance, first_order_total

__all__ = ["PhotonBeamDiffusion", "MODEL", "pbd_parameters"]

_INV_4PI = 1.0 / (4.0 * math.pi)

_ORDER = 14  # Gauss-Legendre nodes per panel
_W = 3.0  # max panel width in u
_DE = 20.0  # max change of the attenuation exponent per panel
_DK = 40.0  # max change of the kappa exponent 2 σt' (t + d_r) per panel
_L = 18.0  # range: exponent within L + ln(1 + r/h) of its minimum
_DV = 3.0  # a panel whose exponent changes by more than this is at most _WV wide in u
_WV = 2.0
_CFG = (_W, _DE, _DK, _L, _DV, _WV)


def pbd_parameters(medium: Medium) -> dict:
    """α', σt', D (Grosjean), σtr, z_b, C_φ, C_E of the multiple-scattering term ([CID] §4)."""
    sp = medium.sigma_s_reduced
    stp = medium.sigma_t_reduced
    D = (2.0 * medium.sigma_a + sp) / (3.0 * stp * stp)
    bc = boundary_coefficients(medium.eta, "fit")
    return {
        "alpha_p": sp / stp,
        "sigma_t_p": stp,
        "D": D,
        "sigma_tr": math.sqrt(medium.sigma_a / D),
        "z_b": 2.0 * bc.A * D,
        "c_phi": bc.c_phi,
        "c_e": bc.c_e,
    }


@njit(cache=True)
def _root_plus(k, p, m):
    """Larger X > 0 with p X + m / X = k."""
    q = math.sqrt(max(k * k - 4.0 * p * m, 0.0))
    return (k + q) / (2.0 * p)


@njit(cache=True)
def _root_minus(k, p, m):
    """Smaller X > 0 with p X + m / X = k (m > 0)."""
    q = math.sqrt(max(k * k - 4.0 * p * m, 0.0))
    return 2.0 * m / (k + q)


@njit(cache=True)
def _ms_point(x, y, s, c, stp, sigma_tr, D, z_b, c_phi, c_e, xg, wg, w_max, de, dk, el, dv, wv):
    """∫ σt' e^{-σt' t} κ E_dipole dt at one (clamped) point, i.e. (2) divided by α'².

    Along t = t* + h sinh u (X = e^u) the attenuation exponent is
    σt' t + σtr d_r = σt' t* + P X + M / X,  P = (σt' + σtr) h / 2,  M = (σtr - σt') h / 2,
    convex in u: the range (exponent within el + ln(r/h) of its minimum over t >= 0) and the panel
    breaks (exponent change <= de) are explicit roots of P X² - k X + M = 0.
    """
    t_star = s * x
    h = math.sqrt(y * y + c * c * x * x)
    r = math.sqrt(x * x + y * y)
    pp = 0.5 * (stp + sigma_tr) * h
    mm = 0.5 * (sigma_tr - stp) * h
    x_lo = math.exp(math.asinh(-t_star / h))  # t = 0
    x_m = x_lo
    if mm > 0.0:
        x_m = max(math.sqrt(mm / pp), x_lo)
    f_min = pp * x_m + mm / x_m
    k_end = f_min + el + math.log(1.0 + r / h)
    x_hi = _root_plus(k_end, pp, mm)
    x_a = x_lo
    if mm > 0.0 and x_m > x_lo:
        x_a = max(x_lo, _root_minus(k_end, pp, mm))
    u = math.log(x_a)
    u_hi = math.log(x_hi)
    ew = math.exp(w_max)
    ewv = math.exp(wv)
    kap_x = 20.0 / (stp * h)  # kappa saturates once 2 σt' (t + d) > 40; t + d = t* + h X
    kap_step = 0.5 * dk / (stp * h)
    a_phi = c_phi * _INV_4PI / D
    a_e = c_e * _INV_4PI
    n = xg.shape[0]
    total = 0.0
    xu = x_a
    min_du = 1e-6 * (u_hi - u) + 1e-12  # progress guarantee: at most ~1e6 panels, never an endless loop
    while u < u_hi:
        f_u = pp * xu + mm / xu
        if xu < x_m:  # exponent decreasing: go down by de, or to the minimum
            x_next = x_m if f_u - de <= f_min else _root_minus(f_u - de, pp, mm)
        else:
            x_next = _root_plus(f_u + de, pp, mm)
        x_next = min(x_next, xu * ew)
        if abs(pp * x_next + mm / x_next - f_u) > dv:  # the exponent varies: keep the panel narrow
            x_next = min(x_next, xu * ewv)
        if t_star + h * xu < kap_x:  # resolve kappa where it has not saturated
            x_next = min(x_next, xu + kap_step)
        u_next = min(math.log(x_next), u_hi)
        if u_next <= u + min_du:  # a root that rounds back onto xu (e.g. at the exponent's minimum)
            u_next = min(u + min_du, u_hi)
        width = u_next - u
        acc = 0.0
        for j in range(n):
            eu = math.exp(u + 0.5 * width * (xg[j] + 1.0))
            ieu = 1.0 / eu
            t = max(t_star + 0.5 * h * (eu - ieu), 0.0)
            d = 0.5 * h * (eu + ieu)  # d_r; dt = d du
            z_r = t * c
            z_v = z_r + 2.0 * z_b
            d_v = math.sqrt(d * d + 4.0 * z_b * (z_r + z_b))  # rho² + z_v², rho² = d² - z_r²
            q = d / d_v
            e_r = math.exp(-(stp * t + sigma_tr * d))  # Q(t)/σt' times e^{-σtr d_r}
            e_v = math.exp(-(stp * t + sigma_tr * d_v))
            # (C_phi phi + C_E flux) d_r, d_r multiplied in to keep it bounded
            ed = (a_phi * (e_r - q * e_v)
                  + a_e * (z_r * (1.0 + sigma_tr * d) * e_r / (d * d)
                           + z_v * (1.0 + sigma_tr * d_v) * e_v * q / (d_v * d_v)))
            arg = 2.0 * stp * (d + t)
            if arg < 40.0:
                ed *= -math.expm1(-arg)  # kappa
            acc += wg[j] * ed
        total += 0.5 * width * acc
        u = u_next
        xu = math.exp(u)
    return stp * total


@njit(cache=True)
def _ms_kernel(x, y, s, c, stp, sigma_tr, D, z_b, c_phi, c_e, r_floor, xg, wg, w_max, de, dk, el, dv, wv, out):
    for i in range(x.shape[0]):
        xi, yi = _clamp_point(x[i], y[i], r_floor)
        out[i] = _ms_point(xi, yi, s, c, stp, sigma_tr, D, z_b, c_phi, c_e, xg, wg, w_max, de, dk, el, dv, wv)
    return out


def _flat(x, y):
    shape = np.broadcast(x, y).shape
    xf = np.ascontiguousarray(np.broadcast_to(x, shape), dtype=np.float64).ravel()
    yf = np.ascontiguousarray(np.broadcast_to(y, shape), dtype=np.float64).ravel()
    return shape, xf, yf


def multiple_scattering_exitance(medium: Medium, x, y, theta_i: float, order: int = _ORDER):
    """Rd_ms of (2) per unit power entering (without T12)."""
    shape, xf, yf = _flat(np.asarray(x, dtype=np.float64), np.asarray(y, dtype=np.float64))
    out = np.zeros(xf.shape[0])
    p = pbd_parameters(medium)
    if p["alpha_p"] == 0.0:
        return out.reshape(shape)
    w12 = refracted_direction(theta_i, medium.eta)
    xg, wg = np.polynomial.legendre.leggauss(int(order))
    _ms_kernel(xf, yf, float(w12[0]), float(-w12[2]), p["sigma_t_p"], p["sigma_tr"], p["D"], p["z_b"],
               p["c_phi"], p["c_e"], R_FLOOR / medium.sigma_t, xg, wg, *_CFG, out)
    return (p["alpha_p"] ** 2 * out).reshape(shape)


def _ms_total(medium: Medium, theta_i: float) -> float:
    """∫ Rd_ms dA per unit power entering, by the (depth, radius) integral of the module docstring.

    For a dipole at depth z (z_v = z + 2 z_b), with β = σtr + 2σt' and the plane integrals
    ∫ φ_r dA = e^{-σtr z}/(2Dσtr), ∫ flux_r dA = e^{-σtr z}/2 (and the same for the image),
        ∫ κ E dA = P(z) - e^{-2σt' t} [K_r(z) + K_v(z)],
        P   = C_φ (e^{-σtr z} - e^{-σtr z_v})/(2Dσtr) + C_E (e^{-σtr z} + e^{-σtr z_v})/2,
        K_r = C_φ e^{-βz}/(2Dβ) + (C_E/2)(e^{-βz} - 2σt' z E1(βz)),
        K_v = ∫_z^∞ e^{-2σt' d_r} [-C_φ e^{-σtr d_v}/(2D d_v) + C_E z_v (1+σtr d_v) e^{-σtr d_v}/(2 d_v³)] d_r dd_r,
    d_v² = d_r² - z² + z_v². The t integral and the K_v integral use Gauss-Laguerre rules.
    """
    p = pbd_parameters(medium)
    ap, stp, D, str_, zb = p["alpha_p"], p["sigma_t_p"], p["D"], p["sigma_tr"], p["z_b"]
    cphi, ce = p["c_phi"], p["c_e"]
    if ap == 0.0:
        return 0.0
    c = float(-refracted_direction(theta_i, medium.eta)[2])
    beta = str_ + 2.0 * stp

    def expm1_ratio(a, b):  # (1 - e^{-a b})/a, -> b as a -> 0
        return b if a == 0.0 else -math.expm1(-a * b) / a

    # radial nodes for K_v: d_r = z + q / (2 σt'), Gauss-Laguerre in q
    q, wq = special.roots_laguerre(60)

    def per_depth(t):
        z = t * c
        zv = z + 2.0 * zb
        ez = math.exp(-str_ * z)
        P = cphi * ez * expm1_ratio(str_, 2.0 * zb) / (2.0 * D) + ce * (ez + ez * math.exp(-2.0 * str_ * zb)) / 2.0
        bz = beta * z
        e1 = 0.0 if z == 0.0 else z * special.exp1(bz)
        Kr = cphi * math.exp(-bz) / (2.0 * D * beta) + 0.5 * ce * (math.exp(-bz) - 2.0 * stp * e1)
        dr = z + q / (2.0 * stp)
        dv = np.sqrt(dr * dr - z * z + zv * zv)
        ev = np.exp(-str_ * dv)
        g = (-cphi * ev / (2.0 * D * dv) + ce * zv * (1.0 + str_ * dv) * ev / (2.0 * dv**3)) * dr
        Kv = math.exp(-2.0 * stp * z) * float(np.dot(wq, g)) / (2.0 * stp)
        return P - math.exp(-2.0 * stp * t) * (Kr + Kv)

    f = lambda t: stp * math.exp(-stp * t) * per_depth(t)  # noqa: E731
    val = 0.0
    edges = [0.0, 0.1 / stp, 1.0 / stp, 4.0 / stp, 12.0 / stp, 40.0 / stp, 80.0 / stp]
    for lo, hi in zip(edges[:-1], edges[1:]):
        v, _ = integrate.quad(f, lo, hi, epsabs=0.0, epsrel=1e-11, limit=200)
        val += v
    return ap * ap * val


class PhotonBeamDiffusion(Model):
    """Photon beam diffusion, Habel et al. 2013: multiple (dipoles along the beam) + single scattering.

    ``order`` is the Gauss-Legendre order per panel of the multiple-scattering quadrature
    (default 14); ``ss_order`` that of the single-scattering kernel (default 16).
    """

    name = "photon-beam-diffusion"
    label = "photon beam diffusion"
    reference = "Habel, Christensen & Jarosz 2013, EGSR (eq. 5, 12) + Disney TR (eq. 9, 16, 23, 26-27, Table 2)"
    orders = "all"
    directional = True
    curved_rule = "the plane model at the chord |x_o - x_i|, at its azimuth from the plane of incidence"

    def __init__(self, order: int = _ORDER, ss_order: int = 16):
        self.order = int(order)
        self.ss_order = int(ss_order)

    # ---- public parts ---------------------------------------------------------------------
    def rd_multiple(self, medium: Medium, x, y=0.0, theta_i: float = 0.0) -> np.ndarray:
        """The multiple-scattering part T12 Rd_ms(x, y) alone (validated like :meth:`rd`)."""
        return self._public(self._rd_ms, medium, x, y, theta_i)

    def rd_single(self, medium: Medium, x, y=0.0, theta_i: float = 0.0) -> np.ndarray:
        """The single-scattering part T12 Rd_ss(x, y) alone (= the ``single-scattering`` model)."""
        return self._public(self._rd_ss, medium, x, y, theta_i)

    def total_multiple(self, medium: Medium, theta_i: float = 0.0) -> float:
        """∫ T12 Rd_ms dA (see :func:`_ms_total`)."""
        self._check_medium(medium)
        theta_i = check_theta_i(theta_i)
        t12 = entry_transmittance(theta_i, medium.eta)
        return 0.0 if t12 <= 0.0 else t12 * _ms_total(medium, theta_i)

    # ---- Model interface ------------------------------------------------------------------
    def _rd(self, medium, x, y, theta_i):
        return self._rd_ms(medium, x, y, theta_i) + self._rd_ss(medium, x, y, theta_i)

    def _total(self, medium, theta_i):
        t12 = entry_transmittance(theta_i, medium.eta)
        if t12 <= 0.0:
            return 0.0
        return t12 * (_ms_total(medium, theta_i) + first_order_total(medium, theta_i))

    def _exitance_between(self, medium, xi, ni, wi, xo, no, theta_i):
        """At the chord (:meth:`Model._rd_at_chord`): the plane's Rd(x, y) at (x, y) = r (cos φ, sin φ),
        r = |xo - xi|, φ the chord's azimuth from the plane of incidence. The paper places its
        dipoles along the refracted beam below a plane and gives no rule for a curved surface; a
        stated choice, as renderers evaluate their profiles at the chord."""
        return self._rd_at_chord(medium, xi, ni, wi, xo, theta_i)

    # ---- helpers --------------------------------------------------------------------------
    def _public(self, fn, medium, x, y, theta_i):
        self._check_medium(medium)
        theta_i = check_theta_i(theta_i)
        xa, ya = as_float_arrays(x, y)
        self._warn_domain(medium, theta_i)
        return np.asarray(fn(medium, xa, ya, theta_i), dtype=np.float64)

    def _rd_ms(self, medium, x, y, theta_i):
        t12 = entry_transmittance(theta_i, medium.eta)
        if t12 <= 0.0:
            return np.zeros(np.broadcast(x, y).shape)
        return t12 * multiple_scattering_exitance(medium, x, y, theta_i, self.order)

    def _rd_ss(self, medium, x, y, theta_i):
        t12 = entry_transmittance(theta_i, medium.eta)
        if t12 <= 0.0:
            return np.zeros(np.broadcast(x, y).shape)
        return t12 * first_order_exitance(medium, x, y, theta_i, self.ss_order)


MODEL = PhotonBeamDiffusion()
