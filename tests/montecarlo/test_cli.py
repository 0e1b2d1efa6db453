"""The tracer's subcommands (montecarlo.cli) through the ``bssrdf-ref`` entry point: ``trace`` and
``profile mc`` with its own options (--tally, --order), an interrupted trace, bad input."""

import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from bssrdf_ref.cli import main
from montecarlo import Result
from montecarlo.cli import parse_range


def _rows(text):
    """The data lines of a profile CSV: after the header, without the comment that says they are bin averages."""
    return [ln for ln in text.strip().splitlines() if not ln.startswith("#")][1:]


def _run(argv, capsys):
    code = main(argv)
    out, err = capsys.readouterr()
    return code, out, err


@pytest.fixture()
def stored(tmp_path, capsys):
    path = tmp_path / "run.npz"
    code, text, _ = _run(["trace", "--sigma-s", "1", "--sigma-a", "0.1", "--theta-i", "30", "--photons", "6400",
                          "--seed", "3", "--grid", "-4.25:4.25:17", "--estimator", "both", "--orders", "2",
                          "--quiet", "--output", str(path)], capsys)
    assert code == 0
    return path, text


def test_trace_prints_and_stores(stored):
    path, text = stored
    assert "Rd total = " in text and "±" in text and "photons/s" in text and "events/s" in text
    res = Result.load(path)
    assert res.photons == 6400 and res.theta_i == 30.0 and res.seed == 3 and not res.partial
    assert "plane_nee/all" in res.arrays and "plane_strip/all" in res.arrays and "radial/all" not in res.arrays
    t, te = res.total()
    assert f"{t:.6g}" in text


def test_trace_material(tmp_path, capsys):
    code, text, _ = _run(["trace", "--material", "marble", "--channel", "g", "--photons", "3200", "--quiet",
                          "--grid=-2.25:2.25:9", "--output", str(tmp_path / "m.npz")], capsys)
    res = Result.load(tmp_path / "m.npz")
    assert code == 0 and res.medium.eta == 1.5 and "radial/all" in res.arrays  # normal incidence: radial by default
    assert "Rd total" in text


def test_profile_csv_and_json(stored, tmp_path, capsys):
    path, _ = stored
    code, text, _ = _run(["profile", "mc", "--run", str(path)], capsys)
    lines = [ln for ln in text.strip().splitlines() if not ln.startswith("#")]  # a comment says: bin averages
    assert code == 0 and lines[0] == "x,y,rd,rd_stderr" and len(lines) == 18
    rows = np.array([[float(v) for v in ln.split(",")] for ln in lines[1:]])
    res = Result.load(path)
    x, rd, se = res.plane_profile(tally="plane_nee")
    np.testing.assert_array_equal(rows[:, 0], x)
    np.testing.assert_array_equal(rows[:, 2], rd)
    np.testing.assert_array_equal(rows[:, 3], se)
    assert np.all(rows[:, 1] == 0)
    # negative start typed as users type it, another tally, and the JSON form
    out = tmp_path / "p.json"
    code, _, _ = _run(["profile", "mc", "--run", str(path), "--x", "-4:4:9", "--format", "json", "--tally",
                       "plane_strip", "--output", str(out)], capsys)
    doc = json.loads(out.read_text())
    assert code == 0 and doc["model"] == "mc" and doc["theta_i"] == 30.0 and doc["medium"]["sigma_s"] == 1.0
    assert doc["tally"] == "plane_strip" and doc["order"] == "all"
    assert doc["x"] == list(np.linspace(-4, 4, 9)) and len(doc["rd"]) == 9 and len(doc["rd_stderr"]) == 9
    xs, rs, es = res.plane_profile(tally="plane_strip")
    i = np.searchsorted(res.arrays["plane_strip/x_edges"], 0.0, side="right") - 1
    assert doc["rd"][4] == rs[i] and doc["rd_stderr"][4] == es[i]


def test_profile_mc_order_and_tally(stored, capsys):
    """--order and --tally reach the stored views: single + multiple = all, bin by bin."""
    path, _ = stored
    res = Result.load(path)
    got = {}
    for order in ("all", "single", "multiple"):
        code, text, err = _run(["profile", "mc", "--run", str(path), "--tally", "plane_strip", "--order", order],
                               capsys)
        assert code == 0, err
        got[order] = np.array([[float(v) for v in ln.split(",")] for ln in _rows(text)])
        np.testing.assert_array_equal(got[order][:, 2], res.plane_profile(order, tally="plane_strip")[1])
    np.testing.assert_allclose(got["single"][:, 2] + got["multiple"][:, 2], got["all"][:, 2], rtol=1e-12, atol=1e-15)


