"""The slab atlas (issue 27): where each model stops holding as a slab thins (the data; the
figures, tables and files: :mod:`reports.slab_figures`).

The scenes are the catalogue's slabs (``profiles.scenes(geometry="slab")``): σt' = 1, g = 0, the
medium -T < z < 0 with T = τ mean free paths, for each reduced albedo α' and each case (θi, η) of
the catalogue; reflectance R on the top face and diffuse transmittance T on the bottom (the
unscattered beam is a total of its own and in neither). What the atlas shows:

- **Totals against τ** (:func:`totals_data`): the tracer's R and T with their standard errors,
  adding-doubling's exact slab totals (:func:`bssrdf_ref.adding_doubling.slab_totals`) and its
  half-space limit, and every model's totals. A half-space model gives its half-space reflectance
  on a slab (``Model.exitance``: it ignores the thickness), a flat line, and no transmittance.
- **RMS profile error against τ** (:func:`rms_data`): ``profiles.compare`` of each model's R(x)
  and T(x) on the slab's bins (|x| in [0.5, 8] mean free paths), a map of models × τ per albedo.
- **Thresholds** (:func:`threshold_rows`): per model, albedo and case, the thickness from which the
  model holds, i.e. its total's relative error and its RMS profile error both within
  :data:`TOLERANCE` (5%) at that τ and at every thicker one of the catalogue (:func:`holds_from`);
  below it they pass 5%. Beside them, the thickness below which an *exact* half-space total is off
  by more than 5% (R_halfspace / R_slab - 1 > 5%, adding-doubling), a bound no half-space model
  can beat, and the thickness below which the diffuse transmittance is more than 5% of the light
  that leaves (T / (R + T), which a half-space model does not have).
- **Deficit laws** (:func:`deficit_data`, :func:`fit_decay`): the rates k of
  R_halfspace - R_slab ∝ e^(-k τ_d) and T ∝ e^(-k τ_d) fitted to the tracer, with τ_d = T / ℓ_d,
  ℓ_d = 1/σtr the diffusion length, σtr = sqrt(3 σa σt'); here τ_d = τ sqrt(3 (1 - α')). Diffusion
  gives k = 2 and 1; transport's asymptotic rates are 2 σt'/(ν0 σtr) and σt'/(ν0 σtr), ν0 the
  discrete eigenvalue of isotropic scattering at α' (:func:`montecarlo.variance.eigenvalue.dwivedi_nu`,
  the deepest mode's decay e^(-σt' z / ν0)).

Single scattering (``single-scattering``) enters with its closed-form totals R1 and T1 only: its
profile on a thin slab at η = 1.3 sums many internally reflected paths per point and took 183 s
of one core for one face of one scene (slab-ap0p5-tau0p25-t0-eta1p3, measured under a load of 8 on
this 2-core machine), beyond the report's budget; its profiles are held against the tracer's
order-1 tallies by tests/models/test_single_scattering_slab.py. Every model is held against all
scattering orders here (the light a renderer must reproduce), single scattering too.
"""

from __future__ import annotations

import hashlib
import json
import math
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

import profiles
from bssrdf_ref.geometry import Slab
from bssrdf_ref.models import builtin_model_names, get_model

from .common import crossing, holds_from

__all__ = ["TOLERANCE", "RESOLVED", "SIDES", "TOTALS_ONLY", "SlabGrid", "slab_grid", "atlas_models",
           "profile_models", "prepare", "adding_doubling_totals", "totals_data", "rms_data", "holds_from",
           "crossing", "Threshold", "threshold", "threshold_rows", "DecayFit", "fit_decay", "fit_window", "P_MIN",
           "transport_rate",
           "deficit_data", "missing_scenes", "FIGURES"]

#: the relative error (of the total, and RMS over the profile's bins) within which a model holds
TOLERANCE = 0.05
#: a deficit or a transmittance enters the rate fit where it is at least this many standard errors
RESOLVED = 3.0
SIDES = ("reflect", "transmit")
SIDE_LETTER = {"reflect": "R", "transmit": "T"}
#: models evaluated by their closed-form totals only (module docstring: a profile costs minutes)
TOTALS_ONLY = ("single-scattering",)
#: diffusion's rates of the deficit laws in τ_d = T σtr
DIFFUSION_RATE = {"reflect": 2.0, "transmit": 1.0}
FIGURES = ("slab-totals-reflect", "slab-totals-transmit", "slab-rms-map", "slab-deficit-laws")


