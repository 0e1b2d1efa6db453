"""``simulate``: split the photons into batches, trace them in parallel, reduce in a fixed order.

Batches, rounds and streams (DESIGN §3). A run is one or more rounds; each round's photons are
split into ``batches`` (>= 32) batches of nearly equal size (the first ``photons % batches`` get
one more). Batch ``b`` of round ``k`` is a pure function of (medium, θi, tally spec, estimator
options, its stream state from :func:`montecarlo.rng.batch_states` (seed, b, k), its photon
count). All batches of a round run in one parallel call (numba ``prange``, in a worker thread
so that progress, a time limit and Ctrl-C are served within a fraction of a second), and each
batch's sums are added to that batch's running sums in round order, so a seed gives
bit-identical results at any thread count. A run with a :class:`~montecarlo.precision.Target`
decides after each whole round whether to stop and how many photons the next round gets.

Standard errors are batch means over the batches' sums of all rounds (the ratio estimator of
:func:`montecarlo.precision.batch_means`); every spatial bin, and every bin of exit direction by
position, also records the heavy-tail diagnostic of :func:`montecarlo.precision.heavy_tail`.

Estimator defaults (measured with ``benchmarks/bench_tracer.py --estimators``, figure of merit
FOM = 1 / (relative variance x seconds), 2 cores): **analog absorption** and **stochastic
reflection** at the boundary. Against implicit capture + roulette with Fresnel weight splitting
they gave 2-6x the FOM of the total and 2.5-5x the median FOM of the plane-of-incidence bins, in
(σs, σa, g, η, θi) = (1, 0.1, 0.5, 1.4, 30°), (1, 0.01, 0, 1, 0°) and (10, 0.01, 0.9, 1.4, 0°):
implicit capture keeps every photon walking until roulette, which in a half-space costs more
time than its smaller variance saves, and boundary splitting spawns many light reflected photons.
The other choices remain available and agree within their errors
(tests/montecarlo/test_estimators.py).
"""

from __future__ import annotations

import math
import signal
import sys
import threading
import time
import warnings
from dataclasses import dataclass

import numba
import numpy as np

import bssrdf_ref
from bssrdf_ref.geometry import as_geometry
from bssrdf_ref.medium import Medium
from bssrdf_ref.validation import check_theta_i

from . import kernel, variance as _variance
from .geometry import geometry_vector
from .kernel import D_ABSORBED, D_BOUNDARY, D_CUT_OFF, D_ESCAPED, D_MAX_EVENTS, D_N_CUT, D_PHOTONS, D_ROULETTE, \
    D_SCATTERINGS, D_SIZE, D_SPECULAR, D_TRACKS, D_TRANSMITTED, D_UNSCATTERED_R, D_UNSCATTERED_T, launch_parameters
from .batches import new_raw as _new_raw, run_kernel as _run_kernel, trace_batches
from .compiled import warm_up
from .precision import (NoBinsCounted, Target, batch_means, counted_sides, floor_out_of_reach, heavy_tail,
                        is_flagged, is_spatial, next_round, relative_error, target_status, target_tallies)
from .result import BATCH_PHOTONS, Result, energy_names
from .rng import batch_states
from .tallies import TallySpec, split_name

__all__ = ["simulate", "RunPlan", "plan_run", "FixedBudget", "TargetRule", "TargetNotMet", "CutoffWarning",
           "trace_batches", "kernel_hash", "DEFAULTS", "FIRST_ROUND_PER_BATCH"]

#: estimator options and their defaults
DEFAULTS = {
    "absorption": "analog",
    "boundary": "stochastic",
    "batches": 64,
    "max_events": 1_000_000,
    "w_min": 1e-4,
    "roulette_survival": 0.1,
}

#: photons per batch of a target run's first round when no photon count is given
FIRST_ROUND_PER_BATCH = 1024

_ENERGY_INDEX = {"escaped": D_ESCAPED, "absorbed": D_ABSORBED, "cut_off": D_CUT_OFF, "specular": D_SPECULAR,
                 "roulette": D_ROULETTE, "transmitted": D_TRANSMITTED, "unscattered_transmitted": D_UNSCATTERED_T,
                 "unscattered_reflected": D_UNSCATTERED_R, "unscattered": D_UNSCATTERED_R}


class CutoffWarning(UserWarning):
    """The event cap cut off a weight that is not negligible (> 1e-4 or > the total's standard error)."""


