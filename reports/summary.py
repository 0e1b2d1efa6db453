"""The summary table and the advice "model no more than a scene needs".

For every scene with a reference and every model: max and RMS relative error and the error of
the total (``profiles.compare``), and the time of one 1001-point profile. For every scene: the
cheapest model whose RMS relative error is within 5% and within 10%.

"Cheapest" follows :data:`COST_ORDER`, a fixed ranking by evaluation cost (so that the table and
``bssrdf-ref advise`` give the same answer however the clock jitters); the report prints the
measured median times beside it and says if the measurements disagree with the ranking. Models
outside the ranking (plug-ins) come after it, in the order the report lists them
(:func:`cost_order`).

:func:`advise` answers for one catalogue scene, :func:`advise_medium` for any medium through
the nearest catalogue scene in (α', θi, η) that has a reference, or, when none is near, through a
run traced for the medium there and then.

On a slab (:mod:`bssrdf_ref.geometry`) the same question is asked of the sides of the slab:
:func:`advise_slab` gives the cheapest model (in :data:`SLAB_COST_ORDER`) whose RMS relative error
is within the tolerance on every side asked (``reflect``, ``transmit`` or both), for a slab scene
of the catalogue, and :func:`advise_slab_medium` for any medium and thickness through the nearest
slab scene in (α', θi, η, g, τ = T σt', η below) by :data:`NEAR_SLAB`, or a run traced for it.
A half-space model on a slab gives its half-space reflectance, which ignores the thickness, and
has no transmittance: it can answer the reflecting side only.

On a sphere (:class:`bssrdf_ref.geometry.Sphere`) :func:`advise` answers for a sphere scene of the
catalogue on its great-circle profile, the arc length |s| in [0.5, min(8, πR)] mean free paths
(``profiles.compared_range``: the sphere atlas's bins, area weights and range), and
:func:`advise_sphere_medium` for any medium and radius through the nearest sphere scene in (α', θi,
η, g, R σt') by :data:`NEAR_SPHERE`, or a run traced in that sphere.
"""

from __future__ import annotations

import csv
import html
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

import profiles
from bssrdf_ref.numtext import signed as signed_text

from .common import PAPER_MODELS, fmt_pct, short_label

__all__ = ["COST_ORDER", "cost_order", "TOLERANCES", "Advice", "advise", "advise_medium", "nearest_scene",
           "summary_rows", "write_tables", "NEAR", "terms_text", "SLAB_MODELS", "SLAB_COST_ORDER", "NEAR_SLAB",
           "SlabAdvice", "advise_slab", "advise_slab_medium", "nearest_slab_scene", "slab_comparisons",
           "slab_sides", "NEAR_SPHERE", "nearest_sphere_scene", "advise_sphere_medium"]

#: cheapest first: median time of a 1001-point profile on this 2-core machine (one thread) over the
#: catalogue: Burley ~0.04 ms, standard dipole ~0.06 ms, better dipole ~0.08 ms, directional dipole
#: ~0.14 ms, quantized diffusion ~0.2 ms, photon beam diffusion ~2 ms (numerical beam integral)
COST_ORDER = ("burley", "standard-dipole", "better-dipole", "directional-dipole", "quantized-diffusion",
              "photon-beam-diffusion")
TOLERANCES = (0.05, 0.10)
#: a medium is "near" a catalogue scene when every term is within these: α', the log term that
#: separates albedos near 1 (log10(1 - α' + 0.01)), θi in degrees, η, and g, which changes the near
#: field and single scattering (and the models' errors there) even at the same α'
NEAR = {"albedo_reduced": 0.05, "log_absorption": 0.3, "theta_i": 10.0, "eta": 0.1, "g": 0.1}
#: how each term is printed
_TERM_LABEL = {"albedo_reduced": "α'", "log_absorption": "log10(1-α'+0.01)", "theta_i": "θi", "eta": "η", "g": "g",
               "log_tau": "log2 τ", "eta_below": "η below", "log_radius": "log2 Rσt'"}

assert sorted(COST_ORDER) == sorted(PAPER_MODELS)


def cost_order(models, ranking=COST_ORDER) -> list[str]:
    """``models`` cheapest first: those of ``ranking`` (:data:`COST_ORDER`) in its order, then the
    others as given."""
    return [m for m in ranking if m in models] + [m for m in models if m not in ranking]


@dataclass
class Advice:
    """The answer of :func:`advise` for one scene."""

    scene: str
    tolerance: float
    model: str | None  # the cheapest model within the tolerance, None if no model is
    rms: float | None
    candidates: list = field(default_factory=list)  # (model, rms or NaN, status) in cost_order
    best: str | None = None  # lowest RMS of all
    best_rms: float | None = None
    via: str | None = None  # for advise_medium: how the scene was chosen
    bins: int = 0  # reference bins the comparisons use (0: the reference is too noisy to compare)
    body: str = ""  # on a curved body, what was compared there (the great-circle profile and its range)

    def text(self) -> str:
        lines = []
        if self.via:
            lines.append(self.via)
        if self.bins == 0:
            lines.append(f"no bin of scene {self.scene}'s reference is precise enough to compare (relative standard "
                         "error < 5% within the compared range): no advice from this reference")
        elif self.model is None:
            lines.append(f"no model is within {fmt_pct(self.tolerance, 0)} RMS relative error on scene {self.scene}"
                         + (f"; the closest is {self.best} ({fmt_pct(self.best_rms)})" if self.best else ""))
        else:
            lines.append(f"{self.model}: the cheapest model within {fmt_pct(self.tolerance, 0)} RMS relative error "
                         f"on scene {self.scene} ({fmt_pct(self.rms)})")
        if self.body:
            lines.append(f"  on {self.body}")
        lines.append("  models, cheapest first (RMS relative error against the reference):")
        for m, r, st in self.candidates:
            mark = "  <-" if m == self.model else ""
            val = fmt_pct(r) if st == "ok" else st
            lines.append(f"    {m:24s} {val:>9s}{mark}")
        return "\n".join(lines) + "\n"


