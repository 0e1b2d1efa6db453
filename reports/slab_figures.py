"""The slab atlas's figures, tables and files (the data: :mod:`reports.slab_atlas`).

- ``slab-totals-reflect`` and ``slab-totals-transmit``: R and T totals against τ per case (rows)
  and albedo (columns), with each model's relative error against the tracer beneath;
- ``slab-rms-map``: RMS profile error, models × τ, per (case, face) and albedo;
- ``slab-deficit-laws``: R_halfspace - R_slab and T against τ_d with the fitted rates;
- ``slab-atlas.md`` / ``slab-atlas.html`` (the threshold and rate tables) and ``slab-atlas.csv``
  (one row per model, scene and face).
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
from matplotlib.colors import BoundaryNorm, ListedColormap  # noqa: E402
from matplotlib.patches import Rectangle  # noqa: E402

from bssrdf_ref.geometry import Slab  # noqa: E402
from bssrdf_ref.models import get_model  # noqa: E402

from . import slab_atlas as sa  # noqa: E402
from .common import Figure, model_style, save_figure, short_label  # noqa: E402

__all__ = ["collect", "build", "threshold_table", "rate_table", "markdown", "lead_text", "CSV_COLUMNS"]

CSV_COLUMNS = ["model", "scene", "side", "alpha_reduced", "theta_i", "eta", "tau", "status", "total", "tracer_total",
               "tracer_total_stderr", "total_rel_error", "rms_rel_error", "bins"]
_TAU_LIM = (0.18, 22.0)


def _label(m: str) -> str:
    lab = get_model(m).label
    return lab if len(lab) < 30 else short_label(m)


def collect(ev, cache_dir=None) -> dict:
    """Every number of the atlas: per (case, albedo) the totals, RMS, thresholds and deficit laws;
    adding-doubling's totals (or why not; cached in ``cache_dir``), the missing scenes, the models."""
    grid = sa.slab_grid()
    with_refs = {(c, a) for c in grid.cases for a in grid.albedos
                 if any(n and ev.refs.get(n) is not None for n in grid.column(c, a))}
    ad = sa.adding_doubling_totals(grid, None if cache_dir is None else Path(cache_dir) / "slab-adding-doubling.json",
                                   cells=with_refs)
    cells = {}
    for case in grid.cases:
        for a in grid.albedos:
            t = sa.totals_data(ev, grid, case, a, ad)
            r = sa.rms_data(ev, grid, case, a)
            have = any(ev.refs.get(n) is not None for n in t["scenes"] if n)
            cells[(case, a)] = {"totals": t, "rms": r, "thresholds": sa.threshold_rows(t, r),
                                "deficit": sa.deficit_data(t) if have else None, "have": have}
    return {"grid": grid, "ad_error": ad.get("error"), "cells": cells, "missing": sa.missing_scenes(ev, grid),
            "models": sa.atlas_models(ev), "profile_models": sa.profile_models(ev)}


# ---- totals ----------------------------------------------------------------------------------------
def _tau_axis(ax, taus) -> None:
    """Log τ axis with the catalogue's thicknesses as its ticks (fixed ticks: cheap to draw)."""
    ax.set_xscale("log")
    ax.set_xlim(*_TAU_LIM)
    ax.xaxis.set_major_locator(matplotlib.ticker.FixedLocator(list(taus)))
    ax.xaxis.set_major_formatter(matplotlib.ticker.FixedFormatter([f"{t:g}" for t in taus]))
    ax.xaxis.set_minor_locator(matplotlib.ticker.NullLocator())


