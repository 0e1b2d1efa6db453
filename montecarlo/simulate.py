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
:func:`montecarlo.precision.batch_means`); every spatial bin also records the heavy-tail
diagnostic of :func:`montecarlo.precision.heavy_tail`.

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

import hashlib
import math
import signal
import sys
import threading
import time
import warnings
from dataclasses import dataclass
from pathlib import Path

import numba
import numpy as np

import bssrdf_ref
from bssrdf_ref.medium import Medium
from bssrdf_ref.validation import check_theta_i

from . import kernel, tallies as _tallies
from .kernel import D_ABSORBED, D_BOUNDARY, D_CUT_OFF, D_ESCAPED, D_MAX_EVENTS, D_N_CUT, D_PHOTONS, D_ROULETTE, \
    D_SCATTERINGS, D_SIZE, D_SPECULAR, D_TRACKS, launch_parameters
from .batches import new_raw as _new_raw, run_kernel as _run_kernel, trace_batches
from .compiled import warm_up
from .precision import (SPATIAL, NoBinsCounted, Target, batch_means, floor_out_of_reach, heavy_tail, next_round,
                        target_status, target_tallies)
from .result import ENERGY_NAMES, Result
from .rng import batch_states
from .tallies import TallySpec

__all__ = ["simulate", "Splitting", "CutoffWarning", "trace_batches", "window_parameters", "kernel_hash", "DEFAULTS",
           "FIRST_ROUND_PER_BATCH"]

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
                 "roulette": D_ROULETTE}


@dataclass(frozen=True)
class Splitting:
    """Lateral splitting (weight windows) for far-field tallies; see :func:`montecarlo.kernel.trace_batch`.

    The importance of a photon at lateral position (x, y), rho = sqrt(x² + y²), is

        ln I = kappa (rho_c - rho0) + power ln(rho_c / rho0)   (0 for rho_c <= rho0)
               - plane |y|,                                    rho_c = min(rho, rho_max),

    and the levels floor(log2 I) (clamped to +-``max_level``) set the target weights: moving up a
    level doubles the tracks and halves their weight, moving down is Russian roulette. It
    changes only the variance, never the expected values (tests/montecarlo/test_estimators.py).

    Defaults (``None``): rho0 = one transport mean free path 1/sigma_t'; rho_max = the largest
    |x|, r of the run's spatial tallies; kappa = sigma_tr + ln(rho_max / rho0) / rho_max, i.e.
    the diffusion decay rate sigma_tr (at least 0.05 sigma_t') plus a gain of rho_max / rho0
    over the tallied range, which makes up for the power-law part of Rd's fall-off; plane =
    kappa when the run has a plane-of-incidence tally (the importance then also falls away from
    y = 0, where that tally cannot use a photon), else 0. With a radial tally beside the plane
    one the window serves the plane tally, the one a target counts (:func:`target_tallies`):
    sigma_s = 1, sigma_a = 0.01, normal incidence, plane and radial tallies, 1e6 photons, the
    worst plane bin's FOM was 1.7-2.5x and the median's 2.4-2.9x that of plane = 0 (its radial
    annuli far out get fewer tracks).
    Measured for sigma_s = 1, sigma_a = 0.01, theta_i = 45, bins to |x| = 16: ~3 tracks per
    photon, and 1% in every NEE bin ~20x sooner than without splitting
    (benchmarks/bench_tracer.py --study).

    Why power = 0: with I ~ 1/Rd(rho) (power 2) the density of tracks *inside* the medium grows
    like rho (the fluence falls more slowly than the surface exitance) and the work explodes
    (measured: > 1e4 tracks per photon out to rho = 16 at alpha = 0.99). With I = exp(sigma_tr rho)
    the tracks per photon stay at a few, and the relative error of a far bin grows slowly instead
    of exponentially (benchmarks/bench_tracer.py --study).
    """

    kappa: float | None = None
    power: float = 0.0
    rho0: float | None = None
    rho_max: float | None = None
    plane: float | None = None
    max_level: int = 30

    def resolve(self, medium: Medium, tallies: TallySpec) -> dict:
        mfp = medium.mean_free_path
        rho0 = mfp if self.rho0 is None else float(self.rho0)
        if self.rho_max is None:
            ext = [0.0]
            for name in ("plane_strip", "plane_sector", "plane_nee"):
                t = getattr(tallies, name)
                if t is not None:
                    ext.append(max(abs(t.x.start), abs(t.x.stop)))
            if tallies.radial is not None:
                ext.append(tallies.radial.r.stop)
            if tallies.map2d is not None:
                m = tallies.map2d
                ext.append(math.hypot(max(abs(m.x.start), abs(m.x.stop)), max(abs(m.y.start), abs(m.y.stop))))
            rho_max = max(ext)
        else:
            rho_max = float(self.rho_max)
        if self.kappa is None:
            kappa = max(medium.sigma_tr, 0.05 / mfp)
            if rho_max > rho0:
                kappa += math.log(rho_max / rho0) / rho_max
        else:
            kappa = float(self.kappa)
        if self.plane is None:
            has_plane = any(getattr(tallies, n) is not None for n in ("plane_strip", "plane_sector", "plane_nee"))
            plane = kappa if has_plane else 0.0
        else:
            plane = float(self.plane)
        for name, v in (("kappa", kappa), ("power", self.power), ("rho0", rho0), ("rho_max", rho_max),
                        ("plane", plane)):
            if not (math.isfinite(v) and v >= 0):
                raise ValueError(f"splitting {name} must be finite and >= 0; got {v}")
        if rho0 <= 0:
            raise ValueError(f"splitting rho0 must be > 0; got {rho0}")
        return {"kappa": kappa, "power": float(self.power), "rho0": rho0, "rho_max": rho_max, "plane": plane,
                "max_level": _check_int("splitting max_level", self.max_level, 0, 60)}


