"""The sphere atlas (issue 28, item 6): the family builds from the stored sphere references, its RMS
cells are the comparisons they claim to be, the table's radius follows the plotted curve, at the
largest radius each diffusion model errs as on the half-space, a model scaled by 0.9 changes the
table, and missing references are named.

The tests on data read one column of the catalogue (θi = 45°, α' = 0.9, every radius) and its
half-space scene from profiles/data; they skip, naming the missing scenes, until those are stored."""

import dataclasses
import warnings

import numpy as np
import pytest

import profiles
from bssrdf_ref.models import get_model
from reports import build_reports, facts
from reports import sphere_atlas as sa
from reports import sphere_figures as sf
from reports.common import ReferenceSet

THETA, ALBEDO = 45.0, 0.9
MODELS = ("standard-dipole", "quantized-diffusion", "photon-beam-diffusion")
#: the diffusion models of :data:`MODELS` whose R σt' = 64 error is held to their half-space error
DIFFUSION = ("standard-dipole", "quantized-diffusion")


def _column():
    grid = sa.sphere_grid()
    names = [n for n in grid.column(THETA, ALBEDO) if n]
    return names + [sa.halfspace_scene(profiles.scene(names[0]))]


@pytest.fixture(scope="module")
def atlas(tmp_path_factory):
    names = _column()
    stored = set(profiles.stored(geometry="sphere")) | set(profiles.stored(geometry="halfspace"))
    gone = [n for n in names if n not in stored]
    if gone:
        pytest.skip(f"{len(gone)} of the column's {len(names)} scenes have no stored reference yet: {', '.join(gone)}")
    refs = ReferenceSet(progress=False, log=lambda *a: None, scenes=names)
    out = tmp_path_factory.mktemp("sphere-atlas")
    res = build_reports(out_dir=out, refs=refs, only=["sphere"], log=lambda *a: None, timeout=60.0, models=MODELS)
    res["out_dir"], res["refs"] = out, refs
    res["by_name"] = {f.name: f for f in res["figures"]}
    res["data"] = res["by_name"]["sphere-profiles"].data["atlas"]
    return res


def test_the_family_writes_its_figures_tables_and_section(atlas):
    assert atlas["failed"] == {}
    out = atlas["out_dir"]
    assert set(atlas["by_name"]) == set(sa.FIGURES)
    for name in sa.FIGURES:
        assert (out / f"{name}.png").stat().st_size > 10_000
    page = (out / "index.html").read_text()
    section = page.split("<h2 id='sphere'>", 1)[1]
    for f in ("sphere-atlas.md", "sphere-atlas.csv", "sphere-atlas.html"):
        assert (out / f).exists() and f in section
    findings = page.split("<section id='findings'>", 1)[1].split("</section>", 1)[0]
    assert "href='#sphere'" in findings


def test_rms_cells_are_the_comparisons_on_the_arc_range(atlas):
    """Each cell is profiles.compare of the model's fully converged bin averages (no shortcut for
    the uncompared bins) on |s| in [0.5, min(8, πR)], within 1e-3 of the RMS."""
    cell = atlas["data"]["cells"][(THETA, ALBEDO)]
    refs = atlas["refs"]
    for m in MODELS:
        for j, name in enumerate(cell["scenes"]):
            ref = refs.get(name)
            assert ref is not None, name
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                c = profiles.compare(profiles.model_curve(get_model(m), ref), ref, x_range=sa.arc_range(ref.scene))
            assert cell["models"][m]["bins"][j] == c.bins
            assert cell["models"][m]["rms"][j] == pytest.approx(c.rms_rel_error, rel=1e-3, abs=1e-4), (m, name)


