"""Where emerging light is diffuse: the figures and the summary page (the numbers:
:mod:`reports.emergence`; the stored runs: :mod:`profiles.emergence_runs`).

- ``emergence-map``: the diffuse-beyond distance over (α', θi) per η, with its error bar, in the two
  forms (over θo and φo; over θo with φo averaged), styled like the stability maps;
- ``emergence-distance``: the L1 distance D to S_w against x in every cell, with its ±1σ band;
- ``emergence-angles-<cell>``: for a few telling cells, the traced angular distribution per μo and
  per φo at a few distances from the entry point, with error bars, against pbrt's S_w;
- ``emergence-radiance``: per model of the stability maps, the RMS relative error of the separable
  radiance S_w(ωo) Rd_model(x) against the traced radiance, with the exitance-only RMS of the
  stability map beneath it, and the traced exitance times S_w (the angular assumption alone);
- ``emergence.md``: what the family finds, with the numbers from the stored data, and the cells' table.
"""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.colors import BoundaryNorm, ListedColormap  # noqa: E402
from matplotlib.patches import Rectangle  # noqa: E402

from bssrdf_ref.emergence import diffuse_shape  # noqa: E402
from bssrdf_ref.models import get_model  # noqa: E402

from . import emergence as em  # noqa: E402
from .common import Figure, save_figure, short_label  # noqa: E402
from .stability_maps import ALBEDOS, ETAS, FAIL_RMS, THETAS, map_scene  # noqa: E402

__all__ = ["TELLING", "DISTANCES", "FIGURES", "FORM_TITLES", "build", "summary", "sentences", "companion_rows",
           "cell_text", "markdown", "angles_data"]

#: the cells whose angular distributions are drawn: low albedo, grazing light, η = 1.3 at high albedo,
#: and η = 1 at high albedo (where the far field is Chandrasekhar's μ H(μ), not S_w)
TELLING = ("map-ap0p3-t0-eta1p3", "map-ap0p9-t85-eta1p3", "map-ap0p99-t45-eta1p3", "map-ap0p99-t0-eta1")
#: the distances |x| (mean free paths) of the angular figures
DISTANCES = (0.0, 1.0, 3.0, 6.0)
FIGURES = ("emergence-map", "emergence-distance", *(f"emergence-angles-{c}" for c in TELLING), "emergence-radiance")
FORM_TITLES = {"resolved": "over θo and φo (the issue's measure)", "averaged": "over θo, φo averaged (S_w's variable)"}

_BOUNDS = [0.0, 0.5, 1.0, 2.0, 3.0, 4.0, 6.0, 8.5]
_CMAP = ListedColormap(["#f7fcf5", "#c7e9c0", "#a1d99b", "#74c476", "#41ab5d", "#238b45", "#005a32"])


def _grid_cells(cells: dict, eta_tag: str):
    """(i, j, name, record) over the map grid of one η."""
    for i, (a_tag, _) in enumerate(ALBEDOS):
        for j, t in enumerate(THETAS):
            n = map_scene(a_tag, t, eta_tag)
            yield i, j, n, cells.get(n)


def cell_text(d) -> str:
    """The short text of a cell's diffuse-beyond answer (a :class:`reports.emergence.CellDistance`)."""
    b = d.beyond
    if d.verdict == "no light":
        return "no light"
    if b.status == "crossing":
        return f"{b.distance:.2f} ± {b.stderr:.2f}" + ("" if d.verdict == "diffuse beyond" else " ?")
    if b.status == "everywhere":
        return "everywhere" + ("" if d.reach >= 8.0 else f" (≤ {d.reach:g})")
    reach = "" if d.reach >= 8.0 else f" (≤ {d.reach:g})"
    return ("never" if d.verdict == "never" else "never ?") + reach


