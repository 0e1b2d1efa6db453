"""The sphere lit by a distant light (issue 28, deliverable 6): the plane's limit, the quadrature's
measured accuracy, the slides' estimator unbiased against it, bin averages, bad input, the CLI."""

import json
import math

import numpy as np
import pytest

from bssrdf_ref import Medium
from bssrdf_ref.models import get_model
from bssrdf_ref.render import Light, lit_sphere_bin_average, lit_sphere_estimate, lit_sphere_exitance
from bssrdf_ref.render.quadrature import light_total

M = Medium(1.0, 0.1)  # σt' = 1.1: R = 4 is Rσt' = 4.4
MODELS = ["standard-dipole", "directional-dipole"]  # a radial model and the directional dipole
GAMMAS = np.radians([0.0, 60.0, 95.0, 150.0])  # lit pole, lit, just past the terminator, dark
Z_MAX = 4.5


@pytest.mark.parametrize("name, tol", [("standard-dipole", 2e-6), ("directional-dipole", 5e-5)])
def test_a_huge_sphere_near_its_pole_is_the_plane(name, tol):
    """At R = 1e4 mean free paths and γ_o <= 1e-3 (10 ℓ of arc) M is the plane's total diffuse
    reflectance under uniform collimated light at normal incidence (∫Rd dA, the model's own total).
    The differences are curvature: cos θi = cos γ_i and the chord fall short by ~ r²/R² (2.8e-8
    for the dipole, measured 2.8e-4 at R = 100 ℓ, 2.8e-6 at 1e3 ℓ: 1/R²) plus cos γ_o's falloff
    of the light (5e-7 at γ = 1e-3); the directional dipole sees the tilted normals to first order
    (1.25e-3, 1.5e-4, 1.6e-5 at 1e2, 1e3, 1e4 ℓ: 1/R), so its tolerance is 3x its R = 1e4 value."""
    model = get_model(name)
    R = 1e4 / M.sigma_t_reduced
    m = lit_sphere_exitance(model, M, R, [0.0, 1e-3])
    total = light_total(model, M, Light("disk", 1.0))
    assert np.all(np.abs(m / total - 1.0) < tol), m / total - 1.0


@pytest.mark.parametrize("name, gammas, tol", [
    ("standard-dipole", GAMMAS[1:], 1e-7),
    ("burley", GAMMAS[1:], 1e-7),
    pytest.param("directional-dipole", np.radians([0.0, 60.0, 89.0, 95.0]), 1e-5, marks=pytest.mark.slow),
])
def test_refining_the_quadrature_changes_little(name, gammas, tol):
    """refine = 2 (twice every order and panel count) moves M by less than the measured bound:
    4.5e-10 (dipole), 3.1e-8 (Burley) at Rσt' = 8.8; the directional dipole 2e-6 on the lit side
    (its E jumps on the dark side, where the module docstring states up to 7e-4)."""
    model = get_model(name)
    a = lit_sphere_exitance(model, M, 8.0, gammas)
    b = lit_sphere_exitance(model, M, 8.0, gammas, refine=2)
    assert np.all(a > 0) and np.all(np.abs(b / a - 1.0) < tol), b / a - 1.0


def test_the_lit_side_is_brighter_and_m_falls_past_the_terminator():
    """Physics of the scene: M decreases from the pole through the terminator into the dark."""
    m = lit_sphere_exitance(get_model("standard-dipole"), M, 4.0, np.radians([0.0, 45.0, 85.0, 95.0, 135.0, 180.0]))
    assert np.all(np.diff(m) < 0.0) and m[-1] > 0.0


def test_bin_average_of_a_narrow_bin_is_the_value():
    """A bin 1e-4 ℓ wide averages to M at its centre (to 1e-7: M is smooth on the scale ℓ)."""
    model = get_model("standard-dipole")
    R, s = 2.0, 1.5
    narrow = lit_sphere_bin_average(model, M, R, [s - 5e-5, s + 5e-5])
    assert abs(narrow[0] / lit_sphere_exitance(model, M, R, s / R) - 1.0) < 1e-7


@pytest.mark.slow
@pytest.mark.parametrize("name, tol", [("standard-dipole", 1e-5), ("directional-dipole", 1e-4)])
def test_bin_averages_refine(name, tol):
    """Wide bins, one across the terminator, change under refine = 2 by less than the docstring's
    bound (measured 2.7e-7 for the dipole, 3.4e-5 for the directional dipole at Rσt' = 2.2)."""
    model = get_model(name)
    edges = [0.0, 2.0, 4.0, math.pi * 2.0]
    a = lit_sphere_bin_average(model, M, 2.0, edges)
    b = lit_sphere_bin_average(model, M, 2.0, edges, refine=2)
    assert np.all(np.abs(b / a - 1.0) < tol), b / a - 1.0


