"""Precision of a run: batch-means errors, the heavy-tail diagnostic, and precision targets.

Batch means (DESIGN §3). For a tally with batch sums S_b over n_b photons (N in all, B batches
with n_b > 0), the value is m = Σ S_b / N and its variance is the ratio estimator's

    var(m) = B / (B - 1) · Σ_b (S_b - n_b m)² / N²,

which for equal n_b is the usual var(batch means) / B.

Heavy tails. Far from the beam a bin's sum comes from rare, large contributions; then a few
batches hold most of the sum, the batch sums are far from normal, and when the scores' variance
is infinite (a Pareto tail of index below 2) the batch-means error does not converge at all.
Each bin records

* ``max_share``: the share of the bin's sum that comes from its largest batch, per photon
  (max_b m_b / Σ_b m_b with batch means m_b = S_b / n_b, so batches of different sizes compare
  alike): 1/B for a bin whose batches are all alike, 1 when one batch holds everything;
* ``heavy_tail``: the flag, ``VOV > vov_critical(B)``. :func:`vov` is MCNP's relative variance
  of the variance taken over the B batch sums (residuals z_b = (S_b - n_b m) / sqrt(n_b), scaled
  because a batch sum's variance grows with its photons and the batches of a round stopped by
  a time limit differ): VOV = Σ z_b⁴ / (Σ z_b²)² - 1/B, the estimated relative variance of the
  bin's own variance estimate. The critical value is the upper :data:`HEAVY_TAIL_ALPHA` (1%)
  quantile for B batch sums drawn from an exponential law (0.30 for 64 batches), so that a bin
  whose batch sums are at most as skewed as an exponential (skewness 2) is flagged at most 1% of
  the time, and normal batch sums about never (VOV > 0.10 once in 10,000 at 64 batches).

Why this flag (benchmarks/bench_heavy_tail.py and benchmarks/heavy_tail.md: 100 + 4 x 60 fresh
runs of the pair test's scene and four catalogue scenes, 64 batches, 2-vCPU guest). The flag
before it was Grubbs' test of the largest batch for *normal* batch sums at 1e-4 a bin
(:func:`grubbs_critical`; Grubbs 1969, Technometrics 11(1)). The tracer's far bins have skewed
batch sums with honest errors: se² over the spread of the runs' values is 0.8-1.4 (1.0 in the
mean) in every class of relative error, yet their batch sums are skewed (median skewness
0.7-1.4 at 2-5% error, 99% quantile 2.7-4.6).
Of the counted bins at <= 5% error Grubbs flagged 9.6% (10.6% of the stored catalogue's counted
bins: 548 of 5,193); the cause is the normal null, not the number of bins tested (at 1e-4 a bin,
normal sums would give 0.5 flags in the whole catalogue, so a Bonferroni or FDR correction over
the bins changes nothing that matters). MCNP's VOV < 0.1 rule over 64 batches is a normal null
too (10.6% of the same bins). The VOV at the exponential null flags 0.31% of them: none below 3%
error, 0-6% of the bins at 3-5% in three scenes and 10-13% in the two heaviest (α' = 0.5 at 45°,
the σa = 1 panel), whose batch sums are more skewed than an exponential. Predicted for the
stored catalogue from these rates at each counted bin's error: 1.4% flagged (71 bins; the same
prediction gives 8.1% for Grubbs against the 10.6% stored, so perhaps 1.8%). Power, one test of
64 batch sums: Pareto(1.2) sums 0.48-0.63 (Grubbs 0.80-0.91, at the cost above: one test of 64
batch sums tells a heavier tail from a lucky skewed draw only so often); one batch raised by
16 standard deviations (the mean moves by 2 standard errors) 1.00, by 10 (1.25 standard errors)
0.83-0.86. Hill's tail index of the 8 largest batch sums (MCNP's slope > 3) and the largest
batch's share (> 0.15) flag fewer honest bins but miss single outliers (<= 0.006). A flagged
bin is shown but never used for metrics or tolerances. What the flag cannot see: a bin that reads
low because the rare large contributions carrying part of its mean fell in no batch (its batches
then look normal). Lateral splitting without flight checkpoints read 15-50% low on the σa = 1
panel's far bins, and the flag caught 2 of the 16 bins beyond |z| = 2.5 (benchmarks/heavy_tail.md,
"Bins that read low"); only an independent estimate sees that (:mod:`profiles.error_bars`). A target counts it at its own error: one
batch moves a bin's mean by G sqrt(B) / (B - 1) <= 1 of its standard error (equal batches, G
Grubbs' statistic, the ``grubbs`` value of :func:`heavy_tail`), so at a met target no batch
moves a counted bin by more than the target, flagged or not. The run file keeps the per-batch
sums of the tallies a target counts (:meth:`montecarlo.Result.batch_sums`), so the flags can be
computed again with a later test without tracing.

Targets. :class:`Target` asks that the relative standard error of the counted bins be at most
``error``: bins of the plane-of-incidence tallies (of the radial and 2D-map tallies for a run
that has no plane tally, :func:`target_tallies`) whose value is at least ``floor`` and whose distance from
the entry point (|x| for plane bins, r for annuli, the centre's distance for a 2D map) lies in
[r_min, r_max], with at least ``fraction`` of them meeting it, and, when ``total_error`` is given, that the
total diffuse reflectance's relative standard error be at most ``total_error`` too (lateral
splitting and next-event weights spend photons on far bins, so a run that meets its bins can
leave its total at a few per cent), and, when ``max_flagged`` is given, that at most that share
of the counted bins be flagged heavy-tailed (rounded down: 0 of 33 bins at 0.02, 1 of 64). A
flagged bin's batch sums are more skewed than its error bar can be trusted for, and they grow
more normal as the batches fill (their excess kurtosis falls as 1/N), so a run whose errors are
met but whose flags are not traces on, doubling its photons a round, until the flags clear or its
time limit stops it. The outlier batches stay in the sums (they are diluted, not dropped), so
waiting biases nothing but the stopping time. :func:`simulate` traces in rounds and checks after
each whole round, so the same seed and target give the same photons.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from .tallies import PLANE_TALLIES, split_name

__all__ = ["Target", "batch_means", "batch_covariance", "correlation_of", "heavy_tail", "vov", "vov_critical",
           "grubbs_critical", "student_t_isf",
           "HEAVY_TAIL_ALPHA", "bin_distances",
           "target_status", "TargetStatus", "next_round", "relative_error", "flags_allowed",
           "target_tallies", "is_spatial", "is_flagged", "counted_sides", "NoBinsCounted", "floor_bound",
           "floor_out_of_reach"]

#: nominal false-flag rate per bin of the heavy-tail test (:func:`heavy_tail`): the rate for batch
#: sums drawn from an exponential law (skewness 2); batch sums less skewed are flagged less
HEAVY_TAIL_ALPHA = 1e-2

#: (batches B, upper HEAVY_TAIL_ALPHA quantile of :func:`vov` for B exponential batch sums),
#: simulated (``benchmarks/bench_heavy_tail.py --table``: 2e6 samples a row, or 1.28e8 / B)
_VOV_CRITICAL = ((8, 0.5950), (12, 0.6315), (16, 0.6136), (24, 0.5437), (32, 0.4753), (48, 0.3732), (64, 0.3025),
                 (96, 0.2158), (128, 0.1662), (192, 0.1102), (256, 0.0808), (384, 0.0514), (512, 0.0367),
                 (768, 0.0229), (1024, 0.0160), (2048, 0.0069), (4096, 0.0030))

#: photons of a run, as a multiple of those done, that a round of a run whose only unmet part is
#: its flags brings it to (:meth:`TargetStatus.sizing_ratio`): the batch sums' excess kurtosis,
#: and with it the VOV's excess over a normal bin's, halves
FLAG_GROWTH = 2.0

#: the next round's sizing (:func:`next_round`): no margin over the 1/sqrt(N) law, and a top-up as
#: small as a tenth of the photons done. The error reached is the largest of many bins' error
#: estimates, each uncertain by ~1/sqrt(2 B) (B batches), so it already runs above the true
#: largest error: that bias is the margin. ``benchmarks/bench_round_sizing.py`` simulates target
#: runs of 64 bins (normal batch sums, 64 batches): this sizing used 1.05-1.11x the photons of a run
#: stopped at the first 2% step that meets the target, against 1.15-1.24x for a 10% margin with
#: rounds of at least half the photons done, at half a round more per run
SIZING_MARGIN = 1.0
MIN_GROWTH = 1.1

SPATIAL = ("plane_nee", "plane_strip", "plane_sector", "radial", "map2d")
PLANE = PLANE_TALLIES


def is_spatial(name: str) -> bool:
    """True for a spatial tally on any face (``plane_nee``, ``transmit/plane_nee``, ...)."""
    return split_name(name)[0] in SPATIAL


#: the tallies whose bins carry the heavy-tail diagnostic: the spatial ones and the exit directions by position
FLAGGED = SPATIAL + ("direction_by_position",)


def is_flagged(name: str) -> bool:
    """True for a tally on any face whose bins carry the heavy-tail diagnostic (:data:`FLAGGED`)."""
    return split_name(name)[0] in FLAGGED


def target_tallies(active) -> list[str]:
    """The tallies a target counts, on every face the run has: the plane-of-incidence ones when
    the run has any, else its radial and 2D-map tallies."""
    plane = [t for t in active if split_name(t)[0] in PLANE]
    return plane or [t for t in active if is_spatial(t)]


def _used_batches(sums, n_b):
    """(sums, photons as a column broadcasting over the bins) of the batches that traced photons."""
    use = np.asarray(n_b) > 0
    s = np.asarray(sums, dtype=float)[use]
    n = np.asarray(n_b, dtype=float)[use]
    return s, n.reshape((n.size,) + (1,) * (s.ndim - 1))


def batch_means(sums: np.ndarray, n_b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(mean per photon, standard error) from batch sums ``sums`` (B, ...) over ``n_b`` (B,) photons.

    Batches with no photons are left out; with fewer than two batches the error is NaN.
    """
    s, n = _used_batches(sums, n_b)
    nb = n.shape[0]
    total = n.sum()
    m = s.sum(axis=0) / total
    if nb < 2:
        return m, np.full_like(m, np.nan)
    r = s - n * m
    var = (r * r).sum(axis=0) / (total * total) * (nb / (nb - 1))
    return m, np.sqrt(var)