def _totals_figure(data: dict, side: str, out_dir) -> Figure:
    grid = data["grid"]
    nc, na = len(grid.cases), len(grid.albedos)
    fig = plt.figure(figsize=(4.2 * na + 3.4, 5.0 * nc + 0.6))
    gs = fig.add_gridspec(3 * nc - 1, na, height_ratios=([2.6, 1.15, 0.55] * nc)[:-1], left=0.06, right=0.76,
                          bottom=0.05, top=0.92, hspace=0.12, wspace=0.2)
    letter = sa.SIDE_LETTER[side]
    handles = {}
    for ci, case in enumerate(grid.cases):
        for ai, a in enumerate(grid.albedos):
            ax = fig.add_subplot(gs[3 * ci, ai])
            ex = fig.add_subplot(gs[3 * ci + 1, ai], sharex=ax)
            _totals_panel(ax, ex, data["cells"][(case, a)]["totals"], side, data["models"])
            for h, lab in zip(*ax.get_legend_handles_labels()):
                handles.setdefault(lab, h)
            ax.set_title(f"{sa.case_label(case)}, α' = {a:g}", fontsize=9)
            ax.tick_params(labelbottom=False)
            if ai == 0:
                ax.set_ylabel(f"{letter} total (per unit incident power)", fontsize=8)
                ex.set_ylabel("model / tracer - 1", fontsize=8)
            ex.set_xlabel("τ = T σt' (mean free paths)", fontsize=8)
    fig.legend(list(handles.values()), list(handles), loc="center left", bbox_to_anchor=(0.77, 0.5), fontsize=7.5,
               frameon=False)
    what = "reflectance R (top face)" if side == "reflect" else "diffuse transmittance T (bottom face)"
    fig.suptitle(f"Slab {what} against thickness: tracer (±1σ), adding-doubling, models", fontsize=11)
    name = f"slab-totals-{side}"
    files = save_figure(fig, out_dir, name)
    if side == "reflect":
        caption = ("Reflectance of the slab against τ = T σt' (σt' = 1, g = 0), per case and reduced albedo: the "
                   "tracer's totals with their standard errors (black points), adding-doubling's exact totals (grey "
                   "line) and its half-space limit (dotted), each model's total; a half-space model gives its "
                   "half-space reflectance whatever the thickness, a flat line ('ignores τ'). Beneath: each model's "
                   "relative error against the tracer, clipped to ±60%, the band ±5%. Values below the axes (the "
                   "multipole turns negative on the thinnest slabs) are clipped.")
    else:
        caption = ("Diffuse transmittance (the unscattered beam excluded) against τ, as the reflectance figure; only "
                   "the models derived for slabs have a transmittance (the half-space models have none and are not "
                   "drawn). Beneath: relative error against the tracer, clipped to ±60%, the band ±5%.")
    return Figure(name, f"Slab totals: {letter} against τ", files, caption,
                  {k: v["totals"] for k, v in data["cells"].items()}, _common_notes(data))


def _totals_panel(ax, ex, t: dict, side: str, models) -> None:
    taus = t["taus"]
    v, e = t["tracer"][side]
    adv, _ = t["ad"][side]
    log = side == "transmit"
    fin = np.isfinite(adv)
    if fin.any():
        ax.plot(taus[fin], adv[fin], color="0.55", lw=2.2, alpha=0.7, label="adding-doubling (exact)", zorder=1)
    if side == "reflect" and np.isfinite(t["halfspace"]):
        ax.axhline(t["halfspace"], color="0.35", lw=1.0, ls=":", label="half-space limit (adding-doubling)")
    for m in models:
        md = t["models"][m][side]
        st = model_style(m, models)
        tot = md["total"]
        if not np.isfinite(tot).any():
            continue
        flat = not t["models"][m]["derived_for_slab"]
        if flat:
            val = float(np.nanmedian(tot))
            ax.axhline(val, color=st["color"], ls=st["ls"], lw=0.9, alpha=0.8, label=f"{_label(m)} (ignores τ)")
        else:
            lab = _label(m) + (" (order 1)" if m == "single-scattering" else "")
            ax.plot(taus, tot, color=st["color"], ls=st["ls"], marker=st["marker"], ms=4, lw=1.4, label=lab)
        err = md["rel_error"]
        ex.plot(taus, np.clip(err, -0.6, 0.6), color=st["color"], ls=st["ls"], marker=st["marker"], ms=3,
                lw=0.9 if flat else 1.3)
    ok = np.isfinite(v)
    if ok.any():
        ax.errorbar(taus[ok], v[ok], yerr=e[ok], fmt="o", color="black", ms=3.5, capsize=2, label="tracer", zorder=5)
    _tau_axis(ax, taus)
    if log:
        pos = np.concatenate([v[ok & (v > 0)], adv[fin & (adv > 0)]])
        ax.set_yscale("log")
        if pos.size:
            ax.set_ylim(pos.min() / 3, pos.max() * 3)
    else:
        ax.set_ylim(bottom=0)
    if not ok.any():
        ax.text(0.5, 0.5, "no reference", transform=ax.transAxes, ha="center", va="center", color="0.5")
    ex.axhspan(-sa.TOLERANCE, sa.TOLERANCE, color="0.85", zorder=0)
    ex.axhline(0, color="0.4", lw=0.6)
    ex.set_ylim(-0.6, 0.6)
    ex.yaxis.set_major_formatter(matplotlib.ticker.PercentFormatter(1.0, decimals=0))
    for a in (ax, ex):
        a.grid(True, which="major", alpha=0.25)
        a.tick_params(labelsize=7)


