"""Benchmarks of the photon tracer (issue 3). Prints figures; run from the repository root:

    .venv/bin/python benchmarks/bench_tracer.py                # throughput, 1 and 2 threads
    .venv/bin/python benchmarks/bench_tracer.py --estimators   # variance x time of the estimator choices
    .venv/bin/python benchmarks/bench_tracer.py --study        # time to 1% in every plane bin to |x| = 16
    .venv/bin/python benchmarks/bench_tracer.py --tally        # plane tallies: speed, threads, FOM table
    .venv/bin/python benchmarks/bench_tracer.py --all
    .venv/bin/python benchmarks/bench_tracer.py --against DIR  # kernel events/s against another copy

Against (issue 15): the transport kernel alone (``trace_batches``, 64 batches in one parallel
call, 2 threads) of this code and of another copy of the ``montecarlo`` package, imported from
``DIR`` under the package name ``DIR``'s last part (e.g. a ``git archive`` of an older commit's
``montecarlo/`` renamed ``montecarlo_base``), alternated in one run, best of ``--repeat``; at
(sigma_s, sigma_a, g, eta, theta_i) = (1, 0.01, 0, 1, 45) with only the total, with the default
NEE mixture, and with the NEE mixture and lateral splitting. Both copies trace the same photons
(same streams), so the ratio of events/s is the ratio of times; the scattering counts are
checked equal. The ratio is printed of wall time and of process CPU time (best of each); where other
work shares the cores, the wall ratio of a 2-thread run swings by 20% either way and the CPU ratio
is the one to read.

Throughput: photons/s and scattering events/s for (a) sigma_s = 1, sigma_a = 0.01, g = 0, eta = 1
and (b) sigma_s = 10, sigma_a = 0.01, g = 0.9, eta = 1.4, both at theta_i = 0, with only the total
tallied (pure transport) and with the default tallies, at 1 and 2 threads. The 1- and 2-thread
runs alternate and the best of ``--repeat`` is kept, so the speed-up is measured in one run even
on a shared machine. Targets: >= 2e7 events/s per core, >= 1.8x from 1 to 2 threads.

Tally (issue 10): the plane-of-incidence tallies on bins of 0.5 from -16.25 to 16.25, strip width
0.5: (i) only the total, (ii) the analog strip, (iii) next-event per bin (``method="per-bin"``),
(iv) next-event mixture (the default). Speed: scattering events/s at sigma_s = 1, sigma_a = 0.01,
g = 0, eta = 1, theta_i = 45, each tally at 1 and 2 threads, alternated, best of ``--repeat``;
with the process CPU time per wall second (2 for two busy threads: below that, the machine's load
took the cores) and the kernel alone (``trace_batches``, 64 batches in one parallel call). FOM
table: 1 / (seconds x relative variance) per bin, median over the far bins (|x| in [8, 16]) and
over all bins (an empty bin counts as 0), for the strip and both next-event methods, with and
without lateral splitting, at (sigma_s, sigma_a, g, eta, theta_i) = (1, 0.01, 0, 1, 45),
(1, 0.1, 0, 1, 45), (1, 1, 0, 1, 45), (10, 0.1, 0.9, 1, 0) and (1, 0.1, 0, 1.5, 80); seconds are
the CPU seconds of a 1-thread run (robust on a shared machine).

Study: sigma_s = 1, sigma_a = 0.01, g = 0, eta = 1 at theta_i = 0 and 45 deg, plane-of-incidence
bins of 0.5 from -16.25 to 16.25 (centres -16, ..., 16), strip width 0.5; at normal incidence
also annuli of 0.5 out to r = 16.5. Each estimator runs for a pilot of ``--pilot`` seconds; the
time to reach a 1% relative standard error in *every* bin is extrapolated with the 1/sqrt(N)
law: t_1% = t_pilot (max_bins rel. error / 0.01)^2 (batch-means errors over 64 batches; the max
over 65 bins of noisy error estimates makes this slightly pessimistic). ``--confirm`` then runs
the best estimator for that long and reports the errors actually reached. Target: <= 10 min on
2 cores.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time
import warnings

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

import numba  # noqa: E402
import numpy as np  # noqa: E402

from bssrdf_ref import Medium  # noqa: E402
from montecarlo import PlaneNEE, PlaneStrip, Radial, TallySpec, simulate  # noqa: E402
from montecarlo.kernel import launch_parameters  # noqa: E402
from montecarlo.rng import batch_states  # noqa: E402
import montecarlo as mc_here  # noqa: E402
from montecarlo.simulate import DEFAULTS  # noqa: E402
from montecarlo.variance import Splitting, off_vector  # noqa: E402

CASES = {
    "a": (Medium(sigma_s=1.0, sigma_a=0.01, g=0.0, eta=1.0), 2_000_000),
    "b": (Medium(sigma_s=10.0, sigma_a=0.01, g=0.9, eta=1.4), 64_000),
}
X_STUDY = (-16.25, 16.25, 65)


def _fmt(v):
    return f"{v:.3g}"


def throughput(repeat: int, scale: float) -> None:
    print("== throughput (scattering events/s; photons/s) ==")
    print(f"numba threads available: {numba.config.NUMBA_NUM_THREADS}; load average {os.getloadavg()}")
    specs = {"total only": TallySpec(), "default tallies": TallySpec.default()}
    simulate(CASES["a"][0], 0.0, 6400, 1, tallies=TallySpec(), progress=False)  # compile / load cache
    for case, (medium, photons) in CASES.items():
        photons = max(6400, int(photons * scale))
        for label, spec in specs.items():
            best = {1: None, 2: None}
            for _ in range(repeat):
                for th in (1, 2):
                    if th > numba.config.NUMBA_NUM_THREADS:
                        continue
                    r = simulate(medium, 0.0, photons, seed=1, tallies=spec, threads=th, progress=False)
                    if best[th] is None or r.stats["runtime_s"] < best[th].stats["runtime_s"]:
                        best[th] = r
            r1, r2 = best[1], best[2]
            line = (f"case ({case}) {label:15s} {photons} photons, {r1.stats['scatterings'] / photons:.0f} events/photon: "
                    f"1 thread {_fmt(r1.stats['events_per_s'])} ev/s {_fmt(r1.stats['photons_per_s'])} ph/s")
            if r2 is not None:
                line += (f" | 2 threads {_fmt(r2.stats['events_per_s'])} ev/s {_fmt(r2.stats['photons_per_s'])} ph/s"
                         f" | speed-up {r1.stats['runtime_s'] / r2.stats['runtime_s']:.2f}x")
                assert np.array_equal(r1.arrays["total/all"], r2.arrays["total/all"])
            print(line, flush=True)


def estimators(scale: float) -> None:
    """Figure of merit 1 / (relative variance x seconds): total and median over plane bins."""
    print("== estimator choices: FOM = 1/(rel. stderr^2 * s), higher is better ==")
    scenes = [("sigma_s=1 sigma_a=0.1 g=0.5 eta=1.4 theta=30", Medium(1.0, 0.1, 0.5, 1.4), 30.0, 400_000),
              ("sigma_s=1 sigma_a=0.01 g=0 eta=1 theta=0", Medium(1.0, 0.01), 0.0, 200_000),
              ("sigma_s=10 sigma_a=0.01 g=0.9 eta=1.4 theta=0", Medium(10.0, 0.01, 0.9, 1.4), 0.0, 20_000)]
    spec = TallySpec(plane_strip=PlaneStrip((-8.25, 8.25, 33), 0.5))
    for label, m, th, n in scenes:
        n = max(6400, int(n * scale))
        print(label, f"({n} photons each)")
        for absorption in ("implicit", "analog"):
            for boundary in ("split", "stochastic"):
                if m.eta == 1.0 and boundary == "stochastic":
                    continue  # identical at eta = 1 (R = 0)
                r = simulate(m, th, n, seed=2, tallies=spec, progress=False, absorption=absorption, boundary=boundary)
                t = r.stats["runtime_s"]
                tot, se = r.total()
                v, e = r.value("plane_strip")
                ok = v > 0
                fom_bins = 1.0 / ((e[ok] / v[ok]) ** 2 * t)
                print(f"  {absorption:8s} {boundary:10s} {t:6.2f} s  total {tot:.5f} ± {se:.5f}  "
                      f"FOM total {_fmt(1 / ((se / tot) ** 2 * t))}  FOM plane bins median {_fmt(np.median(fom_bins))} "
                      f"min {_fmt(fom_bins.min())}", flush=True)


def _study_runs(theta: float):
    m = Medium(1.0, 0.01)
    runs = []
    if theta == 0.0:
        runs.append(("radial annuli", TallySpec(radial=Radial((0.0, 16.5, 33))), None))
        runs.append(("radial annuli + splitting", TallySpec(radial=Radial((0.0, 16.5, 33))), Splitting()))
    runs.append(("analog strip w=0.5", TallySpec(plane_strip=PlaneStrip(X_STUDY, 0.5)), None))
    runs.append(("analog strip w=0.5 + splitting", TallySpec(plane_strip=PlaneStrip(X_STUDY, 0.5)), Splitting()))
    runs.append(("NEE strip w=0.5", TallySpec(plane_nee=PlaneNEE(X_STUDY, 0.5)), None))
    runs.append(("NEE strip w=0.5 + splitting", TallySpec(plane_nee=PlaneNEE(X_STUDY, 0.5)), Splitting()))
    if theta == 0.0:
        runs.append(("radial + NEE strip + splitting", TallySpec(radial=Radial((0.0, 16.5, 33)),
                                                                plane_nee=PlaneNEE(X_STUDY, 0.5)), Splitting()))
    return m, runs


def _worst(res):
    """Largest relative standard error over the bins of all spatial tallies of the run."""
    worst = 0.0
    for name in res.tallies.active():
        v, e = res.value(name)
        rel = np.where(v > 0, e / np.where(v > 0, v, 1), np.inf)
        worst = max(worst, float(rel.max()))
    return worst, name


def study(pilot: float, confirm: bool, threads: int | None, thetas=(0.0, 45.0)) -> None:
    print(f"== time to 1% relative standard error in every bin out to |x| = 16 (pilot {pilot:.0f} s each, "
          f"{threads or numba.config.NUMBA_NUM_THREADS} threads; load average {os.getloadavg()}) ==")
    for theta in thetas:
        m, runs = _study_runs(theta)
        best = None
        for label, spec, split in runs:
            # size the pilot: probes growing 4x until one takes pilot/4, then scale to ~pilot seconds
            n = 6400
            while True:
                probe = simulate(m, theta, n, seed=3, tallies=spec, progress=False, variance=split, threads=threads)
                if probe.stats["runtime_s"] >= pilot / 4 or n > 10**9:
                    break
                n *= 4
            n = int(n * pilot / max(probe.stats["runtime_s"], 1e-3))
            n = max(6400, n - n % 64)
            r = simulate(m, theta, n, seed=4, tallies=spec, progress=False, variance=split, threads=threads)
            worst, _ = _worst(r)
            t = r.stats["runtime_s"]
            t1 = t * (worst / 0.01) ** 2 if math.isfinite(worst) else math.inf
            print(f"theta_i={theta:4.0f}  {label:32s} {n:>10d} photons {t:6.1f} s  worst rel. err {worst:.4f}"
                  f"  -> 1% in {t1:8.0f} s ({t1 / 60:.1f} min), {r.photons * (worst / 0.01) ** 2:.3g} photons",
                  flush=True)
            if best is None or t1 < best[0]:
                best = (t1, label, spec, split, r.photons * (worst / 0.01) ** 2)
        t1, label, spec, split, n1 = best
        print(f"theta_i={theta:4.0f}  best: {label}, extrapolated {t1:.0f} s", flush=True)
        if confirm and math.isfinite(n1):
            n = int(n1 * 1.1)
            n -= n % 64
            r = simulate(m, theta, n, seed=5, tallies=spec, progress=True, variance=split, threads=threads)
            worst, _ = _worst(r)
            print(f"theta_i={theta:4.0f}  confirmed: {label}, {n} photons in {r.stats['runtime_s']:.0f} s, "
                  f"worst rel. err {worst:.4f}", flush=True)


X_TALLY = (-16.25, 16.25, 65)
TALLIES = {
    "total only": TallySpec(),
    "strip": TallySpec(plane_strip=PlaneStrip(X_TALLY, 0.5)),
    "NEE per-bin": TallySpec(plane_nee=PlaneNEE(X_TALLY, 0.5, method="per-bin")),
    "NEE mixture": TallySpec(plane_nee=PlaneNEE(X_TALLY, 0.5)),
}
FOM_SCENES = [  # (sigma_s, sigma_a, g, eta, theta_i), photons for the NEE runs
    ((1.0, 0.01, 0.0, 1.0, 45.0), 100_000),
    ((1.0, 0.1, 0.0, 1.0, 45.0), 200_000),
    ((1.0, 1.0, 0.0, 1.0, 45.0), 400_000),
    ((10.0, 0.1, 0.9, 1.0, 0.0), 30_000),
    ((1.0, 0.1, 0.0, 1.5, 80.0), 200_000),
]


def _timed(*args, **kw):
    """simulate(...) and the process CPU seconds it took."""
    c0 = time.process_time()
    r = simulate(*args, progress=False, **kw)
    return r, time.process_time() - c0


def tally_speed(repeat: int, scale: float) -> None:
    print("== plane tallies: events/s, sigma_s=1 sigma_a=0.01 g=0 eta=1 theta_i=45 ==")
    print(f"numba threads available: {numba.config.NUMBA_NUM_THREADS}; load average {os.getloadavg()}")
    m = Medium(1.0, 0.01)
    n = max(6400, int(300_000 * scale))
    for spec in TALLIES.values():
        simulate(m, 45.0, 6400, 1, tallies=spec, progress=False)
    best: dict = {}
    for _ in range(repeat):
        for label, spec in TALLIES.items():
            for th in (1, 2):
                r, cpu = _timed(m, 45.0, n, 1, tallies=spec, threads=th)
                t = r.stats["runtime_s"]
                if (label, th) not in best or t < best[(label, th)][0]:
                    best[(label, th)] = (t, cpu, r.stats["scatterings"])
    strip = {th: best[("strip", th)][0] for th in (1, 2)}
    for label in TALLIES:
        line = f"  {label:12s}"
        for th in (1, 2):
            t, cpu, ev = best[(label, th)]
            line += f" | {th} thr {ev / t:9.3g} ev/s ({strip[th] / t:4.0%} of strip) cpu/wall {cpu / t:4.2f}"
        line += f" | speed-up {best[(label, 1)][0] / best[(label, 2)][0]:4.2f}x"
        print(line, flush=True)
    print(f"  kernel alone (trace_batches, 64 batches of {n // 64} photons; load average {os.getloadavg()}):")
    p = launch_parameters(m, 45.0, absorption=DEFAULTS["absorption"], boundary=DEFAULTS["boundary"],
                          w_min=DEFAULTS["w_min"], roulette_survival=DEFAULTS["roulette_survival"],
                          max_events=DEFAULTS["max_events"])
    states = batch_states(2, 64)
    counts = np.full(64, n // 64, dtype=np.int64)
    for label in ("strip", "NEE per-bin", "NEE mixture"):
        spec = TALLIES[label]
        wall = {1: math.inf, 2: math.inf}
        for _ in range(repeat):
            for th in (1, 2):
                numba.set_num_threads(th)
                t0 = time.perf_counter()
                _trace_kernel(mc_here, p, spec, off_vector(), states, counts)
                wall[th] = min(wall[th], time.perf_counter() - t0)
        numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)
        print(f"    {label:12s} 1 thr {wall[1]:6.2f} s  2 thr {wall[2]:6.2f} s  speed-up {wall[1] / wall[2]:4.2f}x",
              flush=True)


def _fom(res, name):
    """Median FOM of the far bins (|x| in [8, 16]) and of all bins; empty bins count as 0."""
    v, e = res.value(name)
    x = res.plane_profile(tally=name)[0]
    t = res.stats["cpu_s"]
    fom = np.where(v > 0, v * v / np.maximum(e * e, 1e-300) / t, 0.0)
    far = (np.abs(x) >= 8) & (np.abs(x) <= 16)
    return float(np.median(fom[far])), float(np.median(fom))


def tally_fom(scale: float) -> None:
    print(f"== plane tallies: FOM = 1/(CPU s x rel. variance), median over bins, 1 thread; "
          f"load average {os.getloadavg()} ==")
    print(f"  {'scene (ss, sa, g, eta, theta)':32s} {'tally':12s} {'split':5s} {'photons':>8s} {'cpu s':>6s} "
          f"{'ev/s':>8s} {'FOM far':>9s} {'FOM all':>9s}")
    for (ss, sa, g, eta, th), n in FOM_SCENES:
        m = Medium(ss, sa, g, eta)
        for split in (False, True):
            for label in ("strip", "NEE per-bin", "NEE mixture"):
                spec = TALLIES[label]
                k = max(3200, int(n * scale * (4 if label == "strip" else 1) / (4 if split else 1)))
                r, cpu = _timed(m, th, k, 7, tallies=spec, threads=1, variance="splitting" if split else None)
                r.stats["cpu_s"] = cpu
                far, every = _fom(r, spec.active()[0])
                print(f"  {str((ss, sa, g, eta, th)):32s} {label:12s} {'yes' if split else 'no':5s} {k:8d} {cpu:6.2f} "
                      f"{r.stats['scatterings'] / cpu:8.3g} {far:9.3g} {every:9.3g}", flush=True)


def _kernel_vectors(mc, medium, theta, spec, split):
    """(p, tg, wp) of package ``mc`` (this code or an older copy of it) for a kernel-alone run."""
    p = mc.kernel.launch_parameters(medium, theta, absorption=DEFAULTS["absorption"], boundary=DEFAULTS["boundary"],
                                    w_min=DEFAULTS["w_min"], roulette_survival=DEFAULTS["roulette_survival"],
                                    max_events=DEFAULTS["max_events"])
    sim = sys.modules[mc.__name__ + ".simulate"]  # the module (the package's ``simulate`` is the function)
    if hasattr(sim, "window_parameters"):  # before montecarlo.variance
        wp = sim.window_parameters(sim.Splitting().resolve(medium, spec) if split else None)
    else:
        wp = mc.variance.Splitting().windows(medium, spec).vector() if split else mc.variance.off_vector()
    return p, wp


def _trace_kernel(mc, p, spec, wp, states, counts):
    """``trace_batches`` of package ``mc`` on the half-space, in its API: (p, gv, tally vector, wp, ...)
    since geometries and the flat tally buffer, (p, tally geometry, wp, ...) before."""
    if hasattr(spec, "layout"):
        layout = spec.layout()
        gv = sys.modules[mc.__name__ + ".geometry"].geometry_vector(None, 1.0)
        return mc.batches.trace_batches(p, gv, layout.vector, wp, states, counts, layout.shapes)
    return mc.batches.trace_batches(p, spec.geometry(), wp, states, counts, spec.shapes())


def against(path: str, repeat: int, scale: float) -> None:
    """Kernel-alone events/s of this code against the package copy at ``path`` (module docstring)."""
    import importlib

    path = os.path.abspath(path)
    sys.path.insert(0, os.path.dirname(path))
    base = importlib.import_module(os.path.basename(path))
    for sub in ("kernel", "simulate", "batches", "tallies", "rng"):
        importlib.import_module(f"{base.__name__}.{sub}")
    import montecarlo as here

    for sub in ("kernel", "simulate", "variance"):
        importlib.import_module(f"montecarlo.{sub}")
    m = Medium(1.0, 0.01)
    theta = 45.0
    n = max(64 * 50, int(64_000 * scale)) // 64 * 64
    grid = (-16.25, 16.25, 65)
    cases = [("total only", lambda t: t.TallySpec(), False), ("NEE mixture", lambda t: t.TallySpec(
        plane_nee=t.PlaneNEE(grid, 0.5)), False), ("NEE mixture + splitting", lambda t: t.TallySpec(
            plane_nee=t.PlaneNEE(grid, 0.5)), True)]
    th = min(2, numba.config.NUMBA_NUM_THREADS)
    print(f"== kernel alone: this code against {path} (64 batches of {n // 64} photons, {th} threads, alternated, "
          f"best of {repeat}; load average {os.getloadavg()}) ==")
    for label, make, split in cases:
        best = {}
        cpu = {}  # process CPU seconds: on a machine shared with other work, steadier than the wall clock
        events = {}
        for rep in range(repeat + 1):  # the first pass compiles or loads the caches
            pair = (("base", base), ("here", here))
            for name, mc in (pair if rep % 2 else pair[::-1]):  # each goes first every other time
                spec = make(mc.tallies)
                p, wp = _kernel_vectors(mc, m, theta, spec, split)
                states = mc.rng.batch_states(2, 64)
                counts = np.full(64, n // 64, dtype=np.int64)
                numba.set_num_threads(th)
                t0, c0 = time.perf_counter(), time.process_time()
                diag, _ = _trace_kernel(mc, p, spec, wp, states, counts)
                t, c = time.perf_counter() - t0, time.process_time() - c0
                events[name] = float(diag[:, mc.kernel.D_SCATTERINGS].sum())
                if rep > 0:
                    best[name] = min(best.get(name, math.inf), t)
                    cpu[name] = min(cpu.get(name, math.inf), c)
        same = "same events" if events["base"] == events["here"] else "EVENTS DIFFER"
        print(f"  {label:26s} base {events['base'] / best['base']:9.3g} ev/s  here {events['here'] / best['here']:9.3g}"
              f" ev/s  ratio here/base {best['base'] / best['here']:5.3f}, of CPU time {cpu['base'] / cpu['here']:5.3f}"
              f"  ({same})", flush=True)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--estimators", action="store_true")
    ap.add_argument("--study", action="store_true")
    ap.add_argument("--tally", action="store_true", help="plane tallies: speed, threads, FOM table")
    ap.add_argument("--all", action="store_true")
    ap.add_argument("--against", metavar="DIR", help="kernel events/s against the montecarlo copy in DIR")
    ap.add_argument("--repeat", type=int, default=2, help="throughput repeats, best kept (2)")
    ap.add_argument("--scale", type=float, default=1.0, help="scale the photon counts (1.0)")
    ap.add_argument("--pilot", type=float, default=20.0, help="seconds per study pilot run (20)")
    ap.add_argument("--confirm", action="store_true", help="run the best study estimator to 1%%")
    ap.add_argument("--threads", type=int, default=None, help="threads for the study (default all)")
    ap.add_argument("--theta", type=float, action="append", help="study only these incidence angles (0 and 45)")
    a = ap.parse_args(argv)
    warnings.simplefilter("ignore")
    t0 = time.time()
    if a.against:
        against(a.against, a.repeat, a.scale)
    elif a.all or not (a.estimators or a.study or a.tally):
        throughput(a.repeat, a.scale)
    if a.all or a.tally:
        tally_speed(a.repeat, a.scale)
        tally_fom(a.scale)
    if a.all or a.estimators:
        estimators(a.scale)
    if a.all or a.study:
        study(a.pilot, a.confirm, a.threads, tuple(a.theta) if a.theta else (0.0, 45.0))
    print(f"(benchmark wall time {time.time() - t0:.0f} s)")


if __name__ == "__main__":
    main()
