"""Shared test set-up: two numba threads and one BLAS thread everywhere, and per-batch sums for
paired statistics.

Threads. The bit-identity tests compare 1 and 2 numba threads. numba's default thread count is
the CPUs this process may use, so a 1-CPU runner would give 1; two threads on one CPU
oversubscribe but run (numba starts the threads it is told to), so the count is set to 2 here,
before numba is imported, when the environment asks for fewer (or the CPUs give fewer).

BLAS. Adding-doubling (bssrdf_ref.adding_doubling) multiplies matrices of at most ~200 rows a few
hundred times per total; OpenBLAS's threads make each product 10-100 times slower on a shared
two-core machine (measured: the slab tests take 200 s instead of 25 s under a load of 5), so one
BLAS thread is asked for, before numpy is imported, unless the environment says otherwise.

Batch sums. :func:`montecarlo.simulate` keeps only each bin's mean and standard error. Two
estimators scored in one run (next-event and analog tallies of the same photons) are
correlated, and so are the bins of one tally; a fair test of their difference needs the
covariance, which the batch sums give (:func:`montecarlo.precision.batch_covariance`).
``trace_batch_sums`` traces one round of batches exactly as ``simulate`` does (checked bit for
bit in tests/montecarlo/test_batch_sums.py) and returns the per-batch sums of every view.
"""

import os
import sys

import pytest

if "numba" not in sys.modules:
    try:
        _have = int(os.environ.get("NUMBA_NUM_THREADS", "0"))
    except ValueError:
        _have = 0
    if _have < 2:
        _cpus = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
        if _have or _cpus < 2:
            os.environ["NUMBA_NUM_THREADS"] = "2"

if "numpy" not in sys.modules:
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402
from scipy import stats  # noqa: E402


