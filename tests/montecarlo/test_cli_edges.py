"""Edges of ``trace`` and ``profile mc`` (issue 17): an output that cannot be written is refused
before any work, a target whose floor no bin reaches is refused, counts as users type them,
options named as typed, and ``--tally`` offering only what a run has."""

import json
import subprocess
import sys

import pytest

from bssrdf_ref import Medium
from bssrdf_ref.cli import main
from montecarlo import PlaneStrip, TallySpec, Target, simulate

QUICK = ["trace", "--sigma-s", "1", "--sigma-a", "0.3", "--grid=-2.25:2.25:9", "--quiet"]



@pytest.fixture()
def no_simulate(monkeypatch):
    """Fail the test if a photon is traced: bad input must be refused before any work."""
    import importlib

    sim = importlib.import_module("montecarlo.simulate")

    def traced(*a, **k):
        raise AssertionError("simulate was called: the work started before the input was checked")

    monkeypatch.setattr(sim, "simulate", traced)


@pytest.mark.parametrize("where", ["/proc/x.npz", "/proc/no/such/dir/x.npz"])
def test_an_output_that_cannot_be_written_is_refused_before_tracing(where, no_simulate, run_cli, one_line_error):
    one_line_error(*run_cli([*QUICK, "--photons", "6400", "--output", where]), f"--output {where}")


def test_an_output_that_is_a_directory_is_refused(tmp_path, no_simulate, run_cli, one_line_error):
    one_line_error(*run_cli([*QUICK, "--photons", "6400", "--output", str(tmp_path)]), "is a directory")


@pytest.mark.parametrize("floor", ["2", "5"])
def test_a_floor_no_bin_reaches_is_one_line_and_exit_2(floor, tmp_path, run_cli, one_line_error):
    """--floor 5 is above 1/area of every bin (4 for 0.5 x 0.5): refused before tracing. --floor 2
    is not, but no bin of this medium comes near it: refused after the first round (a bound on
    a photon run; today it runs until killed)."""
    code, out, err = run_cli([*QUICK, "--target-error", "0.05", "--floor", floor, "--output",
                              str(tmp_path / "r.npz")])
    one_line_error(code, out, err, f"--floor {floor}")
    assert "no bin" in err and not (tmp_path / "r.npz").exists()


def test_simulate_refuses_a_floor_no_bin_reaches():
    """The library side: NoBinsCounted (a ValueError) after the first round, not an endless run."""
    from montecarlo.precision import NoBinsCounted

    spec = TallySpec(plane_strip=PlaneStrip((-2.25, 2.25, 9)))
    with pytest.raises(NoBinsCounted, match="no bin reaches the floor 2"):
        simulate(Medium(1.0, 0.3), 0.0, 6400, 1, tallies=spec, progress=False, target=Target(0.05, floor=2.0))


def test_a_floor_some_bins_reach_still_runs(tmp_path, run_cli):
    """A floor just below the brightest bin counts that bin: the run goes to its target."""
    code, out, _ = run_cli([*QUICK, "--target-error", "0.05", "--floor", "0.2", "--output", str(tmp_path / "r.npz")])
    assert code == 0 and out.startswith("target met")


@pytest.mark.parametrize("photons", ["1e4", "10_000", "1.0e4"])
def test_photons_as_users_type_them(photons, tmp_path, run_cli):
    code, out, _ = run_cli([*QUICK, "--photons", photons, "--output", str(tmp_path / "r.npz")])
    assert code == 0 and "10000 photons in" in out and "on 1 threads" not in out


@pytest.mark.parametrize("extra, word", [
    (["--photons", "1.5"], "--photons"),
    (["--photons", "many"], "--photons"),
    (["--target-error", "0"], "--target-error"),
    (["--target-error", "1.5"], "--target-error"),
    (["--target-error", "0.1", "--time-limit", "-1"], "--time-limit"),
    (["--target-error", "0.1", "--time-limit", "inf"], "--time-limit must be a finite number"),
    (["--target-error", "0.1", "--floor", "-1"], "--floor"),
    (["--target-error", "0.1", "--target-total", "0"], "--target-total"),
    (["--target-error", "0.1", "--target-total", "1"], "--target-total"),
    (["--target-error", "0.1", "--target-total", "nan"], "--target-total"),
    (["--photons", "6400", "--target-total", "0.01"], "--target-total goes with --target-error"),
    (["--target-error", "0.1", "--target-flagged", "1"], "--target-flagged"),
    (["--target-error", "0.1", "--target-flagged", "-0.1"], "--target-flagged"),
    (["--photons", "6400", "--target-flagged", "0.02"], "--target-flagged goes with --target-error"),
    (["--photons", "6400", "--seed", "-2"], "--seed"),
    (["--photons", "6400", "--threads", "0"], "--threads"),
])
def test_bad_options_are_named_as_typed(extra, word, tmp_path, no_simulate, run_cli, one_line_error):
    one_line_error(*run_cli([*QUICK, *extra, "--output", str(tmp_path / "r.npz")]), word)


