"""What ``advise`` on a slab rests on (issue 27): how near in τ a slab scene must be, and what each
model costs on a slab. Prints figures; run from the repository root:

    .venv/bin/python benchmarks/bench_slab_advice.py              # nearness in τ (about 10 min on 2 cores)
    .venv/bin/python benchmarks/bench_slab_advice.py --cost       # ms per 1001-point profile on a slab

Nearness: for α' in {0.5, 0.9, 0.99} at θi = 0, η = 1.3 and τ0 in {0.25, 0.5, 1, 2, 4, 8}, the
medium is traced in slabs of τ0 · 2^(k/4), k = -2..2 (``--photons`` each, the grid and target bins
of ``profiles.scene_for_medium``), and every model of ``reports.summary.SLAB_MODELS`` is held
against each run on each face (``reports.summary.slab_comparisons``). Printed: the relative change
of each (model, face) RMS error from k = 0 to |k| = 1 (a quarter octave in τ) and to |k| = 2 (half
an octave), median and 90th percentile, and how often the advice (the cheapest model within 5%,
10% and 20% on the top face, the bottom face and both) differs from the one at k = 0.

Measured on this 2-core machine (5e5 photons a run, 90 slabs, 285 (model, face) pairs with an
error at both thicknesses): a quarter octave moved the RMS errors by a median 15% of themselves
(90th percentile 29%), half an octave by 30% (59%); the advice differed from the one at k = 0 in 6
of 324 cases a quarter octave away and in 10 of 324 half an octave away. ``NEAR_SLAB["log_tau"] =
0.25`` takes the quarter octave: the catalogue's τ are an octave apart, so a τ halfway between two
of them (in log) is traced rather than answered from either.

Cost: best of 5 of a 1001-point profile on the top face of slabs τ 0.25, 2, 16 at α' 0.5 and 0.99
(η = 1.3), one thread, for every slab model (the order of ``SLAB_COST_ORDER``).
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

ALBEDOS = (0.5, 0.9, 0.99)
TAUS = (0.25, 0.5, 1.0, 2.0, 4.0, 8.0)
SIDES = ("reflect", "transmit")


def _pick(row: dict, order, sides, tol: float):
    for m in order:
        v = [row.get((m, s)) for s in sides]
        if all(x is not None and math.isfinite(x) for x in v) and max(v) <= tol:
            return m
    return None


def nearness(photons: int) -> None:
    import profiles
    from bssrdf_ref import Medium
    from bssrdf_ref.geometry import Slab
    from reports.summary import SLAB_COST_ORDER, SLAB_MODELS, cost_order, slab_comparisons

    order = cost_order(SLAB_MODELS, SLAB_COST_ORDER)
    change = {1: [], 2: []}
    flips = {1: [0, 0], 2: [0, 0]}
    for a in ALBEDOS:
        for tau0 in TAUS:
            rows = {}
            for k in (-2, -1, 0, 1, 2):
                sc = profiles.scene_for_medium(Medium(a, 1 - a, eta=1.3), 0.0, geometry=Slab(tau0 * 2 ** (k / 4)))
                ref = profiles.Reference(sc, profiles.trace_scene(sc, progress=False, photons=photons))
                cmp = slab_comparisons(ref, order, SIDES, timeout=60)
                rows[k] = {key: (math.nan if c is None else c.rms_rel_error) for key, (_, c) in cmp.items()}
            for k in (-2, -1, 1, 2):
                for key, v in rows[0].items():
                    w = rows[k][key]
                    if math.isfinite(v) and math.isfinite(w) and v > 0:
                        change[abs(k)].append(abs(w - v) / v)
                for sides in (("reflect",), ("transmit",), SIDES):
                    for tol in (0.05, 0.10, 0.20):
                        flips[abs(k)][1] += 1
                        flips[abs(k)][0] += _pick(rows[k], order, sides, tol) != _pick(rows[0], order, sides, tol)
            print(f"α' {a:g}, τ0 {tau0:g}: done", flush=True)
    for k, what in ((1, "a quarter octave"), (2, "half an octave")):
        c = np.array(change[k])
        print(f"{what}: RMS errors change by a median {np.median(c):.0%} of themselves (90th percentile "
              f"{np.quantile(c, 0.9):.0%}, {c.size} pairs); the advice differs in {flips[k][0]} of {flips[k][1]}")


def cost() -> None:
    import numba

    from bssrdf_ref import Medium
    from bssrdf_ref.geometry import Slab
    from bssrdf_ref.models import get_model
    from reports.summary import SLAB_COST_ORDER

    numba.set_num_threads(1)
    warnings.simplefilter("ignore")
    x = np.linspace(-8.25, 8.25, 1001)
    for tau in (0.25, 2.0, 16.0):
        for a in (0.5, 0.99):
            m, g = Medium(a, 1 - a, eta=1.3), Slab(tau)
            cells = []
            for name in SLAB_COST_ORDER:
                model = get_model(name)
                model.exitance(m, x, 0.0, 0.0, g, "reflect")
                best = math.inf
                for _ in range(5):
                    t0 = time.perf_counter()
                    model.exitance(m, x, 0.0, 0.0, g, "reflect")
                    best = min(best, time.perf_counter() - t0)
                cells.append(f"{name} {1e3 * best:.3g}")
            print(f"τ {tau:g}, α' {a:g}: " + ", ".join(cells) + " (ms)", flush=True)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--cost", action="store_true", help="the models' cost on a slab instead of nearness")
    p.add_argument("--photons", type=float, default=5e5, help="photons per traced slab (default 5e5)")
    args = p.parse_args()
    cost() if args.cost else nearness(int(args.photons))


if __name__ == "__main__":
    main()