# ---- RMS map -----------------------------------------------------------------------------------------
_BOUNDS = [0.0, 0.02, 0.05, 0.10, 0.30, 1.0, 3.0, 1e9]
_CMAP = ListedColormap(["#2166ac", "#67a9cf", "#a6dba0", "#fee08b", "#fc8d59", "#d73027", "#7f0000"])


def _rms_rows(data: dict) -> list[tuple]:
    """The map's rows of panels: (case, side, the models with that side on some scene)."""
    grid = data["grid"]
    out = []
    for c in grid.cases:
        for side in sa.SIDES:
            ms = [m for m in data["profile_models"]
                  if any(st != "unsupported" for a in grid.albedos
                         for st in data["cells"][(c, a)]["rms"]["models"][m][side]["status"])]
            if ms:
                out.append((c, side, ms))
    return out


def _rms_figure(data: dict, out_dir) -> Figure:
    grid = data["grid"]
    rows = _rms_rows(data)
    na = len(grid.albedos)
    norm = BoundaryNorm(_BOUNDS, _CMAP.N)
    heights = [len(ms) + 0.8 for _, _, ms in rows]
    fig = plt.figure(figsize=(4.2 * na + 2.4, 0.3 * sum(heights) + 1.6))
    gs = fig.add_gridspec(len(rows), na, height_ratios=heights, left=0.13, right=0.9, bottom=0.06, top=0.9,
                          hspace=0.35, wspace=0.06)
    im = None
    for r, (case, side, models) in enumerate(rows):
        for ai, a in enumerate(grid.albedos):
            ax = fig.add_subplot(gs[r, ai])
            rd = data["cells"][(case, a)]["rms"]
            arr = np.array([rd["models"][m][side]["rms"] for m in models])
            im = ax.imshow(np.ma.masked_invalid(arr), cmap=_CMAP, norm=norm, aspect="auto", origin="upper")
            for i, m in enumerate(models):
                for j in range(len(grid.taus)):
                    _rms_cell(ax, i, j, rd["models"][m][side]["status"][j], arr[i, j])
            ax.set_title(f"{sa.case_label(case)}, {sa.SIDE_LETTER[side]}(x), α' = {a:g}", fontsize=8)
            ax.set_yticks(range(len(models)), [_label(m) for m in models] if ai == 0 else [], fontsize=6.5)
            ax.set_xticks(range(len(grid.taus)), [f"{t:g}" for t in grid.taus] if r == len(rows) - 1 else [],
                          fontsize=7)
            if r == len(rows) - 1:
                ax.set_xlabel("τ (mean free paths)", fontsize=8)
    cax = fig.add_axes([0.92, 0.25, 0.015, 0.5])
    cb = fig.colorbar(im, cax=cax, ticks=_BOUNDS[:-1])
    cb.ax.set_yticklabels(["0", "2%", "5%", "10%", "30%", "100%", "300%"], fontsize=7)
    cb.set_label("RMS relative error (cell text in %); framed: within 5%", fontsize=8)
    fig.suptitle("Slab profiles: RMS relative error of R(x) and T(x) against the tracer, |x| in [0.5, 8] mean free "
                 "paths\ngrey: no reference;  blank: no bin precise enough to compare;  the half-space models have "
                 "no T", fontsize=10)
    name = "slab-rms-map"
    files = save_figure(fig, out_dir, name)
    caption = ("Per case and face (rows) and reduced albedo (columns), each model's RMS relative error of its "
               "bin-averaged profile against the tracer's on the slab's plane bins (profiles.compare, bins with a "
               "relative standard error under 5%, |x| in [0.5, 8] mean free paths), against τ. Framed cells are "
               "within 5%. Single scattering is not in the map (its totals only: the module's docstring says why).")
    return Figure(name, "Slab profiles: RMS error, models × τ", files, caption,
                  {k: v["rms"] for k, v in data["cells"].items()}, _common_notes(data))


