"""Plug-in models (entry-point group ``bssrdf_ref.models``): a tiny package installed into a
temporary site directory (the layout pip writes: the package and its ``.dist-info`` with
``entry_points.txt``) registers a copy of the standard dipole under another name; every
subcommand and the reports then give it the built-in's numbers. Broken or clashing plug-ins
give one warning line naming their package and are left out."""

import subprocess
import sys
import textwrap

import numpy as np
import pytest

from bssrdf_ref import Medium
from bssrdf_ref.cli import main
from bssrdf_ref.models import PluginWarning, get_model, is_plugin, model_names, reload_plugins

SCENE = "paper-sa0p01-t45-eta1"
COPY = """
from bssrdf_ref.models.standard_dipole import StandardDipole


class CopyDipole(StandardDipole):
    name = "copy-dipole"
    label = "copy of the standard dipole"
"""


def install(site, dist: str, modules: dict[str, str], entry_points: dict[str, str]) -> None:
    """Write the modules and a ``<dist>-0.1.dist-info`` declaring ``entry_points`` into ``site``."""
    for mod, src in modules.items():
        (site / f"{mod}.py").write_text(textwrap.dedent(src))
    info = site / f"{dist.replace('-', '_')}-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {dist}\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text(
        "[bssrdf_ref.models]\n" + "".join(f"{k} = {v}\n" for k, v in entry_points.items()))


@pytest.fixture()
def site(tmp_path, monkeypatch):
    """A site directory on sys.path; the plug-in registry is read afresh and forgotten afterwards."""
    d = tmp_path / "site"
    d.mkdir()
    monkeypatch.syspath_prepend(str(d))
    reload_plugins()
    yield d
    for mod in [m for m, v in sys.modules.items() if str(d) in str(getattr(v, "__file__", "") or "")]:
        del sys.modules[mod]
    monkeypatch.undo()
    reload_plugins()


@pytest.fixture()
def copy_dipole(site):
    install(site, "copy-dipole-plugin", {"copy_dipole_plugin": COPY}, {"copy-dipole": "copy_dipole_plugin:CopyDipole"})
    return site


def run(argv, capsys):
    code = main(argv)
    out, err = capsys.readouterr()
    return code, out, err


def _column(csv_text: str, k: int) -> np.ndarray:
    return np.array([float(line.split(",")[k]) for line in csv_text.strip().splitlines()[1:]])


def test_plugin_is_registered(copy_dipole, capsys):
    assert model_names()[-1] == "copy-dipole" and is_plugin("copy-dipole") and not is_plugin("standard-dipole")
    m = get_model("copy-dipole")
    assert m.name == "copy-dipole" and m.orders == "multiple" and m.has_total
    code, out, err = run(["models"], capsys)
    line = next(ln for ln in out.splitlines() if ln.startswith("copy-dipole "))
    assert code == 0 and err == "" and line.endswith("[plug-in]") and "radial" in line


def test_profile_total_and_compare_give_the_builtin_numbers(copy_dipole, capsys):
    medium = ["--sigma-s", "1", "--sigma-a", "0.01", "--theta-i", "45"]
    outs = {m: run(["profile", m, *medium, "--x", "-8:8:17"], capsys)[1] for m in ("standard-dipole", "copy-dipole")}
    np.testing.assert_array_equal(_column(outs["copy-dipole"], 2), _column(outs["standard-dipole"], 2))
    totals = {m: run(["total", m, *medium], capsys)[1] for m in ("standard-dipole", "copy-dipole")}
    assert totals["copy-dipole"] == totals["standard-dipole"]
    cmp = {m: run(["compare", m, "--scene", SCENE], capsys)[1].splitlines() for m in ("standard-dipole", "copy-dipole")}
    # name line and profile timing aside, the same bins, errors and total
    assert cmp["copy-dipole"][1:5] == cmp["standard-dipole"][1:5] and len(cmp["copy-dipole"][1:5]) == 4


