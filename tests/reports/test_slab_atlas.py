"""The slab atlas (issue 27): the family builds on a few slab references traced fresh, its numbers
are the comparisons and the exact totals they claim to be, the thresholds follow their rule, the
rate fit recovers a known rate with the right error bar, and missing references are named."""

import math
import re
import warnings

import numpy as np
import pytest

import profiles
from bssrdf_ref.adding_doubling import slab_totals, total_reflectance
from bssrdf_ref.integrate import plane_integral
from bssrdf_ref.models import get_model
from reports import build_reports, facts
from reports import slab_atlas as sa
from reports import slab_figures as sf
from reports.common import ReferenceSet

#: one column of the atlas: α' = 0.9 at normal incidence, η = 1.3, every thickness; and one scene of
#: another case (so that a case with a single thickness is drawn too)
COLUMN = tuple(f"slab-ap0p9-tau{t}-t0-eta1p3" for t in ("0p25", "0p5", "1", "2", "4", "8", "16"))
SUBSET = COLUMN + ("slab-ap0p99-tau2-t45-eta1",)
MODELS = ("standard-dipole", "quantized-diffusion")
PHOTONS = 64_000


@pytest.fixture(scope="module")
def slab_refs():
    return ReferenceSet(fresh=True, fresh_photons=PHOTONS, progress=False, log=lambda *a: None, scenes=SUBSET)


@pytest.fixture(scope="module")
def atlas(slab_refs, tmp_path_factory):
    out = tmp_path_factory.mktemp("slab-atlas")
    res = build_reports(out_dir=out, refs=slab_refs, only=["slab"], log=lambda *a: None, timeout=60.0, models=MODELS)
    res["out_dir"] = out
    res["by_name"] = {f.name: f for f in res["figures"]}
    return res


CASE, ALBEDO = (0.0, 1.3), 0.9


# ---- the family on references --------------------------------------------------------------------
def test_the_family_writes_its_figures_tables_and_section(atlas):
    assert atlas["failed"] == {}
    out = atlas["out_dir"]
    assert set(atlas["by_name"]) == set(sa.FIGURES)
    for name in sa.FIGURES:
        assert (out / f"{name}.png").stat().st_size > 10_000 and (out / f"{name}.pdf").exists()
    page = (out / "index.html").read_text()
    section = page.split("<h2 id='slab'>", 1)[1]
    for name in sa.FIGURES:
        assert f"id='{name}'" in section
    for f in ("slab-atlas.md", "slab-atlas.csv", "slab-atlas.html"):
        assert (out / f).exists() and f in section
    assert "Thresholds: the thinnest slab each model holds on" in section
    assert "href='#slab'" in page.split("<section id='findings'>", 1)[1].split("</section>", 1)[0]


def test_totals_are_the_tracers_and_adding_doublings(atlas, slab_refs):
    t = atlas["by_name"]["slab-totals-reflect"].data[(CASE, ALBEDO)]
    assert t["scenes"] == list(COLUMN)
    for j, name in enumerate(COLUMN):
        ref = slab_refs.get(name)
        sc = ref.scene
        ad = slab_totals(sc.medium, sc.geometry.thickness, sc.theta_i)
        for side, exact in (("reflect", ad.R), ("transmit", ad.T)):
            v, e = ref.result.total("all", side)
            assert t["tracer"][side][0][j] == v and t["tracer"][side][1][j] == e
            assert t["ad"][side][0][j] == pytest.approx(exact, rel=1e-9)
    sc = slab_refs.get(COLUMN[0]).scene
    assert t["halfspace"] == pytest.approx(total_reflectance(sc.medium, sc.theta_i), rel=1e-9)


def test_half_space_models_are_flat_and_have_no_transmittance(atlas):
    t = atlas["by_name"]["slab-totals-reflect"].data[(CASE, ALBEDO)]
    for m in MODELS:
        r = t["models"][m]["reflect"]["total"]
        assert np.all(r == r[0]), m  # its half-space reflectance at every thickness
        sc, model = profiles.scene(COLUMN[0]), get_model(m)
        want = model.total(sc.medium, sc.theta_i) if model.has_total else plane_integral(model, sc.medium, sc.theta_i)
        assert r[0] == pytest.approx(want, rel=1e-9)
        assert t["models"][m]["transmit"]["status"] == ["unsupported"] * len(COLUMN)
        assert np.isnan(t["models"][m]["transmit"]["total"]).all()
    mp = t["models"]["multipole"]
    assert mp["derived_for_slab"] and not np.all(mp["reflect"]["total"] == mp["reflect"]["total"][0])