def _rms_cell(ax, i, j, status, v):
    if status == "missing":
        ax.add_patch(Rectangle((j - 0.5, i - 0.5), 1, 1, color="0.9"))
        return
    if status == "unsupported":
        ax.add_patch(Rectangle((j - 0.5, i - 0.5), 1, 1, color="0.97"))
        ax.text(j, i, "no T", ha="center", va="center", fontsize=5, color="0.55")
        return
    if status != "ok":
        ax.add_patch(Rectangle((j - 0.5, i - 0.5), 1, 1, color="black"))
        ax.text(j, i, "hang" if status == "timeout" else "error", ha="center", va="center", fontsize=5.5,
                color="white")
        return
    if not np.isfinite(v):
        return
    if v <= sa.TOLERANCE:
        ax.add_patch(Rectangle((j - 0.46, i - 0.42), 0.92, 0.84, fill=False, ec="black", lw=1.0))
    txt = f"{100 * v:.0f}" if v >= 0.095 else f"{100 * v:.1f}"
    ax.text(j, i, txt, ha="center", va="center", fontsize=5.5, color="white" if v > 1.0 else "black")


# ---- deficit laws ----------------------------------------------------------------------------------
_CASE_STYLE = (dict(color="#1b7837", marker="o"), dict(color="#762a83", marker="s"), dict(color="#b35806", marker="^"))


def _deficit_figure(data: dict, out_dir) -> Figure:
    grid = data["grid"]
    na = len(grid.albedos)
    fig, axes = plt.subplots(2, na, figsize=(4.6 * na, 8.2), squeeze=False)
    fig.subplots_adjust(left=0.06, right=0.98, bottom=0.07, top=0.89, hspace=0.28, wspace=0.2)
    for si, side in enumerate(sa.SIDES):
        for ai, a in enumerate(grid.albedos):
            ax = axes[si, ai]
            guides = False
            for ci, case in enumerate(grid.cases):
                d = data["cells"][(case, a)]["deficit"]
                if d is None:
                    continue
                guides |= _deficit_panel(ax, d, side, _CASE_STYLE[ci % len(_CASE_STYLE)], case, not guides)
            ax.set_yscale("log")
            ax.set_title(f"α' = {a:g}", fontsize=9)
            ax.set_xlabel("τ_d = T σtr (diffusion lengths)", fontsize=8)
            if ai == 0:
                ax.set_ylabel("R_halfspace - R_slab" if side == "reflect" else "T (diffuse)", fontsize=8)
            ax.grid(True, which="major", alpha=0.25)
            ax.tick_params(labelsize=7)
            if ax.get_legend_handles_labels()[0]:
                ax.legend(fontsize=6, loc="lower left", framealpha=0.9)
            else:
                ax.text(0.5, 0.5, "no reference", transform=ax.transAxes, ha="center", va="center", color="0.5")
    fig.suptitle("Deficit laws on transport: R_halfspace - R_slab ∝ e^(-k τ_d) and T ∝ e^(-k τ_d), fitted to the "
                 "tracer\n(filled: the points of the fit; hollow: left out; diffusion: k = 2 and 1; transport's "
                 "asymptote: 2/(ν0 σtr) and 1/(ν0 σtr))", fontsize=10)
    name = "slab-deficit-laws"
    files = save_figure(fig, out_dir, name)
    caption = ("The reflectance deficit R_halfspace - R_slab (the half-space's R from adding-doubling, the slab's from "
               "the tracer) and the diffuse transmittance against τ_d = T/ℓ_d, ℓ_d = 1/σtr the diffusion length "
               "(σtr = sqrt(3 σa σt'); τ_d = τ sqrt(3 (1 - α')) here), with ±1σ from the tracer's standard errors. "
               f"Lines: weighted least-squares fits of C e^(-k τ_d) (filled points: {_WINDOW}); the rate's error from "
               "the propagated standard errors. Grey: adding-doubling's exact deficit and T; dashed: diffusion's "
               "slope, dotted: transport's asymptotic slope, both through the first case's fit.")
    return Figure(name, "Deficit laws: the rates k on transport", files, caption,
                  {k: v["deficit"] for k, v in data["cells"].items()}, _common_notes(data))


