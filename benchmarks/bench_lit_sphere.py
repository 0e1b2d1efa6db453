"""The lit sphere (issue 28, deliverable 6): model evaluations per second of the quadrature and of
the slides' estimator, with and without rejection control, and the estimator's figure of merit.
Prints figures; run from the repository root:

    .venv/bin/python benchmarks/bench_lit_sphere.py [--gammas 8] [--samples 400] [--frames 8]

Medium: white grapefruit juice, red channel, Narasimhan et al. 2006's raw values (σs = 0.3513,
σa = 0.0096 per mm, HG g = 0.548, η = 1.33; the models see σs' = σs(1 - g)), on spheres of
Rσt' = 2 and 8. The exit points are ``--gammas`` polar angles evenly in [0°, 180°]. An evaluation
is one (entry, exit) pair; the quadrature and the estimator evaluate their pairs in blocks
(``Model.exitance_pairs``), so a call's fixed cost (0.1-1.5 ms) is spread over many pairs. FOM = 1 / (seconds x mean over γ_o of (SE/M)²), SE the
estimator's standard error from its frames' spread and M the quadrature; its ratio on/off says
what rejection control buys. The machine is shared: compare ratios, not absolute numbers.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
import warnings

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from bssrdf_ref import Medium  # noqa: E402
from bssrdf_ref.models import get_model  # noqa: E402
from bssrdf_ref.render import lit_sphere_estimate, lit_sphere_exitance  # noqa: E402


class Counted:
    """A model whose two-point evaluations (``exitance_between``, ``exitance_pairs``) count the
    pairs they evaluate."""

    has_exitance_between = True

    def __init__(self, model):
        self.model, self.name, self.evaluations = model, model.name, 0

    def exitance_between(self, medium, xi, ni, wi, xo, no):
        self.evaluations += int(np.asarray(xo).size // 3)
        return self.model.exitance_between(medium, xi, ni, wi, xo, no)

    def exitance_pairs(self, medium, xi, ni, wi, xo, no):
        out = self.model.exitance_pairs(medium, xi, ni, wi, xo, no)
        self.evaluations += int(out.size)
        return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--gammas", type=int, default=8)
    ap.add_argument("--samples", type=int, default=400)
    ap.add_argument("--frames", type=int, default=8)
    args = ap.parse_args()
    warnings.simplefilter("ignore")
    medium = Medium.from_material("white-grapefruit-juice", "r")
    gamma = np.linspace(0.0, np.pi, args.gammas)
    print(f"medium {medium}, σt' = {medium.sigma_t_reduced:.4f}/mm, 1/σtr = {1 / medium.sigma_tr:.2f} mm; "
          f"{args.gammas} exit points; estimator {args.frames} frames x {args.samples} entry points")
    for name in ("standard-dipole", "directional-dipole"):
        lit_sphere_estimate(get_model(name), medium, 1.0, [0.0], 4, 0, True, 1)  # compile
        for tau in (2.0, 8.0):
            R = tau / medium.sigma_t_reduced
            model = Counted(get_model(name))
            t0 = time.perf_counter()
            ref = lit_sphere_exitance(model, medium, R, gamma)
            tq = time.perf_counter() - t0
            print(f"{name:20s} Rσt' = {tau:g} (R = {R:.1f} mm): quadrature {model.evaluations / tq:9.3g} eval/s "
                  f"({tq / gamma.size * 1e3:.0f} ms a point)")
            for rc in (True, False):
                model.evaluations = 0
                run = lit_sphere_estimate(model, medium, R, gamma, args.samples, 1, rc, args.frames)
                t = float(run.seconds.sum())
                relvar = float(np.mean((run.stderr / ref) ** 2))
                print(f"{'':20s}   estimator rc {'on ' if rc else 'off'}: {model.evaluations / t:9.3g} eval/s, "
                      f"{int(run.extra['calls'].sum()) / t:7.0f} calls/s, acceptance {run.acceptance:.3f}, "
                      f"FOM {1.0 / (t * relvar):9.4g}/s (mean (SE/M)² {relvar:.3g} in {t:.2f} s)")


if __name__ == "__main__":
    main()
