"""The report's verdicts as plain data, and what changed between two sets of them.

A verdict set (:func:`collect`) holds, for the stored references an evaluator reads: the slides'
claim per paper panel (:func:`reports.paper_profiles.claim_findings`), the RMS relative error of
every stability-map cell, ``advise``'s answer per scene at its default 5% tolerance, and each
reference's precision against its target (:func:`reports.ground_truth.precision_row`). It is
JSON-able, so a set made from one checkout (say, before the references are regenerated) can be
compared with one made from another: :func:`changes_markdown` lists every verdict that differs.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from . import ground_truth, paper_profiles, stability_maps
from .summary import advise

__all__ = ["BOUNDS", "collect", "claim_record", "advice_record", "save", "load", "claim_changes", "cell_changes",
           "advice_changes", "curve_agreement", "precision_summary", "changes_markdown"]

BOUNDS = (0.05, 0.2, 1.0)  # the stability maps' colour bounds


def _finite(v):
    return None if v is None or not math.isfinite(v) else float(v)


def collect(ev, names) -> dict:
    """The verdicts of evaluator ``ev`` on the scenes ``names`` (their references must load)."""
    ev.prepare(names)
    claim = paper_profiles.claim_findings({n: paper_profiles.panel_data(ev, n) for n in paper_profiles.register(ev)})
    cells = {}
    for m in ev.models:
        for n in stability_maps.map_scenes():
            c = ev.comparison(m, n)
            cells[f"{m} | {n}"] = None if c is None else _finite(c.rms_rel_error)
    answers = {n: advice_record(ev, n) for n in names}
    precision, curves = {}, {}
    for n in names:
        ref = ev.refs.get(n)
        row = ground_truth.precision_row(ref)
        precision[n] = {k: (_finite(v) if isinstance(v, float) else v) for k, v in row.items()}
        x, rd, err = ref.profile()
        curves[n] = {"regime": ref.scene.regime, "x": x.tolist(), "rd": rd.tolist(), "err": err.tolist(),
                     "flagged": ref.heavy_tail().tolist(), "total": ref.total, "total_err": ref.total_stderr}
    return {"claim": [claim_record(f) for f in claim], "cells": cells, "advice": answers, "precision": precision,
            "curves": curves}


def claim_record(f: dict) -> dict:
    """What a verdict set keeps of one panel's finding (:func:`reports.paper_profiles.claim_findings`)."""
    return {"scene": f["scene"], "holds": bool(f["holds"]), "dd_rms": _finite(f["dd_rms"]),
            "best_diffusion": f["best_diffusion"], "best_diffusion_rms": _finite(f["best_diffusion_rms"])}


def advice_record(ev, name: str) -> dict:
    """What a verdict set keeps of ``advise``'s answer on one scene at its default 5% tolerance."""
    a = advise(ev, name)
    return {"model": a.model, "best": a.best, "best_rms": _finite(a.best_rms)}


def save(verdicts: dict, path) -> None:
    Path(path).write_text(json.dumps(verdicts, indent=1, sort_keys=True), encoding="utf-8")


def load(path) -> dict:
    return json.loads(Path(path).read_text(encoding="utf-8"))


def _pct(v) -> str:
    return "n/a" if v is None else f"{v:.1%}"


def _band(v) -> int:
    return sum(v > b for b in BOUNDS)


def claim_changes(old: dict, new: dict) -> list[str]:
    """Markdown: the claim per paper panel before and after, and how many verdicts flipped."""
    before = {f["scene"]: f for f in old["claim"]}
    lines = ["| panel | before: holds (DD / best diffusion) | after: holds (DD / best diffusion) |", "|---|---|---|"]
    flipped = 0

    def fmt(f):
        if f is None:
            return "no finding"
        return f"{'yes' if f['holds'] else 'no'} ({_pct(f['dd_rms'])} / {_pct(f['best_diffusion_rms'])})"

    for b in new["claim"]:
        a = before.get(b["scene"])
        flip = a is not None and a["holds"] != b["holds"]
        flipped += flip
        lines.append(f"| {b['scene']}{' **(verdict changed)**' if flip else ''} | {fmt(a)} | {fmt(b)} |")
    held, holds = sum(f["holds"] for f in old["claim"]), sum(f["holds"] for f in new["claim"])
    lines += ["", f"Verdicts changed: {flipped} of {len(new['claim'])}; the claim holds in "
              f"{held} panels before and {holds} after."]
    return lines