def _t_two_sided_inside(t: float, df: int) -> float:
    """P(|T| < t) for Student's t with an integer ``df`` >= 1 degrees of freedom, by the finite
    series in θ = atan(t/√df) (Abramowitz & Stegun 26.7.3-4)."""
    theta = math.atan(t / math.sqrt(df))
    c2, s = math.cos(theta) ** 2, math.sin(theta)
    if df % 2 == 0:  # sinθ (1 + c²/2 + 1·3/(2·4) c⁴ + ... up to c^(df-2))
        term, acc = 1.0, 1.0
        for k in range(1, df // 2):
            term *= c2 * (2 * k - 1) / (2 * k)
            acc += term
        return s * acc
    acc = theta  # (2/π)(θ + sinθ cosθ (1 + 2/3 c² + 2·4/(3·5) c⁴ + ... up to c^(df-3)))
    if df > 1:
        term, series = 1.0, 1.0
        for k in range(1, (df - 1) // 2):
            term *= c2 * (2 * k) / (2 * k + 1)
            series += term
        acc += s * math.cos(theta) * series
    return 2.0 / math.pi * acc


def student_t_isf(q: float, df: int) -> float:
    """The t with P(T > t) = ``q`` (0 < q < 1/2) for Student's t with integer ``df`` >= 1: bisection
    on :func:`_t_two_sided_inside` to the last bit (no scipy.stats, so that a trace starts at once)."""
    lo, hi = 0.0, 1.0
    while (1.0 - _t_two_sided_inside(hi, df)) / 2.0 > q:
        hi *= 2.0
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if mid in (lo, hi):
            break
        if (1.0 - _t_two_sided_inside(mid, df)) / 2.0 > q:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def batch_covariance(sums: np.ndarray, n_b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(mean per photon, covariance matrix of the mean) of the bins of ``sums`` (B, k) over ``n_b`` photons.

    The matrix form of :func:`batch_means`: cov_ij = B / (B - 1) · Σ_b r_bi r_bj / N² with the
    residuals r_b = S_b - n_b m, so that its diagonal is batch_means' variance. Bins of one run
    are correlated (a photon scores in several of them); with B > k batches the matrix is
    invertible and Hotelling's T² = m' cov⁻¹ m · (B - k) / (k (B - 1)) follows F(k, B - k) for a
    mean of zero and normal batch means (Hotelling 1931, "The generalization of Student's ratio",
    Ann. Math. Statist. 2(3)).
    """
    s, n = _used_batches(sums, n_b)
    if s.ndim != 2:
        raise ValueError(f"sums must be (batches, bins); got shape {np.shape(sums)}")
    nb = n.shape[0]
    total = n.sum()
    m = s.sum(axis=0) / total
    if nb < 2:
        return m, np.full((m.size, m.size), np.nan)
    r = s - n * m
    return m, r.T @ r / (total * total) * (nb / (nb - 1))


def correlation_of(cov: np.ndarray) -> np.ndarray:
    """The correlation matrix of a covariance matrix (:func:`batch_covariance`'s); a bin of zero
    variance (no score, or one batch) is taken as uncorrelated with the others (its row and
    column those of the identity)."""
    sd = np.sqrt(np.diag(cov))
    with np.errstate(divide="ignore", invalid="ignore"):
        corr = cov / np.outer(sd, sd)
    return np.where(np.isfinite(corr), corr, np.eye(sd.size))


def grubbs_critical(n_batches: int, alpha: float = 1e-4) -> float:
    """One-sided Grubbs critical value for ``n_batches`` normal samples at level ``alpha``:
    G = (n - 1)/sqrt(n) · sqrt(t² / (n - 2 + t²)), t the upper alpha/n quantile of Student's t
    with n - 2 degrees of freedom."""
    n = int(n_batches)
    if n < 3:
        return math.inf
    t = student_t_isf(alpha / n, n - 2)
    return (n - 1) / math.sqrt(n) * math.sqrt(t * t / (n - 2 + t * t))


def _residuals(s, n):
    """Batch residuals per sqrt(photons): (S_b - n_b m) / sqrt(n_b), var(S_b) ∝ n_b."""
    m = s.sum(axis=0) / n.sum()
    return (s - n * m) / np.sqrt(n)


def vov(sums: np.ndarray, n_b: np.ndarray) -> np.ndarray:
    """The relative variance of the variance per bin, over the batches: VOV = Σ r⁴ / (Σ r²)² - 1/B
    with the residuals r_b of :func:`_residuals` (MCNP's VOV over histories, X-5 Monte Carlo Team
    2003, "MCNP - A General Monte Carlo N-Particle Transport Code, Version 5", vol. I, here taken
    over the batches). It estimates the relative variance of the batch-means variance of
    the bin; 0 for a bin with no spread, at most about 1 - 2/B when one batch holds all of it."""
    s, n = _used_batches(sums, n_b)
    nb = n.shape[0]
    if nb < 2:
        return np.zeros(s.shape[1:])
    r = _residuals(s, n)
    r2 = (r * r).sum(axis=0)
    r4 = (r ** 4).sum(axis=0)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(r2 > 0, r4 / np.where(r2 > 0, r2, 1.0) ** 2 - 1.0 / nb, 0.0)


def vov_critical(n_batches: int) -> float:
    """The VOV above which :func:`heavy_tail` flags a bin of ``n_batches`` batches: the upper
    :data:`HEAVY_TAIL_ALPHA` quantile for exponential batch sums (:data:`_VOV_CRITICAL`,
    interpolated linearly in log B and log VOV; beyond the table, scaled as 1/B, the VOV's own
    law for many batches). Below the table's fewest batches no bin is flagged."""
    b = int(n_batches)
    bs = [row[0] for row in _VOV_CRITICAL]
    qs = [row[1] for row in _VOV_CRITICAL]
    if b < bs[0]:
        return math.inf
    if b >= bs[-1]:
        return qs[-1] * bs[-1] / b
    return float(np.exp(np.interp(math.log(b), np.log(bs), np.log(qs))))


def heavy_tail(sums: np.ndarray, n_b: np.ndarray):
    """(max_share, grubbs, flag) per bin from batch sums ``sums`` (B, ...) over ``n_b`` photons:
    the flag is ``vov > vov_critical(B)`` (the module docstring says why and what it costs)."""
    s, n = _used_batches(sums, n_b)
    nb = n.shape[0]
    tot = s.sum(axis=0)
    # the largest batch's share, as if every batch had the same photons: max_b m_b / Σ_b m_b
    means = s / n
    msum = means.sum(axis=0)
    with np.errstate(invalid="ignore", divide="ignore"):
        share = np.where(msum > 0, means.max(axis=0, initial=0.0) / np.where(msum > 0, msum, 1.0), 0.0)
    if nb < 3:
        g = np.zeros_like(tot)
        return share, g, np.zeros(tot.shape, dtype=bool)
    r = _residuals(s, n)
    sd = np.sqrt((r * r).sum(axis=0) / (nb - 1))
    with np.errstate(invalid="ignore", divide="ignore"):
        g = np.where(sd > 0, r.max(axis=0) / np.where(sd > 0, sd, 1.0), 0.0)
    return share, g, vov(s, n.reshape(-1)) > vov_critical(nb)


def _optional_fraction(value, name: str, what: str, closed_at_zero: bool):
    """``value`` as a float in (0, 1), or [0, 1) when ``closed_at_zero``; None stays None;
    ``ValueError`` naming the target's field otherwise (a bool or a string included)."""
    if value is None:
        return None
    try:
        v = math.nan if isinstance(value, bool) else float(value)
    except (TypeError, ValueError):
        v = math.nan
    ok = math.isfinite(v) and (0.0 <= v if closed_at_zero else 0.0 < v) and v < 1.0
    if not ok:
        span = "[0, 1)" if closed_at_zero else "(0, 1)"
        raise ValueError(f"target {name} must be None or in {span} ({what}); got {value}")
    return v


def flags_allowed(max_flagged: float | None, counted: int) -> int | None:
    """How many of ``counted`` bins a target's ``max_flagged`` share lets be flagged, rounded down
    (None: any); also how a stored target record is judged."""
    if max_flagged is None:
        return None
    return int(math.floor(max_flagged * counted + 1e-9))


@dataclass(frozen=True)
class Target:
    """Trace until the counted bins reach a relative standard error (see the module docstring).

    Parameters
    ----------
    error : float
        Relative standard error to reach, in (0, 1).
    floor : float
        Bins whose value (Rd, DESIGN §1 units) is below it are not counted (default 1e-8).
    fraction : float
        Share of the counted bins that must reach ``error``, in (0, 1] (default 1: every bin).
    r_min, r_max : float
        Distance range of the counted bins from the entry point, in the medium's length unit.
    time_limit : float or None
        Seconds after which the run stops at the next chance (not part of the run's inputs: it
        can only stop a run sooner).
    max_photons : int
        A cap on the photons of the run (default 1e11).
    total_error : float or None
        Relative standard error the total diffuse reflectance must reach as well, in (0, 1);
        None (the default): the total is not part of the target.
    max_flagged : float or None
        Share of the counted bins that may be flagged heavy-tailed (:func:`heavy_tail`) when the
        target is met, in [0, 1), the allowed number rounded down; None (the default): flags are
        not part of the target.
    """

    error: float
    floor: float = 1e-8
    fraction: float = 1.0
    r_min: float = 0.0
    r_max: float = math.inf
    time_limit: float | None = None
    max_photons: int = 10**11
    total_error: float | None = None
    max_flagged: float | None = None

    def __post_init__(self):
        e = float(self.error)
        if not (math.isfinite(e) and 0.0 < e < 1.0):
            raise ValueError(f"target error must be in (0, 1) (a relative standard error); got {self.error}")
        f = float(self.floor)
        if not (math.isfinite(f) and f > 0.0):
            raise ValueError(f"target floor must be a finite number > 0; got {self.floor}")
        q = float(self.fraction)
        if not (math.isfinite(q) and 0.0 < q <= 1.0):
            raise ValueError(f"target fraction must be in (0, 1]; got {self.fraction}")
        lo, hi = float(self.r_min), float(self.r_max)
        if not (math.isfinite(lo) and lo >= 0.0 and hi > lo) or math.isnan(hi):
            raise ValueError(f"target range must have 0 <= r_min < r_max; got [{self.r_min}, {self.r_max}]")
        t = self.time_limit
        if t is not None:
            t = float(t)
            if not (math.isfinite(t) and t > 0.0):
                raise ValueError(f"time limit must be a number of seconds > 0; got {self.time_limit}")
        if isinstance(self.max_photons, bool) or int(self.max_photons) != self.max_photons or self.max_photons < 1:
            raise ValueError(f"target max_photons must be an integer >= 1; got {self.max_photons}")
        te = _optional_fraction(self.total_error, "total_error", "a relative standard error of the total",
                                closed_at_zero=False)
        mf = _optional_fraction(self.max_flagged, "max_flagged", "a share of the counted bins", closed_at_zero=True)
        for name, v in (("error", e), ("floor", f), ("fraction", q), ("r_min", lo), ("r_max", hi), ("time_limit", t),
                        ("max_photons", int(self.max_photons)), ("total_error", te), ("max_flagged", mf)):
            object.__setattr__(self, name, v)

    def inputs(self) -> dict:
        """What determines the run's numbers (everything but the time limit), JSON-safe. A target
        without ``total_error`` or ``max_flagged`` records none, as targets did before the total
        and the flags were part of them, so its runs keep their inputs hash."""
        d = asdict(self)
        d.pop("time_limit")
        d["r_max"] = None if math.isinf(self.r_max) else self.r_max
        for key in ("total_error", "max_flagged"):
            if d[key] is None:
                d.pop(key)
        return d

    def flags_allowed(self, counted: int) -> int | None:
        """How many of ``counted`` bins may be flagged heavy-tailed at a met target (None: any)."""
        return flags_allowed(self.max_flagged, counted)

    @classmethod
    def from_inputs(cls, d: dict, time_limit: float | None = None) -> "Target":
        d = dict(d)
        if d.get("r_max") is None:
            d["r_max"] = math.inf
        return cls(time_limit=time_limit, **d)


def bin_distances(tallies, name: str) -> np.ndarray:
    """Distance of each bin centre of spatial tally ``name`` from the entry point, or from the
    point under it on a slab's bottom face (bins' shape)."""
    name = split_name(name)[0]
    t = getattr(tallies, name)
    if name == "map2d":
        return np.hypot(t.x.centres[:, None], t.y.centres[None, :])
    if name == "radial":
        return t.r.centres
    return np.abs(t.x.centres)


@dataclass(frozen=True)
class TargetStatus:
    """Where a run stands against its :class:`Target`.

    ``reached``: the ``fraction`` quantile of the counted bins' relative errors (the largest for
    fraction 1), flagged bins counted at their own error; ``unflagged``: the same quantile over
    the unflagged bins only; ``counted``, ``met``, ``flagged``: numbers of bins;
    ``total_reached``: the total's relative standard error (inf when unknown).
    """

    reached: float
    unflagged: float
    counted: int
    met: int
    flagged: int
    total_reached: float = math.inf

    def bins_met(self, target: Target) -> bool:
        """The counted bins are at the target."""
        return self.counted > 0 and self.reached <= target.error

    def total_met(self, target: Target) -> bool:
        """The total is at the target's ``total_error`` (True when the target has none)."""
        return target.total_error is None or self.total_reached <= target.total_error

    def flags_met(self, target: Target) -> bool:
        """At most :meth:`Target.flags_allowed` counted bins are flagged (True without ``max_flagged``)."""
        allowed = target.flags_allowed(self.counted)
        return allowed is None or self.flagged <= allowed

    def is_met(self, target: Target) -> bool:
        return self.bins_met(target) and self.total_met(target) and self.flags_met(target)

    def sizing_ratio(self, target: Target) -> float:
        """How far the run is from its target: the largest of error reached / error asked, over
        the bins and (with ``total_error``) the total; what sizes the next round (1/sqrt(N)).
        Flags above ``max_flagged`` ask for at least :data:`FLAG_GROWTH` times the photons done."""
        ratio = self.reached / target.error
        if target.total_error is not None:
            ratio = max(ratio, self.total_reached / target.total_error)
        if not self.flags_met(target):
            ratio = max(ratio, math.sqrt(FLAG_GROWTH / SIZING_MARGIN))
        return ratio

    def unmet(self, target: Target) -> list[str]:
        """What is not at the target, one phrase each ([] when the target is met)."""
        out = []
        if not self.bins_met(target):
            share = "every" if target.fraction >= 1 else f"{target.fraction:.0%} of the"
            out.append(f"the counted bins ({self.reached:.3%} reached against {target.error:.3%} in {share} "
                       f"{self.counted} bins, {self.met} met)")
        if not self.total_met(target):
            out.append(f"the total ({self.total_reached:.3%} reached against {target.total_error:.3%})")
        if not self.flags_met(target):
            out.append(f"the flags ({self.flagged} of the {self.counted} counted bins flagged heavy-tailed against "
                       f"at most {target.flags_allowed(self.counted)})")
        return out


def _quantile(values: np.ndarray, fraction: float) -> float:
    if values.size == 0:
        return math.inf
    k = max(0, math.ceil(fraction * values.size - 1e-9) - 1)
    return float(np.sort(values)[k])


def relative_error(value: float, stderr: float) -> float:
    """stderr / value, inf where that is not a finite number (a zero or missing value or error)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        r = float(stderr) / float(value) if float(value) > 0 else math.inf
    return r if math.isfinite(r) else math.inf


def target_status(target: Target, tallies, values: dict, total: tuple[float, float] | None = None) -> TargetStatus:
    """Status of a run against ``target``; ``values`` maps each spatial tally name to
    (value, stderr, heavy_tail flag) of its ``all`` view, ``total`` is the total's (value, stderr)."""
    rel_all, flag_all = [], []
    for name, (v, e, flag) in values.items():
        d = bin_distances(tallies, name)
        use = (v >= target.floor) & (d >= target.r_min) & (d <= target.r_max)
        with np.errstate(divide="ignore", invalid="ignore"):
            rel = np.where(v > 0, e / np.where(v > 0, v, 1.0), np.inf)[use]
        rel_all.append(np.where(np.isfinite(rel), rel, np.inf))
        flag_all.append(flag[use])
    rel = np.concatenate(rel_all) if rel_all else np.zeros(0)
    flag = np.concatenate(flag_all) if flag_all else np.zeros(0, dtype=bool)
    return TargetStatus(reached=_quantile(rel, target.fraction), unflagged=_quantile(rel[~flag], target.fraction),
                        counted=int(rel.size), met=int(np.sum(rel <= target.error)), flagged=int(flag.sum()),
                        total_reached=math.inf if total is None else relative_error(*total))


def counted_sides(target: Target, tallies, values: dict) -> set[str]:
    """The sides the target holds: the top face's (``reflect``) always, and the bottom face's of a
    slab (``transmit``) when one of its bins in range is measured (relative standard error below
    :data:`_MEASURED`) at or above the floor. A face whose signal stays below the floor (the bottom
    of a thick absorbing slab, 1e-9 behind 16 mean free paths at α' = 0.5) holds neither its bins
    nor its total to the target, however a noisy bin of it happens to read."""
    out = {"reflect"}
    for name, (v, e, _) in values.items():
        d = bin_distances(tallies, name)
        with np.errstate(divide="ignore", invalid="ignore"):
            measured = (v >= target.floor) & (e < _MEASURED * v)
        if np.any(measured & (d >= target.r_min) & (d <= target.r_max)):
            out.add(split_name(name)[1])
    return out


def next_round(photons_done: int, ratio: float, target: Target, margin: float = SIZING_MARGIN,
               min_growth: float = MIN_GROWTH) -> int:
    """Photons of the next round: enough for the 1/sqrt(N) law to bring the error reached from
    ``ratio`` times the target down to it (times ``margin``, :meth:`TargetStatus.sizing_ratio`),
    at least ``min_growth`` - 1 and at most seven times the photons done so far, within
    ``max_photons``. An infinite ratio (no error known yet) asks for three times the photons done."""
    if math.isfinite(ratio):
        grow = min(8.0, max(min_growth, margin * ratio ** 2))
    else:
        grow = 4.0
    n = int(math.ceil(photons_done * (grow - 1.0) - 1e-6))  # not one photon more for a rounding error
    return max(0, min(n, target.max_photons - photons_done))


class NoBinsCounted(ValueError):
    """A target whose floor no bin reaches: it could never be met (``floor`` is the floor asked
    for, ``largest`` the largest value a bin has or can have)."""

    def __init__(self, message: str, floor: float, largest: float):
        super().__init__(message)
        self.floor, self.largest = floor, largest


def floor_bound(target: Target, tallies) -> float:
    """The largest value any counted bin can hold: Rd integrates to at most 1 (the incident
    power) over the surface, so a bin's average is at most 1 / its area."""
    largest = 0.0
    for name in target_tallies(tallies.active()):
        t = getattr(tallies, name)
        d = bin_distances(tallies, name)
        # PlaneNEE scores a density already (its area() is 1); its bins are x bin x strip like PlaneStrip's
        area = np.broadcast_to(t.x.width * t.width if name == "plane_nee" else t.area(), d.shape)
        use = (d >= target.r_min) & (d <= target.r_max) & (area > 0)
        if use.any():
            largest = max(largest, float(1.0 / area[use].min()))
    return largest


#: a bin counts as measured when its relative standard error is below this
_MEASURED = 0.2
#: standard errors above the value that a bin below the floor would still need to reach it
_MARGIN = 5.0


def floor_out_of_reach(target: Target, tallies, values: dict) -> str | None:
    """Why no bin will ever be counted, or None. When no bin of the range reaches the floor, the
    brightest bin is measured (relative standard error < 20%) and every bin lies more than five
    standard errors below the floor, more photons cannot bring one up to it."""
    top, top_rel, upper = 0.0, math.inf, 0.0
    for name, (v, e, _) in values.items():
        d = bin_distances(tallies, name)
        use = (d >= target.r_min) & (d <= target.r_max)
        if not use.any():
            continue
        vv, ee = v[use], e[use]
        if np.any(vv >= target.floor):
            return None
        i = int(np.argmax(vv))
        if vv[i] > top:
            top = float(vv[i])
            top_rel = float(ee[i] / vv[i]) if vv[i] > 0 and math.isfinite(ee[i]) else math.inf
        upper = max(upper, float(np.nanmax(vv + _MARGIN * np.nan_to_num(ee, nan=math.inf))))
    if top <= 0 or not top_rel < _MEASURED or not upper < target.floor:
        return None
    return (f"no bin reaches the floor {target.floor:g}: the largest bin value is {top:.3g} ± {top * top_rel:.2g}, "
            "so the target counts no bin and could never be met")
