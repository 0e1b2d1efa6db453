"""The sphere atlas's figures, tables and files (the data: :mod:`reports.sphere_atlas`).

- ``sphere-rms``: each model's RMS relative error of the great-circle profile against R σt' (log
  axis), per θi (rows) and α' (columns), with the half-space value drawn as the limit R → ∞;
- ``sphere-profiles``: the great-circle profiles at θi = 45° (the oblique beam, where the directional
  dipole's own geometry matters) at R σt' = 1, 4, 64 (columns) per α' (rows), the tracer with its
  error bars and every model (θi = 0° is in the RMS figure and the CSV; one figure of profiles keeps
  the family within its budget);
- ``sphere-atlas.md`` / ``sphere-atlas.html`` (the table of radii below which each model passes 5%)
  and ``sphere-atlas.csv`` (one row per model and scene).
"""

from __future__ import annotations

import csv
import html
import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from . import sphere_atlas as sa  # noqa: E402
from .common import Figure, model_style, save_figure, short_label  # noqa: E402

__all__ = ["collect", "build", "threshold_table", "summary", "markdown", "CSV_COLUMNS"]

CSV_COLUMNS = ["model", "scene", "alpha_reduced", "theta_i", "radius_mfp", "status", "rms_rel_error", "bins",
               "halfspace_scene", "halfspace_rms_rel_error"]
#: where the half-space limit is drawn on the R axis (beyond the largest radius, labelled ∞)
_INF_AT = 300.0


def _log_y(ax) -> None:
    """A log y axis with a few decades as its ticks and no minor ones (cheap to lay out)."""
    ax.set_yscale("log")
    ax.yaxis.set_major_locator(matplotlib.ticker.LogLocator(base=10.0, numticks=6))
    ax.yaxis.set_minor_locator(matplotlib.ticker.NullLocator())


def collect(ev) -> dict:
    """Every number of the atlas: per (θi, α') the RMS data (:func:`reports.sphere_atlas.rms_data`)."""
    grid = sa.sphere_grid()
    cells = {}
    for t in grid.angles:
        for a in grid.albedos:
            d = sa.rms_data(ev, grid, t, a)
            d["have"] = any(n and ev.refs.get(n) is not None for n in d["scenes"])
            cells[(t, a)] = d
    return {"grid": grid, "cells": cells, "missing": sa.missing_scenes(ev, grid), "models": list(ev.models)}