def trace_batch_sums(medium, theta_i, photons, seed, tallies, batches=64, variance=None, geometry=None, **options):
    """Per-batch sums of a one-round run: ({"<tally>/<view>": (batches, ...) sums per bin area},
    photons per batch). ``batch_means`` of them is what ``simulate(medium, theta_i, photons, seed,
    tallies, batches=batches, variance=variance, geometry=geometry, **options)`` reports; ``options``
    are simulate's absorption, boundary, w_min, roulette_survival, max_events (default DEFAULTS).
    On a slab the bottom face's tallies are ``transmit/<tally>``."""
    from bssrdf_ref.geometry import as_geometry
    from montecarlo.geometry import geometry_vector
    from montecarlo.kernel import D_PHOTONS, launch_parameters
    from montecarlo.rng import batch_states
    from montecarlo import variance as techniques
    from montecarlo.simulate import DEFAULTS, trace_batches

    keys = ("absorption", "boundary", "w_min", "roulette_survival", "max_events")
    if set(options) - set(keys):
        raise ValueError(f"options must be among {keys}; got {sorted(options)}")
    p = launch_parameters(medium, theta_i, **{k: options.get(k, DEFAULTS[k]) for k in keys})
    wp = techniques.prepare(variance, medium, tallies, theta_i, geometry)[1]
    n_b = np.full(batches, photons // batches, dtype=np.int64)
    n_b[: photons % batches] += 1  # as simulate splits a round
    layout = tallies.layout(as_geometry(geometry).sides)
    diag, raw = trace_batches(p, geometry_vector(geometry, medium.eta, tallies.nee_lateral()), layout.vector, wp,
                              batch_states(seed, batches, 0), n_b, layout.shapes)
    W, areas, out = tallies.view_weights(), tallies.areas(geometry), {}
    for t in layout.shapes:
        by_view = np.einsum("vc,bc...->bv...", W, raw[t])
        for j, v in enumerate(tallies.views()):
            out[f"{t}/{v}"] = by_view[:, j] / areas[t]
    return out, diag[:, D_PHOTONS]


def hotelling_p(diff: np.ndarray, cov: np.ndarray, batches: int) -> float:
    """Survival probability of Hotelling's T² = diff' cov⁻¹ diff for k bins whose covariance was
    estimated from ``batches`` batches: T² (B - k) / (k (B - 1)) ~ F(k, B - k) when the mean
    difference is zero (normal batch means). Bins of one run are correlated; this counts it."""
    diff = np.asarray(diff, dtype=float)
    k, b = diff.size, int(batches)
    if not 0 < k < b:
        raise ValueError(f"need 0 < bins < batches; got {k} bins, {b} batches")
    t2 = float(diff @ np.linalg.solve(cov, diff))
    return float(stats.f.sf(t2 * (b - k) / (k * (b - 1)), k, b - k))


def paired_p(sums_a: np.ndarray, sums_b: np.ndarray, n_b: np.ndarray, use: np.ndarray) -> tuple[float, int]:
    """(Hotelling p, bins) of the difference of two tallies of the same photons, batch by batch,
    over the bins ``use``: their correlation (same photons, neighbouring bins) is in the covariance."""
    from montecarlo.precision import batch_covariance

    d = (sums_a - sums_b)[:, use]
    m, cov = batch_covariance(d, n_b)
    return hotelling_p(m, cov, int(np.sum(np.asarray(n_b) > 0))), int(np.sum(use))


def independent_p(sums_a, n_a, sums_b, n_b, use) -> tuple[float, int]:
    """(Hotelling p, bins) of the difference of two independent runs of the same number of batches:
    batch b of one against batch b of the other (independent, so any pairing is fair), per-batch
    means differenced, so that the covariance of the bins of each run is counted."""
    from montecarlo.precision import batch_covariance

    n_a, n_b = np.asarray(n_a, dtype=float), np.asarray(n_b, dtype=float)
    if n_a.shape != n_b.shape or np.any(n_a <= 0) or np.any(n_b <= 0):
        raise ValueError("independent_p needs two runs of the same number of batches, every batch traced")
    d = (sums_a / n_a[:, None] - sums_b / n_b[:, None])[:, use]
    m, cov = batch_covariance(d, np.ones(len(n_a)))
    return hotelling_p(m, cov, len(n_a)), int(np.sum(use))


def strip_chi2(a, b, tally: str = "plane_strip", max_rel: float = 0.3) -> tuple[float, int, float, float]:
    """Chi-square of two independent runs' ``tally`` over the bins both resolve (relative standard
    error < ``max_rel``, flagged bins included): (chi-square, dof, its 0.001 and 0.999 quantiles).
    Between those quantiles with probability 0.998 when both runs estimate the same profile."""
    (va, ea), (vb, eb) = a.value(tally), b.value(tally)
    use = (va > 0) & (vb > 0) & (ea < max_rel * va) & (eb < max_rel * vb)
    dof = int(use.sum())
    c = float(np.sum((va[use] - vb[use]) ** 2 / (ea[use] ** 2 + eb[use] ** 2)))
    return c, dof, float(stats.chi2.ppf(0.001, max(dof, 1))), float(stats.chi2.ppf(0.999, max(dof, 1)))


def assert_same_profile(a, b, min_dof: int) -> None:
    """Two independent runs of one scene agree: :func:`strip_chi2` over at least ``min_dof`` bins
    between its 0.001 and 0.999 quantiles (false-failure rate 2e-3) and the totals within 4
    combined standard errors (6e-5)."""
    c, dof, lo, hi = strip_chi2(a, b)
    assert dof >= min_dof, dof
    assert lo < c < hi, (c, dof)
    (ta, sa), (tb, sb) = a.total(), b.total()
    assert abs(ta - tb) < 4 * float(np.hypot(sa, sb)), (ta, sa, tb, sb)


@pytest.fixture(scope="session")
def same_profile():
    """:func:`assert_same_profile`."""
    return assert_same_profile


@pytest.fixture(scope="session")
def bins_chi2():
    """:func:`strip_chi2`."""
    return strip_chi2


@pytest.fixture(scope="session")
def independent():
    """:func:`independent_p`."""
    return independent_p


@pytest.fixture(scope="session")
def batch_sums():
    """:func:`trace_batch_sums`."""
    return trace_batch_sums


@pytest.fixture(scope="session")
def paired():
    """:func:`paired_p`."""
    return paired_p


@pytest.fixture(scope="session")
def hotelling():
    """:func:`hotelling_p`."""
    return hotelling_p



@pytest.fixture()
def run_cli(capsys):
    """``bssrdf-ref ARGV`` in this process: (exit code, stdout, stderr)."""
    from bssrdf_ref.cli import main

    def run(argv):
        code = main(argv)
        out, err = capsys.readouterr()
        return code, out, err

    return run


@pytest.fixture(scope="session")
def one_line_error():
    """Assert a refusal as the CLI gives it: exit code 2, nothing on stdout, one line on stderr
    that contains ``word`` (the option as typed)."""

    def check(code, out, err, word):
        lines = err.strip().splitlines()
        assert code == 2 and out == "" and len(lines) == 1 and word in lines[0], err

    return check