def cell_changes(old: dict, new: dict, moved_by: float = 0.005) -> list[str]:
    """Markdown: the stability-map cells whose RMS error moved by more than ``moved_by``."""
    lines = ["| model | scene | before | after | colour band changed |", "|---|---|---|---|---|"]
    moved = crossed = 0
    for key, b in new["cells"].items():
        a = old["cells"].get(key)
        if a is None or b is None or abs(a - b) <= moved_by:
            continue
        moved += 1
        cross = _band(a) != _band(b)
        crossed += cross
        model, scene = key.split(" | ")
        lines.append(f"| {model} | {scene} | {a:.1%} | {b:.1%} | {'yes' if cross else ''} |")
    lines += ["", f"{moved} cells moved by more than {moved_by:.1%}, {crossed} of them across a colour bound "
              f"({', '.join(f'{b:.0%}' for b in BOUNDS)})."]
    return lines


def advice_changes(old: dict, new: dict) -> list[str]:
    """Markdown: the scenes whose ``advise`` answer (the model advised, or the closest) changed."""
    lines = ["| scene | before | after |", "|---|---|---|"]
    n = 0
    for name, b in new["advice"].items():
        a = old["advice"].get(name)
        if a is None or (a["model"], a["best"]) == (b["model"], b["best"]):
            continue
        n += 1
        lines.append(f"| {name} | {a['model'] or 'none'} (best {a['best']}, {_pct(a['best_rms'])}) | "
                     f"{b['model'] or 'none'} (best {b['best']}, {_pct(b['best_rms'])}) |")
    lines += ["", f"{n} of {len(new['advice'])} answers changed (the model advised, or the closest model)."]
    return lines


def curve_agreement(old: dict, new: dict, resolved: float = 0.1) -> dict:
    """The two sets' reference curves against each other, per regime: chi-square of
    (rd_new - rd_old) / sqrt(err_new² + err_old²) over the bins both resolve (relative standard
    error below ``resolved`` in both, flagged bins included) and of the totals, with the degrees of
    freedom. Two unbiased estimators of the same scene give chi-square/dof near 1 (independent runs;
    a shared seed with different techniques correlates them a little, which lowers it). A scene
    whose curve and total are the same in both (not traced again) is left out: it has nothing to
    compare, and its zeros would pull the chi-square down."""
    out = {}
    for name, b in new.get("curves", {}).items():
        a = old.get("curves", {}).get(name)
        if a is None or a["x"] != b["x"]:
            continue
        if a["rd"] == b["rd"] and a["err"] == b["err"] and a["total"] == b["total"]:
            continue
        r = out.setdefault(b["regime"], {"chi2": 0.0, "dof": 0, "scenes": 0, "total_chi2": 0.0, "worst": (0.0, "")})
        ra, rb = np.asarray(a["rd"]), np.asarray(b["rd"])
        ea, eb = np.asarray(a["err"]), np.asarray(b["err"])
        with np.errstate(divide="ignore", invalid="ignore"):
            ok = (ea < resolved * ra) & (eb < resolved * rb) & (ra > 0) & (rb > 0)
            z = (rb - ra)[ok] / np.hypot(ea, eb)[ok]
        r["chi2"] += float(np.sum(z**2))
        r["dof"] += int(ok.sum())
        r["scenes"] += 1
        zt = (b["total"] - a["total"]) / math.hypot(a["total_err"], b["total_err"])
        r["total_chi2"] += zt**2
        if z.size and np.max(np.abs(z)) > r["worst"][0]:
            r["worst"] = (float(np.max(np.abs(z))), name)
    return out


