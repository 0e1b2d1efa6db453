"""What the report finds, as the few figures a reader looks for first, and the generated blocks of
the README and the docs pages that state them.

Three parts, each made from plain data by one function, so that the report page's opening table
(:func:`reports.index.write_index`) and the README say the same thing:

- :func:`claim_rows`: the slides' claim per paper panel (:func:`reports.paper_profiles.claim_findings`);
- :func:`regime_rows`: per regime, which model has the lowest RMS relative error on how many of its
  scenes, and which is the cheapest within 5% (:func:`reports.summary.advise`);
- :func:`catalogue_state`: the stored references against their targets (the manifests' records,
  :func:`reports.ground_truth.precision_row`), the tracing time, the slowest scene, the store's size.

:func:`collect` makes all three from the stored references (:func:`reports.verdicts.collect`, with
the report's model-evaluation cache). A generated block sits in a Markdown page between
``<!-- facts:NAME -->`` and ``<!-- /facts:NAME -->``; ``python -m reports.facts`` rewrites every
block of the README and ``docs/*.md`` from the data, ``--check`` lists the stale ones. Besides
:data:`BLOCKS` ``findings`` (the three parts) and ``catalogue`` (the references' state alone),
``targets`` is the precision-target table of the catalogue (``profiles/scenes.toml``), which
needs no data, ``slab`` the slab atlas's findings, and ``emergence`` where emerging light is
diffuse on the stability grid and what S_w adds to each model's radiance
(:func:`reports.emergence_figures.summary`, from the stored angular runs).

Examples
--------
>>> claim_rows([{"scene": "paper-sa0p1-t45-eta1", "holds": True, "dd_rms": 0.49,
...              "best_diffusion": "quantized-diffusion", "best_diffusion_rms": 0.81}])[2]
['45°, 1', 'no finding', 'yes: 49.0% vs 81.0% (QD)', 'no finding']
"""

from __future__ import annotations

import argparse
import html
import re
import sys
import warnings
from collections import Counter
from pathlib import Path

import profiles

from .common import OUT_DIR, short_label

__all__ = ["BLOCKS", "ROOT", "claim_rows", "regime_rows", "catalogue_state", "catalogue_lines", "store_size",
           "targets_rows", "collect", "render_block", "blocks_in", "rewrite", "stale_blocks", "pages", "main",
           "markdown_table", "html_table", "claim_count", "labels_note", "CLAIM_NOTE", "slab_rows", "slab_sentences",
           "SLAB_NOTE", "EMERGENCE_NOTE", "sphere_rows", "sphere_sentences", "SPHERE_NOTE"]

ROOT = Path(__file__).resolve().parents[1]
BLOCKS = ("findings", "catalogue", "targets", "slab", "emergence")
_MARK = re.compile(r"(<!-- facts:(?P<name>[a-z-]+) -->\n)(?P<body>.*?)(<!-- /facts:(?P=name) -->)", re.S)


def _pct(v) -> str:
    return "n/a" if v is None else f"{100 * v:.1f}%"


# ---- the three parts --------------------------------------------------------------------------
def claim_count(claim: list[dict]) -> tuple[int, int]:
    """(panels where the claim holds, panels with a finding)."""
    return sum(bool(f["holds"]) for f in claim), len(claim)


def claim_rows(claim: list[dict]) -> list[list[str]]:
    """The claim as a grid: a header row (σa of each column), then one row per (θi, η) of the
    paper's figures; a cell says whether the claim holds there, the directional dipole's RMS
    relative error and the best diffusion model's ("no finding" where the panel has none)."""
    from .paper_profiles import CASES, SIGMA_A, panel_scene

    by = {f["scene"]: f for f in claim}
    rows = [["θi, η"] + [f"σa = {sa:g}" for _, sa in SIGMA_A]]
    for theta, eta_tag, eta in CASES:
        row = [f"{theta}°, {eta:g}"]
        for tag, _ in SIGMA_A:
            f = by.get(panel_scene(tag, theta, eta_tag))
            if f is None:
                row.append("no finding")
                continue
            bd = short_label(f["best_diffusion"]) if f["best_diffusion"] else "n/a"
            row.append(f"{'yes' if f['holds'] else 'no'}: {_pct(f['dd_rms'])} vs {_pct(f['best_diffusion_rms'])} "
                       f"({bd})")
        rows.append(row)
    return rows


