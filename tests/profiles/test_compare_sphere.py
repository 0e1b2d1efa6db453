"""``compare`` on a sphere (issue 28, deliverable 7): a model, a CSV curve of ``profile MODEL --sphere
R`` and a ``trace --sphere R`` run held against the great-circle bins, per unit area of the sphere,
on the arc lengths |s| in [0.5, min(8, πR)] mean free paths (the sphere atlas's range); no total where
a model has none on a sphere; contradicting geometry options refused in one line.

The expected numbers are computed here from the stored reference (its bins, standard errors and
heavy-tail flags) and the model's bin averages (``profiles.model_curve``), with the range written out
from its definition, not read from the code under test."""

import math
import re

import numpy as np
import pytest

import profiles
from bssrdf_ref.models import get_model

SCENE = "sphere-ap0p9-r16-t45-eta1p3"  # πR = 50 mean free paths: the range ends at 8
SMALL = "sphere-ap0p9-r2-t0-eta1p3"  # πR = 6.28: the range ends at the antipode's last bins
MEDIUM = ["--sigma-s", "0.9", "--sigma-a", "0.1", "--eta", "1.3"]


def expected(model_name: str, scene: str, scale: float = 1.0) -> dict:
    """Max and RMS relative error and the bins compared, from the reference and the model's bin averages."""
    ref = profiles.load(scene)
    sc = ref.scene
    curve = scale * profiles.model_curve(get_model(model_name), ref)
    x, rd, err = ref.profile("all")
    ell = sc.medium.mean_free_path
    s_max = min(8.0, math.pi * sc.geometry.radius / ell)  # the chart ends at the antipode, s = πR
    use = (np.abs(x) / ell >= 0.5) & (np.abs(x) / ell <= s_max) & (err < 0.05 * rd) & ~ref.heavy_tail("all")
    rel = (curve[use] - rd[use]) / rd[use]
    return {"rms": float(np.sqrt(np.mean(rel**2))), "max": float(np.max(np.abs(rel))), "bins": int(use.sum()),
            "s_max": s_max, "rel": rel}


def printed(out: str) -> dict:
    """The numbers ``compare`` prints."""
    pct = {k: float(re.search(rf"{k} rel\. error\s+([\d.]+)%", out).group(1)) / 100 for k in ("max", "RMS")}
    bins = int(re.search(r"bins used\s+(\d+) ", out).group(1))
    return {"rms": pct["RMS"], "max": pct["max"], "bins": bins}


@pytest.mark.parametrize("scene", [SCENE, SMALL])
def test_compare_gives_the_atlas_numbers(scene, run_cli):
    code, out, err = run_cli(["compare", "better-dipole", "--scene", scene])
    assert code == 0, err
    want, got = expected("better-dipole", scene), printed(out)
    assert got["bins"] == want["bins"] > 10
    # printed to 0.01%; the bin averages converge to 1e-3 relative (or 0.2 of the reference's error)
    assert got["rms"] == pytest.approx(want["rms"], abs=1e-4 + 2e-3 * want["rms"])
    assert got["max"] == pytest.approx(want["max"], abs=1e-4 + 2e-3 * want["max"])
    assert f"in [0.5, {want['s_max']:.3g}] mean free paths" in out and "the arc length |s|" in out


def test_a_model_without_a_sphere_total_says_so(run_cli):
    code, out, _ = run_cli(["compare", "better-dipole", "--scene", SMALL])
    line = next(ln for ln in out.splitlines() if ln.strip().startswith("total"))
    assert code == 0 and "none: better-dipole has no total on a sphere R=2" in line
    ref = profiles.load(SMALL)
    total, se = ref.result.total("all", "reflect")
    assert f"reference {total:.5f} ± {se:.5f}" in line  # the reference's own total, and no model number beside it
    assert "%" not in line


def test_a_model_scaled_by_0p9_errs_as_expected(run_cli, monkeypatch):
    """Every bin average times 0.9: each relative error e becomes 0.9 e - 0.1, so the RMS follows
    from the unscaled per-bin errors."""
    base = expected("better-dipole", SCENE)
    cls = type(get_model("better-dipole"))
    original = cls.exitance

    def scaled(self, *args, **kwargs):
        return 0.9 * original(self, *args, **kwargs)

    monkeypatch.setattr(cls, "exitance", scaled)
    code, out, err = run_cli(["compare", "better-dipole", "--scene", SCENE])
    assert code == 0, err
    want = float(np.sqrt(np.mean((0.9 * base["rel"] - 0.1) ** 2)))
    got, tol = printed(out)["rms"], 1e-4 + 2e-3 * want
    assert got == pytest.approx(want, abs=tol)
    assert abs(got - base["rms"]) > 5 * tol  # the scaling moved it, by more than the comparison's tolerance


