"""``advise`` on a slab (issue 27, deliverable 6): the cheapest model whose RMS relative error is
within the tolerance on every side asked, a model without a transmittance never the answer for the
bottom face, from the slab scene nearest in (α', θi, η, g, τ, η below) by ``NEAR_SLAB`` or from a
run traced for the medium and thickness; bad input refused at once.

Slab references are not stored yet: the scene's reference is a short run of its own medium and slab
(128,000 photons), given to the command in place of the stored one; the medium's own trace is the
command's, with a short time limit, on an empty data directory."""

import math
import re
from pathlib import Path

import pytest

import profiles
from bssrdf_ref.models import get_model, model_names
from reports.common import ReferenceSet
from reports.summary import NEAR, NEAR_SLAB, SLAB_COST_ORDER, SLAB_MODELS, cost_order

SCENE = "slab-ap0p9-tau2-t0-eta1p3"  # σs 0.9, σa 0.1, η 1.3, T = τ = 2
MEDIUM = ["--sigma-s", "0.9", "--sigma-a", "0.1", "--eta", "1.3"]


@pytest.fixture(scope="module")
def quick_ref():
    sc = profiles.scene(SCENE)
    return profiles.Reference(sc, profiles.trace_scene(sc, progress=False, photons=128_000))


@pytest.fixture()
def stored_slab(quick_ref, monkeypatch, tmp_path):
    """The command reads ``quick_ref`` as the scene's stored reference; every other scene is missing
    (an empty data directory, ``--data``)."""
    original = ReferenceSet._load

    def load(self, name):
        return quick_ref if name == SCENE else original(self, name)

    monkeypatch.setattr(ReferenceSet, "_load", load)
    return ["--data", str(tmp_path)]


_ROW = re.compile(r"^    (\S+)\s+(.*?)(  <-)?$")


def _table(out: str) -> dict:
    """{model: ([cell per side], chosen)} of the advice's listing (its rows: four spaces, a model)."""
    rows = {}
    for ln in out.splitlines():
        m = _ROW.match(ln)
        if m and m.group(1) in model_names():
            cells = re.findall(r"(\d+\.\d+%|no transmittance|timeout|error)", m.group(2))
            rows[m.group(1)] = (cells, bool(m.group(3)))
    return rows


def _pct(cell: str) -> float:
    return float(cell.rstrip("%")) / 100 if cell.endswith("%") else math.nan


@pytest.mark.filterwarnings("ignore::bssrdf_ref.models.DomainWarning")
def test_both_sides_need_a_transmittance(stored_slab, quick_ref, run_cli):
    """With a tolerance every model meets, the answer for both sides is the cheapest model with a
    transmittance (the multipole), for the top face alone the cheapest of all (Burley); the listing's
    errors are profiles.compare's of each model's bin averages on each face."""
    code, out, err = run_cli(["advise", "--scene", SCENE, "--tolerance", "0.99", *stored_slab])
    assert code == 0, err
    rows = _table(out)
    assert list(rows) == cost_order(SLAB_MODELS, SLAB_COST_ORDER)
    assert out.splitlines()[0].startswith(f"multipole: the cheapest model within 99% RMS relative error on both "
                                          f"sides of scene {SCENE} (slab T=2)")
    assert [m for m, (_, chosen) in rows.items() if chosen] == ["multipole"]
    for m, (cells, _) in rows.items():
        model = get_model(m)
        for side, cell in zip(("reflect", "transmit"), cells):
            if not model.supports(quick_ref.scene.geometry, side):
                assert cell == "no transmittance", (m, side)
                continue
            c = profiles.compare(profiles.model_curve(model, quick_ref, side=side), quick_ref, side=side)
            assert cell == f"{100 * c.rms_rel_error:.1f}%", (m, side, cell)
    code, out, _ = run_cli(["advise", "--scene", SCENE, "--tolerance", "0.99", "--side", "reflect", *stored_slab])
    assert code == 0 and out.startswith(f"burley: the cheapest model within 99% RMS relative error on the reflect "
                                        "side")


def test_the_answer_is_the_first_model_within_the_tolerance_on_every_side(stored_slab, run_cli):
    """At a tolerance between two models' worst-side errors the answer moves to the cheaper one that
    meets it on every side asked; below every error there is no answer, and the closest is named."""
    _, out, _ = run_cli(["advise", "--scene", SCENE, "--tolerance", "0.99", "--side", "reflect", *stored_slab])
    rms = {m: _pct(cells[0]) for m, (cells, _) in _table(out).items()}
    best = min(rms, key=rms.get)
    tol = rms[best] + 0.0005  # the printed value is rounded to 0.1%
    want = next(m for m in cost_order(SLAB_MODELS, SLAB_COST_ORDER) if rms[m] <= tol)
    _, out, _ = run_cli(["advise", "--scene", SCENE, "--tolerance", f"{tol:.6f}", "--side", "reflect", *stored_slab])
    assert out.startswith(f"{want}: the cheapest model within")
    low = 0.5 * min(rms.values())
    _, out, _ = run_cli(["advise", "--scene", SCENE, "--tolerance", f"{low:.6f}", "--side", "reflect", *stored_slab])
    assert out.startswith("no model is within") and f"the closest is {best}" in out