def _counts(c: Counter, none: str = "none") -> str:
    return ", ".join(f"{none if m is None else short_label(m)} in {k}"
                     for m, k in sorted(c.items(), key=lambda mk: (-mk[1], mk[0] or "")))


def regime_rows(advice: dict, regimes: dict) -> list[list[str]]:
    """Per regime (in the catalogue's order): its scenes, the models with the lowest RMS relative
    error and on how many scenes, and the cheapest model within 5% and on how many. ``advice``:
    scene -> {"model", "best"} (:func:`reports.verdicts.collect`); ``regimes``: scene -> regime."""
    rows = [["regime", "scenes", "lowest RMS error", "cheapest within 5%"]]
    order = list(dict.fromkeys(regimes[n] for n in advice))
    for r in order:
        names = [n for n in advice if regimes[n] == r]
        best = Counter(advice[n]["best"] for n in names)
        cheap = Counter(advice[n]["model"] for n in names)
        rows.append([r, str(len(names)), _counts(best, "no result"), _counts(cheap)])
    return rows


def store_size(data_dir) -> int:
    """Bytes of the files in the store (the references, their manifests, the disk images)."""
    return sum(p.stat().st_size for p in Path(data_dir).iterdir() if p.is_file())


def catalogue_state(rows: list[dict], threads=(), store_bytes: int | None = None) -> dict:
    """The references' state from their precision rows (:func:`reports.ground_truth.precision_row`):
    scenes, targets met, below target in bins / total / flags, stopped by the time limit, flagged
    and counted bins, the paper panels' bins met, minutes of tracing, the slowest scene (name,
    seconds, time limit), the threads the runs used and the store's size in bytes."""
    targeted = [r for r in rows if r["target"] is not None]
    paper = [r for r in targeted if r["scene"].startswith("paper-")]
    slow = max(rows, key=lambda r: r["runtime_s"], default=None)
    return {"scenes": len(rows), "targeted": len(targeted), "met": sum(bool(r["met"]) for r in targeted),
            "below_bins": sum("bins" in (r["below"] or "") for r in targeted),
            "below_total": sum("total" in (r["below"] or "") for r in targeted),
            "below_flags": sum("flags" in (r["below"] or "") for r in targeted),
            "time_limit": sum(r["stopped_by"] == "time_limit" for r in targeted),
            "flagged": sum(r["bins_flagged"] or 0 for r in targeted),
            "counted": sum(r["bins_counted"] or 0 for r in targeted),
            "paper_met": sum(r["bins_met"] or 0 for r in paper),
            "paper_counted": sum(r["bins_counted"] or 0 for r in paper),
            "minutes": sum(r["runtime_s"] for r in rows if r["runtime_s"] == r["runtime_s"]) / 60,
            "slowest": None if slow is None else [slow["scene"], slow["runtime_s"], _time_limit(slow["scene"])],
            "threads": sorted(set(threads)), "store_bytes": store_bytes}


def _time_limit(name: str):
    try:
        return profiles.scene(name).time_limit
    except ValueError:
        return None


