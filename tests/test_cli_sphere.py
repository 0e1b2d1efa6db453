"""The command line on a sphere (issue 28): ``trace --sphere R`` (its default tallies cut to the arc
length πR, the rule's technique one that serves a sphere), the bad inputs refused in one line with
exit code 2 before any work (R <= 0 or not finite, a slab's options beside it, a technique or tally a
sphere cannot hold, bins beyond πR), and ``scenes --geometry sphere``."""

import pytest

import profiles
from montecarlo import Result

MEDIUM = ["--sigma-s", "0.9", "--sigma-a", "0.1", "--eta", "1.3"]


def test_trace_a_sphere(tmp_path, run_cli):
    path = tmp_path / "sphere.npz"
    code, out, err = run_cli(["trace", *MEDIUM, "--sphere", "8", "--photons", "6400", "--seed", "3", "--quiet",
                              "--output", str(path)])
    assert code == 0, err
    res = Result.load(path)
    assert res.geometry.kind == "sphere" and res.geometry.radius == 8.0
    x = res.tallies.plane_strip.x
    assert x.stop <= res.geometry.arc_max and x.stop == -x.start and x.width == 0.5  # bins of 0.5 within πR
    assert res.tallies.radial.r.stop <= res.geometry.arc_max
    assert res.options["variance"]["method"] == "splitting" and res.options["variance"]["radius"] == 8.0
    assert "sphere R=8" in out


@pytest.mark.parametrize("value", ["0", "-1", "nan", "inf", "two"])
def test_a_radius_that_is_not_a_length_is_refused(value, run_cli, one_line_error, tmp_path):
    out = tmp_path / "never.npz"
    one_line_error(*run_cli(["trace", *MEDIUM, f"--sphere={value}", "--photons", "6400", "--output", str(out)]),
                   "--sphere")
    assert not out.exists()


@pytest.mark.parametrize("extra, word", [
    (["--variance", "adjoint"], "--variance adjoint"),
    (["--variance", "pilot"], "--variance pilot"),
    (["--estimator", "nee"], "plane_nee"),
    (["--angles", "4,4"], "direction_by_position"),
    (["--grid=-16.25:16.25:65"], "πR"),
    (["--radial", "0:8:16"], "πR"),
    (["--thickness", "2"], "--sphere"),
])
def test_what_a_sphere_cannot_serve_is_refused(extra, word, run_cli, one_line_error, tmp_path):
    out = tmp_path / "never.npz"
    one_line_error(*run_cli(["trace", *MEDIUM, "--sphere", "2", "--photons", "6400", *extra, "--output", str(out)]),
                   word)
    assert not out.exists()


def test_scenes_lists_the_spheres(run_cli):
    code, out, _ = run_cli(["scenes", "--geometry", "sphere"])
    lines = [ln for ln in out.splitlines() if ln.startswith("sphere-")]
    assert code == 0 and len(lines) == 36
    assert all("sphere R=" in ln for ln in lines)
    assert "sphere-ap0p9-r4-t45-eta1p3" in out


def test_the_sphere_scenes_load():
    cat = profiles.scenes(geometry="sphere")
    assert len(cat) == 36
    for sc in cat.values():
        assert sc.regime == "sphere" and sc.plane_estimator == "strip"
        # splitting from R = 8 mfp, at α' < 0.7 from R = 4 (montecarlo.estimators.choose_sphere_variance)
        assert (sc.variance is not None) == (sc.geometry.radius >= (4.0 if sc.medium.albedo_reduced < 0.7 else 8.0))
        spec = sc.tally_spec()
        spec.check_geometry(sc.geometry)  # every bin within πR
        t = sc.target()
        assert t.error == 0.02 and t.fraction == 0.95 and sc.total_error == 0.002
        assert t.r_max == pytest.approx(min(8.0, spec.plane_strip.x.stop - 0.25))
        assert (spec.radial is not None) == (sc.theta_i == 0.0)
    radii = sorted({sc.geometry.radius for sc in cat.values()})
    assert radii == [1.0, 2.0, 4.0, 8.0, 16.0, 64.0]


def test_profile_a_model_on_a_sphere(run_cli):
    """``profile MODEL --sphere R`` gives the model's exitance at the chart points (u = x, v = y): the
    directional dipole with its own geometry, forward and backward sides differing at 45°; by
    default the points end at the antipode, u = ±πR."""
    import csv
    import io

    import numpy as np

    from bssrdf_ref import Medium
    from bssrdf_ref.geometry import Sphere
    from bssrdf_ref.models import get_model

    code, out, err = run_cli(["profile", "directional-dipole", *MEDIUM, "--sphere", "2", "--theta-i", "45",
                              "--x", "-4:4:9"])
    assert code == 0, err
    rows = list(csv.DictReader(io.StringIO(out)))
    x, rd = np.array([float(r["x"]) for r in rows]), np.array([float(r["rd"]) for r in rows])
    want = get_model("directional-dipole").exitance(Medium(0.9, 0.1, eta=1.3), x, 0.0, 45.0, Sphere(2.0))
    np.testing.assert_allclose(rd, want, rtol=1e-12)
    assert rd[5] != rd[3]  # s = +1 and -1: the oblique beam leans forward
    code, out, err = run_cli(["profile", "standard-dipole", *MEDIUM, "--sphere", "1"])
    assert code == 0, err
    x = np.array([float(r["x"]) for r in csv.DictReader(io.StringIO(out))])
    assert np.isclose(x.max(), np.pi) and np.isclose(x.min(), -np.pi)


def test_a_profile_beyond_the_antipode_is_refused_in_one_line(run_cli, one_line_error):
    one_line_error(*run_cli(["profile", "standard-dipole", *MEDIUM, "--sphere", "1", "--x", "-4:4:9"]), "πR")
