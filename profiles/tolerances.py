"""Tolerances of the models against the stored references (issue 4, issue 18).

Two things are kept beside this module:

- ``profiles/tolerances-scenes.npz``: the *record* of every (scene, model) pair in the model's
  domain: the per-bin relative errors of the model's bin averages on the compared bins, the
  reference's relative standard error and the bin average's own error estimate in each of them.
  :func:`check` holds a model's errors now against its record with a margin derived from the
  reference's own noise, so a broken model fails while a reference regenerated with new noise
  fails only at the rate ``ALPHA_PAIR`` = 1e-6 per pair (<= 1.1e-3 for the 1,069 pairs of the
  catalogue, union bound; Gaussian, honest standard errors assumed: were they 10% too small,
  a regeneration would fail 0.1 pairs on average).
- ``profiles/tolerances.toml``: a summary for people: the worst max and RMS relative error per
  (model, regime) with a line on why the model errs there (no test reads it as a bound).

``python -m profiles.tolerances`` measures and prints the summary; ``--write`` rewrites both
files (keeping the reasons already written).
"""

from __future__ import annotations

import argparse
import math
import tomllib
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy import stats

from bssrdf_ref.models import DomainWarning, Model, builtin_model_names, get_model, same_on_halfspace
from montecarlo.precision import batch_covariance, correlation_of

from .catalogue import scenes
from .compare import Comparison, compare, model_bin_averages, reference_order
from .store import DATA_DIR, Reference, load

__all__ = ["TOLERANCES", "RECORDS", "ALPHA_PAIR", "Measured", "Tolerance", "Record", "Drift",
           "tolerances", "in_domain", "measure_pair", "record_of", "records", "write_records", "drift", "drift_of",
           "bin_correlation",
           "check", "nonfinite_message", "measure", "summary", "builtin_models", "MUTATIONS", "Mutant"]

TOLERANCES = Path(__file__).with_name("tolerances.toml")
RECORDS = Path(__file__).with_name("tolerances-scenes.npz")

#: false-failure rate of :func:`check` for one (scene, model) pair when the scene's reference is
#: regenerated with new noise: half to the chi-square, half to the weighted mean shift
ALPHA_PAIR = 1e-6


@dataclass(frozen=True)
class Tolerance:
    """A (model, regime) line of the summary: the worst max and RMS relative error measured."""

    max_rel_error: float
    rms_rel_error: float
    reason: str


def tolerances(path: Path | str = TOLERANCES) -> dict[tuple[str, str], Tolerance]:
    """(model, regime) -> Tolerance, from the TOML summary."""
    with open(path, "rb") as fh:
        doc = tomllib.load(fh)
    out = {}
    for model, regimes in doc.get("tolerance", {}).items():
        for regime, t in regimes.items():
            out[(model, regime)] = Tolerance(float(t["max"]), float(t["rms"]), str(t["reason"]))
    return out


def in_domain(model, sc) -> bool:
    """A (model, scene) pair is checked when the model claims the scene's medium and angle."""
    return not model.domain_issues(sc.medium, sc.theta_i)


@dataclass(frozen=True)
class Measured:
    """A model's bin averages on a reference, compared: the :class:`~profiles.Comparison` and the
    bin averages' own relative error estimates (:class:`profiles.bin_average.BinAverages`)."""

    comparison: Comparison
    curve_rel_err: np.ndarray  # per bin: estimated |error| of the bin average / |bin average|


def measure_pair(model, ref: Reference) -> Measured:
    """``model``'s converged bin averages (:func:`profiles.compare.model_bin_averages`) against the
    reference view of :func:`profiles.reference_order`, domain warnings silenced."""
    order = reference_order(model)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DomainWarning)
        avg = model_bin_averages(model, ref, order)
    with np.errstate(divide="ignore", invalid="ignore"):
        rel_err = np.where(avg.values != 0, np.abs(avg.errors / avg.values), 0.0)
    return Measured(compare(avg.values, ref, order=order), rel_err)


def _ref_rel_se(ref: Reference, order: str) -> np.ndarray:
    _, rd, err = ref.profile(order)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(rd > 0, err / rd, np.inf)


@dataclass(frozen=True)
class Record:
    """What was measured for one model on one scene: the compared ``bins`` (indices into the
    reference's x bins), the model's relative error in each (``rel_error``), the reference's
    relative standard error there (``ref_rel_se``) and the bin average's own relative error
    estimate (``curve_rel_err``); ``x``, the bins' centres, ties the indices to the reference's grid."""

    bins: np.ndarray
    rel_error: np.ndarray
    ref_rel_se: np.ndarray
    curve_rel_err: np.ndarray
    x: np.ndarray


