"""Run model evaluations in forked worker processes, each with a time limit.

Two jobs: the (model, scene) evaluations of a report run in parallel on every core, and a model
that never returns must not stop ``make reports``. The built-in models all return now (the
photon beam diffusion loop that once did not is fixed and tested in
tests/models/test_photon_beam_diffusion.py), but a report also runs plug-in models from other
packages (the ``bssrdf_ref.models`` entry points), whose loops nothing here can check. Each job
runs in its own forked child (a few ms each; the parent's loaded references and compiled kernels
are inherited; the parent's objects are frozen out of the child's garbage collector,
``gc.freeze``, so that a collection in the child does not copy the pages it walks: the render
family's 138 jobs took 69 instead of 83 CPU seconds), ``workers`` at a time, and a job that
exceeds ``timeout`` seconds is killed and reported as ``"timeout"``. Where ``fork`` is not available the jobs run in this process, without
a time limit.
"""

from __future__ import annotations

import gc
import multiprocessing as mp
import os
import time
import traceback
import warnings
from collections import deque
from dataclasses import dataclass
from multiprocessing.connection import wait

import numpy as np

__all__ = ["Outcome", "Isolated", "run_isolated"]


@dataclass(frozen=True)
class Outcome:
    status: str  # "ok", "timeout" or "error"
    value: object = None
    seconds: float = 0.0
    message: str = ""


def _child(fn, conn):
    try:
        with warnings.catch_warnings(), np.errstate(all="ignore"):
            warnings.simplefilter("ignore")
            out = ("ok", fn(), "")
    except Exception as exc:  # reported to the parent, never raised across the fork
        out = ("error", None, f"{type(exc).__name__}: {exc}\n{traceback.format_exc(limit=3)}")
    try:
        conn.send(out)
    finally:
        conn.close()


def _inline(jobs: dict) -> dict:
    res = {}
    for key, fn in jobs.items():
        t0 = time.perf_counter()
        try:
            with warnings.catch_warnings(), np.errstate(all="ignore"):
                warnings.simplefilter("ignore")
                res[key] = Outcome("ok", fn(), time.perf_counter() - t0)
        except Exception as exc:
            res[key] = Outcome("error", None, time.perf_counter() - t0, f"{type(exc).__name__}: {exc}")
    return res


class Isolated:
    """Jobs in forked children, ``workers`` at a time, started at once: :meth:`join` waits for
    them all and returns ``{key: Outcome}`` (see :func:`run_isolated`). Other work can run in this
    process between the two; where ``fork`` is not available, :meth:`join` runs the jobs here."""

    def __init__(self, jobs: dict, workers: int | None = None, timeout: float = 10.0, daemon: bool = True,
                 timeouts: dict | None = None):
        try:
            self._ctx = mp.get_context("fork")
        except ValueError:
            self._ctx = None
        self._jobs = dict(jobs)
        self._workers = max(1, workers or os.cpu_count() or 1)
        self._daemon = daemon
        self._limit = {key: (timeouts or {}).get(key, timeout) for key in jobs}
        self._queue = deque(self._jobs.items())
        self._active = {}  # conn -> (key, process, start)
        self._res = {}
        if self._ctx is not None:
            self._fill()

    def _fill(self) -> None:
        while self._queue and len(self._active) < self._workers:
            key, fn = self._queue.popleft()
            recv, send = self._ctx.Pipe(duplex=False)
            p = self._ctx.Process(target=_child, args=(fn, send), daemon=self._daemon)
            gc.freeze()  # the child's collector then never walks (and so copies) the parent's objects
            try:
                p.start()
            finally:
                gc.unfreeze()
            send.close()
            self._active[recv] = (key, p, time.perf_counter())

    def _reap(self) -> None:
        """Wait for the next job to finish or to reach its time limit; collect what has ended."""
        active, limit, res = self._active, self._limit, self._res
        now = time.perf_counter()
        wait_for = max(0.0, min(start + limit[key] for key, _, start in active.values()) - now)
        for conn in wait(list(active), timeout=wait_for):
            key, p, start = active.pop(conn)
            try:
                status, value, msg = conn.recv()
            except (EOFError, OSError):
                status, value, msg = "error", None, "the worker process died"
            conn.close()
            p.join()
            res[key] = Outcome(status, value, time.perf_counter() - start, msg)
        now = time.perf_counter()
        for conn, (key, p, start) in list(active.items()):
            if now - start > limit[key]:
                p.kill()
                p.join()
                conn.close()
                del active[conn]
                res[key] = Outcome("timeout", None, now - start, f"did not finish within {limit[key]:g} s")

    def join(self) -> dict:
        if self._ctx is None:
            return _inline(self._jobs)
        while self._queue or self._active:
            self._fill()
            self._reap()
        return self._res


def run_isolated(jobs: dict, workers: int | None = None, timeout: float = 10.0, daemon: bool = True,
                 timeouts: dict | None = None) -> dict:
    """Run each ``jobs[key]()`` (a callable without arguments returning a picklable value) in a
    forked child, in the order of ``jobs``; return ``{key: Outcome}``. ``daemon=False`` lets a job
    fork workers of its own (a daemonic process may not); a job still running at its time limit
    (``timeouts[key]`` where given, else ``timeout``) is killed either way."""
    if not jobs:
        return {}
    return Isolated(jobs, workers, timeout, daemon, timeouts).join()
