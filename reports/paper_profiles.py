"""The paper's profile figure (DESIGN §4; slide 24 of Frisvad's "Directional Subsurface Scattering").

Rd(x) in the plane of incidence for x in [-16, 16] (σs = 1, g = 0, so lengths are in 1/σs),
on a log axis from 1e1 down to the panel's floor: the report's models (the paper's six unless
chosen otherwise) and the path-traced reference
with its ±2σ band, one panel per σa in {0.01, 0.1, 1}; one figure per (θi, η) in
{0°, 45°, 60°} × {1, 1.3}. Under each panel, each model's relative error per reference bin,
(bin average of the model − reference)/reference, on the bins that ``profiles.compare`` uses.

Beside the figure, :func:`claim_text` says from these comparisons where the slides' claim holds
("the directional model comes closer than the diffuse analytical models", i.e. than the
standard dipole, the better dipole and quantized diffusion) and where it does not.
"""

from __future__ import annotations

import html
import math

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import profiles  # noqa: E402
from bssrdf_ref.models import get_model  # noqa: E402

from .isolated import run_isolated  # noqa: E402
from .common import REFERENCE_STYLE, Figure, fmt_pct, model_style, save_figure, short_label  # noqa: E402

__all__ = ["SIGMA_A", "CASES", "panel_scene", "figure_name", "build", "panel_data", "claim_findings", "claim_text",
           "DIFFUSION_MODELS", "register", "claim_overall", "draw_panel", "panel_floor"]

SIGMA_A = (("0p01", 0.01), ("0p1", 0.1), ("1", 1.0))
#: (θi, η tag, η) of each figure; the first is the slide's figure
CASES = ((0, "1", 1.0), (45, "1", 1.0), (60, "1", 1.0), (0, "1p3", 1.3), (45, "1p3", 1.3), (60, "1p3", 1.3))
#: the slide's "diffuse analytical models" (dipole, btpole, qntzd)
DIFFUSION_MODELS = ("standard-dipole", "better-dipole", "quantized-diffusion")
X_MODEL = np.linspace(-16.0, 16.0, 1281)
ERR_LIM = (-1.0, 1.5)


def panel_scene(sa_tag: str, theta: int, eta_tag: str) -> str:
    return f"paper-sa{sa_tag}-t{theta}-eta{eta_tag}"


def figure_name(theta: int, eta_tag: str) -> str:
    return f"paper-profiles-t{theta}-eta{eta_tag}"


def panel_floor(rd, err) -> float:
    """The panel's floor: the decade below the smallest well-measured reference value
    (relative standard error < 20%), no lower than 1e-12."""
    good = (rd > 0) & (err < 0.2 * rd)
    lo = float(rd[good].min()) if good.any() else 1e-5
    return max(10.0 ** math.floor(math.log10(lo)), 1e-12)


def register(ev) -> list[str]:
    """Ask the evaluator for the point-wise profiles on :data:`X_MODEL` of every paper panel;
    return the panels' scene names."""
    names = [panel_scene(tag, theta, eta_tag) for theta, eta_tag, _ in CASES for tag, _ in SIGMA_A]
    for n in names:
        ev.fine_x[n] = X_MODEL
    return names


