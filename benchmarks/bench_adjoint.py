"""Figure of merit of the adjoint (FW-CADIS) windows against today's rule, alternating in one run (issue 15).

For each pilot scene of the catalogue, its estimator as the catalogue traces it (next-event
plane tally, ``montecarlo.estimators.choose``) runs with today's lateral splitting and with
``montecarlo.variance.AdjointWindows``, each for ``--seconds`` of tracing (a target that cannot
be met, with that time limit), alternated ``--repeat`` times. The figure of merit of the worst
counted bin (the scene's counted range and floor, flagged bins included) is
FOM = 1 / (max relative error² x seconds); the table prints both, their ratio, the FOM of the
total, and the tracks per photon.

    .venv/bin/python benchmarks/bench_adjoint.py                 # the pilot scenes, 20 s each
    .venv/bin/python benchmarks/bench_adjoint.py --seconds 60 --scenes paper-sa1-t45-eta1
"""

from __future__ import annotations

import argparse
import os
import sys
import time
import warnings
from dataclasses import replace

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

import numpy as np  # noqa: E402

import profiles  # noqa: E402
from montecarlo import Target  # noqa: E402
from montecarlo.variance import AdjointWindows, Splitting  # noqa: E402

PILOTS = ("paper-sa1-t45-eta1", "paper-sa0p1-t45-eta1", "paper-sa0p01-t45-eta1", "stress-ap0p3-t80-eta1",
          "map-ap0p3-t45-eta1", "jensen-marble-g-t0")


def _worst_fom(sc, res) -> tuple[float, float, float]:
    """(worst counted bin's relative error, its FOM, the total's FOM)."""
    goal = sc.target()
    x, v, e = res.plane_profile()
    d = np.abs(x)
    use = (v >= goal.floor) & (d >= goal.r_min) & (d <= goal.r_max)
    rel = np.where(v[use] > 0, e[use] / np.where(v[use] > 0, v[use], 1.0), np.inf)
    t = res.stats["runtime_s"]
    worst = float(rel.max()) if rel.size else float("inf")
    tot, tse = res.total()
    return worst, 1.0 / (worst ** 2 * t), 1.0 / ((tse / tot) ** 2 * t)


def run(sc, var, seconds: float, seed: int):
    goal = sc.target()
    probe = Target(1e-6, floor=goal.floor, r_min=goal.r_min, r_max=goal.r_max, time_limit=seconds)
    sc = replace(sc, variance=var, target_spec=(), time_limit=None)
    from montecarlo import simulate

    return simulate(sc.medium, sc.theta_i, None, seed, tallies=sc.tally_spec(), progress=False, target=probe,
                    batches=sc.batches, variance=var)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scenes", nargs="+", default=list(PILOTS))
    ap.add_argument("--seconds", type=float, default=20.0)
    ap.add_argument("--repeat", type=int, default=1)
    a = ap.parse_args(argv)
    warnings.simplefilter("ignore")
    techniques = {"splitting": Splitting(), "adjoint": AdjointWindows()}
    print(f"== worst counted bin FOM, adjoint windows vs lateral splitting, {a.seconds:g} s each, alternated; "
          f"load average {os.getloadavg()} ==")
    print(f"  {'scene':28s} {'technique':10s} {'photons':>10s} {'tracks/ph':>9s} {'worst err':>9s} "
          f"{'FOM worst':>10s} {'FOM total':>10s}")
    t0 = time.time()
    for var in techniques.values():  # compile or load the kernels before any clock starts
        from bssrdf_ref import Medium
        from montecarlo import PlaneNEE, TallySpec, simulate

        simulate(Medium(1.0, 0.1), 0.0, 640, 1, tallies=TallySpec(plane_nee=PlaneNEE((-2.25, 2.25, 9))),
                 progress=False, variance=var)
    for name in a.scenes:
        sc = profiles.scene(name)
        best = {}
        for rep in range(a.repeat):
            order = list(techniques.items()) if rep % 2 == 0 else list(techniques.items())[::-1]
            for label, var in order:
                res = run(sc, var, a.seconds, seed=100 + rep)
                worst, fom, fom_t = _worst_fom(sc, res)
                tracks = res.stats["tracks"] / res.photons
                print(f"  {name:28s} {label:10s} {res.photons:10,d} {tracks:9.2f} {worst:9.2%} {fom:10.3g} "
                      f"{fom_t:10.3g}", flush=True)
                best.setdefault(label, []).append((fom, fom_t))
        f = {k: np.median([v[0] for v in best[k]]) for k in best}
        ft = {k: np.median([v[1] for v in best[k]]) for k in best}
        print(f"  {name:28s} ratio adjoint/splitting: worst bin {f['adjoint'] / f['splitting']:.2f}x, "
              f"total {ft['adjoint'] / ft['splitting']:.2f}x", flush=True)
    print(f"(benchmark wall time {time.time() - t0:.0f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