def catalogue_lines(c: dict) -> list[list[str]]:
    """The catalogue's state as (what, figure) rows."""
    if not c["scenes"]:
        return [["references", "none"]]
    rows = [["references", f"{c['scenes']}"]]
    if c["targeted"]:
        below = [f"{c[k]} in their {w}" for k, w in (("below_bins", "bins"), ("below_total", "total"),
                                                      ("below_flags", "flags")) if c[k]]
        rows += [["meet their whole target", f"{c['met']} of {c['targeted']}" + (f" (below: {', '.join(below)})"
                                                                                 if below else "")],
                 ["stopped by their time limit", f"{c['time_limit']}"],
                 ["counted bins flagged heavy-tailed", f"{c['flagged']:,} of {c['counted']:,} "
                                                       f"({c['flagged'] / max(c['counted'], 1):.1%})"]]
        if c["paper_counted"]:
            rows.append(["paper panels' bins within their target", f"{c['paper_met']:,} of {c['paper_counted']:,}"])
    if c["targeted"] < c["scenes"]:
        rows.append(["traced to a fixed photon budget", f"{c['scenes'] - c['targeted']}"])
    threads = ", ".join(str(t) for t in c["threads"] if t)
    rows.append(["tracing time, all references", f"{c['minutes']:.1f} min" + (f" on {threads} threads" if threads
                                                                              else "")])
    if c["slowest"]:
        name, s, limit = c["slowest"]
        rows.append(["the slowest", f"{name}, {s:.1f} s" + (f" of its {limit:g} s limit" if limit else "")])
    if c["store_bytes"] is not None:
        rows.append(["the store, profiles/data", f"{c['store_bytes'] / 1e6:.1f} MB"])
    return rows


# ---- the slab atlas ------------------------------------------------------------------------------
SLAB_NOTE = ("holds from: the thinnest slab of the catalogue from which the total and the RMS profile error are both "
             "within 5% of the tracer's at every thicker one; exact half-space R: where adding-doubling's "
             "R_halfspace / R_slab - 1 reaches 5%; k: the fitted rate of R_halfspace - R_slab and of T in e^(-k τ_d), "
             "τ_d = T σtr, with transport's asymptote in brackets (diffusion's: 2 and 1)")


def _tau(v) -> str:
    return "none" if v is None else f"τ ≥ {v:g}"


def _rate(r) -> str:
    if r is None:
        return "too few points"
    return f"{r['k']:.2f} ± {r['k_err']:.2f} ({r['transport']:.2f})"


def slab_rows(s: dict) -> list[list[str]]:
    """The slab atlas's findings (:func:`reports.slab_figures.summary`) per case and albedo: the
    thickness below which an exact half-space total errs by over 5%, the half-space model that
    holds from the thinnest slab (the cheapest among equals), each slab model's thresholds on R and
    T, and the fitted rates against transport's asymptote."""
    from .summary import cost_order

    slab_models = s["slab_models"]
    head = ["θi, η", "α'", "exact half-space R within 5%", "half-space model holding on the thinnest slab"]
    head += [f"{short_label(m)} holds from (R; T)" for m in slab_models] + ["k of R's deficit", "k of T"]
    rows = [head]
    for c in s["cells"]:
        row = [f"{c['theta_i']:g}°, {c['eta']:g}", f"{c['albedo']:g}",
               "n/a" if c["halfspace_below"] is None else f"τ ≥ {c['halfspace_below']:.2g}"]
        if not c["have"]:
            rows.append(row + ["no reference"] * (1 + len(slab_models)) + ["", ""])
            continue
        held = [(c["models"][m]["reflect"], m) for m in cost_order(s["halfspace_models"])
                if m in c["models"] and c["models"][m].get("reflect") is not None]
        best = min(held, key=lambda tm: tm[0]) if held else None
        row.append("none" if best is None else f"{short_label(best[1])}, τ ≥ {best[0]:g}")
        for m in slab_models:
            got = c["models"].get(m, {})
            row.append(f"{_tau(got.get('reflect'))}; {_tau(got.get('transmit'))}" if got else "no data")
        rates = c["rates"]
        row += [_rate(rates.get("reflect")), _rate(rates.get("transmit"))]
        rows.append(row)
    return rows


