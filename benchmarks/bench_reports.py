"""How long ``make reports`` takes on a fresh clone, its install included, and warm (issue 16).
Prints figures; run from the repository root:

    python3 benchmarks/bench_reports.py [--source .] [--no-pip-cache] [--keep DIR]

Clones ``--source`` (a git repository, default this one) into a temporary directory, then times,
each as a whole process from outside: the install (``make .venv/.installed-stamp``: a fresh
``.venv`` without the tracer's kernels, which the report does not need, with pip's download cache as the machine has it, or without it with
``--no-pip-cache``, which sets ``PIP_NO_CACHE_DIR=1``), the first ``make reports`` (no cache:
numba compiles the models' kernels, every model evaluation, model image and render measurement
is computed) and a second ``make reports`` (warm: what is cached is read). For each run it
prints the report's own per-section timings (the lines ``models evaluated in ...`` and
``<family>: ... s``; the families run two at a time beside the evaluations, so they overlap
and do not add up to the wall time), the CPU seconds of the process and its children, and the
1-minute load average before and after (the machine may be shared: compare runs made at
similar loads, and ratios measured in one run).

Goals (issue 16, on the 2-vCPU machine of the issue): fresh clone with its install <= 150 s,
second run <= 45 s.
"""

from __future__ import annotations

import argparse
import os
import re
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
_SECTION = re.compile(r"^\s*(models evaluated in|[a-z-]+:)\s*([0-9.]+) s", re.M)


def _load() -> float:
    return os.getloadavg()[0]


def _children_cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def timed(cmd: list[str], cwd: Path, env: dict) -> dict:
    """Run ``cmd``; its wall seconds, CPU seconds (itself and its children), load before and after, output."""
    load0, cpu0, t0 = _load(), _children_cpu(), time.perf_counter()
    proc = subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    out = {"wall": wall, "cpu": _children_cpu() - cpu0, "load": (load0, _load()), "output": proc.stdout + proc.stderr}
    if proc.returncode != 0:
        sys.exit(f"{' '.join(cmd)} failed ({proc.returncode}):\n{out['output'][-3000:]}")
    return out


def sections(output: str) -> dict[str, float]:
    """The report's per-section seconds from its log."""
    return {m.group(1).rstrip(":").replace("models evaluated in", "model evaluation"): float(m.group(2))
            for m in _SECTION.finditer(output)}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--source", default=str(ROOT), help="git repository to clone (default this one)")
    ap.add_argument("--no-pip-cache", action="store_true", help="install with PIP_NO_CACHE_DIR=1")
    ap.add_argument("--keep", metavar="DIR", help="clone into DIR and keep it (default a temporary directory)")
    args = ap.parse_args(argv)
    tmp = Path(args.keep) if args.keep else Path(tempfile.mkdtemp(prefix="bench-reports-"))
    clone = tmp / "clone"
    if clone.exists():
        shutil.rmtree(clone)
    env = dict(os.environ)
    if args.no_pip_cache:
        env["PIP_NO_CACHE_DIR"] = "1"
    subprocess.run(["git", "clone", "-q", args.source, str(clone)], check=True)
    head = subprocess.run(["git", "-C", str(clone), "log", "--oneline", "-1"], capture_output=True, text=True).stdout
    print(f"clone of {args.source}: {head.strip()}; {os.cpu_count()} CPUs"
          + ("; pip without its download cache" if args.no_pip_cache else ""))
    runs = {"install": timed(["make", ".venv/.installed-stamp"], clone, env),
            "report (fresh)": timed(["make", "reports"], clone, env),
            "report (warm)": timed(["make", "reports"], clone, env)}
    print(f"{'run':16s} {'wall s':>8s} {'CPU s':>8s}  load before/after  sections (s)")
    for name, r in runs.items():
        secs = ", ".join(f"{k} {v:.1f}" for k, v in sections(r["output"]).items())
        print(f"{name:16s} {r['wall']:8.1f} {r['cpu']:8.1f}  {r['load'][0]:5.2f} / {r['load'][1]:5.2f}      {secs}")
    fresh = runs["install"]["wall"] + runs["report (fresh)"]["wall"]
    print(f"fresh clone, install + report: {fresh:.1f} s (goal <= 150 s); warm report: "
          f"{runs['report (warm)']['wall']:.1f} s (goal <= 45 s)")
    if not args.keep:
        shutil.rmtree(tmp, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
