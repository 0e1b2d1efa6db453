"""The tracer on a dask.distributed cluster: one task per (round, batch), reduced in batch order.

A batch is a pure function of (scene, estimator options, its stream state, its photon count)
(:func:`montecarlo.batches.trace_batches`), so a round of a run is a set of independent tasks.
:class:`DaskRound` submits them, collects each batch's sums into its row, and
:func:`montecarlo.simulate` folds the rows exactly as it does for local threads: the same seed
gives bit-identical tallies on threads, on a LocalCluster and on a remote cluster. A worker lost
mid-run has its tasks run again elsewhere by the scheduler, with the same result (the tasks are
pure). A time limit or Ctrl-C cancels the tasks not yet finished; the finished batches are kept.

dask and distributed are an optional extra (``pip install -e .[dask]``); this module imports them
only when a cluster is asked for.

References: dask.distributed documentation, "Futures" (``Client.submit``, ``wait``) and
"Resilience" (tasks of lost workers are recomputed).
"""

from __future__ import annotations

import contextlib
import logging
import os
import signal
import socket
import struct
import threading
import time
from urllib.parse import urlsplit

import numpy as np

__all__ = ["DaskRound", "connect", "scheduler", "probe_scheduler", "CONNECT_TIMEOUT_S", "WORKER_WAIT_S", "LOST_WAIT_S",
           "WorkersLost"]

#: seconds to reach a scheduler before giving up
CONNECT_TIMEOUT_S = 5.0
#: seconds to wait for a first worker to join a scheduler that has none
WORKER_WAIT_S = 10.0
#: seconds a run goes on with no worker in the cluster before it stops with the batches it has
LOST_WAIT_S = 30.0
#: seconds between two looks at the cluster's workers during a round
_LOOK_S = 2.0
#: a dask comm opens with the 8-byte length of its first message; a scheduler's handshake is far below this
_MAX_HANDSHAKE_BYTES = 1 << 20


def _require():
    try:
        import distributed  # noqa: F401
    except ImportError:
        raise ValueError("a dask scheduler needs the optional dependencies: pip install -e '.[dask]' "
                         "(dask and distributed)") from None


class WorkersLost(RuntimeError):
    """The cluster had no worker left for :data:`LOST_WAIT_S` seconds before any batch finished."""


def _host_port(address: str) -> tuple[str, int] | None:
    """(host, port) of a ``tcp://host:port`` or ``host:port`` address; None for other schemes."""
    text = address if "://" in address else f"tcp://{address}"
    parts = urlsplit(text)
    if parts.scheme != "tcp":
        return None
    try:
        port = parts.port
    except ValueError:
        port = None
    if not parts.hostname or port is None:
        raise ValueError(f"--scheduler {address}: must be 'local' or tcp://HOST:PORT (e.g. tcp://host:8786)")
    return parts.hostname, port


def probe_scheduler(address: str, timeout: float = CONNECT_TIMEOUT_S) -> None:
    """Check that a dask comm answers at ``address`` before a ``distributed.Client`` is pointed
    at it: a dask server speaks first (its handshake, 8 bytes of length then a small message),
    while an HTTP server (the dashboard's port, any web server) waits for a request, and a reply
    in another protocol reads as an absurd length (the client would try to allocate exabytes).
    ``ValueError`` in one line naming what answered; tls:// and other schemes are not probed."""
    hp = _host_port(address)
    if hp is None:
        return
    try:
        sock = socket.create_connection(hp, timeout=timeout)
    except OSError as exc:  # refused, unreachable, or socket.timeout
        why = "no answer" if isinstance(exc, socket.timeout) else (exc.strerror or type(exc).__name__)
        raise ValueError(f"--scheduler {address}: cannot reach a dask scheduler there within {timeout:g} s "
                         f"({why})") from None
    head = b""
    with sock:
        try:
            while len(head) < 8:
                chunk = sock.recv(8 - len(head))
                if not chunk:
                    break
                head += chunk
        except socket.timeout:
            raise ValueError(f"--scheduler {address}: something listens there but is not a dask scheduler (it sent "
                             f"nothing in {timeout:g} s, as an HTTP server such as the dashboard on port 8787 does); "
                             "a scheduler's own port is 8786 by default") from None
        except OSError as exc:
            raise ValueError(f"--scheduler {address}: the connection failed ({exc.strerror or exc})") from None
    if len(head) < 8:
        raise ValueError(f"--scheduler {address}: the server there closed the connection without a dask handshake; "
                         "not a dask scheduler")
    (n,) = struct.unpack("<Q", head)
    if not 0 < n <= _MAX_HANDSHAKE_BYTES:
        shown = head.decode("ascii", "replace").strip()
        raise ValueError(f"--scheduler {address}: the server there speaks another protocol (it began with "
                         f"{shown!r}), not a dask scheduler")


def _wait_for_workers(client, address: str, wait: float) -> None:
    """Return once the cluster has a worker; ``ValueError`` saying what it waited for after ``wait`` s."""
    if client.scheduler_info().get("workers"):
        return
    try:
        client.wait_for_workers(1, timeout=wait)
    except (TimeoutError, OSError) as exc:  # distributed raises TimeoutError
        raise ValueError(f"--scheduler {address}: the scheduler has no workers (waited {wait:g} s for one to join; "
                         f"start them with 'dask worker {address}')") from exc


