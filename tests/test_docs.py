"""The README and the docs pages say what the code and the stored data say now (issue 29).

- ``docs/cli.md`` is what :func:`bssrdf_ref.cli_docs.render` makes of the parsers, and it names
  every option of every subcommand.
- Every generated block (``<!-- facts:NAME -->``) of the README and ``docs/*.md`` is what
  :mod:`reports.facts` makes of the stored references now: the words exactly, every number within
  one unit of its last printed digit (round-off on another machine passes, a changed figure does
  not). The figures the README had drifted to are among the cases the check must catch.
- Outside generated blocks and code, the README and the docs pages that describe the suite as it is
  state no figure about the stored data or the report (a count of panels, scenes or bins, a model's
  error, a tracing time, the store's size): such prose could only drift. The pages that are
  records of a past change (``docs/changes.md``, the pages the ``docs/*_change.py`` scripts write)
  and the generated pages are not held to it.
- The kernel compile time is stated once, in ``montecarlo.compiled``'s docstring.

The facts need every model evaluated on every stored reference (about a minute on 2 cores); they
are read from and left in the report's evaluation cache (``reports/out/.cache``, keyed on every
source and value they depend on), so after ``make reports`` they take seconds.
"""

import re
from pathlib import Path

import pytest

from bssrdf_ref import cli_docs
from bssrdf_ref.cli import build_parser
from bssrdf_ref.numtext import text_differences
from reports import facts as facts_mod

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
#: the pages that describe the suite as it is (the rest of docs/: records of past changes, and pages
#: that their own scripts generate and test)
CURRENT = ["README.md", "docs/references.md", "docs/tracing.md", "docs/tolerances.md", "docs/advise.md",
           "docs/rendering.md", "docs/validate.md", "docs/distributed.md", "docs/conventions.md"]
#: the forms a figure about the stored data or the report takes in prose; the figures the README had
#: drifted to (issue 29) are written in these forms
DATA_FIGURES = {
    "a count of panels, scenes, references or bins": r"\b\d[\d,]* of (?:the )?\d[\d,]* (?:paper )?"
                                                     r"(?:panels|scenes|references|(?:counted |panel )?bins)\b",
    "a number of scenes, references or bins": r"\b\d{2,}[\d,]* (?:scenes|references|counted bins|panel bins)\b",
    "a model's error or a share, in percent": r"\d+(?:\.\d+)?% (?:RMS|against|of the (?:panel|counted) bins)\b",
    "the store's size": r"\b\d+(?:\.\d+)? ?(?:kB|MB|GB)\b",
    "a tracing or compile time": r"\b(?:took|takes|about|in) \d+(?:\.\d+)? ?(?:s|min|CPU seconds|seconds)\b"
                                 r"|\b\d+(?:\.\d+)? min of tracing",
}
#: a compile time stated in words: "compil... 22 s", "compil... about 40 CPU seconds"
COMPILE_TIME = re.compile(r"compil[^.]*?~?\d+(?:\.\d+)? ?(?:CPU )?s(?:econds)?\b", re.I | re.S)


# ---- the CLI page -------------------------------------------------------------------------------
def test_the_cli_page_is_what_the_parsers_give():
    page = (ROOT / "docs" / "cli.md").read_text(encoding="utf-8")
    assert page == cli_docs.render(), "docs/cli.md is stale: run python -m bssrdf_ref.cli_docs"


def test_the_cli_page_names_every_option_of_every_subcommand():
    """Read from the parsers, not from the renderer: a group or an option it skipped would show here."""
    page = (ROOT / "docs" / "cli.md").read_text(encoding="utf-8")
    parser = build_parser()
    sub = next(a for a in parser._actions if a.__class__.__name__ == "_SubParsersAction")
    missing = []
    for name, sp in sub.choices.items():
        section = page.split(f"### `bssrdf-ref {name}`", 1)[1].split("\n### ", 1)[0]
        for a in sp._actions:
            for opt in a.option_strings:
                if opt not in ("-h", "--help") and f"`{opt}" not in section and f", {opt}" not in section:
                    missing.append(f"{name} {opt}")
    assert not missing, f"docs/cli.md misses {missing}"
    for opt in ("--target-total", "--target-flagged", "--scheduler", "--grid", "--strip-width"):
        assert f"`{opt} " in page.split("### `bssrdf-ref trace`", 1)[1]


