"""``reports/out/index.html``: every figure and table of the last report runs, in one page.

Each family's section is kept in ``out/manifest.json``, so ``--only NAME`` rebuilds one family and
the index still shows the others (sections whose files are gone are dropped).
"""

from __future__ import annotations

import datetime as _dt
import html
import json
from pathlib import Path

__all__ = ["figure_section", "summary_section", "write_index", "relative", "MANIFEST"]

MANIFEST = "manifest.json"
_ORDER = ("paper", "accuracy-speed", "stability", "emergence", "appearance", "summary", "slab", "sphere", "lit-sphere",
          "render",
          "ground-truth")

_CSS = """
body{font-family:system-ui,sans-serif;margin:1.5em auto;padding:0 1em;max-width:1500px;color:#222;line-height:1.4}
h1{font-size:1.5em}h2{border-bottom:1px solid #ccc;padding-bottom:.2em;margin-top:2em}
img{box-sizing:border-box}figure{margin:1.2em 0}figcaption{font-size:.9em;color:#444;max-width:1100px}
.row{display:flex;gap:1.2em;align-items:flex-start}.row>a{flex:0 0 68%;min-width:0}
.row img{display:block;width:100%;height:auto;border:1px solid #ddd}
.side{flex:1 1 0;min-width:0;font-size:.85em}
@media (max-width:1000px){.row{flex-direction:column}.row>a{flex:none;width:100%}}
img.full{max-width:100%;height:auto;border:1px solid #ddd}
.note{color:#a33;font-size:.9em}.scroll{max-height:640px;overflow:auto;border:1px solid #ddd}
table.summary{border-collapse:collapse;font-size:12px}
table.summary td,table.summary th{border:1px solid #ccc;padding:2px 5px;text-align:right}
table.summary td:first-child{text-align:left}table.summary th{position:sticky;top:0;background:#f4f4f4}
.files{font-size:.8em}
nav ul{margin:.3em 0;padding-left:1.2em;columns:2;column-gap:2em}nav li{margin:.1em 0}
.facts-row{display:flex;flex-wrap:wrap;gap:1em 2.5em;align-items:flex-start}.facts-row>div{flex:0 0 auto;max-width:100%}
.facts-row h3{margin:.4em 0;font-size:1.05em}.facts-row p{width:0;min-width:100%;margin:.2em 0 .5em}
table.facts{border-collapse:collapse;font-size:12px}
table.facts td,table.facts th{border:1px solid #ccc;padding:2px 4px;text-align:left}
table.facts th{background:#f4f4f4}table.facts td.yes{background:#e5f5e0}
p.lead{max-width:1100px}
"""


def relative(p, out_dir) -> str:
    """The path of ``p`` relative to ``out_dir``, as the page links it."""
    return Path(p).resolve().relative_to(Path(out_dir).resolve()).as_posix()


_rel = relative


def figure_section(family: str, title: str, figs, out_dir, lead: str = "") -> dict:
    out_dir = Path(out_dir)
    items = []
    for f in figs:
        items.append({"name": f.name, "title": f.title, "caption": f.caption, "notes": list(f.notes),
                      "files": [_rel(p, out_dir) for p in f.files], "side": f.html_side})
    return {"family": family, "title": title, "lead": lead, "figures": items, "html": ""}


def summary_section(summary_out: dict, out_dir) -> dict:
    out_dir = Path(out_dir)
    return {"family": "summary", "title": "Summary table", "lead": "", "figures": [],
            "files": [_rel(p, out_dir) for p in summary_out["files"]], "html": summary_out["html"]}