def test_a_csv_curve_of_profile_sphere(run_cli, tmp_path):
    """``profile MODEL --sphere R --output FILE`` gives the chart's point values with a sidecar naming
    the radius; compared as a curve it gives the model's own numbers (within its interpolation)."""
    path = tmp_path / "b.csv"
    code, _, err = run_cli(["profile", "burley", *MEDIUM, "--sphere", "2", "--x", "-6.25:6.25:501", "--output",
                            str(path)])
    assert code == 0, err
    code, out, err = run_cli(["compare", "--csv", str(path), "--scene", SMALL])
    assert code == 0, err
    want, got = expected("burley", SMALL), printed(out)
    assert got["bins"] == want["bins"]
    assert got["rms"] == pytest.approx(want["rms"], rel=5e-3, abs=2e-4)
    assert "radius=2" in out
    code, out, err = run_cli(["compare", "--csv", str(path), "--scene", "sphere-ap0p9-r4-t0-eta1p3"])
    assert code == 2 and out == "" and "radius=2" in err and "sphere R=4" in err


def test_the_plot(run_cli, tmp_path):
    png = tmp_path / "p.png"
    code, out, err = run_cli(["compare", "better-dipole", "--scene", SMALL, "--plot", str(png)])
    assert code == 0, err
    assert png.stat().st_size > 10_000 and png.read_bytes()[:4] == b"\x89PNG"


def test_a_run_of_trace_sphere(run_cli, tmp_path):
    """A user's run: its own bins and errors, the same rule and range (R = 4: |s| up to 8)."""
    run = tmp_path / "s.npz"
    code, _, err = run_cli(["trace", *MEDIUM, "--theta-i", "45", "--sphere", "4", "--photons", "64000", "--seed", "2",
                            "--quiet", "--output", str(run)])
    assert code == 0, err
    code, out, err = run_cli(["compare", "better-dipole", "--run", str(run)])
    assert code == 0, err
    from profiles.cli import reference_of_run

    ref = reference_of_run(run)
    curve = profiles.model_curve(get_model("better-dipole"), ref)
    x, rd, se = ref.profile("all")
    use = (np.abs(x) >= 0.5) & (np.abs(x) <= 8.0) & (se < 0.05 * rd) & ~ref.heavy_tail("all")
    rms = float(np.sqrt(np.mean(((curve[use] - rd[use]) / rd[use]) ** 2)))
    got = printed(out)
    assert got["bins"] == int(use.sum()) > 0 and got["rms"] == pytest.approx(rms, abs=1e-4 + 2e-3 * rms)
    assert "sphere R=4" in out


@pytest.mark.parametrize("extra, word", [
    (["--sphere", "3"], "contradicts"),
    (["--thickness", "2"], "--thickness"),
    (["--sphere", "2", "--thickness", "1"], "--sphere"),
    (["--side", "transmit"], "--side"),
    (["--sphere", "0"], "--sphere"),
    (["--sphere", "nan"], "--sphere"),
])
def test_contradicting_geometry_is_refused(extra, word, run_cli, one_line_error):
    one_line_error(*run_cli(["compare", "better-dipole", "--scene", SMALL, *extra]), word)


def test_a_sphere_radius_on_a_flat_scene_is_refused(run_cli, one_line_error):
    one_line_error(*run_cli(["compare", "better-dipole", "--scene", "map-ap0p9-t0-eta1p3", "--sphere", "2"]),
                   "half-space")


def test_the_bins_are_averages_per_unit_area_of_the_sphere():
    """The curve ``compare`` holds against the reference: per bin ∫∫ E J du dv / ∫∫ J du dv over the
    chart rectangle (u bin x |v| < w/2), J = sin(ρ/R)/(ρ/R) the sphere's area element, here by a
    Gauss-Legendre product rule of its own (24 x 24 nodes) on the bins far from the entry point, where
    the area element departs most from the chart's (R = 2: J = 0.6 at s = 3.5)."""
    ref = profiles.load(SMALL)
    sc, model = ref.scene, get_model("better-dipole")
    curve = profiles.model_curve(model, ref)
    t, w = np.polynomial.legendre.leggauss(24)
    e, half, R = ref.x_edges, 0.5 * ref.strip_width, sc.geometry.radius
    checked = 0
    for i in range(e.size - 1):
        lo, hi = e[i], e[i + 1]
        if not 2.0 <= abs(0.5 * (lo + hi)) <= 5.0:
            continue
        u = 0.5 * (lo + hi) + 0.5 * (hi - lo) * t
        v = half * t
        uu, vv = np.meshgrid(u, v, indexing="ij")
        rho = np.hypot(uu, vv)
        jac = np.sin(rho / R) / (rho / R)
        ww = np.outer(w, w) * jac
        value = model.exitance(sc.medium, uu, vv, sc.theta_i, sc.geometry)
        assert curve[i] == pytest.approx(np.sum(ww * value) / np.sum(ww), rel=2e-3), (lo, hi)
        checked += 1
    assert checked == 14  # centres ±2, ±2.5, ..., ±5