def test_a_changed_option_makes_the_cli_page_stale(monkeypatch):
    """The page check sees a new option (a parser that grew one after the page was written)."""
    import bssrdf_ref.cli_docs as cd

    real = cd.build_parser

    def grown():
        p = real()
        sub = next(a for a in p._actions if a.__class__.__name__ == "_SubParsersAction")
        sub.choices["total"].add_argument("--new-option", help="an option the page does not know")
        return p

    monkeypatch.setattr(cd, "build_parser", grown)
    text = cd.render()
    assert "`--new-option NEW_OPTION`" in text
    assert text != (ROOT / "docs" / "cli.md").read_text(encoding="utf-8")


# ---- the generated blocks -------------------------------------------------------------------------
@pytest.fixture(scope="module")
def facts():
    return facts_mod.collect()


def test_the_readme_states_its_findings_in_a_generated_block():
    text = README.read_text(encoding="utf-8")
    assert "findings" in facts_mod.blocks_in(text), "the README has no <!-- facts:findings --> block"
    assert set(facts_mod.blocks_in(text)) <= set(facts_mod.BLOCKS)


def test_every_generated_block_is_what_the_data_give(facts):
    stale = facts_mod.stale_blocks(facts)
    assert not stale, "generated blocks differ from the data (run python -m reports.facts):\n" + "\n".join(stale)


def _drifted(facts, what):
    """A copy of ``facts`` with one figure set to what the README said before issue 29."""
    import copy

    f = copy.deepcopy(facts)
    claim = {c["scene"]: c for c in f["claim"]}
    cat = f["catalogue"]
    if what == "the claim in 9 of the 18 panels":
        next(c for c in f["claim"] if c["holds"])["holds"] = False
    elif what == "σa = 1, 45°, η = 1 at 106.5% against 111.5%":
        claim["paper-sa1-t45-eta1"].update(dd_rms=1.065, best_diffusion_rms=1.115)
    elif what == "σa = 0.1, 45°, η = 1.3 not holding, 42.6% against 42.2%":
        claim["paper-sa0p1-t45-eta1p3"].update(holds=False, dd_rms=0.426, best_diffusion_rms=0.422)
    elif what == "78% of the panel bins at their target":
        cat["paper_met"] = round(0.78 * cat["paper_counted"])
    elif what == "the slowest reference at 50 s":
        cat["slowest"][1] = 50.0
    elif what == "a store of 27 MB":
        cat["store_bytes"] = 27_000_000
    return f


STALE = ("the claim in 9 of the 18 panels", "σa = 1, 45°, η = 1 at 106.5% against 111.5%",
         "σa = 0.1, 45°, η = 1.3 not holding, 42.6% against 42.2%", "78% of the panel bins at their target",
         "the slowest reference at 50 s", "a store of 27 MB")


@pytest.mark.parametrize("what", STALE)
def test_the_block_check_catches_a_figure_the_readme_had_drifted_to(facts, what):
    """Each stale figure of the README before issue 29, put into the facts, gives a block that the
    check tells from the README's."""
    readme = facts_mod.blocks_in(README.read_text(encoding="utf-8"))["findings"]
    stale = facts_mod.render_block("findings", _drifted(facts, what))
    assert text_differences(stale, readme), f"a block with {what} passes the check"


