"""What every figure family shares: the references it reads, the model evaluations it compares,
the styles it draws with, and the files it writes.

Data flows one way (DESIGN §2): :class:`ReferenceSet` reads stored references through
``profiles.load`` (or traces small fresh ones), :class:`Evaluator` holds each model against them
through ``profiles.model_curve`` / ``profiles.compare``, and the figure modules draw what these
return. A missing or out-of-date reference is not an error here: ``ReferenceSet.get`` returns
``None`` and records a note that the report shows.
"""

from __future__ import annotations

import hashlib
import inspect
import json
import math
import time
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

import profiles
from bssrdf_ref.geometry import check_side
from bssrdf_ref.models import get_model, is_plugin
from bssrdf_ref.models.base import CURVED
from bssrdf_ref.numtext import signed as signed_text

__all__ = ["PAPER_MODELS", "MODEL_STYLE", "REFERENCE_STYLE", "ReferenceSet", "Evaluator", "Evaluation", "Health",
           "Figure", "save_figure", "scene_params", "fmt_pct", "OUT_DIR", "check_models", "model_style", "short_label",
           "holds_from", "crossing"]

OUT_DIR = Path(__file__).with_name("out")

#: the six models of the paper figure and of every comparison, in the slide's order then the rest
PAPER_MODELS = ("standard-dipole", "better-dipole", "quantized-diffusion", "directional-dipole",
                "photon-beam-diffusion", "burley")

#: one colour and line style per model, the same in every figure
MODEL_STYLE = {
    "standard-dipole": dict(color="#1f77b4", ls="-", marker="o"),
    "better-dipole": dict(color="#ff7f0e", ls="--", marker="s"),
    "quantized-diffusion": dict(color="#2ca02c", ls="-.", marker="^"),
    "directional-dipole": dict(color="#d62728", ls="-", marker="D"),
    "photon-beam-diffusion": dict(color="#9467bd", ls=":", marker="v"),
    "burley": dict(color="#8c564b", ls=(0, (5, 1, 1, 1)), marker="P"),
}
#: styles of the other models of a report (plug-ins, single scattering), in the order the report lists them
EXTRA_STYLES = (dict(color="#e377c2", ls="-", marker="X"), dict(color="#17becf", ls="--", marker="*"),
                dict(color="#bcbd22", ls="-.", marker="h"), dict(color="#7f7f7f", ls=":", marker="p"),
                dict(color="#393b79", ls=(0, (3, 1, 1, 1, 1, 1)), marker="d"))
REFERENCE_STYLE = dict(color="black", band="0.6")

#: short labels for legends and tables
SHORT = {"standard-dipole": "std dipole", "better-dipole": "better dipole", "quantized-diffusion": "QD",
         "directional-dipole": "dir. dipole", "photon-beam-diffusion": "PBD", "burley": "Burley"}


def check_models(names) -> tuple[str, ...]:
    """The registered names of ``names`` (built-in or plug-in), in order, without repeats;
    ``ValueError`` naming the choices for an unknown one or an empty set."""
    out = tuple(dict.fromkeys(get_model(n).name for n in names))
    if not out:
        raise ValueError("models must name at least one registered model (see 'bssrdf-ref models')")
    return out


def model_style(name: str, models=PAPER_MODELS) -> dict:
    """The colour, line style and marker of a model: its own for the paper's six, else one of
    :data:`EXTRA_STYLES` by its place among the other models of ``models``."""
    if name in MODEL_STYLE:
        return MODEL_STYLE[name]
    others = [m for m in models if m not in MODEL_STYLE]
    return EXTRA_STYLES[(others.index(name) if name in others else 0) % len(EXTRA_STYLES)]


def short_label(name: str) -> str:
    """A short legend or table label: the paper six's own, else the model's label when short, else its name."""
    if name in SHORT:
        return SHORT[name]
    label = get_model(name).label
    return label if label and len(label) <= 16 else name


def fmt_pct(v, digits: int = 1, signed: bool = False) -> str:
    """``v`` (a fraction) as a percentage, or ``n/a`` for None/NaN."""
    if v is None or not np.isfinite(v):
        return "n/a"
    return f"{signed_text(100 * v, digits) if signed else f'{100 * v:.{digits}f}'}%"