def _deficit_panel(ax, d, side, style, case, draw_guides) -> bool:
    s = d["sides"][side]
    x, y, e = d["tau_d"], s["signal"], s["sigma"]
    fit = s["fit"]
    used = np.array(fit.used) if fit else np.zeros(x.shape, bool)
    pos = np.isfinite(y) & (y > 0)
    lab = sa.case_label(case)
    if fit:
        lab += f": k = {fit.k:.3g} ± {fit.k_err:.2g}" + (f" (χ²/dof {fit.chi2:.3g}/{fit.dof})" if fit.dof > 0 else "")
    else:
        lab += ": too few resolved points"
    ax.errorbar(x[pos & used], y[pos & used], yerr=e[pos & used], fmt=style["marker"], color=style["color"], ms=4,
                capsize=2, label=lab)
    ax.errorbar(x[pos & ~used], y[pos & ~used], yerr=np.minimum(e[pos & ~used], 0.999 * y[pos & ~used]),
                fmt=style["marker"], mfc="white", color=style["color"], ms=4, capsize=2, alpha=0.7)
    ex = s["exact"]
    good = np.isfinite(x) & np.isfinite(ex) & (ex > 0)
    if good.any():
        ax.plot(x[good], ex[good], color=style["color"], lw=2.4, alpha=0.25)
    if not fit:
        return False
    xs = x[used]
    xx = np.linspace(xs.min(), xs.max(), 50)
    ax.plot(xx, fit.c * np.exp(-fit.k * xx), color=style["color"], lw=1.2)
    if not draw_guides:
        return True
    xm = 0.5 * (xs.min() + xs.max())
    ym = fit.c * math.exp(-fit.k * xm)
    span = np.linspace(xs.min() - 0.3, xs.max() + 0.3, 20)
    ax.plot(span, ym * np.exp(-s["diffusion"] * (span - xm)), color="0.3", ls="--", lw=0.8,
            label=f"diffusion, k = {s['diffusion']:g}")
    ax.plot(span, ym * np.exp(-s["transport"] * (span - xm)), color="0.3", ls=":", lw=1.0,
            label=f"transport asymptote, k = {s['transport']:.3g}")
    return True


# ---- tables ------------------------------------------------------------------------------------------
def threshold_table(data: dict) -> list[list[str]]:
    """The thresholds as rows of strings: a header (case and α' of each column), the exact bounds,
    then one row per model and face (:meth:`reports.slab_atlas.Threshold.text`)."""
    grid = data["grid"]
    cols = [(c, a) for c in grid.cases for a in grid.albedos]
    head = ["holds (total and RMS within 5%) from"] + [f"{c[0]:g}°, η {c[1]:g}, α' {a:g}" for c, a in cols]
    rows = [head]

    def cell_rows(c, a):
        return {(r["model"], r["side"]): r for r in data["cells"][(c, a)]["thresholds"]}

    per = {k: cell_rows(*k) for k in cols}
    exact = [per[k].get((None, "reflect")) for k in cols]

    def tau_text(v, known):
        if not known:
            return "no data"
        return "every τ" if v is None else f"τ ≥ {v:.2g}"

    def share_text(v, known):
        if not known:
            return "no data"
        return "never" if v is None else f"τ < {v:.2g}"

    ad_known = [np.isfinite(data["cells"][k]["totals"]["ad"]["reflect"][0]).any() for k in cols]
    rows.append(["exact half-space total, R (adding-doubling)"]
                + [tau_text(r["halfspace_below"], kn) for r, kn in zip(exact, ad_known)])
    rows.append(["T is over 5% of R + T (adding-doubling)"]
                + [share_text(r["transmitted_below"], kn) for r, kn in zip(exact, ad_known)])
    keys = [(m, s) for m in data["models"] for s in sa.SIDES]
    for m, s in keys:
        found = [per[k].get((m, s)) for k in cols]
        if all(f is None for f in found):
            continue
        slab = next(f for f in found if f is not None)["derived_for_slab"]
        label = f"{_label(m)}, {sa.SIDE_LETTER[s]}" + ("" if slab else " (half-space model)")
        if m in sa.TOTALS_ONLY:
            label += " (total only)"
        rows.append([label] + ["n/a" if f is None else f["threshold"].text(grid.taus) for f in found])
    return rows