def kernel_hash() -> str:
    """First 16 hex digits of the SHA-256 of the tracer's kernel sources (:func:`montecarlo.kernel.kernel_modules`)."""
    return kernel.sources_digest()[:16]


def _check_int(name, v, lo, hi=None):
    if isinstance(v, bool) or not isinstance(v, (int, np.integer)) and not (isinstance(v, float) and v.is_integer()):
        raise ValueError(f"{name} must be an integer >= {lo}; got {v!r}")
    v = int(v)
    if v < lo or (hi is not None and v > hi):
        rng = f"in [{lo}, {hi}]" if hi is not None else f">= {lo}"
        raise ValueError(f"{name} must be an integer {rng}; got {v}")
    return v


# ---- the run plan: every input validated, the kernel's vectors packed -----------------------------
@dataclass(frozen=True)
class RunPlan:
    """A validated run: what :func:`simulate` traces, before anything is traced.

    ``photons`` is the fixed budget (or a target run's first round); ``options`` is what the run
    records (estimators, event cap, batches, ``variance`` record, target); ``geometry`` the body
    (:mod:`bssrdf_ref.geometry`); ``p``, ``gv``, ``layout``, ``wp`` the kernel's launch and
    geometry vectors, the tallies' place in its buffer (:class:`~montecarlo.tallies.TallyLayout`,
    on every face of the geometry) and the (first round's) window vector; ``technique`` the
    variance configuration and ``windows`` its first round's weight windows (None when off).
    """

    medium: Medium
    theta_i: float
    photons: int
    seed: int
    tallies: TallySpec
    threads: int
    target: Target | None
    options: dict
    p: np.ndarray
    gv: np.ndarray
    layout: object
    wp: np.ndarray
    geometry: object = None
    technique: object = None
    windows: object = None

    @property
    def batches(self) -> int:
        return self.options["batches"]

    @property
    def tg(self) -> np.ndarray:
        """The kernel's tally vector."""
        return self.layout.vector

    @property
    def names(self) -> list[str]:
        """The tallies of the run, per face ``total`` first (:func:`montecarlo.tallies.tally_name`)."""
        return list(self.layout.shapes)


def _estimator_options(absorption, boundary, batches, max_events, w_min, roulette_survival, photons) -> dict:
    if absorption not in ("implicit", "analog"):
        raise ValueError(f"absorption must be 'implicit' or 'analog'; got {absorption!r}")
    if boundary not in ("split", "stochastic"):
        raise ValueError(f"boundary must be 'split' or 'stochastic'; got {boundary!r}")
    batches = _check_int("batches", batches, 32)
    if photons < batches:
        raise ValueError(f"photons must be >= batches ({batches}); got {photons}")
    max_events = _check_int("max_events", max_events, 1)
    w_min = float(w_min)
    if not (math.isfinite(w_min) and 0.0 < w_min < 1.0):
        raise ValueError(f"w_min must be in (0, 1); got {w_min}")
    rs = float(roulette_survival)
    if not (math.isfinite(rs) and 0.0 < rs < 1.0):
        raise ValueError(f"roulette_survival must be in (0, 1); got {rs}")
    return {"absorption": absorption, "boundary": boundary, "batches": batches, "max_events": max_events,
            "w_min": w_min, "roulette_survival": rs}


def _check_distant_light(geometry, theta_i: float, medium: Medium) -> None:
    """``ValueError`` in one line for a lit sphere (:class:`bssrdf_ref.geometry.Sphere` with the
    distant light) at θi != 0 (the light's direction defines P, so θi is 0 by construction) or with
    η < 1 (part of its light would reflect totally on entry, which its launch does not handle)."""
    if not getattr(geometry, "lit", False):
        return
    if theta_i != 0.0:
        raise ValueError(f"theta_i must be 0 for a {geometry.describe()} (the light travels -z onto P, and each "
                         f"point of the lit half has its own incidence); got {theta_i:g}")
    if medium.eta < 1.0:
        raise ValueError(f"eta must be >= 1 for a {geometry.describe()} (its entry does not handle total "
                         f"reflection); got {medium.eta:g}")