def panel_data(ev, scene_name: str) -> dict | None:
    """The arrays of one panel: the stored reference (x, Rd, stderr), each model's point-wise
    Rd on :data:`X_MODEL` and its per-bin relative error (from ``profiles.compare``)."""
    ref = ev.refs.get(scene_name)
    if ref is None:
        return None
    x, rd, err = ref.profile()
    sc = ref.scene
    d = {"scene": scene_name, "x_ref": x, "rd_ref": rd, "stderr_ref": err, "x_model": X_MODEL,
         "rd_model": {}, "status": {}, "rel_error": {}, "rms": {}, "max": {}, "total": {},
         "floor": panel_floor(rd, err),
         "reference_total": ref.total, "reference_total_stderr": ref.total_stderr,
         "sigma_a": sc.medium.sigma_a, "theta_i": sc.theta_i, "eta": sc.medium.eta,
         "albedo_reduced": sc.medium.albedo_reduced, "mfp": sc.medium.mean_free_path, "models": ev.models}
    d["used"] = np.where(np.isfinite(profiles.compare(rd, ref).rel_error), 1.0, np.nan)  # the bins compared
    d["heavy_tail"] = ref.heavy_tail()  # shown, never compared
    for name in ev.models:
        e = ev.evaluation(name, scene_name)
        fine = e.fine if e.status == "ok" else None
        if e.status == "ok" and fine is None:  # evaluated before this module registered its grid
            out = run_isolated({0: lambda m=get_model(name): m.rd(sc.medium, X_MODEL, 0.0, sc.theta_i)},
                               timeout=ev.timeout)[0]
            fine = out.value if out.status == "ok" else None
        d["rd_model"][name] = np.full(X_MODEL.shape, np.nan) if fine is None else fine
        d["status"][name] = e.status
        c = ev.comparison(name, scene_name)
        nan = np.full(x.shape, np.nan)
        d["rel_error"][name] = nan if c is None else c.rel_error
        d["rms"][name] = float("nan") if c is None else c.rms_rel_error
        d["max"][name] = float("nan") if c is None else c.max_rel_error
        d["total"][name] = None if c is None else c.total_rel_error
    return d


def _x_axis(ax, x_lim) -> None:
    """x limits; the slide's ticks every 4 on its [-16, 16], matplotlib's own elsewhere."""
    ax.set_xlim(*x_lim)
    if tuple(x_lim) == (-16.0, 16.0):
        ax.set_xticks(np.arange(-16, 17, 4))


def draw_panel(ax, axe, d, sa=None):
    """One panel in the slide's style: the reference's bin averages with their ±2σ band
    (heavy-tailed bins hollow), each curve of ``d["models"]`` on a log axis above, the per-bin
    relative errors below. ``d`` is :func:`panel_data`'s dict; optional keys ``labels`` (a
    curve's legend label by name), ``title``, ``x_lim``, ``x_label``, ``y_max``."""
    x, rd, err = d["x_ref"], d["rd_ref"], d["stderr_ref"]
    floor = d["floor"]
    pos = rd > 0
    lo = np.clip(rd - 2 * err, floor * 1e-3, None)
    ax.fill_between(x, lo, rd + 2 * err, step="mid", color=REFERENCE_STYLE["band"], alpha=0.6, lw=0,
                    label="path traced ±2σ", zorder=1)
    flag = d["heavy_tail"] & pos
    ax.plot(x[pos & ~flag], rd[pos & ~flag], "o", color=REFERENCE_STYLE["color"], ms=2.6,
            label="path traced (bin average)", zorder=5)
    if flag.any():
        ax.plot(x[flag], rd[flag], "o", mfc="none", mec=REFERENCE_STYLE["color"], ms=3.2, mew=0.7,
                label="path traced, heavy-tailed (not compared)", zorder=5)
    labels, x_lim = d.get("labels", {}), d.get("x_lim", (-16.0, 16.0))
    for name in d["models"]:
        st = model_style(name, d["models"])
        y = np.where(d["rd_model"][name] > 0, d["rd_model"][name], np.nan)
        ax.plot(d["x_model"], y, color=st["color"], ls=st["ls"], lw=1.3,
                label=labels.get(name) or get_model(name).label, zorder=3)
    ax.set_yscale("log")
    ax.set_ylim(floor, d.get("y_max", 10.0))
    _x_axis(ax, x_lim)
    ax.grid(True, which="major", alpha=0.3)
    ax.set_title(d.get("title") or f"σa = {sa:g}  (α' = {d['albedo_reduced']:.3f}), θi = {d['theta_i']:g}°, "
                 f"η = {d['eta']:g}", fontsize=10)
    ax.tick_params(labelbottom=False)
    # relative error
    rel_se = np.where(rd > 0, err / np.where(rd > 0, rd, 1.0), np.nan)
    used = np.isfinite(d["used"])
    band = np.where(used, 2 * rel_se, np.nan)
    axe.fill_between(x, -band, band, step="mid", color=REFERENCE_STYLE["band"], alpha=0.6, lw=0)
    axe.axhline(0.0, color="black", lw=0.7)
    for name in d["models"]:
        st = model_style(name, d["models"])
        r = np.clip(d["rel_error"][name], ERR_LIM[0], ERR_LIM[1])
        short = labels.get(name) or short_label(name)
        axe.plot(x, r, color=st["color"], ls=st["ls"], lw=1.1, marker=st["marker"], ms=2.2,
                 label=f"{short} {fmt_pct(d['rms'][name], 0) if d['status'][name] == 'ok' else d['status'][name]}")
    axe.set_title("RMS relative error per model", fontsize=7, loc="left", pad=24)
    axe.set_ylim(ERR_LIM[0] - 0.05, ERR_LIM[1] + 0.05)
    _x_axis(axe, x_lim)
    axe.yaxis.set_major_formatter(matplotlib.ticker.PercentFormatter(1.0, decimals=0))
    axe.grid(True, alpha=0.3)
    axe.set_xlabel(d.get("x_label", "x (1/σs; x > 0 is the forward side)"))
    axe.legend(fontsize=7, ncol=3, loc="lower center", bbox_to_anchor=(0.5, 0.98), title=None,
               handlelength=1.4, columnspacing=0.7, handletextpad=0.3, frameon=False, borderaxespad=0.1)


