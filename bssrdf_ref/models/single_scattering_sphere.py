"""Exact first-order (single) scattering of the pencil beam in a homogeneous sphere (DESIGN §1,
issue 28 "Exact checks"), as exitance per unit area of the sphere and as averages over the
tracer's bins of the surface chart (:class:`bssrdf_ref.geometry.Sphere`).

The sphere has radius R and centre c = (0, 0, -R); the beam (unit power) hits P = 0 at θi,
enters with T12(θi) and travels along ω12 = (s, 0, -cθ), s = sin θt, cθ = cos θt. All chords of
a sphere that meet its surface at a cosine μ have the length 2Rμ and meet it again at μ, so:

The beam segments. The unscattered beam crosses the chord of length L = 2R cθ to P1, where a
fraction R_b = F_r(cθ; 1/η) is reflected onto the next chord (the same incidence, never total
internal reflection since sin θt < 1/η); segment j is segment 0 rotated about the axis through c
along y by j(π - 2θt), with the weight W_j = (R_b e^{-σt L})^j. The part that leaves unscattered
is not single scattering (a total of its own).

The paths out. A photon scattered once at V = t ω12 (density σs e^{-σt t}, t in [0, L]) into ω
(HG phase p(ω12·ω), g = medium.g) reaches the surface at Q at distance d, meets it at
μ = ω·n(Q), leaves with T21(μ) = 1 - F_r(μ; 1/η), and the rest reflects along chords of length
2Rμ: after k reflections it leaves at Q_k, Q rotated by k(π - 2θ) about c in the plane (c, V, ω)
(θ = acos μ), with the weight R(μ)^k T21(μ) e^{-σt (d + 2kRμ)}. Under total internal reflection
(μ < μc = sqrt(1 - 1/η²)) no order ever leaves.

Exitance at a surface point X, per unit area of the sphere (segment 0; the others rotated):

    E(X) = T12 Σ_j W_j Σ_k ∫_0^L σs e^{-σt t} Σ_{ω: Q_k(V, ω) = X} p(ω12·ω) R^k T21 e^{-σt (d + 2kRμ)} dω/dA dt.   (1)

k = 0: ω = (X - V)/d, dω/dA = μ/d², and (1) is the half-space's integral (1) of
:mod:`bssrdf_ref.models.single_scattering` on the finite chord, with μ = (a - b t)/d,
a = |X|²/(2R) = X·n(X), b = ω12·n(X); the set of t with μ >= μc is an interval (V in the cone of
half-angle θc about -n(X) with apex X), its ends where μ = μc found as roots of a quadratic. The
same quadrature: t = t* + h sinh u (t* = ω12·X, h the distance of X from the beam line), panels
in u by the growth of σt (t + d), the ends at μ = μc mapped u = u_c ± w v².

k >= 1: directions out of V are (β, ψ): the angle β from the outward radial e_r = (V - c)/b and
the azimuth ψ of the plane (c, V, ω) about e_r. With q = b/R and sin θ = q sin β (sine rule), the
k-th exit point lies in that plane at the angle A_k(β) = β - θ + k(π - 2θ) from e_r, so with Θ the
angle of X from e_r the solutions are A_k(β) ≡ ±Θ (mod 2π), and

    dω/dA = sin β / (R² sin Θ |A_k'(β)|),   A_k' = 1 - (2k + 1) q cos β / cos θ.

A_k' increases with β (d/dβ [cos β / cos θ] = -(1 - q²) sin β / cos³θ <= 0), so A_k is convex,
with its one minimum (the caustic) at cos β* = sqrt((1 - q²) / (q² ((2k + 1)² - 1))) when
(2k + 1) q > 1; the roots are found on its monotone pieces (cut at the critical angle) by
safeguarded Newton. The k >= 1 part of (1) is a Gauss-Legendre rule in t (panels of ``T_PANELS``
x ``T_ORDER``): its integrand has integrable 1/sqrt peaks where a caustic passes X, which the
bin averages smooth; the orders k stop where R(μ_min)^k e^{-2kσtRμ_min} < EPS (μ_min the smallest
cosine a direction from V can meet), the beam segments where W_j < EPS.

Total (independent of any binning): integrating over ω first, and summing the orders and the
segments as geometric series,

    ∫ E dA = T12 / (1 - R_b e^{-σt L}) ∫_0^L dt σs e^{-σt t} ∫_0^π dβ sin β Φ(β) T21(μ) e^{-σt d}
             / (1 - R(μ) e^{-2σtRμ}),   d = Rμ - b cos β,                                       (2)

Φ(β) = ∫ p dψ in closed form (complete elliptic integral, :func:`first_order._azimuthal_hg`).

Bin averages. A bin's escaped weight is the integral of E dA over its cells: strips
u in [u_k, u_{k+1}], |v| < w/2 and map cells in the chart (u, v) with dA = J du dv, annuli in
(ρ, φ) with dA = R sin(ρ/R) dρ dφ, by the embedded-subdivision cubature of
:mod:`profiles.bin_average` (Davis & Rabinowitz 1984 §5.4): n x n Gauss-Legendre on a cell
against the sum over its quarters, the cells with the largest error quartered until each bin
meets its tolerance. The k = 0 part (1/ρ-singular at P and where the beam segments meet the
surface) is integrated so to RTOL; the k >= 1 part on a fixed K1_NODES x K1_NODES rule per cell
and the fixed rule in t. Measured against a finer rule (64 x 8 in t, 8 x 8 per cell) on 24
strip bins of a sphere of R σt = 1 (σs = 0.9, σa = 0.1, η = 1.3): the k >= 1 part's error is
<= 3.5e-3 of a bin's total at θi = 0, g = 0, but up to 3.6e-2 in the backward bins at θi = 45°,
g = 0.5, where k >= 1 carries up to half of the bin (its t-integrand has 1/sqrt peaks where a
caustic passes the point, which a fixed rule resolves slowly). The average divides by :meth:`Sphere.cell_area` / :meth:`Sphere.annulus_area`, as the
tracer's tallies do.

Conversion to the one quantity: (1) is already exitance per unit area of the sphere per unit
incident power (T12, T21 and the solid angle at exit included). All parameters are the
unreduced σs, σt, g.

References
----------
Hanrahan & Krueger 1993 (first order); Jensen et al. 2001 (L^(1)); van de Hulst, *Multiple Light
Scattering* (1980), §3 (first-order escape from a sphere); Davis & Rabinowitz, *Methods of
Numerical Integration* (1984), §5.4.

Examples
--------
>>> from bssrdf_ref import Medium
>>> from bssrdf_ref.geometry import Sphere
>>> m, sph = Medium(sigma_s=1.0, sigma_a=0.1, eta=1.3), Sphere(2.0)
>>> e = sphere_single_exitance(m, sph, [0.5, 1.0, 3.0], 0.0, 45.0)
>>> bool(e[0] > e[1] > e[2] > 0)
True
"""

