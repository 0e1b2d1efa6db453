"""What the converged bin average (issue 18) changes in the report's verdicts.

Evaluates the report's models on every stored scene twice, once with the fixed 8 x 4
Gauss-Legendre bin average that preceded :mod:`profiles.bin_average` and once with the adaptive
one, and prints (markdown) every verdict that differs: the slides' claim per paper panel, the
stability-map cells (RMS error per model and map scene, where it moves by more than 0.5 points,
and where it crosses the maps' 5% / 20% / 100% colour bounds), and ``advise``'s answer for every
stored scene at its default 5% tolerance.

    python docs/bin_average_change.py > docs/bin-average-change.md
"""

from __future__ import annotations

import warnings

import numpy as np

import profiles
from reports import paper_profiles, stability_maps
from reports.common import Evaluator, ReferenceSet
from reports.summary import advise

BOUNDS = (0.05, 0.2, 1.0)


def fixed_rule(model, reference, order=None, **_):
    """The former ``profiles.model_curve``: 8 x 4 Gauss-Legendre nodes per bin."""
    sc, e = reference.scene, reference.x_edges
    tx, wx = np.polynomial.legendre.leggauss(8)
    ty, wy = np.polynomial.legendre.leggauss(4)
    xs = e[:-1, None] + 0.5 * (e[1:] - e[:-1])[:, None] * (tx + 1.0)
    ys = 0.5 * reference.strip_width * ty
    return np.einsum("bij,i,j->b", model.rd(sc.medium, xs[:, :, None], ys[None, None, :], sc.theta_i), wx, wy) / 4


def evaluate(rule, names):
    adaptive = profiles.model_curve
    if rule is not None:
        profiles.model_curve = rule  # the evaluator's forked workers inherit it
    try:
        ev = Evaluator(ReferenceSet(progress=False, log=lambda *a: None), timing_repeats=1, timing_points=11)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            ev.prepare(names)
            claim = paper_profiles.claim_findings({n: paper_profiles.panel_data(ev, n)
                                                   for n in paper_profiles.register(ev)})
            cells = {(m, n): ev.comparison(m, n) for m in ev.models for n in stability_maps.map_scenes()}
            answers = {n: advise(ev, n) for n in names}
    finally:
        profiles.model_curve = adaptive
    return claim, cells, answers


def band(v):
    return sum(v > b for b in BOUNDS)


def main() -> int:
    names = profiles.stored()
    old = evaluate(fixed_rule, names)
    new = evaluate(None, names)
    print("# What the converged bin average changed\n")
    print("Fixed 8 x 4 Gauss-Legendre rule (before) against `profiles.bin_average` (after), on the stored "
          f"references ({len(names)} scenes); `python docs/bin_average_change.py`.\n")
    print("## The slides' claim, per paper panel\n")
    print("| panel | before: holds (DD / best diffusion) | after: holds (DD / best diffusion) |\n|---|---|---|")
    changed = 0
    for a, b in zip(old[0], new[0]):
        flip = a["holds"] != b["holds"]
        changed += flip
        fmt = lambda f: f"{'yes' if f['holds'] else 'no'} ({f['dd_rms']:.1%} / {f['best_diffusion_rms']:.1%})"  # noqa
        print(f"| {a['scene']}{' **(verdict changed)**' if flip else ''} | {fmt(a)} | {fmt(b)} |")
    print(f"\nVerdicts changed: {changed} of {len(new[0])}; the claim holds in {sum(f['holds'] for f in old[0])} "
          f"panels before and {sum(f['holds'] for f in new[0])} after.\n")
    print("## Stability-map cells (RMS relative error) that moved by more than 0.5 points\n")
    print("| model | scene | before | after | colour band changed |\n|---|---|---|---|---|")
    moved = crossed = 0
    for key, c_old in old[1].items():
        c_new = new[1][key]
        if c_old is None or c_new is None:
            continue
        a, b = c_old.rms_rel_error, c_new.rms_rel_error
        if not (np.isfinite(a) and np.isfinite(b)) or abs(a - b) <= 0.005:
            continue
        moved += 1
        cross = band(a) != band(b)
        crossed += cross
        print(f"| {key[0]} | {key[1]} | {a:.1%} | {b:.1%} | {'yes' if cross else ''} |")
    print(f"\n{moved} cells moved by more than 0.5 points, {crossed} of them across a colour bound "
          f"({', '.join(f'{b:.0%}' for b in BOUNDS)}).\n")
    print("## `advise` (5% RMS tolerance) answers that changed\n")
    print("| scene | before | after |\n|---|---|---|")
    n_adv = 0
    for n in names:
        a, b = old[2][n], new[2][n]
        if (a.model, a.best) != (b.model, b.best):
            n_adv += 1
            print(f"| {n} | {a.model or 'none'} (best {a.best}, {a.best_rms:.1%}) | "
                  f"{b.model or 'none'} (best {b.best}, {b.best_rms:.1%}) |")
    print(f"\n{n_adv} of {len(names)} answers changed (the model advised, or the closest model).")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