def record_of(model, ref: Reference, m: Measured | None = None) -> Record:
    """The record of ``model`` on ``ref`` (``m``: its measurement, when already made)."""
    m = measure_pair(model, ref) if m is None else m
    c = m.comparison
    if c.nonfinite_x:
        raise ValueError(nonfinite_message(model.name, ref.scene.name, c))
    bins = np.flatnonzero(np.isfinite(c.rel_error))
    return Record(bins, c.rel_error[bins], _ref_rel_se(ref, reference_order(model))[bins], m.curve_rel_err[bins],
                  ref.x[bins])


def write_records(recs: dict[tuple[str, str], Record], path: Path | str = RECORDS) -> None:
    """Store records ((scene, model) -> Record) in one compressed npz: the pairs' names, their
    slices, and the concatenated bins (int16), errors (float64), reference standard errors and
    bin-average error estimates and bin centres (float32)."""
    keys = sorted(recs)
    n = np.cumsum([0] + [recs[k].bins.size for k in keys])
    cat = (lambda f, dt: np.concatenate([np.asarray(f(recs[k]), dtype=dt) for k in keys])) if keys else \
        (lambda f, dt: np.zeros(0, dtype=dt))
    np.savez_compressed(path, scene=np.array([k[0] for k in keys]), model=np.array([k[1] for k in keys]),
                        start=n[:-1].astype(np.int32), stop=n[1:].astype(np.int32),
                        bins=cat(lambda r: r.bins, np.int16), rel_error=cat(lambda r: r.rel_error, np.float64),
                        ref_rel_se=cat(lambda r: r.ref_rel_se, np.float32),
                        curve_rel_err=cat(lambda r: r.curve_rel_err, np.float32), x=cat(lambda r: r.x, np.float32))


def records(path: Path | str = RECORDS) -> dict[tuple[str, str], Record]:
    """(scene, model) -> Record, as :func:`write_records` stored them."""
    with np.load(path) as z:
        d = {k: z[k] for k in z.files}
    return {(str(s), str(m)): Record(d["bins"][a:b].astype(np.intp), d["rel_error"][a:b],
                                     d["ref_rel_se"][a:b].astype(np.float64),
                                     d["curve_rel_err"][a:b].astype(np.float64), d["x"][a:b].astype(np.float64))
            for s, m, a, b in zip(d["scene"], d["model"], d["start"], d["stop"])}


@dataclass(frozen=True)
class Drift:
    """How far a model's errors moved from their record, in units of the noise allowed.

    ``chi2`` over the ``bins`` compared both then and now, of z = (r_now - r_rec) / sigma with
    sigma = (1 + r_rec) sqrt(s_rec² + s_now² + a_rec² + a_now²) (s: the reference's relative
    standard errors, a: the bin averages' relative error estimates); ``shift``: the
    inverse-variance weighted mean of (r_now - r_rec)/(1 + r_rec) over its standard error (the test
    for a change of scale), that standard error with the bins' correlation where it is known
    (:func:`drift_of`).
    """

    bins: int
    chi2: float
    shift: float
    worst_x: float  # x of the bin with the largest |z|
    alpha: float

    @property
    def chi2_limit(self) -> float:
        return float(stats.chi2.isf(self.alpha / 2, self.bins)) if self.bins else math.inf

    @property
    def shift_limit(self) -> float:
        return float(stats.norm.isf(self.alpha / 4))

    @property
    def ok(self) -> bool:
        return self.bins > 0 and self.chi2 <= self.chi2_limit and abs(self.shift) <= self.shift_limit

    def describe(self) -> str:
        return (f"chi2 {self.chi2:.1f} on {self.bins} bins (limit {self.chi2_limit:.1f}), mean shift "
                f"{self.shift:+.1f} sigma (limit {self.shift_limit:.1f}), worst bin x = {self.worst_x:g}")


def drift(rec: Record, m: Measured, ref: Reference, order: str, alpha: float = ALPHA_PAIR) -> Drift:
    """The :class:`Drift` of the measurement ``m`` (now, on ``ref``) from the record ``rec``.

    Regenerating the reference with new noise moves a bin's error by (1 + r)(eps_rec - eps_now),
    eps the reference's relative errors; with Gaussian, honest standard errors the chi-square has
    ``bins`` degrees of freedom and the shift is standard normal, so each limit is exceeded with
    probability alpha / 2 (union bound: the pair fails with probability <= alpha)."""
    c = m.comparison
    keep = np.isfinite(c.rel_error)[rec.bins]
    b = rec.bins[keep]
    return drift_of(rec.rel_error[keep], rec.ref_rel_se[keep], rec.curve_rel_err[keep],
                    c.rel_error[b], _ref_rel_se(ref, order)[b], m.curve_rel_err[b], ref.x[b], alpha,
                    corr=bin_correlation(ref, order, b))