from __future__ import annotations

import math
import warnings

import numpy as np
from numba import njit
from scipy import integrate

from ..fresnel import entry_transmittance, fresnel_reflectance, refracted_direction
from ..geometry import Sphere
from ..medium import Medium
from .first_order import (_DE, _L, _ORDER, _W, _W1, R_FLOOR, _azimuthal_hg, _gauss_legendre, _hg_backward,
                          _t21_inside)

__all__ = ["sphere_single_exitance", "sphere_strip_averages", "sphere_annulus_averages", "sphere_map_averages",
           "sphere_single_total", "EPS", "T_PANELS", "T_ORDER", "K1_NODES", "RTOL"]

#: beam segments j are summed while their weight W_j is at least EPS, and the orders k >= 1 of
#: a segment while the bound R(μ_min)^k e^{-2kσtRμ_min} W_j is at least EPS
EPS = 1e-9
#: Gauss-Legendre rule in t of the k >= 1 part: panels x points
T_PANELS = 8
T_ORDER = 6
#: Gauss-Legendre nodes per direction of a cell in the k >= 1 part of a bin integral
K1_NODES = 3
#: default relative tolerance of a bin average
RTOL = 1e-4
#: the k >= 1 part's t-range ends where e^{-σt t} < e^{-T_CUT}
T_CUT = 30.0
_SAFETY = 10.0  # an embedded estimate |fine - coarse| times this is a cell's error estimate
_NODES = 4  # Gauss-Legendre nodes per direction in a cell
_MAX_CELLS = 200_000
_MAX_LEVELS = 30
_K_CAP = 400

PART_K0 = 1
PART_K1 = 2


# ---- the point density ------------------------------------------------------------------------------------------

@njit(cache=True)
def _reflectance_inside(mu, eta):
    return 1.0 - _t21_inside(mu, eta)


@njit(cache=True)
def _hg(cos_t, g):
    b = 1.0 + g * g - 2.0 * g * cos_t
    return (1.0 - g * g) / (4.0 * math.pi * b * math.sqrt(b))


@njit(cache=True)
def _k0_integrand(uu, t_star, h, a, bb, sigma_t, eta, g, fresnel):
    """Integrand of the k = 0 term of (1) in u (t = t* + h sinh u, dt = d du), without σs."""
    eu = math.exp(uu)
    ieu = 1.0 / eu
    t = t_star + 0.5 * h * (eu - ieu)
    d = 0.5 * h * (eu + ieu)
    mu = (a - bb * t) / d
    if mu <= 0.0:
        return 0.0
    f = math.exp(-sigma_t * (t_star + h * eu)) * _hg_backward(eu, g) * mu / d
    if fresnel:
        f *= _t21_inside(mu, eta)
    return f


@njit(cache=True)
def _k0_panel(u0, width, mode, t_star, h, a, bb, sigma_t, eta, g, fresnel, xg, wg):
    """One panel [u0, u0 + width]: mode 0 plain, 1 mapped u = u0 + w v², 2 mapped u = u0 + w (1 - v²)."""
    acc = 0.0
    for j in range(xg.shape[0]):
        v = 0.5 * (xg[j] + 1.0)
        if mode == 0:
            uu = u0 + width * v
            wj = 0.5 * width * wg[j]
        elif mode == 1:
            uu = u0 + width * v * v
            wj = width * v * wg[j]
        else:
            uu = u0 + width * (1.0 - v * v)
            wj = width * v * wg[j]
        acc += wj * _k0_integrand(uu, t_star, h, a, bb, sigma_t, eta, g, fresnel)
    return acc