# ---- the scenes ------------------------------------------------------------------------------
@dataclass(frozen=True)
class SlabGrid:
    """The catalogue's slab scenes on their grid: ``cases`` (θi, η), ``albedos`` α', ``taus`` τ =
    T σt', and ``names[(case, albedo, tau)]`` the scene (where the catalogue has it)."""

    cases: tuple[tuple[float, float], ...]
    albedos: tuple[float, ...]
    taus: tuple[float, ...]
    names: dict = field(default_factory=dict)

    def scene(self, case, albedo, tau) -> str | None:
        return self.names.get((case, albedo, tau))

    def column(self, case, albedo) -> list[str | None]:
        """The scenes of one (case, albedo), thinnest first (None where the catalogue has none)."""
        return [self.scene(case, albedo, t) for t in self.taus]

    def all_names(self) -> list[str]:
        return [n for c in self.cases for a in self.albedos for n in self.column(c, a) if n]


def _tau(sc) -> float:
    return round(sc.geometry.thickness * sc.medium.sigma_t_reduced, 9)


def slab_grid(scenes=None) -> SlabGrid:
    """The grid of the slab scenes (default: the catalogue's), cases in catalogue order."""
    scenes = profiles.scenes(geometry="slab") if scenes is None else scenes
    names, cases, albedos, taus = {}, [], set(), set()
    for n, sc in scenes.items():
        case = (float(sc.theta_i), float(sc.medium.eta))
        if case not in cases:
            cases.append(case)
        a, t = round(sc.medium.albedo_reduced, 9), _tau(sc)
        albedos.add(a)
        taus.add(t)
        names[(case, a, t)] = n
    return SlabGrid(tuple(cases), tuple(sorted(albedos)), tuple(sorted(taus)), names)


def case_label(case) -> str:
    return f"θi = {case[0]:g}°, η = {case[1]:g}"


def atlas_models(ev) -> list[str]:
    """The report's models (half-space models among them), then the built-in models derived for
    slabs (the multipole, single scattering) that the report does not list."""
    slab = [m for m in builtin_model_names() if get_model(m).derived_for(Slab(1.0))]
    return list(ev.models) + [m for m in slab if m not in ev.models]


def profile_models(ev) -> list[str]:
    """The models whose profiles the atlas evaluates: :func:`atlas_models` but :data:`TOTALS_ONLY`."""
    return [m for m in atlas_models(ev) if m not in TOTALS_ONLY]


def prepare(ev, names=None) -> None:
    """Evaluate every profile model on both faces of the slab scenes ``names`` (default every
    slab scene) that have a reference: in the report's parent process, before the families fork."""
    names = slab_grid().all_names() if names is None else names
    ev.prepare(ev.refs.available(names), models=profile_models(ev), sides=SIDES)


def missing_scenes(ev, grid: SlabGrid) -> list[str]:
    return [n for n in grid.all_names() if ev.refs.get(n) is None]


# ---- adding-doubling ---------------------------------------------------------------------------
def _ad_source_hash() -> str:
    import bssrdf_ref.adding_doubling as ad

    return hashlib.sha256(Path(ad.__file__).read_bytes()).hexdigest()[:16]


