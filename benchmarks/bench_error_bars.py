"""Are the error bars of every offered variance technique honest on hard scenes? (issue 30)

Each technique of ``montecarlo.variance`` that ``trace --variance`` offers (splitting, adjoint,
pilot, dwivedi) traces each of :data:`SCENES` with the scene's tallies, batches and target, a fixed
seed and a photon cap, and is held against an independent estimate of the same bins
(:mod:`profiles.error_bars`): the stored reference where another technique made it, else (the
store's own technique) a run of the Dwivedi walk, same scene and cap, another seed. Printed per technique and
scene: chi²/dof with its band at the stated false-failure rate, dof, the worst z, the signs of the
bins with |z| > 2.5 (+ high, - low) and how many of those the run's heavy-tail flag caught.

    python benchmarks/bench_error_bars.py [--seeds 101 102] [--photons 2000000] [--save DIR]

The scenes (profiles.error_bars.HARD_SCENES): the σa = 1 paper panels at 45° and 60° (α' = 0.5,
where the finding of issue 30 was made), two grazing stress scenes (80°, g = 0.9; α' = 0.3 at
η = 1.5 and α' = 0.5 at η = 1) and two low-albedo map scenes at θi >= 75° (α' = 0.1 at 85°,
α' = 0.3 at 75°).

Measured (2-vCPU guest under a load of 3-4 from other jobs, 2e6 photons a run, seeds 101 and 102,
48 runs, 11 min): every cell inside its band. chi²/dof pooled over the six scenes: splitting 1.10,
adjoint 1.08, Dwivedi 1.11, pilot (against the Dwivedi walk) 1.01; all 1,230 compared z: mean
+0.09, sd 1.03, 1.7% beyond |z| = 2.5. Seconds a run: 5-46 (splitting on the stress scenes the
slowest). Before splitting's flight checkpoints on plane faces (montecarlo/variance/splitting.py)
it scored 15.8 and 5.6 at 45° and 1.8 and 3.2 at 60° on the σa = 1 panels, every worst bin low
(benchmarks/heavy_tail.md, "Bins that read low").
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import numpy as np  # noqa: E402

import profiles  # noqa: E402
from profiles.error_bars import (HARD_SCENES, WORST_Z, held_against, independent_estimate, offered,  # noqa: E402
                                 trace_for_check)

#: photon cap of each run (the scene's target stops it sooner where it is met): ~10 s a run here
PHOTONS = 2_000_000
#: two-sided false-failure rate of one (technique, scene) cell's band
ALPHA = 4e-4


def spread(name: str, technique: str, seeds: list[int], photons: int) -> None:
    """Per counted bin over independent runs of one technique: the mean of the runs against the
    store (bias), the runs' spread against their mean reported standard error (honesty: 1 when
    the error bars are right), the skewness of the runs' values, the share of runs reading below
    the store, and how often the heavy-tail flag was up."""
    from scipy import stats

    sc, ref = profiles.scene(name), profiles.load(name)
    runs = [trace_for_check(sc, technique, s, photons) for s in seeds]
    tally = ref.plane_tally
    b, eb = ref.result.value(tally)
    v = np.array([r.value(tally)[0] for r in runs])
    e = np.array([r.value(tally)[1] for r in runs])
    f = np.array([r.heavy_tail(tally) for r in runs])
    t = sc.target()
    x = ref.x
    use = (b >= t.floor) & (np.abs(x) >= t.r_min) & (np.abs(x) <= t.r_max)
    print(f"# {technique} on {name}: {len(runs)} runs of {photons:,d} photons (seeds {seeds[0]}..{seeds[-1]})")
    print(f"{'x':>5s} {'mean/store':>10s} {'z(mean)':>7s} {'sd/se':>6s} {'skew':>6s} {'low':>5s} {'flagged':>7s}")
    for i in np.flatnonzero(use):
        m, sd, se = v[:, i].mean(), v[:, i].std(ddof=1), np.sqrt(np.mean(e[:, i] ** 2))
        zm = (m - b[i]) / np.hypot(sd / np.sqrt(len(runs)), eb[i])
        print(f"{x[i]:5.1f} {m / b[i]:10.4f} {zm:+7.2f} {sd / se:6.2f} {stats.skew(v[:, i]):+6.2f} "
              f"{np.mean(v[:, i] < b[i]):5.2f} {f[:, i].mean():7.2f}")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, nargs="+", default=[101])
    ap.add_argument("--photons", type=int, default=PHOTONS, help="photon cap of each run")
    ap.add_argument("--time", type=float, default=120.0, help="time limit of each run, s (a safety: it makes a run "
                    "depend on the machine)")
    ap.add_argument("--scenes", nargs="+", default=list(HARD_SCENES))
    ap.add_argument("--techniques", nargs="+", default=offered())
    ap.add_argument("--save", default=None, help="directory for the runs (npz + json) and a rows.json")
    ap.add_argument("--spread", type=int, default=0, metavar="N",
                    help="instead of the table: N runs (seeds from the first --seeds) of the first --techniques on "
                         "the first --scenes, their spread and skewness per bin (spread())")
    args = ap.parse_args(argv)
    if args.spread:
        seeds = list(range(args.seeds[0], args.seeds[0] + args.spread))
        spread(args.scenes[0], args.techniques[0], seeds, args.photons)
        return 0
    print(f"# {os.cpu_count()} CPUs, load {os.getloadavg()[0]:.1f}; cap {args.photons:,d} photons a run "
          f"(time limit {args.time:g} s); seeds {args.seeds}; band at a two-sided false-failure rate {ALPHA:g} "
          "per cell")
    print(f"{'technique':10s} {'scene':24s} {'seed':>4s} {'vs':6s} {'chi2/dof':>8s} {'band':>13s} {'dof':>3s} "
          f"{'worst z':>7s} {'photons':>9s} {'stop':>4s} {'s':>4s}  worst bins (x z flagged)")
    rows, cache = [], {}
    for name in args.scenes:
        sc, ref = profiles.scene(name), profiles.load(name)
        for tech in args.techniques:
            for seed in args.seeds:
                t0 = time.perf_counter()
                run = trace_for_check(sc, tech, seed, args.photons, args.time)
                key = (name, seed) if ref.result.options["variance"]["method"] == tech else name
                if key not in cache:
                    cache[key] = independent_estimate(sc, ref.result, tech, seed + 1000, args.photons)
                other, vs = cache[key]
                c = held_against(sc, run, other)
                lo, hi = c.band(ALPHA)
                bad = c.worst(WORST_Z)
                worst = " ".join(f"{c.x[i]:+.1f}:{c.z[i]:+.1f}{'F' if c.flagged[i] else ''}" for i in bad[:6])
                mark = "" if lo <= c.per_dof <= hi else " OUT"
                print(f"{tech:10s} {name:24s} {seed:4d} {vs:6s} {c.per_dof:8.2f} [{lo:4.2f}, {hi:5.2f}] {c.dof:3d} "
                      f"{c.worst_z:+7.2f} {run.photons:9.3g} {run.stats['target']['stopped_by'][:4]:>4s} "
                      f"{time.perf_counter() - t0:4.0f}  {worst}{mark}",
                      flush=True)
                rows.append({"technique": tech, "scene": name, "seed": seed, "vs": vs, "chi2": c.chi2, "dof": c.dof,
                             "band": [lo, hi], "weights": c.weights.tolist(), "x": c.x.tolist(), "z": c.z.tolist(),
                             "flagged": c.flagged.tolist(), "photons": run.photons,
                             "stopped_by": run.stats["target"]["stopped_by"]})
                if args.save:
                    run.save(Path(args.save) / f"{tech}-{name}-{seed}.npz")
    worst = [(r["z"][i], r["flagged"][i]) for r in rows for i in range(r["dof"]) if abs(r["z"][i]) > WORST_Z]
    caught = sum(f for _, f in worst)
    low = sum(z < 0 for z, _ in worst)
    print(f"# bins with |z| > {WORST_Z}: {len(worst)} over {len(rows)} runs ({low} low), {caught} flagged heavy-tailed")
    if args.save:
        (Path(args.save) / "rows.json").write_text(json.dumps(rows, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
