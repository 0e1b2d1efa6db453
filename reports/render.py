"""Rendering a lit disk (issue 9): the slides' estimator, what rejection control buys, and each
model's image against the photon tracer's.

The scene (:mod:`bssrdf_ref.render`): the half-space under a disk of collimated light of radius R
(incident power 1 per unit area inside it), the exitance M(x, y) on P x P pixel centres.

* Images: for the showcase materials, the tracer's image (answer (c), the stored
  ``profiles/data/disk-*.npz``: the pencil beam's 2D map convolved with the disk) and each model's
  image by quadrature (answer (a)), one exposure per row (the tracer's), Reinhard, sRGB; below
  them the difference maps (model - tracer luminance) / (tracer's peak luminance).
* Errors: each model's relative L2 error ||M - M_tracer|| / ||M_tracer|| over the RGB image and
  over the pixels outside the lit disk (the halo), for every material of Jensen et al. 2001's
  table at θi = 0° and 45°, on every ``subsample``-th pixel (the same pixels for both), beside
  the tracer's own noise on those pixels.
* Efficiency: the estimator's relative L2 error against (a) per second of work with and without
  rejection control (frames alternated in one process; the machine is shared, so the times are
  ratios' material, not benchmarks), the acceptance rate, and the ratio of the figures of merit
  FOM = ||M||² / (Σ SE² · t) over a sweep of reduced albedo α' and R σtr.
* Numbers (``render-numbers.md``): unbiasedness z-scores against (a), the image power against
  the model's total times πR² and the share that leaves the frame, pairs per second.

Model images, and the measurements (the error-per-second runs, the unbiasedness runs), are cached
in ``<out>/.cache/render/<hash of the model sources>/``, so only the first build after a change of
the library computes them (about 55 CPU seconds, measured one job after another: photon beam
diffusion's images at 45°, 31 s, the other images 2 s, the measurements 21 s), in one pool of
forked workers, longest first; delete the directory to measure again.
"""

from __future__ import annotations

import hashlib
import json
import math
import pickle
import shutil
from dataclasses import dataclass, field, replace
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.colors import LogNorm  # noqa: E402

from bssrdf_ref import Medium  # noqa: E402
from bssrdf_ref.materials import CHANNELS  # noqa: E402
from bssrdf_ref.models import get_model  # noqa: E402
from bssrdf_ref.render import Frame, Light, exitance, exitance_image, expected_power, render  # noqa: E402
from bssrdf_ref.render.efficiency import efficiency  # noqa: E402
from bssrdf_ref.render.image import auto_exposure, luminance, tone_map  # noqa: E402
from profiles.disk_images import MATERIALS, STUDY, DiskStudy, load_disk_image, trace_disk_reference  # noqa: E402

from bssrdf_ref.numtext import signed as signed_text  # noqa: E402

from .common import Figure, _code_hash, _plugin_hash, fmt_pct, save_figure, short_label  # noqa: E402
from .isolated import run_isolated  # noqa: E402

__all__ = ["Config", "FULL", "QUICK", "FIGURES", "METRICS", "config_for", "disk_references", "model_images", "image_errors",
           "efficiency_data", "unbiasedness", "lead_text", "build"]

FIGURES = ("render-images", "render-errors", "render-efficiency")
#: the medium of the unbiasedness checks (η = 1.3, so that the sky's directions change T12)
UNBIAS_MEDIUM = Medium(1.0, 0.1, eta=1.3)


@dataclass(frozen=True)
class Config:
    """Sizes of the render section (FULL for ``make reports``, QUICK for fresh small reports)."""

    study: DiskStudy = STUDY
    materials: tuple = MATERIALS
    showcase: tuple = (("marble", 45.0), ("skin1", 45.0), ("ketchup", 45.0))
    subsample: int = 3
    curves: tuple = (("marble", "g", 45.0), ("skin1", "b", 45.0))  # error per second, on the study's scene
    curve_model: str = "directional-dipole"
    curve_samples: int = 256
    curve_frames: int = 24
    sweep_models: tuple = ("standard-dipole", "better-dipole", "directional-dipole")
    sweep_albedos: tuple = (0.99, 0.9, 0.5)
    sweep_r_sigma_tr: tuple = (0.5, 2.0, 8.0)
    sweep_pixels: int = 32
    sweep_samples: int = 256
    sweep_frames: int = 16
    unbias_models: tuple = ("standard-dipole", "directional-dipole")
    unbias_lights: tuple = (Light("disk", 1.0, 45.0), Light("sky", 1.0))
    unbias_frames: int = 160
    unbias_samples: int = 48
    unbias_pixels: int = 10
    seed: int = 20260901
    fresh_photons: int | None = None


FULL = Config()
QUICK = Config(study=replace(STUDY, pixels=12, photons=20_000), materials=("skin1",), showcase=(("skin1", 45.0),),
               subsample=1, curves=(("skin1", "b", 45.0),), curve_samples=64, curve_frames=6,
               sweep_models=("standard-dipole",), sweep_albedos=(0.9, 0.5), sweep_r_sigma_tr=(0.5, 4.0),
               sweep_pixels=10, sweep_samples=32, sweep_frames=6, unbias_models=("standard-dipole",),
               unbias_lights=(Light("disk", 1.0, 45.0),), unbias_frames=48, unbias_samples=16, unbias_pixels=6)


