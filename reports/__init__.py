"""reports: the comparison figures and tables of ``make reports`` (DESIGN §2, issue 5).

Reads the stored references (``profiles.load``) and the models (``bssrdf_ref.models``) through
their public functions and writes into ``reports/out/``: each figure as PNG and PDF, the summary
table as Markdown, HTML and CSV, and ``index.html`` showing all of them.

Figure families (``--only`` takes a family or a figure name):

- ``paper``: the paper's profile figure (:mod:`reports.paper_profiles`), with the text on the slides' claim;
- ``accuracy-speed``: error against evaluation time per regime (:mod:`reports.accuracy_speed`);
- ``stability``: error maps over (α', θi) for η in {1, 1.3} (:mod:`reports.stability_maps`);
- ``appearance``: sRGB swatches with CIEDE2000 and the glow images (:mod:`reports.appearance`);
- ``summary``: the summary table and the cheapest model per scene (:mod:`reports.summary`);
- ``render``: a lit disk rendered: the slides' estimator, rejection control, images against the
  tracer (:mod:`reports.render`);
- ``ground-truth``: each stored reference against its precision target (:mod:`reports.ground_truth`);
- ``slab``: the slab atlas, where each model stops holding as a slab thins: totals and RMS profile
  errors against τ, the thresholds, the deficit laws (:mod:`reports.slab_atlas`, :mod:`reports.slab_figures`);
- ``sphere``: the sphere atlas, how each model's great-circle profile errs as the radius of curvature
  shrinks: RMS error against R σt' with the half-space as its limit, profiles at three radii, the radius
  below which each model passes 5% (:mod:`reports.sphere_atlas`, :mod:`reports.sphere_figures`);
- ``lit-sphere``: a sphere of white grapefruit juice under a distant light, the tracer's image beside
  each model's (converged and through the slides' estimator) with its RMSE, the form of the directional
  dipole's technical report's first figure (:mod:`reports.lit_sphere`);
- ``emergence``: where emerging light is diffuse on the stability grid, from the stored angular runs,
  and what pbrt's S_w adds to each model's error (:mod:`reports.emergence`, :mod:`reports.emergence_figures`).

Examples
--------
>>> from reports import FAMILIES
>>> list(FAMILIES)
['paper', 'accuracy-speed', 'stability', 'appearance', 'summary', 'render', 'ground-truth', 'slab', 'sphere', 'lit-sphere', 'emergence']
"""

from __future__ import annotations

import os
import time
import traceback
from pathlib import Path

__all__ = ["FAMILIES", "build_reports", "family_of", "OUT_DIR"]

OUT_DIR = Path(__file__).with_name("out")

FAMILIES = {
    "paper": "The paper's profile figure (slide 24) at θi = 0°, 45°, 60° and η = 1, 1.3",
    "accuracy-speed": "Accuracy against evaluation cost, per regime",
    "stability": "Stability maps over (α', θi)",
    "appearance": "Appearance of the Jensen materials: swatches and glow",
    "summary": "Summary table and the cheapest model within 5% / 10%",
    "render": "Rendering a lit disk: the slides' estimator, rejection control, and the models' images",
    "ground-truth": "Ground truth: each stored reference against its precision target",
    "slab": "Slab atlas: where each model stops holding as a slab thins",
    "sphere": "Sphere atlas: how each model errs as the radius of curvature shrinks",
    "lit-sphere": "A lit sphere: each model's image against the tracer's, with its RMSE",
    "emergence": "Where emerging light is diffuse, and what S_w adds to each model's radiance",
}


