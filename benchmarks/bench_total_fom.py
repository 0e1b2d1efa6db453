"""The total's figure of merit of every technique, as ``bssrdf-ref trace --photons N`` runs it (issue 29, item 10).

    .venv/bin/python benchmarks/bench_total_fom.py [--seconds 1.5] [--repeat 2] [--scenes NAME ...]

For each scene, every plane tally (next-event with the method ``montecarlo.estimators.choose``
picks, or the analog strip) runs with every variance technique (none, lateral splitting, the
dipole adjoint's windows, pilot windows, the Dwivedi walk) at one fixed photon budget, on the
tallies ``trace`` makes by default (plane bins -16.25:16.25:65 of width 0.5, the radial annuli
at normal incidence). The budget is sized so that the rule's own pick (``optimize="bins"``)
takes about ``--seconds``. The figure of merit of the total diffuse reflectance is

    FOM = 1 / (seconds x (standard error / total)²),

its batch-means error known to about 9% with 64 batches, so one FOM to about 18%; ``--repeat``
seeds alternate the configurations and the median is printed. ``--markdown`` prints the table of
``benchmarks/estimators.md`` ("The total's figure of merit").
"""

from __future__ import annotations

import argparse
import os
import sys
import warnings

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

import numpy as np  # noqa: E402

import profiles  # noqa: E402
from montecarlo import PlaneNEE, PlaneStrip, Radial, TallySpec, simulate  # noqa: E402
from montecarlo.estimators import choose  # noqa: E402

#: high and low albedo, normal, oblique and grazing light, η = 1.3, g = 0.9 (the issue's scene)
SCENES = ["paper-sa0p01-t0-eta1", "paper-sa0p1-t45-eta1", "paper-sa0p1-t60-eta1p3", "paper-sa1-t45-eta1",
          "stress-ap0p3-t80-eta1"]
TECHNIQUES = ("none", "splitting", "adjoint", "pilot", "dwivedi")
PLANES = ("nee", "strip")
GRID = (-16.25, 16.25, 65)


def tallies(plane: str, theta_i: float, method: str) -> TallySpec:
    """The tallies ``trace`` makes by default, with ``plane`` as the plane-of-incidence tally."""
    kw = {"plane_nee": PlaneNEE(GRID, 0.5, method=method)} if plane == "nee" else {"plane_strip": PlaneStrip(GRID, 0.5)}
    if theta_i == 0.0:
        kw["radial"] = Radial((0.0, 16.5, 33))
    return TallySpec(**kw)


def total_fom(sc, plane: str, technique: str, photons: int, seed: int, method: str) -> tuple[float, float, float]:
    """(FOM of the total, its relative error, seconds) of one run."""
    res = simulate(sc.medium, sc.theta_i, photons, seed, tallies=tallies(plane, sc.theta_i, method), progress=False,
                   variance=None if technique == "none" else technique)
    t, te = res.total()
    s = res.stats["runtime_s"]
    return 1.0 / (s * (te / t) ** 2), te / t, s


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scenes", nargs="+", default=SCENES)
    ap.add_argument("--seconds", type=float, default=1.5, help="the rule's pick's run time per scene (sets the budget)")
    ap.add_argument("--repeat", type=int, default=2)
    ap.add_argument("--markdown", action="store_true")
    a = ap.parse_args(argv)
    warnings.simplefilter("ignore")
    print(f"== the total's FOM per technique; load average {os.getloadavg()} ==")
    rows = {}
    for name in a.scenes:
        sc = profiles.scene(name)
        pick = choose(sc.medium, sc.theta_i, r_max=max(abs(GRID[0]), abs(GRID[1])))
        method, default = pick["nee_method"], ("nee", pick["variance"])
        total_fom(sc, *default, 64 * 256, 99, method)  # compile, build the windows' caches
        _, _, t0 = total_fom(sc, *default, 64 * 2048, 99, method)
        photons = int(max(64 * 1024, min(4e7, 64 * 2048 * a.seconds / max(t0, 1e-3))) // 64 * 64)
        got = {}
        for k in range(a.repeat):
            for plane in PLANES:
                for tech in TECHNIQUES:
                    got.setdefault((plane, tech), []).append(total_fom(sc, plane, tech, photons, 1 + k, method))
        med = {c: (float(np.median([g[0] for g in v])), float(np.median([g[1] for g in v])),
                   float(np.median([g[2] for g in v]))) for c, v in got.items()}
        rows[name] = (sc, photons, default, med)
        print(f"  {name} (α'={sc.medium.albedo_reduced:.2f}, θi={sc.theta_i:g}, η={sc.medium.eta:g}, "
              f"g={sc.medium.g:g}): {photons:,d} photons; rule's pick {default[0]}+{default[1]}")
        ref = med[default][0]
        for c in sorted(med, key=lambda c: -med[c][0]):
            f, e, s = med[c]
            print(f"    {c[0]:5s} {c[1]:10s} FOM {f:10.3g}  x{f / ref:7.2f} of the pick   rel. err {e:.2g} "
                  f"in {s:.2f} s")
    if a.markdown:
        cols = [(p, t) for p in PLANES for t in TECHNIQUES]
        print("\n| scene | photons | " + " | ".join(f"{p} {t}" for p, t in cols) + " | best |")
        print("|---|---|" + "---|" * (len(cols) + 1))
        for name, (sc, photons, default, med) in rows.items():
            ref = med[default][0]
            best = max(med, key=lambda c: med[c][0])
            cells = [("**" if c == default else "") + f"{med[c][0] / ref:.2g}" + ("**" if c == default else "")
                     for c in cols]
            print(f"| {name} | {photons:.2g} | " + " | ".join(cells) + f" | {best[0]} {best[1]} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