def test_the_block_check_passes_round_off(facts):
    """One unit in the last printed digit of a figure is round-off, not drift."""
    body = facts_mod.render_block("findings", facts)
    m = re.search(r"(\d+\.\d)% vs", body)
    nudged = body[:m.start(1)] + f"{float(m[1]) + 0.1:.1f}" + body[m.end(1):]
    assert nudged != body and text_differences(body, nudged) == []


def test_the_catalogue_figures_come_from_the_manifests(facts):
    """The state the block states, counted again from the stored manifests themselves."""
    import json

    import profiles

    rows = [json.loads((profiles.DATA_DIR / f"{n}.json").read_text())["stats"] for n in profiles.scene_names()]
    c = facts["catalogue"]
    assert c["scenes"] == len(rows) == len(profiles.scene_names())
    assert c["met"] == sum(r["target"]["met"] for r in rows)
    assert c["flagged"] == sum(r["target"]["bins_flagged"] for r in rows)
    assert c["counted"] == sum(r["target"]["bins_counted"] for r in rows)
    assert c["minutes"] == pytest.approx(sum(r["runtime_s"] for r in rows) / 60, rel=1e-9)
    assert c["slowest"][1] == pytest.approx(max(r["runtime_s"] for r in rows), rel=1e-9)
    assert c["store_bytes"] == sum(p.stat().st_size for p in profiles.DATA_DIR.iterdir() if p.is_file())


# ---- prose -------------------------------------------------------------------------------------
def _prose(text: str) -> str:
    """``text`` without its generated blocks, fenced code, inline code and links' targets."""
    text = re.sub(r"<!-- facts:([a-z-]+) -->.*?<!-- /facts:\1 -->", "", text, flags=re.S)
    text = re.sub(r"```.*?```", "", text, flags=re.S)
    text = re.sub(r"`[^`]*`", "", text)
    return " ".join(re.sub(r"\]\([^)]*\)", "]", text).split())


def data_figures(text: str) -> list[str]:
    """The figures about the data or the report that ``text``'s prose states."""
    prose = _prose(text)
    return [f"{what}: {m.group()!r}" for what, rx in DATA_FIGURES.items() for m in re.finditer(rx, prose)]


def test_prose_states_no_figure_about_the_data():
    found = {p: data_figures((ROOT / p).read_text(encoding="utf-8")) for p in CURRENT}
    found = {p: f for p, f in found.items() if f}
    assert not found, f"figures about the data outside a generated block: {found}"


def test_the_prose_check_catches_the_figures_the_readme_had_drifted_to():
    """The README as it was before issue 29 fails the check above on each of its stale figures."""
    old = ("the directional dipole comes closer than the diffusion models in 9 of the 18\npanels. "
           "78% of the panel bins with Rd ≥ 1e-8 are at 1% or better. (directional dipole 106.5% RMS "
           "against quantized diffusion's 111.5%). The slowest, the σa = 1 panel at 60°, took 50 s of its 120. "
           "The whole catalogue, 153 scenes, takes 12.4 min of tracing; the stored data are 27 MB.")
    found = " ".join(data_figures(old))
    for figure in ("9 of the 18 panels", "78% of the panel bins", "106.5% RMS", "took 50 s", "153 scenes", "12.4 min",
                   "27 MB"):
        assert figure in found, figure
    assert data_figures("`it takes 12 s` in code, ```\n40 of 40 bins\n``` in a block") == []


def test_the_compile_time_is_stated_once():
    """In montecarlo.compiled's docstring; the Makefile and the README point there."""
    import montecarlo.compiled

    assert COMPILE_TIME.search(montecarlo.compiled.__doc__)
    for page in ("README.md", "Makefile", "docs/references.md"):
        text = (ROOT / page).read_text(encoding="utf-8")
        assert not COMPILE_TIME.search(text), f"{page} states a compile time: {COMPILE_TIME.search(text).group()!r}"
    assert COMPILE_TIME.search("the kernels are compiled (~22 s on one core)")
    assert COMPILE_TIME.search("compiles the tracer's numba kernels (about 40 CPU seconds)")
