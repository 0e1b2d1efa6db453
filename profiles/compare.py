"""Comparison metrics between a curve and a stored reference (DESIGN §3, "Comparison metrics").

Per-bin relative error (curve - reference)/reference, restricted to bins whose reference has a
relative standard error under ``max_rel_stderr`` (5%), is not flagged as heavy-tailed
(:func:`montecarlo.precision.heavy_tail`), and whose |x| lies in ``x_range`` (default
:func:`compared_range`: [0.5, 16] mean free paths on a flat surface, on a sphere the arc length |s| in
[0.5, min(8, πR)], the sphere atlas's); reported as max and RMS relative error, plus the relative error of
the total. A compared bin where the curve is NaN or infinite is never dropped: its relative
error is +inf (max and RMS become inf) and its x is listed in ``Comparison.nonfinite_x``.
A curve that does not reach every bin (a tabulated curve over a shorter x range) is compared on
the bins it reaches; the others that the reference's rule would compare are listed in
``Comparison.left_out`` and ``Comparison.left_out_ranges``.
Model curves are compared as *bin averages* over the same rectangles the tracer
scores (x bin × strip), converged by the adaptive cubature of :mod:`profiles.bin_average` to
max(1e-3 relative, 0.2 of the reference's standard error) in every bin, so neither a binning
bias nor a quadrature error enters the metric.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from bssrdf_ref.models.base import CURVED

from .bin_average import RTOL, SE_FRAC, BinAverages, bin_averages, sphere_strip_averages
from .store import Reference

__all__ = ["Comparison", "compare", "compared_range", "has_scene_total", "FLAT_RANGE", "SPHERE_S_MAX", "model_curve", "model_bin_averages", "model_total", "compare_model",
           "reference_order"]


#: the compared |x| on a flat surface (the half-space, a slab's faces), mean free paths
FLAT_RANGE = (0.5, 16.0)
#: the farthest compared arc length |s| on a sphere, mean free paths: the sphere references are traced to
#: their target out to 8 (profiles/scenes.toml), and the chart ends at the antipode, s = πR
SPHERE_S_MAX = 8.0


def compared_range(scene) -> tuple[float, float]:
    """The range of |x| in mean free paths that :func:`compare` compares by default on ``scene``
    (a :class:`profiles.Scene`): :data:`FLAT_RANGE` on a flat surface; on a sphere the arc length
    |s| in [0.5, min(:data:`SPHERE_S_MAX`, πR)], the range of the sphere atlas
    (:mod:`reports.sphere_atlas`).

    >>> import profiles
    >>> compared_range(profiles.scene("sphere-ap0p9-r2-t0-eta1p3"))
    (0.5, 6.283185307179586)
    """
    g = scene.geometry
    if g.kind != "sphere":
        return FLAT_RANGE
    return (FLAT_RANGE[0], min(SPHERE_S_MAX, g.arc_max / scene.medium.mean_free_path))


@dataclass(frozen=True)
class Comparison:
    """What :func:`compare` reports."""

    max_rel_error: float
    rms_rel_error: float
    total_rel_error: float | None
    bins: int
    x_range: tuple[float, float]
    rel_error: np.ndarray  # per bin, NaN where the bin is not used, +-inf where the curve is not finite
    seconds: float | None = None  # evaluation time of the curve, where measured
    nonfinite_x: tuple[float, ...] = ()  # x of the compared bins where the curve is NaN or infinite
    #: per bin, True where the reference's rule would compare the bin but the curve does not reach
    #: across it whole (``covered`` of :func:`compare`); None when the curve reaches every bin
    left_out: np.ndarray | None = None
    #: the x ranges (lo, hi) of the left-out bins, adjacent bins merged, in increasing x
    left_out_ranges: tuple[tuple[float, float], ...] = ()

    @property
    def bins_left_out(self) -> int:
        """How many bins :attr:`left_out` lists."""
        return 0 if self.left_out is None else int(np.count_nonzero(self.left_out))

    def as_dict(self) -> dict:
        return {"max_rel_error": self.max_rel_error, "rms_rel_error": self.rms_rel_error,
                "total_rel_error": self.total_rel_error, "bins": self.bins, "x_range": list(self.x_range),
                "seconds": self.seconds, "nonfinite_x": list(self.nonfinite_x), "bins_left_out": self.bins_left_out,
                "left_out_ranges": [list(r) for r in self.left_out_ranges]}


def _runs(mask: np.ndarray, edges: np.ndarray) -> tuple[tuple[float, float], ...]:
    """The x ranges of the runs of adjacent True bins of ``mask`` (bins between ``edges``)."""
    m = np.concatenate([[False], np.asarray(mask, dtype=bool), [False]])
    d = np.diff(m.astype(np.int8))
    starts, stops = np.nonzero(d == 1)[0], np.nonzero(d == -1)[0]
    return tuple((float(edges[a]), float(edges[b])) for a, b in zip(starts, stops))


def compare(curve, reference: Reference, total: float | None = None, x_range=None,
            max_rel_stderr: float = 0.05, seconds: float | None = None, order: str = "all",
            curve_bins=None, covered=None, side: str = "reflect") -> Comparison:
    """Metrics of ``curve`` (values on ``reference.x``) against ``reference``.

    ``x_range`` is in mean free paths 1/σt' of the scene's medium (None: :func:`compared_range` of
    the reference's scene; on a sphere it bounds the arc length |s|). ``total`` is the curve's
    integrated total, compared with the reference total of the same ``order`` when given.
    ``order`` is the scattering-order view of the reference: ``"all"``, or ``"single"`` for a
    single-scattering curve. ``curve_bins``, a boolean per bin, leaves out the bins where the
    curve itself is not good enough (a measured curve's own standard error). ``covered``, a
    boolean per bin, says which bins the curve reaches across whole (a tabulated curve's x range):
    the others are not compared, and those the reference's rule would compare are listed in
    :attr:`Comparison.left_out` and :attr:`Comparison.left_out_ranges`. ``side`` is the face of a
    slab reference (``"reflect"``, ``"transmit"``) the curve is held against.

    Examples
    --------
    >>> import profiles
    >>> ref = profiles.load("paper-sa0p01-t0-eta1")
    >>> c = compare(ref.rd, ref, covered=ref.x < 8.0)  # a curve that stops at x = 8
    >>> c.bins_left_out, c.left_out_ranges
    (16, ((7.75, 15.75),))
    """
    x, rd, err = reference.profile(order, side)
    x_range = compared_range(reference.scene) if x_range is None else x_range
    curve = np.asarray(curve, dtype=float)
    if curve.shape != rd.shape:
        raise ValueError(f"curve must have one value per reference bin ({rd.size}); got shape {curve.shape}")
    ell = reference.scene.medium.mean_free_path
    ax = np.abs(x) / ell
    with np.errstate(divide="ignore", invalid="ignore"):
        rel_se = np.where(rd > 0, err / rd, np.inf)
        rel = (curve - rd) / rd
    flagged = reference.heavy_tail(order, side)
    use = (ax >= x_range[0]) & (ax <= x_range[1]) & (rel_se < max_rel_stderr) & ~flagged
    left_out, ranges = None, ()
    if covered is not None:
        covered = np.asarray(covered, dtype=bool)
        if covered.shape != rd.shape:
            raise ValueError(f"covered must have one value per reference bin ({rd.size}); got shape {covered.shape}")
        left = use & ~covered
        if left.any():
            left_out, ranges = left, _runs(left, reference.x_edges)
        use &= covered
    if curve_bins is not None:
        use &= np.asarray(curve_bins, dtype=bool)
    bad = use & ~np.isfinite(curve)
    rel = np.where(use, np.where(bad, np.inf, rel), np.nan)  # a NaN curve bin is an unbounded error
    if use.any():
        mx, rms = float(np.max(np.abs(rel[use]))), float(np.sqrt(np.mean(rel[use] ** 2)))
    else:
        mx = rms = float("nan")
    terr = None
    if total is not None:  # a face the tracer saw nothing leave through has no relative error: NaN
        ref_total = reference.result.total(order, side)[0]
        terr = float(total / ref_total - 1.0) if ref_total != 0.0 else float("nan")
    return Comparison(mx, rms, terr, int(use.sum()), tuple(x_range), rel, seconds,
                      tuple(float(v) for v in x[bad]), left_out, ranges)


def model_bin_averages(model, reference: Reference, order: str | None = None, rtol: float = RTOL,
                       se_frac: float = SE_FRAC, side: str = "reflect", x_range=None) -> BinAverages:
    """Bin averages of ``model``'s Rd over the reference's rectangles (x bin × strip), each to
    max(``rtol`` relative, ``se_frac`` of the reference's standard error of the bin), by
    :func:`profiles.bin_average.bin_averages`. ``order`` is the reference view whose standard
    errors set the tolerance (default :func:`reference_order` of the model, ``"all"`` for an
    object without ``orders``). On a slab reference the model's exitance on ``side`` of the
    scene's geometry (``Model.exitance``); on a sphere its exitance at the chart points (u, v),
    averaged per unit area of the sphere over the great-circle strip's bins
    (:func:`profiles.bin_average.sphere_strip_averages`, what the tracer's strip scores there).
    With ``x_range`` (mean free paths), only the bins :func:`compare` would compare within it are
    held to the tolerance; every other bin keeps the rule's first estimate (a value to draw, not
    to compare: near the entry point, which no comparison reads, the rule refines the longest)."""
    sc = reference.scene
    order = order or (reference_order(model) if hasattr(model, "orders") else "all")
    _, rd, err = reference.profile(order, side)
    if x_range is not None:
        held = np.isfinite(compare(rd, reference, x_range=x_range, order=order, side=side).rel_error)
        err = np.where(held, err, np.inf)
    if sc.geometry.kind == "halfspace":
        def f(x, y):
            return model.rd(sc.medium, x, y, sc.theta_i)
    else:
        def f(x, y):
            return model.exitance(sc.medium, x, y, sc.theta_i, sc.geometry, side)
    if sc.geometry.kind == "sphere":
        return sphere_strip_averages(f, sc.geometry, reference.x_edges, 0.5 * reference.strip_width, stderr=err,
                                     rtol=rtol, se_frac=se_frac)
    return bin_averages(f, reference.x_edges, 0.5 * reference.strip_width, stderr=err, rtol=rtol, se_frac=se_frac)


def model_curve(model, reference: Reference, order: str | None = None, rtol: float = RTOL,
                se_frac: float = SE_FRAC, side: str = "reflect", x_range=None) -> np.ndarray:
    """The values of :func:`model_bin_averages`: one converged bin average per reference bin (with
    ``x_range``, per compared bin of that range)."""
    return model_bin_averages(model, reference, order, rtol, se_frac, side, x_range).values


def has_scene_total(model, reference: Reference) -> bool:
    """True when :func:`model_total` gives the model's total on the reference's scene: always on a
    flat surface (closed form or plane integral), on a curved one only where the model has a closed
    form there (``Model.has_total_on``; a half-space model's total is not the sphere's)."""
    g = reference.scene.geometry
    return g.kind not in CURVED or model.has_total_on(g)


def model_total(model, reference: Reference, side: str = "reflect") -> float:
    """The model's total for the scene (on ``side`` of a slab): closed form where it has one, else
    the plane integral; on a sphere only a closed form (``ValueError`` for a model without one:
    :func:`has_scene_total`)."""
    from bssrdf_ref.integrate import plane_integral

    sc = reference.scene
    if not has_scene_total(model, reference):
        raise ValueError(f"model {model.name} has no total on a {sc.geometry.describe()} (no closed form there; its "
                         "half-space total is not the sphere's)")
    if sc.geometry.kind == "halfspace":
        return model.total(sc.medium, sc.theta_i) if model.has_total else plane_integral(model, sc.medium, sc.theta_i)
    if model.has_total_on(sc.geometry):
        return model.total_on(sc.medium, sc.theta_i, sc.geometry, side)
    return plane_integral(model, sc.medium, sc.theta_i, geometry=sc.geometry, side=side)


def reference_order(model) -> str:
    """The reference view a model is held against: single scattering against the tracer's
    order-1 tally; every other model against all orders (DESIGN §1: every curve is Rd; the
    diffusion models labelled "multiple" are compared on the whole Rd, as in the paper's figure)."""
    return "single" if model.orders == "single" else "all"


def compare_model(model, reference: Reference, with_total: bool = True, curve=None, side: str = "reflect",
                  **kwargs) -> Comparison:
    """:func:`compare` of a model's bin-averaged curve and total against the reference view of
    :func:`reference_order`, timing one point-wise profile on the bin centres (the cost a user
    pays for the curve). ``with_total=False`` skips the total where it needs a plane integral;
    ``curve`` is the model's :func:`model_curve` on this reference where the caller has it;
    ``side`` the face of a slab reference (a model without it is refused: ``Model.supports``). On a
    sphere the total is compared only where the model has one there (:func:`has_scene_total`; else
    ``total_rel_error`` is None)."""
    sc = reference.scene
    if not model.supports(sc.geometry, side):
        raise ValueError(f"model {model.name} has no {side} side on a {sc.geometry.describe()}")

    def profile():
        if sc.geometry.kind == "halfspace":
            return model.rd(sc.medium, reference.x, 0.0, sc.theta_i)
        return model.exitance(sc.medium, reference.x, 0.0, sc.theta_i, sc.geometry, side)

    profile()  # warm up (compilation, caches)
    t0 = time.perf_counter()
    profile()
    seconds = time.perf_counter() - t0
    kwargs.setdefault("order", reference_order(model))
    has_total = model.has_total if sc.geometry.kind == "halfspace" else model.has_total_on(sc.geometry)
    with_total = with_total and has_scene_total(model, reference)  # none on a sphere without a closed form
    total = model_total(model, reference, side) if (with_total or has_total) else None
    if curve is None:
        curve = model_curve(model, reference, order=kwargs["order"], side=side)
    return compare(curve, reference, total=total, seconds=seconds, side=side, **kwargs)