def test_rms_cells_are_the_comparisons(atlas, slab_refs):
    rms = atlas["by_name"]["slab-rms-map"].data[(CASE, ALBEDO)]
    for m in MODELS + ("multipole",):
        for side in sa.SIDES:
            model = get_model(m)
            for j, name in enumerate(COLUMN):
                cell = rms["models"][m][side]
                ref = slab_refs.get(name)
                if not model.supports(ref.scene.geometry, side):
                    assert cell["status"][j] == "unsupported" and np.isnan(cell["rms"][j])
                    continue
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    c = profiles.compare_model(model, ref, side=side, order="all")
                assert cell["status"][j] == "ok"
                assert np.isclose(cell["rms"][j], c.rms_rel_error, equal_nan=True), (m, side, name)
                assert cell["bins"][j] == c.bins


def test_thresholds_follow_from_the_totals_and_the_rms(atlas):
    data = atlas["by_name"]["slab-deficit-laws"].data["atlas"]
    cell = data["cells"][(CASE, ALBEDO)]
    taus = np.array(data["grid"].taus)
    rows = {(r["model"], r["side"]): r for r in cell["thresholds"]}
    for m in MODELS + ("multipole",):
        te = cell["totals"]["models"][m]["reflect"]["rel_error"]
        rm = cell["rms"]["models"][m]["reflect"]["rms"]
        ok = [None if not (np.isfinite(a) and np.isfinite(b)) else bool(abs(a) <= 0.05 and b <= 0.05)
              for a, b in zip(te, rm)]
        th = rows[(m, "reflect")]["threshold"]
        assert th.holds_from == sa.holds_from(taus, ok)
        if th.holds_from is not None:  # passes from there on, and fails just below (where known)
            j = list(taus).index(th.holds_from)
            assert all(o in (True, None) for o in ok[j:])
            known_below = [o for o in ok[:j] if o is not None]
            assert not known_below or known_below[-1] is False
    assert ("standard-dipole", "transmit") not in rows  # a half-space model has no T row
    assert ("multipole", "transmit") in rows and ("single-scattering", "transmit") in rows


def test_the_exact_half_space_bound_is_where_adding_doubling_reaches_5_percent(atlas):
    data = atlas["by_name"]["slab-deficit-laws"].data["atlas"]
    cell = data["cells"][(CASE, ALBEDO)]
    bound = next(r for r in cell["thresholds"] if r["model"] is None)["halfspace_below"]
    sc = profiles.scene(COLUMN[0])
    r_hs = total_reflectance(sc.medium, sc.theta_i)

    def excess(tau):
        return r_hs / slab_totals(sc.medium, tau, sc.theta_i).R - 1.0

    # log-interpolated between the grid's thicknesses: the exact crossing is within a few percent of it
    assert excess(0.95 * bound) > 0.05 > excess(1.05 * bound)


def test_csv_has_a_row_per_model_scene_and_face(atlas):
    import csv

    rows = list(csv.DictReader((atlas["out_dir"] / "slab-atlas.csv").open(encoding="utf-8")))
    models = sa.atlas_models(atlas["evaluator"])
    assert len(rows) == len(models) * len(sa.slab_grid().all_names()) * len(sa.SIDES)
    got = {(r["model"], r["scene"], r["side"]): r for r in rows}
    r = got[("multipole", COLUMN[3], "transmit")]
    assert r["status"] == "ok" and float(r["total"]) > 0 and float(r["tracer_total"]) > 0
    assert got[("standard-dipole", COLUMN[3], "transmit")]["status"] == "unsupported"
    assert got[("multipole", "slab-ap0p5-tau1-t0-eta1p3", "reflect")]["status"] == "missing"


def test_the_lead_and_the_facts_block_state_the_data(atlas):
    s = atlas["by_name"]["slab-deficit-laws"].data["summary"]
    assert s["scenes"] == 42 and s["missing"] == 42 - len(SUBSET)
    lead = atlas["by_name"]["slab-deficit-laws"].data["lead"]
    assert f"{len(SUBSET)} of the 42 slab scenes have a reference" in lead
    cell = next(c for c in s["cells"] if (c["theta_i"], c["eta"], c["albedo"]) == (*CASE, ALBEDO))
    assert f"{cell['halfspace_below']:.2g}" in lead
    block = facts.render_block("slab", {"slab": s})
    table = facts.slab_rows(s)
    assert len(table) == 1 + len(s["cells"]) and all(len(r) == len(table[0]) for r in table)
    row = next(r for r in table if r[:2] == ["0°, 1.3", "0.9"])
    k = cell["rates"]["transmit"]
    assert row[-1] == f"{k['k']:.2f} ± {k['k_err']:.2f} ({k['transport']:.2f})"
    assert row[-1] in block
    assert sum("no reference" in r for r in table) == sum(not c["have"] for c in s["cells"])