@njit(cache=True)
def _k0_interval(a, bb, t_star, h2, length, mu_c):
    """The t in [0, L] whose path to X meets it at μ >= μc: (t_A, t_B, A is a root, B is a root, empty)."""
    if mu_c <= 0.0:
        return 0.0, length, False, False, False
    # Q(t) = (a - bb t)² - μc² ((t - t*)² + h²) >= 0
    m2 = mu_c * mu_c
    qa = bb * bb - m2
    qb = -2.0 * a * bb + 2.0 * m2 * t_star
    qc = a * a - m2 * (t_star * t_star + h2)
    pts = np.empty(4)
    npts = 0
    pts[npts] = 0.0
    npts += 1
    disc = qb * qb - 4.0 * qa * qc
    if disc >= 0.0 and (qa != 0.0 or qb != 0.0):
        sq = math.sqrt(disc)
        qq = -0.5 * (qb + (sq if qb >= 0.0 else -sq))
        roots = np.empty(2)
        nr = 0
        if qa != 0.0:
            roots[nr] = qq / qa
            nr += 1
        if qq != 0.0:
            roots[nr] = qc / qq
            nr += 1
        for i in range(nr):
            if 0.0 < roots[i] < length:
                pts[npts] = roots[i]
                npts += 1
    pts[npts] = length
    npts += 1
    srt = np.sort(pts[:npts])
    t_a, t_b = -1.0, -1.0
    ra, rb = False, False
    for i in range(npts - 1):
        lo, hi = srt[i], srt[i + 1]
        if hi <= lo:
            continue
        tm = 0.5 * (lo + hi)
        if qa * tm * tm + qb * tm + qc >= 0.0 and a - bb * tm > 0.0:
            if t_a < 0.0:
                t_a, ra = lo, i > 0
            t_b, rb = hi, i + 1 < npts - 1
    if t_a < 0.0:
        return 0.0, 0.0, False, False, True
    return t_a, t_b, ra, rb, False


@njit(cache=True)
def _k0_point(x0, x1, x2, radius, s, c, sigma_s, sigma_t, g, eta, mu_c, h_floor, xg, wg):
    """The k = 0 term of (1) for segment 0 at the surface point X = (x0, x1, x2), without T12."""
    length = 2.0 * radius * c
    t_star = s * x0 - c * x2
    r2 = x0 * x0 + x1 * x1 + x2 * x2
    h2 = max(r2 - t_star * t_star, 0.0)
    h = max(math.sqrt(h2), h_floor)
    a = 0.5 * r2 / radius
    bb = (s * x0 - c * (x2 + radius)) / radius
    t_a, t_b, ra, rb, empty = _k0_interval(a, bb, t_star, h2, length, mu_c)
    if empty:
        return 0.0
    fresnel = eta != 1.0
    u_a = math.asinh((t_a - t_star) / h)
    u_b = math.asinh((t_b - t_star) / h)
    e_a = math.exp(u_a)
    if sigma_t * (t_star + h * e_a) > 745.0:
        return 0.0
    u_cap = math.log(e_a + _L / (sigma_t * h))
    if u_cap < u_b:
        u_b, rb = u_cap, False
    span = u_b - u_a
    if span <= 0.0:
        return 0.0
    de_h = _DE / (sigma_t * h)
    wl = 0.0
    if ra:
        wl = min(_W1, 0.5 * span if rb else span, math.log(e_a + de_h) - u_a)
    wr = 0.0
    if rb:
        wr = min(_W1, 0.5 * span if ra else span)
        e_b = math.exp(u_b)
        if e_b - de_h > 0.0:
            wr = min(wr, u_b - math.log(e_b - de_h))
    total = 0.0
    if wl > 0.0:
        total += _k0_panel(u_a, wl, 1, t_star, h, a, bb, sigma_t, eta, g, fresnel, xg, wg)
    if wr > 0.0:
        total += _k0_panel(u_b - wr, wr, 2, t_star, h, a, bb, sigma_t, eta, g, fresnel, xg, wg)
    u = u_a + wl
    u_end = u_b - wr
    while u < u_end:
        u_next = min(math.log(math.exp(u) + de_h), u + _W, u_end)
        total += _k0_panel(u, u_next - u, 0, t_star, h, a, bb, sigma_t, eta, g, fresnel, xg, wg)
        u = u_next
    return sigma_s * total


@njit(cache=True)
def _angle_k(beta, q, k):
    th = math.asin(min(q * math.sin(beta), 1.0))
    return beta - th + k * (math.pi - 2.0 * th)


@njit(cache=True)
def _angle_k_slope(beta, q, k):
    sb = q * math.sin(beta)
    ct = math.sqrt(max(1.0 - sb * sb, 0.0))
    return 1.0 - (2 * k + 1) * q * math.cos(beta) / ct


@njit(cache=True)
def _solve_angle(target, b0, b1, q, k, increasing):
    """β in [b0, b1] with A_k(β) = target, A_k monotone there: Newton steps kept inside a bisection bracket."""
    lo, hi = b0, b1
    x = 0.5 * (lo + hi)
    for _ in range(100):
        f = _angle_k(x, q, k) - target
        if abs(f) < 1e-14:
            break
        if (f < 0.0) == increasing:
            lo = x
        else:
            hi = x
        d = _angle_k_slope(x, q, k)
        xn = x - f / d if d != 0.0 else 0.5 * (lo + hi)
        if not (lo < xn < hi):
            xn = 0.5 * (lo + hi)
        step = abs(xn - x)
        x = xn
        if step < 1e-14 or hi - lo < 1e-14:
            break
    return x


