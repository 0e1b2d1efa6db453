"""The command line on a slab (issue 27, deliverable 7): ``--thickness``, ``--eta-below`` and
``--side`` on ``profile``, ``total``, ``compare`` and ``trace``, ``profile mc --side transmit``
(a slab run's bottom face), the CSV sidecar and comment that say a slab's side and thickness and
``compare --csv`` that holds them, ``scenes --geometry``, and the bad inputs refused in one line
with exit code 2 before any work.

The slab run is traced here (64,000 photons, 2 s once compiled): slab references are not stored."""

import contextlib
import io
import json
import math

import numpy as np
import pytest

import profiles
from bssrdf_ref import Medium
from bssrdf_ref.cli import main
from bssrdf_ref.geometry import Slab
from bssrdf_ref.models import get_model
from bssrdf_ref.sidecar import read_sidecar
from montecarlo import Result

MEDIUM = ["--sigma-s", "0.9", "--sigma-a", "0.1", "--eta", "1.3"]
SLAB = ["--thickness", "2"]
GRID = "-8.25:8.25:33"


def _quiet_main(argv):
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(argv)
    return code, out.getvalue(), err.getvalue()


@pytest.fixture(scope="module")
def slab_run(tmp_path_factory):
    """(run file, what trace printed) of a slab T = 2 (τ = 2) at α' = 0.9, η = 1.3."""
    path = tmp_path_factory.mktemp("slab") / "slab.npz"
    code, out, err = _quiet_main(["trace", *MEDIUM, *SLAB, "--photons", "64000", "--seed", "5", "--grid=" + GRID,
                                  "--quiet", "--output", str(path)])
    assert code == 0, err
    return path, out


@pytest.fixture(scope="module")
def halfspace_run(tmp_path_factory):
    path = tmp_path_factory.mktemp("half") / "half.npz"
    code, _, err = _quiet_main(["trace", *MEDIUM, "--photons", "6400", "--grid=" + GRID, "--quiet",
                                "--output", str(path)])
    assert code == 0, err
    return path


def _rows(text):
    lines = [ln for ln in text.strip().splitlines() if not ln.startswith("#")][1:]  # after the header
    return np.array([[float(v) for v in ln.split(",")] for ln in lines])


# ---- trace and profile mc ----------------------------------------------------------------------
def test_trace_stores_a_slab_and_prints_both_faces(slab_run):
    path, out = slab_run
    res = Result.load(path)
    assert res.geometry == Slab(2.0) and res.sides == ("reflect", "transmit")
    assert json.loads(path.with_suffix(".json").read_text())["geometry"] == {"kind": "slab", "thickness": 2.0}
    (r, _), (t, _) = res.total(), res.total(side="transmit")
    assert f"Rd total = {r:.6g}" in out and f"Tt total = {t:.6g}" in out and "slab T=2" in out
    # what the run line leaves out is the unscattered beam, which goes straight through: exp(-σt T) of the
    # power that enters (η = 1.3 at normal incidence: 1 - ((1.3 - 1) / (1.3 + 1))^2), times the exit's
    # transmittance, the same; within 4 standard errors (6e-5 false failures)
    un, un_se = res.energy()["unscattered_transmitted"]
    t12 = 1.0 - ((1.3 - 1.0) / 2.3) ** 2
    assert abs(un - t12 * math.exp(-2.0) * t12 / (1.0 - ((1.3 - 1.0) / 2.3) ** 4 * math.exp(-4.0))) < 4 * un_se
    assert f"unscattered {un:.6g} not included" in out


def test_trace_records_the_index_below(tmp_path, run_cli):
    path = tmp_path / "b.npz"
    code, out, _ = run_cli(["trace", *MEDIUM, *SLAB, "--eta-below", "1.5", "--photons", "3200", "--quiet",
                            "--grid=" + GRID, "--output", str(path)])
    assert code == 0 and "η below 1.5" in out
    assert Result.load(path).geometry == Slab(2.0, eta_below=1.5)