def scene_params(sc) -> dict:
    """(α', θi, η, g) of a scene, the coordinates of the stability maps and of ``advise``."""
    m = sc.medium
    return {"albedo_reduced": m.albedo_reduced, "theta_i": sc.theta_i, "eta": m.eta, "g": m.g}


# ---- where an error stays within a tolerance ------------------------------------------------
def holds_from(taus, ok) -> float | None:
    """The smallest value of ``taus`` (increasing: a slab's thickness τ, a sphere's radius) from which
    ``ok`` holds at it and at every larger one; None when it fails at the largest. A value whose
    ``ok`` is None (no data) is skipped.

    >>> holds_from([0.25, 0.5, 1, 2], [False, True, False, True])
    2
    >>> holds_from([0.25, 0.5, 1, 2], [True, None, True, True])
    0.25
    >>> holds_from([1, 2], [True, False]) is None
    True
    """
    known = [(t, bool(o)) for t, o in zip(taus, ok) if o is not None]
    best = None
    for t, o in reversed(known):
        if not o:
            break
        best = t
    return best


def crossing(taus, err, tolerance: float = 0.05) -> float | None:
    """The value of ``taus`` where ``err`` (> 0) crosses ``tolerance`` on its way from the last failing
    one below :func:`holds_from`'s to that passing one, by linear interpolation of log err in log τ;
    None where there is no such pair (it holds everywhere, fails at the largest, or a value is missing).

    >>> round(crossing([1, 4], [0.2, 0.0125]), 6)  # 0.05 is the geometric mean of the two errors
    2.0
    >>> round(crossing([1, 2, 4], [0.2, 0.1, 0.01]), 3)  # between 2 (fails) and 4 (holds)
    2.464
    """
    taus, err = np.asarray(taus, float), np.asarray(err, float)
    ok = [None if not np.isfinite(e) else bool(e <= tolerance) for e in err]
    t0 = holds_from(taus, ok)
    if t0 is None:
        return None
    j = int(np.nonzero(taus == t0)[0][0])
    below = [i for i in range(j) if ok[i] is not None]
    if not below:
        return None
    i = below[-1]
    if err[j] <= 0 or err[i] <= 0:
        return float(taus[j])
    if err[j] == tolerance:
        return float(taus[j])
    f = (math.log(tolerance) - math.log(err[i])) / (math.log(err[j]) - math.log(err[i]))
    return float(math.exp(math.log(taus[i]) + f * (math.log(taus[j]) - math.log(taus[i]))))



