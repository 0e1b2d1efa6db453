"""The lit sphere (issue 28, deliverable 6), in the form of the first figure of Frisvad, Hachisuka
and Kjeldsen's technical report: a sphere of white grapefruit juice under a distant light, the
tracer's image beside each model's, each with its RMSE.

The scene and the reference: :mod:`profiles.lit_spheres` (the stored traces: the exitance M(γ) per
unit area of the sphere per unit irradiance, bin averages over annuli of 4° about the point P that
faces the light, r, g, b channels traced apart, for R = 10 and 40 mm). The models
(:mod:`bssrdf_ref.render.sphere`):

* **through the slides' estimator** (slides 19-21: entry points uniform by area over the sphere,
  each carrying 4πR² cos⁺θi; :data:`SAMPLES` entry points a frame shared by every pixel,
  :data:`FRAMES` frames), as a renderer runs it, every pixel and channel
  (:func:`~bssrdf_ref.render.sphere.lit_sphere_estimate`). Rejection control is off: with uniform
  area sampling on the sphere it lowered the figure of merit (benchmarks/bench_lit_sphere.py);
* **converged**: each model's M at the centres of the tracer's annuli by the quadrature over the
  lit half (:func:`~bssrdf_ref.render.sphere.lit_sphere_exitance`, rule
  :data:`~bssrdf_ref.render.sphere.COARSE`), green channel. The centre stands for the bin's
  average: M changes over a 4° bin by a few percent at most, so the difference is second order,
  below 0.3% (a bin of 2.8 mm against M's scale of about 12 mm at R = 40 mm).

The images: the sphere seen by an orthographic camera :data:`ELEVATION` degrees above the plane
perpendicular to the light, :data:`PIXELS`² pixels, so that the lit cap, the terminator and the
dark side are in view. A pixel shows M at the polar angle γ of its visible point (by symmetry M
depends on γ alone); the tracer's binned curve is interpolated linearly in γ in log M between bin
centres. Channels are linear sRGB; every image of a radius has the tracer's exposure (Reinhard,
peak 4).

The numbers:

* ``rmse``: the RMSE over the sphere's pixels of the tone-mapped sRGB values (0-1) of the
  estimator's image against the tracer's, the technical report's kind of number (its bunny: 0.220
  standard dipole, 0.236 better dipole, 0.076 directional dipole; its size, exposure, view and
  sample count are not published, so only the order compares); ``rmse_noise``, the same RMSE
  between the estimate and the estimate plus one standard error: the part that more samples remove;
* ``rel_l2_green``: the relative L2 error of the converged green curve over the whole sphere's
  area, sqrt(Σ A (M - M_ref)²) / sqrt(Σ A M_ref²), beside the tracer's own noise on it,
  sqrt(Σ A se²) / sqrt(Σ A M_ref²).

Model results are cached in ``<out>/.cache/lit-sphere/<hash of the model sources>/``.
"""

from __future__ import annotations

import csv
import hashlib
import html
import json
import math
import pickle
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from bssrdf_ref import Medium  # noqa: E402
from bssrdf_ref.materials import CHANNELS  # noqa: E402
from bssrdf_ref.render.image import auto_exposure, tone_map  # noqa: E402
from profiles import lit_spheres  # noqa: E402

from .common import Figure, _code_hash, _plugin_hash, model_style, save_figure, short_label  # noqa: E402

__all__ = ["FIGURES", "PIXELS", "ELEVATION", "SAMPLES", "FRAMES", "view_gamma", "image_rmse",
           "relative_l2", "references", "model_results", "collect", "build", "CSV_COLUMNS"]

FIGURES = ("lit-sphere-images", "lit-sphere-profiles")
PIXELS = 48
#: the camera's elevation above the plane perpendicular to the light, degrees
ELEVATION = 30.0
#: entry points per frame and frames of the slides' estimator
SAMPLES, FRAMES = 64, 4
#: the channel of the converged curves
GREEN = 1
CSV_COLUMNS = ["model", "radius_mm", "status", "rmse", "rmse_noise", "rel_l2_green", "reference_noise_l2_green",
               "estimator_seconds"]