def test_profile_mc_side_transmit_dumps_the_bottom_face(slab_run, tmp_path, run_cli):
    path, _ = slab_run
    res = Result.load(path)
    code, out, _ = run_cli(["profile", "mc", "--run", str(path), "--side", "transmit"])
    rows = _rows(out)
    x, tt, se = res.plane_profile(side="transmit")
    assert code == 0 and np.array_equal(rows[:, 0], x)
    np.testing.assert_array_equal(rows[:, 2], tt)
    np.testing.assert_array_equal(rows[:, 3], se)
    assert not np.array_equal(tt, res.plane_profile()[1])  # not the top face's
    code, out, _ = run_cli(["profile", "mc", "--run", str(path)])
    np.testing.assert_array_equal(_rows(out)[:, 2], res.plane_profile()[1])
    csv_path = tmp_path / "t.csv"
    assert run_cli(["profile", "mc", "--run", str(path), "--side", "transmit", "--output", str(csv_path)])[0] == 0
    side = read_sidecar(csv_path)
    assert side["side"] == "transmit" and side["geometry"] == {"kind": "slab", "thickness": 2.0}
    code, out, _ = run_cli(["profile", "mc", "--run", str(path), "--side", "transmit", "--comments"])
    first = out.splitlines()[0]
    assert first.startswith("# profile mc:") and "side=transmit thickness=2.0" in first
    code, out, _ = run_cli(["profile", "mc", "--run", str(path), "--side", "transmit", "--format", "json"])
    doc = json.loads(out)
    assert doc["side"] == "transmit" and doc["geometry"]["thickness"] == 2.0 and doc["rd"] == tt.tolist()


def test_a_half_space_dump_says_nothing_of_slabs(halfspace_run, tmp_path, run_cli):
    """The half-space's sidecar and comment are as they were before slabs."""
    csv_path = tmp_path / "h.csv"
    assert run_cli(["profile", "mc", "--run", str(halfspace_run), "--output", str(csv_path)])[0] == 0
    assert not {"side", "geometry"} & set(read_sidecar(csv_path))
    code, out, _ = run_cli(["profile", "mc", "--run", str(halfspace_run), "--comments"])
    assert "side=" not in out.splitlines()[0] and "thickness=" not in out.splitlines()[0]


# ---- models: profile and total -----------------------------------------------------------------
def test_profile_of_a_slab_model_on_each_side(run_cli):
    m = get_model("multipole")
    x = np.linspace(-2, 2, 5)
    for side in ("reflect", "transmit"):
        code, out, err = run_cli(["profile", "multipole", *MEDIUM, *SLAB, "--side", side, "--x", "-2:2:5"])
        assert code == 0
        want = m.exitance(Medium(0.9, 0.1, eta=1.3), x, 0.0, 0.0, Slab(2.0), side)
        np.testing.assert_array_equal(_rows(out)[:, 2], want)
    # a deeper slab transmits less: the bottom face's profile falls with the thickness at every x
    deeper = _rows(run_cli(["profile", "multipole", *MEDIUM, "--thickness", "4", "--side", "transmit",
                            "--x", "-2:2:5"])[1])[:, 2]
    assert np.all(deeper < want)


def test_a_half_space_model_on_a_slab_gives_its_reflectance_and_says_so(run_cli):
    code, out, err = run_cli(["profile", "standard-dipole", *MEDIUM, *SLAB, "--x", "0:2:3"])
    _, plain, _ = run_cli(["profile", "standard-dipole", *MEDIUM, "--x", "0:2:3"])
    assert code == 0 and out == plain
    assert len(err.strip().splitlines()) == 1 and "ignores the slab's thickness" in err


def test_profile_sidecar_and_comment_say_the_slab(tmp_path, run_cli):
    path = tmp_path / "m.csv"
    assert run_cli(["profile", "multipole", *MEDIUM, *SLAB, "--eta-below", "1.1", "--side", "transmit", "--x",
                    "0:1:2", "--output", str(path)])[0] == 0
    side = read_sidecar(path)
    assert side["side"] == "transmit" and side["geometry"] == {"kind": "slab", "thickness": 2.0, "eta_below": 1.1}
    code, out, _ = run_cli(["profile", "multipole", *MEDIUM, *SLAB, "--side", "transmit", "--x", "0:1:2",
                            "--comments"])
    assert out.splitlines()[0].endswith("side=transmit thickness=2.0")


