"""A curve is compared where it reaches (issue 29, item 9): a CSV curve that does not reach every
compared bin is compared on the bins it reaches across whole; the bins it reaches only in part
or not at all are left out and named (count and x ranges, ``Comparison.left_out``), and the curve
is refused only when it reaches none."""

import numpy as np
import pytest

import profiles
from bssrdf_ref.cli import main
from bssrdf_ref.models import get_model
from profiles.compare import compare, model_curve
from profiles.curves import compare_curve, covered_bins, read_curve_csv

SCENE = "paper-sa0p01-t0-eta1"
PP = 0.5e-2  # 0.5 percentage points: how close a dense dump's errors come to the model's own (test_curves)


def _profile(tmp_path, name, x, model="better-dipole", y="0"):
    path = tmp_path / name
    assert main(["profile", model, "--sigma-s", "1", "--sigma-a", "0.01", "--x", x, "--y", y,
                 "--output", str(path)]) == 0
    return path


def _compared(ref):
    """The bins the reference's own rule compares (range, precision, heavy tail)."""
    return np.isfinite(compare(ref.rd, ref).rel_error)


def test_the_readme_range_against_a_traced_run_and_the_scene(tmp_path, capsys):
    """The user story of the issue, end to end: a curve over the README's range, x in [-16, 16],
    against a run of the scene's medium and against the stored scene. The compared bins end at
    16 mean free paths (|x| = 15.84), inside the curve, so none is left out, and the curve's
    errors are the model's own on those bins."""
    c = _profile(tmp_path, "c.csv", "-16:16:641")
    run = tmp_path / "run.npz"
    assert main(["trace", "--sigma-s", "1", "--sigma-a", "0.01", "--photons", "64000", "--seed", "5", "--quiet",
                 "--output", str(run)]) == 0
    capsys.readouterr()
    for against in (["--run", str(run)], ["--scene", SCENE]):
        code = main(["compare", "--csv", str(c), *against])
        out, err = capsys.readouterr()
        assert code == 0, err
        assert "left out" not in out and "bins used" in out
    ref = profiles.load(SCENE)
    got, _ = compare_curve(read_curve_csv(c), ref)
    own = profiles.compare_model(get_model("better-dipole"), ref, with_total=False)
    assert got.bins == own.bins and got.bins_left_out == 0 and got.left_out is None
    assert abs(got.rms_rel_error - own.rms_rel_error) <= PP and abs(got.max_rel_error - own.max_rel_error) <= PP


def test_a_shorter_curve_is_compared_on_the_bins_it_reaches(tmp_path, capsys):
    """x in [-8, 8]: the bins straddling x = ±8 are reached in part and left out with those
    beyond; the bins inside give the model's own errors there."""
    ref = profiles.load(SCENE)
    c = _profile(tmp_path, "c8.csv", "-8:8:321")
    got, _ = compare_curve(read_curve_csv(c), ref)
    e = ref.x_edges
    inside = (e[:-1] >= -8.0) & (e[1:] <= 8.0)
    wanted = _compared(ref)
    assert np.array_equal(got.left_out, wanted & ~inside) and got.bins == int((wanted & inside).sum()) > 0
    assert np.array_equal(np.isfinite(got.rel_error), wanted & inside)
    straddle = np.nonzero((e[:-1] < -8.0) & (e[1:] > -8.0))[0][0]
    assert got.left_out[straddle] and not got.left_out[straddle + 1] and np.isfinite(got.rel_error[straddle + 1])
    lo, hi = e[np.nonzero(wanted)[0][[0, -1]] + [0, 1]]
    assert got.left_out_ranges == ((lo, e[straddle + 1]), (-e[straddle + 1], hi))
    assert got.bins_left_out == int((wanted & ~inside).sum())
    d = got.as_dict()
    assert d["bins_left_out"] == got.bins_left_out and d["left_out_ranges"] == [list(r) for r in got.left_out_ranges]
    model = model_curve(get_model("better-dipole"), ref)
    own = compare(model, ref, covered=inside)
    assert own.bins == got.bins and np.array_equal(own.left_out, got.left_out)
    assert abs(got.rms_rel_error - own.rms_rel_error) <= PP and abs(got.max_rel_error - own.max_rel_error) <= PP
    # the command names them: count and x ranges
    assert main(["compare", "--csv", str(c), "--scene", SCENE]) == 0
    out = capsys.readouterr().out
    line = next(ln for ln in out.splitlines() if ln.strip().startswith("left out"))
    assert f"{got.bins_left_out} bins" in line
    assert all(f"[{a:g}, {b:g}]" in line for a, b in got.left_out_ranges)
    assert f"bins used         {got.bins} " in out


