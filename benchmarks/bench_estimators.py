"""Which estimator each scene needs: the figure of merit of every estimator on catalogue scenes.

    .venv/bin/python benchmarks/bench_estimators.py [--pilot 8] [--scenes NAME ...] [--out FILE]

For each scene (by default a grid of catalogue scenes that spans its regimes: the paper's panels,
high and low albedo, oblique and grazing light, g = 0.9, η = 1.3 and 1.5), every estimator runs on
the scene's own bins for a pilot of ``--pilot`` seconds (a precision target that cannot be met,
with that time limit), alternating the estimators in one process. Per bin, the figure of merit is
FOM = 1 / (relative variance × seconds); the time a run needs to reach the scene's target is then

    t = 1 / (FOM_q · E²),

with FOM_q the FOM of the bin at the target's quantile (the worst bin for "every bin"; the bins
the target counts: Rd >= 1e-8 within its range) and E the target error. "far" is the median FOM of
the counted bins beyond half the counted range. Bins flagged heavy-tailed in the pilot are counted
and reported (a short pilot leaves bins of a few contributions per batch, whose batch sums are
skewed): the flag says the extrapolation of such a bin is rough, not that the estimator is wrong.

The estimators: the analog strip and next-event estimation (``PlaneNEE`` with the per-vertex
mixture or the per-bin method), each with and without lateral splitting (weight windows,
``montecarlo.variance.Splitting``). The rule that ``montecarlo.estimators`` applies is derived from
these numbers; the last run's table is kept in ``benchmarks/estimators.md``.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time
import warnings

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

import numpy as np  # noqa: E402

import profiles  # noqa: E402
from montecarlo import PlaneNEE, PlaneStrip, TallySpec, Target, simulate  # noqa: E402

#: a grid of catalogue scenes over the regimes
GRID = ["paper-sa0p01-t45-eta1", "paper-sa0p1-t45-eta1", "paper-sa1-t45-eta1", "paper-sa0p1-t0-eta1",
        "paper-sa0p1-t60-eta1p3", "jensen-skin1-r-t45", "jensen-marble-g-t0", "jensen-ketchup-g-t0",
        "narasimhan-espresso-r-t0", "narasimhan-whole-milk-r-t0", "stress-ap0p1-t80-eta1p5", "stress-ap0p5-t80-eta1",
        "map-ap0p3-t85-eta1p3", "map-ap0p99-t60-eta1"]

ESTIMATORS = {
    "strip": ("strip", None, False),
    "strip+split": ("strip", None, True),
    "nee-per-bin": ("nee", "per-bin", False),
    "nee-per-bin+split": ("nee", "per-bin", True),
    "nee-mixture": ("nee", "mixture", False),
    "nee-mixture+split": ("nee", "mixture", True),
}


def _spec(sc, kind, method) -> TallySpec:
    """The scene's plane bins (no radial tally: the plane bins are what the targets count)."""
    base = sc.tally_spec()
    plane = base.plane_nee if base.plane_nee is not None else base.plane_strip
    grid = (plane.x.start, plane.x.stop, plane.x.n)
    if kind == "strip":
        return TallySpec(plane_strip=PlaneStrip(grid, plane.width))
    return TallySpec(plane_nee=PlaneNEE(grid, plane.width, method=method))


def _scene_target(sc):
    t = sc.target()
    if t is not None:
        return t
    # scenes of a fixed budget: the catalogue's rule for non-paper scenes (5% in 95% of the bins to 8 mfp)
    ell = sc.length_scale
    return Target(0.05, fraction=0.95, r_max=8.25 * ell) if sc.units == "mfp" else Target(0.01, r_min=0.5)