def view_gamma(pixels: int = PIXELS, elevation: float = ELEVATION) -> np.ndarray:
    """The polar angle γ from P (the point facing the light) of the sphere point each pixel sees,
    NaN off the sphere: an orthographic camera looking at the centre from ``elevation`` degrees
    above the plane perpendicular to the light, image up toward the light; rows from the top."""
    c = (np.arange(pixels) + 0.5) / pixels * 2.0 - 1.0
    x, y = np.meshgrid(c, -c)  # image right, image up (unit sphere)
    depth = np.sqrt(np.clip(1.0 - x * x - y * y, 0.0, None))
    e = math.radians(elevation)
    z = y * math.cos(e) + depth * math.sin(e)  # the visible point's component along the light's -direction
    g = np.arccos(np.clip(z, -1.0, 1.0))
    return np.where(x * x + y * y < 1.0, g, np.nan)


def image_rmse(img, ref, exposure: float, mask) -> float:
    """RMSE over the ``mask``ed pixels of the tone-mapped sRGB values of two P x P x 3 images."""
    a, b = tone_map(img, exposure), tone_map(ref, exposure)
    return float(np.sqrt(np.mean((a - b)[mask] ** 2)))


def relative_l2(values, ref, areas) -> float:
    """sqrt(Σ A (v - r)²) / sqrt(Σ A r²) over bins (last axis) and channels."""
    v, r = np.asarray(values, float), np.asarray(ref, float)
    return float(np.sqrt(np.sum(areas * (v - r) ** 2)) / np.sqrt(np.sum(areas * r * r)))


def _areas(edges, radius: float) -> np.ndarray:
    g = np.asarray(edges) / radius
    return 2.0 * math.pi * radius ** 2 * (np.cos(g[:-1]) - np.cos(g[1:]))


def references(data_dir=None) -> dict:
    """{radius: {"edges", "value" (3 x bins), "stderr", "media"} or the reason it is missing}."""
    out = {}
    for r in lit_spheres.RADII:
        try:
            runs = [lit_spheres.load(r, c, *(() if data_dir is None else (data_dir,))) for c in CHANNELS]
        except ValueError as exc:
            out[r] = str(exc)
            continue
        vals = [run.exitance("all") for run in runs]
        out[r] = {"edges": runs[0].edges, "value": np.array([v for v, _ in vals]),
                  "stderr": np.array([s for _, s in vals]),
                  "media": [Medium(**run.definition["medium"]) for run in runs]}
    return out


def _model_job(name: str, radius: float, ref: dict, gamma) -> dict:
    """One model on one radius: its converged green-channel curve on the tracer's annuli (the
    quadrature at the bin centres, :data:`~bssrdf_ref.render.sphere.COARSE`) and the slides'
    estimator's image (every pixel, every channel) with its standard error."""
    import time

    from bssrdf_ref.models import get_model
    from bssrdf_ref.render.sphere import COARSE, lit_sphere_estimate, lit_sphere_exitance

    model = get_model(name)
    if not getattr(model, "has_exitance_between", True):
        return {"status": "refused", "message": f"{name} has no evaluation between two points of a curved surface"}
    try:
        t0 = time.perf_counter()
        centres = 0.5 * (ref["edges"][1:] + ref["edges"][:-1]) / radius
        green = lit_sphere_exitance(model, ref["media"][GREEN], radius, centres, rule=COARSE)
        t_est = time.perf_counter()
        lit = ~np.isnan(gamma)
        pix, err = [], []
        for k, medium in enumerate(ref["media"]):
            img, se = np.zeros(gamma.shape), np.zeros(gamma.shape)
            run = lit_sphere_estimate(model, medium, radius, gamma[lit], SAMPLES, seed=k, frames=FRAMES,
                                      rejection=False)
            img[lit], se[lit] = run.image, run.stderr
            pix.append(img)
            err.append(se)
        return {"status": "ok", "green": green, "estimate": np.stack(pix, axis=-1), "stderr": np.stack(err, axis=-1),
                "seconds": time.perf_counter() - t0, "estimator_seconds": time.perf_counter() - t_est}
    except ValueError as exc:
        return {"status": "refused", "message": str(exc).splitlines()[0]}