def advise(ev, scene_name: str, tolerance: float = 0.05) -> Advice:
    """The cheapest of the evaluator's models (in :func:`cost_order`) within ``tolerance`` RMS
    relative error on the scene's reference. ``ValueError`` if the scene has no reference."""
    if not (isinstance(tolerance, (int, float)) and 0 < tolerance and math.isfinite(tolerance)):
        raise ValueError(f"tolerance must be a number > 0 (a fraction, 0.05 = 5%); got {tolerance!r}")
    if ev.refs.get(scene_name) is None:
        profiles.scene(scene_name)  # ValueError for an unknown scene
        raise ValueError(f"scene {scene_name!r} has no usable reference ({ev.refs.missing.get(scene_name, '')})")
    ev.prepare([scene_name])
    cands, choice, rms_choice = [], None, None
    for m in cost_order(ev.models):
        c = ev.comparison(m, scene_name)
        st = ev.status(m, scene_name)
        r = float("nan") if c is None else c.rms_rel_error
        cands.append((m, r, st))
        if choice is None and st == "ok" and np.isfinite(r) and r <= tolerance:
            choice, rms_choice = m, r
    ok = [(r, m) for m, r, st in cands if st == "ok" and np.isfinite(r)]
    best_rms, best = min(ok) if ok else (None, None)
    ref = ev.refs.get(scene_name)
    c = profiles.compare(ref.rd, ref)  # the reference against itself: the bins any comparison uses
    return Advice(scene_name, float(tolerance), choice, rms_choice, cands, best, best_rms, bins=c.bins,
                  body=_body_text(ref.scene, c))


def _body_text(sc, c) -> str:
    """What a comparison on a sphere scene compares (empty on a flat one): the great-circle profile, per
    unit area of the sphere, on the arc lengths of ``c``."""
    if sc.geometry.kind != "sphere":
        return ""
    lo, hi = c.x_range
    return (f"the {sc.geometry.describe()} (R σt' = {sc.geometry.radius / sc.medium.mean_free_path:.3g}): its "
            f"great-circle profile per unit area of the sphere, {c.bins} bins with |s| in [{lo:g}, {hi:.3g}] mean "
            "free paths of arc")


def _distance_terms(p: dict, q: dict) -> dict:
    la = abs(math.log10(1.0 - p["albedo_reduced"] + 0.01) - math.log10(1.0 - q["albedo_reduced"] + 0.01))
    return {"albedo_reduced": abs(p["albedo_reduced"] - q["albedo_reduced"]), "log_absorption": la,
            "theta_i": abs(p["theta_i"] - q["theta_i"]), "eta": abs(p["eta"] - q["eta"]), "g": abs(p["g"] - q["g"])}


def _params(medium, theta_i) -> dict:
    return {"albedo_reduced": medium.albedo_reduced, "theta_i": float(theta_i), "eta": medium.eta, "g": medium.g}


def terms_text(t: dict, near: dict = NEAR) -> str:
    """Each term's distance against its limit, ``|Δg| = 0.8 > 0.1``, in the order of ``near``
    (:data:`NEAR`, or :data:`NEAR_SLAB` on a slab)."""
    def one(k):
        unit = "°" if k == "theta_i" else ""
        rel = "<=" if t[k] <= near[k] + 1e-12 else ">"
        return f"|Δ{_TERM_LABEL[k]}| = {t[k]:.3g}{unit} {rel} {near[k]:g}{unit}"

    return ", ".join(one(k) for k in near)


def _medium_text(p: dict) -> str:
    return f"α' = {p['albedo_reduced']:.4g}, θi = {p['theta_i']:g}°, η = {p['eta']:g}, g = {p['g']:g}"


def _usable(refs, name) -> bool:
    """The scene has a reference with at least one bin precise enough to compare."""
    ref = refs.get(name)
    return ref is not None and profiles.compare(ref.rd, ref).bins > 0


def nearest_scene(refs, medium, theta_i: float) -> tuple[str | None, dict | None, str | None]:
    """The catalogue scene with a usable reference (one it can compare on) nearest to (α', θi, η,
    g) of ``medium``, near in every term of :data:`NEAR`; returns (name, distance terms, None),
    or (None, terms of the nearest, why) when no such scene is near."""
    want = _params(medium, theta_i)
    ranked = []
    for name, sc in profiles.scenes(geometry="halfspace").items():
        t = _distance_terms(want, _params(sc.medium, sc.theta_i))
        score = math.sqrt(sum((t[k] / NEAR[k]) ** 2 for k in NEAR))
        ranked.append((score, name, t))
    ranked.sort()
    for score, name, t in ranked:
        if all(t[k] <= NEAR[k] + 1e-12 for k in NEAR):
            if _usable(refs, name):
                return name, t, None
        else:
            break
    # nothing near with a reference: describe the nearest stored one
    for score, name, t in ranked:
        if _usable(refs, name):
            return None, t, (f"no catalogue scene with a reference is near {_medium_text(want)}; the nearest, "
                             f"{name}, is near in some terms only: {terms_text(t)}")
    return None, None, "no catalogue scene has a reference (run 'make references')"