# ---- references ------------------------------------------------------------------------------
class ReferenceSet:
    """The references a report reads, loaded once each.

    Parameters
    ----------
    data_dir : path
        Where the stored references are (default ``profiles.DATA_DIR``).
    fresh : bool
        Trace a fresh reference for each scene asked for instead of reading the store, with
        ``fresh_photons`` photons (default a tenth of the scene's budget, or 2000 per batch for a
        scene with a precision target, at least 500 per batch),
        showing progress. Nothing is written to the store.
    scenes : iterable of str, optional
        Only these scenes; every other scene counts as missing (for quick partial reports and tests).
    """

    def __init__(self, data_dir=None, fresh: bool = False, fresh_photons: int | None = None,
                 progress: bool = True, log=print, scenes=None):
        self.data_dir = Path(profiles.DATA_DIR if data_dir is None else data_dir)
        self.fresh = fresh
        self.fresh_photons = fresh_photons
        self.progress = progress
        self.log = log
        self.scenes = None if scenes is None else set(scenes)
        self._refs: dict[str, profiles.Reference | None] = {}
        self.missing: dict[str, str] = {}  # scene -> why it is missing

    def add(self, reference: profiles.Reference) -> None:
        """Use ``reference`` (e.g. a run traced for a medium outside the catalogue) under its scene's name."""
        self._refs[reference.scene.name] = reference

    def get(self, name: str) -> profiles.Reference | None:
        """The reference of scene ``name``, or None (with a note in :attr:`missing`)."""
        if name not in self._refs:
            if self.scenes is not None and name not in self.scenes:
                self.missing[name] = "not in the scenes selected for this report"
                self._refs[name] = None
            else:
                self._refs[name] = self._trace(name) if self.fresh else self._load(name)
        return self._refs[name]

    def _load(self, name):
        try:
            return profiles.load(name, data_dir=self.data_dir)
        except ValueError as exc:
            self.missing[name] = str(exc).splitlines()[0]
            return None

    def _trace(self, name):
        sc = profiles.scene(name)
        budget = sc.photons // 10 if sc.photons else 2000 * sc.batches  # a target scene: a short fixed run
        n = max(int(self.fresh_photons or max(budget, 500 * sc.batches)), sc.batches)
        t0 = time.perf_counter()
        res = profiles.trace_scene(sc, progress=self.progress, photons=n)
        self.log(f"  traced fresh {name}: {n:,d} photons, {time.perf_counter() - t0:.1f} s")
        if res.partial:
            self.missing[name] = "fresh trace interrupted"
            return None
        return profiles.Reference(sc, res)

    def available(self, names) -> list[str]:
        """Those of ``names`` that have a reference (loading or tracing them)."""
        return [n for n in names if self.get(n) is not None]

    def missing_note(self, names) -> str | None:
        """One line naming the scenes of ``names`` without a reference, or None."""
        gone = [n for n in names if self.get(n) is None]
        if not gone:
            return None
        shown = ", ".join(gone[:8]) + (f" and {len(gone) - 8} more" if len(gone) > 8 else "")
        why = self.missing.get(gone[0], "")
        hint = " (run 'make references')" if "make references" in why or not self.fresh else ""
        return f"{len(gone)} of {len(list(names))} scene(s) have no usable reference and are left out: {shown}{hint}"


# ---- model evaluations -------------------------------------------------------------------------
@dataclass(frozen=True)
class Health:
    """Where a model's curve on a scene is not a number one can use."""

    negative: int  # points with Rd < 0
    nan: int       # NaN or inf
    zero: int      # points where Rd == 0 exactly (the directional dipole's clamp)
    points: int

    @property
    def fails(self) -> bool:
        return self.negative > 0 or self.nan > 0


def _code_hash() -> str:
    """A hash of the analytic-model sources: a model total cached under another hash is stale."""
    import bssrdf_ref

    root = Path(bssrdf_ref.__file__).parent
    h = hashlib.sha256(bssrdf_ref.__version__.encode())
    for p in sorted(root.rglob("*.py")):
        h.update(p.name.encode())
        h.update(p.read_bytes())
    return h.hexdigest()[:16]


def _evaluation_hash() -> str:
    """A hash of every source a cached :class:`Evaluation` depends on: the library (the models,
    :func:`_code_hash`), the ``profiles`` package (the bin averages of ``profiles.model_curve``)
    and this module (:func:`_evaluate`). A change of any of them recomputes every evaluation."""
    from bssrdf_ref.storage import files_digest

    return files_digest([*sorted(Path(profiles.__file__).parent.glob("*.py")), __file__], salt=_code_hash())


def _reference_digest(ref, side: str = "reflect") -> str:
    """A digest of what an evaluation reads of a reference on ``side``: its bins, its geometry and,
    so that a regenerated reference recomputes, its values."""
    from bssrdf_ref.storage import array_digest

    x, rd, se = ref.profile(side=side)
    parts = [ref.plane_tally, repr(float(ref.strip_width)), array_digest(ref.x_edges), array_digest(rd),
             array_digest(se), json.dumps(ref.scene.medium.as_dict(), sort_keys=True), repr(ref.scene.theta_i)]
    if ref.scene.geometry.kind != "halfspace":
        parts += [json.dumps(ref.scene.geometry.to_dict(), sort_keys=True), side]
    return hashlib.sha256("|".join(parts).encode()).hexdigest()[:24]


def _plugin_hash(model_name: str) -> str:
    """A hash of a plug-in model's module source ("" for a built-in model, covered by :func:`_code_hash`)."""
    if not is_plugin(model_name):
        return ""
    try:
        source = Path(inspect.getfile(type(get_model(model_name)))).read_bytes()
    except (OSError, TypeError):
        return "unhashable"
    return hashlib.sha256(source).hexdigest()[:16]