def _cache_path(cache_dir: Path, name: str, radius: float, ref: dict) -> Path:
    doc = json.dumps([name, _plugin_hash(name), radius, PIXELS, ELEVATION, SAMPLES, FRAMES,
                      hashlib.sha256(np.asarray(ref["edges"]).tobytes()).hexdigest()[:16],
                      [m.as_dict() for m in ref["media"]],
                      hashlib.sha256(Path(__file__).read_bytes()).hexdigest()[:16]], sort_keys=True)
    return cache_dir / _code_hash() / f"{hashlib.sha256(doc.encode()).hexdigest()[:24]}.pkl"


def model_results(models, refs: dict, cache_dir: Path | None = None) -> dict:
    """{(model, radius): :func:`_model_job`'s result}, from the cache where it holds one."""
    gamma = view_gamma()
    out = {}
    for r, ref in refs.items():
        if isinstance(ref, str):
            continue
        for name in models:
            path = None if cache_dir is None else _cache_path(cache_dir, name, r, ref)
            if path is not None and path.exists():
                try:
                    out[(name, r)] = pickle.loads(path.read_bytes())
                    continue
                except (OSError, pickle.UnpicklingError, EOFError):
                    pass
            out[(name, r)] = res = _model_job(name, r, ref, gamma)
            if path is not None:
                path.parent.mkdir(parents=True, exist_ok=True)
                path.write_bytes(pickle.dumps(res))
    return out


def collect(models, data_dir=None, cache_dir: Path | None = None) -> dict:
    """Every number of the family: per radius the reference image and per model its images and
    errors (module docstring)."""
    from bssrdf_ref.render.sphere import binned_curve_at

    refs = references(data_dir)
    results = model_results(models, refs, cache_dir)
    gamma = view_gamma()
    mask = ~np.isnan(gamma)
    cells = {}
    for r, ref in refs.items():
        if isinstance(ref, str):
            cells[r] = {"missing": ref}
            continue
        img_ref = np.stack([binned_curve_at(ref["edges"], v, r, gamma) for v in ref["value"]], axis=-1)
        exposure = auto_exposure(img_ref)
        areas = _areas(ref["edges"], r)
        cell = {"reference": img_ref, "exposure": exposure, "edges": ref["edges"], "value": ref["value"],
                "stderr": ref["stderr"], "models": {},
                "noise_l2_green": relative_l2(ref["value"][GREEN] + ref["stderr"][GREEN], ref["value"][GREEN], areas)}
        for name in models:
            res = results[(name, r)]
            if res["status"] != "ok":
                cell["models"][name] = {"status": res["status"], "message": res.get("message", "")}
                continue
            noise = image_rmse(res["estimate"] + res["stderr"], res["estimate"], exposure, mask)
            cell["models"][name] = {
                "status": "ok", "green": res["green"], "estimate": res["estimate"],
                "rmse": image_rmse(res["estimate"], img_ref, exposure, mask), "rmse_noise": noise,
                "rel_l2_green": relative_l2(res["green"], ref["value"][GREEN], areas),
                "estimator_seconds": res["estimator_seconds"]}
        cells[r] = cell
    return {"cells": cells, "models": list(models), "mask": mask, "gamma": gamma}


# ---- figures -----------------------------------------------------------------------------------------
def _radii(data: dict) -> list[float]:
    return [r for r, c in data["cells"].items() if "missing" not in c]