def config_for(refs) -> Config:
    """QUICK (tracing small fresh disk images) for a fresh report, else FULL (stored images)."""
    if refs.fresh:
        return replace(QUICK, study=replace(QUICK.study, photons=refs.fresh_photons or QUICK.study.photons))
    return FULL


# ---- answer (c): the tracer's images --------------------------------------------------------------
def disk_references(refs, cfg: Config) -> tuple[dict, list[str]]:
    """{(material, θ): DiskReference} for the study, stored (``refs.data_dir``) or fresh, and notes."""
    out, notes = {}, []
    for m in cfg.materials:
        for t in cfg.study.thetas:
            if refs.fresh:
                out[(m, t)] = trace_disk_reference(m, t, cfg.study)
                continue
            try:
                out[(m, t)] = load_disk_image(m, t, refs.data_dir, cfg.study)
            except ValueError as exc:
                notes.append(str(exc).splitlines()[0])
    return out, notes


# ---- answer (a): the models' images, cached ---------------------------------------------------------
def _pixels(cfg: Config, full: bool):
    X, Y = cfg.study.frame.grid()
    if full or cfg.subsample == 1:
        return X, Y
    s = cfg.subsample
    return X[s // 2::s, s // 2::s], Y[s // 2::s, s // 2::s]


def _image_job(model_name: str, material: str, theta: float, cfg: Config, full: bool):
    model = get_model(model_name)
    X, Y = _pixels(cfg, full)
    light = cfg.study.light(theta)
    return np.stack([exitance(model, Medium.from_material(material, ch), light, X, Y, fast=True)
                     for ch in CHANNELS], axis=-1)


def _this_source() -> str:
    return hashlib.sha256(Path(__file__).read_bytes()).hexdigest()[:16]


def _cache_file(cache_dir: Path, key: tuple, cfg: Config, full: bool) -> Path:
    """``cache_dir/<hash of the model sources>/<hash of the image's inputs and of this module>.npy``."""
    doc = json.dumps([_plugin_hash(key[0]), list(key), cfg.study.as_dict(), cfg.subsample, full, _this_source()],
                     sort_keys=True)
    return cache_dir / _code_hash() / f"{hashlib.sha256(doc.encode()).hexdigest()[:24]}.npy"


def _prune_cache(cache_dir: Path) -> None:
    """Remove the cached images of other model sources than the current ones."""
    if cache_dir.is_dir():
        for d in cache_dir.iterdir():
            if d.is_dir() and d.name != _code_hash():
                shutil.rmtree(d, ignore_errors=True)
            elif d.suffix == ".npy":
                d.unlink(missing_ok=True)


def _cached_images(keys, cfg: Config, cache_dir: Path | None, full: bool) -> tuple[dict, dict]:
    """({key: cached image}, {key: job computing it}) for the (model, material, θ) ``keys``."""
    out, jobs = {}, {}
    for key in keys:
        path = None if cache_dir is None else _cache_file(cache_dir, key, cfg, full)
        if path is not None and path.exists():
            try:
                out[key] = np.load(path)
                continue
            except (OSError, ValueError):
                pass
        jobs[key] = (lambda k=key: _image_job(*k, cfg, full))
    return out, jobs


def _image_outcome(key, res, cfg: Config, cache_dir: Path | None, full: bool):
    """The image of a finished job (cached), or its error string."""
    if res.status != "ok":
        return f"{res.status}: {res.message.splitlines()[0] if res.message else ''}"
    if cache_dir is not None:
        path = _cache_file(cache_dir, key, cfg, full)
        path.parent.mkdir(parents=True, exist_ok=True)
        np.save(path, res.value)
    return res.value


def model_images(keys, cfg: Config, cache_dir: Path | None, full: bool = False, workers=None,
                 timeout: float = 300.0) -> dict:
    """{(model, material, θ): P' x P' x 3 image or an error string}; P' = P/subsample unless ``full``."""
    out, jobs = _cached_images(keys, cfg, cache_dir, full)
    for key, res in run_isolated(jobs, workers=workers, timeout=timeout).items():
        out[key] = _image_outcome(key, res, cfg, cache_dir, full)
    return out


def _subsampled(img, cfg: Config):
    """The pixels of the ``subsample`` grid (:func:`_pixels`) of a full image (an error string as it is)."""
    if not isinstance(img, np.ndarray) or cfg.subsample == 1:
        return img
    s = cfg.subsample
    return img[s // 2::s, s // 2::s]


#: seconds a measurement job (error per second, unbiasedness) may take; a model image job has 300
MEASURE_TIMEOUT = 1500.0


def _work_order(key) -> tuple:
    """Longest jobs first, so that the last to finish is a short one: the measurements, then the
    directional models' full images, the other full images, the subsampled ones."""
    kind, k = key
    if kind == "measure":
        return (0,)
    return (1 if kind == "full" else 2, 0 if get_model(k[0]).directional else 1)


def images_and_measurements(keys, show, cfg: Config, cache_dir: Path | None, workers=None) -> tuple[dict, dict, tuple]:
    """(subsampled images of ``keys``, full images of ``show``, (efficiency_data, unbiasedness)),
    the images and measurements not cached computed in one pool of forked workers, longest first.

    A showcase image's subsampled pixels are taken from its full image, which holds the same pixel
    centres (they agree with a separate subsampled computation to the quadrature's accuracy)."""
    full_keys = list(show) if cfg.subsample != 1 else []
    full_set = set(full_keys)
    full, full_jobs = _cached_images(full_keys, cfg, cache_dir, True)
    sub, sub_jobs = _cached_images([k for k in keys if k not in full_set], cfg, cache_dir, False)
    measured = _read_measured(cfg, cache_dir)
    jobs = {("full", k): fn for k, fn in full_jobs.items()}
    jobs.update({("sub", k): fn for k, fn in sub_jobs.items()})
    if measured is None:
        jobs.update({("measure", k): fn for k, fn in _measure_jobs(cfg).items()})
    order = sorted(jobs, key=_work_order)
    timeouts = {k: MEASURE_TIMEOUT for k in jobs if k[0] == "measure"}
    done = {}
    for (kind, k), res in run_isolated({k: jobs[k] for k in order}, workers=workers, timeout=300.0,
                                       timeouts=timeouts).items():
        if kind == "measure":
            if res.status != "ok":
                raise RuntimeError(f"render measurement {k} {res.status}: {res.message}")
            done[k] = res.value
        else:
            (full if kind == "full" else sub)[k] = _image_outcome(k, res, cfg, cache_dir, kind == "full")
    if measured is None:
        measured = _assemble_measured(cfg, done)
        _write_measured(cfg, cache_dir, measured)
    for k in full_keys:
        if k in keys:
            sub[k] = _subsampled(full[k], cfg)
    return sub, (full if full_keys else sub), measured


def _rel_l2(a, b, mask=None):
    if mask is not None:
        a, b = a[mask], b[mask]
    nb = float(np.linalg.norm(b))
    return float(np.linalg.norm(a - b) / nb) if nb > 0 else float("nan")


METRICS = (("image", "whole image"), ("halo", "halo (outside the disk)"),
           ("shape", "shape (each channel scaled to fit)"))


def _shape_l2(img, ref):
    """Relative L2 error after the least-squares scale of each channel: the error of the image's
    shape (where the light goes), with its brightness (the model's total) taken out."""
    k = (img * ref).sum((0, 1)) / np.maximum((img * img).sum((0, 1)), 1e-300)
    return _rel_l2(img * k, ref)


def image_errors(disk_refs: dict, images: dict, cfg: Config, models) -> dict:
    """{(material, θ): {"models": {model: (L2, halo L2, shape L2)}, "noise": (L2, halo L2, L2)}} on the
    subsampled pixels (:data:`METRICS`)."""
    X, Y = _pixels(cfg, False)
    s = cfg.subsample
    sel = (slice(s // 2, None, s), slice(s // 2, None, s)) if s > 1 else (slice(None), slice(None))
    halo = np.broadcast_to((np.hypot(X, Y) > cfg.study.radius)[..., None], X.shape + (3,))
    out = {}
    for (mat, t), ref in disk_refs.items():
        c, se = ref.image[sel], ref.stderr[sel]
        noise = (float(np.linalg.norm(se) / np.linalg.norm(c)), float(np.linalg.norm(se[halo]) / np.linalg.norm(c[halo])),
                 float(np.linalg.norm(se) / np.linalg.norm(c)))
        d = {"models": {}, "noise": noise, "status": {}}
        for m in models:
            img = images.get((m, mat, t))
            if not isinstance(img, np.ndarray):
                d["status"][m] = img or "missing"
                continue
            d["status"][m] = "ok"
            d["models"][m] = (_rel_l2(img, c), _rel_l2(img, c, halo), _shape_l2(img, c))
        out[(mat, t)] = d
    return out


# ---- (b) against (a): unbiasedness and power ----------------------------------------------------------
def unbiasedness(cfg: Config) -> list[dict]:
    """z-scores of the estimator's mean over frames against the quadrature image (image sum, the
    centre, a rim and an outside pixel), with and without rejection control, and the power balance."""
    medium = UNBIAS_MEDIUM
    frame = Frame(2.5, cfg.unbias_pixels)
    P = cfg.unbias_pixels
    c = P // 2
    pix = {"centre": (c, c), "rim": (c, min(P - 1, int(P * 0.8))), "outside": (c, P - 1)}
    rows = []
    for name in cfg.unbias_models:
        model = get_model(name)
        for light in cfg.unbias_lights:
            ref = exitance_image(model, medium, light, frame)
            want = expected_power(model, medium, light)
            for rc in (True, False):
                seed = cfg.seed + len(rows)  # every row its own samples: independent z-scores
                run = render(model, medium, light, frame, cfg.unbias_samples, cfg.unbias_frames, rc, seed)
                sums = run.frame_sums
                z = {"sum": float((sums.mean() - ref.sum()) / (sums.std(ddof=1) / math.sqrt(run.frames)))}
                z.update({k: float((run.image[p] - ref[p]) / run.stderr[p]) for k, p in pix.items()})
                rows.append({"model": name, "light": light.describe(), "rejection_control": rc, "z": z,
                             "largest_frame": float(sums.max() / sums.mean()),
                             "frames": run.frames, "samples": run.samples, "acceptance": run.acceptance,
                             "power_estimator": float(run.image.sum() * frame.pixel_area),
                             "power_quadrature": float(ref.sum() * frame.pixel_area), "power_expected": want,
                             "left_frame": 1.0 - float(ref.sum() * frame.pixel_area) / want,
                             "pairs_per_second": run.pairs_per_second})
    return rows


def _efficiency_curve(cfg: Config, mat: str, ch: str, t: float) -> dict:
    """The error-per-second curves of one curve scene (with and without rejection control)."""
    medium = Medium.from_material(mat, ch)
    light = cfg.study.light(t)
    c = efficiency(get_model(cfg.curve_model), medium, light, cfg.study.frame, cfg.curve_samples, cfg.curve_frames,
                   cfg.seed)
    return {"curves": c, "r_sigma_tr": light.radius * medium.sigma_tr, "albedo": medium.albedo_reduced}


def _efficiency_sweep(cfg: Config, name: str) -> dict:
    """{(model, α', Rσtr): FOM ratio, acceptance, speed ratio} of one model over the sweep."""
    m = get_model(name)
    sweep = {}
    for a in cfg.sweep_albedos:
        medium = Medium(a, 1.0 - a)  # σt' = 1: lengths in mean free paths
        for rs in cfg.sweep_r_sigma_tr:
            R = rs / medium.sigma_tr
            c = efficiency(m, medium, Light("disk", R, 0.0), Frame(2.0 * R, cfg.sweep_pixels), cfg.sweep_samples,
                           cfg.sweep_frames, cfg.seed)
            sweep[(name, a, rs)] = {"fom_ratio": c[True].fom / c[False].fom, "acceptance": c[True].acceptance,
                                    "speed_ratio": c[True].pairs_per_second / c[False].pairs_per_second}
    return sweep


def _measure_jobs(cfg: Config) -> dict:
    """The measurements of :func:`efficiency_data` and :func:`unbiasedness` as independent jobs
    (each with its own seeds, so any split gives the numbers of one serial run)."""
    jobs = {("curve", c): (lambda c=c: _efficiency_curve(cfg, *c)) for c in cfg.curves}
    jobs.update({("sweep", n): (lambda n=n: _efficiency_sweep(cfg, n)) for n in cfg.sweep_models})
    jobs[("unbiasedness",)] = lambda: unbiasedness(cfg)
    return jobs


def _assemble_measured(cfg: Config, done: dict) -> tuple[dict, list]:
    """(efficiency_data, unbiasedness) from the values of :func:`_measure_jobs`, in ``cfg``'s order."""
    curves = {c: done[("curve", c)] for c in cfg.curves}
    sweep = {k: v for n in cfg.sweep_models for k, v in done[("sweep", n)].items()}
    return {"curves": curves, "sweep": sweep}, done[("unbiasedness",)]


def efficiency_data(cfg: Config) -> dict:
    """Error-per-second curves of the curve scenes and the FOM-ratio sweep."""
    jobs = {k: fn for k, fn in _measure_jobs(cfg).items() if k[0] != "unbiasedness"}
    done = {k: fn() for k, fn in jobs.items()}
    return _assemble_measured(cfg, {**done, ("unbiasedness",): None})[0]


def lead_text(eff: dict, cfg: Config) -> str:
    """One line on what rejection control buys and where it stops paying, from the sweep."""
    sw = eff["sweep"]
    if not sw:
        return ""
    (bm, ba, br), bv = max(sw.items(), key=lambda kv: kv[1]["fom_ratio"])
    text = (f"Rejection control (keep a pixel-sample pair with probability exp(-σtr|xo - xi|), slide 19) buys up to "
            f"{bv['fom_ratio']:.1f}x in error per second ({short_label(bm)}, α' = {ba:g}, Rσtr = {br:g}: "
            f"{100 * bv['acceptance']:.0f}% of the pairs kept); median {np.median([v['fom_ratio'] for v in sw.values()]):.2f}x "
            "over the sweep")
    losing = sorted({(a, rs) for (_, a, rs), v in sw.items() if v["fom_ratio"] < 1.0}, key=lambda c: (-c[0], c[1]))
    if losing:
        cells = ", ".join(f"({a:g}, {rs:g})" for a, rs in losing)
        text += (f"; it stops paying (FOM ratio < 1 for some model) at (α', Rσtr) = {cells}: at small Rσtr most pairs "
                 "are kept and little time is saved, and at low albedo (a diffusion length is then about a mean free path) "
                 "the disk spans little more than the dipoles' smooth core, so without it the estimator has little "
                 "variance and the roulette's own dominates")
    return text + "."


# ---- figures ------------------------------------------------------------------------------------------
def _draw_images(disk_refs, full_images, cfg, out_dir, models) -> Figure:
    cols = ["tracer"] + list(models)
    rows = [s for s in cfg.showcase if s in disk_refs]
    fig, axes = plt.subplots(2 * max(1, len(rows)), len(cols), figsize=(1.9 * len(cols), 3.9 * max(1, len(rows))),
                             layout="constrained", squeeze=False)
    W = cfg.study.extent
    ext = (-W, W, -W, W)
    data, notes, im = {}, [], None
    for r, (mat, t) in enumerate(rows):
        ref = disk_refs[(mat, t)].image
        expo = auto_exposure(ref)
        lum_ref = luminance(ref)
        peak = float(lum_ref.max())
        data[(mat, t)] = {"tracer": ref, "models": {}, "exposure": expo}
        for k, col in enumerate(cols):
            ax_i, ax_d = axes[2 * r, k], axes[2 * r + 1, k]
            for ax in (ax_i, ax_d):
                ax.set_xticks([]), ax.set_yticks([])
            img = ref if col == "tracer" else full_images.get((col, mat, t))
            if not isinstance(img, np.ndarray):
                ax_i.text(0.5, 0.5, str(img or "n/a")[:20], ha="center", va="center", transform=ax_i.transAxes,
                          fontsize=7)
                notes.append(f"{col} on {mat} at {t:g}°: {img}")
                continue
            ax_i.imshow(tone_map(img, expo), origin="lower", extent=ext, interpolation="nearest")
            if r == 0:
                ax_i.set_title("path traced (c)" if col == "tracer" else short_label(col), fontsize=9)
            if col == "tracer":
                ax_i.set_ylabel(f"{mat}, θi = {t:g}°\ny (mm)", fontsize=8)
                ax_d.set_ylabel("(model - tracer) /\ntracer peak", fontsize=7.5)
                ax_d.text(0.5, 0.5, f"exposure {expo:.3g}\nR = {cfg.study.radius:g} mm", ha="center", va="center",
                          transform=ax_d.transAxes, fontsize=7.5)
                continue
            data[(mat, t)]["models"][col] = img
            diff = (luminance(img) - lum_ref) / peak
            im = ax_d.imshow(diff, origin="lower", extent=ext, cmap="RdBu_r", vmin=-0.3, vmax=0.3,
                             interpolation="nearest")
            ax_d.text(0.03, 0.04, f"L2 {fmt_pct(_rel_l2(img, ref))}", transform=ax_d.transAxes, fontsize=6.5,
                      color="black", bbox=dict(fc="white", ec="none", alpha=0.7, pad=1))
    if im is not None:
        cb = fig.colorbar(im, ax=axes[1::2, :].ravel().tolist(), shrink=0.6, pad=0.01)
        cb.set_label("luminance difference / tracer's peak", fontsize=8)
    fig.suptitle(f"A disk of collimated light (R = {cfg.study.radius:g} mm) on the Jensen et al. 2001 materials: "
                 f"exitance M(x, y) on [-{W:g}, {W:g}]² mm, {cfg.study.pixels}² pixels; photon tracer against each "
                 "model's quadrature image (one exposure per row, Reinhard, sRGB); x > 0 is the forward side",
                 fontsize=9.5)
    name = "render-images"
    files = save_figure(fig, out_dir, name)
    caption = (f"Top of each pair: the tracer's image (answer (c): the pencil beam's 2D map, {cfg.study.photons:,d} "
               "photons per channel, convolved with the disk, bins of at most a mean free path / 16: the bins the "
               "rim cuts are split by area, which moves the image by 0.2-0.7% in L2, below its own noise) and each "
               "model's image by quadrature (answer (a)), all with the tracer's exposure. Bottom: the luminance "
               "difference over the tracer's peak, ±30%; 'L2' is the relative L2 error of the RGB image.")
    return Figure(name, "Rendering: images of a lit disk", files, caption, data, notes)


def _draw_errors(errs, cfg, out_dir, models) -> Figure:
    thetas = list(cfg.study.thetas)
    mats = [m for m in cfg.materials if any((m, t) in errs for t in thetas)]
    fig, axes = plt.subplots(len(thetas), len(METRICS), figsize=(4.4 * len(METRICS), (0.4 * len(mats) + 1.6) * len(thetas)),
                             layout="constrained", squeeze=False)
    norm = LogNorm(0.005, 1.0)
    im = None
    for j, t in enumerate(thetas):
        for k, (_, what) in enumerate(METRICS):
            ax = axes[j, k]
            arr = np.full((len(mats), len(models) + 1), np.nan)
            for i, m in enumerate(mats):
                e = errs.get((m, t))
                if e is None:
                    continue
                arr[i, -1] = e["noise"][k]
                for c, mn in enumerate(models):
                    if mn in e["models"]:
                        arr[i, c] = e["models"][mn][k]
            im = ax.imshow(np.ma.masked_invalid(arr), cmap="viridis_r", norm=norm, aspect="auto")
            for i in range(arr.shape[0]):
                for c in range(arr.shape[1]):
                    v = arr[i, c]
                    ax.text(c, i, "n/a" if not np.isfinite(v) else f"{100 * v:.1f}" if v < 0.1 else f"{100 * v:.0f}",
                            ha="center", va="center", fontsize=6.5,
                            color="white" if np.isfinite(v) and v > 0.1 else "black")
            ax.set_xticks(range(arr.shape[1]), [short_label(m) for m in models] + ["tracer noise"], rotation=45,
                          ha="right", fontsize=7.5)
            ax.set_yticks(range(len(mats)), mats if k == 0 else [""] * len(mats), fontsize=8)
            ax.set_title(f"θi = {t:g}°: {what}", fontsize=9)
    cb = fig.colorbar(im, ax=axes.ravel().tolist(), shrink=0.8, pad=0.01)
    cb.set_label("relative L2 error against the tracer (cell text in %)", fontsize=8)
    fig.suptitle("Each model's image error against the photon tracer, per Jensen et al. 2001 material (RGB pooled); "
                 f"disk R = {cfg.study.radius:g} mm, frame [-{cfg.study.extent:g}, {cfg.study.extent:g}]² mm", fontsize=9.5)
    name = "render-errors"
    files = save_figure(fig, out_dir, name)
    _write_error_table(errs, models, out_dir / "render-errors.csv", out_dir / "render-errors.md")
    n = len(range(cfg.subsample // 2, cfg.study.pixels, cfg.subsample))
    caption = (f"||M_model - M_tracer|| / ||M_tracer|| over the RGB image, over the pixels outside the lit disk, and "
               "after scaling each of the model's channels by the least-squares factor (the shape of the glow, its "
               f"brightness taken out); on one pixel in {cfg.subsample} along each axis ({n}² of {cfg.study.pixels}², "
               "the same pixels for model and tracer). The last column is the tracer's own standard error on those "
               "pixels (an upper bound), the floor below which a model's error is not resolved. Models by quadrature "
               "(fast orders, ~1e-6 relative).")
    side = ("<p>The table as <a href='render-errors.md'>Markdown</a> and <a href='render-errors.csv'>CSV</a>.</p>"
            + _best_models_html(errs))
    return Figure(name, "Rendering: image errors per material", files, caption, errs, [], side)


def _best_models_html(errs) -> str:
    """Per angle and metric, how often each model has the lowest error, and how often the
    directional dipole beats the three diffusion models (the slides' claim)."""
    import html

    diffusion = ("standard-dipole", "better-dipole", "quantized-diffusion")
    rows = []
    for t in sorted({t for _, t in errs}):
        for k, (_, what) in enumerate(METRICS):
            wins, dd, n = {}, 0, 0
            for (mat, tt), e in errs.items():
                em = e["models"]
                if tt != t or not em:
                    continue
                n += 1
                best = min(em, key=lambda m: em[m][k])
                wins[best] = wins.get(best, 0) + 1
                if "directional-dipole" in em and all(d in em for d in diffusion):
                    dd += em["directional-dipole"][k] < min(em[d][k] for d in diffusion)
            txt = ", ".join(f"{html.escape(short_label(m))} {c}" for m, c in sorted(wins.items(), key=lambda kv: -kv[1]))
            rows.append(f"<li>θi = {t:g}°, {html.escape(what)}: lowest for {txt}; the directional dipole beats the "
                        f"three diffusion models on {dd} of {n}</li>")
    return "<ul>" + "".join(rows) + "</ul>"


def _write_error_table(errs, models, csv_path: Path, md_path: Path) -> None:
    keys = [k for k, _ in METRICS]
    head = ["material", "theta_i"] + [f"{m} {w}" for m in models for w in keys] + [f"tracer noise {w}" for w in keys]
    lines, md = [",".join(head)], ["| material | θi | " + " | ".join(short_label(m) for m in models)
                                   + " | tracer noise |", "|---|---|" + "---|" * (len(models) + 1)]
    nan = (float("nan"),) * len(keys)
    for (mat, t), e in sorted(errs.items(), key=lambda kv: (kv[0][1], kv[0][0])):
        vals = [e["models"].get(m, nan) for m in models] + [e["noise"]]
        lines.append(",".join([mat, f"{t:g}"] + [f"{v:.5f}" for p in vals for v in p]))
        md.append(f"| {mat} | {t:g}° | " + " | ".join(" / ".join(fmt_pct(v) for v in p) for p in vals) + " |")
    csv_path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    md_path.write_text("# Image error against the photon tracer: " + " / ".join(w for _, w in METRICS) + "\n\n"
                       + "\n".join(md) + "\n", encoding="utf-8")


def _draw_efficiency(eff, cfg, out_dir) -> Figure:
    n_sweep = len(cfg.sweep_models)
    fig = plt.figure(figsize=(5.0 + 3.3 * n_sweep, 4.2), layout="constrained")
    gs = fig.add_gridspec(1, 1 + n_sweep, width_ratios=[1.6] + [1.0] * n_sweep)
    ax = fig.add_subplot(gs[0, 0])
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for i, ((mat, ch, t), d) in enumerate(eff["curves"].items()):
        for rc, ls in ((True, "-"), (False, "--")):
            c = d["curves"][rc]
            lbl = (f"{mat} {ch}, Rσtr = {d['r_sigma_tr']:.2g}: RC {'on' if rc else 'off'}"
                   + (f" (accept {100 * c.acceptance:.0f}%)" if rc else ""))
            ax.loglog(c.seconds, c.error, ls=ls, color=colours[i % len(colours)], marker="o" if rc else None, ms=2.5,
                      label=lbl)
        ratio = d["curves"][True].fom / d["curves"][False].fom
        ax.text(0.02, 0.04 + 0.07 * i, f"{mat} {ch}: FOM on/off = {ratio:.2f}", transform=ax.transAxes, fontsize=7.5,
                color=colours[i % len(colours)])
    ax.set_xlabel("seconds of work (cumulative over frames)")
    ax.set_ylabel("relative L2 error against the quadrature image")
    ax.set_title(f"{short_label(cfg.curve_model)}, N = {cfg.curve_samples} samples per frame, "
                 f"{cfg.study.pixels}² pixels", fontsize=9)
    ax.legend(fontsize=7, loc="upper right")
    ax.grid(True, which="both", alpha=0.3)
    im = None
    for k, name in enumerate(cfg.sweep_models):
        axs = fig.add_subplot(gs[0, 1 + k])
        arr = np.array([[eff["sweep"][(name, a, rs)]["fom_ratio"] for rs in cfg.sweep_r_sigma_tr]
                        for a in cfg.sweep_albedos])
        acc = np.array([[eff["sweep"][(name, a, rs)]["acceptance"] for rs in cfg.sweep_r_sigma_tr]
                        for a in cfg.sweep_albedos])
        im = axs.imshow(arr, cmap="RdBu", norm=LogNorm(0.1, 10.0), aspect="auto")
        for i in range(arr.shape[0]):
            for j in range(arr.shape[1]):
                far = abs(math.log10(arr[i, j])) > 0.6
                axs.text(j, i, f"{arr[i, j]:.2f}\n{100 * acc[i, j]:.0f}%", ha="center", va="center", fontsize=7.5,
                         color="white" if far else "black")
        axs.set_xticks(range(len(cfg.sweep_r_sigma_tr)), [f"{v:g}" for v in cfg.sweep_r_sigma_tr])
        axs.set_yticks(range(len(cfg.sweep_albedos)), [f"{v:g}" for v in cfg.sweep_albedos] if k == 0 else [""] *
                       len(cfg.sweep_albedos))
        axs.set_xlabel("R σtr")
        if k == 0:
            axs.set_ylabel("α' (σt' = 1)")
        axs.set_title(f"{short_label(name)}: FOM on/off\n(acceptance)", fontsize=9)
    if im is not None:
        fig.colorbar(im, ax=fig.axes[1:], shrink=0.8, pad=0.01).set_label("FOM with / without rejection control")
    fig.suptitle("What rejection control buys: error against the model's own quadrature image per second of work",
                 fontsize=10)
    name = "render-efficiency"
    files = save_figure(fig, out_dir, name)
    caption = ("Left: the slides' estimator with rejection control (solid) and without (dashed), frames alternated "
               "in one process on a shared 2-core machine, relative L2 error of the running mean against answer (a) "
               "after each frame. Right: FOM = ||M||² / (Σ per-pixel variance × seconds), ratio with / without, over "
               f"reduced albedo α' and R σtr (collimated disk at normal incidence, frame [-2R, 2R]², "
               f"{cfg.sweep_pixels}² pixels, N = {cfg.sweep_samples}, {cfg.sweep_frames} frames each); blue: "
               "rejection control pays. Timings are noisy at the 10-20% level.")
    return Figure(name, "Rendering: error per second with and without rejection control", files, caption, eff, [])


def _numbers_markdown(unb: list, eff: dict, errs: dict, cfg: Config) -> str:
    L = ["# Rendering a lit disk: the measured numbers", "",
         "## The estimator against the quadrature image (answers (b) and (a))", "",
         f"σs = 1, σa = 0.1, η = 1.3, frame [-2.5, 2.5]², {cfg.unbias_pixels}² pixels, {cfg.unbias_frames} frames "
         f"of N = {cfg.unbias_samples} samples each; z = (mean - quadrature) / (standard error from the frames' "
         "spread); 'largest frame' is the largest frame's image sum over the mean, a check for heavy tails, which make "
         "the frames' spread underestimate the error (at η = 1 the directional dipole under the sky has one: its "
         "refracted ray can graze the surface and Rd then grows like 1/ρ² near the entry point; at η = 1.3 the "
         "refracted ray stays within 50° of the normal).",
         "", "| model | light | RC | z sum | z centre | z rim | z outside | largest frame | acceptance | power (b) | "
         "power (a) | total × πR² | left the frame | pairs/s |", "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in unb:
        z = r["z"]
        L.append(f"| {r['model']} | {r['light']} | {'on' if r['rejection_control'] else 'off'} | {signed_text(z['sum'], 2)} | "
                 f"{signed_text(z['centre'], 2)} | {signed_text(z['rim'], 2)} | {signed_text(z['outside'], 2)} | {r['largest_frame']:.2f} | "
                 f"{100 * r['acceptance']:.1f}% | "
                 f"{r['power_estimator']:.5f} | {r['power_quadrature']:.5f} | {r['power_expected']:.5f} | "
                 f"{fmt_pct(r['left_frame'])} | {r['pairs_per_second']:.3g} |")
    L += ["", "## Error per second (left panel of render-efficiency)", "",
          "| scene | R σtr | α' | acceptance | pairs/s on | pairs/s off | FOM on/off | final error on | off |",
          "|---|---|---|---|---|---|---|---|---|"]
    for (mat, ch, t), d in eff["curves"].items():
        on, off = d["curves"][True], d["curves"][False]
        L.append(f"| {mat} {ch} θi = {t:g}° | {d['r_sigma_tr']:.3g} | {d['albedo']:.4f} | {100 * on.acceptance:.1f}% | "
                 f"{on.pairs_per_second:.3g} | {off.pairs_per_second:.3g} | {on.fom / off.fom:.2f} | "
                 f"{fmt_pct(on.error[-1], 2)} | {fmt_pct(off.error[-1], 2)} |")
    L += ["", "| model | α' | R σtr | acceptance | speed on/off | FOM on/off |", "|---|---|---|---|---|---|"]
    for (name, a, rs), v in eff["sweep"].items():
        L.append(f"| {name} | {a:g} | {rs:g} | {100 * v['acceptance']:.1f}% | {v['speed_ratio']:.2f} | "
                 f"{v['fom_ratio']:.2f} |")
    L += ["", "## Power of the tracer's images (answer (c))", "",
          "Σ M ΔA over the frame against the tracer's total × πR² (per channel r, g, b): the share outside the frame.",
          "", "| material | θi | left the frame (r, g, b) |", "|---|---|---|"]
    for (mat, t), e in sorted(errs.items(), key=lambda kv: (kv[0][1], kv[0][0])):
        L.append(f"| {mat} | {t:g}° | " + ", ".join(fmt_pct(v) for v in e.get("left_frame", [])) + " |")
    return "\n".join(L) + "\n"


def _numbers_html(unb: list, eff: dict) -> str:
    import html

    rows = "".join(f"<tr><td>{html.escape(short_label(r['model']))}</td><td>{html.escape(r['light'])}</td>"
                   f"<td>{'on' if r['rejection_control'] else 'off'}</td><td>{signed_text(r['z']['sum'], 2)}</td>"
                   f"<td>{max(abs(v) for v in r['z'].values()):.2f}</td><td>{fmt_pct(r['left_frame'])}</td></tr>"
                   for r in unb)
    return ("<p><b>Unbiased:</b> the estimator's mean over frames against the quadrature image (z of the image sum; "
            "largest |z| of the sum and three pixels; the share of the power πR² × total outside the frame).</p>"
            "<table class='summary'><tr><th>model</th><th>light</th><th>RC</th><th>z sum</th><th>max |z|</th>"
            f"<th>left frame</th></tr>{rows}</table>"
            "<p>All the measured numbers (acceptance, pairs per second, the sweep, the tracer images' power): "
            "<a href='render-numbers.md'>render-numbers.md</a>.</p>")


def _measured_path(cfg: Config, cache_dir: Path | None) -> Path | None:
    if cache_dir is None:
        return None
    key = hashlib.sha256((repr(replace(cfg, fresh_photons=None)) + _this_source()).encode()).hexdigest()[:24]
    return cache_dir / _code_hash() / f"measured-{key}.pkl"


def _read_measured(cfg: Config, cache_dir: Path | None):
    """(efficiency_data, unbiasedness) of ``cfg`` as cached for the current model sources, or None
    (the timings are those of the build that measured them)."""
    path = _measured_path(cfg, cache_dir)
    if path is not None and path.exists():
        try:
            with open(path, "rb") as fh:
                return pickle.load(fh)
        except (OSError, pickle.UnpicklingError, EOFError, AttributeError):
            pass
    return None


def _write_measured(cfg: Config, cache_dir: Path | None, measured) -> None:
    path = _measured_path(cfg, cache_dir)
    if path is not None:
        path.parent.mkdir(parents=True, exist_ok=True)
        with open(path, "wb") as fh:
            pickle.dump(measured, fh)


def build(ev, out_dir) -> list[Figure]:
    """The render section's figures; writes ``render-numbers.md`` beside them."""
    out_dir = Path(out_dir)
    cfg = config_for(ev.refs)
    cache = out_dir / ".cache" / "render"
    _prune_cache(cache)
    models = tuple(ev.models)
    disk_refs, notes = disk_references(ev.refs, cfg)
    keys = [(m, mat, t) for (mat, t) in disk_refs for m in models]
    show = [(m, mat, t) for (mat, t) in cfg.showcase if (mat, t) in disk_refs for m in models]
    sub_images, full_images, (eff, unb) = images_and_measurements(keys, show, cfg, cache, workers=ev.workers)
    errs = image_errors(disk_refs, sub_images, cfg, models)
    for (mat, t), ref in disk_refs.items():
        light = cfg.study.light(t)
        errs[(mat, t)]["left_frame"] = [1.0 - float(ref.image[..., k].sum() * cfg.study.frame.pixel_area)
                                        / (float(ref.total[k]) * light.power) for k in range(3)]
    fig_img = _draw_images(disk_refs, full_images, cfg, out_dir, models)
    fig_img.notes[:0] = notes
    fig_err = _draw_errors(errs, cfg, out_dir, models)
    fig_eff = _draw_efficiency(eff, cfg, out_dir)
    numbers = out_dir / "render-numbers.md"
    numbers.write_text(_numbers_markdown(unb, eff, errs, cfg), encoding="utf-8")
    fig_eff.data = {"efficiency": eff, "unbiasedness": unb, "lead": lead_text(eff, cfg)}
    fig_eff.html_side = _numbers_html(unb, eff)
    return [fig_img, fig_err, fig_eff]