@njit(cache=True)
def _k1_piece(b0, b1, k, q, b, theta_x, sin_th, w12r, w12p, radius, sigma_t, g, eta, mu_c, eps):
    """The roots of A_k(β) ≡ ±Θ (mod 2π) on a monotone piece [b0, b1] of A_k and their terms of (1)."""
    if b1 - b0 <= 0.0:
        return 0.0
    # the smallest cosine on the piece (largest sin β) bounds its weight
    sb_max = 1.0 if b0 < 0.5 * math.pi < b1 else max(math.sin(b0), math.sin(b1))
    sq = q * sb_max
    mu_lo = max(math.sqrt(max(1.0 - sq * sq, 0.0)), mu_c)
    if _reflectance_inside(mu_lo, eta) ** k * math.exp(-2.0 * k * sigma_t * radius * mu_lo) < eps:
        return 0.0
    a0, a1 = _angle_k(b0, q, k), _angle_k(b1, q, k)
    increasing = a1 > a0
    amin, amax = min(a0, a1), max(a0, a1)
    two_pi = 2.0 * math.pi
    total = 0.0
    for side in range(2):
        sgn = 1.0 if side == 0 else -1.0
        base = sgn * theta_x
        m0 = int(math.ceil((amin - base) / two_pi))
        m1 = int(math.floor((amax - base) / two_pi))
        for m in range(m0, m1 + 1):
            beta = _solve_angle(base + two_pi * m, b0, b1, q, k, increasing)
            sbeta, cbeta = math.sin(beta), math.cos(beta)
            st = q * sbeta
            mu = math.sqrt(max(1.0 - st * st, 0.0))
            if mu < mu_c:
                continue
            slope = abs(_angle_k_slope(beta, q, k))
            if slope < 1e-300:
                continue
            w = _reflectance_inside(mu, eta) ** k * _t21_inside(mu, eta)
            d0 = radius * mu - b * cbeta
            cos_sc = cbeta * w12r + sgn * sbeta * w12p
            total += (_hg(cos_sc, g) * w * math.exp(-sigma_t * (d0 + 2.0 * k * radius * mu))
                      * sbeta / (radius * radius * sin_th * slope))
    return total


@njit(cache=True)
def _k1_at_source(t, x0, x1, x2, n0, n1, n2, radius, s, c, sigma_t, g, eta, mu_c, k_max, eps):
    """Σ_{k>=1} Σ_roots of (1) at one scattering point V = t ω12 and exit point X (normal n), without σs e^{-σt t}."""
    vx, vz = t * s, radius - t * c  # V - c
    b = math.sqrt(vx * vx + vz * vz)
    if b < 1e-12 * radius:
        return 0.0
    q = b / radius
    ex, ez = vx / b, vz / b  # e_r (its y component is 0)
    cos_th = ex * n0 + ez * n2
    # e_Θ = (n - cos Θ e_r) / sin Θ
    px, py, pz = n0 - cos_th * ex, n1, n2 - cos_th * ez
    sin_th = math.sqrt(px * px + py * py + pz * pz)
    if sin_th < 1e-14:
        return 0.0
    px, py, pz = px / sin_th, py / sin_th, pz / sin_th
    theta_x = math.atan2(sin_th, cos_th)
    w12r = s * ex - c * ez  # ω12·e_r
    w12p = s * px - c * pz  # ω12·e_Θ
    # allowed β: q sin β <= 1/η, i.e. [0, β_c] ∪ [π - β_c, π]
    beta_c = 0.5 * math.pi
    if mu_c > 0.0 and eta * q > 1.0:
        beta_c = math.asin(1.0 / (eta * q))
    mu_min = max(mu_c, math.sqrt(max(1.0 - q * q, 0.0)))
    total = 0.0
    for k in range(1, k_max + 1):
        if _reflectance_inside(mu_min, eta) ** k * math.exp(-2.0 * k * sigma_t * radius * mu_min) < eps:
            break
        # A_k is convex: decreasing up to β*, increasing after (β* = 0 when (2k + 1) q <= 1)
        beta_star = 0.0
        if (2 * k + 1) * q > 1.0:
            cb = math.sqrt((1.0 - q * q) / (q * q * ((2 * k + 1) ** 2 - 1.0)))
            beta_star = math.acos(min(cb, 1.0))
        for r in range(2):
            lo = 0.0 if r == 0 else math.pi - beta_c
            hi = beta_c if r == 0 else math.pi
            if r == 1 and beta_c >= 0.5 * math.pi:
                break
            if r == 0 and beta_c >= 0.5 * math.pi:
                hi = math.pi
            if lo < beta_star < hi:
                total += _k1_piece(lo, beta_star, k, q, b, theta_x, sin_th, w12r, w12p, radius, sigma_t, g, eta,
                                   mu_c, eps)
                total += _k1_piece(beta_star, hi, k, q, b, theta_x, sin_th, w12r, w12p, radius, sigma_t, g, eta,
                                   mu_c, eps)
            else:
                total += _k1_piece(lo, hi, k, q, b, theta_x, sin_th, w12r, w12p, radius, sigma_t, g, eta, mu_c, eps)
    return total


@njit(cache=True)
def _k1_point(x0, x1, x2, radius, s, c, sigma_s, sigma_t, g, eta, mu_c, k_max, eps, tn, tw):
    """The k >= 1 terms of (1) for segment 0 at X, without T12: Gauss-Legendre in t (nodes tn, weights tw)."""
    n0, n1, n2 = x0 / radius, x1 / radius, (x2 + radius) / radius
    total = 0.0
    for i in range(tn.shape[0]):
        t = tn[i]
        total += tw[i] * math.exp(-sigma_t * t) * _k1_at_source(t, x0, x1, x2, n0, n1, n2, radius, s, c, sigma_t,
                                                                 g, eta, mu_c, k_max, eps)
    return sigma_s * total


