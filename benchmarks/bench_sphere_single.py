"""Exact single scattering in a sphere: bin averages of a 65-bin great-circle strip per second
(bssrdf_ref.models.single_scattering_sphere). Run from the repository root:

    .venv/bin/python benchmarks/bench_sphere_single.py

The strip u in [-16.25, 16.25] (bins of 0.5, |v| < 0.25, mean free paths), cut at the antipode
(u = ±πR) for small spheres; σs = 0.9, σa = 0.1, g = 0.5, η = 1.3, θi = 45°; the default
tolerances (k = 0 to RTOL per bin, the k >= 1 part on the fixed rule). One thread, best of 3,
after a warm-up call that compiles the kernels.
"""

from __future__ import annotations

import math
import os
import platform
import time

import numpy as np

from bssrdf_ref import Medium
from bssrdf_ref.geometry import Sphere
from bssrdf_ref.models import single_scattering_sphere as sss


def main():
    m = Medium(sigma_s=0.9, sigma_a=0.1, g=0.5, eta=1.3)
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores")
    for radius in (1.0, 4.0, 16.0, 64.0):
        edges = np.linspace(-16.25, 16.25, 66)
        edges = edges[np.abs(edges) <= math.pi * radius] if math.pi * radius < 16.25 else edges
        sss.sphere_strip_averages(m, Sphere(radius), edges[:3], 0.5, 45.0)
        best = math.inf
        for _ in range(3):
            t0 = time.perf_counter()
            sss.sphere_strip_averages(m, Sphere(radius), edges, 0.5, 45.0)
            best = min(best, time.perf_counter() - t0)
        print(f"R = {radius:5g} mfp: {edges.size - 1:3d} bins in {best:6.2f} s, {1.0 / best:7.3f} strips/s, "
              f"{(edges.size - 1) / best:7.1f} bins/s")


if __name__ == "__main__":
    main()