def window_parameters(opts: dict | None) -> np.ndarray:
    """The kernel's weight-window vector (``montecarlo.kernel.W_*``); all zero when splitting is off."""
    wp = np.zeros(kernel.W_SIZE)
    if opts:
        wp[kernel.W_ON] = 1.0
        wp[kernel.W_KAPPA] = opts["kappa"]
        wp[kernel.W_POWER] = opts["power"]
        wp[kernel.W_RHO0] = opts["rho0"]
        wp[kernel.W_RHOMAX] = opts["rho_max"]
        wp[kernel.W_PLANE] = opts["plane"]
        wp[kernel.W_MAXLEVEL] = opts["max_level"]
    return wp


class CutoffWarning(UserWarning):
    """The event cap cut off a weight that is not negligible (> 1e-4 or > the total's standard error)."""


def kernel_hash() -> str:
    """First 16 hex digits of the SHA-256 of the tracer's kernel sources (rng, phase, tallies, kernel)."""
    h = hashlib.sha256()
    for mod in (sys.modules[__package__ + ".rng"], sys.modules[__package__ + ".phase"], _tallies, kernel):
        h.update(Path(mod.__file__).read_bytes())
    return h.hexdigest()[:16]


def _check_int(name, v, lo, hi=None):
    if isinstance(v, bool) or not isinstance(v, (int, np.integer)) and not (isinstance(v, float) and v.is_integer()):
        raise ValueError(f"{name} must be an integer >= {lo}; got {v!r}")
    v = int(v)
    if v < lo or (hi is not None and v > hi):
        rng = f"in [{lo}, {hi}]" if hi is not None else f">= {lo}"
        raise ValueError(f"{name} must be an integer {rng}; got {v}")
    return v


