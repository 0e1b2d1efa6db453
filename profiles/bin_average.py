"""Converged bin averages of a function over rectangles (x bin × strip), by adaptive cubature.

A reference bin is the rectangle [x_k, x_{k+1}] × [-w/2, w/2] (DESIGN §3, "Like with like"), and
a curve is held against it through its average over that rectangle. Near the entry point and,
at grazing light, along the ridge that single scattering leaves on y = 0 (width about
|x| cot θt), a fixed tensor Gauss-Legendre rule misses most of the bin's mass: 8 × 4 nodes put
the single-scattering average of the bin at x = 0.5 mfp of ``map-ap0p95-t85-eta1`` 46% low.

The rule (per bin, vectorized over all bins)
--------------------------------------------
Rd(x, y) = Rd(x, -y) for every model (the beam lies in the plane y = 0), so each bin is
integrated over y in [0, w/2]. A bin is split at x = 0 when its edges straddle the entry
point. Every cell C carries two estimates: the n × n Gauss-Legendre rule on C and the sum of
the same rule on its four quarters; the latter is the cell's value, SAFETY (10) times their difference its error
estimate (the classical embedded-subdivision estimate, Davis & Rabinowitz, *Methods of
Numerical Integration*, 2nd ed. 1984, §5.4, with a margin: without it the estimate was measured
3x too small at the entry point of grazing light with η = 1.3). A bin is converged when the sum of its cells'
error estimates is at most its tolerance

    tol_k = max(rtol |avg_k|, se_frac · se_k, atol),

``se_k`` being the reference's standard error of the bin (the average is then exact to a
fraction of the reference's own noise); otherwise its cells with the largest errors (at least
a quarter of the bin's largest) are quartered, and the loop goes on until every bin has
converged or the budget (``max_levels`` quarterings of one cell, ``max_cells`` cells in all)
is spent, after which a warning names the bins that were not.

The sphere's bins
-----------------
On a :class:`bssrdf_ref.geometry.Sphere` a bin is a region of its surface chart (u, v) and its
value is per unit area of the sphere: avg = ∫_bin f J du dv / ∫_bin J du dv, J the chart's area
element (:meth:`~bssrdf_ref.geometry.Sphere.jacobian`). :func:`sphere_strip_averages` (the
great-circle strip, u bins × |v| < w/2), :func:`sphere_annulus_averages` (annuli in the arc
length ρ, integrated in (ρ, φ)) and :func:`sphere_cell_averages` (map cells) run the same rule
on f·J and divide by the sphere's area of the bin (``cell_area``, ``annulus_area``).

References
----------
P. J. Davis, P. Rabinowitz, *Methods of Numerical Integration*, 2nd ed., Academic Press 1984,
§5.4 (adaptive cubature by subdivision with embedded error estimates); A. C. Genz,
A. A. Malik, J. Comput. Appl. Math. 6 (1980) 295-302 (the adaptive strategy: refine the cells
with the largest error estimates first).

Examples
--------
>>> import numpy as np
>>> res = bin_averages(lambda x, y: 1.0 / np.hypot(x, y), np.array([0.0, 0.5]), 0.25)
>>> exact = (0.5 * np.arcsinh(0.5) + 0.25 * np.arcsinh(2.0)) / (0.5 * 0.25)  # mean of 1/r over [0, .5] x [0, .25]
>>> bool(abs(res.values[0] / exact - 1) < 1e-4)
True
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

__all__ = ["BinAverages", "BinAverageWarning", "bin_averages", "sphere_strip_averages", "sphere_annulus_averages",
           "sphere_cell_averages", "RTOL", "SE_FRAC", "NODES", "SAFETY"]

#: default relative accuracy of a bin average
RTOL = 1e-3
#: the error estimate is taken as SAFETY x |fine - coarse|: at the entry point of grazing light
#: with η = 1.3 (single scattering, ``map-ap0p1-t85-eta1p3``) the first estimates were measured
#: 3x below the true error
SAFETY = 10.0
#: default accuracy as a fraction of the reference's standard error of the bin
SE_FRAC = 0.2
#: Gauss-Legendre nodes per direction in each cell
NODES = 3

_QUARTERS = np.array([[0.0, 0.5, 0.0, 0.5], [0.5, 1.0, 0.0, 0.5], [0.0, 0.5, 0.5, 1.0], [0.5, 1.0, 0.5, 1.0]])


class BinAverageWarning(RuntimeWarning):
    """A bin average missed its tolerance within the budget, or the function was not finite there."""


@dataclass(frozen=True)
class BinAverages:
    """Bin averages ``values``, their estimated absolute errors ``errors`` (same units), the
    tolerance each bin was held to, the number of function evaluations, and which bins met their
    tolerance."""

    values: np.ndarray
    errors: np.ndarray
    tolerance: np.ndarray
    evaluations: int
    converged: np.ndarray


def _rule(n: int):
    t, w = np.polynomial.legendre.leggauss(n)
    return 0.5 * (t + 1.0), 0.5 * w  # nodes and weights on [0, 1]


def _integrate(f, cells: np.ndarray, nodes, weights) -> np.ndarray:
    """∫∫ f over each cell (rows x0, x1, y0, y1) by the tensor rule."""
    x0, x1, y0, y1 = cells.T
    dx, dy = x1 - x0, y1 - y0
    xs = x0[:, None] + dx[:, None] * nodes[None, :]
    ys = y0[:, None] + dy[:, None] * nodes[None, :]
    vals = np.asarray(f(xs[:, :, None], ys[:, None, :]), dtype=float)
    vals = np.broadcast_to(vals, (len(cells), len(nodes), len(nodes)))
    return np.einsum("cij,i,j->c", vals, weights, weights) * dx * dy


def _quarter(cells: np.ndarray) -> np.ndarray:
    """The four quarters of each cell, as rows of (x0, x1, y0, y1), quarters of a cell adjacent."""
    x0, x1, y0, y1 = cells.T
    dx, dy = (x1 - x0)[:, None], (y1 - y0)[:, None]
    q = _QUARTERS[None]
    out = np.stack([x0[:, None] + dx * q[..., 0], x0[:, None] + dx * q[..., 1],
                    y0[:, None] + dy * q[..., 2], y0[:, None] + dy * q[..., 3]], axis=-1)
    return out.reshape(-1, 4)


def _initial_cells(x_edges: np.ndarray, half_width: float):
    """One cell per bin over y in [0, w/2]; a bin whose edges straddle x = 0 in two."""
    lo, hi = x_edges[:-1], x_edges[1:]
    straddle = (lo < 0.0) & (hi > 0.0)
    owner = np.concatenate([np.arange(lo.size), np.nonzero(straddle)[0]])
    left = np.concatenate([lo, np.zeros(straddle.sum())])
    right = np.concatenate([np.where(straddle, 0.0, hi), hi[straddle]])
    cells = np.stack([left, right, np.zeros_like(left), np.full_like(left, half_width)], axis=1)
    return cells, owner


def bin_averages(f, x_edges, half_width: float, stderr=None, rtol: float = RTOL, se_frac: float = SE_FRAC,
                 atol: float | None = None, nodes: int = NODES, max_levels: int = 24,
                 max_cells: int = 400_000) -> BinAverages:
    """Averages of ``f(x, y)`` over the rectangles [x_k, x_{k+1}] × [-w/2, w/2], assuming
    f(x, y) = f(x, -y), each to the tolerance of the module docstring.

    ``f`` takes broadcastable arrays x, y and returns values of their broadcast shape.
    ``stderr`` (one per bin, or None) is the reference's standard error of each bin; NaN or
    infinite entries count as none. ``atol`` defaults to 1e-12 of the largest |average|.
    A non-finite value of ``f`` in a bin makes that bin's average NaN (it never converges).
    """
    e = _check_edges("x_edges", x_edges)
    _check_half_width(half_width)
    _check_rtol(rtol, se_frac)
    cells, owner = _initial_cells(e, half_width)
    area = np.diff(e) * half_width
    return _adaptive(f, cells, owner, area, stderr, rtol, se_frac, atol, nodes, max_levels, max_cells,
                     lambda k: f"x in [{e[k]:g}, {e[k + 1]:g}]")


# ---- the sphere's bins ---------------------------------------------------------------------------
def sphere_strip_averages(f, sphere, u_edges, half_width: float, stderr=None, rtol: float = RTOL,
                          se_frac: float = SE_FRAC, atol: float | None = None, nodes: int = NODES,
                          max_levels: int = 24, max_cells: int = 400_000) -> BinAverages:
    """Averages of ``f(u, v)`` over the sphere's strip bins, u in [u_k, u_{k+1}], |v| < w/2 of the
    chart (:class:`bssrdf_ref.geometry.Sphere`), per unit area of the sphere:

        avg_k = ∫_bin f J du dv / ∫_bin J du dv,    J = ``sphere.jacobian``,

    the quantity the tracer's great-circle strip tally scores (escaped weight over the sphere's area
    of the bin). ``f`` is a function of the chart coordinates with f(u, v) = f(u, -v) (every model:
    the beam lies in the plane v = 0), so each bin is integrated over v in [0, w/2], by the
    adaptive rule of the module docstring on f·J; the denominator is ``sphere.cell_area``. Chart
    points beyond the antipode (ρ > πR, where J = 0) are never passed to ``f``. As R → ∞ this is
    :func:`bin_averages`. Arguments as there; ``ValueError`` for a bin wholly beyond ρ = πR.

    Examples
    --------
    >>> from bssrdf_ref.geometry import Sphere
    >>> res = sphere_strip_averages(lambda u, v: 2.0 + 0.0 * u, Sphere(3.0), np.array([0.0, 1.0, 2.0]), 0.25)
    >>> bool(np.all(np.abs(res.values - 2.0) <= res.errors))
    True
    """
    e = _check_edges("u_edges", u_edges)
    _check_half_width(half_width)
    _check_rtol(rtol, se_frac)
    cells, owner = _initial_cells(e, half_width)
    cells, owner = _split_at_antipode(cells, owner, sphere.arc_max, e, np.array([0.0, half_width]))
    area = _sphere_area(sphere.cell_area(e[:-1], e[1:], 0.0, half_width), "u_edges", sphere)
    return _adaptive(_times_jacobian(f, sphere), cells, owner, area, stderr, rtol, se_frac, atol, nodes,
                     max_levels, max_cells, lambda k: f"u in [{e[k]:g}, {e[k + 1]:g}]")


def sphere_annulus_averages(f, sphere, rho_edges, stderr=None, rtol: float = RTOL, se_frac: float = SE_FRAC,
                            atol: float | None = None, nodes: int = NODES, max_levels: int = 24,
                            max_cells: int = 400_000) -> BinAverages:
    """Averages of ``f(u, v)`` over the sphere's annuli ρ = sqrt(u² + v²) in [ρ_k, ρ_{k+1}] (arc
    length from the entry point), per unit area of the sphere: ∫ f J du dv / ∫ J du dv, the
    denominator ``sphere.annulus_area``, what the tracer's radial tally scores.

    The annulus is integrated in the polar chart coordinates (ρ, φ), du dv = ρ dρ dφ, over
    φ in [0, π] (f(u, v) = f(u, -v)), by the adaptive rule of the module docstring on
    f(ρ cos φ, ρ sin φ) J ρ. Arguments as :func:`sphere_strip_averages`.

    Examples
    --------
    >>> from bssrdf_ref.geometry import Sphere
    >>> res = sphere_annulus_averages(lambda u, v: 1.0 + 0.0 * u, Sphere(2.0), np.array([0.0, 0.5, 6.0]))
    >>> bool(np.all(np.abs(res.values - 1.0) <= res.errors))
    True
    """
    e = _check_edges("rho_edges", rho_edges)
    if e[0] < 0.0:
        raise ValueError(f"rho_edges must be >= 0 (arc lengths from the entry point); got {e[0]:g}")
    _check_rtol(rtol, se_frac)
    nb = e.size - 1
    # ρ beyond πR is off the sphere (J = 0): the cells stop there
    cells = np.stack([np.minimum(e[:-1], sphere.arc_max), np.minimum(e[1:], sphere.arc_max), np.zeros(nb),
                      np.full(nb, np.pi)], axis=1)
    area = _sphere_area(0.5 * sphere.annulus_area(e[:-1], e[1:]), "rho_edges", sphere)
    g = _times_jacobian(f, sphere)

    def polar(rho, phi):
        return g(rho * np.cos(phi), rho * np.sin(phi)) * rho

    return _adaptive(polar, cells, np.arange(nb), area, stderr, rtol, se_frac, atol, nodes, max_levels,
                     max_cells, lambda k: f"rho in [{e[k]:g}, {e[k + 1]:g}]")


def sphere_cell_averages(f, sphere, u_edges, v_edges, stderr=None, rtol: float = RTOL, se_frac: float = SE_FRAC,
                         atol: float | None = None, nodes: int = NODES, max_levels: int = 24,
                         max_cells: int = 400_000) -> BinAverages:
    """Averages of ``f(u, v)`` over the sphere's map cells [u_i, u_{i+1}] × [v_j, v_{j+1}] of the
    chart, per unit area of the sphere: ∫ f J du dv / ``sphere.cell_area``, what the tracer's map
    tally scores. No symmetry is assumed; a cell whose edges straddle u = 0 or v = 0 is split
    there (the entry point's singularity at a corner). The results have shape (n_u, n_v);
    ``stderr`` is None or of that shape. Arguments otherwise as :func:`sphere_strip_averages`.

    Examples
    --------
    >>> from bssrdf_ref.geometry import Sphere
    >>> res = sphere_cell_averages(lambda u, v: 3.0 + 0.0 * u, Sphere(1.0), [-1.0, 0.0, 1.0], [-0.5, 0.5])
    >>> res.values.shape, bool(np.all(np.abs(res.values - 3.0) <= res.errors))
    ((2, 1), True)
    """
    eu, ev = _check_edges("u_edges", u_edges), _check_edges("v_edges", v_edges)
    _check_rtol(rtol, se_frac)
    nu, nv = eu.size - 1, ev.size - 1
    u0, v0 = np.meshgrid(eu[:-1], ev[:-1], indexing="ij")
    u1, v1 = np.meshgrid(eu[1:], ev[1:], indexing="ij")
    cells = np.stack([u0.ravel(), u1.ravel(), v0.ravel(), v1.ravel()], axis=1)
    owner = np.arange(nu * nv)
    for axis in (0, 2):  # split at u = 0, then at v = 0
        cells, owner = _split(cells, owner, axis, 0.0)
    cells, owner = _split_at_antipode(cells, owner, sphere.arc_max, eu, ev)
    area = _sphere_area(sphere.cell_area(u0, u1, v0, v1).ravel(), "u_edges and v_edges", sphere)
    se = None if stderr is None else np.asarray(stderr, dtype=float)
    if se is not None and se.shape != (nu, nv):
        raise ValueError(f"stderr must have one value per map cell ({nu}, {nv}); got shape {se.shape}")

    def where(k):
        i, j = divmod(k, nv)
        return f"u in [{eu[i]:g}, {eu[i + 1]:g}], v in [{ev[j]:g}, {ev[j + 1]:g}]"

    res = _adaptive(_times_jacobian(f, sphere), cells, owner, area, None if se is None else se.ravel(), rtol,
                    se_frac, atol, nodes, max_levels, max_cells, where)
    return BinAverages(res.values.reshape(nu, nv), res.errors.reshape(nu, nv), res.tolerance.reshape(nu, nv),
                       res.evaluations, res.converged.reshape(nu, nv))


def _split(cells, owner, axis: int, at: float):
    """The cells whose range along ``axis`` (0: x, 2: y) straddles ``at``, cut in two there."""
    lo, hi = cells[:, axis], cells[:, axis + 1]
    cut = (lo < at) & (hi > at)
    left, right = cells.copy(), cells[cut].copy()
    left[cut, axis + 1] = at
    right[:, axis] = at
    return np.concatenate([left, right]), np.concatenate([owner, owner[cut]])


def _split_at_antipode(cells, owner, rho_max: float, u_edges, v_edges):
    """Cells cut where the circle ρ = πR (beyond it J = 0, a kink of the integrand) meets the
    lines u = u_edge and v = v_edge: each piece then holds an arc of the circle from corner to
    edge, so that the nodes of its rule see both sides of the kink (a cell the circle merely
    clips near a side keeps all its nodes inside, and its error estimate misses the kink)."""
    for axis, edges in ((0, v_edges), (2, u_edges)):  # u cuts from the v lines, v cuts from the u lines
        a = np.abs(np.asarray(edges, dtype=float))
        a = a[a < rho_max]
        for at in np.unique(np.sqrt(rho_max ** 2 - a * a)):
            for signed in (-at, at):
                cells, owner = _split(cells, owner, axis, signed)
    return cells, owner


def _times_jacobian(f, sphere):
    """(u, v) -> f(u, v) J(u, v); points beyond ρ = πR (J = 0) are moved onto ρ = πR before ``f``
    sees them, so that ``f`` is asked only for points of the sphere."""
    rho_max = sphere.arc_max

    def g(u, v):
        u, v = np.broadcast_arrays(np.asarray(u, dtype=float), np.asarray(v, dtype=float))
        rho = np.hypot(u, v)
        s = np.where(rho > rho_max, rho_max / np.where(rho > 0.0, rho, 1.0), 1.0)
        return np.asarray(f(u * s, v * s), dtype=float) * sphere.jacobian(u, v)

    return g


def _sphere_area(area, name: str, sphere) -> np.ndarray:
    area = np.asarray(area, dtype=float)
    if np.any(area <= 0.0):
        raise ValueError(f"{name} must give bins on the sphere: every bin within the arc length "
                         f"πR = {sphere.arc_max:g} of the entry point")
    return area


# ---- the rule ------------------------------------------------------------------------------------
def _check_edges(name: str, edges) -> np.ndarray:
    e = np.asarray(edges, dtype=float)
    if e.ndim != 1 or e.size < 2 or not np.all(np.isfinite(e)) or np.any(np.diff(e) <= 0):
        raise ValueError(f"{name} must be finite and strictly increasing, at least two of them")
    return e


def _check_half_width(half_width) -> None:
    if not (np.isfinite(half_width) and half_width > 0):
        raise ValueError(f"half_width must be finite and > 0; got {half_width!r}")


def _check_rtol(rtol, se_frac) -> None:
    if not (rtol > 0 and se_frac >= 0):
        raise ValueError(f"rtol must be > 0 and se_frac >= 0; got {rtol!r}, {se_frac!r}")


def _adaptive(f, cells, owner, area, stderr, rtol, se_frac, atol, nodes, max_levels, max_cells,
              where) -> BinAverages:
    """The adaptive rule of the module docstring: ∫ f over the initial ``cells`` (rows x0, x1, y0,
    y1), summed per bin (``owner``), divided by the bins' ``area``; ``where(k)`` names bin k in
    the warnings."""
    nb = area.size
    se = np.zeros(nb) if stderr is None else np.asarray(stderr, dtype=float)
    if se.shape != (nb,):
        raise ValueError(f"stderr must have one value per bin ({nb}); got shape {se.shape}")
    se = np.where(np.isfinite(se) & (se > 0), se, 0.0)
    t, w = _rule(nodes)

    coarse = _integrate(f, cells, t, w)
    kids = _quarter(cells)
    kid_vals = _integrate(f, kids, t, w)
    evaluations = (len(cells) + len(kids)) * nodes * nodes
    # the accepted pieces of each bin, and the frontier still open for refinement
    val = kid_vals.reshape(-1, 4).sum(axis=1)
    err = SAFETY * np.abs(val - coarse)
    depth = np.zeros(len(cells), dtype=int)
    kid_vals = kid_vals.reshape(-1, 4)

    while True:
        total = np.bincount(owner, weights=val, minlength=nb)
        total_err = np.bincount(owner, weights=np.where(np.isfinite(err), err, np.inf), minlength=nb)
        avg = total / area
        finite = np.isfinite(avg)
        scale = np.max(np.abs(avg[finite])) if finite.any() else 0.0
        floor = 1e-12 * scale if atol is None else atol
        tol = np.maximum(np.maximum(rtol * np.abs(np.where(finite, avg, 0.0)), se_frac * se), floor) * area
        open_bins = ~(total_err <= tol) & finite
        if not open_bins.any():
            break
        worst = np.zeros(nb)
        np.maximum.at(worst, owner, np.where(np.isfinite(err), err, 0.0))
        pick = open_bins[owner] & (err >= 0.25 * worst[owner]) & (depth < max_levels)
        if not pick.any() or len(cells) + 3 * pick.sum() > max_cells:
            break
        # quarter the picked cells: their quarters become cells, with values from their own quarters
        new_cells = _quarter(cells[pick])
        new_coarse = kid_vals[pick].reshape(-1)
        grand = _quarter(new_cells)
        grand_vals = _integrate(f, grand, t, w).reshape(-1, 4)
        evaluations += len(grand) * nodes * nodes
        new_val = grand_vals.sum(axis=1)
        keep = ~pick
        cells = np.concatenate([cells[keep], new_cells])
        owner = np.concatenate([owner[keep], np.repeat(owner[pick], 4)])
        depth = np.concatenate([depth[keep], np.repeat(depth[pick] + 1, 4)])
        val = np.concatenate([val[keep], new_val])
        err = np.concatenate([err[keep], SAFETY * np.abs(new_val - new_coarse)])
        kid_vals = np.concatenate([kid_vals[keep], grand_vals])

    converged = (total_err <= tol) & finite
    values = np.where(finite, avg, np.nan)
    if not finite.all():
        bad = np.nonzero(~finite)[0]
        warnings.warn(f"the function is not finite in {bad.size} of {nb} bins (first: {where(bad[0])}); their "
                      f"averages are NaN", BinAverageWarning, stacklevel=3)
    slow = np.nonzero(~converged & finite)[0]
    if slow.size:
        k = slow[0]
        warnings.warn(f"bin average not converged in {slow.size} of {nb} bins within {max_levels} levels and "
                      f"{max_cells} cells (first: {where(k)}, estimated error "
                      f"{total_err[k] / area[k]:.3g}, tolerance {tol[k] / area[k]:.3g})", BinAverageWarning,
                      stacklevel=3)
    return BinAverages(values, total_err / area, tol / area, evaluations, converged)