def slab_sentences(s: dict) -> list[str]:
    """What the atlas found, in sentences whose numbers come from :func:`reports.slab_figures.summary`."""
    n, miss = s["scenes"], s["missing"]
    out = []
    if miss == n:
        out.append(f"None of the {n} slab scenes has a usable reference yet (run 'make references'): the atlas shows "
                   "adding-doubling's exact totals and the models, without the tracer.")
    elif miss:
        out.append(f"{n - miss} of the {n} slab scenes have a reference; the others are left out.")
    bounds = [c["halfspace_below"] for c in s["cells"] if c["halfspace_below"] is not None]
    if bounds:
        out.append(f"An exact half-space total is more than 5% above the slab's reflectance below τ = "
                   f"{min(bounds):.2g} to {max(bounds):.2g} mean free paths, depending on the albedo and the case: no "
                   "half-space model's total can do better on thinner slabs.")
    rates = [(c, side, c["rates"][side]) for c in s["cells"] for side in ("reflect", "transmit")
             if c["rates"].get(side)]
    if rates:
        hi = max((r for r in rates if r[1] == "reflect"), key=lambda r: r[0]["albedo"], default=None)
        ht = max((r for r in rates if r[1] == "transmit"), key=lambda r: r[0]["albedo"], default=None)
        parts = []
        for r, law in ((hi, "R's deficit"), (ht, "T")):
            if r is not None:
                c, _, v = r
                parts.append(f"{law} falls at k = {v['k']:.2f} ± {v['k_err']:.2f} at α' = {c['albedo']:g} "
                             f"(θi = {c['theta_i']:g}°, η = {c['eta']:g}), transport's asymptote {v['transport']:.2f}")
        out.append("Fitted to the tracer, " + "; ".join(parts) + " (diffusion: 2 and 1).")
    return out


# ---- the sphere atlas ----------------------------------------------------------------------------
SPHERE_NOTE = ("a cell: the radius R σt' below which the model's RMS relative error of the great-circle profile (|s| in "
               "[0.5, min(8, πR)] mean free paths) is over 5%, log-interpolated between the catalogue's radii; 'never': "
               "within 5% at every radius; 'always': over 5% at the largest; the best at R σt' = 1: the model with the "
               "lowest RMS error on the smallest sphere")


def _sphere_cell(m: dict) -> str:
    if m["kind"] == "crossing":
        return f"R σt' < {m['radius']:.2g}"
    return m["kind"]


def sphere_rows(s: dict) -> list[list[str]]:
    """The sphere atlas's findings (:func:`reports.sphere_figures.summary`) per θi and albedo: the
    best model on the smallest sphere with its RMS error, and each model's radius below which it
    passes 5%."""
    models = s["models"]
    head = ["θi", "α'", f"best at R σt' = {s['radii'][0]:g}" if s["radii"] else "best"]
    head += [short_label(m) for m in models]
    rows = [head]
    for c in s["cells"]:
        row = [f"{c['theta_i']:g}°", f"{c['albedo']:g}"]
        if not c["have"]:
            rows.append(row + ["no reference"] * (1 + len(models)))
            continue
        b = c["best_small"]
        row.append("n/a" if b is None else f"{short_label(b)}, {100 * c['models'][b]['rms_small']:.1f}%")
        row += [_sphere_cell(c["models"][m]) for m in models]
        rows.append(row)
    return rows


def sphere_sentences(s: dict) -> list[str]:
    """What the sphere atlas found, in sentences whose numbers come from :func:`reports.sphere_figures.summary`."""
    n, miss = s["scenes"], s["missing"]
    out = []
    if miss == n:
        return [f"None of the {n} sphere scenes has a usable reference yet (run 'make references'): the atlas is "
                "empty."]
    if miss:
        out.append(f"{n - miss} of the {n} sphere scenes have a reference; the others are left out.")
    have = [c for c in s["cells"] if c["have"] and c["best_small"]]
    for c in have:
        b = c["best_small"]
        m = c["models"][b]
        hs = m["rms_halfspace"]
        out.append(f"At θi = {c['theta_i']:g}°, α' = {c['albedo']:g} the closest model on the smallest sphere "
                   f"(R σt' = {s['radii'][0]:g}) is {short_label(b)}, {100 * m['rms_small']:.1f}% RMS"
                   + ("" if hs is None else f" ({100 * hs:.1f}% on the half-space)") + ".")
    return out