@dataclass(frozen=True)
class Evaluation:
    """One model on one scene: what :meth:`Evaluator.prepare` computed in a worker."""

    status: str  # "ok", "timeout" or "error"
    curve: np.ndarray | None = None   # bin averages on the reference's bins (profiles.model_curve)
    total: float | None = None        # closed form or plane integral (profiles.model_total)
    seconds: float | None = None      # best of N of a 1001-point profile Rd(x, 0)
    health: Health | None = None
    fine: np.ndarray | None = None    # point values on Evaluator.fine_x[scene], where asked for
    message: str = ""


def _profile(model, sc, x, side: str = "reflect"):
    """The model's point values at (x, 0) on ``side`` of the scene's geometry (``rd`` on the half-space)."""
    if sc.geometry.kind == "halfspace":
        return model.rd(sc.medium, x, 0.0, sc.theta_i)
    return model.exitance(sc.medium, x, 0.0, sc.theta_i, sc.geometry, side)


def _evaluate(model_name: str, ref, total, fine_x, repeats: int, points: int, side: str = "reflect") -> dict:
    """The work of one (model, scene, side) job, run in a forked worker."""
    m, sc = get_model(model_name), ref.scene
    if sc.geometry.kind in CURVED:
        # a curved surface: the bin averages of the bins compare's default range compares (the
        # others are drawn only), no total (no surface integral of a model) and no timing
        curve = profiles.model_curve(m, ref, side=side, x_range=(0.5, 16.0))
        allv = curve[np.isfinite(curve)]
        health = Health(int((allv < 0).sum()), int((~np.isfinite(curve)).sum()), int((allv == 0).sum()), curve.size)
        return {"curve": curve, "total": None, "seconds": None, "health": health, "fine": None}
    curve = profiles.model_curve(m, ref, side=side)
    if total is None:
        total = float(profiles.model_total(m, ref, side))
    x = np.linspace(ref.x_edges[0], ref.x_edges[-1], points)
    pts = _profile(m, sc, x, side)  # also the warm-up of the timing
    best = math.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        _profile(m, sc, x, side)
        best = min(best, time.perf_counter() - t0)
    allv = np.concatenate([pts, curve])
    fin = np.isfinite(allv)
    health = Health(int((allv[fin] < 0).sum()), int((~fin).sum()), int((allv[fin] == 0).sum()), int(allv.size))
    fine = None if fine_x is None else _profile(m, sc, fine_x, side)
    return {"curve": curve, "total": total, "seconds": best, "health": health, "fine": fine}


def _evaluate_models(pairs, ref, fine_x, repeats: int, points: int) -> dict:
    """:func:`_evaluate` of each ((model, side), cached total or None) of ``pairs`` on one scene, in
    one worker: {(model, side): ("ok", values) or ("error", message)}; one model's error spares the others."""
    out = {}
    for (mn, side), total in pairs:
        try:
            out[(mn, side)] = ("ok", _evaluate(mn, ref, total, fine_x, repeats, points, side))
        except Exception as exc:  # recorded as that model's status, as a worker of its own would
            out[(mn, side)] = ("error", f"{type(exc).__name__}: {exc}")
    return out