def _images_figure(data: dict, out_dir) -> Figure:
    radii, models = _radii(data), data["models"]
    ncol, nrow = 1 + len(models), max(len(radii), 1)
    fig, axes = plt.subplots(nrow, ncol, figsize=(1.9 * ncol, 2.3 * nrow + 0.7), squeeze=False)
    for ax in axes.ravel():
        ax.set_axis_off()
    for ri, r in enumerate(radii):
        c = data["cells"][r]
        axes[ri, 0].imshow(tone_map(c["reference"], c["exposure"]), interpolation="nearest")
        axes[ri, 0].set_title(f"path traced\nR = {r:g} mm", fontsize=8)
        for j, name in enumerate(models):
            ax, m = axes[ri, 1 + j], c["models"][name]
            if m["status"] != "ok":
                ax.text(0.5, 0.5, "refused", ha="center", va="center", transform=ax.transAxes, color="0.5")
                continue
            ax.imshow(tone_map(m["estimate"], c["exposure"]), interpolation="nearest")
            ax.set_title(f"{short_label(name)}\nRMSE {m['rmse']:.3f} (noise {m['rmse_noise']:.3f})", fontsize=8)
    fig.suptitle(f"A sphere of white grapefruit juice under a distant light from the top, seen {ELEVATION:g}° above "
                 "the plane across the light: the tracer and each model through the slides' estimator", fontsize=9)
    name = FIGURES[0]
    files = save_figure(fig, out_dir, name)
    caption = ("The tracer's image (left) and each model's as the slides' estimator renders it (entry points uniform "
               f"by area over the sphere, {SAMPLES} a frame, {FRAMES} frames, shared by every pixel), in the tracer's "
               "exposure. RMSE: over the sphere's pixels, of the tone-mapped sRGB values against the tracer's image "
               "(the form of the technical report's first figure); noise: the same RMSE between the estimate and the "
               "estimate plus one standard error, the part that more samples would remove. Rejection control is off "
               "here: on the sphere it lowered the estimator's figure of merit (docs/lit-sphere.md).")
    rows = {r: {n: {k: v for k, v in m.items() if k in ("status", "rmse", "rmse_noise", "rel_l2_green")}
                for n, m in data["cells"][r]["models"].items()} for r in radii}
    return Figure(name, "Lit sphere: images and RMSE", files, caption, {"rows": rows}, _notes(data))


def _profiles_figure(data: dict, out_dir) -> Figure:
    radii = _radii(data)
    fig, axes = plt.subplots(2, max(len(radii), 1), figsize=(5.0 * max(len(radii), 1) + 2.2, 6.4), squeeze=False,
                             sharex=True, gridspec_kw={"height_ratios": [2.2, 1.0]})
    fig.subplots_adjust(left=0.08, right=0.8, hspace=0.08, wspace=0.22)
    handles = {}
    for ri, r in enumerate(radii):
        c = data["cells"][r]
        deg = np.degrees(0.5 * (c["edges"][1:] + c["edges"][:-1]) / r)
        v, se = c["value"][GREEN], c["stderr"][GREEN]
        top, bottom = axes[0, ri], axes[1, ri]
        handles["path traced (±1σ)"] = top.errorbar(deg, v, yerr=se, fmt="o", ms=3, color="k", zorder=5)
        bottom.fill_between(deg, 1 - se / v, 1 + se / v, color="0.8", step="mid")
        for name in data["models"]:
            m = c["models"][name]
            if m["status"] != "ok":
                continue
            st = model_style(name, data["models"])
            (h,) = top.plot(deg, m["green"], color=st["color"], ls=st.get("ls", "-"), lw=1.3)
            bottom.plot(deg, m["green"] / v, color=st["color"], ls=st.get("ls", "-"), lw=1.3)
            handles[short_label(name)] = h
        top.set_yscale("log")
        for ax in (top, bottom):
            ax.axvline(90.0, color="0.6", ls=":", lw=0.8)
            ax.grid(True, alpha=0.25)
        bottom.axhline(1.0, color="k", lw=0.6)
        bottom.set_ylim(0.0, 2.5)
        top.set_title(f"R = {r:g} mm (R σt' = {r * _reduced_sigma_t(r, GREEN):.1f})", fontsize=9)
        bottom.set_xlabel("γ from the point facing the light (degrees; dotted: the terminator)", fontsize=8)
        if ri == 0:
            top.set_ylabel("exitance per unit irradiance", fontsize=8)
            bottom.set_ylabel("model / tracer", fontsize=8)
    fig.legend(list(handles.values()), list(handles), loc="center left", bbox_to_anchor=(0.81, 0.5), fontsize=8,
               frameon=False)
    fig.suptitle("Lit sphere of white grapefruit juice, green channel: M(γ) over annuli of 4°", fontsize=10)
    name = FIGURES[1]
    files = save_figure(fig, out_dir, name)
    caption = ("The exitance per unit area of the sphere per unit irradiance against the polar angle from the point "
               "facing the light, green channel: the tracer's bin averages (±1σ) and each model's converged value at "
               "the bin centres (the quadrature over the lit half); below, model / tracer with the tracer's ±1σ band.")
    return Figure(name, "Lit sphere: M(γ)", files, caption, {}, [])