# ---- RMS against R ---------------------------------------------------------------------------------
def _rms_figure(data: dict, out_dir) -> Figure:
    grid = data["grid"]
    nt, na = len(grid.angles), len(grid.albedos)
    fig, axes = plt.subplots(nt, na, figsize=(4.4 * na + 2.6, 3.6 * nt + 0.8), squeeze=False)
    fig.subplots_adjust(left=0.06, right=0.8, bottom=0.09, top=0.88, hspace=0.32, wspace=0.22)
    handles = {}
    for ti, t in enumerate(grid.angles):
        for ai, a in enumerate(grid.albedos):
            ax = axes[ti, ai]
            c = data["cells"][(t, a)]
            for m in data["models"]:
                md, st = c["models"][m], model_style(m, data["models"])
                ok = np.isfinite(md["rms"])
                if ok.any():
                    h, = ax.plot(c["radii"][ok], md["rms"][ok], color=st["color"], ls=st["ls"], marker=st["marker"],
                                 ms=4, lw=1.3)
                    handles.setdefault(short_label(m), h)
                if np.isfinite(md["halfspace"]):
                    ax.plot([c["radii"][-1], _INF_AT], [md["rms"][-1] if ok[-1] else md["halfspace"],
                                                        md["halfspace"]], color=st["color"], ls=":", lw=0.9)
                    ax.plot([_INF_AT], [md["halfspace"]], color=st["color"], marker=st["marker"], ms=6, mfc="white")
            ax.axhline(sa.TOLERANCE, color="0.3", lw=0.8, ls="--")
            ax.set_xscale("log")
            _log_y(ax)
            ticks = list(grid.radii) + [_INF_AT]
            ax.xaxis.set_major_locator(matplotlib.ticker.FixedLocator(ticks))
            ax.xaxis.set_major_formatter(matplotlib.ticker.FixedFormatter([f"{r:g}" for r in grid.radii] + ["∞"]))
            ax.xaxis.set_minor_locator(matplotlib.ticker.NullLocator())
            ax.set_xlim(0.8, 1.5 * _INF_AT)
            ax.set_title(f"θi = {t:g}°, α' = {a:g}", fontsize=9)
            ax.grid(True, which="major", alpha=0.25)
            ax.tick_params(labelsize=7)
            if ai == 0:
                ax.set_ylabel("RMS relative error", fontsize=8)
            if ti == nt - 1:
                ax.set_xlabel("R σt' (mean free paths); ∞: the half-space", fontsize=8)
            if not c["have"]:
                ax.text(0.5, 0.5, "no reference", transform=ax.transAxes, ha="center", va="center", color="0.5")
    fig.legend(list(handles.values()), list(handles), loc="center left", bbox_to_anchor=(0.81, 0.5), fontsize=8,
               frameon=False)
    fig.suptitle("Spheres: RMS relative error of the great-circle profile against the radius, |s| in [0.5, "
                 "min(8, πR)] mean free paths\n(hollow at ∞: the same metric on the half-space scene of the medium "
                 "and θi; dashed: 5%)", fontsize=10)
    name = "sphere-rms"
    files = save_figure(fig, out_dir, name)
    caption = ("Per θi (rows) and reduced albedo (columns), each model's RMS relative error of its bin averages on the "
               "sphere's great-circle strip bins (per unit area of the sphere) against the tracer's, over the bins "
               "with a relative standard error under 5%, not flagged heavy-tailed, with |s| in [0.5, min(8, πR)] mean "
               "free paths (profiles.compare), against R σt' on a log axis. Hollow markers at ∞: the same metric on "
               "the half-space catalogue scene of the same medium and θi (the stability map's scene, |x| in [0.5, "
               "8]), the limit R → ∞. Radial models are evaluated at the chord between the entry and exit points.")
    return Figure(name, "Spheres: RMS error against R σt'", files, caption, dict(data["cells"]), _notes(data))


# ---- profiles -----------------------------------------------------------------------------------------
def _profile_figure(ev, data: dict, theta_i: float, out_dir) -> Figure:
    grid = data["grid"]
    radii = [r for r in sa.PROFILE_RADII if r in grid.radii]
    na = len(grid.albedos)
    fig, axes = plt.subplots(na, len(radii), figsize=(4.3 * len(radii) + 2.4, 3.3 * na + 0.8), squeeze=False)
    fig.subplots_adjust(left=0.07, right=0.8, bottom=0.08, top=0.9, hspace=0.32, wspace=0.2)
    handles, shown = {}, {}
    for ai, a in enumerate(grid.albedos):
        for ri, r in enumerate(radii):
            ax = axes[ai, ri]
            n = grid.scene(theta_i, a, r)
            ref = ev.refs.get(n) if n else None
            shown[(a, r)] = n
            if ref is None:
                ax.text(0.5, 0.5, "no reference", transform=ax.transAxes, ha="center", va="center", color="0.5")
            else:
                _profile_panel(ax, ev, ref, data["models"], handles)
            ax.set_title(f"α' = {a:g}, R σt' = {r:g}", fontsize=9)
            _log_y(ax)
            ax.grid(True, which="major", alpha=0.25)
            ax.tick_params(labelsize=7)
            if ri == 0:
                ax.set_ylabel("exitance per unit area of the sphere", fontsize=8)
            if ai == na - 1:
                ax.set_xlabel("s = R γ, signed arc length (mean free paths)", fontsize=8)
    fig.legend(list(handles.values()), list(handles), loc="center left", bbox_to_anchor=(0.81, 0.5), fontsize=8,
               frameon=False)
    fig.suptitle(f"Great-circle profiles at θi = {theta_i:g}°: tracer (±1σ) and models, bin averages on the "
                 "sphere's strip bins\n(shaded: |s| < 0.5 and beyond the compared range; dotted: the antipode s = ±πR)",
                 fontsize=10)
    name = "sphere-profiles"
    files = save_figure(fig, out_dir, name)
    caption = (f"The great-circle profile at θi = {theta_i:g}° (the forward side s > 0) at R σt' = "
               f"{', '.join(f'{r:g}' for r in radii)}: the tracer's bin averages with ±1σ (black) and each model's bin "
               "averages on the same bins (lines through the bin centres). Bins outside the compared range (|s| < 0.5, "
               "|s| > min(8, πR)) are shaded; their model values are the cubature's first estimate, drawn only.")
    return Figure(name, f"Spheres: great-circle profiles, θi = {theta_i:g}°", files, caption, {"scenes": shown},
                  _notes(data))


