"""index.html shows every file the report wrote; missing references give notes, not crashes."""

import re
import shutil

from reports import build_reports, family_of
from reports.common import ReferenceSet


def test_index_references_every_figure_file(tiny_report):
    out = tiny_report["out_dir"]
    html = (out / "index.html").read_text()
    links = set(re.findall(r"(?:src|href)='([^'#]+)'", html))
    written = {p.name for f in tiny_report["figures"] for p in f.files}
    images = {n for n in written if n.endswith((".png", ".pdf"))}  # (ground-truth adds its .md and .csv)
    assert images == {p.name for p in out.glob("*.png")} | {p.name for p in out.glob("*.pdf")}
    assert {"ground-truth.md", "ground-truth.csv"} <= written
    assert written <= links
    assert {"summary.md", "summary.html", "summary.csv"} <= links
    assert all((out / link).exists() for link in links)
    for f in tiny_report["figures"]:
        assert f"id='{f.name}'" in html


def test_only_rebuilds_one_family_and_keeps_the_others(tiny_report, tiny_refs, tmp_path):
    shutil.copytree(tiny_report["out_dir"] / ".cache", tmp_path / ".cache")  # the model totals, not integrated again
    build_reports(out_dir=tmp_path, refs=tiny_refs, only=["summary"], log=lambda *a: None)
    build_reports(out_dir=tmp_path, refs=tiny_refs, only=["appearance-glow"], log=lambda *a: None)
    html = (tmp_path / "index.html").read_text()
    assert "appearance-glow.png" in html and "appearance-swatches.png" in html and "summary.md" in html
    assert not list(tmp_path.glob("paper-*.png"))
    assert family_of("paper-profiles-t45-eta1") == "paper"


def test_missing_references_give_notes_not_a_crash(tmp_path):
    refs = ReferenceSet(data_dir=tmp_path / "empty", progress=False)
    # (the tiny report has families with every panel missing too: paper θi = 45°, most map cells)
    res = build_reports(out_dir=tmp_path / "out", refs=refs, only=["summary", "appearance", "accuracy-speed"],
                        log=lambda *a: None)
    assert res["figures"] and all(f.notes for f in res["figures"])
    assert res["summary"]["scene_rows"] == []
    html = (tmp_path / "out" / "index.html").read_text()
    assert "without a usable reference" in html and "Note:" in html
    for f in res["figures"]:
        assert all(p.exists() for p in f.files)


def test_a_failing_family_is_reported_and_the_others_are_built(tiny_report, tiny_refs, tmp_path, monkeypatch):
    from reports import stability_maps

    def broken(ev, out_dir):
        raise RuntimeError("boom")

    monkeypatch.setattr(stability_maps, "build", broken)
    shutil.copytree(tiny_report["out_dir"] / ".cache", tmp_path / ".cache")
    res = build_reports(out_dir=tmp_path, refs=tiny_refs, only=["stability", "summary"], log=lambda *a: None)
    assert list(res["failed"]) == ["stability"] and "boom" in res["failed"]["stability"]
    html = (tmp_path / "index.html").read_text()
    assert "The stability family failed" in html and "summary.md" in html


def test_the_page_opens_with_what_the_report_found(tiny_report, figures):
    """Before the first section: the claim per panel (from the paper figures' findings), the
    references' state and the table per regime, each linking to its section; the reasons the
    models err are written once, not beside every figure."""
    from reports import facts
    from reports import paper_profiles as pp

    html = (tiny_report["out_dir"] / "index.html").read_text()
    opening = html.split("<section id='findings'>", 1)[1].split("</section>", 1)[0]
    assert html.index("<section id='findings'>") < html.index("<h2 id='paper'>")
    for anchor in ("#paper", "#ground-truth", "#summary"):
        assert f"href='{anchor}'" in opening
    names = [pp.figure_name(t, e) for t, e, _ in pp.CASES]
    findings = [f for name in names for f in pp.claim_findings(figures[name].data)]
    held = sum(f["holds"] for f in findings)
    assert f"holds in {held} of {len(findings)} panels" in opening
    for f in findings:
        assert f"{100 * f['dd_rms']:.1f}% vs {100 * f['best_diffusion_rms']:.1f}%" in opening
    assert opening.count("<td>no finding</td>") == 3 * len(pp.CASES) - len(findings)
    rows = tiny_report["summary"]["scene_rows"]
    assert f"<td>{rows[0]['regime']}</td>" in opening
    assert "meet their whole target" not in opening  # fresh fixed-budget traces have no target
    assert "traced to a fixed photon budget" in opening
    assert html.count(pp.KNOWN_REASONS[:60]) == 1
    assert facts.CLAIM_NOTE[1:40] in opening