def bin_correlation(ref: Reference, order: str, bins: np.ndarray) -> np.ndarray | None:
    """The correlation matrix of the reference's profile in ``bins`` (indices into its x bins),
    from the per-batch sums its run kept (:meth:`montecarlo.Result.batch_sums`, the ``all`` view
    only); None for another order or a run that kept none. Next-event bins are correlated: one
    vertex scores into every bin in reach, so a single photon family moves neighbouring bins together."""
    if order != "all" or len(bins) < 2:
        return None
    got = ref.result.batch_sums(ref.plane_tally)
    if got is None:
        return None
    sums, n_b = got
    return correlation_of(batch_covariance(np.asarray(sums)[:, np.asarray(bins)], n_b)[1])


def drift_of(r0, s0, a0, r1, s1, a1, x, alpha: float = ALPHA_PAIR, corr=None) -> Drift:
    """The :class:`Drift` of per-bin relative errors ``r1`` (reference relative standard errors
    ``s1``, bin-average relative error estimates ``a1``) from ``r0`` (``s0``, ``a0``), at ``x``.

    ``corr``: the correlation matrix of the reference's errors across the bins (None: independent
    bins), taken to be the same for the recorded reference and the present one (one scene, one
    estimator). The shift's variance is then wᵀ(S0 R S0 + S1 R S1 + A)w with the weights w = 1/τ²
    (S the diagonal of the relative standard errors, A that of the bin averages' squared error
    estimates), which for R = I is Σ w: correlated bins that move together by their shared noise
    do not pass for a change of scale. The chi-square keeps the independent-bin null."""
    r0, s0, a0, r1, s1, a1, x = (np.asarray(v, dtype=float) for v in (r0, s0, a0, r1, s1, a1, x))
    if r0.size == 0:
        return Drift(0, math.nan, math.nan, math.nan, alpha)
    scale = np.where(1 + r0 > 0, 1 + r0, 1 + r1)  # the model's value over the reference's
    tau = np.sqrt(s0**2 + s1**2 + a0**2 + a1**2)
    d = r1 - r0
    with np.errstate(divide="ignore", invalid="ignore"):
        u = np.where(d == 0, 0.0, d / scale)  # a model at 0 then and now has not moved
    z = u / tau
    w = 1 / tau**2
    if corr is None:
        var = float(np.sum(w))
    else:
        R = np.asarray(corr, dtype=float)
        if R.shape != (r0.size, r0.size):
            raise ValueError(f"corr must be ({r0.size}, {r0.size}); got {R.shape}")
        c0, c1 = w * s0, w * s1
        var = float(c0 @ R @ c0 + c1 @ R @ c1 + np.sum(w * w * (a0**2 + a1**2)))
    shift = float(np.sum(u * w) / np.sqrt(var))
    return Drift(int(r0.size), float(np.sum(z * z)), shift, float(x[np.argmax(np.abs(z))]), alpha)


def nonfinite_message(model: str, scene: str, c: Comparison) -> str:
    xs = ", ".join(f"{v:g}" for v in c.nonfinite_x[:8]) + (", ..." if len(c.nonfinite_x) > 8 else "")
    return f"{model} on {scene}: curve is NaN or infinite in {len(c.nonfinite_x)} compared bins, at x = {xs}"


def check(model, ref: Reference, rec: Record | None, m: Measured | None = None) -> str | None:
    """None when ``model`` on ``ref`` stays within its record's noise; else why it fails: a
    non-finite curve in a compared bin (naming the bins), no record, or a :class:`Drift` beyond
    its limits. ``m``: the measurement of :func:`measure_pair`, when already made."""
    m = measure_pair(model, ref) if m is None else m
    c = m.comparison
    where = f"{model.name} on {ref.scene.name}"
    if c.nonfinite_x:
        return nonfinite_message(model.name, ref.scene.name, c)
    if rec is None:
        return f"{where}: no record in {RECORDS.name} (python -m profiles.tolerances --write)"
    if rec.bins.size == 0 and c.bins == 0:
        return None
    x = ref.x
    if rec.bins.size and (rec.bins.max() >= x.size or not np.allclose(x[rec.bins], rec.x, rtol=1e-6, atol=1e-6)):
        return f"{where}: the reference's x bins are not those of the record (python -m profiles.tolerances --write)"
    dr = drift(rec, m, ref, reference_order(model))
    if dr.bins == 0:
        return f"{where}: none of the {rec.bins.size} recorded bins is compared now ({c.bins} are)"
    return None if dr.ok else f"{where} moved from its record: {dr.describe()}"