def _figure_names() -> dict[str, str]:
    from . import accuracy_speed, emergence_figures, ground_truth, lit_sphere, paper_profiles, render, slab_atlas, \
        sphere_atlas

    names = {paper_profiles.figure_name(t, e): "paper" for t, e, _ in paper_profiles.CASES}
    names[ground_truth.FIGURE] = "ground-truth"
    names.update({n: "render" for n in render.FIGURES})
    names.update({f"accuracy-speed-{r}": "accuracy-speed" for r in accuracy_speed.REGIMES})
    names.update({"stability-maps": "stability", "appearance-swatches": "appearance", "appearance-glow": "appearance",
                  "summary-table": "summary"})
    names.update({n: "slab" for n in slab_atlas.FIGURES})
    names.update({n: "sphere" for n in sphere_atlas.FIGURES})
    names.update({n: "lit-sphere" for n in lit_sphere.FIGURES})
    names.update({n: "emergence" for n in emergence_figures.FIGURES})
    return names


def family_of(name: str) -> str:
    """The family of a family or figure name; ``ValueError`` listing the choices otherwise."""
    if name in FAMILIES:
        return name
    figs = _figure_names()
    if name in figs:
        return figs[name]
    raise ValueError(f"--only must be a figure family ({', '.join(FAMILIES)}) or a figure name "
                     f"({', '.join(figs)}); got {name!r}")


def _scenes_for(family: str) -> list[str]:
    import profiles

    from . import accuracy_speed, appearance, paper_profiles, slab_atlas, sphere_atlas, stability_maps

    if family == "paper":
        return [paper_profiles.panel_scene(s, t, e) for t, e, _ in paper_profiles.CASES for s, _ in paper_profiles.SIGMA_A]
    if family == "accuracy-speed":
        return sorted({n for r in accuracy_speed.REGIMES for n in accuracy_speed.regime_scenes(r)},
                      key=profiles.scene_names().index)
    if family in ("stability", "emergence"):  # the emergence family's model curves: on the map references
        return stability_maps.map_scenes()
    if family == "appearance":
        return appearance.appearance_scenes()
    if family == "slab":
        return slab_atlas.slab_grid().all_names()
    if family == "sphere":  # the spheres and the half-space scenes of their media (the limit R -> infinity)
        return sphere_atlas.scene_names()
    if family in EVALUATION_FREE:  # no model evaluations: its own images / the run records
        return []
    return profiles.scene_names(geometry="halfspace")