def test_one_thread_is_singular(tmp_path, run_cli):
    code, out, _ = run_cli([*QUICK, "--photons", "3200", "--threads", "1", "--output", str(tmp_path / "r.npz")])
    assert code == 0 and " on 1 thread:" in out


@pytest.fixture()
def run_file(tmp_path, capsys):
    path = tmp_path / "run.npz"
    assert main([*QUICK, "--photons", "6400", "--estimator", "nee", "--output", str(path)]) == 0
    capsys.readouterr()
    return path


def test_profile_mc_names_what_the_run_has(run_file, run_cli, one_line_error):
    """--tally offers the run's own tallies; plane_sector, which no trace option makes, is refused
    naming what the run has (today: 'tally must be one of energy, plane_nee, radial, total')."""
    for bad in ("plane_sector", "plane_strip"):
        code, out, err = run_cli(["profile", "mc", "--run", str(run_file), "--tally", bad])
        one_line_error(code, out, err, f"--tally {bad}")
        assert "it has plane_nee" in err and "energy" not in err and "total" not in err


def test_profile_mc_run_of_the_wrong_kind(tmp_path, run_cli, one_line_error):
    (tmp_path / "file.csv").write_text("x,y,rd\n")
    code, out, err = run_cli(["profile", "mc", "--run", str(tmp_path / "file.csv")])
    one_line_error(code, out, err, "--run")
    assert ".npz" in err and "file.csv.npz" not in err
    code, out, err = run_cli(["profile", "mc", "--run", str(tmp_path / "none.npz")])
    one_line_error(code, out, err, "not found")


def test_profile_mc_csv_says_it_holds_bin_averages(run_file, run_cli, tmp_path):
    """The header is line 1 of stdout; that the values are bin averages, and over which bins, is
    said on stderr, in the sidecar of --output, and on a '#' line with --comments."""
    code, out, err = run_cli(["profile", "mc", "--run", str(run_file)])
    assert code == 0 and out.splitlines()[0] == "x,y,rd,rd_stderr" and "#" not in out
    assert len(err.strip().splitlines()) == 1 and "bin averages" in err and "plane_nee bins -2.25:2.25:9" in err
    code, out, err = run_cli(["profile", "mc", "--run", str(run_file), "--comments"])
    first, header = out.splitlines()[:2]
    assert code == 0 and first.startswith("# profile mc: bin averages") and header == "x,y,rd,rd_stderr" and not err
    assert "bins=plane_nee" in first and "grid=-2.25:2.25:9" in first and "points=centres" in first
    code, out, err = run_cli(["profile", "mc", "--run", str(run_file), "--output", str(tmp_path / "d.csv")])
    side = json.loads((tmp_path / "d.csv.json").read_text())
    assert code == 0 and out == "" and not err
    assert side["values"] == "bin averages" and side["bins"]["tally"] == "plane_nee"
    assert side["bins"]["grid"] == "-2.25:2.25:9" and side["bins"]["points"] == "centres"


def test_a_closed_pipe_ends_quietly():
    """``bssrdf-ref scenes | head -2``: no BrokenPipeError traceback."""
    p = subprocess.run(f"'{sys.executable}' -m bssrdf_ref.cli scenes | head -2", shell=True, capture_output=True,
                       text=True, timeout=120)
    assert len(p.stdout.splitlines()) == 2
    assert "Traceback" not in p.stderr and "BrokenPipe" not in p.stderr, p.stderr


def test_a_run_whose_cluster_lost_its_workers_says_what_was_saved(tmp_path, monkeypatch, run_cli):
    """The tracer's report of a cluster left with no worker (montecarlo.distributed.DaskRound.lost)
    becomes one line and exit code 1: the partial run's file, or that nothing was saved."""
    import dataclasses
    import importlib

    from montecarlo.distributed import WorkersLost

    sim = importlib.import_module("montecarlo.simulate")
    real = sim.simulate
    why = "the cluster at tcp://127.0.0.1:1 has had no worker for 30 s; 40 batches of the round were not traced"

    def lost_midway(*a, **k):
        res = real(*a, **k)
        return dataclasses.replace(res, partial=True, stats={**res.stats, "ran_on": {"scheduler": "tcp://127.0.0.1:1",
                                                                                     "workers": 2, "lost": why}})

    monkeypatch.setattr(sim, "simulate", lost_midway)
    path = tmp_path / "part.npz"
    code, out, err = run_cli([*QUICK, "--photons", "3200", "--output", str(path)])
    lines = err.strip().splitlines()
    assert code == 1 and len(lines) == 1 and why in lines[0] and f"saved in {path}" in lines[0]
    assert " on 2 dask workers" in out and "(the cluster lost its workers: partial run)" in out

    def lost_at_once(*a, **k):
        raise WorkersLost(why)

    monkeypatch.setattr(sim, "simulate", lost_at_once)
    code, out, err = run_cli([*QUICK, "--photons", "3200", "--output", str(tmp_path / "none.npz")])
    lines = err.strip().splitlines()
    assert code == 1 and len(lines) == 1 and why in lines[0] and "nothing was saved" in lines[0]
    assert not (tmp_path / "none.npz").exists()