def _options(absorption, boundary, batches, max_events, w_min, roulette_survival, photons, splitting, medium,
             tallies) -> dict:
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
    if splitting is True:
        splitting = Splitting()
    if splitting in (None, False):
        sp = None
    elif isinstance(splitting, Splitting):
        sp = splitting.resolve(medium, tallies)
    else:
        raise ValueError(f"splitting must be None, True or a Splitting; got {splitting!r}")
    return {"absorption": absorption, "boundary": boundary, "batches": batches, "max_events": max_events,
            "w_min": w_min, "roulette_survival": rs, "splitting": sp}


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

    def run(self, p, tg, wp, states, n_photons, shapes, should_stop, on_progress):
        ctl = np.zeros(1 + len(states), dtype=np.int64)
        out: dict = {}

        def work():
            try:
                numba.set_num_threads(self.threads)  # per thread in numba
                out["result"] = _run_kernel(p, tg, wp, states, n_photons, shapes, ctl)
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


def _split(photons: int, batches: int) -> np.ndarray:
    """Photons per batch: nearly equal, the first ``photons % batches`` get one more."""
    n_b = np.full(batches, photons // batches, dtype=np.int64)
    n_b[: photons % batches] += 1
    return n_b


def _target_values(names, sums, n_b, areas):
    """(value, stderr, heavy-tail flag) of the ``all`` view of each tally a target counts."""
    out = {}
    for t in target_tallies(names):
        s = sums[t].sum(axis=1)  # all orders
        m, se = batch_means(s, n_b)
        out[t] = (m / areas[t], se / areas[t], heavy_tail(s, n_b)[2])
    return out


def simulate(medium: Medium, theta_i: float, photons: int | None, seed: int, tallies: TallySpec | None = None,
             threads: int | None = None, progress: bool = True, *, batches: int = DEFAULTS["batches"],
             absorption: str = DEFAULTS["absorption"], boundary: str = DEFAULTS["boundary"],
             max_events: int = DEFAULTS["max_events"], w_min: float = DEFAULTS["w_min"],
             roulette_survival: float = DEFAULTS["roulette_survival"],
             splitting: "Splitting | bool | None" = None, target: Target | None = None, client=None) -> Result:
    """Trace photons of a pencil beam at ``theta_i`` degrees into a half-space of ``medium``.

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
    splitting : Splitting, True or None
        Lateral splitting for far-field tallies (``True``: the default :class:`Splitting`); off by
        default. Changes variances only.
    client : distributed.Client, optional
        Run the batches as tasks on this dask cluster (:mod:`montecarlo.distributed`) instead of
        local threads; the numbers are the same.
    target : Target, optional
        Trace in rounds until the target is met (:mod:`montecarlo.precision`), its time limit has
        passed, or its photon cap is reached. Rounds are decided from whole rounds, so the same
        seed and target give the same photons and bit-identical tallies at any thread count.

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

    Examples
    --------
    >>> from bssrdf_ref import Medium
    >>> res = simulate(Medium(1.0, 1.0), 0.0, 6400, seed=1, progress=False)
    >>> t, e = res.total()
    >>> 0.0 < t < 0.2 and e < 0.01
    True
    """
    if not isinstance(medium, Medium):
        raise ValueError(f"medium must be a bssrdf_ref.Medium; got {type(medium).__name__}")
    theta_i = check_theta_i(theta_i)
    if target is not None and not isinstance(target, Target):
        raise ValueError(f"target must be a montecarlo.Target or None; got {type(target).__name__}")
    if photons is None:
        if target is None:
            raise ValueError("photons must be an integer >= batches (it may be left out only with a target)")
        photons = FIRST_ROUND_PER_BATCH * _check_int("batches", batches, 32)
    photons = _check_int("photons", photons, 1)
    seed = _check_int("seed", seed, 0)
    tallies = TallySpec.default() if tallies is None else tallies
    if not isinstance(tallies, TallySpec):
        raise ValueError(f"tallies must be a TallySpec; got {type(tallies).__name__}")
    if target is not None and not any(t in SPATIAL for t in tallies.active()):
        raise ValueError("a target needs a spatial tally (plane_nee, plane_strip, plane_sector, radial or map2d); "
                         f"this run tallies {', '.join(tallies.active()) or 'only the total'}")
    opts = _options(absorption, boundary, batches, max_events, w_min, roulette_survival, photons, splitting, medium,
                    tallies)
    if target is not None:
        opts["target"] = target.inputs()
    n_threads_max = numba.config.NUMBA_NUM_THREADS
    threads = n_threads_max if threads is None else _check_int("threads", threads, 1, n_threads_max)

    p = launch_parameters(medium, theta_i, absorption=opts["absorption"], boundary=opts["boundary"],
                          w_min=opts["w_min"], roulette_survival=opts["roulette_survival"],
                          max_events=opts["max_events"])
    tg = tallies.geometry()
    wp = window_parameters(opts["splitting"])
    B = opts["batches"]
    shapes = tallies.shapes()
    names = ["total"] + tallies.active()
    areas = tallies.areas()
    sums = _new_raw(B, {t: shapes[t] for t in names})  # per batch, per order class, over all rounds
    diag = np.zeros((B, D_SIZE))
    if client is None:
        runner = _LocalRound(threads)
    else:
        from .distributed import DaskRound

        runner = DaskRound(client)

    if client is None:  # compile or load the kernels now, so that it never counts in the runtime
        warm_up(p, tg, wp, shapes)
    bar = None
    if progress and sys.stderr.isatty():
        from tqdm import tqdm

        bar = tqdm(total=photons, unit="photon", unit_scale=True, desc="trace", leave=False)
    t0 = time.perf_counter()
    rounds: list[int] = []
    status = None
    stopped_by = None
    n_round = photons
    done_before = 0
    with _Interrupt() as intr:
        def should_stop():
            return intr.hit or (target is not None and target.time_limit is not None
                                and time.perf_counter() - t0 >= target.time_limit)

        def on_progress(n):
            if bar is not None:
                bar.update(done_before + n - bar.n)

        try:
            while True:
                states = batch_states(seed, B, len(rounds))
                d, raw = runner.run(p, tg, wp, states, _split(n_round, B), shapes, should_stop, on_progress)
                for t in names:  # per batch, in round order: the same sums at any thread count
                    sums[t] += raw[t]
                diag += d
                rounds.append(int(d[:, D_PHOTONS].sum()))
                done_before += rounds[-1]
                if target is not None:
                    values = _target_values(names, sums, diag[:, D_PHOTONS], areas)
                    status = target_status(target, tallies, values)
                    why = floor_out_of_reach(target, tallies, values) if status.counted == 0 else None
                    if why:
                        raise NoBinsCounted(why, target.floor, max(float(np.max(v[0])) for v in values.values()))
                    if bar is not None:
                        bar.set_postfix_str(f"worst {status.reached:.2%} ({status.flagged} flagged) -> target "
                                            f"{target.error:.2%}", refresh=True)
                if intr.hit:
                    stopped_by = "interrupt"
                    break
                if getattr(runner, "lost", None):  # a cluster left with no worker (montecarlo.distributed)
                    stopped_by = "workers_lost"
                    break
                if should_stop():  # a round cut short: stats["target"]["met"] still says where it got
                    stopped_by = "time_limit"
                    break
                if target is None:
                    break
                if status.is_met(target):
                    stopped_by = "target"
                    break
                n_round = next_round(done_before, status.reached, target)
                if n_round < 1:
                    stopped_by = "max_photons"
                    break
                if bar is not None:
                    bar.total = done_before + n_round
                    bar.refresh()
        finally:
            if bar is not None:
                bar.close()
    runtime = time.perf_counter() - t0
    n_b = diag[:, D_PHOTONS]
    n_done = int(n_b.sum())
    if n_done == 0:
        if stopped_by == "workers_lost":
            from .distributed import WorkersLost

            raise WorkersLost(runner.lost)
        raise KeyboardInterrupt

    W = tallies.view_weights()
    views = tallies.views()
    arrays: dict[str, np.ndarray] = {}
    for t in names:
        by_view = np.einsum("vc,bc...->bv...", W, sums[t])
        for j, v in enumerate(views):
            val, se = batch_means(by_view[:, j], n_b)
            arrays[f"{t}/{v}"] = np.asarray(val / areas[t], dtype=np.float64)
            arrays[f"{t}/{v}/stderr"] = np.asarray(se / areas[t], dtype=np.float64)
            if t in SPATIAL:
                share, _, flag = heavy_tail(by_view[:, j], n_b)
                arrays[f"{t}/{v}/max_share"] = np.asarray(share, dtype=np.float64)
                arrays[f"{t}/{v}/heavy_tail"] = np.asarray(flag, dtype=bool)
    for e in ENERGY_NAMES:
        val, se = batch_means(diag[:, _ENERGY_INDEX[e]], n_b)
        arrays[f"energy/{e}"] = np.asarray(val, dtype=np.float64)
        arrays[f"energy/{e}/stderr"] = np.asarray(se, dtype=np.float64)
    _edges(tallies, arrays)

    stats = {
        "runtime_s": runtime,
        "threads": threads,
        "ran_on": {"threads": threads} if client is None else runner.describe(),
        "batches_done": int(np.sum(n_b > 0)),
        "photons_per_batch": [int(v) for v in n_b],
        "rounds": rounds,
        "scatterings": int(diag[:, D_SCATTERINGS].sum()),
        "boundary_hits": int(diag[:, D_BOUNDARY].sum()),
        "photons_cut": int(diag[:, D_N_CUT].sum()),
        "max_scatterings": int(diag[:, D_MAX_EVENTS].max()),
        "tracks": int(diag[:, D_TRACKS].sum()),
        "photons_per_s": n_done / runtime if runtime > 0 else 0.0,
        "events_per_s": float(diag[:, D_SCATTERINGS].sum()) / runtime if runtime > 0 else 0.0,
    }
    if target is not None:
        def finite(v):
            return v if math.isfinite(v) else None

        stats["target"] = {**target.inputs(), "time_limit": target.time_limit, "error_reached": finite(status.reached),
                           "error_unflagged": finite(status.unflagged), "bins_counted": status.counted,
                           "bins_met": status.met, "bins_flagged": status.flagged, "met": status.is_met(target),
                           "stopped_by": stopped_by}

    def num(key):  # JSON-safe: a missing standard error (1 finished batch) is null
        v = float(arrays[key])
        return v if math.isfinite(v) else None

    stats["energy"] = {e: [num(f"energy/{e}"), num(f"energy/{e}/stderr")] for e in ENERGY_NAMES}
    stats["total"] = [num("total/all"), num("total/all/stderr")]
    partial = stopped_by in ("interrupt", "workers_lost") or (target is None and n_done < photons)
    res = Result(medium=medium, theta_i=theta_i, photons=n_done, photons_requested=photons, seed=seed,
                 tallies=tallies, options=opts, partial=partial, arrays=arrays, stats=stats,
                 version=bssrdf_ref.__version__, kernel_hash=kernel_hash())
    cut, _ = res.energy()["cut_off"]
    _, tot_se = res.total()
    if cut > 1e-4 or (cut > 0 and cut > tot_se):
        warnings.warn(f"the event cap ({opts['max_events']} scatterings) cut off {cut:.3g} of the incident power "
                      f"({stats['photons_cut']} photons); the total's standard error is {tot_se:.3g}. "
                      "Raise max_events for an unbiased reference.", CutoffWarning, stacklevel=2)
    return res


def _edges(t: TallySpec, arrays: dict) -> None:
    if t.map2d is not None:
        arrays["map2d/x_edges"] = t.map2d.x.edges
        arrays["map2d/y_edges"] = t.map2d.y.edges
    if t.radial is not None:
        arrays["radial/r_edges"] = t.radial.r.edges
    for name in ("plane_strip", "plane_sector", "plane_nee"):
        s = getattr(t, name)
        if s is not None:
            arrays[f"{name}/x_edges"] = s.x.edges
    if t.direction is not None:
        arrays["direction/mu_edges"] = t.direction.mu_edges
        arrays["direction/phi_edges"] = t.direction.phi_edges