def test_the_tables_radius_follows_the_plotted_curve(atlas):
    cell = atlas["data"]["cells"][(THETA, ALBEDO)]
    radii = cell["radii"]
    for m in MODELS:
        rms, th = cell["models"][m]["rms"], cell["models"][m]["threshold"]
        if th.kind == "always":
            assert rms[-1] > sa.TOLERANCE
        elif th.kind == "never":
            assert np.all(rms[np.isfinite(rms)] <= sa.TOLERANCE)
        else:
            j = list(radii).index(th.holds_from)
            assert np.all(rms[j:][np.isfinite(rms[j:])] <= sa.TOLERANCE) and rms[j - 1] > sa.TOLERANCE
            assert radii[j - 1] < th.radius <= radii[j]


def test_at_the_largest_radius_a_diffusion_model_errs_as_on_the_half_space(atlas):
    """At R σt' = 64 the chord differs from the arc by s³/(24 R²) < 0.6% out to 8 mean free paths
    and the exitance by about as much: the RMS error of a diffusion model is its half-space error,
    up to the references' noise over the compared bins (2% per bin: a few percent of RMS)."""
    cell = atlas["data"]["cells"][(THETA, ALBEDO)]
    for m in DIFFUSION:
        md = cell["models"][m]
        assert abs(md["rms"][-1] - md["halfspace"]) <= 0.03 + 0.1 * md["halfspace"], m


def test_a_model_scaled_by_0_9_changes_the_table(atlas):
    """The check of the checks: the same atlas with every curve scaled by 0.9 has other RMS errors
    (0.9 (1 + e) - 1 per bin) and another table."""

    class Scaled:
        def __init__(self, ev):
            self._ev, self.models, self.refs = ev, ev.models, ev.refs

        def evaluation(self, model, name, side="reflect"):
            e = self._ev.evaluation(model, name, side)
            return e if e is None or e.status != "ok" else dataclasses.replace(e, curve=0.9 * e.curve)

    ev = atlas["evaluator"]
    grid = sa.sphere_grid()
    base = sa.rms_data(ev, grid, THETA, ALBEDO)
    scaled = sa.rms_data(Scaled(ev), grid, THETA, ALBEDO)
    for m in MODELS:
        a, b = base["models"][m]["rms"], scaled["models"][m]["rms"]
        assert np.all(np.abs(a[np.isfinite(a)] - b[np.isfinite(b)]) > 1e-3), m
    data = atlas["data"]
    other = dict(data, cells={**data["cells"], (THETA, ALBEDO): scaled})
    assert sf.threshold_table(other) != sf.threshold_table(data)


def test_missing_references_are_named(tmp_path):
    refs = ReferenceSet(data_dir=tmp_path / "empty", progress=False, log=lambda *a: None)
    res = build_reports(out_dir=tmp_path / "out", refs=refs, only=["sphere"], log=lambda *a: None,
                        models=("standard-dipole",))
    assert res["failed"] == {}
    n = len(sa.sphere_grid().all_names())
    figs = {f.name: f for f in res["figures"]}
    for f in figs.values():
        assert any(t.startswith(f"{n} of {n} sphere scene(s) have no usable reference") for t in f.notes), f.name
        assert all(p.exists() for p in f.files)
    s = figs["sphere-profiles"].data["summary"]
    assert figs["sphere-profiles"].data["lead"].startswith(f"None of the {n} sphere scenes")
    table = facts.sphere_rows(s)
    assert len(table) == 1 + len(s["cells"]) and all(r[2] == "no reference" for r in table[1:])


def test_the_grid_is_the_catalogues():
    g = sa.sphere_grid()
    assert g.angles == (0.0, 45.0) and g.albedos == (0.5, 0.9, 0.99)
    assert g.radii == (1.0, 2.0, 4.0, 8.0, 16.0, 64.0)
    assert len(g.all_names()) == 36 == len(profiles.scene_names(geometry="sphere"))
    assert g.scene(45.0, 0.9, 4.0) == "sphere-ap0p9-r4-t45-eta1p3"
    assert sa.halfspace_scene(profiles.scene("sphere-ap0p9-r4-t45-eta1p3")) == "map-ap0p9-t45-eta1p3"
    assert sa.arc_range(profiles.scene("sphere-ap0p9-r1-t0-eta1p3")) == pytest.approx((0.5, np.pi))
