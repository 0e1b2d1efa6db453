"""montecarlo: the numba photon tracer that makes the suite's ground truth (DESIGN §1-3).

A pencil beam at θi enters a homogeneous half-space (z < 0) of a :class:`bssrdf_ref.Medium`;
the tracer returns Rd(x, y) and its profiles, each value with a batch-means standard error, in
DESIGN §1 units (exitance per unit area per unit incident power, specular excluded).

Read in order: :mod:`~montecarlo.rng` (streams), :mod:`~montecarlo.phase` (the HG phase function),
:mod:`~montecarlo.kernel` (launch, hop, drop, spin, roulette), :mod:`~montecarlo.tallies` (what is
scored and how), :mod:`~montecarlo.variance` (splitting, weight windows), :mod:`~montecarlo.simulate`
(batches, threads, reduction), :mod:`~montecarlo.result` (values, storage), :mod:`~montecarlo.cli`.

Examples
--------
>>> from bssrdf_ref import Medium
>>> from montecarlo import simulate, TallySpec, PlaneStrip
>>> res = simulate(Medium(1.0, 0.5), 0.0, 3200, seed=7, progress=False,
...                tallies=TallySpec(plane_strip=PlaneStrip((-4, 4, 16), width=0.5)))
>>> x, rd, err = res.plane_profile()
>>> len(x), bool((rd >= 0).all())
(16, True)
"""

from bssrdf_ref.lazy import lazy_exports

#: each public name and the submodule it lives in; imported on first use (PEP 562), so that
#: ``import montecarlo.cli`` or ``montecarlo.result`` does not load numba, the kernels or scipy
_HOMES = {
    "Target": "precision", "Result": "result", "ExitAngles": "result",
    "DEFAULTS": "simulate", "CutoffWarning": "simulate", "TargetNotMet": "simulate", "simulate": "simulate",
    "Splitting": "variance", "AdjointWindows": "variance", "PilotWindows": "variance", "StoredWindows": "variance",
    **{n: "tallies" for n in ("DirectionHist", "DirectionByPosition", "Map2D", "PlaneNEE", "PlaneSector",
                              "PlaneStrip", "Radial", "TallySpec", "UniformGrid")},
}

__all__ = ["simulate", "Target", "Result", "TallySpec", "Map2D", "Radial", "PlaneStrip", "PlaneSector", "PlaneNEE",
           "DirectionHist", "DirectionByPosition", "ExitAngles", "UniformGrid", "Splitting", "AdjointWindows",
           "PilotWindows", "StoredWindows",
           "CutoffWarning", "TargetNotMet", "DEFAULTS"]


lazy_exports(__name__, _HOMES)