def adding_doubling_totals(grid: SlabGrid, cache_path=None, cells=None) -> dict:
    """Exact totals of the scenes of ``grid`` and of their half-space: {"slab": {scene: (R, R_err,
    T, T_err)}, "halfspace": {(case, albedo): R}} or {"error": why} when adding-doubling cannot run
    (iadpython missing). ``cells``: the (case, albedo) to compute (default all; the report asks for
    those with a reference, each cell 0.2-0.3 s of one core per scene). Cached in ``cache_path``
    (JSON) under a hash of the adding-doubling source."""
    try:
        from bssrdf_ref.adding_doubling import slab_totals, total_reflectance
    except ImportError as exc:  # pragma: no cover - the module itself imports without iadpython
        return {"error": str(exc)}
    key = _ad_source_hash()
    cache = {}
    if cache_path is not None and Path(cache_path).exists():
        try:
            doc = json.loads(Path(cache_path).read_text())
            cache = doc.get("values", {}) if doc.get("hash") == key else {}
        except (OSError, json.JSONDecodeError):
            cache = {}
    dirty = False
    out = {"slab": {}, "halfspace": {}}
    try:
        for case in grid.cases:
            for a in grid.albedos:
                names = [n for n in grid.column(case, a) if n]
                if not names or (cells is not None and (case, a) not in cells):
                    continue
                sc0 = profiles.scene(names[0])
                hk = f"halfspace|{json.dumps(sc0.medium.as_dict(), sort_keys=True)}|{sc0.theta_i!r}"
                if hk not in cache:
                    cache[hk], dirty = total_reflectance(sc0.medium, sc0.theta_i), True
                out["halfspace"][(case, a)] = cache[hk]
                for n in names:
                    sc = profiles.scene(n)
                    sk = (f"slab|{json.dumps(sc.medium.as_dict(), sort_keys=True)}|{sc.theta_i!r}|"
                          f"{json.dumps(sc.geometry.to_dict(), sort_keys=True)}")
                    if sk not in cache:
                        s = slab_totals(sc.medium, sc.geometry.thickness, sc.theta_i, sc.geometry.eta_below)
                        cache[sk], dirty = [s.R, s.R_error, s.T, s.T_error], True
                    out["slab"][n] = tuple(cache[sk])
    except ImportError as exc:
        return {"error": str(exc).splitlines()[0]}
    if dirty and cache_path is not None:
        Path(cache_path).parent.mkdir(parents=True, exist_ok=True)
        tmp = Path(cache_path).with_suffix(".tmp")
        tmp.write_text(json.dumps({"hash": key, "values": cache}, indent=0, sort_keys=True))
        tmp.replace(cache_path)
    return out


# ---- totals and profile errors -------------------------------------------------------------------
def _model_total(ev, model: str, name: str, side: str):
    """(total, status) of ``model`` on ``side`` of scene ``name``: from the evaluation, or for
    :data:`TOTALS_ONLY` models their closed form; None where the model lacks the side."""
    sc = profiles.scene(name)
    m = get_model(model)
    if not m.supports(sc.geometry, side):
        return None, "unsupported"
    if model in TOTALS_ONLY:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            try:
                return float(m.total_on(sc.medium, sc.theta_i, sc.geometry, side)), "ok"
            except Exception as exc:  # a model's failure is its status, not the report's
                return None, f"error: {type(exc).__name__}: {exc}"
    e = ev.evaluation(model, name, side)
    return (e.total, "ok") if e.status == "ok" else (None, e.status)


def _rel(value, ref):
    if value is None or ref is None or not ref:
        return float("nan")
    return float(value / ref - 1.0)


def totals_data(ev, grid: SlabGrid, case, albedo, ad: dict | None = None) -> dict:
    """The totals of one (case, albedo) against τ: the tracer's (value, standard error) per side,
    adding-doubling's, the half-space's, and per model its totals and their relative errors
    against the tracer (NaN where there is no reference or no value)."""
    names = grid.column(case, albedo)
    nt = len(grid.taus)
    d = {"case": case, "albedo": albedo, "taus": np.array(grid.taus), "scenes": names, "tracer": {}, "ad": {},
         "models": {}, "halfspace": float("nan")}
    for side in SIDES:
        v, e = np.full(nt, np.nan), np.full(nt, np.nan)
        for j, n in enumerate(names):
            ref = ev.refs.get(n) if n else None
            if ref is not None:
                v[j], e[j] = ref.result.total("all", side)
        d["tracer"][side] = (v, e)
        adv, ade = np.full(nt, np.nan), np.full(nt, np.nan)
        if ad and "slab" in ad:
            for j, n in enumerate(names):
                if n in ad["slab"]:
                    r = ad["slab"][n]
                    adv[j], ade[j] = (r[0], r[1]) if side == "reflect" else (r[2], r[3])
        d["ad"][side] = (adv, ade)
    if ad and "halfspace" in ad:
        d["halfspace"] = float(ad["halfspace"].get((case, albedo), np.nan))
    for m in atlas_models(ev):
        md = {}
        for side in SIDES:
            tot, err, st = np.full(nt, np.nan), np.full(nt, np.nan), []
            for j, n in enumerate(names):
                if n is None or ev.refs.get(n) is None:
                    st.append("missing")
                    continue
                t, s = _model_total(ev, m, n, side)
                st.append(s)
                if t is not None:
                    tot[j] = t
                    err[j] = _rel(t, d["tracer"][side][0][j])
            md[side] = {"total": tot, "rel_error": err, "status": st}
        md["derived_for_slab"] = get_model(m).derived_for(Slab(1.0))
        d["models"][m] = md
    return d