# ---- where emerging light is diffuse ---------------------------------------------------------------
EMERGENCE_NOTE = ("The radiance rows: the separable radiance S_w(ωo) Rd(x) of each model (its Rd the bin averages on "
                  "the map references' bins) against the traced radiance per (position, μo, φo) bin, |x| in [0.5, 8] "
                  "mean free paths, bins with a traced relative error under 10%; median over the cells of each "
                  "cell's RMS relative error, beside the median of the stability maps' exitance-only RMS error.")


# ---- the catalogue's targets (no data needed) ---------------------------------------------------
_FAMILY = {"paper": "the paper's panels", "jensen": "Jensen et al. 2001 materials",
           "narasimhan": "Narasimhan et al. 2006 materials", "stress": "the stress set", "map": "the stability maps"}


def _values(vals, fmt="{:g}") -> str:
    """One value, a set of up to seven, or the range of more."""
    vs = sorted(set(vals))
    if len(vs) > 7:
        return f"{fmt.format(vs[0])} to {fmt.format(vs[-1])}"
    return "{" + ", ".join(fmt.format(v) for v in vs) + "}" if len(vs) > 1 else fmt.format(vs[0])


def _target_text(sc) -> str:
    t = dict(sc.target_spec)
    if not t:
        return f"{sc.photons:,} photons"
    unit = "" if sc.units == "length" else " mfp"
    share = "every bin" if t.get("fraction", 1.0) == 1.0 else f"{t['fraction']:.0%} of the bins"
    lo, hi = t.get("x_min", 0.0), t.get("x_max", sc.x_max)
    where = f"|x| in [{lo:g}, {hi:g}]{unit}" if lo else f"|x| <= {hi:g}{unit}"
    s = f"{t['error']:.0%} in {share} with {where}"
    if sc.total_error is not None:
        s += f"; total {sc.total_error:.1%}"
    if sc.max_flagged is not None:
        s += f"; at most {sc.max_flagged:.0%} flagged"
    return s


def targets_rows() -> list[list[str]]:
    """Per scene family of the catalogue (the name's first word): what it holds, how many scenes,
    the precision targets and the time limits (with their counts where they differ)."""
    rows = [["scenes", "count", "what", "target (bins with Rd >= 1e-8)", "time limit"]]
    fams: dict = {}
    for sc in profiles.scenes().values():
        fams.setdefault(sc.name.split("-")[0], []).append(sc)
    for fam, scs in fams.items():
        if any(s.material for s in scs):
            what = "materials " + ", ".join(dict.fromkeys(s.material for s in scs))
        else:
            what = (f"σa = {_values(s.medium.sigma_a for s in scs)}" if fam == "paper"
                    else f"α' = {_values((round(s.medium.albedo_reduced, 3) for s in scs))}")
        what += (f"; θi = {_values(s.theta_i for s in scs)}; η = {_values(s.medium.eta for s in scs)}"
                 f"; g = {_values(s.medium.g for s in scs)}")
        targets = Counter(_target_text(s) for s in scs)
        limits = Counter(s.time_limit for s in scs)
        lim = "; ".join(f"{'none' if v is None else f'{v:g} s'}" + (f" ({k})" if len(limits) > 1 else "")
                        for v, k in sorted(limits.items(), key=lambda vk: -vk[1]))
        tgt = "; or ".join(t + (f" ({k})" if len(targets) > 1 else "") for t, k in targets.most_common())
        rows.append([f"`{fam}-*` ({_FAMILY.get(fam, fam)})", str(len(scs)), what, tgt, lim])
    return rows


# ---- rendering -----------------------------------------------------------------------------------
def markdown_table(rows: list[list[str]]) -> str:
    def cell(s):
        return str(s).replace("|", "\\|")

    lines = ["| " + " | ".join(cell(c) for c in rows[0]) + " |", "|" + "---|" * len(rows[0])]
    lines += ["| " + " | ".join(cell(c) for c in r) + " |" for r in rows[1:]]
    return "\n".join(lines)


