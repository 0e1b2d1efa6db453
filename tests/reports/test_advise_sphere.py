"""``advise`` on a sphere (issue 28, deliverable 6): a sphere scene's RMS errors are the sphere atlas's
(the great-circle bins per unit area of the sphere, |s| in [0.5, min(8, πR)] mean free paths), and
``--sphere R`` with a medium answers from the nearest sphere scene in (α', θi, η, g, R σt') by
``NEAR_SPHERE``, says how near in one line, and traces when none is near; bad input is one line and
exit code 2.

The expected RMS errors are computed here from the stored reference and ``profiles.model_curve``,
with the range written out from its definition."""

import math
import re

import numpy as np
import pytest

import profiles
from bssrdf_ref.models import get_model
from reports.common import PAPER_MODELS
from reports.summary import NEAR_SPHERE

SCENE = "sphere-ap0p9-r16-t45-eta1p3"  # πR = 50 mean free paths: the compared arc ends at 8
MEDIUM = ["--sigma-s", "0.9", "--sigma-a", "0.1", "--eta", "1.3"]  # α' = 0.9, σt' = 1
_ROW = re.compile(r"^    (\S+)\s+([\d.]+)%")


def _rms_table(out: str) -> dict:
    return {m.group(1): float(m.group(2)) / 100 for ln in out.splitlines() if (m := _ROW.match(ln))}


def _expected_rms(model_name: str, scene: str) -> float:
    ref = profiles.load(scene)
    sc = ref.scene
    curve = profiles.model_curve(get_model(model_name), ref)
    x, rd, err = ref.profile("all")
    ell = sc.medium.mean_free_path
    s = np.abs(x) / ell
    use = (s >= 0.5) & (s <= min(8.0, math.pi * sc.geometry.radius / ell)) & (err < 0.05 * rd) & ~ref.heavy_tail("all")
    return float(np.sqrt(np.mean(((curve[use] - rd[use]) / rd[use]) ** 2)))


def test_a_sphere_scene_gets_the_atlas_rms(run_cli):
    code, out, err = run_cli(["advise", "--scene", SCENE, "--models", "better-dipole,photon-beam-diffusion"])
    assert code == 0, err
    table = _rms_table(out)
    for m in ("better-dipole", "photon-beam-diffusion"):
        want = _expected_rms(m, SCENE)
        assert table[m] == pytest.approx(want, abs=1e-3 + 2e-3 * want), m  # printed to 0.1%
    assert "|s| in [0.5, 8] mean free paths of arc" in out


def test_advise_agrees_with_the_sphere_atlas(run_cli):
    """The atlas's own cells (reports.sphere_atlas.rms_data) and advise's listing, every paper model."""
    from reports import sphere_atlas as sa
    from reports.common import Evaluator, ReferenceSet

    code, out, err = run_cli(["advise", "--scene", SCENE])
    assert code == 0, err
    table = _rms_table(out)
    sc = profiles.scene(SCENE)
    grid = sa.sphere_grid()
    d = sa.rms_data(Evaluator(ReferenceSet(profiles.DATA_DIR, progress=False)), grid, sc.theta_i,
                    round(sc.medium.albedo_reduced, 9))
    j = grid.radii.index(16.0)
    for m in PAPER_MODELS:
        assert table[m] == pytest.approx(d["models"][m]["rms"][j], abs=6e-4), m  # the listing's rounding


@pytest.mark.parametrize("radius, theta, scene", [(4.3, 45, "sphere-ap0p9-r4-t45-eta1p3"),
                                                  (3.5, 0, "sphere-ap0p9-r4-t0-eta1p3"),
                                                  (1.9, 45, "sphere-ap0p9-r2-t45-eta1p3")])
def test_the_nearest_sphere_scene_answers(radius, theta, scene, run_cli):
    code, out, err = run_cli(["advise", *MEDIUM, "--theta-i", str(theta), "--sphere", str(radius), "--no-trace",
                              "--models", "burley"])
    assert code == 0, err
    first = out.splitlines()[0]
    assert first.startswith(f"using catalogue scene {scene} ") and "the nearest to" in first
    d = abs(math.log2(radius / profiles.scene(scene).geometry.radius))
    assert f"|Δlog2 Rσt'| = {d:.3g} <= 0.25" in first


def test_the_radius_counts_in_mean_free_paths(run_cli):
    """σt' = 2: a sphere of R = 2 is R σt' = 4 mean free paths, the R = 4 scene of σt' = 1 scaled."""
    code, out, err = run_cli(["advise", "--sigma-s", "1.8", "--sigma-a", "0.2", "--eta", "1.3", "--theta-i", "45",
                              "--sphere", "2", "--no-trace", "--models", "burley"])
    assert code == 0, err
    assert out.startswith("using catalogue scene sphere-ap0p9-r4-t45-eta1p3 ") and "which matches" in out


@pytest.mark.parametrize("radius", [5.5, 11.0, 40.0])
def test_a_radius_between_the_scenes_is_not_answered_from_them(radius, run_cli, one_line_error):
    """Half an octave or more from every catalogue radius: refused with tracing off, naming the term."""
    assert NEAR_SPHERE["log_radius"] == 0.25
    code, out, err = run_cli(["advise", *MEDIUM, "--theta-i", "45", "--sphere", str(radius), "--no-trace"])
    one_line_error(code, out, err, "|Δlog2 Rσt'|")
    assert "> 0.25" in err


@pytest.mark.slow
def test_a_sphere_with_no_scene_near_is_traced(run_cli):
    """No scene near: traced in the sphere itself for 3 s (the compiled tracer), and advised on that run."""
    code, out, err = run_cli(["advise", *MEDIUM, "--theta-i", "45", "--sphere", "5.5", "--time-limit", "3",
                              "--models", "burley,better-dipole"])
    assert code == 0, err
    assert "tracing the medium in the sphere R=5.5 itself" in err
    assert out.startswith("advice from a run traced for it now (no sphere scene is near")
    assert "on the sphere R=5.5 (R σt' = 5.5): its great-circle profile" in out
    assert set(_rms_table(out)) == {"burley", "better-dipole"}


@pytest.mark.parametrize("extra, word", [
    (["--sphere", "0"], "--sphere"),
    (["--sphere=-2"], "--sphere"),
    (["--sphere", "inf"], "--sphere"),
    (["--sphere", "nan"], "--sphere"),
    (["--sphere", "4", "--theta-i", "90"], "theta_i"),
    (["--sphere", "4", "--theta-i", "-1"], "theta_i"),
    (["--sphere", "4", "--thickness", "2"], "--sphere"),
    (["--sphere", "4", "--side", "transmit"], "--side"),
    (["--sphere", "0.2"], "R σt'"),  # too small for one compared bin: refused before tracing
])
def test_bad_sphere_input_is_refused(extra, word, run_cli, one_line_error):
    one_line_error(*run_cli(["advise", *MEDIUM, *extra]), word)


@pytest.mark.parametrize("extra, word", [(["--sphere", "5"], "contradicts"), (["--thickness", "2"], "--thickness"),
                                         (["--side", "both"], "--side")])
def test_a_sphere_scene_with_contradicting_options_is_refused(extra, word, run_cli, one_line_error):
    one_line_error(*run_cli(["advise", "--scene", "sphere-ap0p9-r4-t45-eta1p3", *extra]), word)