def advise_medium(ev, medium, theta_i: float = 0.0, tolerance: float = 0.05, trace: bool = True,
                  time_limit: float | None = 60.0, error: float = 0.03, seed: int = 0, progress: bool = True,
                  log=print) -> Advice:
    """:func:`advise` on the nearest catalogue scene to (medium, θi). When no scene with a
    reference is near, the medium is traced itself (``trace``; the scene of
    :func:`profiles.scene_for_medium`: ``error`` in 95% of the bins out to 8 mean free paths,
    within ``time_limit`` seconds, progress shown) and the advice is given on that run;
    ``ValueError`` (saying why) when tracing is off."""
    name, t, why = nearest_scene(ev.refs, medium, theta_i)
    if name is None:
        if not trace:
            raise ValueError(why)
        sc = profiles.scene_for_medium(medium, theta_i, error=error, time_limit=time_limit, seed=seed)
        limit = f" within {time_limit:g} s" if time_limit else ""
        log(f"{why}: tracing the medium itself to {error:.0%} in 95% of the bins out to 8 mean free paths{limit}")
        res = profiles.trace_scene(sc, progress=progress)
        if res.partial:
            raise KeyboardInterrupt
        ev.refs.add(profiles.Reference(sc, res))
        a = advise(ev, sc.name, tolerance)
        asked = _medium_text(_params(medium, theta_i))
        a.via = (f"advice from a run traced for it now (no catalogue scene is near {asked}"
                 f"{'' if t is None else ' in every term'}): {res.photons:,d} photons in "
                 f"{res.stats['runtime_s']:.0f} s; {res.target_line().strip()}")
        return a
    sc = profiles.scene(name)
    a = advise(ev, name, tolerance)
    exact = all(v < 1e-9 for v in t.values())
    a.via = (f"using catalogue scene {name} ({_medium_text(_params(sc.medium, sc.theta_i))}), "
             + ("which matches" if exact else "the nearest to")
             + f" {_medium_text(_params(medium, theta_i))}: {terms_text(t)}")
    return a


# ---- the table -----------------------------------------------------------------------------------
def summary_rows(ev, scene_names) -> tuple[list[dict], list[dict]]:
    """(per-scene rows with the advice, per-(scene, model) rows) for the scenes with a reference."""
    names = ev.refs.available(scene_names)
    ev.prepare(names)
    scene_rows, model_rows = [], []
    for n in names:
        sc = profiles.scene(n)
        what = f"{sc.material}/{sc.channel}" if sc.material else ""
        row = {"scene": n, "regime": sc.regime, "what": what, "albedo_reduced": sc.medium.albedo_reduced,
               "theta_i": sc.theta_i, "eta": sc.medium.eta, "g": sc.medium.g, "rms": {}}
        for m in ev.models:
            c, st = ev.comparison(m, n), ev.status(m, n)
            h = ev.health(m, n)
            issues = ev.domain_issues(m, n)
            row["rms"][m] = float("nan") if c is None else c.rms_rel_error
            model_rows.append({"scene": n, "model": m, "status": st,
                               "max_rel_error": None if c is None else c.max_rel_error,
                               "rms_rel_error": None if c is None else c.rms_rel_error,
                               "total_rel_error": None if c is None else c.total_rel_error,
                               "ms_per_profile": None if ev.seconds(m, n) is None else 1e3 * ev.seconds(m, n),
                               "bins": None if c is None else c.bins,
                               "negative": None if h is None else h.negative, "nan": None if h is None else h.nan,
                               "out_of_domain": "; ".join(issues)})
        for tol in TOLERANCES:
            a = advise(ev, n, tol)
            row[f"within_{int(round(100 * tol))}"] = a.model
            row["bins"] = a.bins
        scene_rows.append(row)
    return scene_rows, model_rows


def measured_costs(model_rows) -> dict:
    """Median ms per profile of each model over the rows, in the rows' model order."""
    out = {}
    for m in dict.fromkeys(r["model"] for r in model_rows):
        v = [r["ms_per_profile"] for r in model_rows if r["model"] == m and r["ms_per_profile"] is not None]
        out[m] = float(np.median(v)) if v else float("nan")
    return out


def _ranking(models) -> str:
    return " < ".join(short_label(m) for m in cost_order(models))


def cost_note(costs: dict) -> str:
    meas = sorted((v, m) for m, v in costs.items() if np.isfinite(v))
    order = [m for _, m in meas]
    fixed = cost_order(order)
    s = ("Measured median time per 1001-point profile: "
         + ", ".join(f"{short_label(m)} {costs[m]:.3g} ms" for m in order))
    if order != fixed:
        s += (". The measured order differs from the fixed ranking used for the advice ("
              + _ranking(list(costs)) + "): models within a small factor swap with load.")
    else:
        s += ", the same order as the ranking used for the advice."
    return s


