"""Every CSV that ``bssrdf-ref profile`` writes is read by standard readers (issue 29, item 3):
the header is line 1 for ``csv.DictReader`` and ``numpy.genfromtxt(names=True)``, on stdout and
in ``--output``, for every source (a model, ``mc`` of each tally, ``--x``, ``--order``, ``--y``
lines); what the numbers are goes to the sidecar ``FILE.json`` and comes back from it whole.
(The report's CSVs: ``tests/reports/test_csv_files.py``.)"""

import csv
import io
import json
from pathlib import Path

import numpy as np
import pytest

from bssrdf_ref import Medium
from bssrdf_ref.cli import main
from bssrdf_ref.sidecar import read_sidecar, sidecar_path
from montecarlo import Result
from montecarlo.cli import bins_provenance
from profiles.curves import read_curve_csv

MEDIUM = ["--sigma-s", "1", "--sigma-a", "0.1"]


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """A run at 30° with both plane tallies, and one at normal incidence with the radial tally."""
    d = tmp_path_factory.mktemp("runs")
    oblique, normal = d / "oblique.npz", d / "normal.npz"
    assert main(["trace", *MEDIUM, "--theta-i", "30", "--photons", "6400", "--seed", "3", "--grid=-4.25:4.25:17",
                 "--estimator", "both", "--quiet", "--output", str(oblique)]) == 0
    assert main(["trace", *MEDIUM, "--photons", "3200", "--seed", "4", "--grid=-2.25:2.25:9", "--quiet",
                 "--output", str(normal)]) == 0
    return {"oblique": oblique, "normal": normal}


#: (name, argv after 'profile', header, rows) of every variant; RUN stands for a run of `runs`
VARIANTS = [
    ("model", ["standard-dipole", *MEDIUM, "--x", "-4:4:9"], ["x", "y", "rd"], 9),
    ("model lines of y", ["directional-dipole", *MEDIUM, "--theta-i", "45", "--x", "-4:4:9", "--y", "0:0.25:3"],
     ["x", "y", "rd"], 27),
    ("mc plane_nee", ["mc", "--run", "RUN:oblique"], ["x", "y", "rd", "rd_stderr"], 17),
    ("mc plane_strip --x", ["mc", "--run", "RUN:oblique", "--tally", "plane_strip", "--x", "-4:4:33"],
     ["x", "y", "rd", "rd_stderr"], 33),
    ("mc --order single", ["mc", "--run", "RUN:oblique", "--order", "single"], ["x", "y", "rd", "rd_stderr"], 17),
    ("mc radial", ["mc", "--run", "RUN:normal", "--tally", "radial"], ["x", "y", "rd", "rd_stderr"],
     66),  # the radial tally's own 33 annuli, r in [0, 16.5], on both sides of the entry point
]


def _argv(argv, runs):
    return [str(runs[a.split(":", 1)[1]]) if a.startswith("RUN:") else a for a in argv]


def _read_both(text: str, header, rows):
    """The CSV as csv.DictReader and numpy.genfromtxt(names=True) read it: the same columns, rows
    and numbers."""
    got = list(csv.DictReader(io.StringIO(text)))
    assert len(got) == rows and list(got[0]) == header
    table = np.genfromtxt(io.StringIO(text), names=True, delimiter=",")
    assert table.dtype.names == tuple(header) and table.shape == (rows,)
    for col in header:
        np.testing.assert_array_equal(table[col], [float(r[col]) for r in got])
    assert np.all(np.isfinite(table["x"])) and np.all(table["rd"] >= 0)
    return table


@pytest.mark.parametrize("name, argv, header, rows", VARIANTS, ids=[v[0] for v in VARIANTS])
def test_standard_readers_read_stdout_and_output(name, argv, header, rows, runs, tmp_path, capsys):
    argv = ["profile", *_argv(argv, runs)]
    assert main(argv) == 0
    out = capsys.readouterr().out
    assert out.splitlines()[0] == ",".join(header)
    table = _read_both(out, header, rows)
    path = tmp_path / "c.csv"
    assert main([*argv, "--output", str(path)]) == 0
    assert capsys.readouterr().out == ""
    np.testing.assert_array_equal(_read_both(path.read_text(), header, rows), table)
    side = read_sidecar(path)
    assert side["columns"] == header and side["rows"] == rows and side["csv"] == "c.csv"
    assert side["values"] == ("bin averages" if argv[1] == "mc" else "point values")