class Evaluator:
    """Each model held against each reference once: bin-averaged curve, total, time, health.

    :meth:`prepare` evaluates (model, scene) pairs in forked workers (``workers`` at a time), the
    built-in models of a scene in one worker and a plug-in model in one of its own, each model
    with a ``timeout`` (a worker of n models has n times that; when it fails, its models are
    evaluated again one per worker): a model that does not return is recorded as ``"timeout"``
    instead of stopping the report. Model totals (closed form, or the plane integral where there is none:
    0.1-1 s each for the directional dipole) are cached in ``cache_dir/model-totals.json`` under
    a hash of the model sources. Whole evaluations (curve, total, timing, health, fine points)
    are cached in ``cache_dir/model-evaluations.pkl`` under :func:`_evaluation_hash`, each keyed
    by the model (and a plug-in's source), the reference's bins and values, the fine points and
    the timing settings; a cached timing is the one measured when the evaluation was computed.
    """

    def __init__(self, refs: ReferenceSet, cache_dir=None, timing_repeats: int = 5, timing_points: int = 1001,
                 timeout: float = 10.0, workers: int | None = None, models=PAPER_MODELS):
        self.refs = refs
        self.models = check_models(models)
        self.timing_repeats = timing_repeats
        self.timing_points = timing_points
        self.timeout = timeout
        self.workers = workers
        self.fine_x: dict[str, np.ndarray] = {}
        self._eval: dict = {}
        self._cmp: dict = {}
        self._cache_path = None if cache_dir is None else Path(cache_dir) / "model-totals.json"
        self._hash = _code_hash()
        self._totals = self._read_cache()
        self._dirty = False
        self._evals_path = None if cache_dir is None else Path(cache_dir) / "model-evaluations.pkl"
        self._evals_hash = _evaluation_hash()
        self._evals = self._read_evaluations()
        self._evals_dirty = False

    # -- cache of model totals
    def _read_cache(self) -> dict:
        if self._cache_path is None or not self._cache_path.exists():
            return {}
        try:
            doc = json.loads(self._cache_path.read_text())
        except (OSError, json.JSONDecodeError):
            return {}
        return doc.get("totals", {}) if doc.get("code_hash") == self._hash else {}

    def _read_evaluations(self) -> dict:
        import pickle

        if self._evals_path is None or not self._evals_path.exists():
            return {}
        try:
            with open(self._evals_path, "rb") as fh:
                doc = pickle.load(fh)
        except Exception:  # a corrupt or foreign cache is recomputed, never trusted
            return {}
        return doc.get("evaluations", {}) if doc.get("hash") == self._evals_hash else {}

    def _evaluation_key(self, model_name: str, ref, fine_x, side: str = "reflect") -> str:
        fx = "" if fine_x is None else hashlib.sha256(np.ascontiguousarray(fine_x, dtype=float).tobytes()).hexdigest()
        return "|".join([self._total_key(model_name, ref.scene, side), _reference_digest(ref, side), fx,
                         f"{self.timing_repeats}x{self.timing_points}"])

    def save_cache(self) -> None:
        if self._evals_path is not None and self._evals_dirty:
            import pickle

            from bssrdf_ref.storage import atomic_write

            doc = {"hash": self._evals_hash, "evaluations": self._evals}
            atomic_write(self._evals_path, lambda f: pickle.dump(doc, f, protocol=pickle.HIGHEST_PROTOCOL))
            self._evals_dirty = False
        if self._cache_path is None or not self._dirty:
            return
        self._cache_path.parent.mkdir(parents=True, exist_ok=True)
        tmp = self._cache_path.with_suffix(".tmp")
        tmp.write_text(json.dumps({"code_hash": self._hash, "totals": self._totals}, indent=0, sort_keys=True))
        tmp.replace(self._cache_path)
        self._dirty = False

    @staticmethod
    def _total_key(model_name, sc, side: str = "reflect") -> str:
        """The key of a model's total: the model, the medium and θi, and the geometry and side where the
        model is derived for the scene's geometry (elsewhere it gives its half-space reflectance, the
        half-space's total)."""
        plugin = _plugin_hash(model_name)
        own = sc.geometry.kind != "halfspace" and get_model(model_name).derived_for(sc.geometry)
        where = f"|{json.dumps(sc.geometry.to_dict(), sort_keys=True)}|{side}" if own else ""
        return (f"{model_name}{'@' + plugin if plugin else ''}|{json.dumps(sc.medium.as_dict(), sort_keys=True)}"
                f"|{sc.theta_i!r}{where}")

    # -- evaluations
    def prepare(self, scene_names, models=None, sides=("reflect",)) -> None:
        """Evaluate every model of ``models`` (default: the evaluator's) on every scene of
        ``scene_names`` that has a reference and is not evaluated yet, on each of ``sides`` that
        the scene has and the model gives (``Model.supports``), in parallel workers."""
        from .isolated import run_isolated

        models = self.models if models is None else tuple(models)
        pending = {}  # (model, scene, side) -> the cached total or None
        for sn in scene_names:
            ref = self.refs.get(sn)
            if ref is None:
                continue
            for mn in models:
                for side in sides:
                    key = (mn, sn, side)
                    if key in self._eval or side not in ref.sides:
                        continue
                    if not get_model(mn).supports(ref.scene.geometry, side):
                        self._eval[key] = Evaluation("unsupported", message=f"{mn} has no {side} side on a "
                                                                            f"{ref.scene.geometry.describe()}")
                        continue
                    cached = self._evals.get(self._evaluation_key(mn, ref, self.fine_x.get(sn), side))
                    if cached is not None:
                        self._eval[key] = cached
                        continue
                    pending[key] = self._totals.get(self._total_key(mn, ref.scene, side))
        if not pending:
            return
        self._warm_up({(mn, self.refs.get(sn).scene.geometry.kind, side) for mn, sn, side in pending})
        # the built-in models of a scene in one worker (a fork per model and scene costs a third of
        # the work); a plug-in model alone, and a scene's models one by one again if their worker fails
        grouped: dict = {}
        for mn, sn, side in pending:
            grouped.setdefault(sn if not is_plugin(mn) else (mn, sn), []).append((mn, side))
        jobs, limits = {}, {}
        for key, names in grouped.items():
            sn = key if isinstance(key, str) else key[1]
            jobs[key] = self._job(names, sn, pending)
            limits[key] = self.timeout * len(names)
        retry = {}
        for key, out in run_isolated(jobs, workers=self.workers, timeout=self.timeout, timeouts=limits).items():
            sn = key if isinstance(key, str) else key[1]
            if out.status == "ok":
                for (mn, side), (status, value) in out.value.items():
                    self._record(mn, sn, side, status, value)
            elif len(grouped[key]) > 1:
                retry.update({(mn, sn, side): self._job([(mn, side)], sn, pending) for mn, side in grouped[key]})
            else:
                mn, side = grouped[key][0]
                self._record(mn, sn, side, out.status, out.message)
        for (mn, sn, side), out in run_isolated(retry, workers=self.workers, timeout=self.timeout).items():
            status, value = out.value[(mn, side)] if out.status == "ok" else (out.status, out.message)
            self._record(mn, sn, side, status, value)

    @staticmethod
    def _warm_up(kinds) -> None:
        """Compile / load the built-in models' kernels once, before forking, for each (model,
        geometry kind, side) of ``kinds``; a plug-in, which might not return, warms up in its own
        workers only."""
        from bssrdf_ref.geometry import Slab, Sphere

        medium = profiles.scene("paper-sa0p1-t0-eta1").medium
        x = np.array([0.5, 1.0])
        for mn, kind, side in kinds:
            if is_plugin(mn):
                continue
            with warnings.catch_warnings(), np.errstate(all="ignore"):
                warnings.simplefilter("ignore")
                m = get_model(mn)
                if kind == "halfspace":
                    m.rd(medium, x, 0.0, 30.0)
                else:
                    m.exitance(medium, x, 0.0, 30.0, Sphere(4.0) if kind == "sphere" else Slab(2.0), side)

    def _job(self, names, scene_name: str, pending: dict):
        """A job evaluating the (model, side) pairs ``names`` on one scene:
        {(model, side): ("ok", values) or ("error", message)}."""
        ref, fx = self.refs.get(scene_name), self.fine_x.get(scene_name)
        return lambda: _evaluate_models([((mn, side), pending[(mn, scene_name, side)]) for mn, side in names], ref,
                                        fx, self.timing_repeats, self.timing_points)

    def _record(self, mn: str, sn: str, side: str, status: str, value) -> None:
        """Keep the outcome of one (model, scene, side) evaluation, and cache it (and its total) when it succeeded."""
        if status != "ok":
            self._eval[(mn, sn, side)] = Evaluation(status, message=str(value).splitlines()[0] if value else "")
            return
        v = value
        e = self._eval[(mn, sn, side)] = Evaluation("ok", v["curve"], v["total"], v["seconds"], v["health"], v["fine"])
        ref = self.refs.get(sn)
        self._evals[self._evaluation_key(mn, ref, self.fine_x.get(sn), side)] = e
        self._evals_dirty = True
        key = self._total_key(mn, ref.scene, side)
        if key not in self._totals and v["total"] is not None:
            self._totals[key] = v["total"]
            self._dirty = True

    def evaluation(self, model_name: str, scene_name: str, side: str = "reflect") -> Evaluation | None:
        """The evaluation of the model on the scene's ``side`` (None when the scene has no
        reference; status ``"unsupported"`` where the model has no such side, ``Model.supports``)."""
        ref = self.refs.get(scene_name)
        if ref is None:
            return None
        check_side(ref.scene.geometry, side)
        if (model_name, scene_name, side) not in self._eval:
            self.prepare([scene_name], models=[model_name], sides=[side])
        return self._eval[(model_name, scene_name, side)]

    def status(self, model_name: str, scene_name: str, side: str = "reflect") -> str:
        e = self.evaluation(model_name, scene_name, side)
        return "missing" if e is None else e.status

    def curve(self, model_name, scene_name, side: str = "reflect"):
        e = self.evaluation(model_name, scene_name, side)
        return None if e is None else e.curve

    def total(self, model_name, scene_name, side: str = "reflect"):
        e = self.evaluation(model_name, scene_name, side)
        return None if e is None else e.total

    def seconds(self, model_name, scene_name, side: str = "reflect"):
        e = self.evaluation(model_name, scene_name, side)
        return None if e is None else e.seconds

    def health(self, model_name, scene_name, side: str = "reflect"):
        e = self.evaluation(model_name, scene_name, side)
        return None if e is None else e.health

    def comparison(self, model_name: str, scene_name: str, side: str = "reflect") -> profiles.Comparison | None:
        """``profiles.compare`` of the model's curve and total on ``side`` against the reference view
        of ``profiles.reference_order`` (None if the scene has no reference or the model failed or
        lacks the side)."""
        key = (model_name, scene_name, side)
        if key not in self._cmp:
            e = self.evaluation(model_name, scene_name, side)
            if e is None or e.status != "ok":
                self._cmp[key] = None
            else:
                self._cmp[key] = profiles.compare(e.curve, self.refs.get(scene_name), total=e.total,
                                                  seconds=e.seconds, side=side,
                                                  order=profiles.reference_order(get_model(model_name)))
        return self._cmp[key]

    def domain_issues(self, model_name: str, scene_name: str) -> list[str]:
        sc = profiles.scene(scene_name)
        return list(get_model(model_name).domain_issues(sc.medium, sc.theta_i))


