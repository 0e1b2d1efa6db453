"""Window techniques as the catalogue runs them: each scene traced to its own target and time
limit (``profiles.trace_scene``), one technique after another, alternated ``--repeat`` times,
repeat k with the scene's seed + 1000 k (t* of one seed varies by a third from seed to seed: the
error reached is the largest of the counted bins' estimated errors, each uncertain by 1/sqrt(2 B)).

Where ``benchmarks/bench_adjoint.py`` gives every technique the same seconds against a target
that cannot be met (the worst bin's figure of merit), this runs the scene's own target, with its
time limit, its counted fraction and its total: what ``make references`` does. Per run it prints
the error reached (the target's quantile of the counted bins' relative errors), the total's
relative error, the seconds, whether the target was met, FOM = 1 / (reached² x seconds), and
the seconds to the whole target by the 1/sqrt(N) law, t* = seconds x ρ² with ρ the larger of
(error reached / error asked) and (total reached / total asked): below the seconds where the run
met its target with room to spare, above them where it did not, free of the rounds' granularity
(rounds grow by up to 8x, so a run that just misses a round pays up to that). ``--markdown``
prints a table of t* per technique (medians over the repeats), the fastest, and the pick of
``montecarlo.estimators.choose``.

    .venv/bin/python benchmarks/bench_target_runs.py --scenes map-ap0p1-t30-eta1 \\
        --techniques splitting pilot 'pilot:relearn=2'
    .venv/bin/python benchmarks/bench_target_runs.py --scenes paper-sa1-t45-eta1 --techniques adjoint pilot dwivedi \\
        --repeat 2 --markdown
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import warnings
from dataclasses import replace

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

import numpy as np  # noqa: E402

import profiles  # noqa: E402
from montecarlo import variance  # noqa: E402
from montecarlo.precision import TargetStatus  # noqa: E402


def technique(text: str):
    """``name`` or ``name:key=value,key=value`` -> a configuration of montecarlo.variance (``none``:
    analog transport, None)."""
    if text == "none":
        return None
    name, _, opts = text.partition(":")
    kw = {}
    for item in filter(None, opts.split(",")):
        key, _, value = item.partition("=")
        kw[key] = int(value) if value.lstrip("-").isdigit() else float(value)
    cfg = variance.configuration(name)
    return replace(cfg, **kw) if kw else cfg


def seconds_to_target(scene, seconds: float, tg: dict) -> float:
    """t* = seconds x ρ², ρ the run's distance from the scene's whole target as the stop rule
    sizes rounds by it (:meth:`~montecarlo.precision.TargetStatus.sizing_ratio`: the larger of
    error reached / error and total reached / total error), from the run's ``stats["target"]``
    ``tg``: the seconds this run's figure of merit needs for the target."""
    def value(key):
        return math.inf if tg.get(key) is None else tg[key]

    status = TargetStatus(reached=value("error_reached"), unflagged=value("error_unflagged"),
                          counted=tg["bins_counted"], met=tg["bins_met"], flagged=tg["bins_flagged"],
                          total_reached=value("total_reached"))
    return seconds * status.sizing_ratio(scene.target()) ** 2


def run(scene, cfg, threads, k=0, time_limit=None):
    sc = replace(scene, variance=cfg, seed=scene.seed + 1000 * k)
    if time_limit is not None:
        sc = replace(sc, time_limit=time_limit)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = profiles.trace_scene(sc, threads=threads, progress=False)
    tg = res.stats["target"]
    secs = res.stats["runtime_s"]
    reached = tg["error_reached"] or float("inf")
    return {"reached": reached, "total": tg.get("total_reached"), "seconds": secs, "met": tg["met"],
            "fom": 1.0 / (reached**2 * secs), "flagged": tg["bins_flagged"], "counted": tg["bins_counted"],
            "tracks": res.stats["tracks"] / res.photons,
            "t_star": seconds_to_target(scene, secs, tg)}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scenes", nargs="*", default=[])
    ap.add_argument("--techniques", nargs="+", default=["splitting", "pilot", "pilot:relearn=2"])
    ap.add_argument("--repeat", type=int, default=1)
    ap.add_argument("--threads", type=int, default=None)
    ap.add_argument("--markdown", action="store_true")
    ap.add_argument("--time-limit", type=float, default=None, help="seconds, in place of each scene's own limit")
    ap.add_argument("--family", default=None, help="every scene whose name starts with this, after --scenes")
    args = ap.parse_args(argv)
    if args.family:
        args.scenes = list(args.scenes or []) + [n for n in profiles.scene_names() if n.startswith(args.family)]
    cfgs = [(t, technique(t)) for t in args.techniques]
    print(f"{'scene':28s} {'technique':22s} {'reached':>8s} {'total':>7s} {'s':>6s} {'met':>4s} "
          f"{'flagged':>8s} {'tracks/ph':>9s} {'FOM':>10s} {'FOM / first':>11s} {'t* s':>8s}")
    rows = []
    for name in args.scenes:
        scene = profiles.scene(name)
        out = {t: [] for t, _ in cfgs}
        for k in range(args.repeat):
            for t, cfg in cfgs:
                out[t].append(run(scene, cfg, args.threads, k, args.time_limit))
        base = np.median([r["fom"] for r in out[cfgs[0][0]]])
        for t, _ in cfgs:
            for r in out[t]:
                print(f"{name:28s} {t:22s} {r['reached']:8.3%} {r['total'] or float('nan'):7.3%} "
                      f"{r['seconds']:6.1f} {'yes' if r['met'] else 'no':>4s} {r['flagged']:>3d}/{r['counted']:<4d} "
                      f"{r['tracks']:9.2f} {r['fom']:10.3g} {r['fom'] / base:10.2f}x {r['t_star']:8.2f}", flush=True)
        rows.append((name, out))
    if args.markdown:
        print_markdown(rows, [t for t, _ in cfgs])
    return 0


def print_markdown(rows, names) -> None:
    """One row a scene: t* of each technique (median; "met" where every run met its target), the
    fastest by t*, the rule's pick and its t* over the fastest's."""
    from montecarlo.estimators import choose

    print("\n| scene | α', θi, η | " + " | ".join(f"{t}: t* s" for t in names) + " | fastest | choose | choose / fastest |")
    print("|---|---|" + "---|" * (len(names) + 3))
    for name, out in rows:
        sc = profiles.scene(name)
        m = sc.medium
        t_star = {t: float(np.median([r["t_star"] for r in out[t]])) for t in names}
        cells = [f"{t_star[t]:.3g}" + ("" if all(r["met"] for r in out[t]) else " (not met)") for t in names]
        best = min(t_star, key=t_star.get)
        pick = choose(m, sc.theta_i, r_max=sc.target().r_max, geometry=sc.geometry)["variance"]
        ratio = f"{t_star[pick] / t_star[best]:.2f}" if pick in t_star else "not measured"
        print(f"| {name} | {m.albedo_reduced:.2f}, {sc.theta_i:g}°, {m.eta:g} | " + " | ".join(cells)
              + f" | {best} | {pick} | {ratio} |")


if __name__ == "__main__":
    raise SystemExit(main())