def precision_summary(verdicts: dict) -> dict:
    """Counts over the references' precision rows: targets met, below in bins / total, flagged
    share of the counted bins, stopped by the time limit, worst total error, minutes of tracing."""
    rows = [r for r in verdicts["precision"].values() if r["target"] is not None]
    counted = sum(r["bins_counted"] or 0 for r in rows)
    flagged = sum(r["bins_flagged"] or 0 for r in rows)
    totals = [r["total_reached"] for r in rows if r["total_reached"] is not None]
    return {"scenes": len(rows), "met": sum(bool(r["met"]) for r in rows),
            "below_bins": sum("bins" in (r["below"] or "") for r in rows),
            "below_total": sum("total" in (r["below"] or "") for r in rows),
            "time_limit": sum(r["stopped_by"] == "time_limit" for r in rows),
            "flagged": flagged, "counted": counted, "worst_total": max(totals) if totals else None,
            "minutes": sum(r["runtime_s"] or 0.0 for r in verdicts["precision"].values()) / 60}


def changes_markdown(old: dict, new: dict) -> str:
    """Every verdict that differs between ``old`` and ``new``, as one markdown page body."""
    p, q = precision_summary(old), precision_summary(new)
    lines = ["## The references against their targets", "",
             "| | before | after |", "|---|---|---|",
             f"| references meeting their whole target | {p['met']} of {p['scenes']} | {q['met']} of {q['scenes']} |",
             f"| below target in their bins | {p['below_bins']} | {q['below_bins']} |",
             f"| below target in their total | {p['below_total']} | {q['below_total']} |",
             f"| stopped by their time limit | {p['time_limit']} | {q['time_limit']} |",
             f"| counted bins flagged heavy-tailed | {p['flagged']} of {p['counted']} "
             f"({p['flagged'] / max(p['counted'], 1):.1%}) | {q['flagged']} of {q['counted']} "
             f"({q['flagged'] / max(q['counted'], 1):.1%}) |",
             f"| worst total relative error | {_pct(p['worst_total'])} | {_pct(q['worst_total'])} |",
             f"| tracing time of the catalogue | {p['minutes']:.1f} min | {q['minutes']:.1f} min |", "",
             "## The references before against after, per regime", "",
             "Chi-square of the differences over the bins both resolve (relative standard error < 10% in "
             "both, flagged bins included) and of the totals (one per scene), over the scenes traced again.", "",
             "| regime | scenes | bins | chi-square/dof (bins) | worst bin abs(z) | chi-square/dof (totals) |",
             "|---|---|---|---|---|---|"]
    agree = curve_agreement(old, new)
    for regime, r in sorted(agree.items()):
        lines.append(f"| {regime} | {r['scenes']} | {r['dof']} | {r['chi2'] / max(r['dof'], 1):.2f} "
                     f"| {r['worst'][0]:.1f} ({r['worst'][1]}) | {r['total_chi2'] / max(r['scenes'], 1):.2f} |")
    if agree:
        c, d = sum(r["chi2"] for r in agree.values()), sum(r["dof"] for r in agree.values())
        ct, n = sum(r["total_chi2"] for r in agree.values()), sum(r["scenes"] for r in agree.values())
        lines.append(f"| all | {n} | {d} | {c / max(d, 1):.2f} | | {ct / max(n, 1):.2f} |")
    lines += ["", "## The slides' claim, per paper panel", ""]
    lines += claim_changes(old, new)
    lines += ["", "## Stability-map cells (RMS relative error) that moved by more than 0.5 points", ""]
    lines += cell_changes(old, new)
    lines += ["", "## `advise` (5% RMS tolerance) answers that changed", ""]
    lines += advice_changes(old, new)
    return "\n".join(lines) + "\n"