@njit(cache=True)
def _exitance_kernel(u, v, out, parts, radius, s, c, sigma_s, sigma_t, g, eta, mu_c, r_floor, seg_w, seg_angle,
                     k_max, eps, xg, wg, tn, tw):
    """(1) without T12 at chart points (u, v): the beam segments' terms (``parts``: 1 k = 0, 2 k >= 1, 3 both)."""
    for i in range(u.shape[0]):
        ui, vi = u[i], v[i]
        rho = math.sqrt(ui * ui + vi * vi)
        if rho > math.pi * radius:
            out[i] = 0.0
            continue
        if rho < r_floor:
            if rho == 0.0:
                ui, vi, rho = r_floor, 0.0, r_floor
            else:
                ui, vi, rho = ui * r_floor / rho, vi * r_floor / rho, r_floor
        gam = rho / radius
        sg = math.sin(gam)
        x0 = radius * sg * ui / rho
        x1 = radius * sg * vi / rho
        x2 = -2.0 * radius * math.sin(0.5 * gam) ** 2
        acc = 0.0
        for j in range(seg_w.shape[0]):
            # X rotated back by j (π - 2θt) about the axis through c along y
            al = j * seg_angle
            ca, sa = math.cos(al), math.sin(al)
            zr = x2 + radius
            y0 = x0 * ca - zr * sa
            y2 = zr * ca + x0 * sa - radius
            if parts & PART_K0:
                acc += seg_w[j] * _k0_point(y0, x1, y2, radius, s, c, sigma_s, sigma_t, g, eta, mu_c, r_floor, xg, wg)
            if parts & PART_K1 and k_max > 0 and seg_w[j] > eps:
                acc += seg_w[j] * _k1_point(y0, x1, y2, radius, s, c, sigma_s, sigma_t, g, eta, mu_c, k_max,
                                            eps / seg_w[j], tn, tw)
        out[i] = acc
    return out


# ---- setup ------------------------------------------------------------------------------------------------------

def _check(medium, sphere, theta_i):
    if not isinstance(medium, Medium):
        raise ValueError(f"medium must be a bssrdf_ref.Medium; got {type(medium).__name__}")
    if not isinstance(sphere, Sphere):
        raise ValueError(f"sphere must be a bssrdf_ref.geometry.Sphere; got {type(sphere).__name__}")
    th = float(theta_i)
    if not (math.isfinite(th) and 0.0 <= th < 90.0):
        raise ValueError(f"theta_i must be in [0, 90) degrees; got {theta_i!r}")
    return th


class _Setup:
    """The scene's constants for the kernels: refracted beam, critical cosine, segments, orders, t-rule."""

    def __init__(self, medium, sphere, theta_i, t_panels=T_PANELS, t_order=T_ORDER, eps=EPS, order=_ORDER):
        w12 = refracted_direction(theta_i, medium.eta)
        self.s, self.c = float(w12[0]), float(-w12[2])
        self.radius = float(sphere.radius)
        eta, st = medium.eta, medium.sigma_t
        self.eta = eta
        self.mu_c = math.sqrt(1.0 - 1.0 / eta ** 2) if eta > 1.0 else 0.0
        self.t12 = entry_transmittance(theta_i, eta)
        length = 2.0 * self.radius * self.c
        self.length = length
        r_b = 0.0 if eta == 1.0 else float(fresnel_reflectance(self.c, 1.0 / eta))
        self.r_beam = r_b
        ratio = r_b * math.exp(-st * length)
        n_seg = 1
        if ratio > 0.0:
            n_seg = 1 + max(0, int(math.floor(math.log(eps) / math.log(ratio))))
            n_seg = min(n_seg, _K_CAP)
        self.seg_w = np.ascontiguousarray(ratio ** np.arange(n_seg), dtype=np.float64)
        self.seg_angle = math.pi - 2.0 * math.acos(self.c)
        # orders: the largest weight per reflection R(μ) e^{-2σtRμ} over μ >= μc
        if eta == 1.0:
            k_max = 0
        else:
            mu = np.linspace(max(self.mu_c, 1e-6), 1.0, 2001)
            qmax = float(np.max(fresnel_reflectance(mu, 1.0 / eta) * np.exp(-2.0 * st * self.radius * mu)))
            k_max = 0 if qmax <= 0.0 else _K_CAP if qmax >= 1.0 else int(min(_K_CAP, max(0.0, math.ceil(math.log(eps) / math.log(qmax)))))
        self.k_max = k_max
        self.eps = eps
        self.xg, self.wg = _gauss_legendre(order)
        t_hi = min(length, T_CUT / st)
        edges = np.linspace(0.0, t_hi, t_panels + 1)
        x, w = np.polynomial.legendre.leggauss(t_order)
        half = 0.5 * np.diff(edges)
        self.tn = np.ascontiguousarray((edges[:-1, None] + half[:, None] * (x + 1.0)).ravel())
        self.tw = np.ascontiguousarray((half[:, None] * w).ravel())
        self.r_floor = R_FLOOR / st
        self.medium = medium

    def density(self, u, v, parts=PART_K0 | PART_K1):
        """(1) with T12 at chart points, any broadcastable shape."""
        u, v = np.broadcast_arrays(np.asarray(u, dtype=np.float64), np.asarray(v, dtype=np.float64))
        shape = u.shape
        uf, vf = np.ascontiguousarray(u).ravel(), np.ascontiguousarray(v).ravel()
        out = np.empty(uf.shape[0])
        m = self.medium
        if m.sigma_s == 0.0 or self.t12 <= 0.0:
            out[:] = 0.0
            return out.reshape(shape)
        _exitance_kernel(uf, vf, out, int(parts), self.radius, self.s, self.c, m.sigma_s, m.sigma_t, m.g, m.eta,
                         self.mu_c, self.r_floor, self.seg_w, self.seg_angle, self.k_max, self.eps, self.xg, self.wg,
                         self.tn, self.tw)
        return self.t12 * out.reshape(shape)