def test_the_comments_line_is_only_there_when_asked(runs, tmp_path, capsys):
    """--comments puts the provenance on a '#' line before the header, for comment-aware
    readers; they then read the same table as without it."""
    argv = ["profile", "mc", "--run", str(runs["oblique"])]
    assert main(argv) == 0
    plain = capsys.readouterr().out
    assert main([*argv, "--comments"]) == 0
    commented = capsys.readouterr().out
    first, rest = commented.split("\n", 1)
    assert first.startswith("# profile mc: bin averages") and rest == plain
    table = np.genfromtxt(io.StringIO(commented), names=True, delimiter=",", skip_header=1)
    assert table.dtype.names == ("x", "y", "rd", "rd_stderr")
    rows = list(csv.DictReader(ln for ln in io.StringIO(commented) if not ln.startswith("#")))
    assert len(rows) == table.size == 17
    assert main(["profile", "burley", *MEDIUM, "--x", "0:2:3", "--comments"]) == 0
    first = capsys.readouterr().out.splitlines()[0]
    assert first.startswith("# profile burley: point values;") and "sigma_a=0.1" in first


def test_the_sidecar_round_trips(runs, tmp_path, capsys):
    """What the sidecar says is what the run and the options were, and compare --csv reads the
    same provenance from the sidecar as from the comment line."""
    run = runs["oblique"]
    res = Result.load(run)
    path = tmp_path / "d.csv"
    assert main(["profile", "mc", "--run", str(run), "--tally", "plane_strip", "--order", "single",
                 "--output", str(path)]) == 0
    side = json.loads(sidecar_path(path).read_text())
    assert side == read_sidecar(path)
    assert Medium(**side["medium"]) == res.medium and side["theta_i"] == res.theta_i == 30.0
    assert side["bins"] == bins_provenance(res, "plane_strip") and side["order"] == "single"
    assert side["run"] == {"file": str(run), "photons": res.photons, "seed": res.seed, "partial": res.partial}
    e = res.arrays["plane_strip/x_edges"]
    assert np.allclose(np.linspace(*map(float, side["bins"]["grid"].split(":")[:2]), int(side["bins"]["grid"]
                                                                                         .split(":")[2]) + 1), e)
    from_sidecar = read_curve_csv(path)
    assert main(["profile", "mc", "--run", str(run), "--tally", "plane_strip", "--order", "single", "--comments"]) == 0
    (tmp_path / "old.csv").write_text(capsys.readouterr().out)  # the comment line alone, as files had it before
    from_comment = read_curve_csv(tmp_path / "old.csv")
    assert from_sidecar.stated == from_comment.stated and from_sidecar.bins == from_comment.bins
    assert from_sidecar.stated_in == "d.csv.json" and from_comment.stated_in == "a comment"
    np.testing.assert_array_equal(from_sidecar.rd[0], from_comment.rd[0])
    # a model's sidecar: the medium and angle
    assert main(["profile", "better-dipole", *MEDIUM, "--theta-i", "30", "--x", "0:2:3", "--output",
                 str(tmp_path / "m.csv")]) == 0
    m = read_sidecar(tmp_path / "m.csv")
    assert m["model"] == "better-dipole" and m["theta_i"] == 30.0 and Medium(**m["medium"]) == Medium(1, 0.1)
    assert read_curve_csv(tmp_path / "m.csv").stated == {"sigma_s": 1.0, "sigma_a": 0.1, "g": 0.0, "eta": 1.0,
                                                         "theta_i": 30.0}