def test_advise_and_reports_take_it_with_models(copy_dipole, tmp_path, capsys):
    code, out, err = run(["advise", "--scene", SCENE, "--tolerance", "0.5", "--models", "copy-dipole,standard-dipole"],
                         capsys)
    assert code == 0, err
    rms = {ln.split()[0]: ln.split()[1] for ln in out.splitlines() if ln.startswith("    ")}
    assert set(rms) == {"copy-dipole", "standard-dipole"} and rms["copy-dipole"] == rms["standard-dipole"]

    from reports import build_reports
    from reports.common import ReferenceSet

    refs = ReferenceSet(scenes=[SCENE], progress=False, log=lambda *a: None)
    res = build_reports(out_dir=tmp_path / "out", only=["summary"], refs=refs, log=lambda *a: None,
                        models=["standard-dipole", "copy-dipole"])
    rows = {r["model"]: r for r in res["summary"]["model_rows"] if r["scene"] == SCENE}
    assert set(rows) == {"standard-dipole", "copy-dipole"}
    for key in ("max_rel_error", "rms_rel_error", "total_rel_error", "bins"):
        assert rows["copy-dipole"][key] == rows["standard-dipole"][key]
    head = next(ln for ln in (tmp_path / "out" / "summary.md").read_text().splitlines() if ln.startswith("| scene | α'"))
    assert head.split(" | ")[5:7] == ["std dipole", "copy-dipole"]  # one column per chosen model


def test_unknown_model_in_models_is_one_line(capsys):
    code, out, err = run(["report", "--models", "standard-dipole,nope"], capsys)
    assert code == 2 and out == "" and len(err.strip().splitlines()) == 1 and "model must be one of" in err


def test_broken_and_clashing_plugins_are_left_out_with_one_warning_each(site, capsys):
    install(site, "shady-models", {"shady_models": "def not_a_model():\n    pass\n"},
            {"burley": "shady_models:not_a_model", "missing": "no_such_module_anywhere:Model",
             "odd": "shady_models:not_a_model"})
    code, out, err = run(["models"], capsys)
    assert code == 0
    assert [ln.split()[0] for ln in out.splitlines()] == model_names()
    assert "missing" not in model_names() and "odd" not in model_names()
    warnings = err.strip().splitlines()
    assert len(warnings) == 3 and all(w.startswith("bssrdf-ref: warning: ") and "shady-models" in w for w in warnings)
    assert any("'burley'" in w and "built-in" in w for w in warnings)
    assert any("'missing'" in w and "ModuleNotFoundError" in w for w in warnings)
    assert any("'odd'" in w and "not a bssrdf_ref.models.Model" in w for w in warnings)
    assert get_model("burley").reference.startswith("Christensen & Burley")  # never shadowed
    code, out, err = run(["models"], capsys)
    assert err == ""  # loaded once per process: warned once


def test_a_name_two_plugins_claim_goes_to_the_first_package(site, recwarn):
    install(site, "alpha-models", {"alpha_models": COPY}, {"copy-dipole": "alpha_models:CopyDipole"})
    install(site, "beta-models", {"beta_models": COPY}, {"copy-dipole": "beta_models:CopyDipole"})
    assert type(get_model("copy-dipole")).__module__ == "alpha_models"
    w = [str(r.message) for r in recwarn if issubclass(r.category, PluginWarning)]
    assert len(w) == 1 and "beta-models" in w[0] and "alpha-models" in w[0]


def test_an_installed_plugin_in_a_fresh_interpreter(copy_dipole):
    """The console script's discovery: a new process with the site directory on its path."""
    env = {"PYTHONPATH": str(copy_dipole), "PATH": ""}
    out = subprocess.run([sys.executable, "-m", "bssrdf_ref.cli", "profile", "copy-dipole", "--sigma-s", "1",
                          "--sigma-a", "0.1", "--x", "0:2:3"], capture_output=True, text=True, env=env)
    assert out.returncode == 0, out.stderr
    want = get_model("standard-dipole").rd(Medium(1.0, 0.1), np.linspace(0, 2, 3))
    np.testing.assert_array_equal(_column(out.stdout, 2), want)


def test_the_documented_example_is_a_working_plugin(site, capsys):
    """The plug-in example of docs/validate.md, installed: its closed-form total is its plane integral."""
    from pathlib import Path

    from bssrdf_ref.integrate import plane_integral

    readme = (Path(__file__).resolve().parents[1] / "docs" / "validate.md").read_text(encoding="utf-8")
    code = readme.split("<!-- plug-in example -->", 1)[1].split("```python\n", 1)[1].split("```", 1)[0]
    install(site, "readme-toy", {"readme_toy": code}, {"toy": "readme_toy:Toy"})
    toy, medium = get_model("toy"), Medium(1.0, 0.05, eta=1.3)
    assert toy.total(medium, 30.0) == pytest.approx(plane_integral(toy, medium, 30.0), rel=1e-6)
    assert run(["compare", "toy", "--scene", SCENE], capsys)[0] == 0
