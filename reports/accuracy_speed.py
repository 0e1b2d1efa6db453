"""Accuracy against speed: each model's error over a scene set against its evaluation time per
profile, with the photon tracer's convergence curve on the same axes; one chart per regime.

Model points: x = time of one 1001-point profile Rd(x, 0) (best of 5, one thread), median over
the set's scenes; y = the set's RMS relative error, sqrt(mean over scenes of RMS²) of
``profiles.compare``; the whisker spans the scenes' RMS from lowest to highest.

Tracer curve: the stored references' own relative standard errors (batch means) on the same bins,
aggregated the same way, at the stored budget (the marked point), and scaled as 1/√N to other
budgets N with the run time scaled as N (the curve). This is what a run of N photons would be
expected to give, not a separate measurement: ``make reports`` never traces unless ``--fresh``.
"""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import profiles  # noqa: E402
from bssrdf_ref.models import get_model  # noqa: E402

from .common import Figure, model_style, save_figure  # noqa: E402

__all__ = ["REGIMES", "regime_scenes", "regime_data", "tracer_error", "build"]

#: regime -> (title, predicate on a Scene); stress scenes (θi = 80°, g = 0.9) are left out of all
REGIMES = {
    "high-albedo": ("high albedo: α' ≥ 0.9, θi ≤ 30°",
                    lambda s: s.regime != "stress" and s.medium.albedo_reduced >= 0.9 and s.theta_i <= 30),
    "low-albedo": ("low albedo: α' < 0.9, θi ≤ 30°",
                   lambda s: s.regime != "stress" and s.medium.albedo_reduced < 0.9 and s.theta_i <= 30),
    "oblique": ("oblique light: θi ≥ 45°", lambda s: s.regime != "stress" and s.theta_i >= 45),
}


def regime_scenes(regime: str) -> list[str]:
    """Catalogue scenes of a regime (whether stored or not)."""
    pred = REGIMES[regime][1]
    return [n for n, s in profiles.scenes(geometry="halfspace").items() if pred(s)]


def tracer_error(ev, scene_name: str) -> float:
    """RMS of the reference's relative standard error over the bins the comparisons use."""
    ref = ev.refs.get(scene_name)
    x, rd, err = ref.profile()
    used = np.isfinite(profiles.compare(rd, ref).rel_error)  # the reference against itself: the bins compared
    if not used.any():
        return float("nan")
    return float(np.sqrt(np.mean((err[used] / rd[used]) ** 2)))


def _rms(values) -> float:
    v = np.asarray([a for a in values if np.isfinite(a)], dtype=float)
    return float(np.sqrt(np.mean(v**2))) if v.size else float("nan")


def regime_data(ev, regime: str) -> dict:
    """The numbers of one chart: per model (seconds, error, per-scene RMS), and the tracer."""
    names = ev.refs.available(regime_scenes(regime))
    d = {"regime": regime, "scenes": names, "models": {}, "tracer": None}
    if not names:
        return d
    for m in ev.models:
        cmps = [ev.comparison(m, n) for n in names]
        per = np.array([np.nan if c is None else c.rms_rel_error for c in cmps])
        secs = np.array([np.nan if ev.seconds(m, n) is None else ev.seconds(m, n) for n in names])
        failed = [n for n, c in zip(names, cmps) if c is None]
        fin = per[np.isfinite(per)]
        d["models"][m] = {"seconds": float(np.nanmedian(secs)) if np.isfinite(secs).any() else float("nan"),
                          "error": _rms(per), "median": float(np.median(fin)) if fin.size else float("nan"), "per_scene": per, "per_scene_seconds": secs, "failed": failed}
    te = np.array([tracer_error(ev, n) for n in names])
    photons = np.array([ev.refs.get(n).result.photons for n in names], dtype=float)
    runtime = np.array([ev.refs.get(n).result.stats["runtime_s"] for n in names], dtype=float)
    threads = sorted({int(ev.refs.get(n).result.stats.get("threads", 0)) for n in names})
    n_grid = np.geomspace(1e3, 1e8, 41)
    # each scene's error scales as sqrt(N_ref / N); its time as N / (photons per second)
    scale = np.sqrt(photons[None, :] / n_grid[:, None])
    err_curve = np.sqrt(np.nanmean((te[None, :] * scale) ** 2, axis=1))
    rate = photons / runtime
    sec_curve = np.mean(n_grid[:, None] / rate[None, :], axis=1)
    d["tracer"] = {"per_scene_error": te, "photons": photons, "runtime_s": runtime, "threads": threads,
                   "error": _rms(te), "seconds": float(np.mean(runtime)),
                   "curve_photons": n_grid, "curve_error": err_curve, "curve_seconds": sec_curve}
    return d