# ---- the map --------------------------------------------------------------------------------------
def _draw_map(ax, cells, form, eta_tag):
    na, nt = len(ALBEDOS), len(THETAS)
    val = np.full((na, nt), np.nan)
    for i, j, _, rec in _grid_cells(cells, eta_tag):
        if rec is not None and rec["run"] is not None and rec[form].beyond.status == "crossing":
            val[i, j] = rec[form].beyond.distance
        elif rec is not None and rec["run"] is not None and rec[form].beyond.status == "everywhere":
            val[i, j] = 0.0
    im = ax.imshow(np.ma.masked_invalid(val), origin="lower", cmap=_CMAP, norm=BoundaryNorm(_BOUNDS, _CMAP.N),
                   aspect="auto")
    for i, j, _, rec in _grid_cells(cells, eta_tag):
        if rec is None or rec["run"] is None:
            ax.add_patch(Rectangle((j - 0.5, i - 0.5), 1, 1, color="0.9"))
            ax.text(j, i, "no run", ha="center", va="center", fontsize=6, color="0.45")
            continue
        d = rec[form]
        b = d.beyond
        if b.status == "never" or d.verdict == "no light":
            ax.add_patch(Rectangle((j - 0.5, i - 0.5), 1, 1, color="#3a3a3a" if d.verdict == "never" else "#8c8c8c"))
            ax.text(j, i + 0.17, cell_text(d), ha="center", va="center", fontsize=6.3, color="white", weight="bold")
            if math.isfinite(d.outer[0]):
                ax.text(j, i - 0.2, f"D = {100 * d.outer[0]:.0f}±{100 * d.outer[1]:.0f}%", ha="center", va="center",
                        fontsize=5.5, color="white")
            continue
        if d.verdict in ("diffuse beyond", "everywhere"):
            ax.add_patch(Rectangle((j - 0.46, i - 0.46), 0.92, 0.92, fill=False, ec="black", lw=1.2))
        else:
            ax.add_patch(Rectangle((j - 0.5, i - 0.5), 1, 1, fill=False, hatch="///", ec="0.5", lw=0))
        dark = b.status == "crossing" and b.distance >= 4.0
        ax.text(j, i + 0.12, f"{b.distance:.2f}" if b.status == "crossing" else cell_text(d), ha="center", va="center",
                fontsize=6.8, color="white" if dark else "black", weight="bold")
        if b.status == "crossing":
            ax.text(j, i - 0.22, f"± {b.stderr:.2f}", ha="center", va="center", fontsize=5.5,
                    color="white" if dark else "black")
    ax.set_xticks(range(nt), [f"{t}" for t in THETAS], fontsize=7)
    ax.set_yticks(range(na), [f"{a:g}" for _, a in ALBEDOS], fontsize=7)
    return im


def _map_figure(cells, out_dir) -> Figure:
    fig, axes = plt.subplots(len(em.FORMS), len(ETAS), figsize=(10.5, 8.6), layout="constrained", sharex=True,
                             sharey=True, squeeze=False)
    im = None
    for r, form in enumerate(em.FORMS):
        for c, (eta_tag, eta) in enumerate(ETAS):
            ax = axes[r, c]
            im = _draw_map(ax, cells, form, eta_tag)
            ax.set_title(f"η = {eta:g}: D {FORM_TITLES[form]}", fontsize=8.5)
            if c == 0:
                ax.set_ylabel("α' (reduced albedo)", fontsize=8)
            if r == len(em.FORMS) - 1:
                ax.set_xlabel("θi (degrees)", fontsize=8)
    cb = fig.colorbar(im, ax=axes, shrink=0.8, pad=0.01, ticks=_BOUNDS[:-1])
    cb.set_label("diffuse beyond (mean free paths from the entry point)")
    fig.suptitle("Where emerging light is diffuse: the distance beyond which every bin's L1 distance D to pbrt's S_w is "
                 f"≤ {em.TOLERANCE:.0%}\nframed: precise to {em.PRECISION:.0%};  dark: never within the measured reach "
                 "(D there, ±1σ);  hatched / '?': not decided;  (≤ R): measured out to R mfp", fontsize=9.5)
    name = "emergence-map"
    files = save_figure(fig, out_dir, name)
    caption = ("Per η (columns) and form of the distance (rows), the diffuse-beyond distance of every stability-map "
               "cell (g = 0, σt' = 1, plane-of-incidence bins 0.5 × 0.5 mfp out to |x| = 8) from its stored "
               "angular run, with its bootstrap error bar; 'never': the bins at the farthest measured |x| are still "
               f"more than {em.TOLERANCE:.0%} from S_w, by at least {em.DECISIVE:g} standard errors where not marked '?'.")
    return Figure(name, "Where emerging light is diffuse", files, caption)