def test_total_on_a_slab(run_cli):
    """The multipole's R and T of the slab, each its closed form; a half-space model's half-space total,
    which ignores the thickness, said on the line itself (and not again as a warning)."""
    med, g = Medium(0.9, 0.1, eta=1.3), Slab(2.0)
    m = get_model("multipole")
    for side in ("reflect", "transmit"):
        code, out, err = run_cli(["total", "multipole", *MEDIUM, *SLAB, "--side", side])
        value, how = out.split()[:2]
        assert code == 0 and how == "model-total" and f"({side}: total diffuse" in out and err == ""
        assert float(value) == pytest.approx(m.total_on(med, 0.0, g, side), rel=1e-9)
    code, out, err = run_cli(["total", "better-dipole", *MEDIUM, *SLAB])
    _, half, _ = run_cli(["total", "better-dipole", *MEDIUM])
    assert code == 0 and out.split()[:2] == half.split() and "ignores the slab's thickness" in out and err == ""


# ---- compare on a slab -------------------------------------------------------------------------
def _dump(path, ref, values, stderr, words):
    e, m, sc = ref.x_edges, ref.scene.medium, ref.scene
    grid = f"{float(e[0])!r}:{float(e[-1])!r}:{e.size - 1}"
    lines = [f"# profile mc: bin averages; bins=plane_nee grid={grid} strip_width={ref.strip_width!r} points=centres; "
             f"sigma_s={m.sigma_s!r} sigma_a={m.sigma_a!r} g={m.g!r} eta={m.eta!r} theta_i={sc.theta_i!r} {words}",
             "x,y,rd,rd_stderr"]
    lines += [f"{a!r},0.0,{b!r},{c!r}" for a, b, c in zip(ref.x.tolist(), np.asarray(values).tolist(),
                                                          np.asarray(stderr).tolist())]
    path.write_text("\n".join(lines) + "\n")
    return path


def test_a_transmit_dump_round_trips_through_compare(slab_run, tmp_path, run_cli):
    """profile mc --side transmit --output, then compare --csv --run --side transmit: the run's own
    bottom face against itself, bin to bin, with no error."""
    path, _ = slab_run
    csv_path = tmp_path / "t.csv"
    assert run_cli(["profile", "mc", "--run", str(path), "--side", "transmit", "--output", str(csv_path)])[0] == 0
    code, out, _ = run_cli(["compare", "--csv", str(csv_path), "--run", str(path), "--side", "transmit"])
    assert code == 0 and "the transmit side" in out and "bin to bin" in out
    assert "RMS rel. error    0.00%" in out and "side=transmit" in out and "thickness=2" in out
    bins = int(out.split("bins used")[1].split()[0])
    ref = profiles.cli.reference_of_run(path)
    assert bins == profiles.compare(ref.profile("all", "transmit")[1], ref, side="transmit").bins > 0


def test_compare_holds_a_curve_against_the_side_asked(slab_run, tmp_path):
    """1.1 x the bottom face's bins is +10% in every compared bin of the bottom face, which it is only
    when the comparison reads that face (the top face's bins are another profile)."""
    from profiles.curves import compare_curve, read_curve_csv

    path, _ = slab_run
    ref = profiles.cli.reference_of_run(path)
    _, tt, se = ref.profile("all", "transmit")
    curve = read_curve_csv(_dump(tmp_path / "d.csv", ref, 1.1 * tt, se, "side=transmit thickness=2.0"))
    c, z = compare_curve(curve, ref, side="transmit")
    used = np.isfinite(c.rel_error)
    assert used.sum() == profiles.compare(tt, ref, side="transmit").bins
    np.testing.assert_allclose(c.rel_error[used], 0.1, rtol=0, atol=1e-12)
    np.testing.assert_allclose(z[used], 0.1 * tt[used] / np.sqrt(2.0) / se[used], rtol=1e-12)