def test_the_sidecar_keeps_clear_of_the_run_and_the_json_dump(runs, tmp_path):
    """FILE.csv.json, not FILE.json: a dump named after its run leaves the run's manifest whole,
    and the JSON dump of the same curve stays beside the CSV and its sidecar."""
    import shutil

    run = tmp_path / "run.npz"
    for src in (runs["normal"], runs["normal"].with_suffix(".json")):
        shutil.copy(src, tmp_path / ("run" + src.suffix))
    manifest = run.with_suffix(".json").read_bytes()
    assert main(["profile", "mc", "--run", str(run), "--output", str(tmp_path / "run.csv")]) == 0
    assert run.with_suffix(".json").read_bytes() == manifest and Result.load(run).photons == 3200
    assert read_sidecar(tmp_path / "run.csv")["values"] == "bin averages"
    argv = ["profile", "burley", *MEDIUM, "--x", "0:2:3", "--output"]
    assert main([*argv, str(tmp_path / "c.csv")]) == 0 and main([*argv, str(tmp_path / "c.json"), "--format",
                                                                  "json"]) == 0
    assert json.loads((tmp_path / "c.json").read_text())["x"] == [0.0, 1.0, 2.0]
    assert read_sidecar(tmp_path / "c.csv")["model"] == "burley"


def test_a_sidecar_of_other_contents_is_refused(runs, tmp_path, capsys):
    """A CSV written again without its sidecar (a shell redirection over it) is not read with the
    provenance of its former contents: one line naming the sidecar."""
    path = tmp_path / "d.csv"
    assert main(["profile", "mc", "--run", str(runs["oblique"]), "--output", str(path)]) == 0
    assert main(["profile", "mc", "--run", str(runs["oblique"]), "--order", "single"]) == 0
    path.write_text(capsys.readouterr().out)
    code = main(["compare", "--csv", str(path), "--run", str(runs["oblique"])])
    out, err = capsys.readouterr()
    assert code == 2 and out == "" and len(err.strip().splitlines()) == 1
    assert "d.csv.json" in err and "SHA-256 differs" in err


@pytest.mark.parametrize("edit, word", [
    (lambda d: d.pop("bins"), "'bins'"),
    (lambda d: d["bins"].pop("grid"), "'grid'"),
    (lambda d: d["bins"].pop("strip_width"), "'strip_width'"),
    (lambda d: d.update(values="samples"), "'values'"),
    (lambda d: d.update(format="other 2"), "'format'"),
])
def test_a_sidecar_that_lacks_what_compare_needs_is_refused(edit, word, runs, tmp_path, capsys):
    """compare --csv of a profile mc dump must know its bins: a sidecar that does not say them
    is one line naming what is missing, exit code 2."""
    path = tmp_path / "d.csv"
    assert main(["profile", "mc", "--run", str(runs["oblique"]), "--output", str(path)]) == 0
    side = json.loads(sidecar_path(path).read_text())
    edit(side)
    sidecar_path(path).write_text(json.dumps(side))
    code = main(["compare", "--csv", str(path), "--run", str(runs["oblique"])])
    out, err = capsys.readouterr()
    assert code == 2 and out == "" and len(err.strip().splitlines()) == 1 and word in err, err


def test_a_dump_to_stdout_says_on_stderr_what_its_values_are(runs, capsys):
    assert main(["profile", "mc", "--run", str(runs["oblique"])]) == 0
    out, err = capsys.readouterr()
    assert "#" not in out and "bin averages" in err and "plane_nee bins -4.25:4.25:17" in err and "--output" in err
    assert main(["profile", "burley", *MEDIUM, "--x", "0:2:3"]) == 0
    assert capsys.readouterr().err == ""


def test_comments_with_json_is_refused(capsys):
    code = main(["profile", "burley", *MEDIUM, "--format", "json", "--comments"])
    out, err = capsys.readouterr()
    assert code == 2 and out == "" and "--comments" in err


def test_the_sidecar_in_the_changes_page_is_the_one_written(runs, tmp_path):
    """docs/changes.md shows a profile mc sidecar: the same keys as one written now."""
    page = (Path(__file__).resolve().parents[1] / "docs" / "changes.md").read_text(encoding="utf-8")
    shown = json.loads(page.split("```json\n", 1)[1].split("```", 1)[0])
    assert main(["profile", "mc", "--run", str(runs["oblique"]), "--output", str(tmp_path / "c.csv")]) == 0
    written = read_sidecar(tmp_path / "c.csv")
    assert set(shown) == set(written) and set(shown["bins"]) == set(written["bins"])
    assert set(shown["run"]) == set(written["run"]) and set(shown["medium"]) == set(written["medium"])