def build_reports(data_dir=None, out_dir=OUT_DIR, only=None, fresh: bool = False, fresh_photons: int | None = None,
                  progress: bool = True, log=print, timeout: float = 10.0, workers: int | None = None,
                  refs=None, models=None) -> dict:
    """Build the figure families (all, or those named in ``only``) into ``out_dir`` and rewrite
    ``out_dir/index.html``.

    ``models`` are the registered names compared (built-in or plug-in; default the paper's six,
    :data:`reports.common.PAPER_MODELS`). ``refs``, a :class:`reports.common.ReferenceSet`,
    replaces the one made from ``data_dir`` / ``fresh``. ``timeout`` bounds each model evaluation
    (seconds). Returns {"figures": [...],
    "summary": {...} or None, "index": path, "notes": [...], "evaluator": Evaluator, "seconds": float}."""
    import profiles

    from . import index, paper_profiles, slab_atlas
    from .common import PAPER_MODELS, Evaluator, ReferenceSet, check_models

    t_start = time.perf_counter()
    models = PAPER_MODELS if models is None else check_models(models)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    families = list(FAMILIES) if not only else list(dict.fromkeys(family_of(n) for n in only))
    if refs is None:
        refs = ReferenceSet(profiles.DATA_DIR if data_dir is None else data_dir, fresh=fresh,
                            fresh_photons=fresh_photons, progress=progress, log=log)
    fresh = refs.fresh
    ev = Evaluator(refs, cache_dir=out_dir / ".cache", timeout=timeout, workers=workers, models=models)
    paper_profiles.register(ev)
    wanted = list(dict.fromkeys(n for f in families for n in _scenes_for(f)))
    if fresh:
        n = len(wanted) if refs.scenes is None else len([w for w in wanted if w in refs.scenes])
        log(f"tracing {n} fresh reference(s) (small budgets; nothing is stored)")
    have = refs.available(wanted)
    jobs = {fam: (lambda fam=fam: _build_family(fam, ev, out_dir)) for fam in _longest_first(families)}
    parallel = len(jobs) > 1 and (workers or os.cpu_count() or 1) > 1 and _fork_is_safe()
    early = None
    if parallel:
        # the families that read no model evaluation start now, beside the evaluations, each in a
        # forked child (the parent's loaded references are inherited)
        from .isolated import Isolated

        first = [fam for fam in jobs if fam in EVALUATION_FREE]
        early = Isolated({fam: jobs.pop(fam) for fam in first}, workers=len(first) or 1, timeout=FAMILY_TIMEOUT,
                         daemon=False)
    log(f"{len(have)} of {len(wanted)} scene(s) have a reference"
        + ("" if fresh else f" in {refs.data_dir}") + "; evaluating the models")
    t0 = time.perf_counter()
    ev.prepare(have)
    if "slab" in families:  # both faces, and the models derived for slabs
        slab_atlas.prepare(ev, [n for n in have if n in set(_scenes_for("slab"))])
    ev.save_cache()
    log(f"  models evaluated in {time.perf_counter() - t0:.1f} s")
    sections, all_figs, summary_out = {}, [], None
    failed = {}
    if parallel:
        # the other families are independent: each in a forked child, as many at a time as there
        # are cores (the parent's loaded references and evaluations are inherited)
        from .isolated import run_isolated

        outcomes = run_isolated(jobs, workers=workers, timeout=FAMILY_TIMEOUT, daemon=False)
        outcomes.update(early.join())
        done = {fam: (o.value if o.status == "ok" else {"failed": f"{o.status}: {o.message}"})
                for fam, o in outcomes.items()}
    else:
        done = {fam: job() for fam, job in jobs.items()}
    for fam in families:
        out = done[fam]
        if "failed" in out:
            failed[fam] = out["failed"]
            log(f"  {fam}: FAILED ({out['failed'].splitlines()[0]})")
            continue
        sections[fam] = out["section"]
        all_figs += out["figures"]
        summary_out = out.get("summary", summary_out)
        log(f"  {fam}: {out['seconds']:.1f} s")
    ev.save_cache()
    notes = [f"{n}: {why}" for n, why in sorted(refs.missing.items())]
    idx = index.write_index(out_dir, sections, data_dir=str(refs.data_dir), fresh=fresh, missing=notes,
                            seconds=time.perf_counter() - t_start, failed=failed)
    return {"figures": all_figs, "summary": summary_out, "index": idx, "notes": notes, "evaluator": ev,
            "failed": failed, "seconds": time.perf_counter() - t_start}


def _fork_is_safe() -> bool:
    """True unless this process has started numba's thread pool (a fresh reference traced here):
    a forked child of such a process cannot trace in parallel (the render family's disk images),
    so the families then run one after the other in this process."""
    import sys

    parallel = sys.modules.get("numba.np.ufunc.parallel")
    return not getattr(parallel, "_is_initialized", False)


#: seconds a figure family may take before it is stopped and reported as failed
FAMILY_TIMEOUT = 1800.0
#: the families that read no model evaluation (:func:`_scenes_for`): they start before the evaluations
EVALUATION_FREE = ("render", "ground-truth", "lit-sphere")
#: the families by their work on a fresh clone, the largest first, so that the last family to
#: finish is a short one (CPU seconds measured one family after another on the 2-core machine:
#: render 78, emergence 26, paper 16, slab 11, appearance 7, stability 4, sphere 3 (its evaluations cached;
#: 7-10 on a fresh clone, measured on stand-in references), accuracy-speed 3,
#: ground-truth 1, summary 0.1)
_WORK_ORDER = ("render", "emergence", "paper", "slab", "lit-sphere", "appearance", "stability", "sphere",
               "accuracy-speed", "ground-truth", "summary")


def _longest_first(families) -> list[str]:
    return sorted(families, key=_WORK_ORDER.index)