def rms_data(ev, grid: SlabGrid, case, albedo) -> dict:
    """RMS relative profile error per profile model and side against τ (``profiles.compare`` of the
    evaluation against all orders), with the status of each cell and the bins compared."""
    names = grid.column(case, albedo)
    nt = len(grid.taus)
    out = {"case": case, "albedo": albedo, "taus": np.array(grid.taus), "models": {}}
    for m in profile_models(ev):
        md = {}
        for side in SIDES:
            rms, bins, st = np.full(nt, np.nan), np.zeros(nt, int), []
            for j, n in enumerate(names):
                ref = ev.refs.get(n) if n else None
                if ref is None:
                    st.append("missing")
                    continue
                e = ev.evaluation(m, n, side)
                st.append(e.status)
                if e.status != "ok":
                    continue
                c = profiles.compare(e.curve, ref, side=side, x_range=(0.5, 16.0))
                rms[j], bins[j] = c.rms_rel_error, c.bins
            md[side] = {"rms": rms, "bins": bins, "status": st}
        out["models"][m] = md
    return out


# ---- thresholds --------------------------------------------------------------------------------
@dataclass(frozen=True)
class Threshold:
    """Where one model holds on one face of one (case, albedo): :func:`holds_from` of the combined
    test and of each part (the total, the RMS), the τ where it fails, and the interpolated crossing
    of the combined error max(|total error|, RMS)."""

    holds_from: float | None
    total_from: float | None
    rms_from: float | None
    fails_at: tuple[float, ...]
    crossing: float | None
    known: int  # the thicknesses with both errors known

    def text(self, taus) -> str:
        """A table cell: ``τ ≥ 2 (≈ 1.4)``, ``every τ``, ``none`` or ``no data``."""
        if not self.known:
            return "no data"
        if self.holds_from is None:
            return "none"
        if not any(t < self.holds_from for t in self.fails_at):
            return "every τ" if self.holds_from == min(taus) else f"τ ≥ {self.holds_from:g}"
        s = f"τ ≥ {self.holds_from:g}"
        if self.crossing is not None:
            s += f" (≈ {self.crossing:.2g})"
        return s


def threshold(taus, total_error, rms, tolerance: float = TOLERANCE) -> Threshold:
    """The :class:`Threshold` of the relative errors of a total and the RMS profile errors against
    ``taus`` (NaN where unknown). With ``rms`` None, the total alone decides."""
    taus = np.asarray(taus, float)
    te = np.abs(np.asarray(total_error, float))
    re = np.full(taus.shape, 0.0) if rms is None else np.asarray(rms, float)
    both = np.isfinite(te) & np.isfinite(re)

    def ok_of(v, known):
        return [None if not k else bool(x <= tolerance) for x, k in zip(v, known)]

    comb = np.where(both, np.maximum(te, re), np.nan)
    ok = ok_of(comb, both)
    return Threshold(holds_from(taus, ok), holds_from(taus, ok_of(te, np.isfinite(te))),
                     None if rms is None else holds_from(taus, ok_of(re, np.isfinite(re))),
                     tuple(float(t) for t, o in zip(taus, ok) if o is False), crossing(taus, comb, tolerance),
                     int(both.sum()))


def exact_halfspace_errors(totals: dict) -> dict:
    """From :func:`totals_data`: R_halfspace / R_slab - 1 (adding-doubling, exact), the error an exact
    half-space model's total makes, and T / (R + T) (adding-doubling), the share of the light that
    leaves which a half-space model has no face for; NaN where adding-doubling did not run."""
    r, t = totals["ad"]["reflect"][0], totals["ad"]["transmit"][0]
    with np.errstate(invalid="ignore", divide="ignore"):
        return {"halfspace": totals["halfspace"] / r - 1.0, "transmitted_share": t / (r + t)}


