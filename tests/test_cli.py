"""The bssrdf-ref command line: each subcommand, the output formats, bad input (exit code 2)."""

import csv
import io
import json
import subprocess
import sys

import numpy as np
import pytest

from bssrdf_ref import Medium
from bssrdf_ref.cli import main, parse_range
from bssrdf_ref.integrate import plane_integral
from bssrdf_ref.models import get_model, model_names
from bssrdf_ref.numtext import signed

MEDIUM = ["--sigma-s", "1", "--sigma-a", "0.01"]


def run(argv, capsys):
    code = main(argv)
    out, err = capsys.readouterr()
    return code, out, err


def test_models_lists_every_registered_model(capsys):
    code, out, _ = run(["models"], capsys)
    assert code == 0
    assert [line.split()[0] for line in out.splitlines()] == model_names()


def test_profile_csv_matches_the_model(capsys):
    code, out, _ = run(["profile", "standard-dipole", *MEDIUM, "--x", "-16:16:33", "--y", "0.5"], capsys)
    assert code == 0
    rows = list(csv.DictReader(io.StringIO(out)))
    assert list(rows[0]) == ["x", "y", "rd"]
    x = np.array([float(r["x"]) for r in rows])
    assert np.allclose(x, np.linspace(-16, 16, 33))
    want = get_model("standard-dipole").rd(Medium(1, 0.01), x, 0.5)
    assert np.array_equal([float(r["rd"]) for r in rows], want)  # repr round-trips exactly
    assert all(float(r["y"]) == 0.5 for r in rows)


def test_profile_json_with_material_and_angle(capsys, tmp_path):
    path = tmp_path / "p.json"
    code, out, _ = run(["profile", "directional-dipole", "--material", "marble", "--channel", "g",
                        "--theta-i", "45", "--x", "-2:2:5", "--format", "json", "--output", str(path)], capsys)
    assert code == 0 and out == ""
    doc = json.loads(path.read_text())
    assert set(doc) == {"model", "medium", "theta_i", "x", "y", "rd"}
    assert doc["model"] == "directional-dipole" and doc["theta_i"] == 45.0
    assert doc["medium"] == Medium.from_material("marble", "g").as_dict()
    assert len(doc["rd"]) == 5


def test_total_closed_form_and_numerical(capsys):
    code, out, _ = run(["total", "standard-dipole", *MEDIUM], capsys)
    value, how = out.split()
    assert code == 0 and how == "model-total"
    assert float(value) == pytest.approx(get_model("standard-dipole").total(Medium(1, 0.01)), rel=1e-9)
    code, out, _ = run(["total", "directional-dipole", *MEDIUM, "--theta-i", "30"], capsys)
    assert code == 0 and out.split()[1] == "plane-integral"
    want = plane_integral(get_model("directional-dipole"), Medium(1, 0.01), 30.0)
    assert float(out.split()[0]) == pytest.approx(want, rel=1e-9)


@pytest.mark.parametrize(
    "argv, word",
    [
        (["profile", "no-such-model", *MEDIUM], "model"),
        (["profile", "burley", "--sigma-s", "-1", "--sigma-a", "0.1"], "sigma_s"),
        (["profile", "burley", "--sigma-s", "1", "--sigma-a", "0.1", "--g", "1"], "g"),
        (["profile", "burley", "--sigma-s", "1", "--sigma-a", "0.1", "--eta", "0"], "eta"),
        (["profile", "burley", *MEDIUM, "--theta-i", "90"], "theta_i"),
        (["profile", "burley", *MEDIUM, "--x", "0:1"], "START:STOP:N"),
        (["profile", "burley", *MEDIUM, "--x", "0:1:0"], "N"),
        (["profile", "burley", "--sigma-s", "1"], "sigma-a"),
        (["profile", "burley", "--material", "marble"], "channel"),
        (["profile", "burley", "--material", "nothing", "--channel", "r"], "material"),
        (["profile", "burley", "--material", "marble", "--channel", "r", "--g", "0.5"], "material"),
        (["total", "burley", *MEDIUM, "--theta-i", "abc"], "theta-i"),
        (["profile", "burley", *MEDIUM, "--format", "xml"], "format"),
        (["profile", "burley", *MEDIUM, "--y", "abc"], "y must be a number"),
        (["profile", "burley", *MEDIUM, "--y", "0:1"], "START:STOP:N"),
        (["report", "--models", "a,,b"], "--models"),
        (["frobnicate"], "frobnicate"),
    ],
)
def test_bad_input_is_one_line_and_exit_code_2(argv, word, capsys):
    code, out, err = run(argv, capsys)
    assert code == 2
    assert out == ""
    assert len(err.strip().splitlines()) == 1 and word in err


def test_negative_range_start_as_users_type_it(capsys):
    code, out, _ = run(["profile", "burley", *MEDIUM, "--x", "-1:1:3", "--y", "-0.5"], capsys)
    assert code == 0 and out.splitlines()[1].startswith("-1.0,-0.5,")


def test_profile_lines_of_y(capsys):
    """--y START:STOP:N writes one line of --x per y, each the model's point values."""
    code, out, _ = run(["profile", "directional-dipole", *MEDIUM, "--theta-i", "45", "--x", "-1:1:5", "--y", "0:0.5:3"],
                       capsys)
    rows = np.array([[float(v) for v in line.split(",")] for line in out.strip().splitlines()[1:]])
    assert code == 0 and rows.shape == (15, 3)
    assert np.array_equal(rows[:, 1], np.repeat([0.0, 0.25, 0.5], 5))
    assert np.array_equal(rows[:, 0], np.tile(np.linspace(-1, 1, 5), 3))
    want = get_model("directional-dipole").rd(Medium(1, 0.01), rows[:, 0], rows[:, 1], 45.0)
    assert np.array_equal(rows[:, 2], want)


def test_parse_range_includes_both_ends():
    assert np.array_equal(parse_range("-16:16:321"), np.linspace(-16, 16, 321))
    assert parse_range("2:2:1").tolist() == [2.0]


@pytest.mark.parametrize("sub", ["models", "profile", "total"])
def test_help_has_an_example(sub):
    out = subprocess.run([sys.executable, "-m", "bssrdf_ref.cli", sub, "--help"], capture_output=True, text=True)
    assert out.returncode == 0 and "example" in out.stdout and "bssrdf-ref" in out.stdout


def test_compare_prints_the_metrics_of_profiles_compare(capsys):
    import profiles

    code, out, _ = run(["compare", "quantized-diffusion", "--scene", "paper-sa0p01-t0-eta1"], capsys)
    assert code == 0
    c = profiles.compare_model(get_model("quantized-diffusion"), profiles.load("paper-sa0p01-t0-eta1"))
    assert f"RMS rel. error    {100 * c.rms_rel_error:.2f}%" in out
    assert f"({signed(100 * c.total_rel_error, 2)}%)" in out
    code, out, err = run(["compare", "burley", "--scene", "nope"], capsys)
    assert code == 2 and "scene" in err


def test_scenes_lists_the_catalogue(capsys):
    import profiles

    code, out, _ = run(["scenes"], capsys)
    assert code == 0
    assert [line.split()[0] for line in out.splitlines()] == profiles.scene_names()
    # every half-space reference is stored; the slabs' are traced apart (tests/test_cli_slab.py lists them)
    code, out, _ = run(["scenes", "--geometry", "halfspace"], capsys)
    assert code == 0 and [line.split()[0] for line in out.splitlines()] == profiles.scene_names(geometry="halfspace")
    assert all(line.endswith("stored") for line in out.splitlines())