def test_missing_references_are_named(tmp_path):
    refs = ReferenceSet(data_dir=tmp_path / "empty", progress=False, log=lambda *a: None)
    res = build_reports(out_dir=tmp_path / "out", refs=refs, only=["slab"], log=lambda *a: None, models=MODELS)
    assert res["failed"] == {}
    figs = {f.name: f for f in res["figures"]}
    for f in figs.values():
        assert any(n.startswith("42 of 42 slab scene(s) have no usable reference") for n in f.notes), f.name
        assert "slab-ap0p5-tau0p25-t0-eta1p3" in f.notes[0] and "make references" in f.notes[0]
        assert all(p.exists() for p in f.files)
    lead = figs["slab-deficit-laws"].data["lead"]
    assert lead.startswith("None of the 42 slab scenes has a usable reference yet")
    html = (tmp_path / "out" / "index.html").read_text()
    assert "42 of 42 slab scene(s) have no usable reference" in html
    assert figs["slab-deficit-laws"].data["atlas"]["cells"][(CASE, ALBEDO)]["deficit"] is None


# ---- the threshold logic ------------------------------------------------------------------------
def test_holds_from_is_the_start_of_the_passing_run_at_the_thick_end():
    taus = [0.25, 0.5, 1, 2, 4]
    assert sa.holds_from(taus, [False, False, True, True, True]) == 1
    assert sa.holds_from(taus, [True, False, True, False, True]) == 4  # a lucky pass on a thin slab is not counted
    assert sa.holds_from(taus, [True] * 5) == 0.25
    assert sa.holds_from(taus, [True, True, True, True, False]) is None  # fails at the thickest
    assert sa.holds_from(taus, [False, True, None, True, None]) == 0.5  # unknown thicknesses are skipped
    assert sa.holds_from(taus, [None] * 5) is None


def test_threshold_needs_both_the_total_and_the_rms():
    taus = [1, 2, 4, 8]
    total = [0.30, 0.04, 0.01, 0.00]
    rms = [0.50, 0.20, 0.049, 0.02]
    th = sa.threshold(taus, total, rms)
    assert (th.holds_from, th.total_from, th.rms_from) == (4, 2, 4)
    assert th.fails_at == (1.0, 2.0)
    # the crossing of max(|total|, rms) = 5%, log-interpolated between τ = 2 (20%) and τ = 4 (4.9%)
    f = (math.log(0.05) - math.log(0.20)) / (math.log(0.049) - math.log(0.20))
    assert th.crossing == pytest.approx(2 * 2**f)
    assert th.text(taus) == f"τ ≥ 4 (≈ {th.crossing:.2g})"
    assert sa.threshold(taus, [-0.01] * 4, [0.01] * 4).text(taus) == "every τ"  # |total error|: the sign is no pass
    assert sa.threshold(taus, [-0.06] * 4, [0.01] * 4).text(taus) == "none"
    assert sa.threshold(taus, [np.nan] * 4, [0.01] * 4).text(taus) == "no data"
    assert sa.threshold(taus, total, None).holds_from == 2  # the total alone


def test_threshold_at_exactly_the_tolerance_passes():
    assert sa.threshold([1, 2], [0.06, 0.05], [0.0, 0.05]).holds_from == 2


# ---- the rate fit --------------------------------------------------------------------------------
def _synthetic(rng, x, c, k, rel, floor):
    y = c * np.exp(-k * x)
    sigma = rel * y + floor
    return y + sigma * rng.standard_normal(x.shape), sigma


def test_the_rate_fit_recovers_a_known_rate_with_its_error_bar():
    """400 synthetic deficits C e^(-k x) with the tracer's kind of error bars (a relative part and
    a floor, so the weights span two decades): the z-scores (k_fit - k)/k_err have mean 0 and
    standard deviation 1, and k_err is the spread of k_fit. With a fixed seed the test is
    deterministic; for another seed the bounds (4 standard errors of the mean, 3.5 of the standard
    deviation's 3.5%) would fail about once in 2000 draws."""
    rng = np.random.default_rng(20270127)
    x = np.array([0.5, 1.0, 1.5, 2.0, 3.0, 4.0])
    k_true, n = 1.9, 400
    ks, errs = [], []
    for _ in range(n):
        y, sigma = _synthetic(rng, x, 0.3, k_true, 0.02, 2e-5)
        fit = sa.fit_decay(x, y, sigma)
        assert fit is not None and fit.points == x.size and fit.dof == x.size - 2
        ks.append(fit.k)
        errs.append(fit.k_err)
    ks, errs = np.array(ks), np.array(errs)
    z = (ks - k_true) / errs
    assert abs(z.mean()) < 4 / math.sqrt(n)
    assert abs(z.std(ddof=1) - 1) < 3.5 / math.sqrt(2 * (n - 1))
    assert abs(ks.std(ddof=1) / errs.mean() - 1) < 3.5 / math.sqrt(2 * (n - 1))