def rate_table(data: dict) -> list[list[str]]:
    """The fitted rates: per case and albedo, for R's deficit and for T, the tracer's k ± σ (χ²/dof),
    the τ of its points, adding-doubling's k over the same τ, diffusion's and transport's."""
    grid = data["grid"]
    head = ["case", "α'", "σtr"]
    for side in sa.SIDES:
        w = "R deficit" if side == "reflect" else "T"
        head += [f"{w}: k, tracer", "its τ", "k, adding-doubling", "diffusion", "transport asymptote"]
    rows = [head]
    for c in grid.cases:
        for a in grid.albedos:
            d = data["cells"][(c, a)]["deficit"]
            if d is None:
                rows.append([sa.case_label(c), f"{a:g}", ""] + ["no data", "", "", "", ""] * len(sa.SIDES))
                continue
            row = [sa.case_label(c), f"{a:g}", f"{d['sigma_tr']:.4g}"]
            for side in sa.SIDES:
                s = d["sides"][side]
                f, x = s["fit"], s["exact_fit"]
                if f is None:
                    row += ["too few resolved points", "", ""]
                else:
                    chi = f" (χ²/dof {f.chi2:.2g}/{f.dof})" if f.dof > 0 else ""
                    pts = ", ".join(f"{t:g}" for t, u in zip(grid.taus, f.used) if u)
                    row += [f"{f.k:.3f} ± {f.k_err:.3f}{chi}", pts, "n/a" if x is None else f"{x.k:.3f}"]
                row += [f"{s['diffusion']:g}", f"{s['transport']:.3f}"]
            rows.append(row)
    return rows


def _html_table(rows, cls="facts") -> str:
    from .facts import html_table

    return html_table(rows, cls=cls)


def _md_table(rows) -> str:
    from .facts import markdown_table

    return markdown_table(rows)


def lead_text(data: dict) -> str:
    """The section's opening: what the atlas measured, with the numbers from the data."""
    from .facts import slab_sentences

    return " ".join(slab_sentences(summary(data)))


def summary(data: dict) -> dict:
    """The atlas's findings as plain data (JSON-able): per (case, albedo) the exact half-space bound,
    the multipole's R and T thresholds, the rates; the missing scenes (:func:`reports.facts.slab_sentences`)."""
    grid = data["grid"]
    derived = {m: get_model(m).derived_for(Slab(1.0)) for m in data["models"]}
    out = {"scenes": len(grid.all_names()), "missing": len(data["missing"]), "cells": [],
           "slab_models": [m for m in data["profile_models"] if derived[m]],
           "halfspace_models": [m for m in data["models"] if not derived[m]]}
    for c in grid.cases:
        for a in grid.albedos:
            cell = data["cells"][(c, a)]
            rec = {"theta_i": c[0], "eta": c[1], "albedo": a, "have": cell["have"]}
            exact = next(r for r in cell["thresholds"] if r["model"] is None)
            rec["halfspace_below"] = exact["halfspace_below"]
            rec["transmitted_below"] = exact["transmitted_below"]
            rec["models"] = {}
            for r in cell["thresholds"]:
                if r["model"] is not None and r["threshold"].known:
                    rec["models"].setdefault(r["model"], {})[r["side"]] = r["threshold"].holds_from
            rec["rates"] = {}
            if cell["deficit"] is not None:
                for side, s in cell["deficit"]["sides"].items():
                    f = s["fit"]
                    rec["rates"][side] = None if f is None else {"k": f.k, "k_err": f.k_err, "points": f.points,
                                                                 "transport": s["transport"]}
            out["cells"].append(rec)
    return out


def markdown(data: dict) -> str:
    return "\n".join(["# Slab atlas", "", lead_text(data), "", "## Thresholds", "", _md_table(threshold_table(data)),
                      "", "## Deficit laws", "", _md_table(rate_table(data)), ""])


def _csv_rows(ev, data: dict) -> list[dict]:
    rows = []
    grid = data["grid"]
    for (c, a), cell in data["cells"].items():
        t, r = cell["totals"], cell["rms"]
        for m in data["models"]:
            for side in sa.SIDES:
                md = t["models"][m][side]
                rm = r["models"].get(m, {}).get(side)
                for j, tau in enumerate(grid.taus):
                    n = t["scenes"][j]
                    if n is None:
                        continue
                    v, e = t["tracer"][side][0][j], t["tracer"][side][1][j]
                    rows.append({"model": m, "scene": n, "side": side, "alpha_reduced": a, "theta_i": c[0], "eta": c[1],
                                 "tau": tau, "status": md["status"][j], "total": _num(md["total"][j]),
                                 "tracer_total": _num(v), "tracer_total_stderr": _num(e),
                                 "total_rel_error": _num(md["rel_error"][j]),
                                 "rms_rel_error": "" if rm is None else _num(rm["rms"][j]),
                                 "bins": "" if rm is None else int(rm["bins"][j])})
    return rows