def _section_html(sec: dict) -> str:
    e = html.escape
    H = [f"<h2 id='{e(sec['family'])}'>{e(sec['title'])}</h2>"]
    if sec.get("lead"):
        H.append(f"<p class='lead'>{e(sec['lead'])}</p>")
    for f in sec["figures"]:
        png = next((p for p in f["files"] if p.endswith(".png")), None)
        links = " · ".join(f"<a href='{e(p)}'>{e(p)}</a>" for p in f["files"])
        H.append(f"<figure id='{e(f['name'])}'><h3>{e(f['title'])}</h3>")
        if f.get("side"):
            H.append(f"<div class='row'><a href='{e(png)}'><img src='{e(png)}' alt='{e(f['title'])}'></a>"
                     f"<div class='side'>{f['side']}</div></div>")
        else:
            H.append(f"<a href='{e(png)}'><img class='full' src='{e(png)}' alt='{e(f['title'])}'></a>")
        H.append(f"<figcaption>{e(f['caption'])}<div class='files'>{links}</div></figcaption>")
        H += [f"<p class='note'>Note: {e(n)}</p>" for n in f["notes"]]
        H.append("</figure>")
    if sec.get("files"):
        H.append("<p class='files'>" + " · ".join(f"<a href='{e(p)}'>{e(p)}</a>" for p in sec["files"]) + "</p>")
    if sec.get("html"):
        H.append(sec["html"])
    return "\n".join(H)


def _findings_html(secs: dict) -> str:
    """The page's opening: the verdicts the families found (:mod:`reports.facts`), each part from
    the section that made it, or a line saying which family to build for it."""
    from . import facts

    e = html.escape

    def found(fam):
        return secs.get(fam, {}).get("facts")

    def missing(fam):
        return f"<p class='note'>Not in this report: build the {e(fam)} family (bssrdf-ref report --only {e(fam)}).</p>"

    parts = []
    claim = found("paper")
    if claim is not None:
        held, n = facts.claim_count(claim["claim"])
        parts.append(f"<div><h3><a href='#paper'>The slides' claim</a> holds in {held} of {n} panels</h3>"
                     f"<p class='files'>{e(facts.CLAIM_NOTE[:1].upper() + facts.CLAIM_NOTE[1:])}.</p>"
                     + facts.html_table(facts.claim_rows(claim["claim"]), mark_yes=True) + "</div>")
    else:
        parts.append("<div><h3>The slides' claim</h3>" + missing("paper") + "</div>")
    cat = found("ground-truth")
    parts.append("<div><h3><a href='#ground-truth'>The references</a></h3>"
                 + (facts.html_table(facts.catalogue_lines(cat["catalogue"]), head=False) if cat else
                    missing("ground-truth")) + "</div>")
    adv = found("summary")
    if adv is not None:
        parts.append(f"<div><h3><a href='#summary'>Per regime</a>: the lowest RMS error of the {len(adv['models'])} "
                     "models, and the cheapest within 5%</h3>"
                     + facts.html_table(facts.regime_rows(adv["advice"], adv["regimes"]))
                     + f"<p class='files'>{e(facts.labels_note(adv['models']))}</p></div>")
    else:
        parts.append("<div><h3>Per regime</h3>" + missing("summary") + "</div>")
    slab = found("slab")
    if slab is not None:
        parts.append("<div><h3><a href='#slab'>Thin slabs</a>: where the models stop holding</h3>"
                     + "".join(f"<p>{e(t)}</p>" for t in facts.slab_sentences(slab["slab"]))
                     + facts.html_table(facts.slab_rows(slab["slab"]))
                     + f"<p class='files'>{e(facts.SLAB_NOTE[:1].upper() + facts.SLAB_NOTE[1:])}.</p></div>")
    else:
        parts.append("<div><h3>Thin slabs</h3>" + missing("slab") + "</div>")
    sphere = found("sphere")
    if sphere is not None:
        parts.append("<div><h3><a href='#sphere'>Spheres</a>: where each model passes 5% as R shrinks</h3>"
                     + "".join(f"<p>{e(t)}</p>" for t in facts.sphere_sentences(sphere["sphere"]))
                     + facts.html_table(facts.sphere_rows(sphere["sphere"]))
                     + f"<p class='files'>{e(facts.SPHERE_NOTE[:1].upper() + facts.SPHERE_NOTE[1:])}.</p></div>")
    else:
        parts.append("<div><h3>Spheres</h3>" + missing("sphere") + "</div>")
    emerge = found("emergence")
    if emerge is not None:
        from .emergence_figures import companion_rows, sentences

        parts.append("<div><h3><a href='#emergence'>Emerging light</a>: where it is diffuse (pbrt's S_w)</h3>"
                     + "".join(f"<p>{e(t)}</p>" for t in sentences(emerge["emergence"]))
                     + (facts.html_table(companion_rows(emerge["emergence"])) if emerge["emergence"]["companion"]
                        else "") + "<p class='files'>Per cell: <a href='emergence.md'>emergence.md</a>.</p></div>")
    else:
        parts.append("<div><h3>Emerging light</h3>" + missing("emergence") + "</div>")
    return ("<section id='findings'><h2>What the report finds</h2><div class='facts-row'>" + "".join(parts)
            + "</div></section>")


