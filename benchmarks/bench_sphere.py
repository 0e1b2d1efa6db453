"""The tracer in a sphere against the half-space (issue 28). Prints figures; run from the repository root:

    .venv/bin/python benchmarks/bench_sphere.py

The kernel alone (``trace_batches``, 64 batches in one parallel call) on the same medium in the
half-space and in spheres of radius 1, 4, 16 and 64 transport mean free paths, with only the totals
tallied (pure transport) and with the great-circle strip (analog, bins of 0.5 out to 8 mfp or the
antipode), alternated, best of ``--repeat``, process CPU seconds. A small sphere loses its photons
sooner, so each call gets the photons that make the half-space call's scattering events
(:func:`bench_slab._kernel`); the figures are scattering events per CPU second and steps (flights
that end in a scattering event or on the surface) per CPU second, sphere / half-space.
"""

from __future__ import annotations

import argparse
import math
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

import numba  # noqa: E402

from bench_slab import MEDIA, _kernel  # noqa: E402
from bssrdf_ref.geometry import Sphere  # noqa: E402
from montecarlo import PlaneStrip, TallySpec  # noqa: E402

RADII = (1.0, 4.0, 16.0, 64.0)


def _strip(reach: float) -> TallySpec:
    k = int((min(8.25, reach) - 0.25) // 0.5)
    return TallySpec(plane_strip=PlaneStrip((-0.25 - 0.5 * k, 0.25 + 0.5 * k, 2 * k + 1), 0.5))


def speed(repeat: int, photons: int) -> None:
    print(f"== events per CPU second, kernel alone, the events of {photons} half-space photons in every call, "
          f"{numba.get_num_threads()} threads, best of {repeat}, alternated ==")
    for label, m, theta in MEDIA:
        for tlabel in ("totals only", "great-circle strip"):
            geos = [None] + [Sphere(r * m.mean_free_path) for r in RADII]
            specs = [TallySpec() if tlabel == "totals only" else _strip(math.inf if g is None else g.arc_max)
                     for g in geos]
            per_photon = [_kernel(m, theta, g, s, photons)[1] / photons for g, s in zip(geos, specs)]
            n = [max(64, int(round(photons * per_photon[0] / e / 64)) * 64) for e in per_photon]
            best, best_step = [math.inf] * len(geos), [math.inf] * len(geos)
            for rep in range(repeat):
                order = range(len(geos)) if rep % 2 else reversed(range(len(geos)))
                for i in order:
                    cpu, ev, steps = _kernel(m, theta, geos[i], specs[i], n[i])
                    best[i], best_step[i] = min(best[i], cpu / ev), min(best_step[i], cpu / steps)
            cells = "  ".join(f"R={r:g}: {best[0] / best[i + 1]:.3f}x ({per_photon[i + 1]:.3g} ev/photon)"
                              for i, r in enumerate(RADII))
            steps = "  ".join(f"R={r:g}: {best_step[0] / best_step[i + 1]:.3f}x" for i, r in enumerate(RADII))
            print(f"  {label:22s} {tlabel:18s} half-space {1 / best[0]:9.3g} ev/s ({per_photon[0]:.3g} ev/photon)   "
                  f"sphere/half-space  {cells}\n  {'':22s} {'':18s} per step (scatterings + boundary hits): "
                  f"{steps}", flush=True)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--photons", type=int, default=64_000)
    a = ap.parse_args(argv)
    speed(a.repeat, a.photons)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