def builtin_models() -> list[Model]:
    """The built-in models recorded on the catalogue's scenes, all half-spaces: plug-ins are not
    recorded, nor a model whose half-space curve is another's (the multipole, the standard
    dipole there: :func:`bssrdf_ref.models.same_on_halfspace`)."""
    return [get_model(n) for n in builtin_model_names() if same_on_halfspace(n) is None]


def measure(data_dir: Path | str = DATA_DIR, models=None) -> dict[tuple[str, str], Record]:
    """The record of every stored scene and every model in its domain: (scene, model) -> Record."""
    models = builtin_models() if models is None else models
    out = {}
    for name, sc in scenes(geometry="halfspace").items():
        try:
            ref = load(name, data_dir)
        except ValueError:
            continue
        for m in models:
            if in_domain(m, sc):
                out[(name, m.name)] = record_of(m, ref)
    return out


def summary(recs: dict[tuple[str, str], Record]) -> dict[tuple[str, str], dict]:
    """Worst max and RMS relative error per (model, regime), over the recorded scenes."""
    cat = scenes()
    worst: dict[tuple[str, str], dict] = {}
    for (name, model), r in sorted(recs.items()):
        if r.bins.size == 0:
            continue
        mx, rms = float(np.max(np.abs(r.rel_error))), float(np.sqrt(np.mean(r.rel_error**2)))
        w = worst.setdefault((model, cat[name].regime), {"max": 0.0, "rms": 0.0, "scene_max": "", "scenes": 0})
        w["scenes"] += 1
        if mx > w["max"]:
            w["max"], w["scene_max"] = mx, name
        w["rms"] = max(w["rms"], rms)
    return worst


#: the breakages :func:`check` must catch (issue 18): name -> what the mutant returns
MUTATIONS = {
    "x0.9": "the model's Rd scaled by 0.9",
    "x1.5": "the model's Rd scaled by 1.5",
    "forward-zero": "the model's Rd, set to 0 on the forward half x > 0",
    "nan-bins": "the model's Rd, NaN in every other x bin of the reference",
}


class Mutant(Model):
    """``base`` broken as ``MUTATIONS[kind]`` says; ``x_edges``: the bins of ``nan-bins``."""

    def __init__(self, base: Model, kind: str, x_edges=None):
        if kind not in MUTATIONS:
            raise ValueError(f"kind must be one of {', '.join(MUTATIONS)}; got {kind!r}")
        if kind == "nan-bins" and x_edges is None:
            raise ValueError("x_edges must be given for kind 'nan-bins'")
        self.base, self.kind, self.x_edges = base, kind, None if x_edges is None else np.asarray(x_edges)
        self.name, self.label, self.orders = f"{base.name}~{kind}", f"{base.label} ({kind})", base.orders
        self.directional = base.directional

    def domain_issues(self, medium, theta_i=0.0):
        return self.base.domain_issues(medium, theta_i)

    def _rd(self, medium, x, y, theta_i):
        v = self.base.rd(medium, x, y, theta_i)
        if self.kind == "nan-bins":
            return np.where(np.searchsorted(self.x_edges, x) % 2 == 0, np.nan, v)
        if self.kind == "forward-zero":
            return np.where(x > 0, 0.0, v)
        return v * (0.9 if self.kind == "x0.9" else 1.5)