def _exp_crossing(taus, values, level: float) -> float | None:
    """The τ where ``values`` (decreasing through ``level`` as τ grows, near exponentially) equal
    ``level``, by linear interpolation of log values in τ between the bracketing grid points."""
    taus, v = np.asarray(taus, float), np.asarray(values, float)
    for i in range(len(taus) - 1):
        a, b = v[i], v[i + 1]
        if np.isfinite(a) and np.isfinite(b) and a > level >= b and b > 0:
            f = (math.log(level) - math.log(a)) / (math.log(b) - math.log(a))
            return float(taus[i] + f * (taus[i + 1] - taus[i]))
    return None


def threshold_rows(totals: dict, rms: dict, tolerance: float = TOLERANCE) -> list[dict]:
    """One record per model and side for one (case, albedo): its :class:`Threshold`, and the exact
    half-space bounds (:func:`exact_halfspace_errors`) as the record of model ``None``."""
    taus = totals["taus"]
    rows = []
    exact = exact_halfspace_errors(totals)
    rows.append({"model": None, "side": "reflect", "threshold": threshold(taus, exact["halfspace"], None, tolerance),
                 "halfspace_below": _exp_crossing(taus, exact["halfspace"], tolerance),
                 "transmitted_below": _exp_crossing(taus, exact["transmitted_share"], tolerance)})
    for m, md in totals["models"].items():
        for side in SIDES:
            if all(s == "unsupported" for s in md[side]["status"]):
                continue
            r = rms["models"].get(m, {}).get(side, {}).get("rms") if m in rms["models"] else None
            rows.append({"model": m, "side": side, "derived_for_slab": md["derived_for_slab"],
                         "threshold": threshold(taus, md[side]["rel_error"], r, tolerance)})
    return rows


# ---- the deficit laws ----------------------------------------------------------------------------
@dataclass(frozen=True)
class DecayFit:
    """A fit of y = C e^(-k x) to points (x, y ± σ): the rate ``k`` and its standard error
    ``k_err`` from the covariance of the weighted least squares (the σ propagated, not rescaled by
    the scatter), ``c``, the points used (``used``), χ² and its degrees of freedom."""

    k: float
    k_err: float
    c: float
    used: tuple[bool, ...]
    chi2: float
    dof: int

    @property
    def points(self) -> int:
        return int(sum(self.used))

    @property
    def p_value(self) -> float:
        """The chance of a χ² at least this large were the points one exponential (NaN without dof)."""
        from scipy.stats import chi2

        return float(chi2.sf(self.chi2, self.dof)) if self.dof > 0 else float("nan")


def fit_decay(x, y, sigma, used=None) -> DecayFit | None:
    """Weighted least-squares fit of y = C e^(-k x) to the points ``used`` (default: every finite
    point with y > 0 and σ > 0).

    The model is fitted in its own scale (not log y, whose transform biases the noisier points):
    Gauss-Newton from the log-linear fit with weights (y/σ)², to the minimum of
    χ² = Σ ((y - C e^(-k x)) / σ)². The standard error of k is the square root of its diagonal
    element of (Jᵀ W J)⁻¹ at the minimum, W = diag(1/σ²): the propagated standard errors of y, not
    rescaled by χ²/dof (which the fit reports, so that a law the points do not follow shows).
    None with fewer than two points.
    """
    x, y, s = (np.asarray(v, float) for v in (x, y, sigma))
    ok = np.isfinite(x) & np.isfinite(y) & np.isfinite(s) & (s > 0) & (y > 0)
    used = ok if used is None else ok & np.asarray(used, bool)
    if used.sum() < 2:
        return None
    xu, yu, su = x[used], y[used], s[used]
    w = (yu / su) ** 2  # the start: log-linear weighted fit, σ(log y) = σ/y
    A = np.stack([np.ones_like(xu), -xu], axis=1)
    ln_c, k = np.linalg.solve(A.T @ (A * w[:, None]), A.T @ (w * np.log(yu)))
    for _ in range(100):
        f = np.exp(ln_c - k * xu)
        J = np.stack([f, -xu * f], axis=1) / su[:, None]  # d(f/σ)/d(ln C, k)
        step = np.linalg.lstsq(J, (yu - f) / su, rcond=None)[0]
        ln_c, k = ln_c + step[0], k + step[1]
        if abs(step[0]) <= 1e-13 and abs(step[1]) <= 1e-13 * max(1.0, abs(k)):
            break
    f = np.exp(ln_c - k * xu)
    J = np.stack([f, -xu * f], axis=1) / su[:, None]
    cov = np.linalg.inv(J.T @ J)
    chi2 = float(np.sum(((yu - f) / su) ** 2))
    return DecayFit(float(k), float(math.sqrt(cov[1, 1])), float(math.exp(ln_c)), tuple(bool(u) for u in used), chi2,
                    int(used.sum()) - 2)