def _num(v) -> str:
    return "" if v is None or not np.isfinite(v) else repr(float(v))


def _write_tables(ev, data: dict, out_dir) -> tuple[list[Path], str]:
    out_dir = Path(out_dir)
    md = out_dir / "slab-atlas.md"
    md.write_text(markdown(data), encoding="utf-8")
    frag = ("<h3>Thresholds: the thinnest slab each model holds on</h3>"
            f"<p class='files'>{html.escape(_THRESHOLD_NOTE)}</p>"
            f"<div class='scroll'>{_html_table(threshold_table(data))}</div>"
            "<h3>Deficit laws: the rates k</h3>"
            f"<p class='files'>{html.escape(_RATE_NOTE)}</p>"
            f"<div class='scroll'>{_html_table(rate_table(data))}</div>")
    page = out_dir / "slab-atlas.html"
    page.write_text(f"<!doctype html><meta charset='utf-8'><title>Slab atlas</title>{frag}", encoding="utf-8")
    path = out_dir / "slab-atlas.csv"
    with open(path, "w", newline="", encoding="utf-8") as fh:
        w = csv.DictWriter(fh, fieldnames=CSV_COLUMNS)
        w.writeheader()
        w.writerows(_csv_rows(ev, data))
    return [md, page, path], frag


_THRESHOLD_NOTE = ("A cell: the thinnest τ of the catalogue from which the model's total and its RMS profile error are "
                   "both within 5% of the tracer's at that τ and every thicker one; below it they pass 5% (≈: the "
                   "crossing, log-interpolated between the grid's thicknesses). 'every τ': it holds at all; 'none': "
                   "it fails at the thickest. The exact half-space row: where R_halfspace/R_slab - 1 from "
                   "adding-doubling reaches 5% (log-interpolated in τ), a bound no half-space model's total can "
                   "beat; the next row: below which thickness the diffuse transmittance, which a half-space model "
                   "lacks, is more than 5% of the light that leaves.")
_WINDOW = (f"of the thicknesses where the signal is at least {sa.RESOLVED:g} standard errors, the thickest run "
           f"that one exponential describes, χ² p-value ≥ {sa.P_MIN:g}, taken from the two thickest down while the "
           "fit passes")
_RATE_NOTE = (f"Weighted least squares of C e^(-k τ_d), τ_d = T σtr = τ sqrt(3 (1 - α')), over the points {_WINDOW}; "
              "k's error from the tracer's propagated standard errors. Adding-doubling: the exact rate over the same "
              "thicknesses. Transport's asymptote: the deepest mode's e^(-σt' z/ν0), ν0 the discrete eigenvalue of "
              "isotropic scattering at α'; diffusion's: k = 2 and 1.")


def _common_notes(data: dict) -> list[str]:
    notes = []
    if data["missing"]:
        shown = ", ".join(data["missing"][:8]) + (f" and {len(data['missing']) - 8} more"
                                                  if len(data["missing"]) > 8 else "")
        notes.append(f"{len(data['missing'])} of {len(data['grid'].all_names())} slab scene(s) have no usable "
                     f"reference and are left out: {shown} (run 'make references')")
    if data["ad_error"]:
        notes.append(f"adding-doubling could not run ({data['ad_error']}): no exact totals")
    return notes


def build(ev, out_dir) -> list[Figure]:
    """The four figures; the last one's data carry the atlas (``atlas``), its :func:`summary`, the
    tables' HTML (``html``) and the files written beside the figures (``files``)."""
    data = collect(ev, Path(out_dir) / ".cache")
    figs = [_totals_figure(data, "reflect", out_dir), _totals_figure(data, "transmit", out_dir),
            _rms_figure(data, out_dir), _deficit_figure(data, out_dir)]
    files, frag = _write_tables(ev, data, out_dir)
    figs[-1].data = dict(figs[-1].data, atlas=data, summary=summary(data), html=frag, files=files,
                         lead=lead_text(data))
    return figs