def test_the_fit_leaves_out_unresolved_and_non_positive_points():
    x = np.array([0.0, 1.0, 2.0, 3.0, 4.0])
    y = np.array([1.0, np.exp(-1.0), np.exp(-2.0), -1e-3, 1e-3])
    sigma = np.full(5, 1e-3)
    use = sa.fit_window(x, y, sigma)
    assert list(use) == [True, True, True, False, False]  # 3 and 4 are not 3σ from zero
    fit = sa.fit_decay(x, y, sigma, use)
    assert fit.k == pytest.approx(1.0, abs=1e-9) and fit.chi2 == pytest.approx(0.0, abs=1e-12)
    assert sa.fit_decay(x[:1], y[:1], sigma[:1]) is None


def test_the_window_keeps_the_thick_end_where_one_exponential_holds():
    """A leading term e^(-2x) and a faster one (e^(-4x), as diffusion's next image) that matters on
    thin slabs only: with errors of 0.2%, the window drops the thin points and the rate is the
    leading one within its error bar; over every point the fit is a poor description (tiny p)."""
    rng = np.random.default_rng(7)
    x = np.array([0.1, 0.2, 0.4, 0.8, 1.6, 3.2])
    exact = 0.3 * np.exp(-2 * x) * (1 + 0.8 * np.exp(-2 * x))
    sigma = 0.002 * exact
    y = exact + sigma * rng.standard_normal(x.shape)
    use = sa.fit_window(x, y, sigma)
    assert use[-1] and use[-2] and not use[0]
    fit = sa.fit_decay(x, y, sigma, use)
    assert abs(fit.k - 2.0) < 4 * fit.k_err + 2 * 0.8 * math.exp(-2 * x[use].min())
    assert sa.fit_decay(x, y, sigma).p_value < 1e-6


def test_transport_rate_is_the_discrete_eigenvalue_and_tends_to_diffusion():
    from montecarlo.variance.eigenvalue import dwivedi_nu

    for a in (0.5, 0.9, 0.99):
        s_tr = math.sqrt(3 * (1 - a))
        nu = dwivedi_nu(a)
        assert a * nu * math.atanh(1 / nu) == pytest.approx(1.0, rel=1e-10)
        assert sa.transport_rate(a, s_tr, "reflect") == pytest.approx(2 / (nu * s_tr))
        assert sa.transport_rate(a, s_tr, "transmit") == pytest.approx(1 / (nu * s_tr))
    # near α' = 1 transport's decay 1/ν0 -> sqrt(3 (1 - α')): diffusion's rates 2 and 1
    assert sa.transport_rate(0.9999, math.sqrt(3e-4), "reflect") == pytest.approx(2.0, rel=1e-3)


def test_the_grid_is_the_catalogues():
    g = sa.slab_grid()
    assert g.cases == ((0.0, 1.3), (45.0, 1.0))
    assert g.albedos == (0.5, 0.9, 0.99)
    assert g.taus == (0.25, 0.5, 1.0, 2.0, 4.0, 8.0, 16.0)
    assert len(g.all_names()) == 42 == len(profiles.scene_names(geometry="slab"))
    assert g.column((0.0, 1.3), 0.9) == list(COLUMN)
    assert re.fullmatch(r"slab-ap0p99-tau16-t45-eta1", g.scene((45.0, 1.0), 0.99, 16.0))


def test_the_deficit_fit_of_the_family_is_fit_decay_on_its_signal(atlas):
    d = atlas["by_name"]["slab-deficit-laws"].data[(CASE, ALBEDO)]
    t = atlas["by_name"]["slab-totals-reflect"].data[(CASE, ALBEDO)]
    sc = profiles.scene(COLUMN[0])
    assert d["sigma_tr"] == pytest.approx(math.sqrt(3 * sc.medium.sigma_a * sc.medium.sigma_t_reduced))
    assert np.allclose(d["tau_d"], np.array(sa.slab_grid().taus) * d["sigma_tr"])
    r = d["sides"]["reflect"]
    assert np.allclose(r["signal"], t["halfspace"] - t["tracer"]["reflect"][0])
    assert np.all(r["sigma"] >= t["tracer"]["reflect"][1])
    tr = d["sides"]["transmit"]
    fit = tr["fit"]
    assert fit is not None
    again = sa.fit_decay(d["tau_d"], tr["signal"], tr["sigma"], sa.fit_window(d["tau_d"], tr["signal"], tr["sigma"]))
    assert (again.k, again.k_err) == (fit.k, fit.k_err)
