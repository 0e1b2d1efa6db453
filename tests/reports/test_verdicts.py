"""reports.verdicts: every verdict that differs between two sets is listed, and nothing else."""

from reports import verdicts


def _row(met, below="", flagged=0, counted=10, total=0.001, stopped="target", seconds=60.0):
    return {"target": 0.05, "met": met, "below": below, "bins_flagged": flagged, "bins_counted": counted,
            "total_reached": total, "stopped_by": stopped, "runtime_s": seconds}


def _set(holds_b=False, cell=0.04, advised="standard-dipole", met_b=False):
    return {"claim": [{"scene": "a", "holds": True, "dd_rms": 0.02, "best_diffusion": "better-dipole",
                       "best_diffusion_rms": 0.05},
                      {"scene": "b", "holds": holds_b, "dd_rms": 0.06, "best_diffusion": "better-dipole",
                       "best_diffusion_rms": 0.05}],
            "cells": {"standard-dipole | m1": cell, "better-dipole | m1": 0.3, "burley | m1": None},
            "advice": {"a": {"model": advised, "best": advised, "best_rms": 0.03},
                       "b": {"model": None, "best": "burley", "best_rms": 0.2}},
            "precision": {"a": _row(True), "b": _row(met_b, "" if met_b else "total", flagged=2, total=0.03,
                                                     stopped="target" if met_b else "time_limit")}}


def test_identical_sets_change_nothing():
    s = _set()
    page = verdicts.changes_markdown(s, s)
    assert "Verdicts changed: 0 of 2" in page
    assert "0 cells moved" in page and "0 of 2 answers changed" in page
    assert "**(verdict changed)**" not in page


def test_each_kind_of_change_is_listed():
    old, new = _set(), _set(holds_b=True, cell=0.06, advised="better-dipole", met_b=True)
    page = verdicts.changes_markdown(old, new)
    assert "| b **(verdict changed)** | no (6.0% / 5.0%) | yes (6.0% / 5.0%) |" in page
    assert "Verdicts changed: 1 of 2; the claim holds in 1 panels before and 2 after" in page
    assert "| standard-dipole | m1 | 4.0% | 6.0% | yes |" in page  # crosses the 5% bound
    assert "1 cells moved by more than 0.5%, 1 of them across a colour bound" in page
    assert "1 of 2 answers changed" in page
    assert "| references meeting their whole target | 1 of 2 | 2 of 2 |" in page
    assert "| stopped by their time limit | 1 | 0 |" in page
    assert "2 of 20 (10.0%)" in page


def test_a_small_move_is_not_a_change():
    page = verdicts.changes_markdown(_set(cell=0.040), _set(cell=0.044))
    assert "0 cells moved" in page


def test_sets_round_trip_through_json(tmp_path):
    s = _set()
    verdicts.save(s, tmp_path / "v.json")
    assert verdicts.load(tmp_path / "v.json") == s


def _curves(scale=1.0, shift_sd=0.0):
    x = [0.25 + 0.5 * i for i in range(20)]
    rd = [0.1 * 0.8**i for i in range(20)]
    err = [0.01 * r for r in rd]
    rd2 = [scale * r + shift_sd * (2**0.5) * e for r, e in zip(rd, err)]
    return {"s": {"regime": "oblique", "x": x, "rd": rd2, "err": err, "flagged": [False] * 20,
                  "total": 0.5 * scale, "total_err": 0.001}}


def test_curve_agreement_is_the_chi_square_of_the_differences():
    """z = 1 in every bin gives chi-square/dof 1 exactly; a 10% scale (7 combined standard errors a bin)
    is far above it; a bin one set does not resolve (20% error) is left out."""
    base = {"curves": _curves()}
    one = verdicts.curve_agreement(base, {"curves": _curves(shift_sd=1.0)})["oblique"]
    assert one["dof"] == 20 and abs(one["chi2"] / one["dof"] - 1.0) < 1e-9
    scaled = verdicts.curve_agreement(base, {"curves": _curves(scale=0.9)})["oblique"]
    assert scaled["chi2"] / scaled["dof"] > 40  # z = 0.1 / (0.01 sqrt 2) = 7.1 a bin
    rough = _curves()
    rough["s"]["err"][3] = 0.2 * rough["s"]["rd"][3]
    assert verdicts.curve_agreement(base, {"curves": rough})["oblique"]["dof"] == 19
    assert verdicts.curve_agreement(base, {"curves": _curves()}) == {}  # not traced again: nothing to compare
