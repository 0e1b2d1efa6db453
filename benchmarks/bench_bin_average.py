"""Cost of the converged bin average (profiles.bin_average, issue 18) against the fixed 8 x 4
Gauss-Legendre rule it replaced, per built-in model over the stored catalogue.

For each model: seconds over every in-domain stored scene (best of ``--repeats``), model
evaluations per scene, and the ratio of the adaptive rule's time to the fixed rule's, measured in
one run; plus the worst |z| of single scattering against the single-order references of the
scenes at θi >= 80° under each rule (the accuracy the cost buys).

    python benchmarks/bench_bin_average.py [--repeats 3]
"""

from __future__ import annotations

import argparse
import os
import platform
import warnings

os.environ.setdefault("NUMBA_NUM_THREADS", "1")

import numpy as np  # noqa: E402

import profiles  # noqa: E402
from bssrdf_ref.models import DomainWarning, all_models, same_on_halfspace  # noqa: E402
from bench_models import best_time as best  # noqa: E402  (benchmarks/ is the script's folder)
from profiles.tolerances import in_domain  # noqa: E402


def fixed_rule(model, ref, nx: int = 8, ny: int = 4) -> np.ndarray:
    """The former ``profiles.model_curve``: nx x ny Gauss-Legendre nodes per bin."""
    sc, e = ref.scene, ref.x_edges
    tx, wx = np.polynomial.legendre.leggauss(nx)
    ty, wy = np.polynomial.legendre.leggauss(ny)
    xs = e[:-1, None] + 0.5 * (e[1:] - e[:-1])[:, None] * (tx + 1.0)
    ys = 0.5 * ref.strip_width * ty
    vals = model.rd(sc.medium, xs[:, :, None], ys[None, None, :], sc.theta_i)
    return np.einsum("bij,i,j->b", vals, wx, wy) / 4.0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args(argv)
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} CPUs, python "
          f"{platform.python_version()}, numpy {np.__version__}")
    refs = [profiles.load(n) for n in profiles.stored()]
    warnings.simplefilter("ignore", DomainWarning)
    print(f"{'model':24s} {'scenes':>6s} {'fixed s':>8s} {'adaptive s':>10s} {'ratio':>6s} {'evals/scene':>11s} "
          f"{'evals/s':>9s}")
    for m in [m for m in all_models() if same_on_halfspace(m.name) is None]:  # the half-space's own
        mine = [r for r in refs if in_domain(m, r.scene)]
        for r in mine[:2]:
            profiles.model_curve(m, r)  # compile, warm caches
        t_fixed = best(lambda: [fixed_rule(m, r) for r in mine], args.repeats)
        evals = []
        t_adapt = best(lambda: evals.append(sum(profiles.model_bin_averages(m, r).evaluations for r in mine)),
                       args.repeats)
        per = evals[-1] / len(mine)
        print(f"{m.name:24s} {len(mine):6d} {t_fixed:8.3f} {t_adapt:10.3f} {t_adapt / t_fixed:6.2f} {per:11.0f} "
              f"{evals[-1] / t_adapt:9.3g}")
    ss = next(m for m in all_models() if m.name == "single-scattering")
    worst = {"fixed 8x4": 0.0, "adaptive": 0.0}
    for r in refs:
        if r.scene.theta_i < 80:
            continue
        _, rd, se = r.profile("single")
        for label, curve in (("fixed 8x4", fixed_rule(ss, r)), ("adaptive", profiles.model_curve(ss, r))):
            use = np.isfinite(profiles.compare(curve, r, order="single").rel_error)
            worst[label] = max(worst[label], float(np.max(np.abs((curve[use] - rd[use]) / se[use]))))
    print("single scattering at theta_i >= 80 deg, worst |z| against the single-order reference: "
          + ", ".join(f"{k} {v:.1f}" for k, v in worst.items()))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