def html_table(rows: list[list[str]], cls: str = "facts", mark_yes: bool = False, head: bool = True) -> str:
    """An HTML table of ``rows`` (the first the header, unless ``head`` is False); ``mark_yes``
    gives the cells that start with "yes" the class ``yes``."""
    e = html.escape

    def td(c):
        yes = mark_yes and str(c).startswith("yes")
        return f"<td class='yes'>{e(c)}</td>" if yes else f"<td>{e(c)}</td>"

    top = "<thead><tr>" + "".join(f"<th>{e(c)}</th>" for c in rows[0]) + "</tr></thead>" if head else ""
    body = "".join("<tr>" + "".join(td(c) for c in r) + "</tr>" for r in (rows[1:] if head else rows))
    return f"<table class='{cls}'>{top}<tbody>{body}</tbody></table>"


def labels_note(models) -> str:
    """What the short labels of the tables stand for: ``QD: quantized diffusion; ...``."""
    from bssrdf_ref.models import get_model

    shown = [(short_label(m), get_model(m).name.replace("-", " ")) for m in models]
    return "; ".join(f"{s}: {n}" for s, n in shown if s.lower() != n.lower()) + "."


CLAIM_NOTE = ("the directional dipole closer to the path-traced reference than the standard dipole, the better "
              "dipole and quantized diffusion, by RMS relative error over the compared bins; a cell gives the "
              "directional dipole's RMS error against the best diffusion model's")


def render_block(name: str, facts: dict | None) -> str:
    """The Markdown body of the generated block ``name`` (:data:`BLOCKS`) from :func:`collect`'s facts."""
    if name == "targets":
        return markdown_table(targets_rows()) + "\n"
    if facts is None:
        raise ValueError(f"block {name!r} needs the facts of the stored data (reports.facts.collect)")
    if name == "catalogue":
        return _catalogue_list(facts["catalogue"])
    if name == "slab":
        return "\n".join([" ".join(slab_sentences(facts["slab"])), "", markdown_table(slab_rows(facts["slab"])), "",
                          SLAB_NOTE[:1].upper() + SLAB_NOTE[1:] + ".", ""])
    if name == "emergence":
        from .emergence_figures import companion_rows, sentences

        s = facts["emergence"]
        return "\n".join([" ".join(sentences(s)), "", markdown_table(companion_rows(s)), "", EMERGENCE_NOTE, ""])
    if name == "findings":
        held, n = claim_count(facts["claim"])
        return "\n".join([
            f"**The slides' claim holds in {held} of the {n} paper panels** ({CLAIM_NOTE}):", "",
            markdown_table(claim_rows(facts["claim"])), "",
            f"**Per regime**, the model with the lowest RMS relative error (of the {len(facts['models'])} the report "
            "compares) and the cheapest within 5% (`bssrdf-ref advise`), on how many of the regime's scenes:", "",
            markdown_table(regime_rows(facts["advice"], facts["regimes"])), "",
            labels_note(facts["models"]), "",
            "**The stored references**:", "", _catalogue_list(facts["catalogue"])])
    raise ValueError(f"unknown generated block {name!r}; the blocks are {', '.join(BLOCKS)}")


def _catalogue_list(c: dict) -> str:
    return "".join(f"- {what}: {figure}\n" for what, figure in catalogue_lines(c))


