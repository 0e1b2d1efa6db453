"""How fast the command line starts (issue 16). Prints figures; run from the repository root:

    .venv/bin/python benchmarks/bench_startup.py [--repeat 5] [--photons 1000000]

Each command is a whole process, timed from outside, as a ratio to ``python -c "import numpy"``
on the same machine in the same run: the commands and the yardstick alternate, round by round,
and the ratio is taken within each round (so that a machine whose load drifts still compares
like with like); the median over rounds is printed. Goals (issue 16): ``bssrdf-ref --help`` and
``bssrdf-ref models`` <= 3x, ``bssrdf-ref profile standard-dipole ...`` <= 5x.

The trace: ``bssrdf-ref trace`` of ``--photons`` photons on 1 thread, plane-of-incidence strip
tally without splitting (sigma_s = 1, sigma_a = 0.01, theta_i = 45, kernels already in numba's
cache), the whole process against the tracing time the run reports itself. Goal: <= 2x. The
first trace after an install compiles the kernels (``compiling the tracer (once)``, kept out
of the reported time); ``python -m montecarlo.compiled`` compiles them ahead.

``farm-bench`` measures the same from outside where it is installed, e.g.
``farm-bench -n 5 --vs '.venv/bin/python -c "import numpy"' -- .venv/bin/bssrdf-ref models``.
"""

from __future__ import annotations

import argparse
import os
import platform
import re
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent
CLI = str(BIN / "bssrdf-ref")

COMMANDS = {
    "bssrdf-ref --help": [CLI, "--help"],
    "bssrdf-ref models": [CLI, "models"],
    "bssrdf-ref profile standard-dipole": [CLI, "profile", "standard-dipole", "--sigma-s", "1", "--sigma-a", "0.01",
                                           "--x", "-16:16:321"],
}
YARDSTICK = [sys.executable, "-c", "import numpy"]


def _seconds(cmd) -> tuple[float, str]:
    t0 = time.perf_counter()
    out = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT)
    seconds = time.perf_counter() - t0
    if out.returncode != 0:
        raise SystemExit(f"{' '.join(cmd)} failed: {out.stderr.strip()[-500:]}")
    return seconds, out.stdout


def startup(repeat: int) -> None:
    for cmd in [YARDSTICK, *COMMANDS.values()]:  # warm-up: file caches, numba's cache index
        _seconds(cmd)
    ratios = {k: [] for k in COMMANDS}
    base = []
    for _ in range(repeat):
        for name, cmd in COMMANDS.items():
            b, _ = _seconds(YARDSTICK)
            a, _ = _seconds(cmd)
            base.append(b)
            ratios[name].append(a / b)
    print(f"python -c 'import numpy': median {statistics.median(base):.3f} s over {len(base)} runs")
    for name, r in ratios.items():
        print(f"{name:40s} {statistics.median(r):5.2f}x  (min {min(r):.2f}, max {max(r):.2f})")


def trace(photons: int, repeat: int) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        cmd = [CLI, "trace", "--sigma-s", "1", "--sigma-a", "0.01", "--theta-i", "45", "--estimator", "strip",
               "--no-split", "--threads", "1", "--photons", str(photons), "--quiet",
               "--output", str(Path(tmp) / "run.npz")]
        _seconds(cmd)  # compiles the kernels if the cache misses
        rows = []
        for _ in range(repeat):
            whole, out = _seconds(cmd)
            traced = float(re.search(r"photons in ([0-9.]+) s", out).group(1))
            rows.append((whole, traced))
    ratio = statistics.median(w / t for w, t in rows)
    print(f"trace {photons:.0e} photons, 1 thread, strip, no splitting: whole process "
          f"{statistics.median(w for w, _ in rows):.2f} s, tracing {statistics.median(t for _, t in rows):.2f} s, "
          f"ratio {ratio:.2f}x (median of {repeat})")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--photons", type=int, default=1_000_000)
    ap.add_argument("--no-trace", action="store_true")
    args = ap.parse_args(argv)
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(f"{platform.node()}: {os.cpu_count()} cores, {platform.python_implementation()} {platform.python_version()}, "
          f"load average {load:.1f} at the start")
    startup(args.repeat)
    if not args.no_trace:
        trace(args.photons, args.repeat)
    return 0


if __name__ == "__main__":
    sys.exit(main())