def build(ev, out_dir) -> list[Figure]:
    """One figure per (θi, η) case; panels without a reference are left blank with a note."""
    figures = []
    for theta, eta_tag, eta in CASES:
        names = [panel_scene(tag, theta, eta_tag) for tag, _ in SIGMA_A]
        fig, axes = plt.subplots(2, 3, figsize=(15.5, 7.8), gridspec_kw={"height_ratios": [3, 1.6]},
                                 sharex="col", layout="constrained")
        data, notes = {}, []
        for j, ((tag, sa), sname) in enumerate(zip(SIGMA_A, names)):
            d = panel_data(ev, sname)
            ax, axe = axes[0, j], axes[1, j]
            if d is None:
                notes.append(f"{sname}: no reference ({ev.refs.missing.get(sname, 'missing')})")
                for a in (ax, axe):
                    a.text(0.5, 0.5, f"no reference for\n{sname}", ha="center", va="center", transform=a.transAxes,
                           color="0.4")
                    a.set_xticks([]), a.set_yticks([])
                continue
            data[sname] = d
            draw_panel(ax, axe, d, sa)
        axes[0, 0].set_ylabel("Rd(x, 0)  (per unit area per unit incident power)")
        axes[1, 0].set_ylabel("(model − ref) / ref\nclipped to [−100%, 150%]")
        handles, labels = next(((a.get_legend_handles_labels()) for a in axes[0] if a.has_data()), ([], []))
        if handles:
            fig.legend(handles, labels, loc="outside lower center", ncol=4, fontsize=9, frameon=False)
        fig.suptitle(f"Diffuse reflectance profiles in the plane of incidence, θi = {theta}°, η = {eta:g}  "
                     f"(σs = 1, g = 0; slide 24 re-created" + ("" if theta or eta != 1 else ", as in the paper")
                     + ")", fontsize=12)
        name = figure_name(theta, eta_tag)
        files = save_figure(fig, out_dir, name)
        caption = (f"Rd(x, 0) for σa ∈ {{0.01, 0.1, 1}} at θi = {theta}°, η = {eta:g}. Models are point values "
                   "Rd(x, 0); the path-traced reference is the bin average over 0.5 × 0.5 rectangles with its "
                   "±2σ band (grey). Lower row: per-bin relative error of each model's bin average against the "
                   "reference, on the bins used by the metrics (|x| ≥ 0.5 mean free paths, reference relative "
                   "standard error < 5%); the legend gives the RMS over those bins.")
        figures.append(Figure(name, f"Paper profiles, θi = {theta}°, η = {eta:g}", files, caption, data, notes,
                              html_side=claim_html(claim_findings(data))))
    return figures