def _profile_panel(ax, ev, ref, models, handles) -> None:
    sc = ref.scene
    x, v, e = ref.profile()
    lo, hi = sa.arc_range(sc)
    s = x / sc.medium.mean_free_path
    for m in models:
        ev_m = ev.evaluation(m, sc.name)
        if ev_m is None or ev_m.status != "ok":
            continue
        st = model_style(m, models)
        pos = ev_m.curve > 0
        h, = ax.plot(s[pos], ev_m.curve[pos], color=st["color"], ls=st["ls"], lw=1.3)
        handles.setdefault(short_label(m), h)
    ok = v > 0
    h = ax.errorbar(s[ok], v[ok], yerr=np.minimum(e[ok], 0.999 * v[ok]), fmt="o", color="black", ms=2.5, capsize=0,
                    zorder=5)
    handles.setdefault("tracer", h)
    ax.axvspan(-lo, lo, color="0.92", zorder=0)
    edge = s.max() + 0.5
    if hi < edge:
        ax.axvspan(hi, edge, color="0.92", zorder=0)
        ax.axvspan(-edge, -hi, color="0.92", zorder=0)
    arc = math.pi * sc.geometry.radius / sc.medium.mean_free_path
    if arc <= edge:
        for sgn in (-1, 1):
            ax.axvline(sgn * arc, color="0.4", ls=":", lw=0.8)
    ax.set_xlim(-edge, edge)
    if ok.any():
        ax.set_ylim(v[ok].min() / 5, v[ok].max() * 3)


# ---- tables -------------------------------------------------------------------------------------------
def threshold_table(data: dict) -> list[list[str]]:
    """Per model (rows) and (θi, α') (columns): the radius below which the RMS error passes 5%
    (:meth:`reports.sphere_atlas.RadiusThreshold.text`), and the half-space value beside it."""
    grid = data["grid"]
    cols = [(t, a) for t in grid.angles for a in grid.albedos]
    rows = [["RMS error over 5% below"] + [f"θi {t:g}°, α' {a:g}" for t, a in cols]]
    for m in data["models"]:
        row = [short_label(m)]
        for k in cols:
            md = data["cells"][k]["models"][m]
            hs = md["halfspace"]
            row.append(md["threshold"].text() + ("" if not np.isfinite(hs) else f" (∞: {100 * hs:.1f}%)"))
        rows.append(row)
    return rows


_TABLE_NOTE = ("A cell: the radius R σt' below which the model's RMS relative error of the great-circle profile is over "
               "5%, log-interpolated in R between the catalogue's radii (1, 2, 4, 8, 16, 64); 'never': within 5% at "
               "every radius; 'always': over 5% even at R σt' = 64; in brackets the half-space value (R → ∞). Single "
               "scattering is not in the table (its exitance is the single order only, and its sphere evaluation "
               "costs minutes a scene; see reports/sphere_atlas.py).")


