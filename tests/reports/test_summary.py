"""The summary table's cheapest model is advise's, and its numbers are the comparisons'."""

import re
import warnings

import numpy as np
import pytest

import profiles
from bssrdf_ref import Medium
from bssrdf_ref.cli import main
from bssrdf_ref.models import get_model
from reports.summary import COST_ORDER, advise, advise_medium, nearest_scene


def test_table_has_every_scene_with_a_reference(tiny_report, subset):
    rows = tiny_report["summary"]["scene_rows"]
    assert [r["scene"] for r in rows] == [n for n in profiles.scene_names() if n in subset]
    assert len(tiny_report["summary"]["model_rows"]) == len(subset) * len(COST_ORDER)


def test_cheapest_model_is_advise(tiny_report):
    ev = tiny_report["evaluator"]
    for r in tiny_report["summary"]["scene_rows"]:
        for tol, key in ((0.05, "within_5"), (0.10, "within_10")):
            assert r[key] == advise(ev, r["scene"], tol).model


def test_advise_takes_the_first_model_in_cost_order_within_tolerance(tiny_report, subset):
    ev = tiny_report["evaluator"]
    for n in subset:
        for tol in (0.05, 0.1, 0.3, 1.0):
            a = advise(ev, n, tol)
            rms = {m: ev.comparison(m, n).rms_rel_error for m in COST_ORDER}
            ok = [m for m in COST_ORDER if np.isfinite(rms[m]) and rms[m] <= tol]
            assert a.model == (ok[0] if ok else None)


def test_table_numbers_are_the_comparisons(tiny_report, tiny_refs):
    for row in tiny_report["summary"]["model_rows"][:12]:
        ref = tiny_refs.get(row["scene"])
        m = get_model(row["model"])
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            c = profiles.compare(profiles.model_curve(m, ref), ref, total=profiles.model_total(m, ref))
        assert np.isclose(row["rms_rel_error"], c.rms_rel_error, equal_nan=True)
        assert np.isclose(row["max_rel_error"], c.max_rel_error, equal_nan=True)
        assert np.isclose(row["total_rel_error"], c.total_rel_error)


def test_markdown_and_html_tables_are_written(tiny_report):
    out = tiny_report["out_dir"]
    md = (out / "summary.md").read_text()
    assert "| paper-sa0p01-t0-eta1 |" in md and "cheapest ≤ 5%" in md
    assert "<table" in (out / "summary.html").read_text()
    assert (out / "summary.csv").read_text().startswith("scene,model,")


def test_cli_advise_agrees_with_the_table(tiny_report, tiny_refs, subset, monkeypatch, capsys):
    def fake_load(name, data_dir=None):
        ref = tiny_refs.get(name) if name in subset else None
        if ref is None:
            raise ValueError(f"no stored reference for scene {name!r}")
        return ref

    monkeypatch.setattr(profiles, "load", fake_load)
    for r in tiny_report["summary"]["scene_rows"][:4]:
        assert main(["advise", "--scene", r["scene"], "--tolerance", "0.1"]) == 0
        out = capsys.readouterr().out
        chosen = re.findall(r"^\s+(\S+)\s+\S+\s+<-$", out, flags=re.M)
        assert chosen == ([r["within_10"]] if r["within_10"] else [])
    # a medium equal to a catalogue scene's uses that scene
    assert main(["advise", "--material", "skin1", "--channel", "g"]) == 0
    out = capsys.readouterr().out
    assert "using catalogue scene jensen-skin1-g-t0" in out and "which matches" in out
    # no scene near and tracing refused: one line, exit 2
    assert main(["advise", "--sigma-s", "1", "--sigma-a", "0.02", "--eta", "2", "--no-trace"]) == 2
    assert "no catalogue scene with a reference is near" in capsys.readouterr().err
    # no scene near: traced, and said so
    assert main(["advise", "--sigma-s", "1", "--sigma-a", "0.02", "--eta", "2", "--time-limit", "2"]) == 0
    out, err = capsys.readouterr()
    assert "tracing the medium itself" in err and "advice from a run traced for it now" in out
    assert main(["advise", "--sigma-s", "1", "--sigma-a", "0.02", "--eta", "2", "--time-limit", "-3"]) == 2


def test_nearest_scene(tiny_refs):
    name, t, why = nearest_scene(tiny_refs, Medium(0.9, 0.1), 55.0)
    assert name == "map-ap0p9-t60-eta1" and why is None and t["theta_i"] == 5.0
    name, t, why = nearest_scene(tiny_refs, Medium(0.9, 0.1), 20.0)
    assert name is None and "|Δθi| = 20° > 10°" in why


def test_advise_errors(tiny_report, subset):
    ev = tiny_report["evaluator"]
    with pytest.raises(ValueError, match="tolerance"):
        advise(ev, subset[0], -1)
    with pytest.raises(ValueError, match="no usable reference"):
        advise(ev, "paper-sa0p01-t45-eta1")
    with pytest.raises(ValueError, match="scene must be one of"):
        advise(ev, "no-such-scene")
    with pytest.raises(ValueError, match="near"):
        advise_medium(ev, Medium(1.0, 0.02, eta=2.0), trace=False)
    with pytest.raises(ValueError, match="time limit"):
        advise_medium(ev, Medium(1.0, 0.02, eta=2.0), time_limit=-1.0)


def test_advise_traces_a_medium_no_scene_is_near(tiny_report):
    """No catalogue scene near: the medium is traced (a time limit keeps it short), the advice is
    given on that run and says so; the comparisons are those of the traced reference."""
    ev = tiny_report["evaluator"]
    lines = []
    a = advise_medium(ev, Medium(1.0, 0.2, g=0.3, eta=1.15), 20.0, tolerance=0.5, time_limit=3.0, progress=False,
                      log=lines.append)
    assert "tracing the medium itself" in lines[0]
    assert "advice from a run traced for it now" in a.via and a.scene == "traced-medium"
    ref = ev.refs.get("traced-medium")
    assert ref.result.stats["target"]["error"] == 0.03 and ref.scene.medium.eta == 1.15
    assert a.bins > 0 and any(st == "ok" for _, _, st in a.candidates)
    for m, r, st in a.candidates:
        if st == "ok":
            assert r == pytest.approx(ev.comparison(m, "traced-medium").rms_rel_error)


def test_a_non_finite_error_is_not_shown_as_not_compared():
    """profiles.compare makes a NaN or infinite model bin an infinite error: the tables say so."""
    from reports.summary import _colour, _pct_cell

    assert _pct_cell(float("inf")) == "non-finite"
    assert _pct_cell(None) == _pct_cell(float("nan")) == "n/a"
    assert _colour(float("inf")) == _colour(10.0) != _colour(None)