def measure(sc, name, pilot: float, seed: int = 7) -> dict:
    kind, method, split = ESTIMATORS[name]
    spec = _spec(sc, kind, method)
    goal = _scene_target(sc)
    probe = Target(1e-6, floor=goal.floor, r_min=goal.r_min, r_max=goal.r_max, time_limit=pilot)
    res = simulate(sc.medium, sc.theta_i, None, seed, tallies=spec, progress=False, target=probe,
                   variance="splitting" if split else None, batches=sc.batches)
    t = res.stats["runtime_s"]
    tally = "plane_nee" if kind == "nee" else "plane_strip"
    x, v, e = res.plane_profile(tally=tally)
    flag = res.heavy_tail(tally)
    d = np.abs(x)
    use = (v >= goal.floor) & (d >= goal.r_min) & (d <= goal.r_max)
    with np.errstate(divide="ignore", invalid="ignore"):
        fom = np.where((v > 0) & (e > 0), 1.0 / ((e / v) ** 2 * t), 0.0)[use]
    if fom.size == 0:
        return {"fom_q": 0.0, "far": 0.0, "t_target": math.inf, "flagged": 0, "bins": 0, "events_per_s": 0.0}
    k = max(0, math.ceil(goal.fraction * fom.size - 1e-9) - 1)
    fom_q = float(np.sort(fom)[::-1][k])  # the bin at the target's quantile, from the best
    far_sel = d[use] >= goal.r_min + 0.5 * (min(goal.r_max, d[use].max()) - goal.r_min)
    return {"fom_q": fom_q, "far": float(np.median(fom[far_sel])) if far_sel.any() else 0.0,
            "t_target": 1.0 / (fom_q * goal.error ** 2) if fom_q > 0 else math.inf,
            "flagged": int(flag[use].sum()), "bins": int(use.sum()), "events_per_s": res.stats["events_per_s"],
            "tracks_per_photon": res.stats["tracks"] / res.photons}


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--pilot", type=float, default=8.0, help="seconds per estimator and scene (8)")
    ap.add_argument("--scenes", nargs="+", default=GRID, help="catalogue scenes (default: the grid)")
    ap.add_argument("--estimators", nargs="+", default=list(ESTIMATORS), choices=list(ESTIMATORS))
    ap.add_argument("--out", default=None, help="also write the table (markdown) to this file")
    a = ap.parse_args(argv)
    warnings.simplefilter("ignore")
    lines = [f"Pilot {a.pilot:g} s per estimator and scene, {os.cpu_count()} cores, load average "
             f"{os.getloadavg()[0]:.1f} at the start. t = predicted seconds to the scene's target "
             "(1 / (FOM_q E²)); far = median FOM of the far half of the counted bins; flagged = heavy-tailed "
             "bins among the counted ones.", "",
             "| scene | α' | g | η | θi | target | " + " | ".join(a.estimators) + " | best |",
             "|---" * (7 + len(a.estimators)) + "|"]
    simulate(profiles.scene(a.scenes[0]).medium, 0.0, 6400, 1, tallies=TallySpec(plane_nee=PlaneNEE((-2, 2, 4))),
             progress=False)  # compile once
    t0 = time.time()
    for name in a.scenes:
        sc = profiles.scene(name)
        goal = _scene_target(sc)
        cells, best = [], (math.inf, "none")
        for est in a.estimators:
            r = measure(sc, est, a.pilot)
            cells.append(f"t {r['t_target']:.3g} s, far {r['far']:.3g}, {r['flagged']}/{r['bins']} flagged, "
                         f"{r['events_per_s']:.2g} ev/s")
            best = min(best, (r["t_target"], est))
            print(f"{name:34s} {est:18s} {cells[-1]}", flush=True)
        m = sc.medium
        share = "all" if goal.fraction == 1 else f"{goal.fraction:.0%}"
        lines.append(f"| {name} | {m.albedo_reduced:.3f} | {m.g:g} | {m.eta:g} | {sc.theta_i:g} | "
                     f"{goal.error:.0%} in {share} | " + " | ".join(cells) + f" | **{best[1]}** |")
    lines.append("")
    lines.append(f"(wall time {time.time() - t0:.0f} s)")
    text = "\n".join(lines) + "\n"
    print(text)
    if a.out:
        with open(a.out, "w") as fh:
            fh.write(text)


if __name__ == "__main__":
    main()