def plan_run(medium: Medium, theta_i: float, photons: int | None, seed: int, tallies: TallySpec | None = None,
             threads: int | None = None, *, batches: int = DEFAULTS["batches"],
             absorption: str = DEFAULTS["absorption"], boundary: str = DEFAULTS["boundary"],
             max_events: int = DEFAULTS["max_events"], w_min: float = DEFAULTS["w_min"],
             roulette_survival: float = DEFAULTS["roulette_survival"], variance=None,
             target: Target | None = None, geometry=None) -> RunPlan:
    """Validate the inputs of :func:`simulate` (same parameters) into a :class:`RunPlan`;
    ``ValueError`` naming the first bad one."""
    if not isinstance(medium, Medium):
        raise ValueError(f"medium must be a bssrdf_ref.Medium; got {type(medium).__name__}")
    theta_i = check_theta_i(theta_i)
    geometry = as_geometry(geometry)
    _check_distant_light(geometry, theta_i, medium)
    if target is not None and not isinstance(target, Target):
        raise ValueError(f"target must be a montecarlo.Target or None; got {type(target).__name__}")
    if photons is None:
        if target is None:
            raise ValueError("photons must be an integer >= batches (it may be left out only with a target)")
        photons = FIRST_ROUND_PER_BATCH * _check_int("batches", batches, 32)
    photons = _check_int("photons", photons, 1)
    seed = _check_int("seed", seed, 0)
    tallies = TallySpec.default(geometry) if tallies is None else tallies
    if not isinstance(tallies, TallySpec):
        raise ValueError(f"tallies must be a TallySpec; got {type(tallies).__name__}")
    tallies.check_geometry(geometry)
    if target is not None and not any(is_spatial(t) for t in tallies.active()):
        raise ValueError("a target needs a spatial tally (plane_nee, plane_strip, plane_sector, radial or map2d); "
                         f"this run tallies {', '.join(tallies.active()) or 'only the total'}")
    opts = _estimator_options(absorption, boundary, batches, max_events, w_min, roulette_survival, photons)
    cfg, opts["variance"], ww = _variance.setup(variance, medium, tallies, theta_i, geometry)
    if target is not None:
        opts["target"] = target.inputs()
    n_threads_max = numba.config.NUMBA_NUM_THREADS
    threads = n_threads_max if threads is None else _check_int("threads", threads, 1, n_threads_max)
    p = launch_parameters(medium, theta_i, absorption=opts["absorption"], boundary=opts["boundary"],
                          w_min=opts["w_min"], roulette_survival=opts["roulette_survival"],
                          max_events=opts["max_events"])
    return RunPlan(medium=medium, theta_i=theta_i, photons=photons, seed=seed, tallies=tallies, threads=threads,
                   target=target, options=opts, p=p, gv=geometry_vector(geometry, medium.eta, tallies.nee_lateral()),
                   layout=tallies.layout(geometry.sides),
                   wp=_variance.off_vector() if cfg is None else _variance.kernel_vector(cfg, cfg.resolve(medium, tallies, geometry),
                                                                                         ww),
                   geometry=geometry, technique=cfg, windows=ww)


# ---- stop rules ---------------------------------------------------------------------------------
class FixedBudget:
    """Stop rule of a run of fixed photons: one round of ``photons``, or the rounds ``sizes``
    (summing to ``photons``) that a technique with pilot rounds asks for."""

    time_limit = None

    def __init__(self, photons: int, sizes=None):
        self.photons = photons
        self.sizes = [photons] if sizes is None else [int(n) for n in sizes]
        if sum(self.sizes) != photons:
            raise ValueError(f"round sizes must sum to photons ({photons}); got {self.sizes}")
        self.first = self.sizes[0]

    def observe(self, plan: RunPlan, sums: dict, n_b: np.ndarray) -> None:
        """Nothing to look at: the budget does not depend on the tallies."""

    def decide(self, done: int) -> tuple[str | None, int]:
        """(why the run stops or None, photons of the next round)."""
        k = next((i for i in range(len(self.sizes)) if sum(self.sizes[:i + 1]) > done), None)
        return ("budget", 0) if k is None else (None, self.sizes[k])

    def postfix(self) -> str | None:
        return None

    def stats(self, stopped_by) -> dict | None:
        return None

    def warn_unmet(self, stopped_by) -> None:
        """A budget has no target to miss."""


class TargetNotMet(UserWarning):
    """A target run stopped (time limit, photon cap) before its target: the message names what
    was not met (the counted bins, the total, or both)."""