def summary(data: dict) -> dict:
    """The atlas's findings as plain data: per (θi, α') each model's threshold, its RMS at the
    smallest and largest radius and at ∞, the best model at the smallest radius; the missing scenes."""
    grid = data["grid"]
    out = {"scenes": len(grid.all_names()), "missing": len(data["missing"]), "models": data["models"],
           "radii": list(grid.radii), "cells": []}
    for (t, a), c in data["cells"].items():
        rec = {"theta_i": t, "albedo": a, "have": c["have"], "models": {}}
        for m, md in c["models"].items():
            th = md["threshold"]
            rec["models"][m] = {"kind": th.kind, "radius": th.radius, "rms_small": _num(md["rms"][0]),
                                "rms_large": _num(md["rms"][-1]), "rms_halfspace": _num(md["halfspace"])}
        small = [(md["rms_small"], m) for m, md in rec["models"].items() if md["rms_small"] is not None]
        rec["best_small"] = min(small)[1] if small else None
        out["cells"].append(rec)
    return out


def _num(v):
    return None if v is None or not np.isfinite(v) else float(v)


def markdown(data: dict) -> str:
    from .facts import markdown_table, sphere_sentences

    return "\n".join(["# Sphere atlas", "", " ".join(sphere_sentences(summary(data))), "",
                      markdown_table(threshold_table(data)), "", _TABLE_NOTE, ""])


def _csv_rows(data: dict) -> list[dict]:
    rows = []
    for (t, a), c in data["cells"].items():
        for m, md in c["models"].items():
            for j, r in enumerate(c["radii"]):
                n = c["scenes"][j]
                if n is None:
                    continue
                rows.append({"model": m, "scene": n, "alpha_reduced": a, "theta_i": t, "radius_mfp": r,
                             "status": md["status"][j], "rms_rel_error": "" if _num(md["rms"][j]) is None
                             else repr(float(md["rms"][j])), "bins": int(md["bins"][j]),
                             "halfspace_scene": c["halfspace_scene"] or "",
                             "halfspace_rms_rel_error": "" if _num(md["halfspace"]) is None
                             else repr(float(md["halfspace"]))})
    return rows


def _write_tables(data: dict, out_dir) -> tuple[list[Path], str]:
    from .facts import html_table

    out_dir = Path(out_dir)
    md = out_dir / "sphere-atlas.md"
    md.write_text(markdown(data), encoding="utf-8")
    frag = ("<h3>Where each model's RMS error passes 5% as the sphere shrinks</h3>"
            f"<p class='files'>{html.escape(_TABLE_NOTE)}</p>"
            f"<div class='scroll'>{html_table(threshold_table(data))}</div>")
    page = out_dir / "sphere-atlas.html"
    page.write_text(f"<!doctype html><meta charset='utf-8'><title>Sphere atlas</title>{frag}", encoding="utf-8")
    path = out_dir / "sphere-atlas.csv"
    with open(path, "w", newline="", encoding="utf-8") as fh:
        w = csv.DictWriter(fh, fieldnames=CSV_COLUMNS)
        w.writeheader()
        w.writerows(_csv_rows(data))
    return [md, page, path], frag


def _notes(data: dict) -> list[str]:
    miss = data["missing"]
    if not miss:
        return []
    shown = ", ".join(miss[:8]) + (f" and {len(miss) - 8} more" if len(miss) > 8 else "")
    return [f"{len(miss)} of {len(data['grid'].all_names())} sphere scene(s) have no usable reference and are left "
            f"out: {shown} (run 'make references')"]


def build(ev, out_dir) -> list[Figure]:
    """The two figures; the last one's data carry the atlas (``atlas``), its :func:`summary`, the
    table's HTML (``html``), the files written beside the figures (``files``) and the lead."""
    from .facts import sphere_sentences

    data = collect(ev)
    figs = [_rms_figure(data, out_dir), _profile_figure(ev, data, sa.PROFILE_THETA, out_dir)]
    files, frag = _write_tables(data, out_dir)
    s = summary(data)
    figs[-1].data = dict(figs[-1].data, atlas=data, summary=s, html=frag, files=files,
                         lead=" ".join(sphere_sentences(s)))
    return figs

