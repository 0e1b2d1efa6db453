"""The windows' checkpoint step capped at a number of mean free paths, against the step of one
importance length ν/σt (``montecarlo.variance.windows``, "Checkpoints along a flight").

Each scene runs the technique ``montecarlo.estimators.choose`` picks for it, with the step of
one importance length (the adjoint windows' ``far_step`` off) and with the step min(ν/σt,
``--cap`` mfp) (the technique's ``checkpoint`` set to cap / ν where ν > cap), on the same
photons (``--seconds`` times the stored reference's photons per second), 256 batches, seeds 11
and 12, the two alternated. It prints the geometric mean over the seeds of capped / default for
the seconds and for the figure of merit 1 / (relative error² x seconds) of the bin at the
target's quantile, of the median counted bin and of the total. A scene whose ν is below the cap
runs the same step twice: its ratio is the clock's noise.

    .venv/bin/python benchmarks/bench_checkpoint_cap.py --cap 3 --scenes paper-sa0p01-t45-eta1 jensen-marble-g-t0
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import warnings
from dataclasses import replace

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

import numpy as np  # noqa: E402

import profiles  # noqa: E402
from montecarlo import simulate  # noqa: E402
from montecarlo.variance.eigenvalue import medium_nu  # noqa: E402

SEEDS = (11, 12)


def figures(sc, technique, photons: int, seed: int) -> np.ndarray:
    """(seconds, FOM of the target's quantile bin, of the median bin, of the total)."""
    res = simulate(sc.medium, sc.theta_i, photons, seed, tallies=sc.tally_spec(), progress=False,
                   variance=technique, batches=256)
    goal = sc.target()
    x, v, e = res.plane_profile()
    d = np.abs(x)
    use = (v >= goal.floor) & (d >= goal.r_min) & (d <= goal.r_max)
    rel = np.sort(e[use] / v[use])
    t = res.stats["runtime_s"]
    q = rel[int(np.ceil(goal.fraction * rel.size)) - 1]
    tot, tse = res.total()
    return np.array([t, 1 / (q ** 2 * t), 1 / (np.median(rel) ** 2 * t), 1 / ((tse / tot) ** 2 * t)])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--cap", type=float, required=True, help="the step's cap in mean free paths")
    ap.add_argument("--seconds", type=float, default=6.0)
    ap.add_argument("--scenes", nargs="+", required=True)
    a = ap.parse_args(argv)
    warnings.simplefilter("ignore")
    for name in a.scenes:
        sc = profiles.scene(name)
        stored = json.loads((profiles.DATA_DIR / f"{name}.json").read_text())
        photons = int(stored["stats"]["photons_per_s"] * a.seconds)
        base = sc.variance
        if hasattr(base, "far_step"):  # the default: one importance length, whatever the tally's reach
            base = replace(base, far_step=None)
        nu = medium_nu(sc.medium)
        capped = replace(base, checkpoint=min(base.checkpoint, a.cap / nu))
        out = {"default": [], "capped": []}
        for i, seed in enumerate(SEEDS):
            pair = [("default", base), ("capped", capped)]
            for label, technique in (pair if i % 2 == 0 else pair[::-1]):
                out[label].append(figures(sc, technique, photons, seed))
        g = np.exp(np.mean(np.log(np.array(out["capped"]) / np.array(out["default"])), axis=0))
        print(f"{name:32s} {base.name:8s} step {nu:.2f} -> {min(nu, a.cap):.2f} mfp, {photons:,} photons: "
              f"seconds x{g[0]:.2f}; FOM quantile bin x{g[1]:.2f}, median bin x{g[2]:.2f}, total x{g[3]:.2f}",
              flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