class TargetRule:
    """Stop rule of a target run (:mod:`montecarlo.precision`): after each whole round, stop when
    the target is met (the counted bins and, with ``total_error`` and ``max_flagged``, the total
    and the flags) or the photon cap
    is reached, else size the next round from the error reached farthest from its target; its
    time limit is served by the round loop with Ctrl-C. The first ``pilot_rounds`` rounds (those
    a technique learns its windows from) all get the first round's photons."""

    def __init__(self, target: Target, first: int, pilot_rounds: int = 1):
        self.target = target
        self.time_limit = target.time_limit
        self.status = None
        self.first = first
        self.pilot_rounds = pilot_rounds
        self._decided = 0

    def observe(self, plan: RunPlan, sums: dict, n_b: np.ndarray) -> None:
        """The target's status; :class:`~montecarlo.precision.NoBinsCounted` when no bin can ever
        count (the floor above every bin the target would count)."""
        values = _target_values(plan, sums, n_b)
        sides = counted_sides(self.target, plan.tallies, values)
        values = {t: v for t, v in values.items() if split_name(t)[1] in sides}
        self.status = target_status(self.target, plan.tallies, values, total=_worst_total(plan, sums, n_b, sides))
        why = floor_out_of_reach(self.target, plan.tallies, values) if self.status.counted == 0 else None
        if why:
            raise NoBinsCounted(why, self.target.floor, max(float(np.max(v[0])) for v in values.values()))

    def decide(self, done: int) -> tuple[str | None, int]:
        self._decided += 1
        if self.status.is_met(self.target):
            return "target", 0
        if self._decided < self.pilot_rounds:
            n = min(self.first, self.target.max_photons - done)
            return ("max_photons", 0) if n < 1 else (None, n)
        n = next_round(done, self.status.sizing_ratio(self.target), self.target)
        return ("max_photons", 0) if n < 1 else (None, n)

    def postfix(self) -> str | None:
        s, t = self.status, self.target
        total = "" if t.total_error is None else f"; total {s.total_reached:.2%} -> {t.total_error:.2%}"
        allowed = t.flags_allowed(s.counted)
        flags = f"{s.flagged} flagged" + ("" if allowed is None else f" -> <= {allowed}")
        return f"worst {s.reached:.2%} ({flags}) -> target {t.error:.2%}{total}"

    def warn_unmet(self, stopped_by) -> None:
        """:class:`TargetNotMet` when the run stopped (time limit, photon cap) before its target."""
        if stopped_by in ("time_limit", "max_photons") and not self.status.is_met(self.target):
            why = "the time limit" if stopped_by == "time_limit" else "the photon cap"
            unmet = "; ".join(self.status.unmet(self.target))
            warnings.warn(f"{why} stopped the run before its target: not met: {unmet}", TargetNotMet, stacklevel=3)

    def stats(self, stopped_by) -> dict:
        """``stats["target"]``: the error reached, whether it was met, and what stopped the run."""
        def finite(v):
            return v if math.isfinite(v) else None

        s, t = self.status, self.target
        return {**t.inputs(), "time_limit": t.time_limit, "error_reached": finite(s.reached),
                "error_unflagged": finite(s.unflagged), "bins_counted": s.counted, "bins_met": s.met,
                "bins_flagged": s.flagged, "total_reached": finite(s.total_reached), "met": s.is_met(t),
                "stopped_by": stopped_by}


def _worst_total(plan: RunPlan, sums, n_b, sides) -> tuple[float, float]:
    """(value, stderr) of the total, all orders, of the face whose relative error is the largest
    among the faces of ``sides`` (the reflectance; on a slab also the transmittance where the
    target counts a bin of the bottom face, :func:`~montecarlo.precision.counted_sides`)."""
    out = None
    for t in plan.names:
        tally, side = split_name(t)
        if tally == "total" and (side == "reflect" or side in sides):
            m, se = (float(v) for v in batch_means(sums[t].sum(axis=1), n_b))
            if out is None or relative_error(m, se) > relative_error(*out):
                out = (m, se)
    return out


def _target_values(plan: RunPlan, sums, n_b):
    """(value, stderr, heavy-tail flag) of the ``all`` view of each tally a target counts."""
    areas = plan.tallies.areas(plan.geometry)
    out = {}
    for t in target_tallies(plan.names):
        s = sums[t].sum(axis=1)  # all orders
        m, se = batch_means(s, n_b)
        out[t] = (m / areas[t], se / areas[t], heavy_tail(s, n_b)[2])
    return out


