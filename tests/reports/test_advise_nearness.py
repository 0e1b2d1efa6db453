"""``advise`` says what its answer rests on (issue 17, item 1): nearness counts every term that
changes the answer (α', θi, η and g), prints each term's distance, and a medium near in some
terms only is traced, not answered from a scene that differs in the others."""

import re

import pytest

import profiles
from bssrdf_ref import Medium
from bssrdf_ref.cli import main
from reports.common import ReferenceSet
from reports.summary import NEAR, nearest_scene

#: the issue's medium: α' = 0.889, θi = 30°, η = 1.4 are near map-ap0p9-t30-eta1p3, but g = 0.8 is not 0
FORWARD = Medium(sigma_s=2.0, sigma_a=0.05, g=0.8, eta=1.4)
FORWARD_ARGS = ["--sigma-s", "2", "--sigma-a", "0.05", "--g", "0.8", "--eta", "1.4", "--theta-i", "30"]


@pytest.fixture(scope="module")
def stored():
    return ReferenceSet(profiles.DATA_DIR, progress=False)


def test_g_is_a_term_of_nearness(stored):
    """The map scene at α' 0.9, 30°, η 1.3 and g = 0 is near in α', θi and η but not in g."""
    assert "g" in NEAR
    name, t, why = nearest_scene(stored, FORWARD, 30.0)
    assert name is None, f"answered from {name} although its g differs by {t['g'] if t else '?'}"
    assert "near in some terms only" in why and re.search(r"\|Δg\| = [\d.]+ ", why)
    # the same α' at g = 0 is near that scene in every term
    name, t, _ = nearest_scene(stored, Medium(sigma_s=0.4, sigma_a=0.05, g=0.0, eta=1.4), 30.0)  # the same α'
    assert name == "map-ap0p9-t30-eta1p3" and all(t[k] <= NEAR[k] for k in NEAR)


def test_a_medium_near_in_some_terms_only_is_not_answered_from_a_scene(capsys):
    """With tracing off, the medium gets one line and exit code 2 that names every term's
    distance; it is not answered from the g = 0 scene."""
    code = main(["advise", *FORWARD_ARGS, "--no-trace"])
    out, err = capsys.readouterr()
    assert code == 2 and out == "" and len(err.strip().splitlines()) == 1
    for term in ("|Δα'|", "|Δlog10(1-α'+0.01)|", "|Δθi|", "|Δη|", "|Δg|"):
        assert term in err, term
    assert "map-ap0p9-t30-eta1p3" not in err


def test_the_first_line_says_which_scene_and_how_near(capsys):
    """A medium near a stored scene: the first line names the scene and every term's distance."""
    assert main(["advise", "--sigma-s", "0.4", "--sigma-a", "0.05", "--eta", "1.35", "--theta-i", "33"]) == 0
    first = capsys.readouterr().out.splitlines()[0]
    assert first.startswith("using catalogue scene map-ap0p9-t30-eta1p3 ")
    assert "|Δθi| = 3° <= 10°" in first and "|Δη| = 0.05 <= 0.1" in first and "|Δg| = 0 <= 0.1" in first


@pytest.mark.parametrize("extra, word", [(["--seed", "-1"], "--seed"), (["--time-limit", "inf"], "--time-limit"),
                                         (["--time-limit", "0"], "--time-limit")])
def test_bad_trace_options_are_refused_before_tracing(extra, word, capsys):
    code = main(["advise", *FORWARD_ARGS, *extra])
    out, err = capsys.readouterr()
    assert code == 2 and out == "" and len(err.strip().splitlines()) == 1 and word in err
    assert "tracing" not in err


@pytest.mark.slow
def test_a_medium_near_in_some_terms_only_is_traced(capsys):
    """The issue's medium is traced (a 20 s limit keeps it short) and the first line says so."""
    assert main(["advise", *FORWARD_ARGS, "--time-limit", "20"]) == 0
    out, err = capsys.readouterr()
    assert "|Δg|" in err and "tracing the medium itself" in err
    assert out.splitlines()[0].startswith("advice from a run traced for it now")
