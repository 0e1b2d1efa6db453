"""Curves from files (``bssrdf-ref compare --csv FILE --scene NAME``): a dense dump of a built-in
model, written by ``bssrdf-ref profile``, gives the model's own max and RMS errors to within
0.5 percentage points; bad files are one line and exit code 2."""

import numpy as np
import pytest

import profiles
from bssrdf_ref.cli import main
from bssrdf_ref.models import get_model
from profiles.curves import compare_curve, read_curve_csv, required_range

PAPER = ("standard-dipole", "better-dipole", "quantized-diffusion", "directional-dipole", "photon-beam-diffusion",
         "burley")
#: normal and oblique incidence, η = 1 and 1.3, lengths in 1/σs and in mean free paths, a material
SCENES = ("paper-sa0p01-t0-eta1", "paper-sa0p1-t45-eta1", "paper-sa1-t60-eta1p3", "map-ap0p7-t45-eta1p3",
          "jensen-marble-r-t45")
PP = 0.5e-2  # 0.5 percentage points


def _medium_args(sc):
    m = sc.medium
    return ["--sigma-s", repr(m.sigma_s), "--sigma-a", repr(m.sigma_a), "--g", repr(m.g), "--eta", repr(m.eta),
            "--theta-i", repr(sc.theta_i)]


def dump(model: str, ref, path, per_bin: int = 10, lines: int = 9, capsys=None) -> None:
    """``bssrdf-ref profile`` of ``model`` over the reference's compared bins: ``per_bin`` points per
    bin width along x, ``lines`` lines of y from 0 to half the strip width."""
    lo, hi = required_range(ref)
    step = float(np.max(np.diff(ref.x_edges))) / per_bin
    n = int(np.ceil((hi - lo) / step)) + 1
    y = "0" if lines == 1 else f"0:{0.5 * ref.strip_width!r}:{lines}"
    argv = ["profile", model, *_medium_args(ref.scene), "--x", f"{lo!r}:{lo + (n - 1) * step!r}:{n}", "--y", y,
            "--output", str(path)]
    assert main(argv) == 0


@pytest.mark.parametrize("scene", SCENES)
def test_dense_dump_gives_the_models_errors(scene, tmp_path):
    """9 lines of y across the strip, 10 points per bin width: within 0.5 pp for all six models.
    (Measured over all 153 stored scenes in the report of this change: within 0.5 pp wherever
    the model's RMS error is under 100%, except photon beam diffusion at θi = 85°, where its
    single-scattering ridge along y = 0 needs more lines.)"""
    ref = profiles.load(scene)
    for m in PAPER:
        own = profiles.compare_model(get_model(m), ref, with_total=False, order="all")
        dump(m, ref, tmp_path / f"{m}.csv")
        got, z = compare_curve(read_curve_csv(tmp_path / f"{m}.csv"), ref)
        assert z is None and got.bins == own.bins
        assert abs(got.rms_rel_error - own.rms_rel_error) <= PP, m
        assert abs(got.max_rel_error - own.max_rel_error) <= PP, m


@pytest.mark.parametrize("scene", ["paper-sa0p1-t45-eta1", "jensen-marble-r-t45"])
def test_one_line_is_enough_for_a_radial_model(scene, tmp_path):
    """Radial models are functions of r only, so the y = 0 line determines the strip average."""
    ref = profiles.load(scene)
    for m in ("standard-dipole", "better-dipole", "quantized-diffusion", "burley"):
        own = profiles.compare_model(get_model(m), ref, with_total=False)
        dump(m, ref, tmp_path / "c.csv", per_bin=5, lines=1)
        got, _ = compare_curve(read_curve_csv(tmp_path / "c.csv"), ref)
        assert abs(got.rms_rel_error - own.rms_rel_error) <= PP and abs(got.max_rel_error - own.max_rel_error) <= PP


def test_the_command_prints_the_comparison(tmp_path, capsys):
    ref = profiles.load("paper-sa0p01-t45-eta1")
    dump("directional-dipole", ref, tmp_path / "dd.csv", lines=1)
    c, _ = compare_curve(read_curve_csv(tmp_path / "dd.csv"), ref)
    assert main(["compare", "--csv", str(tmp_path / "dd.csv"), "--scene", "paper-sa0p01-t45-eta1"]) == 0
    out = capsys.readouterr().out
    assert f"RMS rel. error    {100 * c.rms_rel_error:.2f}%" in out and f"bins used         {c.bins} " in out
    assert "note" in out and "--y 0:0.25:9" in out  # one line at oblique incidence: says what a directional curve needs


