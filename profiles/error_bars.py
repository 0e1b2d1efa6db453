"""Whether a technique's error bars are honest: a run held bin by bin against an independent one (issue 30).

A run of a scene made with a variance technique (``montecarlo.variance``) is held against an
independent estimate of the same bins: the stored reference when another technique made it, else
a run of another technique (:func:`independent_estimate`). Over the bins the scene's target counts
(its distance range and floor, read off the reference) and that both runs resolve (relative
standard error below :data:`MAX_REL`, so that each difference is close to normal), with both
standard errors,

    z_i = (a_i - b_i) / sqrt(se_a,i² + se_b,i²),   chi² = Σ z_i².

Honest error bars give E[chi²] = k, the number of bins. The bins of one run are correlated (a
photon's next-event scores land in several bins: neighbouring bins of the σa = 1 panel at 0.4-0.6),
so chi² is not chi²(k): for z ~ N(0, R) it is Σ λ_i χ²_1 over the eigenvalues λ_i of R, the
correlation matrix of the differences, built from each run's own batch covariance
(:func:`montecarlo.precision.batch_covariance`; for a reference that kept no batch sums, its
standard errors with the run's correlation, as tests/profiles/test_fresh_runs.py takes it). Its
upper quantile is taken from Pearson's three-moment fit a χ²_ν + b, its lower one from the
two-moment fit c χ²_ν (:func:`chi2_band`). Checked against 4e5 draws of Σ λ_i χ²_1 for the R of
adjoint, splitting and Dwivedi runs on the σa = 1 panel at 45° (24 bins, tr(R²)/k = 1.4-3.7),
at 2e-4 a side: the two-moment fit let 1.3e-3 of the draws past its upper end, the three-moment
fit 2.3e-4 to 2.9e-4; below the lower end the two-moment fit let none.
The λ_i come from R estimated with B batches, whose sampling noise spreads them (by about
(k - 1)/(B - 1) in tr(R²)/k): the band comes out a little wider than the true one, so the stated
false-failure rate is an upper bound.

The worst bins (largest |z|) are reported with their sign (a technique whose rare, large
contributions are under-sampled reads low) and whether the run's heavy-tail flag
(:func:`montecarlo.precision.heavy_tail`, MCNP's VOV over the batches) caught them.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, replace

import numpy as np
from scipy import stats

from montecarlo import Result, simulate, variance as _variance
from montecarlo.precision import batch_covariance, bin_distances, correlation_of
from montecarlo.simulate import TargetNotMet

from .catalogue import Scene

__all__ = ["ErrorBarCheck", "held_against", "chi2_band", "trace_for_check", "independent_estimate", "offered",
           "HARD_SCENES", "MAX_REL", "WORST_Z", "STAND_INS"]

#: the hard scenes the techniques are held on: the σa = 1 paper panels at 45° and 60° (α' = 0.5), two
#: grazing stress scenes (80°, g = 0.9; α' = 0.3 at η = 1.5, α' = 0.5 at η = 1) and two low-albedo map
#: scenes at θi >= 75° (α' = 0.1 at 85°, α' = 0.3 at 75°)
HARD_SCENES = ("paper-sa1-t45-eta1", "paper-sa1-t60-eta1", "stress-ap0p3-t80-eta1p5", "stress-ap0p5-t80-eta1",
               "map-ap0p1-t85-eta1", "map-ap0p3-t75-eta1")

#: a bin is compared when both runs' relative standard errors are below this (differences near normal)
MAX_REL = 0.1
#: the techniques, in order, that stand in for the store when the store's own technique is held
STAND_INS = ("dwivedi", "adjoint")
#: |z| above which a bin counts among the worst (the heavy-tail flag is measured on these)
WORST_Z = 2.5


@dataclass(frozen=True)
class ErrorBarCheck:
    """One run held against an independent estimate of the same bins (module docstring).

    ``x``, ``z``, ``flagged``: the compared bins' centres, z-scores and the run's heavy-tail flags;
    ``chi2`` = Σ z², ``dof`` = the bins compared; ``weights``: the eigenvalues of the correlation
    matrix R of the differences, so that chi² = Σ weights_i χ²_1 for honest error bars."""

    x: np.ndarray
    z: np.ndarray
    flagged: np.ndarray
    weights: np.ndarray

    @property
    def dof(self) -> int:
        return int(self.z.size)

    @property
    def chi2(self) -> float:
        return float(np.sum(self.z ** 2))

    @property
    def per_dof(self) -> float:
        return self.chi2 / self.dof if self.dof else math.nan

    @property
    def worst_z(self) -> float:
        """The z of largest |z| (signed)."""
        return float(self.z[np.argmax(np.abs(self.z))]) if self.dof else math.nan

    def worst(self, limit: float = WORST_Z) -> np.ndarray:
        """Indices of the bins with |z| > ``limit``, worst first."""
        i = np.flatnonzero(np.abs(self.z) > limit)
        return i[np.argsort(-np.abs(self.z[i]))]

    def band(self, alpha: float) -> tuple[float, float]:
        """chi²/dof's two-sided band at false-failure rate ``alpha`` (:func:`chi2_band`)."""
        return chi2_band(self.weights, alpha)


def _pearson(weights: np.ndarray) -> tuple[float, float, float]:
    """(a, ν, b) of Q = Σ w_i χ²_1 ≈ a χ²_ν + b with Q's mean, variance and skewness: c_j = Σ w^j,
    a = c3 / c2, ν = c2³ / c3², b = c1 - a ν (Pearson's three-moment approximation, as Imhof 1961,
    "Computing the distribution of quadratic forms in normal variables", Biometrika 48, §3)."""
    w = np.asarray(weights, dtype=float)
    c1, c2, c3 = float(w.sum()), float((w ** 2).sum()), float((w ** 3).sum())
    a, nu = c3 / c2, c2 ** 3 / c3 ** 2
    return a, nu, c1 - a * nu