def _advice_cell(row, key) -> str:
    if row["bins"] == 0:
        return "n/a (reference too noisy)"
    return row[key] or "none"


def _pct_cell(v):
    """A percentage; "non-finite" for an infinite error (profiles.compare: a NaN or infinite model
    bin), "n/a" where nothing was compared."""
    if v is None or np.isnan(v):
        return "n/a"
    return "non-finite" if np.isinf(v) else f"{100 * v:.1f}"


def _markdown(scene_rows, model_rows, costs, notes) -> str:
    models = list(costs)
    L = ["# Summary: errors against the path-traced references, and the cheapest model within 5% / 10%", ""]
    L += [f"{len(scene_rows)} scenes with a reference. RMS and max relative error over the bins of "
          "`profiles.compare` (|x| in [0.5, 16] mean free paths, 8 for map scenes; reference relative standard "
          "error < 5%), error of the total ∫Rd dA, time of a 1001-point profile. Cheapest: the ranking "
          + _ranking(models) + ".", "", cost_note(costs), ""]
    L += [f"- {n}" for n in notes] + ([""] if notes else [])
    L += ["## Model no more than a scene needs (RMS relative error, %)", ""]
    head = ["scene", "α'", "θi", "η", "g"] + [short_label(m) for m in models] + ["cheapest ≤ 5%", "cheapest ≤ 10%"]
    L += ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in scene_rows:
        cells = [r["scene"] + (f" ({r['what']})" if r["what"] else ""), f"{r['albedo_reduced']:.3f}",
                 f"{r['theta_i']:g}", f"{r['eta']:g}", f"{r['g']:g}"]
        cells += [_pct_cell(r["rms"][m]) for m in models]
        cells += [_advice_cell(r, "within_5"), _advice_cell(r, "within_10")]
        L.append("| " + " | ".join(cells) + " |")
    L += ["", "## Per scene and model", ""]
    head = ["scene", "model", "max %", "RMS %", "total %", "ms/profile", "bins", "notes"]
    L += ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in model_rows:
        note = []
        if r["status"] != "ok":
            note.append(r["status"])
        if r["negative"]:
            note.append(f"{r['negative']} negative")
        if r["nan"]:
            note.append(f"{r['nan']} non-finite")
        if r["out_of_domain"]:
            note.append("out of domain: " + r["out_of_domain"])
        tot = "n/a" if r["total_rel_error"] is None else f"{signed_text(100 * r['total_rel_error'], 1)}"
        ms = "n/a" if r["ms_per_profile"] is None else f"{r['ms_per_profile']:.3f}"
        L.append("| " + " | ".join([r["scene"], r["model"], _pct_cell(r["max_rel_error"]),
                                    _pct_cell(r["rms_rel_error"]), tot, ms, str(r["bins"] or ""),
                                    "; ".join(note).replace("|", "/")]) + " |")
    return "\n".join(L) + "\n"


def _colour(v) -> str:
    if v is not None and np.isinf(v):
        return "#fcae91"
    if v is None or not np.isfinite(v):
        return "#eeeeee"
    if v <= 0.05:
        return "#c7e9c0"
    if v <= 0.10:
        return "#fff3b0"
    if v <= 0.30:
        return "#fdd0a2"
    return "#fcae91"


def _html(scene_rows, model_rows, costs, notes) -> str:
    e = html.escape
    models = list(costs)
    H = ["<h3>Model no more than a scene needs</h3>",
         f"<p>{len(scene_rows)} scenes with a reference; cells: RMS relative error in % (green ≤ 5%, yellow ≤ 10%, "
         f"orange ≤ 30%, red above). Cheapest: the ranking {e(_ranking(models))}. "
         f"{e(cost_note(costs))}</p>"]
    H += [f"<p class='note'>{e(n)}</p>" for n in notes]
    head = ["scene", "α'", "θi", "η", "g"] + [short_label(m) for m in models] + ["cheapest ≤ 5%", "cheapest ≤ 10%"]
    H.append("<div class='scroll'><table class='summary'><thead><tr>" + "".join(f"<th>{e(h)}</th>" for h in head)
             + "</tr></thead><tbody>")
    for r in scene_rows:
        cells = [f"<td>{e(r['scene'])}{'<br><small>' + e(r['what']) + '</small>' if r['what'] else ''}</td>",
                 f"<td>{r['albedo_reduced']:.3f}</td>", f"<td>{r['theta_i']:g}</td>", f"<td>{r['eta']:g}</td>",
                 f"<td>{r['g']:g}</td>"]
        cells += [f"<td style='background:{_colour(r['rms'][m])}'>{_pct_cell(r['rms'][m])}</td>" for m in models]
        cells += [f"<td><b>{e(_advice_cell(r, 'within_5'))}</b></td>", f"<td>{e(_advice_cell(r, 'within_10'))}</td>"]
        H.append("<tr>" + "".join(cells) + "</tr>")
    H.append("</tbody></table></div>")
    H.append("<h3>Per scene and model</h3><div class='scroll'><table class='summary'><thead><tr>"
             + "".join(f"<th>{h}</th>" for h in ["scene", "model", "max %", "RMS %", "total %", "ms/profile",
                                                 "bins", "notes"]) + "</tr></thead><tbody>")
    for r in model_rows:
        note = [r["status"]] if r["status"] != "ok" else []
        if r["negative"]:
            note.append(f"{r['negative']} negative")
        if r["nan"]:
            note.append(f"{r['nan']} non-finite")
        if r["out_of_domain"]:
            note.append("out of domain: " + r["out_of_domain"])
        tot = "n/a" if r["total_rel_error"] is None else f"{signed_text(100 * r['total_rel_error'], 1)}"
        ms = "n/a" if r["ms_per_profile"] is None else f"{r['ms_per_profile']:.3f}"
        H.append(f"<tr><td>{e(r['scene'])}</td><td>{e(r['model'])}</td><td>{_pct_cell(r['max_rel_error'])}</td>"
                 f"<td style='background:{_colour(r['rms_rel_error'])}'>{_pct_cell(r['rms_rel_error'])}</td>"
                 f"<td>{tot}</td><td>{ms}</td><td>{r['bins'] or ''}</td><td><small>{e('; '.join(note))}</small></td></tr>")
    H.append("</tbody></table></div>")
    return "\n".join(H)


