"""Throughput of the analytic models (issue: analytic models, "Benchmark").

For each registered model: evaluations per second on 10^6 surface points (one thread), and the
time of one 1001-point paper profile Rd(x), x in [-16, 16] (sigma_s = 1, sigma_a = 0.01, g = 0,
eta = 1, at normal incidence and at 45°), after compilation; on the half-space, where the multipole
is the standard dipole and is not timed twice. Then the models derived for a slab, on slabs of 2
and 8 mean free paths, reflectance and transmittance (the same points and profiles). Best of several repeats, since the
machines are shared and noisy: compare the ratios of one run.

    python benchmarks/bench_models.py [--points 1000000] [--repeats 5]
"""

from __future__ import annotations

import argparse
import os
import platform
import time

os.environ.setdefault("NUMBA_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from bssrdf_ref import Medium  # noqa: E402
from bssrdf_ref.geometry import Slab  # noqa: E402
from bssrdf_ref.models import all_models, same_on_halfspace  # noqa: E402

TARGETS = {  # evaluations/s on this 2-core machine (issue 2)
    "standard-dipole": 2e7, "better-dipole": 2e7, "burley": 2e7, "directional-dipole": 1e7,
    "photon-beam-diffusion": 1e6, "quantized-diffusion": 1e6,
}


def best_time(fn, repeats: int) -> float:
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--points", type=int, default=1_000_000)
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args()

    medium = Medium(sigma_s=1.0, sigma_a=0.01, g=0.0, eta=1.0)
    rng = np.random.default_rng(1)
    x = rng.uniform(-16, 16, args.points)
    y = rng.uniform(-16, 16, args.points)
    xp = np.linspace(-16, 16, 1001)
    print(f"machine: {platform.machine()} {platform.processor() or ''} cores={os.cpu_count()} "
          f"python={platform.python_version()} numpy={np.__version__}; one thread")
    print(f"{'model':24s} {'evals/s':>12s} {'target':>9s} {'profile 0deg':>13s} {'profile 45deg':>14s}")
    for model in [m for m in all_models() if same_on_halfspace(m.name) is None]:
        model.rd(medium, x[:1000], y[:1000], 45.0)  # compile / warm up
        t_pts = best_time(lambda: model.rd(medium, x, y, 45.0), args.repeats)
        t0 = best_time(lambda: model.rd(medium, xp, 0.0, 0.0), args.repeats * 4)
        t45 = best_time(lambda: model.rd(medium, xp, 0.0, 45.0), args.repeats * 4)
        rate = args.points / t_pts
        target = TARGETS.get(model.name)
        mark = "" if target is None else ("ok" if rate >= target else "BELOW")
        tgt = "-" if target is None else f"{target:.0e}"
        print(f"{model.name:24s} {rate:12.3e} {tgt:>9s} {t0 * 1e3:10.3f} ms {t45 * 1e3:11.3f} ms  {mark}")
    for model in [m for m in all_models() if m.derived_for(Slab(1.0))]:
        for thickness in (2.0, 8.0):
            for side in ("reflect", "transmit"):
                slab = Slab(thickness)

                def run(xx, yy, theta):
                    return model.exitance(medium, xx, yy, theta, slab, side)
                run(x[:1000], y[:1000], 45.0)
                t_pts = best_time(lambda: run(x, y, 45.0), args.repeats)
                t0 = best_time(lambda: run(xp, 0.0, 0.0), args.repeats * 4)
                t45 = best_time(lambda: run(xp, 0.0, 45.0), args.repeats * 4)
                label = f"{model.name} T={thickness:g} {side[0].upper()}"
                print(f"{label:24s} {args.points / t_pts:12.3e} {'-':>9s} {t0 * 1e3:10.3f} ms {t45 * 1e3:11.3f} ms")


if __name__ == "__main__":
    main()