def sphere_single_exitance(medium: Medium, sphere: Sphere, u, v=0.0, theta_i: float = 0.0, orders: str = "all",
                           t_panels: int = T_PANELS, t_order: int = T_ORDER) -> np.ndarray:
    """Single-scattering exitance (1) at chart points (u, v) of ``sphere`` (lengths in the medium's unit).

    Parameters
    ----------
    medium, sphere : the medium (unreduced σs, σt, g, η) and the :class:`~bssrdf_ref.geometry.Sphere`.
    u, v : array_like, broadcastable; the chart coordinates (arc lengths); 0 beyond ρ = πR.
    theta_i : entry angle in degrees, [0, 90).
    orders : ``"all"``, ``"direct"`` (k = 0 only) or ``"reflected"`` (k >= 1 only), all beam segments.
    t_panels, t_order : the Gauss-Legendre rule in t of the k >= 1 part.

    Returns
    -------
    ndarray: exitance per unit area of the sphere per unit incident power (T12 included), 1/length².
    """
    th = _check(medium, sphere, theta_i)
    parts = {"all": PART_K0 | PART_K1, "direct": PART_K0, "reflected": PART_K1}.get(orders)
    if parts is None:
        raise ValueError(f"orders must be 'all', 'direct' or 'reflected'; got {orders!r}")
    u, v = np.asarray(u, dtype=np.float64), np.asarray(v, dtype=np.float64)
    if not (np.all(np.isfinite(u)) and np.all(np.isfinite(v))):
        raise ValueError("u and v must be finite")
    return _Setup(medium, sphere, th, t_panels, t_order).density(u, v, parts)


# ---- cubature over cells -----------------------------------------------------------------------------------------

_QUARTERS = np.array([[0.0, 0.5, 0.0, 0.5], [0.5, 1.0, 0.0, 0.5], [0.0, 0.5, 0.5, 1.0], [0.5, 1.0, 0.5, 1.0]])


def _integrand(setup, polar, parts):
    """f(a, b) of a cell's coordinates: E J in the chart (u, v), or E R sin(ρ/R) in (ρ, φ)."""
    radius = setup.radius

    def f(a, b):
        if polar:
            u, v = a * np.cos(b), a * np.sin(b)
            w = radius * np.sin(np.minimum(a, math.pi * radius) / radius)
        else:
            u, v = a, b
            t = np.hypot(u, v) / radius
            w = np.where(t < math.pi, np.sinc(t / math.pi), 0.0)
        return setup.density(u, v, parts) * w

    return f


def _rule_integrals(f, cells, nodes, weights):
    x0, x1, y0, y1 = cells.T
    dx, dy = x1 - x0, y1 - y0
    xs = x0[:, None] + dx[:, None] * nodes[None, :]
    ys = y0[:, None] + dy[:, None] * nodes[None, :]
    vals = np.asarray(f(xs[:, :, None], ys[:, None, :]), dtype=np.float64)
    return np.einsum("cij,i,j->c", vals, weights, weights) * dx * dy


def _quarter(cells):
    x0, x1, y0, y1 = cells.T
    dx, dy = (x1 - x0)[:, None], (y1 - y0)[:, None]
    q = _QUARTERS[None]
    out = np.stack([x0[:, None] + dx * q[..., 0], x0[:, None] + dx * q[..., 1],
                    y0[:, None] + dy * q[..., 2], y0[:, None] + dy * q[..., 3]], axis=-1)
    return out.reshape(-1, 4)


def _adaptive(f, cells, owner, nb, rtol, atol):
    """Integrals of f over the bins (each the union of its ``cells``), by embedded quartering
    (the module docstring): a bin is done when its cells' error estimates sum to at most
    max(rtol |I|, atol[bin]). Returns (integrals, error estimates, evaluations, converged)."""
    x, w = np.polynomial.legendre.leggauss(_NODES)
    nodes, weights = 0.5 * (x + 1.0), 0.5 * w
    coarse = _rule_integrals(f, cells, nodes, weights)
    kid_vals = _rule_integrals(f, _quarter(cells), nodes, weights).reshape(-1, 4)
    evals = 5 * len(cells) * _NODES ** 2
    val = kid_vals.sum(axis=1)
    err = _SAFETY * np.abs(val - coarse)
    depth = np.zeros(len(cells), dtype=int)
    while True:
        total = np.bincount(owner, weights=val, minlength=nb)
        total_err = np.bincount(owner, weights=err, minlength=nb)
        tol = np.maximum(rtol * np.abs(total), atol)
        open_bins = total_err > tol
        if not open_bins.any():
            break
        worst = np.zeros(nb)
        np.maximum.at(worst, owner, err)
        pick = open_bins[owner] & (err >= 0.25 * worst[owner]) & (depth < _MAX_LEVELS)
        if not pick.any() or len(cells) + 3 * pick.sum() > _MAX_CELLS:
            break
        new_cells = _quarter(cells[pick])
        new_coarse = kid_vals[pick].reshape(-1)
        grand = _rule_integrals(f, _quarter(new_cells), nodes, weights).reshape(-1, 4)
        evals += grand.size * _NODES ** 2
        keep = ~pick
        cells = np.concatenate([cells[keep], new_cells])
        owner = np.concatenate([owner[keep], np.repeat(owner[pick], 4)])
        depth = np.concatenate([depth[keep], np.repeat(depth[pick] + 1, 4)])
        new_val = grand.sum(axis=1)
        val = np.concatenate([val[keep], new_val])
        err = np.concatenate([err[keep], _SAFETY * np.abs(new_val - new_coarse)])
        kid_vals = np.concatenate([kid_vals[keep], grand])
    return total, total_err, evals, total_err <= tol