def write_tables(ev, scene_names, out_dir) -> dict:
    """Write summary.md, summary.html (a fragment for the index, also standalone) and summary.csv."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    scene_rows, model_rows = summary_rows(ev, scene_names)
    costs = measured_costs(model_rows)
    notes = []
    miss = ev.refs.missing_note(scene_names)
    if miss:
        notes.append(miss)
    noisy = [r["scene"] for r in scene_rows if r["bins"] == 0]
    if noisy:
        notes.append(f"{len(noisy)} scene(s) have no reference bin with a relative standard error under 5% in the "
                     f"compared range, so no model can be held against them: {', '.join(noisy)}")
    failed = [f"{r['model']} on {r['scene']} ({r['status']})" for r in model_rows if r["status"] != "ok"]
    if failed:
        notes.append("no result: " + ", ".join(failed))
    md = _markdown(scene_rows, model_rows, costs, notes)
    frag = _html(scene_rows, model_rows, costs, notes)
    (out_dir / "summary.md").write_text(md, encoding="utf-8")
    (out_dir / "summary.html").write_text(
        "<!doctype html><meta charset='utf-8'><title>bssrdf-ref summary</title>"
        "<style>body{font-family:sans-serif;margin:1.5em}table{border-collapse:collapse;font-size:12px}"
        "td,th{border:1px solid #ccc;padding:2px 5px;text-align:right}td:first-child{text-align:left}"
        ".note{color:#a33}</style>\n" + frag, encoding="utf-8")
    with open(out_dir / "summary.csv", "w", newline="", encoding="utf-8") as fh:
        w = csv.DictWriter(fh, fieldnames=list(model_rows[0]) if model_rows else ["scene"])
        w.writeheader()
        w.writerows(model_rows)
    return {"scene_rows": scene_rows, "model_rows": model_rows, "costs": costs, "notes": notes,
            "html": frag, "files": [out_dir / "summary.md", out_dir / "summary.html", out_dir / "summary.csv"]}


# ---- advice on a slab ------------------------------------------------------------------------------
#: the models ``advise`` holds against a slab by default: the paper's six (each gives its half-space
#: reflectance, which ignores the thickness, and no transmittance) and the multipole (Donner & Jensen
#: 2005), derived for the slab on both faces
SLAB_MODELS = PAPER_MODELS + ("multipole",)
#: cheapest first on a slab: :data:`COST_ORDER` with the multipole before photon beam diffusion and
#: single scattering last; best of 5 of a 1001-point profile on a slab, one thread, this 2-core machine,
#: τ 0.25, 2, 16 at α' 0.5 and 0.99 (benchmarks/bench_slab_advice.py --cost): the five diffusion and
#: empirical models 0.1-0.6 ms, the multipole 1.0-3.6 ms (its image pairs), photon beam diffusion
#: 2.9-8.3 ms, single scattering in a slab 12-1550 ms
SLAB_COST_ORDER = COST_ORDER[:5] + ("multipole", "photon-beam-diffusion", "single-scattering")
#: a medium and thickness are "near" a slab scene when every term of :data:`NEAR` is, its optical
#: thickness τ = T σt' is within a quarter octave of the scene's (|Δlog2 τ| <= 0.25; the catalogue's τ
#: are an octave apart, so a τ halfway between two of them in log is traced rather than answered from
#: either), and the index below the slab within 0.1 (as η's). Measured (benchmarks/bench_slab_advice.py,
#: 90 traced slabs): a quarter octave in τ moves the models' RMS errors by a median 15% of themselves
#: and changes the advice in 6 of 324 cases, half an octave by 30% and in 10 of 324
NEAR_SLAB = {**NEAR, "log_tau": 0.25, "eta_below": 0.1}

assert set(SLAB_COST_ORDER) >= set(SLAB_MODELS)


def slab_sides(side: str | None) -> tuple[str, ...]:
    """The sides of ``--side`` on a slab: ``reflect``, ``transmit`` or ``both`` (None: both)."""
    if side in (None, "both"):
        return ("reflect", "transmit")
    if side not in ("reflect", "transmit"):
        raise ValueError(f"side must be reflect, transmit or both; got {side!r}")
    return (side,)


def _slab_job(model_name: str, ref, sides):
    """A job: {side: ("ok", Comparison) or ("no transmittance", None)} of one model on one slab reference."""
    from bssrdf_ref.models import get_model

    def job():
        m, out = get_model(model_name), {}
        for side in sides:
            if not m.supports(ref.scene.geometry, side):
                out[side] = ("no transmittance", None)
                continue
            curve = profiles.model_curve(m, ref, side=side)
            out[side] = ("ok", profiles.compare(curve, ref, order=profiles.reference_order(m), side=side))
        return out

    return job


def slab_comparisons(ref, models, sides, timeout: float = 30.0, workers: int | None = None) -> dict:
    """{(model, side): (status, profiles.Comparison or None)} of each model on each side of the slab
    reference ``ref``: the model's bin averages on the side's bins (``profiles.model_curve``)
    against the reference view of ``profiles.reference_order``. Status ``ok``, ``no transmittance``
    (a half-space model's bottom face), or ``timeout`` / ``error`` (each model in a forked worker of
    its own, :func:`reports.isolated.run_isolated`, ``timeout`` seconds per side)."""
    from .isolated import run_isolated

    jobs = {m: _slab_job(m, ref, tuple(sides)) for m in models}
    out = {}
    for m, res in run_isolated(jobs, workers=workers, timeout=timeout * len(sides)).items():
        for side in sides:
            out[(m, side)] = res.value[side] if res.status == "ok" else (res.status, None)
    return out


@dataclass
class SlabAdvice:
    """The answer of :func:`advise_slab` for one slab scene: the cheapest model within the tolerance
    on every side of ``sides``."""

    scene: str
    geometry: str  # the slab, described
    tolerance: float
    sides: tuple
    model: str | None
    rms: dict = field(default_factory=dict)  # side -> RMS of the model chosen
    candidates: list = field(default_factory=list)  # (model, {side: RMS or NaN}, {side: status}) in cost order
    best: str | None = None  # the lowest worst-side RMS of the models that answer every side
    best_rms: float | None = None
    via: str | None = None
    bins: dict = field(default_factory=dict)  # side -> reference bins compared (0: too noisy there)

    def _sides_text(self) -> str:
        return "both sides" if len(self.sides) == 2 else f"the {self.sides[0]} side"

    def text(self) -> str:
        lines = [self.via] if self.via else []
        noisy = [sd for sd in self.sides if self.bins.get(sd, 0) == 0]
        where = f"scene {self.scene} ({self.geometry})"
        if noisy:
            lines.append(f"no bin of the {' and '.join(noisy)} side of {where}'s reference is precise enough to "
                         "compare (relative standard error < 5% within the compared range): no advice on "
                         + ("it" if len(noisy) == 1 else "them")
                         + ("" if len(noisy) == len(self.sides) else
                            f"; ask --side {next(sd for sd in self.sides if sd not in noisy)}"))
        elif self.model is None:
            lines.append(f"no model is within {fmt_pct(self.tolerance, 0)} RMS relative error on {self._sides_text()} "
                         f"of {where}"
                         + (f"; the closest is {self.best} ({fmt_pct(self.best_rms)})" if self.best else ""))
        else:
            got = ", ".join(f"{sd} {fmt_pct(self.rms[sd])}" for sd in self.sides)
            lines.append(f"{self.model}: the cheapest model within {fmt_pct(self.tolerance, 0)} RMS relative error on "
                         f"{self._sides_text()} of {where} ({got})")
        lines.append(f"  models, cheapest first (RMS relative error against the reference: {', '.join(self.sides)}):")
        for m, rms, status in self.candidates:
            cells = [fmt_pct(rms[sd]) if status[sd] == "ok" else status[sd] for sd in self.sides]
            mark = "  <-" if m == self.model else ""
            lines.append(f"    {m:24s} " + " ".join(f"{c:>16s}" for c in cells) + mark)
        return "\n".join(lines) + "\n"


def _usable_sides(ref, sides) -> dict:
    """{side: bins any comparison on that side uses} (the reference against itself)."""
    out = {}
    for sd in sides:
        own = ref.profile("all", sd)[1]
        out[sd] = profiles.compare(own, ref, side=sd).bins
    return out


def advise_slab(refs, scene_name: str, tolerance: float = 0.05, sides=("reflect", "transmit"),
                models=SLAB_MODELS, timeout: float = 30.0) -> SlabAdvice:
    """The cheapest of ``models`` (in :data:`SLAB_COST_ORDER`) whose RMS relative error over the
    compared bins is within ``tolerance`` on every side of ``sides`` of the slab scene's reference
    (from the :class:`reports.common.ReferenceSet` ``refs``). A model without a side asked
    (a half-space model's transmittance) cannot be the answer. ``ValueError`` for a scene without
    a reference, a scene that is not a slab, or a bad tolerance."""
    if not (isinstance(tolerance, (int, float)) and 0 < tolerance and math.isfinite(tolerance)):
        raise ValueError(f"tolerance must be a number > 0 (a fraction, 0.05 = 5%); got {tolerance!r}")
    ref = refs.get(scene_name)
    if ref is None:
        profiles.scene(scene_name)  # ValueError for an unknown scene
        raise ValueError(f"scene {scene_name!r} has no usable reference ({refs.missing.get(scene_name, '')})")
    g = ref.scene.geometry
    if g.kind != "slab":
        raise ValueError(f"scene {scene_name} is a {g.describe()}, not a slab: advise it without --side/--thickness")
    sides = tuple(sides)
    order = cost_order(list(models), SLAB_COST_ORDER)
    cmp = slab_comparisons(ref, order, sides, timeout=timeout)
    cands, choice, rms_choice, ok = [], None, {}, []
    bins = _usable_sides(ref, sides)
    for m in order:
        rms = {sd: (float("nan") if cmp[(m, sd)][1] is None else cmp[(m, sd)][1].rms_rel_error) for sd in sides}
        status = {sd: cmp[(m, sd)][0] for sd in sides}
        cands.append((m, rms, status))
        answers = all(status[sd] == "ok" and np.isfinite(rms[sd]) for sd in sides)
        if answers:
            ok.append((max(rms.values()), m))
            if choice is None and all(bins[sd] > 0 for sd in sides) and max(rms.values()) <= tolerance:
                choice, rms_choice = m, rms
    best_rms, best = min(ok) if ok else (None, None)
    return SlabAdvice(scene_name, g.describe(), float(tolerance), sides, choice, rms_choice, cands, best, best_rms,
                      bins=bins)


def _slab_params(medium, theta_i, geometry) -> dict:
    below = medium.eta if geometry.eta_below is None else geometry.eta_below
    return {**_params(medium, theta_i), "tau": geometry.thickness / medium.mean_free_path, "eta_below": below}


def _slab_terms(p: dict, q: dict) -> dict:
    return {**_distance_terms(p, q), "log_tau": abs(math.log2(p["tau"] / q["tau"])),
            "eta_below": abs(p["eta_below"] - q["eta_below"])}


def _slab_text(p: dict) -> str:
    below = "" if abs(p["eta_below"] - p["eta"]) < 1e-12 else f", η below = {p['eta_below']:g}"
    return f"{_medium_text(p)}, τ = {p['tau']:.4g}{below}"


def nearest_slab_scene(refs, medium, theta_i: float, geometry,
                       sides=("reflect", "transmit")) -> tuple[str | None, dict | None, str | None]:
    """The slab scene of the catalogue with a reference that compares on one of ``sides`` at least,
    nearest to (α', θi, η, g, τ = T σt', η below) of ``medium`` in the slab ``geometry``, near in
    every term of :data:`NEAR_SLAB`: (name, distance terms, None), or (None, terms of the nearest,
    why) when none is near."""
    want = _slab_params(medium, theta_i, geometry)
    ranked = []
    for name, sc in profiles.scenes(geometry="slab").items():
        t = _slab_terms(want, _slab_params(sc.medium, sc.theta_i, sc.geometry))
        ranked.append((math.sqrt(sum((t[k] / NEAR_SLAB[k]) ** 2 for k in NEAR_SLAB)), name, t))
    ranked.sort()

    def usable(name):
        ref = refs.get(name)
        return ref is not None and any(v > 0 for v in _usable_sides(ref, sides).values())

    for _, name, t in ranked:
        if not all(t[k] <= NEAR_SLAB[k] + 1e-12 for k in NEAR_SLAB):
            break
        if usable(name):
            return name, t, None
    for _, name, t in ranked:
        if usable(name):
            return None, t, (f"no slab scene with a reference is near {_slab_text(want)}; the nearest, {name}, is "
                             f"near in some terms only: {terms_text(t, NEAR_SLAB)}")
    return None, None, (f"no slab scene has a reference near {_slab_text(want)} (none is stored: run "
                        "'make references')")


def advise_slab_medium(refs, medium, theta_i: float, geometry, tolerance: float = 0.05,
                       sides=("reflect", "transmit"), models=SLAB_MODELS, trace: bool = True,
                       time_limit: float | None = 60.0, error: float = 0.03, seed: int = 0, progress: bool = True,
                       log=print) -> SlabAdvice:
    """:func:`advise_slab` on the slab scene nearest to (medium, θi, slab ``geometry``) by
    :data:`NEAR_SLAB`; when none with a reference is near, the medium is traced in the slab itself
    (``trace``; :func:`profiles.scene_for_medium` with the geometry: ``error`` in 95% of each
    face's bins out to 8 mean free paths, within ``time_limit`` seconds) and the advice is given
    on that run; ``ValueError`` (saying why) when tracing is off."""
    name, t, why = nearest_slab_scene(refs, medium, theta_i, geometry, sides)
    asked = _slab_text(_slab_params(medium, theta_i, geometry))
    if name is None:
        if not trace:
            raise ValueError(why)
        sc = profiles.scene_for_medium(medium, theta_i, error=error, time_limit=time_limit, seed=seed,
                                       geometry=geometry)
        limit = f" within {time_limit:g} s" if time_limit else ""
        log(f"{why}: tracing the medium in the {geometry.describe()} itself to {error:.0%} in 95% of each face's bins "
            f"out to 8 mean free paths{limit}")
        res = profiles.trace_scene(sc, progress=progress)
        if res.partial:
            raise KeyboardInterrupt
        refs.add(profiles.Reference(sc, res))
        a = advise_slab(refs, sc.name, tolerance, sides, models)
        a.via = (f"advice from a run traced for it now (no slab scene is near {asked}"
                 f"{'' if t is None else ' in every term'}): {res.photons:,d} photons in "
                 f"{res.stats['runtime_s']:.0f} s; {res.target_line().strip() or 'a fixed photon budget'}")
        return a
    sc = profiles.scene(name)
    a = advise_slab(refs, name, tolerance, sides, models)
    exact = all(v < 1e-9 for v in t.values())
    a.via = (f"using catalogue scene {name} ({_slab_text(_slab_params(sc.medium, sc.theta_i, sc.geometry))}), "
             + ("which matches" if exact else "the nearest to") + f" {asked}: {terms_text(t, NEAR_SLAB)}")
    return a


# ---- advice on a sphere ----------------------------------------------------------------------------
#: a medium and radius are "near" a sphere scene when every term of :data:`NEAR` is and its radius in
#: mean free paths R σt' is within a quarter octave of the scene's (|Δlog2(R σt')| <= 0.25; the
#: catalogue's radii are an octave apart or more, so a radius halfway between two of them in log is
#: traced rather than answered from either). Measured on the sphere atlas (the paper's six models on
#: the catalogue's 36 spheres, adjacent radii): the RMS errors change per octave of R σt' by a median
#: 0.13 and a 90th percentile 0.52 in ln RMS, so about 3% (median) and 13% (90th percentile) of
#: themselves over a quarter octave
NEAR_SPHERE = {**NEAR, "log_radius": 0.25}


def _sphere_params(medium, theta_i, geometry) -> dict:
    return {**_params(medium, theta_i), "radius": geometry.radius / medium.mean_free_path}


def _sphere_terms(p: dict, q: dict) -> dict:
    return {**_distance_terms(p, q), "log_radius": abs(math.log2(p["radius"] / q["radius"]))}


def _sphere_text(p: dict) -> str:
    return f"{_medium_text(p)}, R σt' = {p['radius']:.4g}"


def nearest_sphere_scene(refs, medium, theta_i: float, geometry) -> tuple[str | None, dict | None, str | None]:
    """The sphere scene of the catalogue with a usable reference nearest to (α', θi, η, g, R σt') of
    ``medium`` in the sphere ``geometry``, near in every term of :data:`NEAR_SPHERE`: (name,
    distance terms, None), or (None, terms of the nearest, why) when none is near."""
    want = _sphere_params(medium, theta_i, geometry)
    ranked = []
    for name, sc in profiles.scenes(geometry="sphere").items():
        t = _sphere_terms(want, _sphere_params(sc.medium, sc.theta_i, sc.geometry))
        ranked.append((math.sqrt(sum((t[k] / NEAR_SPHERE[k]) ** 2 for k in NEAR_SPHERE)), name, t))
    ranked.sort()
    for _, name, t in ranked:
        if not all(t[k] <= NEAR_SPHERE[k] + 1e-12 for k in NEAR_SPHERE):
            break
        if _usable(refs, name):
            return name, t, None
    for _, name, t in ranked:
        if _usable(refs, name):
            return None, t, (f"no sphere scene with a reference is near {_sphere_text(want)}; the nearest, {name}, "
                             f"is near in some terms only: {terms_text(t, NEAR_SPHERE)}")
    return None, None, (f"no sphere scene has a reference near {_sphere_text(want)} (none is stored: run "
                        "'make references')")


def advise_sphere_medium(ev, medium, theta_i: float, geometry, tolerance: float = 0.05, trace: bool = True,
                         time_limit: float | None = 60.0, error: float = 0.03, seed: int = 0, progress: bool = True,
                         log=print) -> Advice:
    """:func:`advise` on the sphere scene nearest to (medium, θi, sphere ``geometry``) by
    :data:`NEAR_SPHERE`; when none with a reference is near, the medium is traced in the sphere
    itself (``trace``; :func:`profiles.scene_for_medium` with the geometry: ``error`` in 95% of the
    great-circle bins out to min(8, πR) mean free paths of arc, within ``time_limit`` seconds) and
    the advice is given on that run; ``ValueError`` (saying why) when tracing is off."""
    name, t, why = nearest_sphere_scene(ev.refs, medium, theta_i, geometry)
    asked = _sphere_text(_sphere_params(medium, theta_i, geometry))
    if name is None:
        if not trace:
            raise ValueError(why)
        sc = profiles.scene_for_medium(medium, theta_i, error=error, time_limit=time_limit, seed=seed,
                                       geometry=geometry)
        limit = f" within {time_limit:g} s" if time_limit else ""
        reach = min(8.0, sc.x_max)
        log(f"{why}: tracing the medium in the {geometry.describe()} itself to {error:.0%} in 95% of the great-circle "
            f"bins out to {reach:g} mean free paths of arc{limit}")
        res = profiles.trace_scene(sc, progress=progress)
        if res.partial:
            raise KeyboardInterrupt
        ev.refs.add(profiles.Reference(sc, res))
        a = advise(ev, sc.name, tolerance)
        a.via = (f"advice from a run traced for it now (no sphere scene is near {asked}"
                 f"{'' if t is None else ' in every term'}): {res.photons:,d} photons in "
                 f"{res.stats['runtime_s']:.0f} s; {res.target_line().strip() or 'a fixed photon budget'}")
        return a
    sc = profiles.scene(name)
    a = advise(ev, name, tolerance)
    exact = all(v < 1e-9 for v in t.values())
    a.via = (f"using catalogue scene {name} ({_sphere_text(_sphere_params(sc.medium, sc.theta_i, sc.geometry))}), "
             + ("which matches" if exact else "the nearest to") + f" {asked}: {terms_text(t, NEAR_SPHERE)}")
    return a