# ---- the claim ------------------------------------------------------------------------------------
def claim_findings(panels: dict) -> list[dict]:
    """Per panel: the model with the lowest RMS error, the directional dipole's RMS against the
    best of the diffusion models (the slide's claim), split into near field (|x| < 2 mfp) and far
    field, and forward/backward side, plus the totals. A panel whose model set lacks the
    directional dipole or every diffusion model has no finding."""
    out = []
    for sname, d in panels.items():
        rms = {m: d["rms"][m] for m in d["models"] if np.isfinite(d["rms"][m])}
        if "directional-dipole" not in d["models"] or not set(DIFFUSION_MODELS) & set(d["models"]) or not rms:
            continue
        best = min(rms, key=rms.get)
        diff = {m: rms[m] for m in DIFFUSION_MODELS if m in rms}
        best_diff = min(diff, key=diff.get) if diff else None
        dd = rms.get("directional-dipole")
        ax = np.abs(d["x_ref"]) / d["mfp"]

        def part(m, mask):
            r = d["rel_error"][m][mask]
            r = r[np.isfinite(r)]
            return float(np.sqrt(np.mean(r**2))) if r.size else float("nan")

        near, far = ax < 2.0, ax >= 2.0
        fwd, bwd = d["x_ref"] > 0, d["x_ref"] < 0
        f = {"scene": sname, "sigma_a": d["sigma_a"], "theta_i": d["theta_i"], "eta": d["eta"],
             "best": best, "best_rms": rms[best], "best_diffusion": best_diff,
             "best_diffusion_rms": diff.get(best_diff), "dd_rms": dd,
             "holds": (dd is not None and best_diff is not None and dd < diff[best_diff]),
             "dd_near": part("directional-dipole", near), "dd_far": part("directional-dipole", far),
             "bd_near": part(best_diff, near) if best_diff else float("nan"),
             "bd_far": part(best_diff, far) if best_diff else float("nan"),
             "dd_fwd": part("directional-dipole", fwd), "dd_bwd": part("directional-dipole", bwd),
             "dd_total": d["total"]["directional-dipole"], "bd_total": d["total"].get(best_diff),
             "reference_total": d["reference_total"], "rms": rms, "n_models": len(d["models"])}
        out.append(f)
    return out


def _panel_sentence(f) -> str:
    where = f"σa = {f['sigma_a']:g}, θi = {f['theta_i']:g}°, η = {f['eta']:g}"
    bd = short_label(f["best_diffusion"]) if f["best_diffusion"] else "n/a"
    verdict = "holds" if f["holds"] else "does not hold"
    s = (f"{where}: the claim {verdict}: directional dipole RMS {fmt_pct(f['dd_rms'])} against "
         f"{fmt_pct(f['best_diffusion_rms'])} for the best diffusion model ({bd}); near the entry point "
         f"(|x| < 2 mfp) {fmt_pct(f['dd_near'])} vs {fmt_pct(f['bd_near'])}, farther out "
         f"{fmt_pct(f['dd_far'])} vs {fmt_pct(f['bd_far'])}.")
    if f["theta_i"] > 0:
        s += (f" Directional dipole forward side {fmt_pct(f['dd_fwd'])}, backward side {fmt_pct(f['dd_bwd'])}.")
    s += (f" Totals: directional dipole {fmt_pct(f['dd_total'], signed=True)}, {bd} "
          f"{fmt_pct(f['bd_total'], signed=True)} against the traced {f['reference_total']:.4f}.")
    s += f" Lowest RMS of all {len(f['rms'])}: {short_label(f['best'])} ({fmt_pct(f['best_rms'])})."
    return s


