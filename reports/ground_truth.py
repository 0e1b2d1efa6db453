"""Ground truth status: how precise each stored reference is against its precision target (issue 10).

Every catalogue scene is traced to a :class:`montecarlo.Target` (``profiles/scenes.toml``) or
until its time limit. Per scene this reads what the run recorded (``stats["target"]``): the
error reached in the counted bins (the ``fraction`` quantile of their relative standard errors),
how many bins met the target, how many were flagged, the total's error against the total's
target (:meth:`profiles.Reference.target_record`, which judges a run made before totals were part
of the target on its stored total), whether the reference is below target and in what, and what
stopped the run. It writes a figure (reached error over target, and run time, per scene)
and the table ``ground-truth.md`` / ``ground-truth.csv``.
"""

from __future__ import annotations

import csv
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


from .common import Figure, save_figure  # noqa: E402

__all__ = ["FIGURE", "precision_row", "precision_rows", "build"]

FIGURE = "ground-truth"
_COLUMNS = ("scene", "regime", "target", "fraction", "reached", "total_target", "total_reached", "bins_counted",
            "bins_met", "bins_flagged", "met", "below", "stopped_by", "photons", "runtime_s", "estimator")


_SHORT = {"splitting": "split"}  # the estimator column's names of techniques


def _estimator(ref) -> str:
    t = ref.result.tallies
    est = f"nee/{t.plane_nee.method}" if t.plane_nee is not None else "strip"
    rec = ref.result.options.get("variance")
    return est + ("" if rec is None else "+" + _SHORT.get(rec["method"], rec["method"]))


def precision_row(ref) -> dict:
    """One reference's precision as recorded by its run; ``target`` is None for a fixed budget."""
    st = ref.result.stats
    tg = ref.target_record() or {}
    reached = tg.get("error_reached")
    total = tg.get("total_reached")
    return {"scene": ref.scene.name, "regime": ref.scene.regime, "target": tg.get("error"),
            "fraction": tg.get("fraction"), "reached": np.inf if tg and reached is None else reached,
            "total_target": tg.get("total_error"),
            "total_reached": np.inf if tg.get("total_error") is not None and total is None else total,
            "bins_counted": tg.get("bins_counted"), "bins_met": tg.get("bins_met"),
            "bins_flagged": tg.get("bins_flagged"), "met": tg.get("met"), "below": "+".join(tg.get("below", [])),
            "stopped_by": tg.get("stopped_by"),
            "photons": int(ref.result.photons),
            "runtime_s": float(st.get("runtime_s", np.nan)), "estimator": _estimator(ref)}


def precision_rows(refs, names) -> list[dict]:
    """:func:`precision_row` of every scene in ``names`` that has a reference."""
    return [precision_row(r) for r in (refs.get(n) for n in names) if r is not None]


def _fmt(v, pct=False) -> str:
    if v is None:
        return "-"
    if isinstance(v, float):
        if not np.isfinite(v):
            return "none"
        return f"{100 * v:.2f}%" if pct else f"{v:.1f}"
    return str(v)


def _write_tables(rows, out_dir: Path) -> list[Path]:
    md = out_dir / f"{FIGURE}.md"
    cs = out_dir / f"{FIGURE}.csv"
    with open(cs, "w", newline="", encoding="utf-8") as fh:
        w = csv.DictWriter(fh, fieldnames=_COLUMNS)
        w.writeheader()
        w.writerows(rows)
    lines = ["# Ground truth: each stored reference against its precision target", "",
             _overall(rows), "",
             "| scene | regime | target | in | reached | total target | total reached | bins met / counted "
             "| flagged | below target | stopped by | photons | s | estimator |", "|" + "---|" * 14]
    for r in rows:
        lines.append(f"| {r['scene']} | {r['regime']} | {_fmt(r['target'], True)} | {_fmt(r['fraction'], True)} "
                     f"| {_fmt(r['reached'], True)} | {_fmt(r['total_target'], True)} "
                     f"| {_fmt(r['total_reached'], True)} | {_fmt(r['bins_met'])} / {_fmt(r['bins_counted'])} "
                     f"| {_fmt(r['bins_flagged'])} | {r['below'] or '-'} | {_fmt(r['stopped_by'])} | {r['photons']:,} "
                     f"| {_fmt(r['runtime_s'])} | {r['estimator']} |")
    md.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return [md, cs]