def test_a_medium_near_a_slab_scene_is_answered_from_it(stored_slab, run_cli):
    """τ = 2.2 is within a quarter octave of the scene's τ = 2 (|Δlog2 τ| = 0.138); the first line names
    the scene and every term's distance, the thickness among them."""
    code, out, err = run_cli(["advise", *MEDIUM, "--thickness", "2.2", "--no-trace", "--tolerance", "0.99",
                              *stored_slab])
    assert code == 0, err
    first = out.splitlines()[0]
    assert first.startswith(f"using catalogue scene {SCENE} (")
    assert "τ = 2.2" in first and f"|Δlog2 τ| = {math.log2(1.1):.3g} <= {NEAR_SLAB['log_tau']:g}" in first
    assert out.splitlines()[1].startswith("multipole: the cheapest")


def test_a_thickness_far_from_every_slab_scene_is_not_answered_from_one(stored_slab, run_cli, one_line_error):
    """τ = 2.9 is more than a quarter octave from τ = 2 and τ = 4 (and the medium is the scene's in every
    other term): with tracing off it is one line naming the distance in log2 τ."""
    code, out, err = run_cli(["advise", *MEDIUM, "--thickness", "2.9", "--no-trace", *stored_slab])
    one_line_error(code, out, err, "near in some terms only")
    assert f"|Δlog2 τ| = {math.log2(2.9 / 2):.3g} > {NEAR_SLAB['log_tau']:g}" in err and SCENE in err


def test_a_medium_with_no_slab_scene_near_is_traced(run_cli, tmp_path):
    """No stored slab in the data directory: the medium is traced in its slab (a 3 s limit), the first
    line says so, and the half-space models answer the top face only."""
    code, out, err = run_cli(["advise", *MEDIUM, "--thickness", "1.5", "--time-limit", "3", "--tolerance", "0.99",
                              "--data", str(tmp_path)])
    assert code == 0, err
    assert "tracing the medium in the slab T=1.5 itself" in err
    assert out.splitlines()[0].startswith("advice from a run traced for it now (no slab scene is near α' = 0.9, "
                                          "θi = 0°, η = 1.3, g = 0, τ = 1.5)")
    rows = _table(out)
    for m, (cells, _) in rows.items():
        has_t = get_model(m).derived_for(profiles.scene(SCENE).geometry)
        assert (cells[1] != "no transmittance") == has_t, (m, cells)
    assert out.splitlines()[1].startswith("multipole: the cheapest")


@pytest.mark.parametrize("argv, word", [
    (["advise", *MEDIUM, "--side", "transmit"], "needs a slab"),
    (["advise", *MEDIUM, "--side", "both"], "needs a slab"),
    (["advise", "--scene", "map-ap0p9-t0-eta1p3", "--side", "transmit"], "half-space"),
    (["advise", "--scene", "map-ap0p9-t0-eta1p3", "--thickness", "2"], "--thickness"),
    (["advise", "--scene", SCENE, "--thickness", "3"], "contradicts"),
    (["advise", *MEDIUM, "--eta-below", "1.2"], "--eta-below needs --thickness"),
    (["advise", *MEDIUM, "--thickness", "2", "--models", "burley,standard-dipole"], "the models with one: "),
    (["advise", *MEDIUM, "--thickness", "2", "--side", "transmit", "--models", "burley"], "has a transmittance"),
    (["advise", *MEDIUM, "--thickness", "2", "--tolerance", "0"], "--tolerance"),
])
def test_bad_slab_advice_is_refused_before_any_work(argv, word, run_cli, one_line_error, tmp_path):
    code, out, err = run_cli([*argv, "--data", str(tmp_path)])
    one_line_error(code, out, err, word)
    assert "tracing" not in err


def test_the_half_space_advice_is_unchanged_by_the_slab_options(run_cli):
    """--side reflect on the half-space is today's advice, word for word."""
    code, plain, _ = run_cli(["advise", "--scene", "map-ap0p9-t0-eta1p3"])
    _, asked, _ = run_cli(["advise", "--scene", "map-ap0p9-t0-eta1p3", "--side", "reflect"])
    assert code == 0 and plain == asked and "transmit" not in plain and "multipole" not in plain


def test_the_page_states_the_nearness_rule_of_the_code():
    """docs/advise.md quotes NEAR_SLAB's limits in τ and in the index below."""
    page = (Path(__file__).resolve().parents[2] / "docs" / "advise.md").read_text(encoding="utf-8")
    section = page.split("## On a slab", 1)[1]
    assert f"|Δlog2 τ| ≤ {NEAR_SLAB['log_tau']:g}" in section and "quarter octave" in section
    assert NEAR_SLAB["log_tau"] == 0.25
    assert f"|Δη below| ≤ {NEAR_SLAB['eta_below']:g}" in section
    assert {k: v for k, v in NEAR_SLAB.items() if k not in ("log_tau", "eta_below")} == NEAR  # the half-space's
