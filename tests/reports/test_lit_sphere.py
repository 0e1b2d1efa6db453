"""The lit-sphere family (reports.lit_sphere): the camera's geometry, the images from binned
curves, the metrics, and the family built from the stored traces."""

import math

import numpy as np
import pytest

from bssrdf_ref.render.sphere import binned_curve_at
from reports import lit_sphere as ls


def _image_coordinates(pixels):
    c = (np.arange(pixels) + 0.5) / pixels * 2.0 - 1.0
    return np.meshgrid(c, -c)


def test_the_camera_sees_the_polar_angle_of_each_point():
    """Seen from the plane across the light (elevation 0) a pixel at height y sees γ = arccos y; seen
    along the light (elevation 90°) a pixel at distance r from the centre sees γ = arcsin r."""
    x, y = _image_coordinates(31)
    on = x * x + y * y < 1.0
    g0 = ls.view_gamma(31, 0.0)
    assert np.allclose(g0[on], np.arccos(y[on]), atol=1e-12) and np.all(np.isnan(g0[~on]))
    g90 = ls.view_gamma(31, 90.0)
    assert np.allclose(g90[on], np.arcsin(np.hypot(x, y)[on]), atol=1e-9)


def test_an_exponential_in_gamma_is_drawn_exactly():
    """The binned curves are interpolated linearly in log M: an exponential in γ sampled at the bin
    centres comes back exactly between them."""
    radius = 3.0
    edges = np.linspace(0.0, math.pi * radius, 19)
    centres = 0.5 * (edges[1:] + edges[:-1]) / radius
    gamma = np.linspace(centres[0], centres[-1], 57)
    img = binned_curve_at(edges, 2.0 * np.exp(-1.7 * centres), radius, gamma)
    assert np.allclose(img, 2.0 * np.exp(-1.7 * gamma), rtol=1e-12)
    assert binned_curve_at(edges, np.exp(-centres), radius, np.array([np.nan]))[0] == 0.0


def test_the_metrics():
    rng = np.random.default_rng(1)
    ref = rng.uniform(0.1, 1.0, (3, 8))
    areas = rng.uniform(0.5, 2.0, 8)
    assert math.isclose(ls.relative_l2(0.9 * ref, ref, areas), 0.1, rel_tol=1e-12)
    img = rng.uniform(0.0, 2.0, (5, 5, 3))
    mask = np.ones((5, 5), bool)
    assert ls.image_rmse(img, img, 1.0, mask) == 0.0
    assert ls.image_rmse(0.9 * img, img, 1.0, mask) > 0.0


@pytest.fixture(scope="module")
def data():
    return ls.collect(["standard-dipole", "directional-dipole"])


def test_the_family_holds_the_models_on_the_tracers_annuli(data):
    """Every stored radius is drawn; a model's relative L2 error is its converged green curve at the
    tracer's bin centres against the stored reference (recomputed here from the public functions),
    and the estimator's image RMSE lies above its own noise part."""
    from bssrdf_ref.models import get_model
    from bssrdf_ref.render.sphere import COARSE, lit_sphere_exitance

    refs = ls.references()
    assert set(data["cells"]) == set(refs) and all(not isinstance(r, str) for r in refs.values())
    r = min(refs)
    ref = refs[r]
    e = ref["edges"]
    green = lit_sphere_exitance(get_model("standard-dipole"), ref["media"][1], r, 0.5 * (e[1:] + e[:-1]) / r,
                                rule=COARSE)
    g = e / r
    areas = 2 * math.pi * r * r * (np.cos(g[:-1]) - np.cos(g[1:]))
    want = math.sqrt(np.sum(areas * (green - ref["value"][1]) ** 2) / np.sum(areas * ref["value"][1] ** 2))
    got = data["cells"][r]["models"]["standard-dipole"]
    assert got["status"] == "ok"
    assert math.isclose(got["rel_l2_green"], want, rel_tol=1e-9)
    assert 0.0 < got["rmse_noise"] < got["rmse"] < 1.0
    assert data["cells"][r]["noise_l2_green"] < 0.01


def test_the_family_writes_its_figures(data, tmp_path, monkeypatch):
    monkeypatch.setattr(ls, "collect", lambda models, **kw: data)

    class Ev:
        models = data["models"]

    figs = ls.build(Ev(), tmp_path)
    assert [f.name for f in figs] == list(ls.FIGURES)
    assert all(p.exists() for f in figs for p in f.files)
    rows = (tmp_path / "lit-sphere.csv").read_text().splitlines()
    assert rows[0].split(",") == ls.CSV_COLUMNS and len(rows) == 1 + 2 * len(data["cells"])
    assert "closest" in figs[-1].data["lead"]
