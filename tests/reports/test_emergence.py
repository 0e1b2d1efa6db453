"""The emergence family (reports.emergence, reports.emergence_figures): it builds with the tiny
report, its numbers are what the stored angular runs give, counted again here from the files
themselves (numpy on the raw arrays, S_w's bins by quadrature of the Fresnel transmittance), the
diffuse-beyond distances meet the issue's precision, and the radiance companion is each model's
separable radiance against the traced one on the runs' bins.
"""

import json
import math
import warnings

import numpy as np
import pytest
from scipy import integrate

import profiles
from bssrdf_ref.fresnel import fresnel_transmittance
from bssrdf_ref.models import get_model
from profiles import emergence_runs as er
from reports import emergence as em
from reports import emergence_figures as ef

TOL = 0.05


@pytest.fixture(scope="module")
def summary(figures):
    return figures["emergence-radiance"].data["summary"]


def test_the_family_writes_its_figures_and_page_and_the_index_links_it(figures, tiny_report):
    out = tiny_report["out_dir"]
    for name in ef.FIGURES:
        assert name in figures, name
        assert all(p.exists() for p in figures[name].files)
    page = (out / "emergence.md").read_text(encoding="utf-8")
    assert page.startswith("# Where emerging light is diffuse") and "| α' | θi | η |" in page
    index = (out / "index.html").read_text(encoding="utf-8")
    assert "id='emergence'" in index and "href='emergence.md'" in index


# ---- the numbers, counted again from the stored files -------------------------------------------------
def _raw(name):
    with np.load(er.run_path(name)) as z:
        a = {k: z[k] for k in z.files}
    return a, json.loads(a.pop("__manifest__").tobytes().decode())


def _folded(a):
    v, s, f = (a[f"all/{k}"].astype(float) if k != "heavy_tail" else a[f"all/{k}"] for k in ("value", "stderr",
                                                                                           "heavy_tail"))
    m = v[:, :, 3:] + v[:, :, 2::-1], np.hypot(s[:, :, 3:], s[:, :, 2::-1]), f[:, :, 3:] | f[:, :, 2::-1]
    return 0.5 * m[0], 0.5 * m[1], m[2]  # mirror halves averaged (the 6 azimuth bins of the runs)


def _sw_bins(mu, eta):
    """S_w's exitance density (1 - F_r) μ per μ bin, normalised over the hemisphere, by quadrature."""
    vals = [integrate.quad(lambda m: float(fresnel_transmittance(m, eta)) * m, a, b, epsabs=0, epsrel=1e-11)[0]
            for a, b in zip(mu[:-1], mu[1:])]
    return np.array(vals) / (np.sum(vals) * 2 * math.pi) / np.diff(mu)


def _point_estimates(name, form):
    """(x, D per bin, measured bins) of the point estimate, from the raw arrays."""
    a, man = _raw(name)
    v, s, f = _folded(a)
    mu, eta = a["mu_edges"], man["definition"]["medium"]["eta"]
    dmu, dphi = np.diff(mu), np.diff(a["phi_edges"][3:])
    light = v * dmu[:, None] * dphi[None, :]
    share = np.where(f, light, 0).sum(axis=(1, 2)) / light.sum(axis=(1, 2))
    ok = light.sum(axis=(1, 2)) > 0
    ok[ok] = share[ok] <= 0.01
    q = _sw_bins(mu, eta)
    q = q / (q * dmu * math.pi).sum()  # normalised over the folded half, φo in [0, π], as p is
    if form == "averaged":
        p = (v * dphi).sum(axis=2) / math.pi
        p = p / (p * dmu * math.pi).sum(axis=1, keepdims=True)
        d = (np.abs(p - q) * dmu * math.pi).sum(axis=1)
    else:
        p = v / light.sum(axis=(1, 2), keepdims=True)
        d = (np.abs(p - q[:, None]) * dmu[:, None] * dphi[None, :]).sum(axis=(1, 2))
    x = 0.5 * (a["x_edges"][1:] + a["x_edges"][:-1])
    return x, d, ok


def _crossing(r, d):
    """The diffuse-beyond construction on the point estimate: worse side per |x|, last failing, linear crossing."""
    rs = np.unique(r)
    dm = np.array([d[r == u].max() for u in rs])
    bad = np.nonzero(dm > TOL)[0]
    if bad.size == 0:
        return rs[0], "everywhere"
    k = bad[-1]
    if k == rs.size - 1:
        return math.inf, "never"
    return rs[k] + (dm[k] - TOL) / (dm[k] - dm[k + 1]) * (rs[k + 1] - rs[k]), "crossing"


@pytest.mark.parametrize("form", em.FORMS)
def test_every_cells_numbers_are_what_its_stored_run_gives(summary, form):
    rows = {r["cell"]: r for r in summary["rows"]}
    assert set(rows) == set(er.cells())
    for name, row in rows.items():
        got = row[form]
        x, d, ok = _point_estimates(name, form)
        r = np.abs(x)
        reach = r[ok].max()
        assert got["reach"] == reach, name
        at = ok & (r == reach)
        assert got["outer_d"] == pytest.approx(d[at].max(), rel=1e-6, abs=1e-9), name
        dist, status = _crossing(r[ok], d[ok])
        assert got["status"] == status, name
        if status == "crossing":
            assert got["distance"] == pytest.approx(dist, rel=1e-6), name
        z = (got["outer_d"] - got["outer_bias"] - TOL) / got["outer_stderr"]
        assert got["z"] == pytest.approx(z, rel=1e-9), name