# ---- D against x -------------------------------------------------------------------------------------
def _distance_figure(cells, out_dir) -> Figure:
    rows = [(form, eta_tag, eta) for form in em.FORMS for eta_tag, eta in ETAS]
    fig, axes = plt.subplots(len(rows), len(THETAS), figsize=(15, 11), layout="constrained", sharex=True,
                             sharey=True, squeeze=False)
    colours = plt.cm.viridis(np.linspace(0.0, 0.92, len(ALBEDOS)))
    for r, (form, eta_tag, eta) in enumerate(rows):
        for c, t in enumerate(THETAS):
            ax = axes[r, c]
            for k, (a_tag, a) in enumerate(ALBEDOS):
                rec = cells.get(map_scene(a_tag, t, eta_tag))
                if rec is None or rec["run"] is None:
                    continue
                d = rec[form]
                y = np.where(d.used, d.l1.distance, np.nan)
                se = np.where(d.used, d.l1.stderr, np.nan)
                ax.fill_between(d.x, np.clip(y - se, 1e-4, None), y + se, color=colours[k], alpha=0.25, lw=0)
                ax.plot(d.x, y, color=colours[k], lw=1.1, label=f"α' = {a:g}")
            ax.axhline(em.TOLERANCE, color="black", ls="--", lw=0.8)
            ax.set_yscale("log")
            ax.set_ylim(3e-3, 2.0)
            ax.set_xlim(-8.5, 8.5)
            ax.grid(alpha=0.3, lw=0.5)
            if r == 0:
                ax.set_title(f"θi = {t}°", fontsize=9)
            if c == 0:
                ax.set_ylabel(f"η = {eta:g}\nD {form}", fontsize=8)
            if r == len(rows) - 1:
                ax.set_xlabel("x (mean free paths)", fontsize=8)
    axes[0, -1].legend(fontsize=6.5, loc="lower right")
    fig.suptitle("L1 distance D of the traced angular distribution to pbrt's S_w, per plane-of-incidence bin (±1σ "
                 f"bands; dashed: the {em.TOLERANCE:.0%} tolerance; gaps: bins with no light or a heavy-tailed "
                 "direction bin)", fontsize=10)
    name = "emergence-distance"
    files = save_figure(fig, out_dir, name)
    caption = ("D = Σ |p̂ − q̄| Δμ Δφ per position bin (x > 0 forward), over (μo, φo) (top two rows) and over μo "
               "with φo averaged (bottom two), for every reduced albedo (lines) of each incidence angle (columns).")
    return Figure(name, "The distance to S_w against position", files, caption)


# ---- angular distributions of the telling cells ---------------------------------------------------------
def angles_data(run, distances=DISTANCES) -> dict:
    """Per distance |x| and side (+1 forward, -1 backward): the normalised μo density (φo averaged)
    and the φo density times π (1 for S_w), with standard errors; S_w's μo density on the same bins."""
    f = em.fold(run.angles("all"))
    w = f.widths
    q = diffuse_shape(f.mu_edges, f.phi_edges, run.eta)
    qmu = np.sum(q * np.diff(f.phi_edges)[None, :], axis=1) / np.sum(q * w)
    out = {"mu_edges": f.mu_edges, "phi_edges": f.phi_edges, "sw_mu": qmu, "curves": {}}
    for dist in distances:
        for side in ((0,) if dist == 0 else (1, -1)):
            k = int(np.argmin(np.abs(f.x - side * dist)))
            tot = np.sum(f.value[k] * w)
            if not tot > 0:
                continue
            p, s = f.value[k] / tot, f.stderr[k] / tot
            dphi, dmu = np.diff(f.phi_edges), np.diff(f.mu_edges)
            out["curves"][(dist, side)] = {
                "x": float(f.x[k]), "flagged": bool(f.heavy_tail[k].any()),
                "mu": (p @ dphi, np.sqrt((s ** 2) @ dphi ** 2)),
                "phi": (math.pi * (dmu @ p), math.pi * np.sqrt(dmu ** 2 @ s ** 2))}
    return out