@pytest.mark.parametrize("words, side, word", [
    ("side=transmit thickness=2.0", "reflect", "side=transmit"),
    ("side=reflect thickness=2.0", "transmit", "--side reflect"),
    ("side=transmit thickness=3.0", "transmit", "thickness=3"),
    ("side=transmit thickness=2.0 eta_below=1.5", "transmit", "eta_below=1.5"),
])
def test_a_curve_of_another_side_or_slab_is_refused(words, side, word, slab_run, tmp_path, run_cli, one_line_error):
    path, _ = slab_run
    ref = profiles.cli.reference_of_run(path)
    _, v, se = ref.profile("all", side)
    csv_path = _dump(tmp_path / "d.csv", ref, v, se, words)
    one_line_error(*run_cli(["compare", "--csv", str(csv_path), "--run", str(path), "--side", side]), word)


def test_compare_a_model_on_the_bottom_face(slab_run, run_cli):
    """The printed metrics are those of profiles.compare_model on the run's bottom face."""
    path, _ = slab_run
    code, out, _ = run_cli(["compare", "multipole", "--run", str(path), "--side", "transmit", *SLAB])
    assert code == 0 and "slab T=2" in out and "the transmit side" in out
    ref = profiles.cli.reference_of_run(path)
    c = profiles.compare_model(get_model("multipole"), ref, side="transmit")
    assert f"RMS rel. error    {100 * c.rms_rel_error:.2f}%" in out
    t, _ = ref.result.total(side="transmit")
    assert f"vs reference {t:.5f}" in out
    code, out, err = run_cli(["compare", "burley", "--run", str(path)])  # the top face, with the note
    assert code == 0 and "the reflect side" in out and "ignores the slab's thickness" in out and err == ""


# ---- scenes ------------------------------------------------------------------------------------
def test_scenes_by_geometry(run_cli):
    _, slab, _ = run_cli(["scenes", "--geometry", "slab"])
    _, half, _ = run_cli(["scenes", "--geometry", "halfspace"])
    _, sphere, _ = run_cli(["scenes", "--geometry", "sphere"])
    _, every, _ = run_cli(["scenes"])
    names = profiles.scene_names(geometry="slab")
    assert len(names) == 42 and [ln.split()[0] for ln in slab.splitlines()] == names
    assert [ln.split()[0] for ln in half.splitlines()] == profiles.scene_names(geometry="halfspace")
    assert sorted(every.splitlines()) == sorted(slab.splitlines() + half.splitlines() + sphere.splitlines())
    for ln, n in zip(slab.splitlines(), names):
        sc = profiles.scene(n)
        assert f"slab T={sc.geometry.thickness:g} (τ={sc.geometry.thickness / sc.medium.mean_free_path:.3g}" in ln
    assert all(" half-space " in ln for ln in half.splitlines())
    assert len({ln.index(" missing") if " missing" in ln else ln.index(" stored") for ln in every.splitlines()}) == 1


# ---- bad input ---------------------------------------------------------------------------------
@pytest.mark.parametrize("value", ["0", "-1", "nan", "inf", "-inf", "abc"])
@pytest.mark.parametrize("command", [
    ["profile", "multipole", *MEDIUM], ["total", "multipole", *MEDIUM],
    ["compare", "multipole", "--scene", "slab-ap0p9-tau2-t0-eta1p3"], ["advise", *MEDIUM],
    ["trace", *MEDIUM, "--photons", "6400", "--output", "never.npz"]])
def test_a_thickness_that_is_not_a_length_is_refused(command, value, run_cli, one_line_error, tmp_path,
                                                     monkeypatch):
    monkeypatch.chdir(tmp_path)
    one_line_error(*run_cli([*command, f"--thickness={value}"]), "--thickness")
    assert not (tmp_path / "never.npz").exists()