# ---- the facts of the stored data ------------------------------------------------------------------
def collect(data_dir=None, cache_dir=OUT_DIR / ".cache", workers: int | None = None) -> dict:
    """The three parts from the stored references in ``data_dir`` (default ``profiles/data``):
    ``{"claim", "advice", "regimes", "models", "catalogue"}``. The models are evaluated as the
    report evaluates them (the paper panels on its fine grid too), through the evaluation cache in
    ``cache_dir`` (the report's, ``reports/out/.cache``, by default; None: no cache), so that after
    ``make reports`` this reads the report's evaluations and before it leaves them for the report."""
    from . import ground_truth, paper_profiles, verdicts
    from .common import Evaluator, ReferenceSet

    refs = ReferenceSet(profiles.DATA_DIR if data_dir is None else data_dir, progress=False, log=lambda *a: None)
    ev = Evaluator(refs, cache_dir=cache_dir, workers=workers)
    paper_profiles.register(ev)  # as the report does: the paper panels' evaluations carry its fine grid
    names = refs.available(profiles.scene_names(geometry="halfspace"))  # the models' verdicts: the half-space's
    stored = refs.available(profiles.scene_names())  # the catalogue's state: every reference
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        v = verdicts.collect(ev, names)
    if cache_dir is not None:
        ev.save_cache()
    rows = [ground_truth.precision_row(refs.get(n)) for n in stored]
    threads = {refs.get(n).result.stats.get("threads") for n in stored}
    return {"claim": v["claim"], "advice": {n: v["advice"][n] for n in names},
            "regimes": {n: profiles.scene(n).regime for n in names}, "models": list(ev.models),
            "catalogue": catalogue_state(rows, threads, store_size(refs.data_dir)),
            "emergence": _emergence_facts(ev)}


def _emergence_facts(ev) -> dict:
    """The emergence family's summary (:func:`reports.emergence_figures.summary`) from the stored
    angular runs, with the radiance companion of the evaluator's models."""
    from . import emergence, emergence_figures

    cells = emergence.collect()
    return emergence_figures.summary(cells, emergence.companion(ev, cells), ev.models)


# ---- the pages ------------------------------------------------------------------------------------
def pages(root: Path = ROOT) -> list[Path]:
    """The Markdown pages that may hold generated blocks: the README and ``docs/*.md``."""
    return [root / "README.md"] + sorted((root / "docs").glob("*.md"))


def blocks_in(text: str) -> dict[str, str]:
    """{name: body} of the generated blocks in ``text``."""
    return {m["name"]: m["body"] for m in _MARK.finditer(text)}


def rewrite(text: str, facts: dict | None) -> str:
    """``text`` with every generated block's body made again from ``facts``."""
    return _MARK.sub(lambda m: m.group(1) + render_block(m["name"], facts) + m.group(4), text)


def stale_blocks(facts: dict | None, root: Path = ROOT) -> list[str]:
    """``page: block: what differs`` for every generated block whose text is not what the data
    give now: the words exactly, each number within one unit of its last printed digit
    (:func:`bssrdf_ref.numtext.text_differences`: round-off on another machine passes)."""
    from bssrdf_ref.numtext import text_differences

    out = []
    for page in pages(root):
        for name, body in blocks_in(page.read_text(encoding="utf-8")).items():
            diffs = text_differences(render_block(name, facts), body)
            out += [f"{page.relative_to(root)}: block {name}: {d}" for d in diffs]
    return out


def _needs_facts(root: Path) -> bool:
    return any(set(blocks_in(p.read_text(encoding="utf-8"))) - {"targets"} for p in pages(root))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m reports.facts", description=__doc__.split("\n\n")[0])
    ap.add_argument("--check", action="store_true", help="rewrite nothing; list the stale blocks, exit 1 if any")
    ap.add_argument("--data", metavar="DIR", help="the stored references (default profiles/data)")
    args = ap.parse_args(argv)
    facts = collect(args.data) if _needs_facts(ROOT) else None
    if args.check:
        stale = stale_blocks(facts)
        print("\n".join(stale) if stale else "every generated block is current")
        return 1 if stale else 0
    for page in pages(ROOT):
        text = page.read_text(encoding="utf-8")
        new = rewrite(text, facts)
        if new != text:
            page.write_text(new, encoding="utf-8")
            print(f"rewrote {page.relative_to(ROOT)}: {', '.join(blocks_in(text))}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
