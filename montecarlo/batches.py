"""One group of batches through the kernel: the pure unit of work of a run.

:func:`trace_batches` is what :func:`montecarlo.simulate` runs for a round on local threads and
what :mod:`montecarlo.distributed` runs as one task per batch on a dask cluster. The kernel
writes every tally of a batch into one flat buffer (:class:`montecarlo.tallies.TallyLayout`, then
the pilot importance tally, :func:`montecarlo.variance.shapes`); the named arrays are views into it.
"""

from __future__ import annotations

import numpy as np

from .kernel import D_SIZE, trace_chunk

__all__ = ["trace_batches", "run_kernel", "new_raw", "buffer_views"]


def new_raw(nb: int, shapes: dict) -> dict:
    """Zeroed per-batch raw sums, (nb, n_classes, ...) per tally."""
    return {t: np.zeros((nb,) + tuple(shapes[t])) for t in shapes}


def buffer_views(buf: np.ndarray, shapes: dict) -> dict:
    """The named arrays (nb, *shape) of a flat buffer (nb, size), laid out in the order of ``shapes``."""
    out, start = {}, 0
    for t, shape in shapes.items():
        n = int(np.prod(shape, dtype=np.int64))
        out[t] = buf[:, start:start + n].reshape((buf.shape[0],) + tuple(shape))
        start += n
    return out


def run_kernel(p, gv, tg, wp, states, n_photons, shapes, ctl):
    """:func:`trace_batches` with the run control ``ctl`` of :func:`montecarlo.kernel.trace_batch`."""
    st = np.array(states, dtype=np.uint64, copy=True)
    nb = st.shape[0]
    diag = np.zeros((nb, D_SIZE))
    size = sum(int(np.prod(s, dtype=np.int64)) for s in shapes.values())
    buf = np.zeros((nb, size))
    trace_chunk(p, gv, tg, wp, st, np.asarray(n_photons, dtype=np.int64), diag, buf, ctl)
    return diag, buffer_views(buf, shapes)


def trace_batches(p: np.ndarray, gv: np.ndarray, tg: np.ndarray, wp: np.ndarray, states: np.ndarray,
                  n_photons: np.ndarray, shapes: dict) -> tuple[np.ndarray, dict]:
    """Trace a group of batches (in parallel) and return their raw per-batch sums.

    A pure function of its arguments: ``p`` (:func:`montecarlo.kernel.launch_parameters`), ``gv``
    (:func:`montecarlo.geometry.geometry_vector`), ``tg`` and ``shapes`` (a
    :class:`montecarlo.tallies.TallyLayout`'s ``vector`` and ``shapes``, with the pilot importance
    tally when the window vector ``wp`` asks for it: :func:`montecarlo.variance.shapes`), the
    batches' stream states (rows of :func:`montecarlo.rng.batch_states`, not modified) and photon
    counts. This is the unit a distributed run (one task per batch and round) calls;
    :func:`montecarlo.simulate.simulate` folds the results in batch order.

    Returns ``diag`` (n, len(D_NAMES)) and a dict of raw weight sums per tally, shape
    (n, n_classes, ...), and the pilot importance tally ``window`` when ``shapes`` has it.
    """
    return run_kernel(p, gv, tg, wp, states, n_photons, shapes, np.zeros(1 + len(states), dtype=np.int64))
