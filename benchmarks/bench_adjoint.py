"""Figure of merit of the window techniques against today's rule, alternating in one run (issue 15).

For each scene, its estimator as the catalogue traces it (next-event plane tally,
``montecarlo.estimators.choose``) runs with every window technique of ``montecarlo.variance``
(lateral ``Splitting``, the dipole ``AdjointWindows``, the ``PilotWindows`` learnt from the run's
own pilot rounds, and any other registered technique that needs no input), each for
``--seconds`` of tracing (a target that cannot be met, with that time limit; the pilot rounds
count in the time and their tallies are kept), alternated ``--repeat`` times. The figure of
merit of the worst counted bin (the scene's counted range and floor, flagged bins included) is
FOM = 1 / (max relative error² x seconds); the table prints it, its ratio to splitting's, the
FOM of the total, and the tracks per photon. ``--markdown`` prints the table of
``benchmarks/estimators.md`` at the end. ``DwivediWalk`` (Dwivedi directions and free paths inside
the adjoint windows) is among the techniques; ``--dwivedi KEY=VALUE`` sets its options, and
``--techniques`` picks the techniques (splitting always runs: the ratios are to it).

Default scenes: the 14 pilot scenes of benchmarks/estimators.md, the 6 grazing stress scenes and
4 map scenes at α' <= 0.5 (21 distinct).

    .venv/bin/python benchmarks/bench_adjoint.py --markdown          # all of them, 15 s each
    .venv/bin/python benchmarks/bench_adjoint.py --seconds 60 --scenes paper-sa1-t45-eta1
    .venv/bin/python benchmarks/bench_adjoint.py --techniques splitting dwivedi --dwivedi p_direction=0.75
    .venv/bin/python benchmarks/bench_adjoint.py --set dwivedi   # issue 15's scene set for the walk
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

import profiles  # noqa: E402
from montecarlo import Target  # noqa: E402
from montecarlo import variance  # noqa: E402
from montecarlo.variance import DwivediWalk  # noqa: E402
from bench_estimators import GRID  # noqa: E402

STRESS = ["stress-ap0p1-t80-eta1", "stress-ap0p1-t80-eta1p5", "stress-ap0p3-t80-eta1", "stress-ap0p3-t80-eta1p5",
          "stress-ap0p5-t80-eta1", "stress-ap0p5-t80-eta1p5"]
MAPS = ["map-ap0p1-t45-eta1", "map-ap0p3-t45-eta1", "map-ap0p5-t85-eta1", "map-ap0p3-t85-eta1p3"]
#: the 14 pilot scenes of benchmarks/estimators.md, the 6 grazing stress scenes, 4 maps at α' <= 0.5
PILOTS = list(dict.fromkeys(GRID + STRESS + MAPS))
#: the Dwivedi walk's set: the paper panels at 45°, every grazing stress scene, four map scenes at
#: α' <= 0.5 and three other pilot scenes of benchmarks/estimators.md
DWIVEDI_SET = ("paper-sa1-t45-eta1", "paper-sa0p1-t45-eta1", "paper-sa0p01-t45-eta1",
               "stress-ap0p1-t80-eta1", "stress-ap0p1-t80-eta1p5", "stress-ap0p3-t80-eta1",
               "stress-ap0p3-t80-eta1p5", "stress-ap0p5-t80-eta1", "stress-ap0p5-t80-eta1p5",
               "map-ap0p3-t45-eta1", "map-ap0p1-t60-eta1", "map-ap0p5-t85-eta1p3", "map-ap0p3-t85-eta1p3",
               "jensen-marble-g-t0", "jensen-skin1-r-t45", "narasimhan-whole-milk-r-t0")
SETS = {"pilots": PILOTS, "dwivedi": DWIVEDI_SET}


def _option(text: str):
    key, _, value = text.partition("=")
    try:
        v = float(value)
        return key, (int(v) if v.is_integer() and "." not in value else v)
    except ValueError:
        return key, value


def techniques(names, dwivedi_options) -> dict:
    """The configurations of the techniques ``names`` (registered ones that run with their
    defaults; ``stored`` needs a window), splitting first."""
    out = {}
    for name in dict.fromkeys(["splitting", *names]):
        if name == "dwivedi":
            out[name] = DwivediWalk(**dwivedi_options)
        elif name != "stored":
            out[name] = variance.configuration(name)
    return out


def _worst_fom(sc, res) -> tuple[float, float, float]:
    """(worst counted bin's relative error, its FOM, the total's FOM)."""
    goal = sc.target()
    x, v, e = res.plane_profile()
    d = np.abs(x)
    use = (v >= goal.floor) & (d >= goal.r_min) & (d <= goal.r_max)
    rel = np.where(v[use] > 0, e[use] / np.where(v[use] > 0, v[use], 1.0), np.inf)
    t = res.stats["runtime_s"]
    worst = float(rel.max()) if rel.size else float("inf")
    tot, tse = res.total()
    return worst, 1.0 / (worst ** 2 * t), 1.0 / ((tse / tot) ** 2 * t)


def run(sc, var, seconds: float, seed: int):
    goal = sc.target()
    probe = Target(1e-6, floor=goal.floor, r_min=goal.r_min, r_max=goal.r_max, time_limit=seconds)
    sc = replace(sc, variance=var, target_spec=(), time_limit=None)
    from montecarlo import simulate

    return simulate(sc.medium, sc.theta_i, None, seed, tallies=sc.tally_spec(), progress=False, target=probe,
                    batches=sc.batches, variance=var)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scenes", nargs="+", default=None)
    ap.add_argument("--set", choices=sorted(SETS), default="pilots", help="the scene set when --scenes is not given")
    ap.add_argument("--techniques", nargs="+", default=["splitting", "adjoint", "pilot", "dwivedi"],
                    choices=["splitting", "adjoint", "pilot", "dwivedi"])
    ap.add_argument("--dwivedi", nargs="*", default=[], metavar="KEY=VALUE", help="options of DwivediWalk")
    ap.add_argument("--seconds", type=float, default=20.0)
    ap.add_argument("--repeat", type=int, default=1)
    ap.add_argument("--markdown", action="store_true")
    a = ap.parse_args(argv)
    warnings.simplefilter("ignore")
    scenes = a.scenes or list(SETS[a.set])
    techs = techniques(a.techniques, dict(_option(o) for o in a.dwivedi))
    print(f"== worst counted bin FOM of {', '.join(techs)}, {a.seconds:g} s each, alternated; "
          f"load average {os.getloadavg()} ==")
    print(f"  {'scene':28s} {'technique':10s} {'photons':>10s} {'tracks/ph':>9s} {'worst err':>9s} "
          f"{'FOM worst':>10s} {'FOM total':>10s}")
    t0 = time.time()
    for var in techs.values():  # compile or load the kernels before any clock starts
        from bssrdf_ref import Medium
        from montecarlo import PlaneNEE, TallySpec, simulate

        simulate(Medium(1.0, 0.1), 0.0, 640, 1, tallies=TallySpec(plane_nee=PlaneNEE((-2.25, 2.25, 9))),
                 progress=False, variance=var)
    rows = []
    for i, name in enumerate(scenes):
        sc = profiles.scene(name)
        best = {}
        for rep in range(a.repeat):
            order = list(techs.items()) if (i + rep) % 2 == 0 else list(techs.items())[::-1]
            for label, var in order:
                res = run(sc, var, a.seconds, seed=100 + rep)
                worst, fom, fom_t = _worst_fom(sc, res)
                tracks = res.stats["tracks"] / res.photons
                print(f"  {name:28s} {label:10s} {res.photons:10,d} {tracks:9.2f} {worst:9.2%} {fom:10.3g} "
                      f"{fom_t:10.3g}", flush=True)
                best.setdefault(label, []).append((fom, fom_t, worst, tracks))
        med = {k: [float(np.median([v[j] for v in best[k]])) for j in range(4)] for k in best}
        ratio = {k: med[k][0] / med["splitting"][0] for k in med}
        print(f"  {name:28s} worst-bin FOM / splitting's: "
              + ", ".join(f"{k} {r:.2f}x" for k, r in ratio.items()), flush=True)
        rows.append((name, med, ratio))
    print(f"(benchmark wall time {time.time() - t0:.0f} s; load average {os.getloadavg()})")
    if a.markdown:
        from montecarlo.estimators import choose

        names = list(techs)
        print("\n| scene | " + " | ".join(f"{k}: worst bin, tracks/ph" for k in names)
              + " | " + " | ".join(f"FOM {k} / split" for k in names[1:]) + " | FOM total "
              + " / ".join(names) + " | choose |")
        print("|---|" + "---|" * (2 * len(names) + 1))
        for name, med, ratio in rows:
            sc = profiles.scene(name)
            pick = choose(sc.medium, sc.theta_i, r_max=sc.target().r_max)["variance"]
            tot = " / ".join(f"{med[k][1]:.3g}" for k in names)
            print(f"| {name} | " + " | ".join(f"{med[k][2]:.2%}, {med[k][3]:.1f}" for k in names) + " | "
                  + " | ".join(f"{ratio[k]:.2f}x" for k in names[1:]) + f" | {tot} | {pick} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