def _files_exist(sec: dict, out_dir: Path) -> bool:
    files = [p for f in sec["figures"] for p in f["files"]] + list(sec.get("files", []))
    return all((out_dir / p).exists() for p in files)


def write_index(out_dir, sections: dict, data_dir: str = "", fresh: bool = False, missing=(), seconds=None,
                failed=None) -> Path:
    """Merge ``sections`` into the manifest and write ``index.html``; return its path."""
    out_dir = Path(out_dir)
    man_path = out_dir / MANIFEST
    try:
        man = json.loads(man_path.read_text()) if man_path.exists() else {}
    except (OSError, json.JSONDecodeError):
        man = {}
    secs = dict(man.get("sections", {}))
    stamp = _dt.datetime.now().isoformat(timespec="seconds")
    for fam, sec in sections.items():
        secs[fam] = dict(sec, built=stamp, data_dir=data_dir, fresh=fresh)
    secs = {k: v for k, v in secs.items() if _files_exist(v, out_dir)}
    man = {"sections": secs, "missing": list(missing), "updated": stamp}
    man_path.write_text(json.dumps(man, indent=1, ensure_ascii=False), encoding="utf-8")
    e = html.escape
    ordered = [secs[k] for k in _ORDER if k in secs] + [v for k, v in secs.items() if k not in _ORDER]
    H = ["<!doctype html><html lang='en'><head><meta charset='utf-8'><title>bssrdf-ref reports</title>",
         f"<style>{_CSS}</style></head><body>",
         "<h1>bssrdf-ref: analytic BSSRDF models against the photon-traced half-space</h1>",
         "<p>Rd(x, y): exitance per unit area per unit incident power, specular excluded (docs/design.md §1). "
         f"Built {e(stamp)}"
         + (f" in {seconds:.0f} s" if seconds is not None else "")
         + (" from <b>fresh, small-budget traces</b>" if fresh else f" from the stored references in {e(data_dir)}")
         + ".</p>",
         "<nav><ul>" + "".join(f"<li><a href='#{e(s['family'])}'>{e(s['title'])}</a></li>" for s in ordered)
         + "</ul></nav>", _findings_html(secs)]
    for fam, msg in (failed or {}).items():
        H.append(f"<p class='note'><b>The {e(fam)} family failed in this run</b>; its previous output, if any, is "
                 f"shown below.</p><pre class='note'>{e(msg)}</pre>")
    if missing:
        H.append(f"<details><summary class='note'>{len(missing)} scene(s) without a usable reference "
                 "(left out of the figures and tables)</summary><ul>"
                 + "".join(f"<li class='note'>{e(m)}</li>" for m in missing) + "</ul></details>")
    H += [_section_html(s) for s in ordered]
    H.append("</body></html>")
    p = out_dir / "index.html"
    p.write_text("\n".join(H), encoding="utf-8")
    return p
