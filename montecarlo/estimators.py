"""The estimator a scene needs: the plane-of-incidence tally and the variance reduction, by rule.

:func:`choose` is what ``bssrdf-ref trace`` and the scene catalogue use when no estimator is
asked for. The rule comes from the figures of merit measured on a grid of catalogue scenes by
``benchmarks/bench_estimators.py`` (table and reading in ``benchmarks/estimators.md``).
"""

from __future__ import annotations

from bssrdf_ref.medium import Medium

__all__ = ["choose", "PER_BIN_BEYOND_MFP"]


#: beyond this many transport mean free paths of counted range, the per-bin next-event tally
#: reaches the far bins sooner than the mixture (measured: paper panel σa = σs = 1 at 45°, |x| to
#: 32 mfp: 1665 s against 14721 s to 1% extrapolated; the σa = 0.1 panel, 18 mfp: 86 s against 83 s)
PER_BIN_BEYOND_MFP = 24.0


def choose(medium: Medium, theta_i: float, r_max: float | None = None) -> dict:
    """``{"plane_estimator", "nee_method", "variance", "reason"}`` for a scene whose counted bins
    reach ``r_max`` (the medium's length unit; None: not known) from the entry point.

    Next-event estimation on the plane bins with lateral splitting (weight windows) for every
    scene: the far bins, where the targets bind, get tracks from the splitting and a score from
    every vertex near them. The per-vertex mixture (``PlaneNEE``'s default method) is measured
    on 14 catalogue scenes (benchmarks/estimators.md): the fastest to the scene's target in 8,
    within 2x of the fastest in 12, at most 4.6x slower, anisotropic, grazing and
    index-mismatched scenes included. Past :data:`PER_BIN_BEYOND_MFP` mean free paths the
    mixture's one point per vertex lands in the far bins too rarely, and the per-bin method,
    which evaluates every bin in reach, is ahead (benchmarks/bench_time_to_accuracy.py).
    ``variance`` is the name of the technique of :mod:`montecarlo.variance` (``simulate(...,
    variance=...)``).
    """
    far = r_max is not None and r_max / medium.mean_free_path > PER_BIN_BEYOND_MFP
    method = "per-bin" if far else "mixture"
    why = (f"per-bin next-event with lateral splitting: bins beyond {PER_BIN_BEYOND_MFP:g} mean free paths"
           if far else "next-event mixture with lateral splitting: fastest to the target in 8 of 14 measured "
                       "scenes, within 2x in 12 (benchmarks/estimators.md)")
    return {"plane_estimator": "nee", "nee_method": method, "variance": "splitting", "reason": why}