def test_profile_mc_radial_at_normal_incidence(tmp_path, capsys):
    path = tmp_path / "n.npz"
    assert _run(["trace", "--sigma-s", "1", "--sigma-a", "0.1", "--photons", "3200", "--quiet",
                 "--grid=-2.25:2.25:9", "--output", str(path)], capsys)[0] == 0
    code, text, err = _run(["profile", "mc", "--run", str(path), "--tally", "radial"], capsys)
    assert code == 0, err
    rows = np.array([[float(v) for v in ln.split(",")] for ln in _rows(text)])
    x, rd, _ = Result.load(path).plane_profile(tally="radial")
    np.testing.assert_array_equal(rows[:, 0], x)
    np.testing.assert_array_equal(rows[:, 2], rd)


@pytest.mark.parametrize("argv, match", [
    (["--sigma-s", "-1", "--sigma-a", "0.1"], "sigma_s"),
    (["--sigma-s", "1"], "sigma-a"),
    (["--sigma-s", "1", "--sigma-a", "0.1", "--material", "marble", "--channel", "r"], "cannot be combined"),
    (["--material", "marble"], "channel"),
    (["--material", "marble", "--channel", "r", "--eta", "1.3"], "material"),
    (["--sigma-s", "1", "--sigma-a", "0.1", "--theta-i", "95"], "theta_i"),
    (["--sigma-s", "1", "--sigma-a", "0.1", "--g", "1.0"], "g"),
    (["--sigma-s", "1", "--sigma-a", "0.1", "--grid", "4:-4:10"], "--grid"),
    (["--sigma-s", "1", "--sigma-a", "0.1", "--grid", "a:b"], "--grid"),
    (["--sigma-s", "1", "--sigma-a", "0.1", "--batches", "8"], "batches"),
])
def test_trace_bad_input(tmp_path, capsys, argv, match):
    code, out, err = _run(["trace", *argv, "--photons", "6400", "--quiet", "--output", str(tmp_path / "x.npz")],
                          capsys)
    assert code == 2 and out == "" and len(err.strip().splitlines()) == 1 and match in err


@pytest.mark.parametrize("argv, match", [
    (["--x", "-10:10:5"], "inside the stored bins"),
    (["--order", "order_7"], "--order"),
    (["--tally", "radial"], "--tally radial: the run has no such tally"),
    (["--tally", "spiral"], "--tally"),
    (["--sigma-s", "1"], "--sigma-s is not for 'profile mc'"),
    (["--theta-i", "10"], "--theta-i is not for 'profile mc'"),
    (["--y", "0.5"], "--y is not for 'profile mc'"),
])
def test_profile_bad_input(stored, capsys, argv, match):
    path, _ = stored
    code, out, err = _run(["profile", "mc", "--run", str(path), *argv], capsys)
    assert code == 2 and out == "" and len(err.strip().splitlines()) == 1 and match in err


def test_profile_bad_run_and_mc_options_with_a_model(tmp_path, capsys):
    code, _, err = _run(["profile", "mc", "--run", str(tmp_path / "missing.npz")], capsys)
    assert code == 2 and "not found" in err
    code, _, err = _run(["profile", "mc"], capsys)
    assert code == 2 and "--run" in err
    code, _, err = _run(["profile", "burley", "--sigma-s", "1", "--sigma-a", "0.1", "--tally", "radial"], capsys)
    assert code == 2 and "--tally is only for 'profile mc'" in err


def test_parse_range():
    assert parse_range("-16:16:321") == (-16.0, 16.0, 321)
    for bad in ("1:2", "2:1:3", "0:1:0", "x:1:3", "0:inf:3"):
        with pytest.raises(ValueError, match="--x"):
            parse_range(bad)


@pytest.mark.parametrize("argv", [["trace", "--help"], ["profile", "--help"]])
def test_help_has_example(argv, capsys):
    with pytest.raises(SystemExit) as exc:
        main(argv)
    out = capsys.readouterr().out
    assert exc.value.code == 0 and "example" in out and "bssrdf-ref" in out
    if argv[0] == "profile":
        assert "--tally" in out and "--order" in out and "--run" in out