def _angles_figure(cells, name_cell, out_dir) -> Figure | None:
    rec = cells.get(name_cell)
    name = f"emergence-angles-{name_cell}"
    a, t, eta = em.cell_params(name_cell)
    title = f"Angular distributions, α' = {a:g}, θi = {t:g}°, η = {eta:g}"
    if rec is None or rec["run"] is None:
        return None
    d = angles_data(rec["run"])
    fig, axes = plt.subplots(2, len(DISTANCES), figsize=(13, 6.2), layout="constrained", sharey="row", squeeze=False)
    mu_c = 0.5 * (d["mu_edges"][1:] + d["mu_edges"][:-1])
    ph = np.degrees(d["phi_edges"])
    ph_c = 0.5 * (ph[1:] + ph[:-1])
    for c, dist in enumerate(DISTANCES):
        top, bot = axes[0, c], axes[1, c]
        top.stairs(d["sw_mu"], d["mu_edges"], color="black", ls="--", lw=1.2, label="S_w (pbrt)")
        bot.axhline(1.0, color="black", ls="--", lw=1.2, label="S_w (flat in φo)")
        for side, colour, mk, lab in ((0, "#444444", "o", "x = 0"), (1, "#d62728", "o", "forward (x > 0)"),
                                      (-1, "#1f77b4", "s", "backward (x < 0)")):
            cur = d["curves"].get((dist, side))
            if cur is None:
                continue
            fill = "none" if cur["flagged"] else colour
            top.errorbar(mu_c + 0.012 * side, cur["mu"][0], yerr=cur["mu"][1], fmt=mk, color=colour, mfc=fill, ms=4,
                         capsize=2, lw=1, label=f"{lab}: x = {cur['x']:+g}")
            bot.errorbar(ph_c + 5.0 * side, cur["phi"][0], yerr=cur["phi"][1], fmt=mk, color=colour, mfc=fill,
                         ms=4, capsize=2, lw=1, label=f"{lab}")
        top.set_title(f"|x| = {dist:g} mfp", fontsize=9)
        top.set_xlabel("μo = cos θo", fontsize=8)
        bot.set_xlabel("|φo| (degrees; 0 forward, 180 backward)", fontsize=8)
        bot.set_xticks([0, 60, 120, 180])
        top.legend(fontsize=6, loc="upper left")
        for ax in (top, bot):
            ax.grid(alpha=0.3, lw=0.5)
    axes[0, 0].set_ylabel("exitance density in μo (normalised)", fontsize=8)
    axes[1, 0].set_ylabel("exitance density in φo × π", fontsize=8)
    fig.suptitle(f"{title}: traced (±1σ; hollow: a heavy-tailed bin) against pbrt's S_w", fontsize=10)
    files = save_figure(fig, out_dir, name)
    caption = (f"The stored run of {name_cell}: at each distance, the traced exitance per μo bin (averaged over φo, "
               "normalised to unit exitance) and per |φo| bin (averaged over μo, times π so that S_w, flat in φo, is "
               "1), at the position bins forward and backward of the entry point, against S_w's shape.")
    return Figure(name, title, files, caption)