def test_a_bin_reached_edge_to_edge_is_compared(tmp_path):
    """A line that ends exactly on a bin edge reaches that bin whole."""
    ref = profiles.load(SCENE)
    e = ref.x_edges
    k = int(np.searchsorted(e, 4.0))  # an edge near x = 4
    edge = float(e[k])
    c = _profile(tmp_path, "c.csv", f"{-edge!r}:{edge!r}:{int(round(2 * edge / 0.05)) + 1}")
    cov = covered_bins(read_curve_csv(c), ref)
    assert cov[k - 1] and not cov[k] and cov[len(e) - 1 - k] and not cov[len(e) - 2 - k]


def test_every_line_must_reach_a_bin(tmp_path):
    """Lines of y: a bin counts as reached when every line reaches across it."""
    ref = profiles.load("paper-sa0p01-t45-eta1")
    a = tmp_path / "a.csv"
    rows = ["x,y,rd"]
    for y, (lo, hi) in zip((0.0, 0.125, 0.25), ((-12.0, 12.0), (-12.0, 6.0), (-3.0, 12.0))):
        xs = np.linspace(lo, hi, int(round((hi - lo) / 0.1)) + 1).tolist()
        rows += [f"{x!r},{y!r},{float(np.exp(-abs(x)))!r}" for x in xs]
    a.write_text("\n".join(rows) + "\n")
    cov = covered_bins(read_curve_csv(a), ref)
    e = ref.x_edges
    assert np.array_equal(cov, (e[:-1] >= -3.0) & (e[1:] <= 6.0))


def test_a_curve_that_reaches_no_compared_bin_is_refused(tmp_path, capsys):
    c = _profile(tmp_path, "c0.csv", "-0.4:0.4:17")
    code = main(["compare", "--csv", str(c), "--scene", SCENE])
    out, err = capsys.readouterr()
    assert code == 2 and out == "" and len(err.strip().splitlines()) == 1
    assert "[-0.4, 0.4]" in err and "no whole compared bin" in err
    with pytest.raises(ValueError, match="no whole compared bin"):
        compare_curve(read_curve_csv(c), profiles.load(SCENE))


def test_left_out_bins_have_no_z_score(tmp_path):
    """With standard errors: z-scores only on the bins compared, none on those left out."""
    ref = profiles.load("paper-sa0p1-t0-eta1")
    x = np.linspace(-6.0, 10.0, 161)
    rd = get_model("quantized-diffusion").rd(ref.scene.medium, x)
    path = tmp_path / "c.csv"
    path.write_text("x,y,rd,rd_stderr\n" + "".join(f"{a!r},0.0,{b!r},{0.001 * b!r}\n"
                                                   for a, b in zip(x.tolist(), rd.tolist())))
    c, z = compare_curve(read_curve_csv(path), ref)
    assert c.bins_left_out > 0 and not np.any(np.isfinite(z[c.left_out]))
    assert np.array_equal(np.isfinite(z), np.isfinite(c.rel_error))


def test_covered_must_be_one_value_per_bin():
    ref = profiles.load(SCENE)
    with pytest.raises(ValueError, match="covered must have one value per reference bin"):
        compare(ref.rd, ref, covered=np.ones(3, dtype=bool))
