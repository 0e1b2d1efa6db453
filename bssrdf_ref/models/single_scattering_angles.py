"""Exact single-scattering exitance of the half-space by exit direction, bin-averaged over position
bins and direction bins: the expected value of the tracer's single-order direction-by-position tally.

The integral
------------
:mod:`bssrdf_ref.models.single_scattering` gives the first-order exitance at a surface point
X = (x, y, 0) as a line integral along the refracted beam (its eq. 1),

    Rd1(x, y) = T12(θi) ∫_{t_lo}^∞ σs e^{-σt t} p(ω12·ω) e^{-σt d} T21(μ) μ / d² dt.

Each depth t along the beam sends its light to X along one inside direction
ω = ((x - t s)/d, y/d, t c/d), so one exit direction outside: the azimuth is kept through
refraction, φo = atan2(y, x - t s) (φo = 0 toward +x), and the cosine outside is
μo = sqrt(1 - η² (1 - μ²)) (Snell). The exitance density in (μo, φo) at X is therefore the
integrand of (1) pushed forward by t -> (μo(t), φo(t)); over a direction bin B it is

    E_B(x, y) = T12 ∫_{t in B} [integrand of (1)] dt / (Δμ Δφ),

and the tally's expected value for a position bin P is the average of E_B over P's area. Summed
× Δμ Δφ over bins that cover the exit hemisphere it is the bin average of Rd1 (tested).

Where the direction crosses a bin edge (exact breakpoints)
----------------------------------------------------------
μ = t c / d = m  <=>  (c² - m²) t² + 2 m² s x t - m² r² = 0 (t > 0; the same quadratic as the
critical depth t_lo of the total-internal-reflection cut, m = μc): one root when m < c, none or
two when m > c (μ along the beam rises to its maximum at t = r²/(s x), then falls to c).
φo = e (0 < e < π, y > 0)  <=>  t = (x - y cot e)/s: one root, φo rising from atan2(y, x) at
t = 0 to π as t -> ∞. The depth integral is split at every such root beyond t_lo and each piece
(inside one direction bin, identified at its midpoint) gets the panels and the sinh substitution
of the single-scattering kernel; under total internal reflection every piece of the first panel
is integrated in sqrt(u - u_lo), since T21 ~ sqrt(μ - μc) at t_lo. Light past the critical angle
(μ < μc) is cut by t_lo and never leaves; at η = 1 nothing is cut (μc = 0, T21 = 1).

Area quadrature
---------------
Rd1(x, y) = Rd1(x, -y) with φo -> -φo, so each (x, y >= 0) node adds to the bin of φo and to the
bin of -φo. Every crossing depth scales with r, so the path of (μ, φo) along the beam depends on
the polar angle ψ of (x, y) alone, and a direction bin's exitance jumps or kinks only across rays
through the entry point (``_kink_angles``): where the path meets a corner (m, e) of the bin
grid (m = μc included: the first light that leaves) and where two crossings of an edge m > c
merge (a square-root edge). A plane bin [x0, x1] × [-w/2, w/2] is split at x = 0 when it
straddles the entry point; its x panels are geometric in |x| (from ``EPS`` |x1| where an edge is
0: the 1/r corner), its y panels geometric from ``EPS`` w/2 (the ridge of width ~ c|x| on
y = 0; more below |x|/100), no panel wider than ``MAX_WIDTH`` mean free paths (a wide bin's
exponential tail). For each x node the y panels are split where the rays cross, and the x panels
where the rays leave the strip; the panels next to such a split are mapped by the smoothstep
3v² - 2v³, which makes a one-sided kink or square root smooth. Tensor Gauss-Legendre of order
``area_order`` on ``area_panels`` panels per axis. Radial annuli [r0, r1] (normal incidence
only) integrate r over ``area_panels`` geometric panels (from EPS r1 where r0 = 0: r Rd1 has an
r log r term there); every depth leaves radially, so an annulus's light spreads evenly over φo
and each φ bin gets the same density.

Accuracy (tests/models/test_single_scattering_angles.py): summed over direction bins, the
project's bin average of Rd1 to 1e-6; doubling the area panels and the depth order changes no
bin by more than 1e-6 of its position bin's total; over bins covering the plane, each direction
bin's total within 5e-6 of the direction-space closed form.

References
----------
Jensen, Marschner, Levoy, Hanrahan 2001, "A practical model for subsurface light transport"
(single-scattering term L^(1), after Hanrahan & Krueger 1993); DESIGN §1 for the scene and the
direction conventions.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from ..fresnel import entry_transmittance, refracted_direction
from ..medium import Medium
from ..validation import check_direction_edges, check_theta_i
from .first_order import _DE, _INV_4PI, _L, _W, _W1, R_FLOOR, _beam_integrand, _clamp_point, _gauss_legendre

__all__ = ["PlaneBins", "RadialBins", "single_scattering_angles", "inside_cosine", "EPS", "AREA_ORDER",
           "AREA_PANELS", "DEPTH_ORDER", "MAX_WIDTH"]

#: smallest panel of a graded area axis, as a fraction of the axis length (the 1/r corner, the ridge)
EPS = 1e-7
#: widest area panel, in mean free paths 1/σt (wide bins' exponential tails)
MAX_WIDTH = 2.0
#: Gauss-Legendre order per area panel
AREA_ORDER = 6
#: panels per area axis
AREA_PANELS = 16
#: Gauss-Legendre order per depth piece
DEPTH_ORDER = 16

_MAX_BREAKS = 512


@dataclass(frozen=True)
class PlaneBins:
    """Plane-of-incidence position bins [x_k, x_{k+1}] × [-width/2, width/2]."""

    x_edges: np.ndarray
    width: float

    def __post_init__(self):
        e = np.asarray(self.x_edges, dtype=np.float64)
        if e.ndim != 1 or e.size < 2 or not np.all(np.isfinite(e)) or np.any(np.diff(e) <= 0):
            raise ValueError("x_edges must be finite and strictly increasing, at least two of them")
        if not (math.isfinite(self.width) and self.width > 0):
            raise ValueError(f"width must be finite and > 0; got {self.width!r}")
        object.__setattr__(self, "x_edges", e)

    @property
    def areas(self) -> np.ndarray:
        return np.diff(self.x_edges) * self.width


@dataclass(frozen=True)
class RadialBins:
    """Annuli r_k <= r < r_{k+1} about the entry point (normal incidence)."""

    r_edges: np.ndarray

    def __post_init__(self):
        e = np.asarray(self.r_edges, dtype=np.float64)
        if e.ndim != 1 or e.size < 2 or not np.all(np.isfinite(e)) or e[0] < 0 or np.any(np.diff(e) <= 0):
            raise ValueError("r_edges must be finite, >= 0 and strictly increasing, at least two of them")
        object.__setattr__(self, "r_edges", e)

    @property
    def areas(self) -> np.ndarray:
        return math.pi * np.diff(self.r_edges ** 2)


def inside_cosine(mu_o, eta: float) -> np.ndarray:
    """Cosine inside the medium of the light that leaves at cosine ``mu_o`` outside (Snell, η = n_in/n_out);
    0 for cosines outside that no inside direction reaches (η < 1)."""
    mu_o = np.asarray(mu_o, dtype=np.float64)
    return np.sqrt(np.clip(1.0 - (1.0 - mu_o * mu_o) / (eta * eta), 0.0, 1.0))


@njit(cache=True)
def _bin_index(edges, v):
    n = edges.shape[0] - 1
    if v < edges[0] or v > edges[n]:
        return -1
    if v == edges[n]:
        return n - 1
    return np.searchsorted(edges, v, side="right") - 1


@njit(cache=True)
def _add_break(t, t_lo, t_star, h, u_lo, u_hi, buf, nb):
    if not (t > t_lo) or not math.isfinite(t) or nb >= buf.shape[0]:
        return nb
    u = math.asinh((t - t_star) / h)
    if u_lo < u < u_hi:
        buf[nb] = u
        nb += 1
    return nb


@njit(cache=True)
def _point_directions(x, y, wt, s, c, sigma_t, g, eta, mu_c, a_tir, m_in, phi_breaks, mu_edges, phi_edges,
                      xg, wg, w_max, w1_max, de, el, mirror, out, buf):
    """Add ``wt`` × (integral (1) without T12 σs c / 4π-or-1) at the point (x, y >= 0, clamped) to the
    direction bins ``out[mu bin, phi bin]``, split at every edge crossing; also to the bin of -φo
    when ``mirror``."""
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
    u_lo = math.asinh((t_lo - t_star) / h)
    eu_lo = math.exp(u_lo)
    if sigma_t * (t_star + h * eu_lo) > 745.0:
        return
    u_hi = math.log(eu_lo + el / (sigma_t * h))
    de_h = de / (sigma_t * h)
    r2 = x * x + y * y
    nb = 0
    for m in m_in:  # depths where the inside cosine crosses an edge
        a = c * c - m * m
        bq = m * m * s * x
        kq = m * m * r2
        if a > 0.0:
            disc = math.sqrt(bq * bq + a * kq)
            t = kq / (bq + disc) if bq >= 0.0 else (-bq + disc) / a
            nb = _add_break(t, t_lo, t_star, h, u_lo, u_hi, buf, nb)
        elif a < 0.0:
            if bq > 0.0:
                q = bq * bq + a * kq
                if q >= 0.0:
                    sq = math.sqrt(q)
                    nb = _add_break(kq / (bq + sq), t_lo, t_star, h, u_lo, u_hi, buf, nb)
                    nb = _add_break((bq + sq) / (-a), t_lo, t_star, h, u_lo, u_hi, buf, nb)
        elif bq > 0.0:
            nb = _add_break(kq / (2.0 * bq), t_lo, t_star, h, u_lo, u_hi, buf, nb)
    if s > 0.0 and y > 0.0:  # depths where the azimuth crosses an edge
        for e in phi_breaks:
            t = (x - y * math.cos(e) / math.sin(e)) / s
            nb = _add_break(t, t_lo, t_star, h, u_lo, u_hi, buf, nb)
    br = np.sort(buf[:nb])
    fresnel = eta != 1.0
    iso = g == 0.0
    n = xg.shape[0]
    # under total internal reflection T21 ~ sqrt(u - u_lo) near the start: every piece of the first
    # panel is integrated in v = sqrt(u - u_lo)
    u_first = min(math.log(eu_lo + de_h), u_lo + w1_max, u_hi) if tir else u_lo
    u = u_lo
    ib = 0
    while u < u_hi:
        sqrt_map = u < u_first
        if sqrt_map:
            u_next = u_first
        else:
            u_next = min(math.log(math.exp(u) + de_h), u + w_max, u_hi)
        while ib < nb and br[ib] <= u:
            ib += 1
        if ib < nb and br[ib] < u_next:
            u_next = br[ib]
        width = u_next - u
        # the piece lies in one direction bin: find it at an interior point
        if sqrt_map:
            va = math.sqrt(u - u_lo)
            vw = math.sqrt(u_next - u_lo) - va
            vm = va + 0.5 * vw
            um = u_lo + vm * vm
        else:
            um = u + 0.5 * width
        eum = math.exp(um)
        tm = t_star + 0.5 * h * (eum - 1.0 / eum)
        dm = 0.5 * h * (eum + 1.0 / eum)
        mu_in = min(tm * c / dm, 1.0)
        mu_o = math.sqrt(max(0.0, 1.0 - eta * eta * (1.0 - mu_in * mu_in)))
        phi = math.atan2(y, x - tm * s)
        if phi >= math.pi:
            phi = -math.pi
        i = _bin_index(mu_edges, mu_o)
        j = _bin_index(phi_edges, phi)
        jm = -1
        if mirror:
            phm = -phi
            if phm >= math.pi:
                phm = -math.pi
            jm = _bin_index(phi_edges, phm)
        if i >= 0 and (j >= 0 or jm >= 0):
            acc = 0.0
            for q in range(n):
                if sqrt_map:
                    vv = va + 0.5 * vw * (xg[q] + 1.0)
                    uu = u_lo + vv * vv
                    wq = vw * vv * wg[q]  # du = 2 v dv, dv = vw/2 per unit of the rule
                else:
                    uu = u + 0.5 * width * (xg[q] + 1.0)
                    wq = 0.5 * width * wg[q]
                acc += wq * _beam_integrand(uu, t_star, h, c, sigma_t, eta, g, fresnel, iso)
            if j >= 0:
                out[i, j] += wt * acc
            if jm >= 0:
                out[i, jm] += wt * acc
        u = u_next


@njit(cache=True)
def _plane_kernel(x_nodes, x_wts, half_w, y_frac, yg, ywg, ray_tans, s, c, sigma_t, g, eta, r_floor, m_in,
                  phi_breaks, mu_edges, phi_edges, xg, wg, w_max, w1_max, de, el, out):
    mu_c = math.sqrt(1.0 - 1.0 / (eta * eta)) if eta > 1.0 else 0.0
    a_tir = c * c - mu_c * mu_c
    buf = np.empty(_MAX_BREAKS)
    ny = y_frac.shape[0]
    yedges = np.empty(ny + ray_tans.shape[0] + 64)
    on_ray = np.zeros(ny + ray_tans.shape[0] + 64, dtype=np.bool_)
    for k in range(x_nodes.shape[0]):
        for ix in range(x_nodes.shape[1]):
            wx = x_wts[k, ix]
            if wx == 0.0:
                continue
            x = x_nodes[k, ix]
            # y panels: the bin's (geometric from EPS w/2), and below them, where |x|/100 is smaller,
            # more geometric ones from |x|/100 (the 1/r corner at the entry point)
            yedges[0] = 0.0
            on_ray[0] = False
            ne = 1
            lo = 0.01 * abs(x)
            first = y_frac[1] * half_w
            if 0.0 < lo < first:
                n_extra = int(math.ceil(math.log(first / lo) / math.log(4.0)))
                for q in range(n_extra):
                    yedges[ne] = lo * (first / lo) ** (q / n_extra)
                    on_ray[ne] = False
                    ne += 1
            for q in range(1, ny):
                yedges[ne] = y_frac[q] * half_w
                on_ray[ne] = False
                ne += 1
            for tn in ray_tans:  # the rays through the entry point where the direction bins jump or kink
                yb = x * tn
                if 0.0 < yb < half_w:
                    yedges[ne] = yb
                    on_ray[ne] = True
                    ne += 1
            order = np.argsort(yedges[:ne])
            for p in range(ne - 1):
                a = yedges[order[p]]
                dy = yedges[order[p + 1]] - a
                if dy <= 0.0:
                    continue
                smooth = on_ray[order[p]] or on_ray[order[p + 1]]
                for q in range(yg.shape[0]):
                    v = yg[q]
                    if smooth:  # y = a + dy (3v² - 2v³): one-sided kinks and square roots at the ends made smooth
                        yy = a + dy * v * v * (3.0 - 2.0 * v)
                        wy = dy * 6.0 * v * (1.0 - v) * ywg[q]
                    else:
                        yy = a + dy * v
                        wy = dy * ywg[q]
                    xc, yc = _clamp_point(x, yy, r_floor)
                    _point_directions(xc, yc, wx * wy, s, c, sigma_t, g, eta, mu_c, a_tir, m_in, phi_breaks,
                                      mu_edges, phi_edges, xg, wg, w_max, w1_max, de, el, True, out[k], buf)
    return out


@njit(cache=True)
def _radial_kernel(r_nodes, r_wts, c, sigma_t, g, eta, r_floor, m_in, mu_edges, xg, wg, w_max, w1_max, de,
                   el, out):
    mu_c = math.sqrt(1.0 - 1.0 / (eta * eta)) if eta > 1.0 else 0.0
    a_tir = c * c - mu_c * mu_c
    buf = np.empty(_MAX_BREAKS)
    no_phi = np.empty(0)
    whole = np.array([-math.pi, math.pi])
    for k in range(r_nodes.shape[0]):
        for ir in range(r_nodes.shape[1]):
            if r_wts[k, ir] == 0.0:
                continue
            r = max(r_nodes[k, ir], r_floor)
            _point_directions(r, 0.0, r_wts[k, ir], 0.0, c, sigma_t, g, eta, mu_c, a_tir, m_in, no_phi, mu_edges,
                              whole, xg, wg, w_max, w1_max, de, el, False, out[k], buf)
    return out


def _graded(a: float, b: float, n: int, max_width: float = math.inf) -> np.ndarray:
    """Panel edges on [a, b] (0 <= a < b): geometric from a, or from EPS b when a = 0; panels
    wider than ``max_width`` cut in equal parts (the exponential tail of a wide bin)."""
    if a == 0.0:
        e = np.concatenate([[0.0], b * np.geomspace(EPS, 1.0, n)])
    else:
        e = np.geomspace(a, b, n + 1)
    parts = np.maximum(1, np.ceil(np.diff(e) / max_width)).astype(int)
    if np.all(parts == 1):
        return e
    return np.concatenate([np.linspace(lo, hi, k + 1)[:-1] for lo, hi, k in zip(e[:-1], e[1:], parts)] + [e[-1:]])


def _x_nodes(x_edges: np.ndarray, x_breaks: np.ndarray, panels: int, order: int, max_width: float):
    """Gauss nodes and weights per plane bin on graded panels (a bin straddling 0 split there), also
    split at ``x_breaks`` (where a kink ray leaves the strip), the panels next to those smoothstep-mapped."""
    xg, wg = _gauss_legendre(order)
    xg, wg = 0.5 * (xg + 1.0), 0.5 * wg
    rows = []
    for x0, x1 in zip(x_edges[:-1], x_edges[1:]):
        if x0 < 0.0 < x1:
            graded = np.concatenate([(-_graded(0.0, -x0, panels, max_width))[::-1],
                                     _graded(0.0, x1, panels, max_width)[1:]])
        elif x1 <= 0.0:
            graded = (-_graded(-x1, -x0, panels, max_width))[::-1]
        else:
            graded = _graded(x0, x1, panels, max_width)
        inner = x_breaks[(x_breaks > x0) & (x_breaks < x1)]
        e = np.concatenate([graded, inner])
        brk = np.concatenate([np.zeros(graded.size, bool), np.ones(inner.size, bool)])
        o = np.argsort(e, kind="stable")
        e, brk = e[o], brk[o]
        keep = np.diff(e) > 0
        a, d = e[:-1][keep, None], np.diff(e)[keep, None]
        smooth = (brk[:-1] | brk[1:])[keep, None]
        nodes = np.where(smooth, a + d * xg * xg * (3.0 - 2.0 * xg), a + d * xg)
        wts = np.where(smooth, d * 6.0 * xg * (1.0 - xg) * wg, d * wg)
        rows.append((nodes.ravel(), wts.ravel()))
    width = max(r[0].size for r in rows)
    xn = np.zeros((len(rows), width))
    xw = np.zeros((len(rows), width))
    for k, (nd, wt) in enumerate(rows):
        xn[k, :nd.size] = nd
        xw[k, :wt.size] = wt
    return xn, xw


def _kink_angles(s: float, c: float, mu_start: float, m_in: np.ndarray, phi_breaks: np.ndarray) -> np.ndarray:
    """Polar angles ψ in (0, π) of the rays through the entry point across which a direction bin's
    exitance jumps or kinks. Every crossing depth scales with r, so the path of (μ, φo) along the
    beam depends on ψ alone; its structure changes where the path passes a corner (m, e) of the
    bin grid (m an inside cosine edge, or ``mu_start`` where the light begins, e a φ edge),

        tan ψ = sin θm sin e / (sin θm cos e + m s / c)   (the point of the beam seen at (m, e)),

    and where two crossings of a μ edge m > c merge: the largest inside cosine along the beam,
    c r / sqrt(y² + c² x²), equals m at tan ψ = c sqrt(1 - m²) / sqrt(m² - c²)."""
    out = []
    for m in np.concatenate([[mu_start], m_in]):
        sm = math.sqrt(max(0.0, 1.0 - m * m))
        for e in phi_breaks:
            out.append(math.atan2(sm * math.sin(e), sm * math.cos(e) + m * s / c))
    for m in m_in[m_in > c]:
        out.append(math.atan2(c * math.sqrt(1.0 - m * m), math.sqrt(m * m - c * c)))
    psi = np.sort(np.array(out, dtype=np.float64))
    psi = psi[(psi > 0.0) & (psi < math.pi)]
    return psi[np.concatenate([[True], np.diff(psi) > 1e-13])] if psi.size else psi


def single_scattering_angles(medium: Medium, theta_i: float, bins, mu_edges, phi_edges,
                             area_order: int = AREA_ORDER, area_panels: int = AREA_PANELS,
                             depth_order: int = DEPTH_ORDER) -> np.ndarray:
    """Expected single-order tally of exit direction by position: array (n_pos, n_mu, n_phi).

    Parameters
    ----------
    medium : Medium
        Unreduced σs, σt, g and η (HG phase function).
    theta_i : float
        Incidence angle in degrees, [0, 90); :class:`RadialBins` need 0.
    bins : PlaneBins or RadialBins
        The position bins.
    mu_edges, phi_edges : array_like
        Direction bin edges, μo = cos θo outside in [0, 1], φo = atan2(u_y, u_x) in [-π, π].
    area_order, area_panels, depth_order : int
        Quadrature (module docstring).

    Returns
    -------
    ndarray
        Per unit incident power, the single-scattered weight leaving through each position bin
        in each direction bin, divided by (bin area × Δμ × Δφ): the density of exitance in
        (μo, φo) averaged over the position bin and the direction bin. Summed × Δμ Δφ over
        direction bins covering the hemisphere it is the bin average of
        ``SingleScattering.rd``; divided by μo it is radiance.

    Examples
    --------
    >>> from bssrdf_ref import Medium
    >>> m = Medium(sigma_s=1.0, sigma_a=0.1)
    >>> v = single_scattering_angles(m, 0.0, RadialBins([0.5, 1.0]), [0.0, 0.5, 1.0], [-np.pi, 0.0, np.pi])
    >>> v.shape, bool(np.allclose(v[..., 0], v[..., 1]))
    ((1, 2, 2), True)
    """
    if not isinstance(bins, (PlaneBins, RadialBins)):
        raise ValueError(f"bins must be PlaneBins or RadialBins; got {type(bins).__name__}")
    theta_i = check_theta_i(theta_i)
    mu, ph = check_direction_edges(mu_edges, phi_edges)
    for name, v in (("area_order", area_order), ("area_panels", area_panels), ("depth_order", depth_order)):
        if int(v) != v or v < 1:
            raise ValueError(f"{name} must be an integer >= 1; got {v!r}")
    n_pos = len(bins.areas)
    out = np.zeros((n_pos, mu.size - 1, ph.size - 1))
    t12 = entry_transmittance(theta_i, medium.eta)
    if medium.sigma_s == 0.0 or t12 <= 0.0:
        return out
    w12 = refracted_direction(theta_i, medium.eta)
    s, c = float(w12[0]), float(-w12[2])
    eta = medium.eta
    mu_c = math.sqrt(1.0 - 1.0 / (eta * eta)) if eta > 1.0 else 0.0
    m_in = inside_cosine(mu, eta)
    m_in = np.unique(m_in[(m_in > mu_c) & (m_in < 1.0)])
    xg, wg = _gauss_legendre(depth_order)
    r_floor = R_FLOOR / medium.sigma_t
    dmu, dphi = np.diff(mu), np.diff(ph)
    max_width = MAX_WIDTH / medium.sigma_t
    if isinstance(bins, RadialBins):
        if theta_i != 0.0:
            raise ValueError(f"radial bins need normal incidence (theta_i = 0); got theta_i = {theta_i:g}")
        ag, aw = _gauss_legendre(area_order)
        ag, aw = 0.5 * (ag + 1.0), 0.5 * aw
        e = bins.r_edges
        rn, rw = [], []
        for r0, r1 in zip(e[:-1], e[1:]):
            pe = _graded(r0, r1, area_panels, max_width)  # geometric: r Rd1 has an r log r term at the entry point
            nodes = (pe[:-1, None] + np.diff(pe)[:, None] * ag).ravel()
            rn.append(nodes)
            rw.append((np.diff(pe)[:, None] * aw).ravel() * 2.0 * math.pi * nodes)
        lumped = np.zeros((n_pos, mu.size - 1, 1))
        _radial_kernel(np.array(rn), np.array(rw), c, medium.sigma_t, medium.g, eta, r_floor, m_in, mu, xg, wg,
                       _W, _W1, _DE, _L, lumped)
        # every depth leaves radially: the annulus's light is spread evenly over the azimuth
        out[:] = lumped / (2.0 * math.pi)
        out /= (bins.areas[:, None, None] * dmu[None, :, None])
    elif isinstance(bins, PlaneBins):
        brk = np.unique(np.abs(ph))
        brk = brk[(brk > 0.0) & (brk < math.pi)]
        psi = _kink_angles(s, c, mu_c, m_in, brk)
        psi = psi[np.abs(psi - 0.5 * math.pi) > 1e-12]
        ray_tans = np.tan(psi)
        xn, xw = _x_nodes(bins.x_edges, 0.5 * bins.width / ray_tans, area_panels, area_order, max_width)
        yg, ywg = _gauss_legendre(area_order)
        yg, ywg = 0.5 * (yg + 1.0), 0.5 * ywg
        y_frac = _graded(0.0, 1.0, area_panels, max_width / (0.5 * bins.width))
        _plane_kernel(xn, xw, 0.5 * bins.width, y_frac, yg, ywg, ray_tans, s, c, medium.sigma_t, medium.g, eta,
                      r_floor, m_in, brk, mu, ph, xg, wg, _W, _W1, _DE, _L, out)
        out /= (bins.areas[:, None, None] * dmu[None, :, None] * dphi[None, None, :])
    else:
        raise ValueError(f"bins must be PlaneBins or RadialBins; got {type(bins).__name__}")
    p_iso = 1.0 if medium.g != 0.0 else _INV_4PI
    return out * (t12 * medium.sigma_s * c * p_iso)