# ---- the radiance companion ----------------------------------------------------------------------------
def _radiance_figure(cells, comp, models, out_dir) -> Figure:
    cols = [*models, em.TRACED]
    bounds = [0.0, 0.02, 0.05, 0.10, 0.30, 1.0, 3.0, 1e9]
    cmap = ListedColormap(["#2166ac", "#67a9cf", "#a6dba0", "#fee08b", "#fc8d59", "#d73027", "#7f0000"])
    norm = BoundaryNorm(bounds, cmap.N)
    fig, axes = plt.subplots(len(ETAS), len(cols), figsize=(max(17 * len(cols) / 6, 6), 6.8), layout="constrained",
                             sharex=True, sharey=True, squeeze=False)
    im = None
    for r, (eta_tag, eta) in enumerate(ETAS):
        for c, m in enumerate(cols):
            ax = axes[r, c]
            na, nt = len(ALBEDOS), len(THETAS)
            val = np.full((na, nt), np.nan)
            for i, j, n, _ in _grid_cells(cells, eta_tag):
                e = comp.get((m, n))
                if e and e["radiance"] is not None:
                    val[i, j] = e["radiance"].rms
            im = ax.imshow(np.ma.masked_invalid(val), origin="lower", cmap=cmap, norm=norm, aspect="auto")
            for i, j, n, _ in _grid_cells(cells, eta_tag):
                e = comp.get((m, n)) or {"status": "no run", "radiance": None}
                if e["radiance"] is None or not math.isfinite(e["radiance"].rms):
                    ax.add_patch(Rectangle((j - 0.5, i - 0.5), 1, 1, color="0.9"))
                    ax.text(j, i, {"missing": "no ref"}.get(e["status"], e["status"]), ha="center", va="center",
                            fontsize=5.5, color="0.45")
                    continue
                v = e["radiance"].rms
                dark = v > 1.0
                if v <= FAIL_RMS:
                    ax.add_patch(Rectangle((j - 0.46, i - 0.46), 0.92, 0.92, fill=False, ec="black", lw=1.2))
                ax.text(j, i + 0.13, f"{100 * v:.0f}" if v >= 0.095 else f"{100 * v:.1f}", ha="center", va="center",
                        fontsize=6.5, color="white" if dark else "black", weight="bold")
                below = (f"noise {100 * e['radiance'].noise:.1f}" if m == em.TRACED else
                         "Rd n/a" if e["exitance"] is None or not math.isfinite(e["exitance"]) else
                         f"Rd {100 * e['exitance']:.0f}" if e["exitance"] >= 0.095 else f"Rd {100 * e['exitance']:.1f}")
                ax.text(j, i - 0.25, below, ha="center", va="center", fontsize=5.2, color="white" if dark else "black")
            if r == 0:
                lab = "traced Rd × S_w" if m == em.TRACED else (get_model(m).label if len(get_model(m).label) < 30
                                                                 else short_label(m))
                ax.set_title(lab, fontsize=8.5)
            if c == 0:
                ax.set_ylabel(f"η = {eta:g}\nα' (reduced albedo)", fontsize=9)
            if r == len(ETAS) - 1:
                ax.set_xlabel("θi (degrees)", fontsize=8)
            ax.set_xticks(range(len(THETAS)), [f"{t}" for t in THETAS], fontsize=7)
            ax.set_yticks(range(len(ALBEDOS)), [f"{a:g}" for _, a in ALBEDOS], fontsize=7)
    cb = fig.colorbar(im, ax=axes, shrink=0.85, pad=0.01, ticks=bounds[:-1])
    cb.ax.set_yticklabels(["0", "2%", "5%", "10%", "30%", "100%", "300%"])
    cb.set_label("RMS relative error of the radiance per bin (cell text in %)")
    fig.suptitle("The separable radiance S_w(ωo) Rd_model(x) against the traced radiance, per (position, μo, φo) bin, "
                 f"|x| in [{em.X_RANGE[0]:g}, {em.X_RANGE[1]:g}] mfp, bins with a traced relative error under "
                 f"{em.MAX_REL_STDERR:.0%}\nbold: RMS relative error of the radiance; beneath: 'Rd', the exitance-only "
                 "RMS of the stability map (the same bins); last column: the traced exitance times S_w, the angular "
                 "assumption alone ('noise': the tracer's own RMS relative error over those bins)", fontsize=9.5)
    name = "emergence-radiance"
    files = save_figure(fig, out_dir, name)
    caption = ("Companion to the stability maps: what S_w adds to each model's error when its Rd is used as a "
               "renderer uses it, times S_w(ωo). Model Rd: its bin averages on the map reference's bins, which are "
               "the angular runs' bins (like with like).")
    return Figure(name, "Separable radiance against the traced radiance", files, caption, {"companion": comp})