#: why each model errs, by regime ("*" = any regime); the text written beside each tolerance
REASONS = {
    "standard-dipole": {
        "*": "point source at one mean free path and classical A: misses the near field and single scattering",
        "low-albedo": "diffusion fails at alpha' <= 0.5: the classical sigma_tr decays too slowly/fast against transport",
        "oblique": "radially symmetric: ignores the forward shift of an oblique beam (only T12 sees theta_i)",
        "stress": "alpha' <= 0.5, theta_i = 80, g = 0.9: far outside diffusion; radial model for grazing light",
        "anisotropic": "similarity (reduced) coefficients stand in for g up to 0.9; point source",
        "grazing": "radially symmetric for grazing light: the profile shifts far forward, the model does not",
    },
    "better-dipole": {
        "*": "alpha'^2 source (orders >= 2 only) and Grosjean D: low near the entry point where single scattering dominates",
        "low-albedo": "alpha'^2 source leaves out most of the light at low albedo (single scattering dominates)",
        "oblique": "radially symmetric: ignores the forward shift of an oblique beam",
        "stress": "alpha' <= 0.5 at grazing light: orders >= 2 only, radial",
        "grazing": "radially symmetric for grazing light: the profile shifts far forward, the model does not",
    },
    "quantized-diffusion": {
        "*": "extended source and sum of Gaussians: good shape, golden-ratio quantization bias ~2%, no single scattering",
        "low-albedo": "Gaussian tails overshoot in strongly absorbing media far from the beam (QD's known far-field bias)",
        "oblique": "radially symmetric: ignores the forward shift of an oblique beam",
        "stress": "alpha' <= 0.5 at grazing light: diffusion and radial symmetry both fail",
        "grazing": "radially symmetric for grazing light: the profile shifts far forward, the model does not",
    },
    "photon-beam-diffusion": {
        "*": "beam of kappa-corrected dipoles plus exact single scattering: double counts part of single scattering (+10% total)",
        "oblique": "sources along the refracted beam (our reading of the paper's Fig. 1c); dipoles still diffusive",
        "low-albedo": "diffusion dipoles at low albedo; the single-scattering term is exact",
        "stress": "alpha' <= 0.5 at grazing light: dipole part far outside diffusion",
        "grazing": "grazing light: dipoles along a beam that runs almost parallel to the surface",
    },
    "directional-dipole": {
        "*": "as published: no alpha' factor and a ray source reaching the surface make it too bright near the entry point",
        "low-albedo": "no alpha' factor: the ray source emits the whole refracted power at any albedo (large excess)",
        "stress": "clamped to 0 over the backward side at grazing light and low albedo",
        "grazing": "clamped to 0 on the backward side at grazing light; no alpha' factor",
    },
    "burley": {
        "*": "A from the exact normal-incidence albedo, shape from the memo's s(A) fit to searchlight Monte Carlo",
        "oblique": "radially symmetric and A at normal incidence: no forward shift, no angle dependence beyond T12",
        "stress": "grazing light at low albedo with g = 0.9: the fit never saw these",
        "anisotropic": "similarity albedo alpha' for g up to 0.9 stands in for the anisotropic profile",
        "grazing": "radially symmetric and A at normal incidence, for grazing light",
        "low-albedo": "the memo's s(A) fit is loosest at low A, where single scattering shapes the profile",
    },
    "single-scattering": {
        "*": "exact first-order term: differs from the single-order reference by the reference's noise only",
    },
}


def reason(model: str, regime: str) -> str:
    r = REASONS.get(model, {})
    return r.get(regime, r.get("*", ""))


def write(worst: dict, path: Path | str = TOLERANCES) -> None:
    """Rewrite the TOML summary from :func:`summary` (keeping reasons already written)."""
    old = tolerances(path) if Path(path).exists() else {}
    lines = [
        "# Errors of each model against the stored references, per regime (profiles/scenes.toml): a summary",
        "# for people. max/rms: the worst max and worst RMS relative error over the regime's in-domain scenes",
        "# (bins with |x| in [0.5, 16] mean free paths, reference stderr < 5%, not heavy-tailed).",
        f"# The test holds every scene's per-bin errors against its record ({RECORDS.name}) instead:",
        "# tests/profiles/test_tolerances.py. Measured by `python -m profiles.tolerances --write`.",
        "",
    ]
    for (model, regime), w in sorted(worst.items()):
        kept = old.get((model, regime))
        text = kept.reason if kept and not kept.reason.startswith("TODO") else reason(model, regime)
        text = text or "TODO: why this model errs in this regime"
        lines += [f"[tolerance.{model}.{regime}]",
                  f"max = {w['max']:.4f}  # {w['scene_max']}, {w['scenes']} scenes",
                  f"rms = {w['rms']:.4f}",
                  f"reason = \"{text}\"", ""]
    Path(path).write_text("\n".join(lines))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m profiles.tolerances", description=__doc__)
    ap.add_argument("--write", action="store_true",
                    help=f"rewrite {RECORDS.name} (the per-scene records) and {TOLERANCES.name} (the summary)")
    args = ap.parse_args(argv)
    recs = measure()
    worst = summary(recs)
    for (model, regime), w in sorted(worst.items()):
        print(f"{model:24s} {regime:12s} max {w['max']:8.4f} ({w['scene_max']})  rms {w['rms']:8.4f}  "
              f"[{w['scenes']} scenes]")
    if args.write:
        write_records(recs)
        write(worst)
        print(f"wrote {RECORDS} ({len(recs)} pairs, {RECORDS.stat().st_size / 1e3:.0f} kB) and {TOLERANCES}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
