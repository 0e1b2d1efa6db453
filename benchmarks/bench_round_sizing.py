"""Photons a target run spends under a round-sizing rule (``montecarlo.precision.next_round``),
simulated.

A target run stops after the first round at which every counted bin's estimated relative error
is at most the target. Each bin's error is estimated from B batch sums, so it is itself uncertain
by about 1/sqrt(2 B), and the largest of many such estimates runs above the largest true error.
Here the batch sums are drawn normal (the 1/sqrt(N) law exactly), for three sets of 64 bins:
equal per-photon errors, errors spread over a factor 2, and one bin twice as bad as the others.
A run starts with 65,536 photons and sizes each next round with ``next_round`` under a
(margin, least growth) pair. The reference is the same run stepped by 2% of its photons from half
the photons N* at which the largest true error equals the target: the fewest photons at which
the stop rule, as it judges, is met. The table prints photons / N* (mean, median, 90th
percentile) and rounds per run, for the rule of ``montecarlo.precision`` (``SIZING_MARGIN``,
``MIN_GROWTH``) and the rule before it (a 10% margin, rounds of at least half the photons done).

    .venv/bin/python benchmarks/bench_round_sizing.py [--runs 200]
"""

from __future__ import annotations

import argparse
import math
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

import numpy as np  # noqa: E402

from montecarlo.precision import MIN_GROWTH, SIZING_MARGIN, Target, next_round  # noqa: E402

BATCHES = 64
FIRST = 65_536
#: relative standard deviation of one photon's score in the worst bin: N* = (60 / 0.01)² = 3.6e7
PER_PHOTON = 60.0
TARGET = Target(0.01)
BIN_SETS = {"64 equal bins": np.full(64, 1.0), "64 bins over a factor 2": np.linspace(0.5, 1.0, 64),
            "63 bins and one twice as bad": np.r_[np.full(63, 0.5), 1.0]}
RULES = {"this rule": (SIZING_MARGIN, MIN_GROWTH), "10% margin, rounds >= 0.5x done": (1.1, 1.5)}


def photons_to_target(rng, c: np.ndarray, size_next, first: int) -> tuple[int, int]:
    """(photons, rounds) of one simulated target run; ``size_next(done, ratio)`` sizes a round."""
    sums = np.zeros((c.size, BATCHES))
    done, n, rounds = 0, first, 0
    while True:
        per_batch = n / BATCHES
        sums += rng.normal(per_batch, np.sqrt(per_batch) * c[:, None], size=sums.shape)
        done, rounds = done + n, rounds + 1
        rel = sums.std(axis=1, ddof=1) / math.sqrt(BATCHES) / sums.mean(axis=1)
        ratio = float(rel.max()) / TARGET.error
        if ratio <= 1.0:
            return done, rounds
        n = size_next(done, ratio)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--runs", type=int, default=200)
    ap.add_argument("--seed", type=int, default=1)
    a = ap.parse_args(argv)
    rng = np.random.default_rng(a.seed)
    print(f"simulated target runs: {BATCHES} batches, first round {FIRST:,} photons, {a.runs} runs a row; "
          "photons / N* (N*: the largest true error at the target)")
    print(f"  {'bins':30s} {'rule':34s} {'mean':>6s} {'median':>6s} {'p90':>6s} {'rounds':>6s}")
    for label, spread in BIN_SETS.items():
        c = spread * PER_PHOTON
        n_star = (c.max() / TARGET.error) ** 2
        rows = {name: [photons_to_target(rng, c, lambda d, r, m=m, g=g: next_round(d, r, TARGET, m, g), FIRST)
                       for _ in range(a.runs)] for name, (m, g) in RULES.items()}
        step = [photons_to_target(rng, c, lambda d, r: int(0.02 * d) + 1, int(0.5 * n_star))
                for _ in range(a.runs // 2)]
        rows["2% steps from N*/2"] = step
        for name, runs in rows.items():
            f = np.array([p for p, _ in runs]) / n_star
            k = np.mean([r for _, r in runs])
            rounds = "" if name.startswith("2%") else f"{k:6.1f}"
            print(f"  {label:30s} {name:34s} {f.mean():6.2f} {np.median(f):6.2f} {np.percentile(f, 90):6.2f} {rounds:>6s}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