# ---- the round loop -----------------------------------------------------------------------------
class _Interrupt:
    """SIGINT -> a flag (main thread only); restores the old handler. A second Ctrl-C aborts."""

    def __init__(self):
        self.hit = False
        self._old = None

    def __enter__(self):
        if threading.current_thread() is threading.main_thread():
            self._old = signal.signal(signal.SIGINT, self._handler)
        return self

    def _handler(self, signum, frame):
        if self.hit:  # a second Ctrl-C aborts for real
            raise KeyboardInterrupt
        self.hit = True

    def __exit__(self, *exc):
        if self._old is not None:
            signal.signal(signal.SIGINT, self._old)
        return False


class _LocalRound:
    """One round of batches on local numba threads, in a worker thread, so that the calling
    thread stays free to show progress, to honour a time limit and to stop on Ctrl-C within a
    fraction of a second (the kernels poll ``ctl[0]`` before every photon)."""

    def __init__(self, threads: int):
        self.threads = threads

    def describe(self) -> dict:
        return {"threads": self.threads}

    def run(self, p, gv, tg, wp, states, n_photons, shapes, should_stop, on_progress):
        ctl = np.zeros(1 + len(states), dtype=np.int64)
        out: dict = {}

        def work():
            try:
                numba.set_num_threads(self.threads)  # per thread in numba
                out["result"] = _run_kernel(p, gv, tg, wp, states, n_photons, shapes, ctl)
            except BaseException as exc:  # re-raised in the calling thread
                out["error"] = exc

        worker = threading.Thread(target=work, name="montecarlo-round", daemon=True)
        worker.start()
        stopped = False
        try:
            while worker.is_alive():
                worker.join(0.05)
                on_progress(int(ctl[1:].sum()))
                if not stopped and should_stop():
                    ctl[0] = 1
                    stopped = True
        except BaseException:
            ctl[0] = 1
            worker.join()
            raise
        if "error" in out:
            raise out["error"]
        on_progress(int(ctl[1:].sum()))
        return out["result"]


class _Progress:
    """A tqdm bar on stderr (photons; a stop rule's postfix) when ``show`` and stderr is a terminal."""

    def __init__(self, show: bool, total: int):
        self.bar = None
        self.before = 0  # photons of the finished rounds
        if show and sys.stderr.isatty():
            from tqdm import tqdm

            self.bar = tqdm(total=total, unit="photon", unit_scale=True, desc="trace", leave=False)

    def photons(self, n: int) -> None:
        if self.bar is not None:
            self.bar.update(self.before + n - self.bar.n)

    def round_done(self, photons: int, postfix: str | None) -> None:
        self.before += photons
        if self.bar is not None and postfix is not None:
            self.bar.set_postfix_str(postfix, refresh=True)

    def next_round(self, photons: int) -> None:
        if self.bar is not None:
            self.bar.total = self.before + photons
            self.bar.refresh()

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


@dataclass
class _Rounds:
    """What the round loop leaves: per-batch sums over all rounds, diagnostics, photons per round."""

    sums: dict
    diag: np.ndarray
    rounds: list
    stopped_by: str | None
    runtime: float
    windows: list = None


