"""Time to 1% in every bin: the paper's panels at θi = 45°, the mixture next-event tally against
the per-bin one (issue 3's ``--split``), both with lateral splitting, in one run.

    .venv/bin/python benchmarks/bench_time_to_accuracy.py [--limit-factor 2] [--sigma-a 0.01 0.1 1]

Scene: σs = 1, σa in {0.01, 0.1, 1}, g = 0, η = 1, θi = 45°, plane bins of 0.5 on [-16.25, 16.25],
strip 0.5. Target (issue 10, item 4): relative standard error <= 1% in every bin with
Rd >= 1e-8 and |x| >= 0.5, goals 30 s, 60 s and 120 s on 2 cores. Each estimator runs to that
target (``montecarlo.Target``) with a time limit of ``--limit-factor`` times the goal; the two
estimators alternate per panel. Printed: seconds, photons, whether the target was met, the worst
bin's error reached, and the time to the target extrapolated from the error reached
(t · (error / 0.01)², exact when met).
"""

from __future__ import annotations

import argparse
import os
import sys
import time
import warnings

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from bssrdf_ref import Medium  # noqa: E402
from montecarlo import PlaneNEE, TallySpec, Target, simulate  # noqa: E402
from montecarlo.estimators import choose  # noqa: E402

GOALS = {0.01: 30.0, 0.1: 60.0, 1.0: 120.0}
GRID = (-16.25, 16.25, 65)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--limit-factor", type=float, default=2.0)
    ap.add_argument("--sigma-a", type=float, nargs="+", default=list(GOALS))
    a = ap.parse_args(argv)
    warnings.simplefilter("ignore")
    print(f"{os.cpu_count()} cores; load average {os.getloadavg()[0]:.1f}")
    for sa in a.sigma_a:
        m = Medium(1.0, sa)
        goal = GOALS.get(sa, 120.0)
        rule = choose(m, 45.0, r_max=GRID[1])
        runs = {"per-bin NEE + splitting (issue 3's --split)": ("per-bin", True),
                "mixture NEE + splitting": ("mixture", True)}
        print(f"σa = {sa:g}: the default (montecarlo.estimators.choose) is {rule['nee_method']} NEE, variance "
              f"{rule['variance']}")
        for label, (method, split) in runs.items():
            spec = TallySpec(plane_nee=PlaneNEE(GRID, 0.5, method=method))
            t0 = time.perf_counter()
            r = simulate(m, 45.0, None, 11, tallies=spec, progress=False, variance="splitting" if split else None,
                         target=Target(0.01, r_min=0.5, time_limit=a.limit_factor * goal))
            t = time.perf_counter() - t0
            tg = r.stats["target"]
            err = tg["error_reached"]
            extra = "" if tg["met"] else (f", extrapolated {t * (err / 0.01) ** 2:.0f} s" if err else "")
            print(f"σa = {sa:g} (goal {goal:.0f} s)  {label:48s} {t:6.1f} s  {r.photons:>11,d} photons  "
                  f"{'met' if tg['met'] else 'not met'}: worst bin {err if err is None else f'{err:.2%}'}, "
                  f"{tg['bins_flagged']} flagged{extra}", flush=True)


if __name__ == "__main__":
    main()