def test_the_verdicts_follow_from_the_numbers(summary):
    for row in summary["rows"]:
        for form in em.FORMS:
            g = row[form]
            if g["status"] == "never":
                assert g["verdict"] == ("never" if g["z"] >= em.DECISIVE else "undecided"), row["cell"]
            elif g["status"] == "crossing":
                precise = g["stderr"] is not None and g["stderr"] <= 0.10 * g["distance"] and g["never_fraction"] < 0.05
                assert g["verdict"] == ("diffuse beyond" if precise else "undecided"), row["cell"]


def test_the_diffuse_beyond_distance_is_decided_on_every_cell_and_precise_where_finite(summary):
    """The issue's goal over (θo, φo): 10% or better where finite; 'never' or 'everywhere' decided elsewhere."""
    for row in summary["rows"]:
        g = row["resolved"]
        assert g["verdict"] in ("diffuse beyond", "never", "everywhere"), (row["cell"], g)
        if g["status"] == "crossing":
            assert g["stderr"] <= 0.10 * g["distance"], row["cell"]


def test_the_sentences_count_the_cells(summary):
    text = " ".join(ef.sentences(summary))
    for form in em.FORMS:
        v = summary["forms"][form]["verdicts"]
        assert sum(len(n) for n in v.values()) == summary["runs"] == len(er.cells())
        if v.get("never"):
            assert f"never diffuse within the reach in {len(v['never'])}" in text


def test_the_error_bars_are_a_bootstrap_of_the_stored_errors(summary):
    """D at the reach of a few cells: its error bar against an independent bootstrap of the raw arrays."""
    rows = {r["cell"]: r for r in summary["rows"]}
    rng = np.random.default_rng(1)
    for name in ("map-ap0p99-t45-eta1p3", "map-ap0p5-t0-eta1", "map-ap0p9-t85-eta1p3"):
        a, man = _raw(name)
        v, s, _ = _folded(a)
        k = int(np.argmin(np.abs(0.5 * (a["x_edges"][1:] + a["x_edges"][:-1]) - rows[name]["resolved"]["outer_x"])))
        mu, dphi = a["mu_edges"], np.diff(a["phi_edges"][3:])
        w = np.diff(mu)[:, None] * dphi[None, :]
        q = _sw_bins(mu, man["definition"]["medium"]["eta"])[:, None] * np.ones_like(dphi)
        q = q / (q * w).sum()
        draws = v[k] + s[k] * rng.standard_normal((2000,) + v[k].shape)
        p = draws / (draws * w).sum(axis=(1, 2), keepdims=True)
        sd = np.std((np.abs(p - q) * w).sum(axis=(1, 2)))
        assert rows[name]["resolved"]["outer_stderr"] == pytest.approx(sd, rel=0.15), name


# ---- the radiance companion ------------------------------------------------------------------------------
def _radiance_rms(name, rd):
    """RMS relative error of S_w Rd against the folded traced bins, |x| in [0.5, 8], traced error < 10%."""
    a, man = _raw(name)
    v, s, f = _folded(a)
    q = _sw_bins(a["mu_edges"], man["definition"]["medium"]["eta"])
    x = np.abs(0.5 * (a["x_edges"][1:] + a["x_edges"][:-1]))[:, None, None]
    use = (x >= 0.5) & (x <= 8.0) & (v > 0) & (s < 0.1 * v) & ~f
    pred = np.asarray(rd)[:, None, None] * q[None, :, None] * np.ones_like(v)
    return float(np.sqrt(np.mean((pred[use] / v[use] - 1) ** 2))), int(use.sum())


def _companion_cases(figures, tiny_refs):
    comp = figures["emergence-radiance"].data["companion"]
    cases = [(m, n) for (m, n), e in comp.items() if e["status"] == "ok" and m != em.TRACED]
    assert {n for _, n in cases} == {n for n in er.cells() if tiny_refs.get(n) is not None}
    return comp, cases


def test_the_companion_is_each_models_separable_radiance_on_the_runs_bins(figures, tiny_refs):
    comp, cases = _companion_cases(figures, tiny_refs)
    for m, n in cases:
        ref = tiny_refs.get(n)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            curve = profiles.model_curve(get_model(m), ref)
            c = profiles.compare(curve, ref, order=profiles.reference_order(get_model(m)))
        rms, bins = _radiance_rms(n, curve)
        assert comp[(m, n)]["radiance"].rms == pytest.approx(rms, rel=1e-6), (m, n)
        assert comp[(m, n)]["radiance"].bins == bins
        assert comp[(m, n)]["exitance"] == pytest.approx(c.rms_rel_error, rel=1e-9)


def test_the_companion_check_sees_a_model_scaled_by_0p9(figures, tiny_refs):
    comp, cases = _companion_cases(figures, tiny_refs)
    m, n = cases[0]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        curve = profiles.model_curve(get_model(m), tiny_refs.get(n))
    rms, _ = _radiance_rms(n, 0.9 * curve)
    assert abs(comp[(m, n)]["radiance"].rms / rms - 1) > 1e-3


def test_the_traced_exitance_times_sw_is_the_angular_assumption_alone(figures):
    comp = figures["emergence-radiance"].data["companion"]
    for n in ("map-ap0p99-t45-eta1p3", "map-ap0p1-t85-eta1"):
        a, _ = _raw(n)
        v, _, _ = _folded(a)
        rd = 2 * (v * (np.diff(a["mu_edges"])[:, None] * np.diff(a["phi_edges"][3:])[None, :])).sum(axis=(1, 2))
        assert comp[(em.TRACED, n)]["radiance"].rms == pytest.approx(_radiance_rms(n, rd)[0], rel=1e-6)