# ---- the summary --------------------------------------------------------------------------------------
def summary(cells: dict, comp: dict | None = None, models=()) -> dict:
    """The family's findings as plain data: per form the verdict counts, the finite distances and
    their worst precision, the reach and D at the reach; per cell its row; per model of the companion
    the median radiance and exitance RMS."""
    have = {n: r for n, r in cells.items() if r["run"] is not None}
    out = {"cells": len(cells), "runs": len(have), "forms": {}, "rows": [], "companion": {}}
    for form in em.FORMS:
        ds = {n: r[form] for n, r in have.items()}
        verdicts = {}
        for n, d in ds.items():
            verdicts.setdefault(d.verdict, []).append(n)
        finite = {n: d for n, d in ds.items() if d.beyond.status == "crossing"}
        never = {n: d for n, d in ds.items() if d.verdict == "never"}
        worst = max(((n, d) for n, d in finite.items() if math.isfinite(d.precision)), key=lambda nd: nd[1].precision,
                    default=None)
        out["forms"][form] = {
            "verdicts": {k: sorted(v) for k, v in verdicts.items()},
            "finite": {n: [_num(d.beyond.distance), _num(d.beyond.stderr)] for n, d in finite.items()},
            "worst_precision": None if worst is None else [worst[0], worst[1].precision],
            "never_d": None if not never else [min(d.outer[0] for d in never.values()),
                                               max(d.outer[0] for d in never.values())],
            "never_min_z": None if not never else min(d.z for d in never.values()),
            "reach": None if not ds else [min(d.reach for d in ds.values()), max(d.reach for d in ds.values())],
            "full_reach": sum(d.reach >= 8.0 for d in ds.values())}
    for n, r in cells.items():
        a, t, eta = r["params"]
        row = {"cell": n, "albedo": a, "theta_i": t, "eta": eta, "missing": r["missing"]}
        if r["run"] is not None:
            for form in em.FORMS:
                d = r[form]
                row[form] = {"verdict": d.verdict, "status": d.beyond.status, "distance": _num(d.beyond.distance),
                             "stderr": _num(d.beyond.stderr), "never_fraction": _num(d.beyond.never_fraction),
                             "reach": _num(d.reach), "outer_d": _num(d.outer[0]), "outer_stderr": _num(d.outer[1]),
                             "outer_bias": _num(d.outer[2]), "outer_x": _num(d.outer[3]), "z": _num(d.z)}
        out["rows"].append(row)
    if comp:
        for m in (*models, em.TRACED):
            rad = [e["radiance"].rms for (mm, _), e in comp.items() if mm == m and e["radiance"] is not None
                   and math.isfinite(e["radiance"].rms)]
            ext = [e["exitance"] for (mm, _), e in comp.items() if mm == m and e.get("exitance") is not None
                   and math.isfinite(e["exitance"]) and e["radiance"] is not None]
            out["companion"][m] = {"cells": len(rad), "median_radiance": float(np.median(rad)) if rad else None,
                                   "median_exitance": float(np.median(ext)) if ext else None,
                                   "within": int(sum(v <= FAIL_RMS for v in rad))}
    return out


def _num(v):
    """A float for JSON: None where not finite."""
    return float(v) if v is not None and math.isfinite(v) else None


def _range(v, fmt="{:.0f}") -> str:
    lo, hi = v
    return fmt.format(lo) if fmt.format(lo) == fmt.format(hi) else f"{fmt.format(lo)} to {fmt.format(hi)}"


def sentences(s: dict) -> list[str]:
    """What the family found, in sentences whose numbers come from :func:`summary`."""
    if not s["runs"]:
        return [f"None of the {s['cells']} cells has a stored angular run (run python -m profiles.emergence_runs)."]
    out = []
    if s["runs"] < s["cells"]:
        out.append(f"{s['runs']} of the {s['cells']} cells have a stored angular run; the others are left out.")
    for form, lead in (("resolved", "Over θo and φo"), ("averaged", "Over θo alone, φo averaged,")):
        f = s["forms"][form]
        v = f["verdicts"]
        parts = []
        for key, what in (("diffuse beyond", "diffuse beyond a distance"), ("everywhere", "diffuse everywhere"),
                          ("never", "never diffuse within the reach"), ("undecided", "not decided"),
                          ("no light", "without light")):
            if v.get(key):
                parts.append(f"{what} in {len(v[key])}")
        text = f"{lead} the emerging light is " + ", ".join(parts) + f" of the {s['runs']} cells"
        if f["finite"]:
            ds = [d for d, _ in f["finite"].values()]
            text += f"; the finite distances run from {min(ds):.2f} to {max(ds):.2f} mean free paths"
            if f["worst_precision"]:
                text += (f", the least precise at {100 * f['worst_precision'][1]:.1f}% "
                         f"({f['worst_precision'][0]})")
        if f["never_d"]:
            text += (f"; where never, D at the reach is {_range([100 * x for x in f['never_d']])}% "
                     f"(at least {f['never_min_z']:.1f} standard errors above the {em.TOLERANCE:.0%} tolerance)")
        text += (f". The measured reach is {_range(f['reach'], '{:g}')} mean free paths "
                 f"(the whole 8 in {f['full_reach']} cells).")
        out.append(text)
    tr = s["companion"].get(em.TRACED)
    if tr and tr["median_radiance"] is not None:
        out.append(f"Even the traced exitance itself times S_w misses the traced radiance by a median RMS relative error "
                   f"of {100 * tr['median_radiance']:.1f}% per bin over the {tr['cells']} cells (within 10% in "
                   f"{tr['within']}): the angular assumption alone. S_w is flat in azimuth, but the light that "
                   "reaches a point still flows outward and leaves mostly away from the entry point "
                   "(docs/emergence.md).")
    return out


