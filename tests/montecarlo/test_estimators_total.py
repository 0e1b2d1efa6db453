"""A run says what its technique is for (issue 29, item 10): ``choose(..., optimize="total")``
against the measured table of the total's figure of merit (benchmarks/estimators.md, "The total's
figure of merit"; no timing here, the figures are the benchmark's), ``trace --optimize`` and the
run line that names the technique and the quantity it was chosen for."""

import re
from pathlib import Path

import pytest

import profiles
from bssrdf_ref import Medium
from bssrdf_ref.cli import main
from montecarlo import Result
from montecarlo.estimators import OPTIMIZE, choose, choose_for_total

TABLE = Path(__file__).resolve().parents[2] / "benchmarks" / "estimators.md"
SECTION = "## The total's figure of merit"
#: one FOM of the total is uncertain by about 18% (benchmarks/estimators.md); the pick for the
#: total must be the best measured or within this factor of it
NEAR_BEST = 1.25


def _rows() -> dict:
    """{scene: {"<plane> <technique>": FOM of the total / the bins pick's, "bins pick": column}}."""
    text = TABLE.read_text(encoding="utf-8").split(SECTION, 1)[1].split("\n## ", 1)[0]
    lines = [[c.strip() for c in ln.strip("|").split("|")] for ln in text.splitlines() if ln.startswith("|")]
    cols, out = lines[0], {}
    for cells in lines[2:]:
        row = {c: float(v.strip("*")) for c, v in zip(cols, cells) if c not in ("scene", "photons", "best")}
        row["bins pick"] = next(c for c, v in zip(cols, cells) if v.startswith("**"))
        out[cells[0]] = row
    return out


def _column(choice: dict) -> str:
    return f"{choice['plane_estimator']} {choice['variance']}"


def test_the_table_records_the_rule_for_the_bins():
    """The bold cell of each row is choose's pick for the bins (the budget's reference)."""
    rows = _rows()
    assert len(rows) >= 5
    for name, row in rows.items():
        sc = profiles.scene(name)
        assert row["bins pick"] == _column(choose(sc.medium, sc.theta_i, r_max=16.25)), name
        assert row[row["bins pick"]] == 1.0


def test_the_pick_for_the_total_is_the_best_measured():
    rows = _rows()
    for name, row in rows.items():
        sc = profiles.scene(name)
        pick = _column(choose(sc.medium, sc.theta_i, r_max=16.25, optimize="total"))
        best = max(v for k, v in row.items() if k != "bins pick")
        assert row[pick] * NEAR_BEST >= best, (name, pick, row)
    # the figures the rule's docstring and reason cite are the table's
    ratios = [row["strip none"] for row in rows.values()]
    doc = choose_for_total.__doc__
    assert f"on the {len(rows)} scenes" in doc and f"{min(ratios):g}-{max(ratios):g}x" in doc
    assert f"each of {len(rows)} measured scenes" in choose_for_total(Medium(1, 0.1), 0.0)["reason"]
    changes = (TABLE.parents[1] / "docs" / "changes.md").read_text(encoding="utf-8")
    assert f"costs {min(ratios):g}-{max(ratios):g}x the figure of merit" in changes


def test_the_rule_for_the_bins_is_unchanged_and_says_so():
    for m, t in ((Medium(1.0, 0.01), 0.0), (Medium(1.0, 1.0), 45.0), (Medium(3.0, 0.7, g=0.9), 80.0)):
        c = choose(m, t, r_max=16.25)
        assert c["optimize"] == "bins" and c["plane_estimator"] == "nee" and c["variance"] in ("adjoint", "pilot")
        assert c == choose(m, t, r_max=16.25, optimize="bins")
        total = choose(m, t, r_max=16.25, optimize="total")
        assert total["optimize"] == "total" and total["plane_estimator"] == "strip" and total["variance"] == "none"
        assert set(total) == set(c)
    with pytest.raises(ValueError, match="optimize must be one of bins, total"):
        choose(Medium(1.0, 0.1), 0.0, optimize="speed")
    assert set(OPTIMIZE) == {"bins", "total"}


TRACE = ["trace", "--sigma-s", "1", "--sigma-a", "0.1", "--theta-i", "30", "--photons", "6400", "--quiet"]


def _technique(out: str) -> str:
    lines = [ln for ln in out.splitlines() if ln.startswith("technique: ")]
    assert len(lines) == 1, out
    return lines[0]


def test_trace_optimize_total_traces_the_total_alone_and_says_so(tmp_path, capsys):
    path = tmp_path / "t.npz"
    assert main([*TRACE, "--optimize", "total", "--output", str(path)]) == 0
    line = _technique(capsys.readouterr().out)
    res = Result.load(path)
    assert res.tallies.plane_strip is not None and res.tallies.plane_nee is None
    assert res.options.get("variance") is None
    assert "analog strip plane tally with no variance reduction" in line
    assert line.endswith("the rule's pick for the total (--optimize total; montecarlo.estimators.choose)")


def test_the_default_run_line_names_the_pick_for_the_bins(tmp_path, capsys):
    path = tmp_path / "b.npz"
    assert main([*TRACE, "--output", str(path)]) == 0
    line = _technique(capsys.readouterr().out)
    pick = choose(Medium(1.0, 0.1), 30.0, r_max=16.25)
    res = Result.load(path)
    assert res.tallies.plane_nee is not None and res.options["variance"]["method"] == pick["variance"]
    assert line.startswith(f"technique: next-event plane tally ({pick['nee_method']}) with the dipole adjoint's")
    assert line.endswith("the rule's pick for the worst counted bin (--optimize bins; montecarlo.estimators.choose)")


@pytest.mark.parametrize("extra, says", [
    (["--estimator", "strip", "--variance", "splitting"], r"analog strip plane tally with lateral splitting, as asked "
                                                          r"\(--estimator, --variance\)$"),
    (["--no-split"], r"with no variance reduction: --no-split as asked, the rest the rule's pick for the worst "
                     r"counted bin"),
    (["--estimator", "both", "--optimize", "total"], r"next-event plane tally \(mixture\) and analog strip plane "
                                                      r"tally with no variance reduction: --estimator as asked, the "
                                                      r"rest the rule's pick for the total"),
])
def test_options_as_asked_are_named(extra, says, tmp_path, capsys):
    assert main([*TRACE, *extra, "--output", str(tmp_path / "r.npz")]) == 0
    assert re.search(says, _technique(capsys.readouterr().out))


def test_a_bad_optimize_is_one_line(run_cli, one_line_error, tmp_path):
    code, out, err = run_cli([*TRACE, "--optimize", "speed", "--output", str(tmp_path / "r.npz")])
    one_line_error(code, out, err, "--optimize")