def _bin_integrals(setup, cells, owner, nb, polar, rtol, k1_nodes):
    """Escaped weight per bin: the k = 0 part by the adaptive cubature to ``rtol``, the k >= 1 part
    by a fixed ``k1_nodes`` x ``k1_nodes`` Gauss-Legendre rule per cell (its integrand is bounded
    and the part small: its convergence is measured in the tests)."""
    if setup.medium.sigma_s == 0.0 or setup.t12 <= 0.0:
        return np.zeros(nb), np.zeros(nb), 0
    i0, e0, n0, ok0 = _adaptive(_integrand(setup, polar, PART_K0), cells, owner, nb, rtol, np.zeros(nb))
    if not ok0.all():
        bad = ~ok0
        warnings.warn(f"single-scattering sphere bin integrals not converged in {int(bad.sum())} of {nb} bins "
                      f"(worst estimated relative error {np.max(e0[bad] / np.abs(i0[bad])):.2g})",
                      RuntimeWarning, stacklevel=3)
    i1 = np.zeros(nb)
    n1 = 0
    if setup.k_max > 0:
        x, w = np.polynomial.legendre.leggauss(int(k1_nodes))
        vals = _rule_integrals(_integrand(setup, polar, PART_K1), cells, 0.5 * (x + 1.0), 0.5 * w)
        i1 = np.bincount(owner, weights=vals, minlength=nb)
        n1 = len(cells) * int(k1_nodes) ** 2
    return i0 + i1, e0, n0 + n1


def _edges(name, e):
    e = np.asarray(e, dtype=np.float64)
    if e.ndim != 1 or e.size < 2 or not np.all(np.isfinite(e)) or np.any(np.diff(e) <= 0):
        raise ValueError(f"{name} must be finite and strictly increasing, at least two of them")
    return e


def _finish(integrals, area, per_area):
    if not per_area:
        return integrals
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(area > 0.0, integrals / np.where(area > 0.0, area, 1.0), 0.0)


def sphere_strip_averages(medium: Medium, sphere: Sphere, u_edges, width: float, theta_i: float = 0.0,
                          rtol: float = RTOL, per_area: bool = True, t_panels: int = T_PANELS,
                          t_order: int = T_ORDER, k1_nodes: int = K1_NODES) -> np.ndarray:
    """Bin averages of (1) over the strip bins u in [u_k, u_{k+1}], |v| < width/2 (the great-circle profile).

    Per unit sphere area (the bin's weight over :meth:`Sphere.cell_area`), 1/length²; with
    ``per_area=False`` the escaped weight in each bin (dimensionless). ``rtol``: the cubature's
    relative tolerance per bin.
    """
    th = _check(medium, sphere, theta_i)
    e = _edges("u_edges", u_edges)
    if not (math.isfinite(width) and width > 0):
        raise ValueError(f"width must be finite and > 0; got {width!r}")
    setup = _Setup(medium, sphere, th, t_panels, t_order)
    lo, hi = e[:-1], e[1:]
    straddle = (lo < 0.0) & (hi > 0.0)
    owner = np.concatenate([np.arange(lo.size), np.nonzero(straddle)[0]])
    left = np.concatenate([lo, np.zeros(straddle.sum())])
    right = np.concatenate([np.where(straddle, 0.0, hi), hi[straddle]])
    cells = np.stack([left, right, np.zeros_like(left), np.full_like(left, 0.5 * width)], axis=1)
    half, _, _ = _bin_integrals(setup, cells, owner, lo.size, False, rtol, k1_nodes)
    area = sphere.cell_area(lo, hi, -0.5 * width, 0.5 * width)
    return _finish(2.0 * half, area, per_area)


def sphere_map_averages(medium: Medium, sphere: Sphere, u_edges, v_edges, theta_i: float = 0.0,
                        rtol: float = RTOL, per_area: bool = True, t_panels: int = T_PANELS,
                        t_order: int = T_ORDER, k1_nodes: int = K1_NODES) -> np.ndarray:
    """Bin averages of (1) over the map cells [u_i, u_{i+1}] x [v_j, v_{j+1}], shape (nu, nv).

    Per unit sphere area (:meth:`Sphere.cell_area`; cells beyond ρ = πR have none and give 0);
    ``per_area=False``: the escaped weight per cell.
    """
    th = _check(medium, sphere, theta_i)
    eu, ev = _edges("u_edges", u_edges), _edges("v_edges", v_edges)
    setup = _Setup(medium, sphere, th, t_panels, t_order)
    nu, nv = eu.size - 1, ev.size - 1
    # cells split at u = 0 and v = 0 (the entry point at a cell's corner), and one cell per bin otherwise
    rows, owner = [], []
    for i in range(nu):
        us = [eu[i], eu[i + 1]] if not (eu[i] < 0.0 < eu[i + 1]) else [eu[i], 0.0, eu[i + 1]]
        for j in range(nv):
            vs = [ev[j], ev[j + 1]] if not (ev[j] < 0.0 < ev[j + 1]) else [ev[j], 0.0, ev[j + 1]]
            for a in range(len(us) - 1):
                for b in range(len(vs) - 1):
                    rows.append((us[a], us[a + 1], vs[b], vs[b + 1]))
                    owner.append(i * nv + j)
    cells, owner = np.array(rows), np.array(owner)
    integ, _, _ = _bin_integrals(setup, cells, owner, nu * nv, False, rtol, k1_nodes)
    integ = integ.reshape(nu, nv)
    area = sphere.cell_area(eu[:-1, None], eu[1:, None], ev[None, :-1], ev[None, 1:])
    return _finish(integ, area, per_area)


