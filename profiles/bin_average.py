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

__all__ = ["BinAverages", "BinAverageWarning", "bin_averages", "RTOL", "SE_FRAC", "NODES", "SAFETY"]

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
    e = np.asarray(x_edges, dtype=float)
    if e.ndim != 1 or e.size < 2 or not np.all(np.isfinite(e)) or np.any(np.diff(e) <= 0):
        raise ValueError("x_edges must be finite and strictly increasing, at least two of them")
    if not (np.isfinite(half_width) and half_width > 0):
        raise ValueError(f"half_width must be finite and > 0; got {half_width!r}")
    if not (rtol > 0 and se_frac >= 0):
        raise ValueError(f"rtol must be > 0 and se_frac >= 0; got {rtol!r}, {se_frac!r}")
    nb = e.size - 1
    se = np.zeros(nb) if stderr is None else np.asarray(stderr, dtype=float)
    if se.shape != (nb,):
        raise ValueError(f"stderr must have one value per bin ({nb}); got shape {se.shape}")
    se = np.where(np.isfinite(se) & (se > 0), se, 0.0)
    t, w = _rule(nodes)
    area = np.diff(e) * half_width

    cells, owner = _initial_cells(e, half_width)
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
        warnings.warn(f"the function is not finite in {bad.size} of {nb} bins (first: x in [{e[bad[0]]:g}, "
                      f"{e[bad[0] + 1]:g}]); their averages are NaN", BinAverageWarning, stacklevel=2)
    slow = np.nonzero(~converged & finite)[0]
    if slow.size:
        k = slow[0]
        warnings.warn(f"bin average not converged in {slow.size} of {nb} bins within {max_levels} levels and "
                      f"{max_cells} cells (first: x in [{e[k]:g}, {e[k + 1]:g}], estimated error "
                      f"{total_err[k] / area[k]:.3g}, tolerance {tol[k] / area[k]:.3g})", BinAverageWarning,
                      stacklevel=2)
    return BinAverages(values, total_err / area, tol / area, evaluations, converged)
