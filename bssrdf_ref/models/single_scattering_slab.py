"""Exact first-order (single) scattering of the pencil beam in a slab -T < z < 0 (DESIGN §1).

The half-space integral (1) of :mod:`bssrdf_ref.models.single_scattering`, with the two faces'
reflections (the model's slab case; ``SingleScattering.exitance`` on a
:class:`bssrdf_ref.geometry.Slab`). Depth ζ = -z in [0, T]; η_t = n_medium/n_above (the medium's
η), η_b = n_medium/n_below (``slab.eta_of_side(eta, "transmit")``); R_t(μ) = F_r(μ; 1/η_t) and
R_b(μ) = F_r(μ; 1/η_b) are the reflectances of light inside meeting a face at cosine μ (1 under
total internal reflection, 0 at a matched face), T_t = 1 - R_t, T_b = 1 - R_b.

The beam and the paths out, by images
-------------------------------------
The refracted beam (power T12, direction (s, 0, -c)) runs down to the bottom face, is reflected
there with R_b(c), runs up, is reflected at the top with R_t(c), and so on: beam segment j
(j = 0, 1, ...) covers the path length t in [jL, (j+1)L], L = T/c, at horizontal position t s,
down for even j and up for odd j, with the weight W_j, the product of the j reflectances so far,
and the attenuation e^{-σt t} along the whole path. Each segment scatters once into every
direction. From the scattering point the light reaches an exit face directly (path m = 0) or
after m internal reflections alternating between the faces, the last at the face opposite the
exit; with the method of images in the two planes the path is the straight line from the
scattering point to an image of the exit point, at vertical distance

    top face:    D_m = mT + ζ (m even),  (m+1)T - ζ (m odd);
    bottom face: the same with T - ζ in place of ζ,

at every reflection the same cosine μ = D_m/d, d the unfolded length. The path's weight is the
product of its m reflectances at μ (⌈m/2⌉ at the opposite face, ⌊m/2⌋ at the exit face) times
the exit face's transmittance at μ. So, as (1) on each segment and path,

    E(x, y) = T12 Σ_j Σ_m W_j ∫_{jL}^{(j+1)L} σs e^{-σt t} p(ω_j·ω) F_m(μ) T_exit(μ) e^{-σt d} μ/d² dt,

ω_j the segment's direction, ω the path's first direction. Along segment j and path m,
D = aT + ε c t with an integer a and ε = ±1, so d² = (t - t*)² + h² (t*, h: the foot and length
of the perpendicular from the exit point's image to the unfolded beam line), and the reflections
preserve the scattering angle: ω_j·ω = (t* - t)/d for every term. Each term is therefore (1)
on a finite stretch, by the same quadrature (t = t* + h sinh u, panels in u), with the stretch
cut where μ crosses the exit face's critical cosine (T_exit = 0 below it) and split where it
crosses the opposite face's (a √ kink of its reflectance). The Fresnel factors behave as
√(t - t_c) about every such crossing t_c, on the stretch or just off it, so a piece's end within
two first-panel widths (in u) of one gets a first panel mapped u = u_c ± span v². The exitance is
singular like 1/ρ where a beam segment meets the exit face (ρ: the distance from that point);
points nearer than R_FLOOR/σt to one of the points kLs on the x axis are moved out to that
distance, as the half-space moves them off the entry point.

Measured relative error against an adaptive quadrature of the image series built on its own
(tests/models/test_single_scattering_slab.py, ``image_series``): <= 1.9e-7, median 1e-13, over 110
points (θi in {0, 45°, 80°}, η in {1, 1.3, 1.5}, the index below in {η, 1, 1.5}, g in {0, 0.9},
σt T in {0.5, 2, 8}, σa/σs = 0.1; anywhere, near the entry point, and near the points where the
beam meets a face); the largest is the direct path near the entry point at 80°, the half-space
kernel's own error there. Doubling the order per panel changes values by < 1e-6 (tests).

Where the series is cut
-----------------------
Every term is >= 0. A term's integrand is at most σs W_j e^{-σt t} p_max F̄_m e^{-σt d}/d², with
p_max = (1 + |g|)/(4π(1 - |g|)²), F̄_m = 0 when the path needs a reflection at a matched face and
1 otherwise. A path that leaves has μ >= μc (the exit face's critical cosine), so D >= k ρ with
k = μc/sqrt(1 - μc²), ρ_j the horizontal distance from the exit point to segment j's trace on
the face; with D >= mT, d >= d*_m = sqrt(max(mT, k ρ_j)² + ρ_j²) for m >= 1. Hence, with
C_j = σs p_max W_j e^{-σt jL}(1 - e^{-σt L})/σt, the paths below m1 = max(M, ⌊k ρ_j/T⌋) at the flat
part of the envelope and the rest by its integral, bounded with its tangent exponent at m1,

    Σ_{m>M} term_jm <= C_j [(m1 - M) e^{-σt d*_m1}/d*_m1² + e^{-σt d_1}/(σt m1 T² d_1)],  d_1 = sqrt((m1 T)² + ρ_j²).

For the segments beyond J the m = 0 paths are bounded with ∫ dt/d² <= min(π/h, L/(ρ² (1 + k²)))
and d >= max(h, ρ sqrt(1 + k²)), h >= c × (distance from the exit point to the nearest point kLs,
k > J) and ρ the distance to the segments' traces, and the m >= 1 paths as above; their weights
sum to a geometric series. The sum over m of segment j stops when its bound is at most 2^-(j+2) TOLERANCE
of the sum so far, the sum over j when its bound is at most TOLERANCE/2 of it (TOLERANCE =
1e-9): the whole remainder is at most 1e-9 of the value at every point. The bound is about a
thousand times what it leaves out (measured in the tests: a bound of 1e-6 moves values by 1e-9).
Thin slabs with total internal reflection trap light that runs far along them, and there the
series is long: in a slab 0.5 free paths thick at σa/σs = 0.01, η = 1.3 and 1.5 below, the
profile |x| <= 16 at normal incidence takes 7-23 segments and 5-222 paths per point (0.5-1.7 s for
321 points on the 2-core machine); 2 free paths at η = 1.3, 4-6 and 1-23 (45 ms); index-matched,
one segment and the direct path (1 ms). ``counts`` of :func:`slab_first_order_exitance` gives them.

Total (independent of the profile)
----------------------------------
Integrated over the face, each term becomes an integral over exit directions (dA = d² dω/μ,
d = D/μ), the integral over ζ along the segment is elementary, and the sums over j and m are
geometric series in the pairs of reflections (j = 2p + j', m = 2q + m'):

    ∫ E dA = T12 (σs/c) ∫_{μ_c,exit}^1 dμ T_exit(μ) Σ_{j',m' ∈ {0,1}} w_j' f_m'(μ) Φ_ε(μ) K_j'm'(μ)
             / ((1 - R_b(c) R_t(c) e^{-2σt L}) (1 - R_b(μ) R_t(μ) e^{-2σt T/μ})),

w_1 = R_b(c), f_1 the opposite face's reflectance (R_b on the top face, R_t on the bottom), w_0 = f_0 = 1,
Φ_ε(μ) the azimuthal integral of p at cos θ = s sqrt(1 - μ²) cos φ - ε c μ (ε = ±1 as the segment
and the path run the same or opposite ways), K_j'm' = ∫_0^T (beam factor)(path factor) dζ with
e^{-σt ζ/c} (j' = 0) or e^{-σt L} e^{-σt (T - ζ)/c} (j' = 1), and e^{-σt ζ/μ} (m' = 0) or
e^{-σt T/μ} e^{-σt (T - ζ)/μ} (m' = 1) on the top face (ζ <-> T - ζ in the path factors on the
bottom). At η = 1, g = 0 these are van de Hulst's first-order reflection and transmission of a
homogeneous slab.

References
----------
Hanrahan & Krueger 1993 (first order in a layer); van de Hulst 1980, "Multiple Light Scattering",
Vol. 1 (single-scattering reflection and transmission functions of a finite slab);
Chandrasekhar 1960, "Radiative Transfer" (the same, and the half-space limit).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from scipy import integrate

from ..fresnel import refracted_direction
from ..medium import Medium
from .first_order import (_DE, _INV_4PI, _L, _ORDER, _W, _W1, R_FLOOR, _azimuthal_hg, _clamp_point,
                          _gauss_legendre, _hg_backward, _t21_inside)

__all__ = ["TOLERANCE", "slab_first_order_exitance", "slab_first_order_total"]

#: bound on everything the truncated image series leaves out, relative to the value, at every point
TOLERANCE = 1e-9
_MAX_TERMS = 100000  # a safeguard: the series stops here whatever its bound (never met in the tests)


@njit(cache=True)
def _transmit(mu, eta):
    """T(μ) of a face with index ratio ``eta`` (1 exactly at a matched face)."""
    return 1.0 if eta == 1.0 else _t21_inside(mu, eta)


@njit(cache=True)
def _reflect(mu, eta):
    """R(μ) of a face with index ratio ``eta`` (0 exactly at a matched face)."""
    return 0.0 if eta == 1.0 else 1.0 - _t21_inside(mu, eta)


@njit(cache=True)
def _crossings(t_star, h, dz_star, c, eps, mu_k, out, n):
    """Append to ``out[n:]`` the real t where μ(t)² = D²/d² = ``mu_k``²: with τ = t - t*,
    D = D* + ε c τ and d² = τ² + h², the roots of (c² - μk²) τ² + 2 ε c D* τ + D*² - μk² h² = 0,
    written about the foot t* so that the near-double roots of an exit point close to the line
    keep their digits. They are the branch points (√ behaviour) of the Fresnel factors at that
    critical cosine, on the stretch or off it. Returns the new count."""
    k2 = mu_k * mu_k
    qa = c * c - k2
    qb = 2.0 * eps * c * dz_star
    qc = dz_star * dz_star - k2 * h * h
    if qa == 0.0:
        if qb != 0.0:
            out[n] = t_star - qc / qb
            n += 1
        return n
    disc = qb * qb - 4.0 * qa * qc
    if disc < 0.0:
        return n
    sq = math.sqrt(disc)
    q = -0.5 * (qb + (sq if qb >= 0.0 else -sq))
    if q == 0.0:
        out[n] = t_star
        return n + 1
    out[n] = t_star + q / qa
    out[n + 1] = t_star + qc / q
    return n + 2


@njit(cache=True)
def _path_weight(mu, eta_exit, n_exit, eta_other, n_other):
    """T_exit(μ) R_exit(μ)^n_exit R_other(μ)^n_other."""
    f = _transmit(mu, eta_exit)
    if n_exit > 0:
        f *= _reflect(mu, eta_exit) ** n_exit
    if n_other > 0:
        f *= _reflect(mu, eta_other) ** n_other
    return f


@njit(cache=True)
def _panels(lo, hi, downward, branch, t_star, h, a_t, eps, c, sigma_t, g, eta_exit, n_exit, eta_other, n_other,
            xg, wg, w_max, w1_max, de_h):
    """∫ e^{-σt(t+d)} D/d² (path weight) p du over [lo, hi] in u (p without its 1/(4π) when g = 0),
    panels from ``lo`` upward (or from ``hi`` downward), each at most ``w_max`` wide and over an
    exponent change of at most ``de`` (``de_h`` = de/(σt h)). With a ``branch`` point (not NaN; at
    or below ``lo``, or at or above ``hi`` going down) the first panel, at most ``w1_max`` wide, is
    mapped u = branch ± span v², which makes a √|u - branch| smooth in v."""
    iso = g == 0.0
    n = xg.shape[0]
    total = 0.0
    first = True
    u = hi if downward else lo
    while (u > lo) if downward else (u < hi):
        mapped = first and not math.isnan(branch)
        w = w1_max if mapped else w_max
        if downward:
            e_next = math.exp(u) - de_h
            u_next = math.log(e_next) if e_next > 0.0 else lo
            u_next = max(u_next, u - w, lo)
        else:
            u_next = min(math.log(math.exp(u) + de_h), u + w, hi)
        span = abs(u_next - branch) if mapped else 0.0
        v0 = math.sqrt(abs(u - branch) / span) if mapped else 0.0
        width = abs(u_next - u)
        acc = 0.0
        for k in range(n):
            if mapped:  # v in [v0, 1] covers [u, u_next]
                v = v0 + 0.5 * (1.0 - v0) * (xg[k] + 1.0)
                uu = branch - span * v * v if downward else branch + span * v * v
                wk = span * v * (1.0 - v0) * wg[k]
            else:
                step = 0.5 * width * (xg[k] + 1.0)
                uu = u - step if downward else u + step
                wk = 0.5 * width * wg[k]
            eu = math.exp(uu)
            ieu = 1.0 / eu
            t = t_star + 0.5 * h * (eu - ieu)
            d = 0.5 * h * (eu + ieu)
            dz = a_t + eps * c * t
            if dz <= 0.0:
                continue
            f = math.exp(-sigma_t * (t + d)) * dz / (d * d)
            f *= _path_weight(dz / d, eta_exit, n_exit, eta_other, n_other)
            if not iso:
                f *= _hg_backward(eu, g)
            acc += wk * f
        total += acc
        first = False
        u = u_next
    return total


@njit(cache=True)
def _term(x, y, s, c, sigma_t, g, a_t, eps, t0, t1, eta_exit, n_exit, eta_other, n_other, mu_c_exit,
          mu_c_other, xg, wg, w_max, w1_max, de, el):
    """One segment-path term: ∫_{t0}^{t1} e^{-σt t} p F T_exit e^{-σt d} μ/d² dt (without σs W_j),
    D = a_t + ε c t >= 0 on the stretch. Pieces between the critical-cosine crossings on the
    stretch (those below the exit face's left out); a branch point at or within 2 ``w1_max`` (in u)
    of a piece's end, on or off the stretch, gets a mapped panel there."""
    t_star = s * x - eps * c * a_t
    px = x - t_star * s
    pz = a_t + eps * c * t_star
    h = math.sqrt(px * px + y * y + pz * pz)
    if h <= 0.0:
        return 0.0
    roots = np.empty(4)
    nr = 0
    if mu_c_exit > 0.0:
        nr = _crossings(t_star, h, pz, c, eps, mu_c_exit, roots, nr)
    if mu_c_other > 0.0 and n_other > 0 and mu_c_other != mu_c_exit:
        nr = _crossings(t_star, h, pz, c, eps, mu_c_other, roots, nr)
    u_roots = np.empty(nr)
    pts = np.empty(nr + 2)
    pts[0] = t0
    n = 1
    for i in range(nr):
        u_roots[i] = math.asinh((roots[i] - t_star) / h)
        if t0 < roots[i] < t1:
            pts[n] = roots[i]
            n += 1
    pts[n] = t1
    n += 1
    bp = np.sort(pts[:n])
    found = False
    total = 0.0
    de_h = de / (sigma_t * h)
    u_cut = 0.0
    reach = 2.0 * w1_max
    for i in range(n - 1):
        a, b = bp[i], bp[i + 1]
        if b <= a:
            continue
        tm = 0.5 * (a + b)
        dm = math.sqrt((tm - t_star) ** 2 + h * h)
        if mu_c_exit > 0.0 and (a_t + eps * c * tm) < mu_c_exit * dm:
            continue  # the exit face reflects all of it
        ua = math.asinh((a - t_star) / h)
        ub = math.asinh((b - t_star) / h)
        if not found:
            found = True
            if sigma_t * (t_star + h * math.exp(ua)) > 745.0:
                return 0.0
            u_cut = math.log(math.exp(ua) + el / (sigma_t * h))
        if ua >= u_cut:
            break
        hi = min(ub, u_cut)
        lo_br, hi_br = math.nan, math.nan
        for k in range(nr):
            ur = u_roots[k]
            if ur <= ua and ua - ur < reach and (math.isnan(lo_br) or ur > lo_br):
                lo_br = ur
            if ub <= u_cut and ur >= ub and ur - ub < reach and (math.isnan(hi_br) or ur < hi_br):
                hi_br = ur
        if not math.isnan(hi_br):
            mid = 0.5 * (ua + hi) if not math.isnan(lo_br) else max(ua, hi - w1_max)
            total += _panels(ua, mid, False, lo_br, t_star, h, a_t, eps, c, sigma_t, g, eta_exit, n_exit,
                             eta_other, n_other, xg, wg, w_max, w1_max, de_h)
            total += _panels(mid, hi, True, hi_br, t_star, h, a_t, eps, c, sigma_t, g, eta_exit, n_exit,
                             eta_other, n_other, xg, wg, w_max, w1_max, de_h)
        else:
            total += _panels(ua, hi, False, lo_br, t_star, h, a_t, eps, c, sigma_t, g, eta_exit, n_exit,
                             eta_other, n_other, xg, wg, w_max, w1_max, de_h)
    return total * _INV_4PI if g == 0.0 else total


@njit(cache=True)
def _envelope(m, T, rho, k, sigma_t):
    """e^{-σt d}/d² at d = sqrt(max(mT, kρ)² + ρ²), the least unfolded length of a path m >= 1 that
    leaves through the exit face (D >= mT, and D >= k ρ with k = μc/sqrt(1 - μc²) past the
    critical angle), ρ the horizontal distance."""
    dz = max(m * T, k * rho)
    d2 = dz * dz + rho * rho
    return math.exp(-sigma_t * math.sqrt(d2)) / d2


@njit(cache=True)
def _path_tail(M, T, rho, k, sigma_t):
    """Σ_{m>M} of :func:`_envelope` (M >= 1): the paths below m1 = max(M, ⌊kρ/T⌋) at the flat part,
    the rest by the integral of the decreasing envelope, bounded with its tangent exponent at m1."""
    m1 = max(M, int(math.floor(k * rho / T)))
    flat = (m1 - M) * _envelope(m1, T, rho, k, sigma_t) if m1 > M else 0.0
    d1 = math.sqrt((m1 * T) ** 2 + rho * rho)
    return flat + math.exp(-sigma_t * d1) / (sigma_t * m1 * T * T * d1)


@njit(cache=True)
def _vertical(side, j, m, T, c):
    """(a_t, ε) of D = a_t + ε c t for segment j and path m on ``side`` (0 top, 1 bottom)."""
    down = (j % 2 == 0) != (side == 1)  # on the bottom face, ζ -> T - ζ swaps the two directions
    if m % 2 == 0:
        return ((m - j) * T, 1.0) if down else ((m + j + 1) * T, -1.0)
    return ((m + 1 + j) * T, -1.0) if down else ((m - j) * T, 1.0)


@njit(cache=True)
def _slab_point(x, y, side, s, c, sigma_s, sigma_t, g, eta_top, eta_bot, T, tol, xg, wg, w_max, w1_max, de, el,
                counts):
    """The first-order exitance (without T12) at one point of ``side``'s face; ``counts`` gets
    (segments, largest path index) summed."""
    L = T / c
    mu_c_top = math.sqrt(1.0 - 1.0 / (eta_top * eta_top)) if eta_top > 1.0 else 0.0
    mu_c_bot = math.sqrt(1.0 - 1.0 / (eta_bot * eta_bot)) if eta_bot > 1.0 else 0.0
    if side == 0:
        eta_exit, eta_other, mu_c_exit, mu_c_other = eta_top, eta_bot, mu_c_top, mu_c_bot
    else:
        eta_exit, eta_other, mu_c_exit, mu_c_other = eta_bot, eta_top, mu_c_bot, mu_c_top
    r_bot, r_top = _reflect(c, eta_bot), _reflect(c, eta_top)
    ag = abs(g)
    p_max = (1.0 + ag) * _INV_4PI / ((1.0 - ag) * (1.0 - ag))
    k_exit = mu_c_exit / math.sqrt(1.0 - mu_c_exit * mu_c_exit)  # a path out has D >= k ρ
    stretch = math.sqrt(1.0 + k_exit * k_exit)  # ... and d >= ρ sqrt(1 + k²)
    seg_scat = -math.expm1(-sigma_t * L) / sigma_t  # ∫ e^{-σt (t - jL)} dt over a segment
    step = L * s  # horizontal length of a segment
    total = 0.0
    w = 1.0  # W_j
    j = 0
    m_top = 0
    while True:
        if w > 0.0:
            t0 = j * L
            lo, hi = j * step, (j + 1) * step
            dx = lo - x if x < lo else (x - hi if x > hi else 0.0)
            rho = math.sqrt(dx * dx + y * y)
            c_j = sigma_s * p_max * w * math.exp(-sigma_t * t0) * seg_scat
            m = 0
            while True:
                n_other, n_exit = (m + 1) // 2, m // 2
                if (n_other > 0 and eta_other == 1.0) or (n_exit > 0 and eta_exit == 1.0):
                    break  # this path and all further ones need a reflection at a matched face
                a_t, eps = _vertical(side, j, m, T, c)
                total += sigma_s * w * _term(x, y, s, c, sigma_t, g, a_t, eps, t0, t0 + L, eta_exit, n_exit,
                                             eta_other, n_other, mu_c_exit, mu_c_other, xg, wg, w_max, w1_max,
                                             de, el)
                m_top = max(m_top, m)
                if m >= 1:
                    tail = c_j * _path_tail(m, T, rho, k_exit, sigma_t)
                    if tail <= tol * 0.5 ** (j + 2) * total or m >= _MAX_TERMS:
                        break
                m += 1
        # the segments beyond j: their weights sum to a geometric series
        r_next = r_bot if j % 2 == 0 else r_top  # j -> j + 1
        w_next = w * r_next
        if w_next == 0.0 or j >= _MAX_TERMS:
            break
        r_after = r_top if j % 2 == 0 else r_bot  # j + 1 -> j + 2
        att = math.exp(-sigma_t * L)
        s_w = w_next * math.exp(-sigma_t * (j + 1) * L) * (1.0 + r_after * att) / (1.0 - r_bot * r_top * att * att)
        if step > 0.0:  # their traces cover x >= (j+1) step; their lines meet the face at k step, k > j
            start = (j + 1) * step
            if x < start:
                dx = hx = start - x
            else:
                dx = 0.0
                k = math.floor(x / step)
                hx = min(x - k * step, (k + 1.0) * step - x)
        else:  # normal incidence: every segment on the axis
            dx = hx = abs(x)
        rho_min = math.sqrt(dx * dx + y * y)
        h_lb = c * math.sqrt(hx * hx + y * y)
        dmin = max(rho_min * stretch, h_lb)
        direct = math.pi / h_lb if h_lb > 0.0 else math.inf
        if rho_min > 0.0:
            direct = min(direct, L / (rho_min * stretch) ** 2)
        bound = math.exp(-sigma_t * dmin) * direct
        if not (eta_other == 1.0):
            bound += seg_scat * (_envelope(1, T, rho_min, k_exit, sigma_t) + _path_tail(1, T, rho_min, k_exit, sigma_t))
        if sigma_s * p_max * s_w * bound <= 0.5 * tol * total:
            break
        w = w_next
        j += 1
    counts[0] = j + 1
    counts[1] = m_top
    return total


@njit(cache=True)
def _slab_kernel(x, y, side, s, c, sigma_s, sigma_t, g, eta_top, eta_bot, T, tol, r_floor, xg, wg, w_max, w1_max,
                 de, el, out, counts):
    step = T / c * s
    for i in range(x.shape[0]):
        xi, yi = x[i], y[i]
        if step > 0.0:  # off the nearest point where a beam segment may meet a face
            k = math.floor(xi / step + 0.5) * step
            cx, cy = _clamp_point(xi - k, yi, r_floor)
            xi, yi = cx + k, cy
        else:
            xi, yi = _clamp_point(xi, yi, r_floor)
        out[i] = _slab_point(xi, yi, side, s, c, sigma_s, sigma_t, g, eta_top, eta_bot, T, tol, xg, wg, w_max,
                             w1_max, de, el, counts[i])
    return out


def slab_first_order_exitance(medium: Medium, slab, side: str, x, y, theta_i: float, order: int = _ORDER,
                              tol: float = TOLERANCE, counts: bool = False):
    """The first-order exitance on ``side`` of ``slab`` per unit power *entering* (without T12),
    on broadcast float arrays; with ``counts``, also (segments, largest path index) per point."""
    x = np.asarray(x, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64)
    shape = np.broadcast(x, y).shape
    xf = np.ascontiguousarray(np.broadcast_to(x, shape), dtype=np.float64).ravel()
    yf = np.ascontiguousarray(np.broadcast_to(y, shape), dtype=np.float64).ravel()
    out = np.zeros(xf.shape[0])
    cnt = np.zeros((xf.shape[0], 2), dtype=np.int64)
    if medium.sigma_s > 0.0:
        w12 = refracted_direction(theta_i, medium.eta)
        s, c = float(w12[0]), float(-w12[2])
        xg, wg = _gauss_legendre(order)
        _slab_kernel(xf, yf, 0 if side == "reflect" else 1, s, c, medium.sigma_s, medium.sigma_t, medium.g,
                     medium.eta, float(slab.eta_of_side(medium.eta, "transmit")), float(slab.thickness), float(tol),
                     R_FLOOR / medium.sigma_t, xg, wg, _W, _W1, _DE, _L, out, cnt)
    if counts:
        return out.reshape(shape), cnt.reshape(shape + (2,))
    return out.reshape(shape)


def _exp_mix(a, b, T):
    """∫_0^T e^{-a ζ - b (T - ζ)} dζ for a, b >= 0, without cancellation when a ≈ b."""
    lo, hi = (a, b) if a <= b else (b, a)
    dif = hi - lo
    return math.exp(-lo * T) * (T if dif == 0.0 else -math.expm1(-dif * T) / dif)


def slab_first_order_total(medium: Medium, slab, side: str, theta_i: float) -> float:
    """∫ of the first-order exitance over ``side``'s face per unit power entering, by the
    direction integral of the module docstring (independent of the profile's quadrature); next to
    a critical cosine μc the integral is taken in v, μ = μc ± v²."""
    if medium.sigma_s == 0.0:
        return 0.0
    w12 = refracted_direction(theta_i, medium.eta)
    s, c = float(w12[0]), float(-w12[2])
    st, g, T = medium.sigma_t, medium.g, float(slab.thickness)
    eta_t, eta_b = medium.eta, float(slab.eta_of_side(medium.eta, "transmit"))
    top = side == "reflect"
    eta_exit, eta_first = (eta_t, eta_b) if top else (eta_b, eta_t)
    L = T / c
    r_bc, r_tc = float(_reflect(c, eta_b)), float(_reflect(c, eta_t))
    beam = 1.0 / (1.0 - r_bc * r_tc * math.exp(-2.0 * st * L))
    a = st / c

    def f(mu):
        b = st / mu
        k00 = -math.expm1(-(a + b) * T) / (a + b)  # ∫ e^{-(a+b) ζ}
        mix_ab = _exp_mix(a, b, T)  # ∫ e^{-a ζ - b (T - ζ)}
        mix_ba = _exp_mix(b, a, T)  # ∫ e^{-b ζ - a (T - ζ)}
        eb, el_ = math.exp(-b * T), math.exp(-st * L)
        if top:  # path factors e^{-b ζ} (m' = 0), e^{-bT} e^{-b (T - ζ)} (m' = 1)
            k = ((k00, eb * mix_ab), (el_ * mix_ba, el_ * eb * k00))
        else:  # e^{-b (T - ζ)} (m' = 0), e^{-bT} e^{-b ζ} (m' = 1)
            k = ((mix_ab, eb * k00), (el_ * k00, el_ * eb * mix_ba))
        r_first = float(_reflect(mu, eta_first))
        paths = 1.0 / (1.0 - float(_reflect(mu, eta_b)) * float(_reflect(mu, eta_t)) * eb * eb)
        acc = 0.0
        for jp, wj in ((0, 1.0), (1, r_bc)):
            for mp, fm in ((0, 1.0), (1, r_first)):
                if wj == 0.0 or fm == 0.0:
                    continue
                same = (jp + mp) % 2 == 0
                eps = 1.0 if same == top else -1.0
                acc += wj * fm * float(_azimuthal_hg(mu, s, eps * c, g)) * k[jp][mp]
        return float(_transmit(mu, eta_exit)) * acc * paths

    mu_c = math.sqrt(1.0 - 1.0 / eta_exit**2) if eta_exit > 1.0 else 0.0
    mu_o = math.sqrt(1.0 - 1.0 / eta_first**2) if eta_first > 1.0 else 0.0
    critical = {p for p in (mu_c, mu_o) if p > 0.0}
    pts = sorted({p for p in (mu_o, c, 0.5 * c, 2.0 * c, 1.0 - g * g, 0.1, 0.5, 0.01, 0.001) if mu_c < p < 1.0})
    edges = [mu_c] + pts + [1.0]
    val = 0.0
    for lo, hi in zip(edges[:-1], edges[1:]):
        if lo in critical or hi in critical:  # the Fresnel factors go as √|μ - μc|: μ = μc ± v²
            mc, sgn = (lo, 1.0) if lo in critical else (hi, -1.0)
            v, _ = integrate.quad(lambda t, mc=mc, sgn=sgn: 2.0 * t * f(mc + sgn * t * t), 0.0, math.sqrt(hi - lo),
                                  epsabs=0.0, epsrel=1e-12, limit=400)
        else:
            v, _ = integrate.quad(f, lo, hi, epsabs=0.0, epsrel=1e-12, limit=400)
        val += v
    return medium.sigma_s / c * beam * val