def sphere_annulus_averages(medium: Medium, sphere: Sphere, rho_edges, theta_i: float = 0.0,
                            rtol: float = RTOL, per_area: bool = True, t_panels: int = T_PANELS,
                            t_order: int = T_ORDER, k1_nodes: int = K1_NODES) -> np.ndarray:
    """Bin averages of (1) over the annuli ρ in [ρ_k, ρ_{k+1}] (arc length from P), per unit
    sphere area (:meth:`Sphere.annulus_area`); ``per_area=False``: the escaped weight per annulus."""
    th = _check(medium, sphere, theta_i)
    e = _edges("rho_edges", rho_edges)
    if e[0] < 0.0:
        raise ValueError(f"rho_edges must be >= 0; got {e[0]!r}")
    setup = _Setup(medium, sphere, th, t_panels, t_order)
    e = np.minimum(e, sphere.arc_max)
    lo, hi = e[:-1], e[1:]
    nb = lo.size
    quarter = [(0.0, 0.5 * math.pi), (0.5 * math.pi, math.pi)]  # φ in [0, π], the half by symmetry
    cells = np.array([(lo[k], hi[k], a, b) for k in range(nb) for (a, b) in quarter if hi[k] > lo[k]])
    owner = np.array([k for k in range(nb) for _ in quarter if hi[k] > lo[k]])
    integ = np.zeros(nb)
    if cells.size:
        half, _, _ = _bin_integrals(setup, cells, owner, nb, True, rtol, k1_nodes)
        integ = 2.0 * half
    area = sphere.annulus_area(lo, hi)
    return _finish(integ, area, per_area)


# ---- total ------------------------------------------------------------------------------------------------------

def sphere_single_total(medium: Medium, sphere: Sphere, theta_i: float = 0.0, epsrel: float = 1e-10) -> float:
    """Escaped single-scattered fraction (2) of the incident power (T12 included), by quadrature over t and β."""
    th = _check(medium, sphere, theta_i)
    if medium.sigma_s == 0.0:
        return 0.0
    w12 = refracted_direction(th, medium.eta)
    s, c = float(w12[0]), float(-w12[2])
    radius, st, eta, g = float(sphere.radius), medium.sigma_t, medium.eta, medium.g
    t12 = entry_transmittance(th, eta)
    if t12 <= 0.0:
        return 0.0
    length = 2.0 * radius * c
    mu_c = math.sqrt(1.0 - 1.0 / eta ** 2) if eta > 1.0 else 0.0
    r_b = 0.0 if eta == 1.0 else float(fresnel_reflectance(c, 1.0 / eta))
    beam = 1.0 / (1.0 - r_b * math.exp(-st * length))

    def inner(t):
        vx, vz = t * s, radius - t * c
        b = math.hypot(vx, vz)
        q = b / radius
        cr = (s * vx - c * vz) / b if b > 0.0 else 1.0  # ω12·e_r
        sr = math.sqrt(max(1.0 - cr * cr, 0.0))

        def f(beta):
            cb = math.cos(beta)
            st_ = q * math.sin(beta)
            mu = math.sqrt(max(1.0 - st_ * st_, 0.0))
            if mu < mu_c:
                return 0.0
            d = radius * mu - b * cb
            tr = 1.0 if eta == 1.0 else float(_t21_inside(mu, eta))
            rr = 1.0 - tr
            phi = float(_azimuthal_hg(cb, sr, -cr, g))
            return math.sin(beta) * phi * tr * math.exp(-st * d) / (1.0 - rr * math.exp(-2.0 * st * radius * mu))

        beta_c = math.asin(1.0 / (eta * q)) if (mu_c > 0.0 and eta * q > 1.0) else None
        pieces = [(0.0, 0.5 * math.pi), (0.5 * math.pi, math.pi)] if beta_c is None else \
            [(0.0, beta_c), (math.pi - beta_c, math.pi)]
        val = 0.0
        for lo, hi in pieces:
            v, _ = integrate.quad(f, lo, hi, epsabs=0.0, epsrel=epsrel, limit=200)
            val += v
        return math.exp(-st * t) * val

    # break points: where β_c appears (η q = 1), and the scale of the attenuation
    pts = set()
    if mu_c > 0.0:
        # |V - c| = R/η: t² - 2Rc t + R² (1 - 1/η²) = 0
        disc = (radius * c) ** 2 - radius ** 2 * (1.0 - 1.0 / eta ** 2)
        if disc > 0.0:
            for r in (radius * c - math.sqrt(disc), radius * c + math.sqrt(disc)):
                if 0.0 < r < length:
                    pts.add(r)
    for k in (1.0, 5.0, 20.0):
        if k / st < length:
            pts.add(k / st)
    t_hi = min(length, 60.0 / st)
    edges = [0.0] + sorted(p for p in pts if p < t_hi) + [t_hi]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", integrate.IntegrationWarning)
        val = sum(integrate.quad(inner, a, b, epsabs=0.0, epsrel=epsrel, limit=200)[0]
                  for a, b in zip(edges[:-1], edges[1:]))
    return t12 * beam * medium.sigma_s * val