def test_interrupted_trace_saves_the_partial_run_and_exits_130(tmp_path, capsys, monkeypatch):
    """A run that Ctrl-C stopped (Result.partial) is saved and the exit code is 130; Ctrl-C before
    any batch finished (KeyboardInterrupt from simulate) saves nothing and also exits 130."""
    import dataclasses
    import importlib

    sim = importlib.import_module("montecarlo.simulate")  # the module, not the function montecarlo.simulate
    real = sim.simulate
    monkeypatch.setattr(sim, "simulate", lambda *a, **k: dataclasses.replace(real(*a, **k), partial=True))
    path = tmp_path / "part.npz"
    code, out, _ = _run(["trace", "--sigma-s", "1", "--sigma-a", "0.1", "--photons", "3200", "--quiet",
                         "--grid=-2.25:2.25:9", "--output", str(path)], capsys)
    assert code == 130 and "interrupted: partial run" in out
    assert Result.load(path).partial

    def stop(*a, **k):
        raise KeyboardInterrupt

    monkeypatch.setattr(sim, "simulate", stop)
    code, out, err = _run(["trace", "--sigma-s", "1", "--sigma-a", "0.1", "--photons", "3200", "--quiet",
                           "--output", str(tmp_path / "none.npz")], capsys)
    lines = err.strip().splitlines()
    assert code == 130 and out == "" and len(lines) == 1 and lines[0].startswith("bssrdf-ref: interrupted")
    assert "nothing was saved" in lines[0]
    assert not (tmp_path / "none.npz").exists()


@pytest.mark.slow
def test_ctrl_c_on_a_real_trace(tmp_path):
    """SIGINT to a running ``bssrdf-ref trace`` (10 s in: imports, compiled kernels from the numba
    cache and a few finished batches): the finished batches are stored as a partial run and the
    exit code is 130. The run is sized so that no machine finishes it in 10 s (4e8 photons, about
    35 minutes on 2 cores here) while its 4,096 batches (1e5 photons, about 1 s each on one core
    here) finish within them: the sleep is a generous margin, not a timing claim."""
    path = tmp_path / "big.npz"
    p = subprocess.Popen([sys.executable, "-m", "bssrdf_ref.cli", "trace", "--sigma-s", "1", "--sigma-a", "0.01",
                          "--photons", "400000000", "--batches", "4096", "--output", str(path)],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        time.sleep(10.0)
        assert p.poll() is None, "the trace finished before it could be interrupted"
        p.send_signal(signal.SIGINT)
        out, err = p.communicate(timeout=120)
    finally:
        if p.poll() is None:
            os.kill(p.pid, signal.SIGKILL)
    assert p.returncode == 130, err
    assert "interrupted: partial run" in out
    assert Result.load(path).partial


@pytest.mark.parametrize("extra, match", [
    (["--target-error", "0"], "--target-error"), (["--target-error", "1"], "--target-error"),
    (["--target-error", "-0.1"], "--target-error"), (["--target-error", "0.1", "--time-limit", "-1"], "--time-limit"),
    (["--target-error", "0.1", "--floor", "0"], "--floor"),
    (["--floor", "1e-6", "--photons", "6400"], "--target-error"),
    ([], "--photons N or --target-error"),
])
def test_trace_target_bad_input(tmp_path, capsys, extra, match):
    code, out, err = _run(["trace", "--sigma-s", "1", "--sigma-a", "0.1", "--quiet",
                           "--output", str(tmp_path / "r.npz")] + extra, capsys)
    assert code == 2 and out == "" and len(err.strip().splitlines()) == 1 and match in err


def test_trace_to_a_target(tmp_path, capsys):
    path = tmp_path / "t.npz"
    code, text, _ = _run(["trace", "--sigma-s", "1", "--sigma-a", "0.3", "--grid", "-3.25:3.25:13", "--estimator",
                          "strip", "--target-error", "0.05", "--quiet", "--output", str(path)], capsys)
    assert code == 0 and text.startswith("target met: ") and " reached against " in text
    res = Result.load(path)
    x, v, e = res.plane_profile()
    assert np.all(e[v >= 1e-8] / v[v >= 1e-8] <= 0.05)
    assert res.stats["target"]["floor"] == 1e-8 and res.stats["target"]["met"]
