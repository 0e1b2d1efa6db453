"""The tracer in a slab against the half-space (issue 27). Prints figures; run from the repository root:

    .venv/bin/python benchmarks/bench_slab.py             # events/s, slab against half-space, kernel alone
    .venv/bin/python benchmarks/bench_slab.py --fom       # the bottom face's bins: next-event against the strip

Speed: the kernel alone (``trace_batches``, 64 batches in one parallel call) on the same medium in
the half-space and in slabs of 1, 4 and 16 transport mean free paths, with only the totals
tallied (pure transport) and with the next-event plane bins (on both faces of the slab: a second
estimate per vertex, and one per reflection image), alternated, best of ``--repeat``, process CPU
seconds. A slab loses photons through its bottom face, so a thin slab's photon scatters a few
times only: each call gets the photons that make the half-space call's scattering events, and
the figures are scattering events per CPU second (per-photon work, the launch and the exit,
weighs more where a photon scatters less) and steps per CPU second (flights ending in a
scattering event or on a face: in a thin slab at η = 1.3 a photon reflects between the faces
many times per scattering event).

FOM: the transmittance bins (|x| <= 8 mean free paths) of the next-event tally and of the analog
strip, 1 / (CPU seconds x relative variance) per bin, in separate runs of the same photons; the
median over the bins both resolve, and over the far bins (|x| >= 4).
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time
import warnings

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

import numba  # noqa: E402
import numpy as np  # noqa: E402

from bssrdf_ref import Medium  # noqa: E402
from bssrdf_ref.geometry import Slab, as_geometry  # noqa: E402
from montecarlo import PlaneNEE, PlaneStrip, TallySpec, simulate  # noqa: E402
from montecarlo.batches import trace_batches  # noqa: E402
from montecarlo.geometry import geometry_vector  # noqa: E402
from montecarlo.kernel import D_BOUNDARY, D_SCATTERINGS, launch_parameters  # noqa: E402
from montecarlo.rng import batch_states  # noqa: E402
from montecarlo.simulate import DEFAULTS  # noqa: E402
from montecarlo.variance import off_vector  # noqa: E402

MEDIA = [("alpha' 0.99, eta 1.3", Medium(0.99, 0.01, eta=1.3), 0.0), ("alpha' 0.9, eta 1", Medium(0.9, 0.1), 45.0),
         ("alpha' 0.5, eta 1.3", Medium(0.5, 0.5, eta=1.3), 0.0)]
GRID = (-8.25, 8.25, 33)


def _kernel(medium, theta, geometry, spec, photons):
    """(CPU seconds, scattering events, steps) of one kernel-alone call; the steps are the flights
    that end in a scattering event or on a face (scatterings + boundary hits)."""
    g = as_geometry(geometry)
    p = launch_parameters(medium, theta, absorption=DEFAULTS["absorption"], boundary=DEFAULTS["boundary"],
                          w_min=DEFAULTS["w_min"], roulette_survival=DEFAULTS["roulette_survival"],
                          max_events=DEFAULTS["max_events"])
    layout = spec.layout(g.sides)
    c0 = time.process_time()
    diag, _ = trace_batches(p, geometry_vector(g, medium.eta, spec.nee_lateral()), layout.vector, off_vector(), batch_states(2, 64),
                            np.full(64, photons // 64, dtype=np.int64), layout.shapes)
    events = float(diag[:, D_SCATTERINGS].sum())
    return time.process_time() - c0, events, events + float(diag[:, D_BOUNDARY].sum())


def speed(repeat: int, photons: int) -> None:
    specs = [("totals only", TallySpec()), ("next-event bins", TallySpec(plane_nee=PlaneNEE(GRID, 0.5)))]
    thicknesses = (1.0, 4.0, 16.0)
    print(f"== events per CPU second, kernel alone, the events of {photons} half-space photons in every call, "
          f"{numba.get_num_threads()} threads, best of {repeat}, alternated ==")
    for label, m, theta in MEDIA:
        for tlabel, spec in specs:
            geos = [None] + [Slab(t * m.mean_free_path) for t in thicknesses]
            # the same scattering events in every call: a thin slab's photons leave after a few
            # events, so it gets more photons (the first pass loads the kernels and counts)
            per_photon = [_kernel(m, theta, g, spec, photons)[1] / photons for g in geos]
            n = [max(64, int(round(photons * per_photon[0] / e / 64)) * 64) for e in per_photon]
            best, best_step = [math.inf] * len(geos), [math.inf] * len(geos)
            for rep in range(repeat):
                order = range(len(geos)) if rep % 2 else reversed(range(len(geos)))
                for i in order:
                    cpu, ev, steps = _kernel(m, theta, geos[i], spec, n[i])
                    best[i], best_step[i] = min(best[i], cpu / ev), min(best_step[i], cpu / steps)
            cells = "  ".join(f"T={t:g}: {best[0] / best[i + 1]:.3f}x ({per_photon[i + 1]:.3g} ev/photon)"
                              for i, t in enumerate(thicknesses))
            steps = "  ".join(f"T={t:g}: {best_step[0] / best_step[i + 1]:.3f}x" for i, t in enumerate(thicknesses))
            print(f"  {label:22s} {tlabel:16s} half-space {1 / best[0]:9.3g} ev/s ({per_photon[0]:.3g} ev/photon)   "
                  f"slab/half-space  {cells}\n  {'':22s} {'':16s} per step (scatterings + boundary hits): "
                  f"{steps}", flush=True)


def fom(photons: int) -> None:
    print(f"== transmittance bins: next-event against the analog strip, {photons} photons, 1 thread ==")
    for label, m, theta in MEDIA:
        for tau in (0.5, 2.0, 8.0):
            out = {}
            for name, spec in (("plane_nee", TallySpec(plane_nee=PlaneNEE(GRID, 0.5))),
                               ("plane_strip", TallySpec(plane_strip=PlaneStrip(GRID, 0.5)))):
                c0 = time.process_time()
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    r = simulate(m, theta, photons, 3, tallies=spec, threads=1, geometry=Slab(tau * m.mean_free_path),
                                 progress=False)
                out[name] = (r.value(name, side="transmit"), time.process_time() - c0)
            (vn, en), tn = out["plane_nee"]
            (vs, es), ts = out["plane_strip"]
            x = np.abs(PlaneNEE(GRID).centres)
            use = (vn > 0) & (vs > 0) & (es < 0.5 * vs)
            ratio = (es[use] / vs[use]) ** 2 * ts / ((en[use] / vn[use]) ** 2 * tn)
            far = use & (x >= 4.0)
            far_ratio = (es[far] / vs[far]) ** 2 * ts / ((en[far] / vn[far]) ** 2 * tn)
            print(f"  {label:22s} tau {tau:4g}: FOM next-event / strip, median over {use.sum():2d} bins "
                  f"{np.median(ratio) if use.any() else math.nan:7.2f}x, far bins (|x| >= 4, {far.sum()}) "
                  f"{np.median(far_ratio) if far.any() else math.nan:7.2f}x  (CPU s {tn:.1f} / {ts:.1f})", flush=True)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--photons", type=int, default=64_000)
    ap.add_argument("--fom", action="store_true", help="the bottom face's estimators' figures of merit")
    a = ap.parse_args(argv)
    if a.fom:
        fom(a.photons * 10)
    else:
        speed(a.repeat, a.photons)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
