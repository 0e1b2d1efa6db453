"""``trace --angles`` and ``profile mc --angles`` (issue 31): the tally of exit direction by position
from the command line, its CSV (header on line 1, the sidecar saying what the values are) and
JSON, and bad input in one line with exit code 2."""

import csv
import io
import json

import numpy as np
import pytest

from bssrdf_ref.cli import main
from bssrdf_ref.sidecar import read_sidecar
from montecarlo import Result

MEDIUM = ["--sigma-s", "1", "--sigma-a", "0.1", "--eta", "1.3"]


def _run(argv, capsys):
    code = main(argv)
    out, err = capsys.readouterr()
    return code, out, err


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """An oblique run with the angles on the plane bins (and the analog strip), one at normal incidence
    on the annuli, one without the tally."""
    d = tmp_path_factory.mktemp("angles")
    paths = {k: d / f"{k}.npz" for k in ("plane", "radial", "none")}
    common = ["--photons", "20000", "--seed", "2", "--quiet"]
    assert main(["trace", *MEDIUM, "--theta-i", "45", *common, "--grid=-2:2:8", "--estimator", "strip",
                 "--angles", "4,6", "--output", str(paths["plane"])]) == 0
    assert main(["trace", *MEDIUM, *common, "--radial", "0:2:4", "--angles", "3,2", "--angles-at", "radial",
                 "--output", str(paths["radial"])]) == 0
    assert main(["trace", *MEDIUM, *common, "--grid=-2:2:8", "--output", str(paths["none"])]) == 0
    return paths


def test_trace_angles_stores_the_tally_on_the_trace_bins(runs):
    res = Result.load(runs["plane"])
    t = res.tallies.direction_by_position
    assert (t.position, t.positions.n, t.width, t.n_mu, t.n_phi) == ("x", 8, 0.5, 4, 6)
    a = res.angles()
    np.testing.assert_allclose(a.exitance(), res.value("plane_strip")[0], rtol=1e-12, atol=1e-15)
    r = Result.load(runs["radial"]).tallies.direction_by_position
    assert (r.position, r.positions.start, r.positions.stop, r.positions.n, r.n_mu, r.n_phi) == ("r", 0.0, 2.0, 4, 3, 2)


def test_profile_mc_angles_csv_is_read_whole_and_says_what_it_holds(runs, tmp_path, capsys):
    out = tmp_path / "angles.csv"
    code, _, err = _run(["profile", "mc", "--run", str(runs["plane"]), "--angles", "--output", str(out)], capsys)
    assert code == 0 and err == ""
    text = out.read_text()
    rows = list(csv.DictReader(io.StringIO(text)))
    assert list(rows[0]) == ["x", "mu_o", "phi_o", "value", "value_stderr", "heavy_tail"] and len(rows) == 8 * 4 * 6
    table = np.genfromtxt(io.StringIO(text), names=True, delimiter=",")
    a = Result.load(runs["plane"]).angles()
    np.testing.assert_array_equal(table["value"], a.value.ravel())
    np.testing.assert_array_equal(table["heavy_tail"].astype(bool), a.heavy_tail.ravel())
    side = read_sidecar(out)
    assert side["bins"] == {"tally": "direction_by_position", "grid": "-2.0:2.0:8", "strip_width": 0.5, "n_mu": 4,
                            "n_phi": 6}
    assert "per unit cos(theta_o) per unit phi_o" in side["values"] and side["theta_i"] == 45.0
    # on stdout without --output: the same rows, and one note on stderr
    code, text2, err = _run(["profile", "mc", "--run", str(runs["plane"]), "--angles"], capsys)
    assert code == 0 and text2 == text and len(err.strip().splitlines()) == 1


def test_profile_mc_angles_json_and_order(runs, capsys):
    code, text, _ = _run(["profile", "mc", "--run", str(runs["radial"]), "--angles", "--order", "single",
                          "--format", "json"], capsys)
    assert code == 0
    doc = json.loads(text)
    a = Result.load(runs["radial"]).angles("single")
    assert doc["position"] == "r" and doc["order"] == "single"
    np.testing.assert_array_equal(np.array(doc["value"]), a.value)
    np.testing.assert_array_equal(np.array(doc["position_edges"]), a.position_edges)
    assert np.array(doc["value_stderr"]).shape == (4, 3, 2)


@pytest.mark.parametrize("argv, match", [
    (["--angles", "0,8"], "--angles NMU must be"),
    (["--angles", "8,0"], "--angles NPHI must be"),
    (["--angles", "8"], "--angles must be NMU,NPHI"),
    (["--angles", "a,b"], "--angles must be NMU,NPHI"),
    (["--angles-at", "radial"], "--angles-at goes with --angles"),
    (["--angles", "4,4", "--strip-width", "0"], "width"),
])
def test_trace_bad_angles(tmp_path, capsys, argv, match):
    code, _, err = _run(["trace", *MEDIUM, "--photons", "640", "--quiet", *argv, "--output", str(tmp_path / "r.npz")],
                        capsys)
    assert code == 2 and match in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "r.npz").exists()


@pytest.mark.parametrize("run, argv, match", [
    ("none", [], "has no direction_by_position tally"),
    ("plane", ["--x", "0:1:3"], "--x is for a profile"),
    ("plane", ["--tally", "plane_strip"], "--tally is for a profile"),
    ("plane", ["--order", "order_3"], "--order must be one of"),
])
def test_profile_mc_bad_angles(runs, capsys, run, argv, match):
    code, out, err = _run(["profile", "mc", "--run", str(runs[run]), "--angles", *argv], capsys)
    assert code == 2 and out == "" and match in err and len(err.strip().splitlines()) == 1


def test_angles_is_only_for_profile_mc(capsys):
    code, _, err = _run(["profile", "standard-dipole", "--sigma-s", "1", "--sigma-a", "0.1", "--angles"], capsys)
    assert code == 2 and "--angles" in err