def _split(photons: int, batches: int) -> np.ndarray:
    """Photons per batch: nearly equal, the first ``photons % batches`` get one more."""
    n_b = np.full(batches, photons // batches, dtype=np.int64)
    n_b[: photons % batches] += 1
    return n_b


def run_rounds(plan: RunPlan, runner, rule, progress: _Progress, after_round=()) -> _Rounds:
    """Trace rounds until ``rule`` stops the run, Ctrl-C, or the rule's time limit.

    Round k's batches run on ``runner`` with the streams of :func:`montecarlo.rng.batch_states`
    (seed, b, k), and their sums are added to each batch's running sums in round order, so the
    same seed gives the same sums at any thread or worker count. After each whole round the rule
    sees the sums (``observe``), then every ``after_round(k, sums, n_b, imp)`` hook runs (``n_b``:
    the photons per batch so far; ``imp``: the round's importance tally per batch, or None); a hook that returns a window vector
    sets the windows of the following rounds (:mod:`montecarlo.variance`). Ctrl-C, a cluster that
    lost its workers and the time limit are checked next (one place for every rule), then the
    rule decides. The rule's ``first`` is the first round's photons.
    """
    B = plan.batches
    shapes = plan.layout.shapes
    sums = _new_raw(B, shapes)  # per batch, per order class, over all rounds
    diag = np.zeros((B, D_SIZE))
    rounds: list[int] = []
    stopped_by = None
    n_round = rule.first
    wp = plan.wp
    t0 = time.perf_counter()
    with _Interrupt() as intr:
        def should_stop():
            return intr.hit or (rule.time_limit is not None and time.perf_counter() - t0 >= rule.time_limit)

        while True:
            states = batch_states(plan.seed, B, len(rounds))
            d, raw = runner.run(plan.p, plan.gv, plan.tg, wp, states, _split(n_round, B), _variance.shapes(shapes, wp),
                                should_stop, progress.photons)
            for t in plan.names:  # per batch, in round order: the same sums at any thread count
                sums[t] += raw[t]
            diag += d
            rounds.append(int(d[:, D_PHOTONS].sum()))
            rule.observe(plan, sums, diag[:, D_PHOTONS])
            progress.round_done(rounds[-1], rule.postfix())
            for hook in after_round:
                new = hook(len(rounds) - 1, sums, diag[:, D_PHOTONS], raw.get("window"))
                if new is not None:
                    wp = new
            if intr.hit:
                stopped_by = "interrupt"
                break
            if getattr(runner, "lost", None):  # a cluster left with no worker (montecarlo.distributed)
                stopped_by = "workers_lost"
                break
            if should_stop():  # a round cut short: the rule's stats still say where it got
                stopped_by = "time_limit"
                break
            stopped_by, n_round = rule.decide(int(sum(rounds)))
            if stopped_by is not None:
                break
            progress.next_round(n_round)
    return _Rounds(sums, diag, rounds, stopped_by, time.perf_counter() - t0,
                   _windows_used(plan, after_round, len(rounds)))


def _windows_used(plan: RunPlan, after_round, n_rounds: int) -> list:
    """[(rounds, WeightWindows)] the run's rounds ran with ([] when off)."""
    for hook in after_round:
        if hasattr(hook, "used"):
            return hook.used()
    return [] if plan.windows is None else [(list(range(n_rounds)), plan.windows)]


# ---- the reduction ------------------------------------------------------------------------------
def reduce_rounds(plan: RunPlan, done: _Rounds) -> dict:
    """The run's arrays from the per-batch sums: per tally and order view the batch-means value
    and standard error (per unit area), the heavy-tail diagnostic of the spatial bins, the energy
    balance, the bin edges, and the per-batch sums of the ``all`` view of the total and of the
    tallies a target counts (:func:`~montecarlo.precision.target_tallies`) with the photons per
    batch, from which the errors and flags can be computed again (:meth:`Result.batch_sums`)."""
    tallies = plan.tallies
    n_b = done.diag[:, D_PHOTONS]
    W = tallies.view_weights()
    views = tallies.views()
    areas = tallies.areas(plan.geometry)
    arrays: dict[str, np.ndarray] = {BATCH_PHOTONS: np.asarray(n_b, dtype=np.int64)}
    kept = [t for t in plan.names if split_name(t)[0] == "total"] + target_tallies(plan.names)
    for t in plan.names:
        by_view = np.einsum("vc,bc...->bv...", W, done.sums[t])
        if t in kept:
            arrays[f"{t}/all/batch_sums"] = np.asarray(by_view[:, views.index("all")], dtype=np.float64)
        for j, v in enumerate(views):
            val, se = batch_means(by_view[:, j], n_b)
            arrays[f"{t}/{v}"] = np.asarray(val / areas[t], dtype=np.float64)
            arrays[f"{t}/{v}/stderr"] = np.asarray(se / areas[t], dtype=np.float64)
            if is_flagged(t):
                share, _, flag = heavy_tail(by_view[:, j], n_b)
                arrays[f"{t}/{v}/max_share"] = np.asarray(share, dtype=np.float64)
                arrays[f"{t}/{v}/heavy_tail"] = np.asarray(flag, dtype=bool)
    for e in energy_names(plan.geometry):
        val, se = batch_means(done.diag[:, _ENERGY_INDEX[e]], n_b)
        arrays[f"energy/{e}"] = np.asarray(val, dtype=np.float64)
        arrays[f"energy/{e}/stderr"] = np.asarray(se, dtype=np.float64)
    _edges(tallies, plan.names, arrays)
    return arrays


def _stats(plan: RunPlan, runner, rule, done: _Rounds, arrays: dict) -> dict:
    diag, runtime = done.diag, done.runtime
    n_b = diag[:, D_PHOTONS]
    n_done = int(n_b.sum())
    stats = {
        "runtime_s": runtime,
        "threads": plan.threads,
        "ran_on": runner.describe(),
        "batches_done": int(np.sum(n_b > 0)),
        "photons_per_batch": [int(v) for v in n_b],
        "rounds": done.rounds,
        "scatterings": int(diag[:, D_SCATTERINGS].sum()),
        "boundary_hits": int(diag[:, D_BOUNDARY].sum()),
        "photons_cut": int(diag[:, D_N_CUT].sum()),
        "max_scatterings": int(diag[:, D_MAX_EVENTS].max()),
        "tracks": int(diag[:, D_TRACKS].sum()),
        "photons_per_s": n_done / runtime if runtime > 0 else 0.0,
        "events_per_s": float(diag[:, D_SCATTERINGS].sum()) / runtime if runtime > 0 else 0.0,
    }
    target = rule.stats(done.stopped_by)
    if target is not None:
        stats["target"] = target

    def num(key):  # JSON-safe: a missing standard error (1 finished batch) is null
        v = float(arrays[key])
        return v if math.isfinite(v) else None

    stats["energy"] = {e: [num(f"energy/{e}"), num(f"energy/{e}/stderr")] for e in energy_names(plan.geometry)}
    stats["total"] = [num("total/all"), num("total/all/stderr")]
    return stats


def simulate(medium: Medium, theta_i: float, photons: int | None, seed: int, tallies: TallySpec | None = None,
             threads: int | None = None, progress: bool = True, *, batches: int = DEFAULTS["batches"],
             absorption: str = DEFAULTS["absorption"], boundary: str = DEFAULTS["boundary"],
             max_events: int = DEFAULTS["max_events"], w_min: float = DEFAULTS["w_min"],
             roulette_survival: float = DEFAULTS["roulette_survival"], variance=None,
             target: Target | None = None, client=None, geometry=None) -> Result:
    """Trace photons of a pencil beam at ``theta_i`` degrees into a half-space (or another
    ``geometry``) of ``medium``.

    In parts: :func:`plan_run` validates the inputs, :func:`run_rounds` traces rounds until the
    stop rule (:class:`FixedBudget` or :class:`TargetRule`), Ctrl-C or the time limit ends the
    run, and :func:`reduce_rounds` turns the per-batch sums into values and errors.

    Parameters
    ----------
    medium : bssrdf_ref.Medium
    theta_i : float
        Incidence angle in degrees, [0, 90).
    photons : int or None
        Number of photons (>= batches). With a ``target``: the photons of the first round
        (default ``FIRST_ROUND_PER_BATCH`` per batch).
    seed : int
        Non-negative seed of ``numpy.random.SeedSequence``.
    tallies : TallySpec, optional
        What to measure; default :meth:`TallySpec.default` (plane-of-incidence NEE bins and the
        radial profile).
    threads : int, optional
        numba threads (default: all). The numbers do not depend on it.
    progress : bool
        A tqdm bar on stderr when it is a terminal (photons; with a target also the error reached).
    batches, absorption, boundary, max_events, w_min, roulette_survival
        Batches (>= 32); ``"implicit"`` | ``"analog"``; ``"split"`` | ``"stochastic"``; scatterings
        per photon before it is cut off; Russian-roulette threshold and survival probability.
    variance : None, str or a technique configuration
        Variance reduction (:mod:`montecarlo.variance`): None (off, the default), a technique's
        name (e.g. ``"splitting"``: its defaults) or its configuration (e.g.
        ``montecarlo.variance.Splitting(kappa=0.3)``). Changes variances only.
    client : distributed.Client, optional
        Run the batches as tasks on this dask cluster (:mod:`montecarlo.distributed`) instead of
        local threads; the numbers are the same.
    target : Target, optional
        Trace in rounds until the target (the counted bins and, with ``total_error`` and
        ``max_flagged``, the total and the heavy-tail flags) is met (:mod:`montecarlo.precision`), its time limit has
        passed, or its photon cap is reached. Rounds are decided from whole rounds, so the same
        seed and target give the same photons and bit-identical tallies at any thread count. On a
        slab the target counts the bins of both faces.
    geometry : bssrdf_ref.geometry.HalfSpace or Slab, optional
        The body the medium fills (None: the half-space z < 0). On a ``Slab(thickness)`` every
        tally is kept on both faces: reflectance on the top (``Result.value(t, side="reflect")``)
        and transmittance on the bottom (``side="transmit"``); the energy balance adds the
        transmitted weight and the unscattered beam (:meth:`Result.energy`). A variance technique
        that cannot serve the geometry is refused (``ValueError``).

    Returns
    -------
    Result
        ``partial`` is True if Ctrl-C stopped the run: the photons finished so far (a second
        Ctrl-C aborts). ``stats["target"]`` records a target run: the error reached, whether it
        was met, and what stopped it.

    Warns
    -----
    CutoffWarning
        When the weight cut off by the event cap exceeds 1e-4 of the incident power or the total's
        standard error.
    TargetNotMet
        When the time limit or the photon cap stopped a target run before its target; the message
        names what was not met (the counted bins, the total).

    Examples
    --------
    >>> from bssrdf_ref import Medium
    >>> res = simulate(Medium(1.0, 1.0), 0.0, 6400, seed=1, progress=False)
    >>> t, e = res.total()
    >>> 0.0 < t < 0.2 and e < 0.01
    True
    """
    plan = plan_run(medium, theta_i, photons, seed, tallies, threads, batches=batches, absorption=absorption,
                    boundary=boundary, max_events=max_events, w_min=w_min, roulette_survival=roulette_survival,
                    variance=variance, target=target, geometry=geometry)
    if client is None:
        runner = _LocalRound(plan.threads)
    else:
        from .distributed import DaskRound

        runner = DaskRound(client)
    if client is None:  # compile or load the kernels now, so that it never counts in the runtime
        warm_up(plan.p, plan.gv, plan.tg, plan.wp, plan.layout.shapes)
    cfg = plan.technique
    hooks = [cfg.after_round(plan)] if hasattr(cfg, "after_round") else []
    if target is None:
        sizes = cfg.round_sizes(plan.photons, plan.batches) if hasattr(cfg, "round_sizes") else None
        rule = FixedBudget(plan.photons, sizes)
    else:
        rule = TargetRule(target, plan.photons, getattr(cfg, "pilot_rounds", 1))
    bar = _Progress(progress, plan.photons)
    try:
        done = run_rounds(plan, runner, rule, bar, hooks)
    finally:
        bar.close()
    n_done = int(done.diag[:, D_PHOTONS].sum())
    if n_done == 0:
        if done.stopped_by == "workers_lost":
            from .distributed import WorkersLost

            raise WorkersLost(runner.lost)
        raise KeyboardInterrupt

    arrays = reduce_rounds(plan, done)
    stats = _stats(plan, runner, rule, done, arrays)
    if done.windows:
        arrays.update(_variance.window_arrays(done.windows))
        stats["windows"] = _variance.window_stats(done.windows)
    partial = done.stopped_by in ("interrupt", "workers_lost") or (target is None and n_done < plan.photons)
    res = Result(medium=plan.medium, theta_i=plan.theta_i, photons=n_done, photons_requested=plan.photons,
                 seed=plan.seed, tallies=plan.tallies, options=plan.options, partial=partial, arrays=arrays,
                 stats=stats, version=bssrdf_ref.__version__, kernel_hash=kernel_hash(), geometry=plan.geometry)
    rule.warn_unmet(done.stopped_by)
    cut, _ = res.energy()["cut_off"]
    _, tot_se = res.total()
    if cut > 1e-4 or (cut > 0 and cut > tot_se):
        warnings.warn(f"the event cap ({plan.options['max_events']} scatterings) cut off {cut:.3g} of the incident "
                      f"power ({stats['photons_cut']} photons); the total's standard error is {tot_se:.3g}. "
                      "Raise max_events for an unbiased reference.", CutoffWarning, stacklevel=2)
    return res


def _edges(t: TallySpec, names: list, arrays: dict) -> None:
    """The bin edges of every tally of ``names`` (on every face), ``<name>/<axis>_edges``."""
    for name in names:
        tally = split_name(name)[0]
        s = None if tally == "total" else getattr(t, tally)
        if tally == "map2d":
            arrays[f"{name}/x_edges"] = s.x.edges
            arrays[f"{name}/y_edges"] = s.y.edges
        elif tally == "radial":
            arrays[f"{name}/r_edges"] = s.r.edges
        elif tally in ("plane_strip", "plane_sector", "plane_nee"):
            arrays[f"{name}/x_edges"] = s.x.edges
        elif tally == "direction":
            arrays[f"{name}/mu_edges"] = s.mu_edges
            arrays[f"{name}/phi_edges"] = s.phi_edges
        elif tally == "direction_by_position":
            arrays[f"{name}/{s.position}_edges"] = s.positions.edges
            arrays[f"{name}/mu_edges"] = s.mu_edges
            arrays[f"{name}/phi_edges"] = s.phi_edges
