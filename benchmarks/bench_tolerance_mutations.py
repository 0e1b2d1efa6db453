"""Power and cost of the tolerance record check (profiles.tolerances.check, issue 18).

For every built-in model and every mutation of ``profiles.tolerances.MUTATIONS`` (x 0.9, x 1.5,
forward half zeroed, NaN in every other bin): on how many of the stored scenes in the model's
domain the mutant, run through the converged bin average, compare and check, fails (the catch
rate), and the seconds that took; plus the unmutated models' check time. The same figures the
slow test ``test_mutated_model_fails_on_the_whole_catalogue`` asserts (>= 95%).

    python benchmarks/bench_tolerance_mutations.py
"""

from __future__ import annotations

import platform
import time
import warnings

import profiles
from profiles.bin_average import BinAverageWarning
from profiles.tolerances import MUTATIONS, Mutant, builtin_models, check, in_domain, measure_pair, records


def main() -> int:
    recs, cat = records(), profiles.scenes()
    refs = {n: profiles.load(n) for n in profiles.stored()}
    print(f"# {platform.node()} {platform.processor() or platform.machine()}, {len(refs)} stored scenes")
    print("| model | scenes | unmutated passes | s | " + " | ".join(f"{k} caught | s" for k in MUTATIONS) + " |")
    print("|---|---|---|---|" + "---|---|" * len(MUTATIONS))
    for model in builtin_models():
        names = [n for n in refs if in_domain(model, cat[n])]
        t0 = time.perf_counter()
        ok = sum(check(model, refs[n], recs.get((n, model.name))) is None for n in names)
        cells = [str(len(names)), str(ok), f"{time.perf_counter() - t0:.1f}"]
        for kind in MUTATIONS:
            t0, caught = time.perf_counter(), 0
            for n in names:
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore", BinAverageWarning)
                    mutant = Mutant(model, kind, refs[n].x_edges)
                    caught += check(mutant, refs[n], recs.get((n, model.name)), measure_pair(mutant, refs[n])) is not None
            cells += [f"{caught} ({100 * caught / len(names):.1f}%)", f"{time.perf_counter() - t0:.1f}"]
        print(f"| {model.name} | " + " | ".join(cells) + " |", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