def _overall(rows) -> str:
    with_target = [r for r in rows if r["target"] is not None]
    met = [r for r in with_target if r["met"]]
    short = [r for r in with_target if not r["met"]]
    flagged = sum(r["bins_flagged"] or 0 for r in with_target)
    counted = sum(r["bins_counted"] or 0 for r in with_target)
    secs = sum(r["runtime_s"] for r in rows if np.isfinite(r["runtime_s"]))
    bins_short = sum("bins" in r["below"] for r in short)
    total_short = sum("total" in r["below"] for r in short)
    flags_short = sum("flags" in r["below"] for r in short)
    text = (f"{len(met)} of {len(with_target)} references met their target; {len(short)} are below it "
            f"({bins_short} in their bins, {total_short} in their total"
            + (f", {flags_short} in their heavy-tail flags" if flags_short else "")
            + f"). {flagged} of {counted} counted bins are "
            f"flagged heavy-tailed (left out of every comparison). Tracing all {len(rows)} took {secs / 60:.1f} min.")
    if len(with_target) < len(rows):
        text += f" {len(rows) - len(with_target)} reference(s) were traced to a fixed photon budget."
    return text


def build(ev, out_dir, names=None) -> list[Figure]:
    """The ground-truth figure and tables for the catalogue scenes with a stored reference."""
    import profiles

    out_dir = Path(out_dir)
    names = profiles.scene_names() if names is None else names
    rows = precision_rows(ev.refs, names)
    tables = _write_tables(rows, out_dir)
    fig, (ax, ax_t) = plt.subplots(2, 1, figsize=(15, 7.5), sharex=True, layout="constrained",
                                   gridspec_kw={"height_ratios": [2, 1]})
    idx = np.arange(len(rows))
    ratio = np.array([(r["reached"] / r["target"]) if r["target"] and r["reached"] is not None else np.nan
                      for r in rows], dtype=float)
    met = np.array([bool(r["met"]) for r in rows])
    shown = np.where(np.isfinite(ratio), ratio, 30.0)
    ax.scatter(idx[met], shown[met], s=14, c="#1a9850", label="target met", zorder=3)
    ax.scatter(idx[~met], shown[~met], s=18, c="#d73027", marker="v", label="below target (bins or total)", zorder=3)
    for i, r in enumerate(rows):
        if r["bins_flagged"]:
            ax.annotate(str(r["bins_flagged"]), (i, shown[i]), textcoords="offset points", xytext=(0, 5),
                        ha="center", fontsize=6, color="#7b3294")
    ax.axhline(1.0, color="black", lw=0.8)
    ax.set_yscale("log")
    ax.set_ylabel("error reached / target")
    ax.legend(loc="upper right", fontsize=8, framealpha=0.9)
    ax.set_title("Each stored reference against its precision target (numbers: bins flagged heavy-tailed; "
                 "paper panels 1% in every bin with |x| ≥ 0.5, others 5% in 95% of the bins to 8 mfp)", fontsize=10)
    ax_t.bar(idx, [r["runtime_s"] for r in rows], color=np.where(met, "#91cf60", "#fc8d59"), width=0.8)
    ax_t.set_ylabel("run time (s)")
    groups = [r["scene"].split("-")[0] for r in rows]
    starts = [i for i in range(len(rows)) if i == 0 or groups[i] != groups[i - 1]]
    ax_t.set_xticks(starts, [groups[i] for i in starts], rotation=0, fontsize=8, ha="left")
    for a in (ax, ax_t):
        for s in starts[1:]:
            a.axvline(s - 0.5, color="0.8", lw=0.6)
    files = save_figure(fig, out_dir, FIGURE) + tables
    caption = (_overall(rows) + " Upper: the error reached (the target's fraction quantile of the counted "
               "bins' relative standard errors) over the target; lower: each run's time.")
    miss = ev.refs.missing_note(names)
    return [Figure(FIGURE, "Ground truth against its precision targets", files, caption, {"rows": rows},
                   [miss] if miss else [])]
