"""Whether a technique's error bars are honest: a run held bin by bin against an independent one (issue 30).

A run of a scene made with a variance technique (``montecarlo.variance``) is held against an
independent estimate of the same bins: the stored reference when another technique made it, else
a run of another technique (:func:`independent_estimate`). Over the bins the scene's target counts (its distance range and floor, read off the
reference) and that both runs resolve (relative standard error below :data:`MAX_REL`, so that each
difference is close to normal), with both standard errors,

    z_i = (a_i - b_i) / sqrt(se_a,i² + se_b,i²),   chi² = Σ z_i².

Honest error bars give E[chi²] = k, the number of bins. The bins of one run are correlated (a
photon's next-event scores land in several bins), so chi² is not chi²(k): for z ~ N(0, R) it has
mean k and variance 2 tr(R²). Its law is taken as c · chi²(ν) with the same two moments,
c = tr(R²) / k and ν = k² / tr(R²) (Satterthwaite 1946, "An approximate distribution of
estimates of variance components", Biometrics Bull. 2(6)), R the correlation matrix of the
difference: the run's own batch covariance (:func:`montecarlo.precision.batch_covariance`) plus
the reference's standard errors with the same correlation (as tests/profiles/test_fresh_runs.py
takes it). The band of chi²/k at a two-sided false-failure rate α is then
[c · chi²_ν(α/2) / k, c · chi²_ν(1 - α/2) / k].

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
    ``chi2`` = Σ z², ``dof`` = the bins compared; ``scale`` and ``nu``: the moment-matched law
    chi² ~ scale · chi²(nu) of correlated bins."""

    x: np.ndarray
    z: np.ndarray
    flagged: np.ndarray
    scale: float
    nu: float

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
        return chi2_band(self.dof, self.scale, self.nu, alpha)

    def p_value(self) -> float:
        """Upper tail probability of chi² under honest error bars (small: error bars too small)."""
        return float(stats.chi2.sf(self.chi2 / self.scale, self.nu))


def chi2_band(k: int, scale: float, nu: float, alpha: float) -> tuple[float, float]:
    """[lo, hi] of chi²/k for chi² ~ scale · chi²(nu), holding with probability 1 - ``alpha``."""
    return (scale * float(stats.chi2.ppf(alpha / 2, nu)) / k, scale * float(stats.chi2.ppf(1 - alpha / 2, nu)) / k)


def _counted(sc: Scene, ref: Result, tally: str) -> np.ndarray:
    """The bins the scene's target counts, judged on the reference: distance in [r_min, r_max],
    value at least the floor."""
    t = sc.target()
    v, _ = ref.value(tally)
    d = bin_distances(ref.tallies, tally)
    return (v >= t.floor) & (d >= t.r_min) & (d <= t.r_max)


def held_against(sc: Scene, run: Result, ref: Result) -> ErrorBarCheck:
    """``run`` held against the independent ``ref`` (same scene ``sc``, same bins) on the plane
    tally over the counted, resolved bins (module docstring). The run must keep its batch sums
    (a target run does: :meth:`montecarlo.Result.batch_sums`)."""
    tally = run.tallies.plane_tally()
    (a, ea), (b, eb) = run.value(tally), ref.value(tally)
    with np.errstate(divide="ignore", invalid="ignore"):
        resolved = (a > 0) & (b > 0) & (ea < MAX_REL * a) & (eb < MAX_REL * b)
    use = np.flatnonzero(_counted(sc, ref, tally) & resolved)
    sums, n_b = run.batch_sums(tally)
    _, cov = batch_covariance(sums[:, use], n_b)
    corr = correlation_of(cov)
    se = np.hypot(ea[use], eb[use])
    d_cov = corr * np.outer(ea[use], ea[use]) + corr * np.outer(eb[use], eb[use])
    r = d_cov / np.outer(se, se)
    k, tr2 = use.size, float(np.sum(r * r))
    x = 0.5 * (run.arrays[f"{tally}/x_edges"][1:] + run.arrays[f"{tally}/x_edges"][:-1])
    return ErrorBarCheck(x=x[use], z=(a[use] - b[use]) / se, flagged=run.heavy_tail(tally)[use],
                         scale=tr2 / k if k else 1.0, nu=k * k / tr2 if k else 1.0)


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