@contextlib.contextmanager
def _sigint_ignored():
    """SIGINT ignored while worker processes start: they inherit it, so that Ctrl-C on the terminal
    (sent to the whole process group) reaches only this process, which stops the run and keeps
    the finished batches, instead of killing the workers mid-task with a traceback each."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    old = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, old)


def connect(address: str, worker_wait: float = WORKER_WAIT_S):
    """A ``distributed.Client``: ``"local"`` starts a LocalCluster with one single-threaded worker
    process per core; ``tcp://host:port`` (or ``host:port``) connects to a running scheduler.
    ``ValueError`` in one line when it cannot be reached within :data:`CONNECT_TIMEOUT_S`."""
    _require()
    from distributed import Client, LocalCluster

    address = str(address).strip()
    if not address:
        raise ValueError("--scheduler must be 'local' or a scheduler address such as tcp://host:8786")
    if address == "local":
        with _sigint_ignored():
            cluster = LocalCluster(n_workers=os.cpu_count() or 1, threads_per_worker=1, processes=True,
                                   dashboard_address=None, silence_logs=logging.ERROR)
        return Client(cluster)
    probe_scheduler(address)
    try:
        client = Client(address, timeout=f"{CONNECT_TIMEOUT_S}s")
    except (OSError, TimeoutError, ValueError) as exc:
        first = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise ValueError(f"--scheduler {address}: cannot reach a dask scheduler there within "
                         f"{CONNECT_TIMEOUT_S:g} s ({first})") from None
    try:
        _wait_for_workers(client, address, worker_wait)
    except BaseException:
        client.close()
        raise
    return client


@contextlib.contextmanager
def scheduler(address: str | None):
    """``with scheduler(address) as client``: a connected client (None for ``address`` None: local
    threads), closed afterwards together with the LocalCluster it started."""
    if address is None:
        yield None
        return
    client = connect(address)
    try:
        yield client
    finally:
        cluster = client.cluster
        client.close()
        if cluster is not None:
            cluster.close()


def _trace_one(p, gv, tg, wp, state, n, shapes):
    """One batch on a worker: (diag row, raw sums rows), single-threaded."""
    import numba

    from .batches import trace_batches

    numba.set_num_threads(1)
    return trace_batches(p, gv, tg, wp, state, n, shapes)


class DaskRound:
    """One round of batches as tasks on ``client``'s workers (the runner interface of
    :class:`montecarlo.simulate._LocalRound`)."""

    def __init__(self, client, lost_wait: float | None = None):
        _require()
        self.client = client
        self.lost_wait = float(LOST_WAIT_S if lost_wait is None else lost_wait)
        self.lost: str | None = None  # why the run stopped early: the cluster had no worker left
        self._where = self._ask()

    def _ask(self) -> dict:
        info = self.client.scheduler_info()
        return {"scheduler": self.client.scheduler.address, "workers": len(info.get("workers", {}))}

    def describe(self) -> dict:
        """Where the run ran: the scheduler and the most workers seen (asked at the start and
        after the run; after Ctrl-C the workers may be gone, which says nothing of the run)."""
        try:
            now = self._ask()
        except Exception:  # a cluster shutting down
            now = {"workers": 0}
        out = {**self._where, "workers": max(self._where["workers"], now["workers"])}
        return {**out, "lost": self.lost} if self.lost else out

    def _workers_now(self) -> int:
        try:
            return self._ask()["workers"]
        except Exception:  # the scheduler itself is gone or not answering
            return 0

    def _alone_too_long(self, state: dict) -> bool:
        """Looks at the cluster every :data:`_LOOK_S` s; True once it has had no worker for
        ``lost_wait`` s (the scheduler would wait for one forever, and the run with it)."""
        now = time.monotonic()
        if now - state["looked"] < _LOOK_S:
            return False
        state["looked"] = now
        if self._workers_now() > 0:
            state["alone_since"] = None
            return False
        if state["alone_since"] is None:
            state["alone_since"] = now
        return now - state["alone_since"] >= self.lost_wait

    def run(self, p, gv, tg, wp, states, n_photons, shapes, should_stop, on_progress):
        from distributed import wait

        nb = len(states)
        futures = {}
        for b in range(nb):
            if n_photons[b] > 0:
                f = self.client.submit(_trace_one, p, gv, tg, wp, states[b:b + 1], n_photons[b:b + 1], shapes,
                                       pure=False)
                futures[f] = b
        from .kernel import D_SIZE

        diag = np.zeros((nb, D_SIZE))
        raw = {t: np.zeros((nb,) + tuple(shapes[t])) for t in shapes}
        done_photons = 0
        pending = set(futures)
        watch = {"looked": time.monotonic(), "alone_since": None}
        try:
            while pending:
                try:
                    finished, pending = wait(pending, timeout=0.1, return_when="FIRST_COMPLETED")
                except TimeoutError:  # nothing finished within the timeout
                    finished = ()
                for f in finished:
                    b = futures[f]
                    d, r = f.result()  # a task's exception is raised here
                    diag[b] = d[0]
                    for t in shapes:
                        raw[t][b] = r[t][0]
                    done_photons += int(n_photons[b])
                    f.release()
                on_progress(done_photons)
                if pending and should_stop():
                    self.client.cancel(list(pending))
                    break
                if pending and self._alone_too_long(watch):
                    self.lost = (f"the cluster at {self._where['scheduler']} has had no worker for "
                                 f"{self.lost_wait:g} s; {len(pending)} batches of the round were not traced")
                    self.client.cancel(list(pending))
                    break
        except BaseException:
            self.client.cancel(list(pending))
            raise
        return diag, raw