#: the smallest χ² p-value at which one exponential is taken to describe a window of points
P_MIN = 0.01


def fit_window(x, y, sigma, resolved: float = RESOLVED, p_min: float = P_MIN) -> np.ndarray:
    """The points of the rate fit: of the points whose signal is at least ``resolved`` standard
    errors, the thickest run (consecutive in x, from the thickest resolved one down) that one
    exponential describes, χ² p-value >= ``p_min``: it starts with the two thickest and takes the
    next thinner point while the fit still passes. The law is the leading term of a series (the
    next falls faster, e^(-4 τ_d) against e^(-2 τ_d) in diffusion), so the thin slabs, where the
    others are not yet small, leave it first. An empty mask with fewer than two resolved points."""
    x, y, s = (np.asarray(v, float) for v in (x, y, sigma))
    res = np.isfinite(x) & np.isfinite(y) & np.isfinite(s) & (s > 0) & (y >= resolved * s)
    # the run ends at the first point, going thinner, that is not resolved
    run = []
    for i in np.argsort(x)[::-1]:
        if not np.isfinite(x[i]):
            continue
        if res[i]:
            run.append(i)
        elif run:
            break
    use = np.zeros(x.shape, bool)
    if len(run) < 2:
        return use
    use[run[:2]] = True
    for i in run[2:]:
        trial = use.copy()
        trial[i] = True
        f = fit_decay(x, y, s, trial)
        if f is None or not f.p_value >= p_min:
            break
        use = trial
    return use


def transport_rate(albedo_reduced: float, sigma_tr: float, side: str) -> float:
    """Transport's asymptotic rate in τ_d: the deepest mode decays as e^(-σt' z / ν0) (σt' = 1 for
    the catalogue's slabs), the deficit of R over the way down and back (2 σt'/(ν0 σtr)), T over
    the way down (σt'/(ν0 σtr))."""
    from montecarlo.variance.eigenvalue import dwivedi_nu

    per_length = 1.0 / dwivedi_nu(albedo_reduced)
    return (2.0 if side == "reflect" else 1.0) * per_length / sigma_tr


def deficit_data(totals: dict, resolved: float = RESOLVED) -> dict:
    """The deficit laws of one (case, albedo) from :func:`totals_data`: per side the signal
    (R_halfspace - R_slab, the half-space's R from adding-doubling; T) and its standard error (the
    tracer's, and adding-doubling's error in quadrature for R), τ_d = T σtr, the tracer's
    :func:`fit_decay` over :func:`fit_window`, adding-doubling's rate over the same thicknesses
    (``exact``: its own signal, weighted by its own errors), diffusion's rate and transport's
    asymptotic one."""
    names = totals["scenes"]
    m = profiles.scene(next(n for n in names if n)).medium
    sigma_tr = math.sqrt(3.0 * m.sigma_a * m.sigma_t_reduced)
    thickness = np.array([profiles.scene(n).geometry.thickness if n else np.nan for n in names], float)
    tau_d = thickness * sigma_tr
    out = {"case": totals["case"], "albedo": totals["albedo"], "sigma_tr": sigma_tr, "tau_d": tau_d, "sides": {}}
    for side in SIDES:
        v, e = totals["tracer"][side]
        adv, ade = totals["ad"][side]
        if side == "reflect":
            signal, sigma = totals["halfspace"] - v, np.sqrt(e**2 + np.nan_to_num(ade, nan=0.0) ** 2)
            exact = totals["halfspace"] - adv
        else:
            signal, sigma, exact = v, e, adv
        use = fit_window(tau_d, signal, sigma, resolved)
        fit = fit_decay(tau_d, signal, sigma, use)
        ad_fit = fit_decay(tau_d, exact, np.fmax(np.nan_to_num(ade, nan=0.0), 1e-12), use) if fit else None
        out["sides"][side] = {"signal": signal, "sigma": sigma, "exact": exact, "fit": fit, "exact_fit": ad_fit,
                              "diffusion": DIFFUSION_RATE[side],
                              "transport": transport_rate(m.albedo_reduced, sigma_tr, side)}
    return out