KNOWN_REASONS = (
    "Why, in short (from the model docstrings and docs/exact-totals.md). (1) Source strength and "
    "normalization: the directional dipole's ray source feeds the whole power entering the medium "
    "into the diffusion solution, with no α' factor for the fraction that scatters (the standard "
    "dipole weights its source by α', the better dipole by α'²), and its 1/(4Cφ(1/η)) norm is made "
    "to cancel the exit integral, not to conserve energy. So it sends out too much light, most of "
    "the excess within about a mean free path of the entry point, where its ray-source dipole term "
    "is regularised only by the distance correction (plane integral 1.09 at α' = 0.99 against the "
    "exact 0.75 at normal incidence); relative to the light that comes back, the excess grows as "
    "the albedo falls. (2) Orders of scattering: the standard dipole, the better dipole and "
    "quantized diffusion model multiple scattering only, against a reference that holds all orders; "
    "single scattering is the larger share next to the entry point, at low albedo and at oblique "
    "incidence, where it leans forward. Photon beam diffusion adds the exact single-scattering term; "
    "the directional dipole folds single scattering into its diffusive term through the reduced "
    "coefficients. (3) Direction: the radial models (the two dipoles, quantized diffusion, Burley) "
    "are symmetric in x and only scale with T12(θi), so they cannot follow the forward shift of "
    "the light at oblique incidence (see their error rows: one sign on each side); the directional "
    "dipole follows it, so its advantage, where it has one, is at oblique light and on the forward side "
    "(compare its forward and backward RMS in the text beside each figure). (4) Normalization of the fits: "
    "Burley's profile carries the exact index-matched plane albedo at normal incidence, so its total is "
    "exact at η = 1, θi = 0 and too high at η = 1.3, where it ignores internal reflection. (5) Parameters: public "
    "re-creations of the slide use σs = 1, σa = 0.01, η = 1 (α' ≈ 0.99), the regime where diffusion "
    "is at its best; the slide's text does not say at which angle its curves were taken."
)


def claim_text(findings: list[dict]) -> list[str]:
    """Paragraphs, generated from the measured numbers, then the fixed paragraph on reasons."""
    if not findings:
        return ["No panel of this figure has a reference and a model set with the directional dipole and a "
                "diffusion model: nothing measured to say about the slides' claim.", KNOWN_REASONS]
    n_hold = sum(f["holds"] for f in findings)
    head = (f"The slides claim that the directional model comes closer than the diffuse analytical "
            f"models (standard dipole, better dipole, quantized diffusion) to simulated curves. By RMS "
            f"relative error over the compared bins, it holds in {n_hold} of {len(findings)} panel(s) here.")
    return [head] + [_panel_sentence(f) for f in findings] + [KNOWN_REASONS]


def claim_overall(all_findings: list[dict]) -> str:
    """One paragraph over every paper panel of every figure."""
    if not all_findings:
        return ("No paper panel has a reference and a model set with the directional dipole and a diffusion "
                "model to judge the slides' claim by.")
    hold = [f for f in all_findings if f["holds"]]
    fails = [f for f in all_findings if not f["holds"]]

    def where(fs):
        return "; ".join(f"σa={f['sigma_a']:g} θi={f['theta_i']:g}° η={f['eta']:g}" for f in fs) or "none"

    best = {}
    for f in all_findings:
        best[f["best"]] = best.get(f["best"], 0) + 1
    best_s = ", ".join(f"{short_label(m)} in {k}" for m, k in sorted(best.items(), key=lambda kv: -kv[1]))
    n_models = max(f["n_models"] for f in all_findings)
    return (f"Over all {len(all_findings)} paper panels the slides' claim (directional dipole closer than the "
            f"standard dipole, better dipole and quantized diffusion, by RMS relative error) holds in {len(hold)}: "
            f"{where(hold)}. It does not hold in {len(fails)}: {where(fails)}. The lowest RMS error of the "
            f"{n_models} models goes to {best_s} panel(s).")


def claim_html(findings: list[dict]) -> str:
    """The text beside a figure: :func:`claim_text` without the paragraph on reasons, which the
    page shows once, at the head of the paper section."""
    paras = claim_text(findings)[:-1]
    return "".join(f"<p>{html.escape(p)}</p>" for p in paras)