def test_standard_errors_drop_imprecise_bins_and_give_z_scores(tmp_path, capsys):
    """A curve's own relative standard error of 5% or more leaves a bin out, as for the reference."""
    ref = profiles.load("paper-sa0p1-t0-eta1")
    x = np.linspace(-16.5, 16.5, 331)
    rd = get_model("quantized-diffusion").rd(ref.scene.medium, x)
    se = np.where(x > 0, 0.2 * rd, 0.001 * rd)  # the forward side too noisy to use
    text = "x,y,rd,rd_stderr\n" + "".join(f"{a!r},0.0,{b!r},{c!r}\n" for a, b, c in zip(x.tolist(), rd.tolist(),
                                                                                     se.tolist()))
    (tmp_path / "c.csv").write_text(text)
    c, z = compare_curve(read_curve_csv(tmp_path / "c.csv"), ref)
    used = np.isfinite(c.rel_error)
    assert used.any() and np.all(ref.x[used] < 0)
    own = np.isfinite(profiles.compare(ref.rd, ref).rel_error)
    assert used.sum() == (own & (ref.x < 0)).sum()
    assert np.array_equal(np.isfinite(z), used)
    assert main(["compare", "--csv", str(tmp_path / "c.csv"), "--scene", "paper-sa0p1-t0-eta1"]) == 0
    assert "RMS z-score" in capsys.readouterr().out


ROWS = [f"{x:g},0,{np.exp(-abs(x)):.6g}\n" for x in np.linspace(-17, 17, 341)]
GOOD = "x,y,rd\n" + "".join(ROWS)


@pytest.mark.parametrize("text, word", [
    ("x,rd\n0,1\n1,2\n", "the header must be x,y,rd"),
    ("# only a comment\n", "no header"),
    (GOOD.replace(",0,0.367879\n", ",0,abc\n", 1), "rd must be a number"),
    (GOOD.replace("\n1,0,", "\none,0,", 1), "x must be a number"),
    (GOOD.replace(",0,0.367879\n", ",0,nan\n", 1), "rd must be finite"),
    (GOOD.replace(",0,0.367879\n", ",0,inf\n", 1), "rd must be finite"),
    ("x,y,rd\n" + "".join(ROWS[:200] + ROWS[201:202] + ROWS[200:201] + ROWS[202:]), "unsorted"),
    ("x,y,rd\n" + "".join(ROWS[:201] + ROWS[200:]), "duplicate"),
    ("x,y,rd\n0,0,1\n", "too few points"),
    ("x,y,rd\n" + "".join(f"{x:g},0,1\n" for x in np.linspace(-0.4, 0.4, 9)), "across no whole compared bin"),
    ("x,y,rd\n" + "".join(f"{x:g},0,1\n" for x in np.linspace(-17, 17, 18)), "too few points: a gap"),
    (GOOD.replace("\n1,0,", "\n1,0,1,", 1), "4 values"),
    (GOOD + "0,0.5,1\n0,-0.5,1\n", "symmetric in y"),
    (GOOD.replace(",0,", ",0.1,"), "no line at y = 0"),
    (GOOD + GOOD.split("\n", 1)[1].replace(",0,", ",0.1,"), "the lines reach |y| = 0.1"),
    ("# sigma_s=1 sigma_a=0.5 g=0 eta=1\n" + GOOD, "sigma_a=0.5"),
    ("# theta_i=45\n" + GOOD, "theta_i=45"),
    ("x,y,rd,rd_stderr\n0,0,1,-1\n1,0,1,1\n", "rd_stderr must be >= 0"),
])
def test_bad_files_are_one_line_and_exit_code_2(text, word, tmp_path, capsys):
    (tmp_path / "bad.csv").write_text(text)
    code = main(["compare", "--csv", str(tmp_path / "bad.csv"), "--scene", "paper-sa0p1-t0-eta1"])
    out, err = capsys.readouterr()
    assert code == 2 and out == "" and len(err.strip().splitlines()) == 1 and word in err, err


def test_a_good_file_and_a_stated_matching_medium_pass(tmp_path, capsys):
    (tmp_path / "ok.csv").write_text("# sigma_s=1 sigma_a=0.1 g=0 eta=1 theta_i=0\n" + GOOD)
    assert main(["compare", "--csv", str(tmp_path / "ok.csv"), "--scene", "paper-sa0p1-t0-eta1"]) == 0
    assert "RMS rel. error" in capsys.readouterr().out


@pytest.mark.parametrize("argv, word", [
    (["compare", "--scene", "paper-sa0p1-t0-eta1"], "either MODEL or --csv"),
    (["compare", "burley", "--csv", "x.csv", "--scene", "paper-sa0p1-t0-eta1"], "either MODEL or --csv"),
    (["compare", "--csv", "/no/such/file.csv", "--scene", "paper-sa0p1-t0-eta1"], "cannot be read"),
    (["compare", "--csv", "x.csv", "--scene", "nope"], "scene"),
])
def test_bad_compare_arguments(argv, word, capsys):
    assert main(argv) == 2
    assert word in capsys.readouterr().err