@pytest.mark.parametrize("argv, word", [
    (["profile", "burley", *MEDIUM, "--side", "transmit"], "needs a slab"),
    (["total", "burley", *MEDIUM, "--side", "transmit"], "needs a slab"),
    (["compare", "burley", "--scene", "paper-sa0p01-t0-eta1", "--side", "transmit"], "half-space"),
    (["compare", "burley", "--scene", "paper-sa0p01-t0-eta1", "--thickness", "2"], "--thickness"),
    (["compare", "multipole", "--scene", "slab-ap0p9-tau2-t0-eta1p3", "--thickness", "3"], "contradicts"),
    (["compare", "multipole", "--scene", "slab-ap0p9-tau2-t0-eta1p3", "--thickness", "2", "--eta-below", "1.5"],
     "--eta-below"),
    (["profile", "burley", *MEDIUM, "--eta-below", "1.2"], "--eta-below needs --thickness"),
    (["total", "burley", *MEDIUM, "--eta-below", "1.2"], "--eta-below needs --thickness"),
    (["profile", "burley", *MEDIUM, *SLAB, "--eta-below", "0"], "--eta-below"),
    (["profile", "burley", *MEDIUM, *SLAB, "--side", "bottom"], "--side"),
    (["trace", *MEDIUM, "--eta-below", "1.2", "--photons", "6400", "--output", "never.npz"], "--eta-below"),
    (["trace", *MEDIUM, *SLAB, "--side", "transmit", "--photons", "6400", "--output", "never.npz"], "--side"),
])
def test_geometry_options_that_do_not_fit_are_refused(argv, word, run_cli, one_line_error, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    one_line_error(*run_cli(argv), word)
    assert not (tmp_path / "never.npz").exists()


@pytest.mark.parametrize("argv", [
    ["profile", "standard-dipole", *MEDIUM, *SLAB, "--side", "transmit"],
    ["total", "directional-dipole", *MEDIUM, *SLAB, "--side", "transmit"],
    # refused before the reference is read (none is stored for the slab scenes yet: reading it would say so)
    ["compare", "burley", "--scene", "slab-ap0p9-tau2-t0-eta1p3", "--side", "transmit"],
])
def test_a_side_the_model_lacks_names_the_models_that_have_it(argv, run_cli, one_line_error):
    code, out, err = run_cli(argv)
    one_line_error(code, out, err, "has no transmittance")
    assert "multipole" in err and "single-scattering" in err and "no stored reference" not in err


def test_a_side_the_model_lacks_on_a_run(slab_run, run_cli, one_line_error):
    path, _ = slab_run
    one_line_error(*run_cli(["compare", "quantized-diffusion", "--run", str(path), "--side", "transmit"]),
                   "has no transmittance")


def test_a_technique_that_cannot_serve_a_slab_is_refused(tmp_path, run_cli, one_line_error):
    out = tmp_path / "never.npz"
    code, stdout, err = run_cli(["trace", *MEDIUM, *SLAB, "--variance", "dwivedi", "--photons", "6400",
                                 "--output", str(out)])
    one_line_error(code, stdout, err, "--variance dwivedi")
    assert "slab T=2" in err and "splitting" in err and not out.exists()


def test_profile_mc_of_a_half_space_run_has_no_bottom_face(halfspace_run, run_cli, one_line_error):
    one_line_error(*run_cli(["profile", "mc", "--run", str(halfspace_run), "--side", "transmit"]), "--side transmit")
    one_line_error(*run_cli(["profile", "mc", "--run", str(halfspace_run), *SLAB]), "--thickness")


def test_the_plot_of_a_bottom_face_draws_the_bottom_face(slab_run, tmp_path, run_cli, capsys):
    """compare --plot on the transmit side draws the reference's Tt bins, not its Rd bins."""
    from reports.compare_plot import panel_of

    path, _ = slab_run
    png = tmp_path / "t.png"
    code, out, _ = run_cli(["compare", "multipole", "--run", str(path), "--side", "transmit", "--plot", str(png)])
    assert code == 0 and png.stat().st_size > 0
    ref = profiles.cli.reference_of_run(path)
    outcome = profiles.cli._compare_model("multipole", ref, str(path), "transmit")
    capsys.readouterr()
    d = panel_of(outcome)
    np.testing.assert_array_equal(d["rd_ref"], ref.profile("all", "transmit")[1])
    np.testing.assert_array_equal(d["heavy_tail"], ref.heavy_tail("all", "transmit"))
    assert "transmit side" in d["title"]
