"""``bssrdf-ref compare ... --plot FILE.png``: one comparison drawn as a panel of the paper's
figure (:func:`reports.paper_profiles.draw_panel`): the reference's bin averages with their ±2σ
band, heavy-tailed bins hollow, the curve on a log axis, and its per-bin relative error below,
on the bins that the metrics use. For a catalogue scene or for a run the user traced; on a slab
for the side compared (``compare --side``: the reference's Rd or Tt); on a sphere the great-circle
profile against the signed arc length s (per unit area of the sphere).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

__all__ = ["plot_comparison", "panel_of"]


def panel_of(outcome) -> dict:
    """The :func:`reports.paper_profiles.draw_panel` dict of a ``compare`` outcome
    (:class:`profiles.cli.CompareOutcome`)."""
    from .paper_profiles import panel_floor

    ref = outcome.reference
    side = getattr(outcome, "side", "reflect")
    x, rd, err = ref.profile("all", side)
    c = outcome.comparison
    sc = ref.scene
    m = sc.medium
    name = outcome.name
    e = ref.x_edges
    if outcome.binned:  # bin averages: drawn as steps over their bins, not as a point-wise line
        x_line, rd_line = np.repeat(e, 2)[1:-1], np.repeat(outcome.values, 2)
    else:
        x_line, rd_line = outcome.x_line, outcome.rd_line
    top = float(np.nanmax(np.where(rd > 0, rd + 2 * err, np.nan))) if np.any(rd > 0) else 1.0
    top = 3.0 * top  # room above the peak bin for the curve's rise towards the entry point
    if sc.geometry.kind == "sphere":
        x_label = "s, signed arc length on the great circle (length unit of σ; s > 0 is the forward side)"
        body = f"\n{sc.geometry.describe()}, the great-circle profile"
    else:
        x_label = "x (length unit of σ; x > 0 is the forward side)"
        body = "" if sc.geometry.kind == "halfspace" else f"; {sc.geometry.describe()}, {side} side"
    return {"scene": sc.name, "x_ref": x, "rd_ref": rd, "stderr_ref": err, "x_model": x_line,
            "rd_model": {name: rd_line}, "status": {name: "ok"}, "rel_error": {name: c.rel_error},
            "rms": {name: c.rms_rel_error}, "max": {name: c.max_rel_error}, "total": {name: c.total_rel_error},
            "floor": panel_floor(rd, err), "models": (name,), "labels": {name: outcome.label},
            "used": np.where(np.isfinite(c.rel_error), 1.0, np.nan), "heavy_tail": ref.heavy_tail("all", side),
            "albedo_reduced": m.albedo_reduced, "theta_i": sc.theta_i, "eta": m.eta, "sigma_a": m.sigma_a,
            "mfp": m.mean_free_path, "x_lim": (float(e[0]), float(e[-1])),
            "y_max": 10.0 ** np.ceil(np.log10(top)) if top > 0 else 10.0,
            "x_label": x_label,
            "title": (f"{outcome.label}\nagainst {sc.name}: σs = {m.sigma_s:g}, σa = {m.sigma_a:g}, g = {m.g:g}, "
                      f"η = {m.eta:g}, θi = {sc.theta_i:g}° (α' = {m.albedo_reduced:.3f})" + body)}


def plot_comparison(outcome, path) -> Path:
    """Draw the comparison into the PNG ``path``; returns the path."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from .paper_profiles import draw_panel

    d = panel_of(outcome)
    fig, (ax, axe) = plt.subplots(2, 1, figsize=(7.5, 6.8), gridspec_kw={"height_ratios": [3, 1.6]}, sharex="col",
                                  layout="constrained")
    draw_panel(ax, axe, d)
    if outcome.reference.scene.geometry.kind == "sphere":
        ax.set_ylabel("exitance at (s, 0)  (per unit area of the sphere\nper unit incident power)")
    else:
        what = "Tt(x, 0)" if getattr(outcome, "side", "reflect") == "transmit" else "Rd(x, 0)"
        ax.set_ylabel(f"{what}  (per unit area per unit incident power)")
    axe.set_ylabel("(curve − ref) / ref\nclipped to [−100%, 150%]")
    ax.legend(fontsize=8, loc="lower center", frameon=False)
    path = Path(path)
    fig.savefig(path, dpi=150)
    plt.close(fig)
    return path