def _reduced_sigma_t(radius: float, channel: int) -> float:
    """σt' of the run's medium of ``channel`` (for the titles)."""
    return Medium(**lit_spheres.definition(radius, CHANNELS[channel])["medium"]).sigma_t_reduced


def _notes(data: dict) -> list[str]:
    return [f"R = {r:g} mm: {c['missing']}" for r, c in data["cells"].items() if "missing" in c]


def table_rows(data: dict) -> list[dict]:
    rows = []
    for r in _radii(data):
        c = data["cells"][r]
        for name, m in c["models"].items():
            ok = m["status"] == "ok"
            rows.append({"model": name, "radius_mm": r, "status": m["status"],
                         "rmse": repr(m["rmse"]) if ok else "", "rmse_noise": repr(m["rmse_noise"]) if ok else "",
                         "rel_l2_green": repr(m["rel_l2_green"]) if ok else "",
                         "reference_noise_l2_green": repr(c["noise_l2_green"]),
                         "estimator_seconds": repr(m["estimator_seconds"]) if ok else ""})
    return rows


def _html(data: dict) -> str:
    radii = _radii(data)
    head = "".join(f"<th>R = {r:g} mm: RMSE (noise), relative L2 (green)</th>" for r in radii)
    body = []
    for name in data["models"]:
        cells = []
        for r in radii:
            m = data["cells"][r]["models"][name]
            cells.append("<td>refused</td>" if m["status"] != "ok" else
                         f"<td>{m['rmse']:.3f} ({m['rmse_noise']:.3f}), {100 * m['rel_l2_green']:.1f}%</td>")
        body.append(f"<tr><td>{html.escape(short_label(name))}</td>{''.join(cells)}</tr>")
    noise = ", ".join(f"R = {r:g} mm: {100 * data['cells'][r]['noise_l2_green']:.2f}%" for r in radii)
    return (f"<table><tr><th>model</th>{head}</tr>{''.join(body)}</table>"
            f"<p class='files'>The tracer's own noise on the relative L2 error: {html.escape(noise)}.</p>")


def lead(data: dict) -> str:
    """Which model is closest and farthest at each radius (relative L2, converged), from the data."""
    out = []
    for r in _radii(data):
        ok = {n: m for n, m in data["cells"][r]["models"].items() if m["status"] == "ok"}
        if not ok:
            continue
        best = min(ok, key=lambda n: ok[n]["rel_l2_green"])
        worst = max(ok, key=lambda n: ok[n]["rel_l2_green"])
        out.append(f"R = {r:g} mm: closest {short_label(best)} (relative L2 {100 * ok[best]['rel_l2_green']:.1f}%, "
                   f"RMSE {ok[best]['rmse']:.3f}), farthest {short_label(worst)} "
                   f"({100 * ok[worst]['rel_l2_green']:.1f}%, RMSE {ok[worst]['rmse']:.3f}).")
    return " ".join(out) or "No lit-sphere reference is stored (run python -m profiles.lit_spheres)."


def build(ev, out_dir) -> list[Figure]:
    """The two figures and ``lit-sphere.csv``; the last figure's data carry the table's HTML, the
    files and the lead."""
    out_dir = Path(out_dir)
    data = collect(list(ev.models), cache_dir=out_dir / ".cache" / "lit-sphere")
    figs = [_images_figure(data, out_dir), _profiles_figure(data, out_dir)]
    path = out_dir / "lit-sphere.csv"
    with open(path, "w", newline="", encoding="utf-8") as fh:
        w = csv.DictWriter(fh, fieldnames=CSV_COLUMNS)
        w.writeheader()
        w.writerows(table_rows(data))
    figs[-1].data = {"html": _html(data), "files": [path], "lead": lead(data), "summary": {}}
    return figs