def chi2_band(weights: np.ndarray, alpha: float) -> tuple[float, float]:
    """[lo, hi] of chi²/k, k = len(weights), for chi² = Σ weights_i χ²_1 (correlated unit normals whose
    correlation matrix has the eigenvalues ``weights``), each side with probability ``alpha`` / 2:
    the upper end from Pearson's three-moment fit (:func:`_pearson`), the lower from the two-moment
    fit c χ²_ν, c = c2 / c1, ν = c1² / c2 (Satterthwaite 1946, Biometrics Bull. 2(6)); the
    three-moment fit has a floor b > 0 that real draws go below, and the two-moment fit's upper
    tail is too light (module docstring)."""
    a, nu, b = _pearson(weights)
    w = np.asarray(weights, dtype=float)
    c1, c2 = float(w.sum()), float((w ** 2).sum())
    lo = c2 / c1 * float(stats.chi2.ppf(alpha / 2, c1 * c1 / c2))
    hi = a * float(stats.chi2.ppf(1 - alpha / 2, nu)) + b
    return lo / len(w), hi / len(w)


def _counted(sc: Scene, ref: Result, tally: str) -> np.ndarray:
    """The bins the scene's target counts, judged on the reference: distance in [r_min, r_max],
    value at least the floor."""
    t = sc.target()
    v, _ = ref.value(tally)
    d = bin_distances(ref.tallies, tally)
    return (v >= t.floor) & (d >= t.r_min) & (d <= t.r_max)


def _correlation(res: Result, tally: str, use: np.ndarray) -> np.ndarray | None:
    """The correlation matrix of ``res``'s bins ``use`` of ``tally`` from its batch sums (None when
    the run did not keep them)."""
    got = res.batch_sums(tally)
    if got is None:
        return None
    sums, n_b = got
    return correlation_of(batch_covariance(sums[:, use], n_b)[1])


def held_against(sc: Scene, run: Result, ref: Result) -> ErrorBarCheck:
    """``run`` held against the independent ``ref`` (same scene ``sc``, same bins) on the plane
    tally over the counted, resolved bins (module docstring). The run must keep the batch sums of
    its plane tally (every run since they were kept does: :meth:`montecarlo.Result.batch_sums`)."""
    tally = run.tallies.plane_tally()
    (a, ea), (b, eb) = run.value(tally), ref.value(tally)
    with np.errstate(divide="ignore", invalid="ignore"):
        resolved = (a > 0) & (b > 0) & (ea < MAX_REL * a) & (eb < MAX_REL * b)
    use = np.flatnonzero(_counted(sc, ref, tally) & resolved)
    se = np.hypot(ea[use], eb[use])
    corr_a = _correlation(run, tally, use)
    corr_b = _correlation(ref, tally, use)
    d_cov = corr_a * np.outer(ea[use], ea[use]) + (corr_a if corr_b is None else corr_b) * np.outer(eb[use], eb[use])
    weights = np.clip(np.linalg.eigvalsh(d_cov / np.outer(se, se)), 0.0, None)
    x = 0.5 * (run.arrays[f"{tally}/x_edges"][1:] + run.arrays[f"{tally}/x_edges"][:-1])
    return ErrorBarCheck(x=x[use], z=(a[use] - b[use]) / se, flagged=run.heavy_tail(tally)[use], weights=weights)


def trace_for_check(sc: Scene, variance, seed: int, max_photons: int, time_limit: float | None = None) -> Result:
    """A run of scene ``sc`` with its tallies, batches and target, but technique ``variance`` (None:
    analog), seed ``seed`` and a photon cap ``max_photons`` (the target's time limit replaced by
    ``time_limit``): the same seed gives the same run unless the time limit stops it. The run keeps
    the batch sums of its plane tally, which the check needs."""
    target = replace(sc.target(), time_limit=time_limit, max_photons=int(max_photons))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", TargetNotMet)
        return simulate(sc.medium, sc.theta_i, None, seed, sc.tally_spec(), progress=False, batches=sc.batches,
                        variance=variance, target=target, geometry=sc.geometry)


def offered() -> list[str]:
    """The techniques ``trace --variance`` offers: every registered one but ``stored`` (whose
    windows come from a run file)."""
    return [n for n in _variance.names() if n != "stored"]


def independent_estimate(sc: Scene, ref: Result, technique: str, seed: int, max_photons: int) -> tuple[Result, str]:
    """(estimate, its name) that a run of ``technique`` is held against: the stored reference
    ``ref`` when another technique made it (``"store"``), else a run of another technique with
    ``seed`` and the photon cap ``max_photons`` (:data:`STAND_INS`: the Dwivedi walk, or the
    adjoint's windows for the Dwivedi walk itself). Not an analog run: at a cap of tens of seconds
    its far bins hold a few rare scores each, their batch sums too skewed for a chi-square
    (measured on paper-sa1-t45-eta1, 2e6 analog photons: the pilot windows scored 6.9 against it,
    every worst bin high, i.e. the analog bins low)."""
    made_by = (ref.options.get("variance") or {}).get("method")
    if made_by != technique:
        return ref, "store"
    other = next(t for t in STAND_INS if t != technique)
    return trace_for_check(sc, other, seed, max_photons), other