@pytest.mark.parametrize("name", ["standard-dipole", pytest.param("directional-dipole", marks=pytest.mark.slow)])
@pytest.mark.parametrize("rc", [True, False], ids=["rc-on", "rc-off"])
def test_estimator_is_unbiased_against_the_quadrature(name, rc):
    """The mean of 40 independent frames of 800 entry points equals the quadrature at four γ_o,
    and in the sum over them, within its standard error: |z| < 4.5 (39 degrees of freedom:
    P(|t| > 4.5) = 6e-5 per z, 1.2e-3 for the 20 z's of this test's four cases; the seeds are
    fixed). Power: the sum's standard error is < 2.5%, so a 10% bias fails it (z > 4)."""
    model = get_model(name)
    ref = lit_sphere_exitance(model, M, 4.0, GAMMAS)
    run = lit_sphere_estimate(model, M, 4.0, GAMMAS, samples=800, seed=3, rejection=rc, frames=40)
    z = (run.image - ref) / run.stderr
    se_sum = run.frame_sums.std(ddof=1) / math.sqrt(run.frames)
    z_sum = (run.frame_sums.mean() - ref.sum()) / se_sum
    assert np.all(np.abs(z) < Z_MAX) and abs(z_sum) < Z_MAX, (z, z_sum)
    assert se_sum < 0.025 * ref.sum(), se_sum / ref.sum()


def test_estimator_is_deterministic_and_rejection_control_keeps_fewer_pairs():
    model = get_model("standard-dipole")
    a = lit_sphere_estimate(model, M, 4.0, GAMMAS, samples=50, seed=7, frames=2)
    b = lit_sphere_estimate(model, M, 4.0, GAMMAS, samples=50, seed=7, frames=2)
    off = lit_sphere_estimate(model, M, 4.0, GAMMAS, samples=50, seed=7, rejection=False, frames=2)
    assert np.array_equal(a.image, b.image) and np.array_equal(a.stderr, b.stderr)
    assert a.kept.sum() < off.kept.sum() and a.acceptance < off.acceptance <= 1.0


@pytest.mark.parametrize("call, match", [
    (lambda m: lit_sphere_exitance(m, M, 0.0, 0.0), "radius R must be finite and > 0"),
    (lambda m: lit_sphere_exitance(m, M, float("inf"), 0.0), "radius R"),
    (lambda m: lit_sphere_exitance(m, M, 2.0, [0.0, float("nan")]), "gamma"),
    (lambda m: lit_sphere_exitance(m, M, 2.0, 4.0), "gamma"),
    (lambda m: lit_sphere_exitance(m, M, 2.0, 0.0, refine=0), "refine"),
    (lambda m: lit_sphere_bin_average(m, M, 2.0, [0.0, 7.0]), "edges must lie in"),
    (lambda m: lit_sphere_bin_average(m, M, 2.0, [1.0, 1.0]), "increasing"),
    (lambda m: lit_sphere_estimate(m, M, 2.0, 0.0, samples=0), "samples N"),
    (lambda m: lit_sphere_estimate(m, M, 2.0, 0.0, samples=4, seed=-1), "seed"),
])
def test_bad_input_is_refused(call, match):
    with pytest.raises(ValueError, match=match):
        call(get_model("standard-dipole"))


def test_a_plane_only_model_is_refused():
    class PlaneOnly:
        name, has_exitance_between = "plane-only", False

    with pytest.raises(ValueError, match="no evaluation between two surface points"):
        lit_sphere_exitance(PlaneOnly(), M, 2.0, 0.0)


MEDIUM = ["--sigma-s", "1", "--sigma-a", "0.1"]


@pytest.mark.parametrize("method", [["--method", "quadrature"], ["--samples", "64", "--frames", "4"]],
                         ids=["quadrature", "estimator"])
def test_cli_renders_the_lit_sphere(method, tmp_path, run_cli):
    out = tmp_path / "s.png"
    code, stdout, err = run_cli(["render", "standard-dipole", *MEDIUM, "--sphere", "3", "--pixels", "4", *method,
                                 "--output", str(out)])
    assert code == 0, err
    doc = json.loads((tmp_path / "s.json").read_text())
    img = np.load(tmp_path / "s.npy")
    prof = np.array(doc["profile"]["M"][0])
    assert img.shape == (4, 4) and out.exists() and doc["geometry"] == {"kind": "sphere", "radius": 3.0, "light": "distant"}
    assert np.allclose(img[:, 2], prof) and img[0, 0] == 0.0  # each row is M(γ) of its row; corners off the sphere
    if method[0] == "--method":
        gam = np.radians(doc["profile"]["gamma_deg"])
        assert np.allclose(prof, lit_sphere_exitance(get_model("standard-dipole"), M, 3.0, gam), rtol=1e-12)


@pytest.mark.parametrize("argv, word", [
    (["standard-dipole", "--sphere", "0"], "--sphere R must be finite and > 0"),
    (["standard-dipole", "--sphere", "nan"], "--sphere R must be finite"),
    (["standard-dipole", "--sphere", "2", "--light", "disk:1"], "--light"),
    (["standard-dipole", "--sphere", "2", "--theta-i", "30"], "--theta-i"),
    (["standard-dipole", "--sphere", "2", "--extent", "3"], "--extent"),
    (["standard-dipole", "--sphere", "2", "--method", "quadrature", "--samples", "8"], "apply to --method estimator"),
    (["mc", "--sphere", "2", "--method", "quadrature"], "apply to a MODEL; 'mc' traces photons"),
    (["mc", "--sphere", "2", "--samples", "8"], "--samples N must be an integer >= 32"),
    (["standard-dipole"], "--light is required"),
])
def test_cli_bad_sphere_input_is_one_line_and_exit_2(argv, word, tmp_path, run_cli, one_line_error):
    code, out, err = run_cli(["render", argv[0], *MEDIUM, *argv[1:], "--output", str(tmp_path / "x.png")])
    one_line_error(code, out, err, word)
    assert not (tmp_path / "x.png").exists()