def companion_rows(s: dict) -> list[list[str]]:
    """The companion's medians over the cells (:func:`summary`), a header row first."""
    rows = [["separable radiance", "cells", "median RMS error, radiance", "median RMS error, exitance only",
             "radiance within 10%"]]
    for m, c in s["companion"].items():
        lab = "traced Rd × S_w" if m == em.TRACED else f"{short_label(m)} × S_w"
        med = "n/a" if c["median_radiance"] is None else f"{100 * c['median_radiance']:.1f}%"
        ext = "n/a" if c["median_exitance"] is None else f"{100 * c['median_exitance']:.1f}%"
        rows.append([lab, str(c["cells"]), med, "0 (the traced Rd)" if m == em.TRACED else ext, str(c["within"])])
    return rows


def _md_row(cells) -> str:
    return "| " + " | ".join(str(c).replace("|", "\\|") for c in cells) + " |"


def markdown(s: dict, figs) -> str:
    """The family's page: the findings, the cells' table, the companion's medians, the figures."""
    lines = ["# Where emerging light is diffuse", "", " ".join(sentences(s)), "",
             f"D: the L1 distance of a position bin's normalised angular distribution to pbrt's S_w "
             f"(docs/emergence.md); diffuse beyond: the distance from the entry point beyond which every measured "
             f"bin has D ≤ {em.TOLERANCE:.0%}; reach: the farthest |x| measured (light, no heavy-tailed bin); "
             f"'never ?' / '?': within {em.DECISIVE:g} standard errors, or a distance less precise than "
             f"{em.PRECISION:.0%}.", "", "## Per cell", "",
             _md_row(["α'", "θi", "η", "diffuse beyond (θo, φo)", "D at reach", "reach", "diffuse beyond (θo)",
                      "D at reach (θo)"]), "|" + "---|" * 8]
    for r in s["rows"]:
        head = [f"{r['albedo']:g}", f"{r['theta_i']:g}", f"{r['eta']:g}"]
        if r["missing"]:
            lines.append(_md_row(head + ["no run"] + [""] * 4))
            continue
        cols = []
        for form in em.FORMS:
            x = r[form]
            txt = (f"{x['distance']:.2f} ± {x['stderr']:.2f}" if x["status"] == "crossing" else x["status"])
            txt += "" if x["verdict"] in ("diffuse beyond", "never", "everywhere") else " ?"
            cols += [txt, f"{100 * x['outer_d']:.1f} ± {100 * x['outer_stderr']:.1f}%"]
            if form == "resolved":
                cols.append(f"{x['reach']:g}")
        lines.append(_md_row(head + cols))
    if s["companion"]:
        rows = companion_rows(s)
        lines += ["", "## Separable radiance S_w Rd_model against the traced radiance", "", _md_row(rows[0]),
                  "|" + "---|" * len(rows[0])] + [_md_row(r) for r in rows[1:]]
    lines += ["", "## Figures", ""] + [f"- [{f.title}]({Path(p).name})" for f in figs for p in f.files
                                        if str(p).endswith(".png")]
    return "\n".join(lines) + "\n"


def build(ev, out_dir, data_dir=None) -> list[Figure]:
    """The family's figures and ``emergence.md``; the last figure's data carry the summary
    (``summary``), the page's path (``files``) and the section's lead (``lead``)."""
    out_dir = Path(out_dir)
    cells = em.collect(data_dir)
    comp = em.companion(ev, cells)
    figs = [_map_figure(cells, out_dir), _distance_figure(cells, out_dir)]
    figs += [f for f in (_angles_figure(cells, c, out_dir) for c in TELLING) if f is not None]
    figs.append(_radiance_figure(cells, comp, ev.models, out_dir))
    s = summary(cells, comp, ev.models)
    page = out_dir / "emergence.md"
    page.write_text(markdown(s, figs), encoding="utf-8")
    if s["runs"] < s["cells"]:
        figs[0].notes.append(f"{s['cells'] - s['runs']} of {s['cells']} cells have no usable stored angular run "
                             "(python -m profiles.emergence_runs)")
    figs[-1].data = dict(figs[-1].data, summary=s, files=[page], lead=" ".join(sentences(s)), html="")
    return figs
