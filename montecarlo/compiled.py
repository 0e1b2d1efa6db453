"""The tracer's compiled kernels: whether numba's on-disk cache holds them, and a warm-up that
compiles (or loads) them before a run starts its clock.

Compiling the kernels into an empty cache takes about 3 minutes on one core: the walk is compiled
twice, for plane faces and for a curved body (:func:`montecarlo.kernel._trace`); measured
2026-12-22 on this project's 2-core machine, ``python -m montecarlo.compiled``: 171 s wall, 166 s
of CPU, against 90 s with one walk. Once compiled, every trace loads them from numba's cache in
``montecarlo/__pycache__`` (under a second). A run warms up with no photons first, so that the
compile never counts in its runtime or photons per second, and says ``compiling the tracer
(once)`` on stderr when the cache does not hold the kernel.
``python -m montecarlo.compiled`` compiles ahead of the first trace; ``make test``, ``make
references`` and ``make bench`` run it once after the install (``make reports`` traces nothing
and skips it; the cache lives in ``montecarlo/__pycache__``, beside the sources of the
editable install).

Loading the kernels makes numba load its numpy support once per process, and that checks for a
BLAS by importing ``scipy.linalg`` (a third of a second, a fifth of a short trace's start-up). The
tracer needs no BLAS, so :func:`warm_up` loads them with ``scipy.linalg`` out of reach
(:func:`without_scipy_linalg`).
"""

from __future__ import annotations

import contextlib
import sys
import threading
import time

import numpy as np

__all__ = ["tracer_cached", "warm_up", "without_scipy_linalg", "main"]

COMPILING = "compiling the tracer (once; numba caches it for later runs)"


def tracer_cached() -> bool | None:
    """True when ``trace_chunk`` is compiled in this process or numba's cache holds it for the
    current sources; False when it must be compiled; None when numba's cache cannot tell."""
    from .kernel import trace_chunk

    if trace_chunk.overloads:
        return True
    try:
        return bool(trace_chunk._cache._cache_file._load_index())  # {} when missing or stale
    except Exception:  # no on-disk cache (read-only install) or another numba layout
        return None


class _Refuse:
    """A meta-path finder that refuses to import the modules ``names`` (and their submodules) in the
    thread that made it; other threads import them as usual."""

    def __init__(self, names):
        self.names = tuple(names)
        self.thread = threading.get_ident()

    def find_spec(self, name, path=None, target=None):
        if threading.get_ident() == self.thread and any(name == n or name.startswith(n + ".") for n in self.names):
            raise ModuleNotFoundError(f"{name} is not imported while the tracer loads", name=name)
        return None


@contextlib.contextmanager
def without_scipy_linalg():
    """Inside, ``import scipy.linalg`` fails in this thread, unless it is imported already; nothing
    else changes.

    Numba's first load of any compiled function imports its numpy support, which checks for a BLAS
    by importing ``scipy.linalg.cython_blas`` (``numba.np.arraymath._HAVE_BLAS``). Without it that
    flag is False for the process, which only makes ``np.correlate`` and ``np.convolve`` in njit code
    use numba's own loop; ``np.dot`` and ``np.linalg`` import scipy when they are compiled, as ever."""
    if "scipy.linalg" in sys.modules or "numba.np.arraymath" in sys.modules:
        yield
        return
    finder = _Refuse(["scipy.linalg"])
    sys.meta_path.insert(0, finder)
    try:
        yield
    finally:
        sys.meta_path.remove(finder)


def warm_up(p: np.ndarray, gv: np.ndarray, tg: np.ndarray, wp: np.ndarray, shapes: dict, log=None) -> float:
    """Compile or load the kernels for these arguments by tracing no photons; returns the seconds
    it took. ``log`` (default a line on stderr) hears :data:`COMPILING` when the cache misses."""
    from .batches import run_kernel
    from .rng import batch_states

    if tracer_cached() is False:
        (log or (lambda m: print(f"bssrdf-ref: {m}", file=sys.stderr, flush=True)))(COMPILING)
    t0 = time.perf_counter()
    states = batch_states(0, 1)
    with without_scipy_linalg():
        run_kernel(p, gv, tg, wp, states, np.zeros(1, dtype=np.int64), shapes, np.zeros(2, dtype=np.int64))
    return time.perf_counter() - t0


def main() -> int:
    """Compile the kernels ahead of the first trace (``python -m montecarlo.compiled``); the
    parameters do not matter (one compile serves every medium, tally and option)."""
    from bssrdf_ref import Medium

    from .geometry import geometry_vector
    from .kernel import launch_parameters
    from .tallies import PlaneStrip, TallySpec
    from .variance import off_vector

    p = launch_parameters(Medium(1.0, 0.01), 0.0, absorption="analog", boundary="stochastic", w_min=1e-4,
                          roulette_survival=0.1, max_events=1000)
    spec = TallySpec(plane_strip=PlaneStrip((-1.0, 1.0, 2), 0.5))
    layout = spec.layout()
    seconds = warm_up(p, geometry_vector(None, 1.0), layout.vector, off_vector(), layout.shapes)
    print(f"tracer kernels ready in {seconds:.1f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
