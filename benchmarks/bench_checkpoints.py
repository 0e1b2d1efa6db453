"""Weight-window checkpoints along flights against windows at collisions only, on catalogue scenes.

Each scene is traced with a fixed photon budget twice, with its catalogue technique as is
(checkpoints every ``CHECKPOINT`` importance lengths) and with ``checkpoint=None``, alternated
``--repeat`` times, the same seed for both. Per pair it prints the seconds, tracks per photon,
the worst relative error over the bins the scene's target counts (|x| in [r_min, r_max] and both
runs' values above its floor), and the figures of merit 1 / (relative variance x seconds) of the
worst bin, of the median bin (the median over bins of the per-bin ratio), and of the total,
as ratios checkpoints / none, and the largest batch's share of a counted bin's sum (1/B for
even batches; one photon's family holding a bin shows as a share near 1).

    .venv/bin/python benchmarks/bench_checkpoints.py --scenes map-ap0p7-t45-eta1=3e6 paper-sa1-t0-eta1=1e6
"""

from __future__ import annotations

import argparse
import os
import sys
import time
import warnings
from dataclasses import replace

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

import numpy as np  # noqa: E402

from montecarlo import simulate  # noqa: E402
from montecarlo.precision import target_tallies  # noqa: E402
from profiles.catalogue import scene  # noqa: E402


def run(name: str, photons: int, checkpoint, batches: int, seed: int) -> dict:
    sc = scene(name)
    opts = sc.simulate_options()
    target = opts.pop("target")
    opts["batches"] = batches
    opts["variance"] = replace(opts["variance"], checkpoint=checkpoint) if checkpoint != "as is" else opts["variance"]
    t0 = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = simulate(sc.medium, sc.theta_i, photons, seed, tallies=sc.tally_spec(), progress=False, **opts)
    secs = time.perf_counter() - t0
    tally = target_tallies(["total"] + sc.tally_spec().active())[0]
    v, se = res.value(tally)
    sums, _ = res.batch_sums(tally)
    s = sums.reshape(sums.shape[0], -1)
    with np.errstate(invalid="ignore", divide="ignore"):
        share = s.max(axis=0) / s.sum(axis=0)
    xe = res.arrays[f"{tally}/x_edges"]
    xc = 0.5 * (xe[1:] + xe[:-1])
    t, tse = res.total()
    return {"secs": secs, "v": v.reshape(-1), "rel": (se / np.where(v > 0, v, 1.0)).reshape(-1), "x": xc,
            "share": share, "tracks": res.stats["tracks"] / res.photons, "total_rel": tse / t, "target": target}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scenes", nargs="+", required=True, help="name=photons")
    ap.add_argument("--repeat", type=int, default=1)
    ap.add_argument("--batches", type=int, default=1024)
    ap.add_argument("--seed", type=int, default=11)
    args = ap.parse_args(argv)
    print(f"{'scene':28s} {'s off/on':>11s} {'tracks':>11s} {'worst rel off/on':>17s} {'FOM worst':>9s} "
          f"{'median':>7s} {'total':>6s} {'max share off/on':>16s}")
    for _ in range(args.repeat):
        for spec in args.scenes:
            name, _, n = spec.partition("=")
            n = int(float(n or 1e6))
            off = run(name, n, None, args.batches, args.seed)
            on = run(name, n, "as is", args.batches, args.seed)
            tg = off["target"]
            r_max = tg.r_max if tg.r_max is not None else np.inf
            counted = ((np.abs(off["x"]) >= tg.r_min) & (np.abs(off["x"]) <= r_max)
                       & (off["v"] >= tg.floor) & (on["v"] >= tg.floor))
            fom = {k: 1.0 / (r["rel"][counted] ** 2 * r["secs"]) for k, r in (("off", off), ("on", on))}
            w_off, w_on = off["rel"][counted].max(), on["rel"][counted].max()
            worst = (w_off ** 2 * off["secs"]) / (w_on ** 2 * on["secs"])
            total = (off["total_rel"] ** 2 * off["secs"]) / (on["total_rel"] ** 2 * on["secs"])
            print(f"{name:28s} {off['secs']:5.1f}/{on['secs']:<5.1f} {off['tracks']:5.2f}/{on['tracks']:<5.2f} "
                  f"{w_off:8.4f}/{w_on:<8.4f} {worst:9.2f} {np.median(fom['on'] / fom['off']):7.2f} {total:6.2f} "
                  f"{off['share'][counted].max():7.3f}/{on['share'][counted].max():<7.3f}", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