def _build_family(fam: str, ev, out_dir: Path) -> dict:
    """Build one family: {"section", "figures", "summary" (the summary family), "seconds"}, or
    {"failed": message with traceback} (one broken family must not take the others down)."""
    from . import (accuracy_speed, appearance, emergence_figures, ground_truth, index, lit_sphere, paper_profiles,
                   render, slab_figures, sphere_figures, stability_maps, summary)

    builders = {"paper": paper_profiles.build, "accuracy-speed": accuracy_speed.build,
                "stability": stability_maps.build, "appearance": appearance.build, "render": render.build,
                "ground-truth": ground_truth.build, "slab": slab_figures.build, "sphere": sphere_figures.build,
                "emergence": emergence_figures.build, "lit-sphere": lit_sphere.build}
    t0 = time.perf_counter()
    try:
        if fam == "summary":
            summary_out = summary.write_tables(ev, _scenes_for("summary"), out_dir)
            section = index.summary_section(summary_out, out_dir)
            section["facts"] = _advice_facts(ev, [r["scene"] for r in summary_out["scene_rows"]])
            return {"section": section, "figures": [], "summary": summary_out, "seconds": time.perf_counter() - t0}
        figs = builders[fam](ev, out_dir)
        extra, found = "", None
        if fam == "paper":
            found = {"claim": _write_paper_claim(figs, out_dir)}
            extra = paper_profiles.KNOWN_REASONS
        elif fam in ("render", "lit-sphere"):
            extra = figs[-1].data.get("lead", "")
        elif fam == "ground-truth":
            found = {"catalogue": _catalogue_facts(ev, figs[0].data["rows"])}
        elif fam in ("slab", "sphere", "emergence"):
            atlas = figs[-1].data
            found, extra = {fam: atlas["summary"]}, atlas["lead"]
        section = index.figure_section(fam, FAMILIES[fam], figs, out_dir, lead=extra)
        if fam in ("slab", "sphere", "emergence", "lit-sphere"):
            atlas = figs[-1].data
            section["html"] = atlas["html"]
            section["files"] = [index.relative(p, out_dir) for p in atlas["files"]]
        if found is not None:
            section["facts"] = found
        return {"section": section, "figures": figs, "seconds": time.perf_counter() - t0}
    except Exception as exc:
        return {"failed": f"{type(exc).__name__}: {exc}\n{traceback.format_exc(limit=6)}"}


def _write_paper_claim(figs, out_dir: Path) -> list[dict]:
    """Write ``paper-claim.md`` (the text beside the paper figure, all cases) and return the
    claim per panel as :func:`reports.verdicts.collect` keeps it (the index's opening table)."""
    from . import paper_profiles as pp
    from .verdicts import claim_record

    findings = [f for fig in figs for f in pp.claim_findings(fig.data)]
    overall = pp.claim_overall(findings)
    per_case = ["\n\n".join(pp.claim_text(pp.claim_findings(f.data))[1:-1]) for f in figs if f.data]
    (out_dir / "paper-claim.md").write_text("# Where the slides' claim holds\n\n" + overall + "\n\n"
                                            + "\n\n".join(per_case) + "\n\n" + pp.KNOWN_REASONS + "\n",
                                            encoding="utf-8")
    return [claim_record(f) for f in findings]


def _advice_facts(ev, names) -> dict:
    """``advise``'s answer at 5% and the regime of each scene (the index's table per regime)."""
    import profiles

    from .verdicts import advice_record

    return {"advice": {n: advice_record(ev, n) for n in names}, "regimes": {n: profiles.scene(n).regime for n in names},
            "models": list(ev.models)}


def _catalogue_facts(ev, rows) -> dict:
    """The references' state (:func:`reports.facts.catalogue_state`) from the ground-truth rows;
    the store's size when the references are the stored ones."""
    from .facts import catalogue_state, store_size

    refs = ev.refs
    threads = {refs.get(r["scene"]).result.stats.get("threads") for r in rows}
    return catalogue_state(rows, threads, None if refs.fresh else store_size(refs.data_dir))