# ---- figures ------------------------------------------------------------------------------------
@dataclass
class Figure:
    """One figure written by a builder: its name, files, caption, and the arrays it plotted."""

    name: str
    title: str
    files: list[Path]
    caption: str = ""
    data: dict = field(default_factory=dict, repr=False)
    notes: list[str] = field(default_factory=list)
    html_side: str = ""  # HTML shown beside the figure (the paper claim text)


def save_figure(fig, out_dir: Path, name: str) -> list[Path]:
    """Write ``name.png`` (150 dpi) and ``name.pdf`` into ``out_dir``, cropped to what is drawn
    (as ``bbox_inches="tight"``); close the figure. The layout engine runs once, in a draw that
    rasterizes nothing, and the crop is measured once, for both files (each
    ``savefig(bbox_inches="tight")`` would lay out and draw the figure twice more)."""
    import matplotlib.pyplot as plt

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    fig.draw_without_rendering()  # the layout engine (constrained layout) places the axes here
    fig.set_layout_engine("none")  # keep those positions for both files
    bbox = fig.get_tightbbox(fig.canvas.get_renderer()).padded(plt.rcParams["savefig.pad_inches"])
    files = []
    for ext, kw in (("png", {"dpi": 150}), ("pdf", {})):
        p = out_dir / f"{name}.{ext}"
        fig.savefig(p, bbox_inches=bbox, **kw)
        files.append(p)
    plt.close(fig)
    return files
