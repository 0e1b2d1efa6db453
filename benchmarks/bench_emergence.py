"""Throughput of the exact single-scattering exitance by direction and position
(bssrdf_ref.models.single_scattering_angles) on a tally-sized grid, and of the diffuse-shape
distances (bssrdf_ref.emergence).

The grid: 33 plane-of-incidence bins of 0.5 x 0.5 over x in [-8.25, 8.25] (or 33 annuli of
0.25 over r in [0, 8.25] at normal incidence), 10 μo bins, 12 φo bins; σs = 1, σa = 0.01,
g = 0.8, θi in {0, 45, 80} degrees, η in {1, 1.3}. Printed: seconds per grid, bin values
per second (33 x 10 x 12 = 3960 per grid), and the same grid with the quadrature doubled (the
refinement the tests use). For scale, the exitance bin averages of the same 33 position bins
by profiles.bin_average (Rd only, rtol 1e-6). Then the L1 distances with a 400-draw bootstrap.
One numba thread, best of ``--repeats``, after compilation.

    python benchmarks/bench_emergence.py [--repeats 2]
"""

from __future__ import annotations

import argparse
import os
import platform
import time
import warnings

os.environ.setdefault("NUMBA_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from bssrdf_ref import Medium  # noqa: E402
from bssrdf_ref.emergence import bin_distances, diffuse_beyond, l1_to_diffuse  # noqa: E402
from bssrdf_ref.models.single_scattering import MODEL  # noqa: E402
from bssrdf_ref.models.single_scattering_angles import PlaneBins, RadialBins, single_scattering_angles  # noqa: E402


def best_time(fn, repeats: int):
    best, out = float("inf"), None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeats", type=int, default=2)
    args = ap.parse_args()
    from profiles.bin_average import bin_averages

    mu = np.linspace(0.0, 1.0, 11)
    ph = np.linspace(-np.pi, np.pi, 13)
    plane = PlaneBins(np.linspace(-8.25, 8.25, 34), 0.5)
    radial = RadialBins(np.linspace(0.0, 8.25, 34))
    n_values = 33 * 10 * 12
    single_scattering_angles(Medium(sigma_s=1.0, sigma_a=0.01), 45.0, PlaneBins([0.0, 0.5], 0.5), mu, ph)
    print(f"machine: {platform.machine()} {platform.processor() or ''} cores={os.cpu_count()} "
          f"python={platform.python_version()} numpy={np.__version__}; one thread")
    print(f"{'scene':28s} {'s/grid':>8s} {'values/s':>10s} {'s doubled':>10s} {'Rd bin avg s':>13s}")
    for g in (0.8,):
        for eta in (1.0, 1.3):
            m = Medium(sigma_s=1.0, sigma_a=0.01, g=g, eta=eta)
            for theta, bins in ((0.0, radial), (0.0, plane), (45.0, plane), (80.0, plane)):
                t, v = best_time(lambda: single_scattering_angles(m, theta, bins, mu, ph), args.repeats)
                t2, _ = best_time(lambda: single_scattering_angles(m, theta, bins, mu, ph, area_panels=32,
                                                                   depth_order=32), 1)
                if isinstance(bins, PlaneBins):
                    with warnings.catch_warnings():
                        warnings.simplefilter("ignore")
                        tb, _ = best_time(lambda: bin_averages(lambda x, y: MODEL.rd(m, x, y, theta), bins.x_edges,
                                                               0.25, rtol=1e-6, se_frac=0.0), 1)
                    tbs = f"{tb:13.2f}"
                else:
                    tbs = f"{'-':>13s}"
                kind = "annuli" if isinstance(bins, RadialBins) else "plane"
                name = f"g={g:g} eta={eta:g} {theta:2.0f}deg {kind}"
                print(f"{name:28s} {t:8.2f} {n_values / t:10.0f} {t2:10.2f} {tbs}")
    m = Medium(sigma_s=1.0, sigma_a=0.01, g=0.8, eta=1.3)
    v = single_scattering_angles(m, 45.0, plane, mu, ph)
    t, r = best_time(lambda: l1_to_diffuse(v, 0.01 * v, mu, ph, 1.3, n_boot=400), args.repeats)
    tb, _ = best_time(lambda: diffuse_beyond(bin_distances(plane), r), args.repeats)
    print(f"L1 distances, 33 bins, 400 bootstrap draws: {t * 1e3:.1f} ms; diffuse beyond: {tb * 1e3:.1f} ms")


if __name__ == "__main__":
    main()
