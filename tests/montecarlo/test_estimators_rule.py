"""montecarlo.estimators.choose against the measured tables of window techniques
(benchmarks/estimators.md, "Every technique against lateral splitting, with checkpoints", fixed
time, and "The rule in target runs, with checkpoints", each scene to its own target): the tables
record what the rule picks, and on every measured scene the pick holds the issue's floor and is
near the best measured.

The figures are those of the benchmark run, not of this test (no tracing here): the test fails
when the rule changes without the table, or when a rule does worse on the measured scenes than
the criteria below (lateral splitting everywhere, today's rule before issue 15, does, and so does
the dipole adjoint everywhere; checked below)."""

from pathlib import Path

import pytest

import profiles
from montecarlo.estimators import choose

TABLE = Path(__file__).resolve().parents[2] / "benchmarks" / "estimators.md"
SECTION = "## Every technique against lateral splitting, with checkpoints"
TARGET_SECTION = "## The rule in target runs, with checkpoints"
#: the issue's floor: never below 0.8x the FOM of today's rule (lateral splitting)
FLOOR = 0.8
#: a short run's worst-bin FOM is uncertain by about a factor 2 (benchmarks/estimators.md); the
#: pick must be within this factor of the best measured technique
NEAR_BEST = 4.0
#: target runs are judged by t*, the seconds to the whole target at the run's figure of merit,
#: which is free of the rounds' granularity; the pick must be within this factor of the fastest
TARGET_NEAR_BEST = 2.5


def _table(section: str) -> tuple[list, list]:
    """(column names, rows of cells) of the first table under ``section`` in :data:`TABLE`."""
    text = TABLE.read_text().split(section, 1)[1].split("\n## ", 1)[0]
    first = text[text.index("\n|"):].split("\n\n", 1)[0]
    lines = [[c.strip() for c in ln.strip("|").split("|")] for ln in first.splitlines() if ln.startswith("|")]
    return lines[0], lines[2:]


def _rows() -> dict:
    """{scene: {technique: FOM of the worst bin / splitting's, "choose": the pick recorded}}."""
    cols, rows = _table(SECTION)
    out = {}
    for cells in rows:
        row = {"splitting": 1.0, "choose": cells[cols.index("choose")]}
        for c, v in zip(cols, cells):
            if c.startswith("FOM ") and c.endswith(" / split"):
                row[c[4:-8]] = float(v.rstrip("x"))
        out[cells[0]] = row
    return out


def _target_rows() -> dict:
    """{scene: {technique: 1 / t* (t*: seconds to the scene's whole target by the run's figure of
    merit), "choose": the pick recorded}} of the target-run table (:data:`TARGET_SECTION`)."""
    cols, rows = _table(TARGET_SECTION)
    out = {}
    for cells in rows:
        row = {"choose": cells[cols.index("choose")]}
        for c, v in zip(cols, cells):
            if c.endswith(": t* s"):
                row[c[:-len(": t* s")]] = 1.0 / float(v.split()[0])
        out[cells[0]] = row
    return out


def _pick(name: str) -> str:
    sc = profiles.scene(name)
    return choose(sc.medium, sc.theta_i, r_max=sc.target().r_max)["variance"]


def _holds(rows: dict, pick) -> list[str]:
    """Where ``pick`` is below the floor or not near the best; a scene whose pick the table did
    not measure is judged by the target-run table (:func:`test_the_rule_is_the_faster_to_the_target`)."""
    bad = []
    for name, row in rows.items():
        fom = {k: v for k, v in row.items() if k != "choose"}
        if pick(name) not in fom:
            if name not in _target_rows():
                bad.append(f"{name}: {pick(name)} measured in neither table")
            continue
        got = fom[pick(name)]
        if got < FLOOR or got * NEAR_BEST < max(fom.values()):
            bad.append(f"{name}: {pick(name)} {got:.2f}x (best {max(fom.values()):.2f}x)")
    return bad


def test_the_table_records_the_rule_and_covers_the_measured_scenes():
    rows = _rows()
    assert len(rows) >= 20
    for name, row in rows.items():
        assert row["choose"] == _pick(name), name


def test_the_rule_holds_the_floor_and_is_near_the_best_on_every_measured_scene():
    assert _holds(_rows(), _pick) == []


@pytest.mark.parametrize("technique", ["splitting", "adjoint"])
def test_one_technique_everywhere_fails_the_same_criteria(technique):
    """The criteria have power: splitting or the dipole adjoint everywhere fails them on the
    measured scenes (pilot windows everywhere would pass; the rule keeps the dipole's where
    diffusion holds, whose windows are known before the run)."""
    assert _holds(_rows(), lambda name: technique) != []


def test_the_target_run_table_records_the_rule():
    rows = _target_rows()
    assert len(rows) >= 15
    assert {"adjoint", "dwivedi", "pilot"} <= {t for r in rows.values() for t in r if t != "choose"}
    for name, row in rows.items():
        assert row["choose"] == _pick(name), name


def _target_holds(rows: dict, pick) -> list[str]:
    """Target runs (the scene's own target and time limit): the pick's t* is within
    :data:`TARGET_NEAR_BEST` of the fastest technique measured on the row."""
    bad = []
    for name, row in rows.items():
        fom = {k: v for k, v in row.items() if k != "choose"}
        if pick(name) in fom and fom[pick(name)] * TARGET_NEAR_BEST < max(fom.values()):
            bad.append(f"{name}: {pick(name)} t* {1 / fom[pick(name)]:.3g} s (fastest {1 / max(fom.values()):.3g} s)")
    return bad


def test_the_rule_is_the_faster_to_the_target():
    assert _target_holds(_target_rows(), _pick) == []


@pytest.mark.parametrize("technique", ["adjoint", "pilot", "dwivedi"])
def test_one_window_technique_everywhere_fails_the_target_runs(technique):
    """The adjoint windows, the pilot windows or the Dwivedi walk everywhere fails on the target
    runs: each is measured behind the fastest by more than the criterion on some scene."""
    assert _target_holds(_target_rows(), lambda name: technique) != []
