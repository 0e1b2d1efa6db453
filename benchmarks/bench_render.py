"""Throughput of the slides' estimator (issue 9): sample-pixel pairs per second, with and without
rejection control, per model. Prints figures; run from the repository root:

    .venv/bin/python benchmarks/bench_render.py [--pixels 48] [--samples 256] [--frames 8]

Scene: sigma_s = 1, sigma_a = 0.1 (alpha' = 0.91, 1/sigma_tr = 1.83), a collimated disk of
R = 2 at theta_i = 45 deg, frame [-4, 4]². A pair is one (pixel, sample) visit of slide 21's loop;
with rejection control only the kept pairs evaluate the BSSRDF. The two variants alternate
frame by frame in one process (the machine is shared: compare the ratio, not absolute numbers
across runs); the first frame of each (compilation) is not timed. Also printed: the acceptance
rate, BSSRDF evaluations per second, and the figure of merit FOM = ||M||² / (sum of per-pixel
variances x seconds) against the quadrature image, whose ratio on/off says what rejection
control buys for that model at this scene.
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import warnings

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from bssrdf_ref import Medium  # noqa: E402
from bssrdf_ref.models import all_models, same_on_halfspace  # noqa: E402
from bssrdf_ref.render import Frame, Light  # noqa: E402
from bssrdf_ref.render.efficiency import efficiency  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--pixels", type=int, default=48)
    ap.add_argument("--samples", type=int, default=256)
    ap.add_argument("--frames", type=int, default=8)
    args = ap.parse_args()
    warnings.simplefilter("ignore")
    medium = Medium(1.0, 0.1)
    light, frame = Light("disk", 2.0, 45.0), Frame(4.0, args.pixels)
    print(f"machine: {platform.machine()} {platform.processor() or ''} cores={os.cpu_count()} "
          f"python={platform.python_version()}; load average {tuple(round(v, 2) for v in os.getloadavg())}")
    print(f"scene: sigma_s=1 sigma_a=0.1, disk R=2 at 45 deg, frame [-4,4]^2, P={args.pixels}, "
          f"N={args.samples} samples/frame, {args.frames} frames each (alternated)")
    print(f"{'model':24s} {'pairs/s RC off':>15s} {'pairs/s RC on':>14s} {'ratio':>6s} {'accept':>7s} "
          f"{'evals/s on':>11s} {'FOM on/off':>10s}")
    for model in [m for m in all_models() if same_on_halfspace(m.name) is None]:  # the half-space's own
        c = efficiency(model, medium, light, frame, args.samples, args.frames, seed=1)
        on, off = c[True], c[False]
        print(f"{model.name:24s} {off.pairs_per_second:15.3e} {on.pairs_per_second:14.3e} "
              f"{on.pairs_per_second / off.pairs_per_second:6.2f} {on.acceptance:7.3f} "
              f"{on.pairs_per_second * on.acceptance:11.3e} {on.fom / off.fom:10.2f}")
    print(f"load average after: {tuple(round(v, 2) for v in os.getloadavg())}")


if __name__ == "__main__":
    main()
