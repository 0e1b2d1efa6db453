"""``bssrdf-ref compare (MODEL | --csv FILE) --run RUN.npz [--plot FILE.png]`` (issue 17, item 2):
a model or a curve held against a run the user traced, with a scene's metrics on the run's own
bins, errors and flags; the panel drawn in the paper's style for a scene and for a run; bad files
and mismatched runs are one line and exit code 2."""

import re

import numpy as np
import pytest

import profiles
from bssrdf_ref import Medium
from bssrdf_ref.cli import main
from bssrdf_ref.models import get_model
from montecarlo import Radial, TallySpec, simulate

MEDIUM = ["--sigma-s", "2", "--sigma-a", "0.2", "--g", "0.5", "--eta", "1.3", "--theta-i", "30"]
PNG = b"\x89PNG\r\n\x1a\n"



@pytest.fixture(scope="module")
def run(tmp_path_factory):
    path = tmp_path_factory.mktemp("run") / "mine.npz"
    assert main(["trace", *MEDIUM, "--photons", "40000", "--seed", "5", "--grid=-4.25:4.25:17", "--quiet",
                 "--output", str(path)]) == 0
    return path


def test_a_model_against_your_own_run(run, run_cli):
    """The metrics are profiles.compare_model's on a Reference made of the run: its bins, its
    errors, its heavy-tail flags."""
    from profiles.cli import reference_of_run

    code, out, _ = run_cli(["compare", "standard-dipole", "--run", str(run)])
    assert code == 0 and out.startswith(f"model standard-dipole on run {run}")
    ref = reference_of_run(run)
    c = profiles.compare_model(get_model("standard-dipole"), ref)
    assert f"bins used         {c.bins} " in out and f"RMS rel. error    {100 * c.rms_rel_error:.2f}%" in out
    assert ref.x_edges.size == 18 and ref.scene.medium.g == 0.5 and ref.scene.theta_i == 30.0
    flagged = ref.heavy_tail()
    assert not np.any(np.isfinite(c.rel_error[flagged]))


def test_a_curve_against_your_own_run(run, tmp_path, capsys, run_cli):
    """The run's own profile mc dump is the run's bins: compared bin to bin, it agrees exactly."""
    dump = tmp_path / "own.csv"
    assert main(["profile", "mc", "--run", str(run), "--output", str(dump)]) == 0
    code, out, _ = run_cli(["compare", "--csv", str(dump), "--run", str(run)])
    assert code == 0 and "bin to bin" in out and "RMS rel. error    0.00%" in out and "RMS z-score       0.00" in out
    # a model's dense point dump of the run's medium gives the model's own errors, within 0.5 points
    pts = tmp_path / "sd.csv"
    assert main(["profile", "standard-dipole", *MEDIUM, "--x", "-4.5:4.5:181", "--output", str(pts)]) == 0
    capsys.readouterr()
    code, out, _ = run_cli(["compare", "--csv", str(pts), "--run", str(run)])
    got = float(re.search(r"RMS rel. error\s+([\d.]+)%", out).group(1))
    _, own, _ = run_cli(["compare", "standard-dipole", "--run", str(run)])
    want = float(re.search(r"RMS rel. error\s+([\d.]+)%", own).group(1))
    assert code == 0 and abs(got - want) <= 0.5


@pytest.mark.parametrize("against", ["scene", "run"])
def test_plot_draws_the_panel(run, tmp_path, against, run_cli):
    where = ["--scene", "paper-sa0p1-t45-eta1"] if against == "scene" else ["--run", str(run)]
    png = tmp_path / "sub" / "panel.png"
    code, out, _ = run_cli(["compare", "directional-dipole", *where, "--plot", str(png)])
    assert code == 0 and f"plot              {png}" in out
    assert png.read_bytes()[:8] == PNG and png.stat().st_size > 20_000


def test_plot_of_a_curve_and_its_panel_data(run, tmp_path):
    """The panel shows the reference, its ±2σ band and flags, and the curve's per-bin errors."""
    from profiles.cli import reference_of_run
    from reports.compare_plot import panel_of

    dump = tmp_path / "own.csv"
    assert main(["profile", "mc", "--run", str(run), "--output", str(dump)]) == 0
    png = tmp_path / "c.png"
    assert main(["compare", "--csv", str(dump), "--run", str(run), "--plot", str(png)]) == 0
    assert png.read_bytes()[:8] == PNG
    import profiles.cli as pc

    ref = reference_of_run(run)
    d = panel_of(pc._compare_csv(str(dump), ref, str(run)))
    np.testing.assert_array_equal(d["rd_ref"], ref.rd)
    np.testing.assert_array_equal(d["heavy_tail"], ref.heavy_tail())
    used = np.isfinite(d["used"])
    assert used.any() and np.all(d["rel_error"][str(dump)][used] == 0.0)


@pytest.fixture(scope="module")
def radial_only(tmp_path_factory):
    path = tmp_path_factory.mktemp("radial") / "radial.npz"
    res = simulate(Medium(1.0, 0.3), 0.0, 3200, 1, tallies=TallySpec(radial=Radial((0, 4, 8))), progress=False)
    res.save(path)
    return path


def test_bad_files_and_mismatched_runs(run, radial_only, tmp_path, run_cli, one_line_error):
    (tmp_path / "run.csv").write_text("x,y,rd\n")
    (tmp_path / "junk.npz").write_bytes(b"not a zip")
    other = tmp_path / "other.csv"
    other.write_text("# sigma_s=1 sigma_a=0.2 g=0.5 eta=1.3 theta_i=30\nx,y,rd\n"
                     + "".join(f"{x!r},0,{float(np.exp(-abs(x)))!r}\n" for x in np.linspace(-5, 5, 201).tolist()))
    cases = [
        (["compare", "burley", "--run", str(tmp_path / "none.npz")], "--run"),
        (["compare", "burley", "--run", str(tmp_path / "run.csv")], ".npz"),
        (["compare", "burley", "--run", str(tmp_path / "junk.npz")], "--run"),
        (["compare", "burley", "--run", str(radial_only)], "no plane-of-incidence bins"),
        (["compare", "burley", "--run", str(run), "--scene", "paper-sa0p1-t0-eta1"], "--scene NAME or --run"),
        (["compare", "--csv", str(other), "--run", str(run)], "sigma_s=1"),
        (["compare", "burley", "--run", str(run), "--plot", str(tmp_path / "p.pdf")], "--plot"),
        (["compare", "burley", "--run", str(run), "--plot", "/proc/p.png"], "--plot /proc/p.png"),
        (["compare", "no-such-model", "--run", str(run)], "model"),
    ]
    for argv, word in cases:
        one_line_error(*run_cli(argv), word)