def build(ev, out_dir) -> list[Figure]:
    figs = []
    for regime, (title, _) in REGIMES.items():
        d = regime_data(ev, regime)
        name = f"accuracy-speed-{regime}"
        fig, ax = plt.subplots(figsize=(8.2, 5.6), layout="constrained")
        notes = []
        miss = ev.refs.missing_note(regime_scenes(regime))
        if miss:
            notes.append(miss)
        for m, v in d["models"].items():
            if v["failed"]:
                notes.append(f"{m}: no result on {len(v['failed'])} scene(s) ({', '.join(v['failed'][:4])}"
                             f"{' ...' if len(v['failed']) > 4 else ''}): {ev.status(m, v['failed'][0])}; left out")
        if not d["scenes"]:
            ax.text(0.5, 0.5, f"no stored reference in this regime\n({title})", ha="center", va="center",
                    transform=ax.transAxes, color="0.4")
            ax.set_xticks([]), ax.set_yticks([])
        else:
            for m, v in d["models"].items():
                st = model_style(m, ev.models)
                per = v["per_scene"][np.isfinite(v["per_scene"])]
                if per.size:
                    ax.plot([v["seconds"]] * 2, [per.min(), per.max()], color=st["color"], lw=1, alpha=0.6)
                    ax.plot(v["seconds"], np.median(per), marker=st["marker"], mfc="white", mec=st["color"], ms=6,
                            ls="none")
                ax.plot(v["seconds"], v["error"], marker=st["marker"], color=st["color"], ms=9, ls="none",
                        label=f"{get_model(m).label}")
            t = d["tracer"]
            ax.plot(t["curve_seconds"], t["curve_error"], color="black", lw=1.3, ls="--",
                    label="photon tracer, expected error ∝ 1/√N")
            ax.plot(t["seconds"], t["error"], "k*", ms=13,
                    label=f"photon tracer, stored budget (mean {np.mean(t['photons']):,.0f} photons)")
            for n in (1e4, 1e5, 1e6, 1e7):
                i = int(np.argmin(np.abs(np.log(t["curve_photons"] / n))))
                ax.annotate(f"{n:.0e} photons".replace("e+0", "e"), (t["curve_seconds"][i], t["curve_error"][i]),
                            textcoords="offset points", xytext=(4, 4), fontsize=7, color="0.25")
            ax.axhline(0.05, color="0.5", lw=0.8, ls=":")
            ax.axhline(0.10, color="0.5", lw=0.8, ls=":")
            ax.text(1.2e-6, 0.05, " 5%", va="bottom", fontsize=7, color="0.4")
            ax.text(1.2e-6, 0.10, " 10%", va="bottom", fontsize=7, color="0.4")
            ax.set_xscale("log")
            ax.set_yscale("log")
            ax.set_xlim(1e-6, 1e3)
            top = max([5.0] + [float(np.nanmax(v["per_scene"])) * 1.5 for v in d["models"].values()
                                if np.isfinite(v["per_scene"]).any()])
            ax.set_ylim(3e-3, top)
            ax.yaxis.set_major_formatter(matplotlib.ticker.PercentFormatter(1.0, decimals=1))
            ax.grid(True, which="major", alpha=0.3)
            ax.set_xlabel("seconds per profile (model: 1001 points, one thread; tracer: the whole run, "
                          f"{'/'.join(map(str, t['threads']))} thread(s))")
            ax.set_ylabel("RMS relative error over the scenes")
            ax.plot([], [], marker="o", mfc="white", mec="0.3", ls="none", ms=6, label="hollow: the median scene")
            ax.legend(fontsize=7.5, loc="upper right", framealpha=0.9)
        ax.set_title(f"Accuracy against cost, {title} ({len(d['scenes'])} scenes)", fontsize=10.5)
        files = save_figure(fig, out_dir, name)
        caption = (f"{title}; {len(d['scenes'])} scenes with a reference (stress scenes left out). Marker: the "
                   "model's RMS relative error over the scenes, sqrt(mean of per-scene RMS²), against the median "
                   "time of one 1001-point profile; hollow marker: the median scene's RMS; whisker: lowest to highest per-scene RMS. Dashed: the tracer's "
                   "expected error against run time, from the stored batch-means standard errors scaled as 1/√N "
                   "(star: the stored budget). Dotted lines: 5% and 10%.")
        figs.append(Figure(name, f"Accuracy against speed: {regime}", files, caption, d, notes))
    return figs
