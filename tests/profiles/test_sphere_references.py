"""The stored sphere references (issue 28, item 5): every sphere scene of the catalogue has its
reference, traced with the technique the rule picks for a sphere, to its whole target (2% in 95%
of the great-circle bins out to min(8, πR) mean free paths of arc with Rd >= 1e-8, the total at
0.2%), not stopped by its time limit, and its manifest records the sphere."""

import json

import pytest

import profiles
from profiles.store import reference_path

SPHERES = profiles.scene_names(geometry="sphere")
#: the references that the time limit stopped before their target, with the precision each reached;
#: strict: a reference traced to its target again turns its entry into a failure, to be removed from
#: here. Empty since the sphere rule by albedo (montecarlo.estimators.choose_sphere_variance; the five
#: low-albedo and large-sphere scenes it listed were traced to their targets on 2026-12-22)
UNMET: dict[str, str] = {}


def test_the_catalogue_has_the_36_spheres():
    assert len(SPHERES) == 36


@pytest.mark.parametrize("name", [pytest.param(n, marks=pytest.mark.xfail(strict=True, reason=UNMET[n]))
                                  if n in UNMET else n for n in SPHERES])
def test_a_sphere_reference_meets_its_target(name):
    path = reference_path(name)
    assert path.exists(), f"{name} has no stored reference"
    ref = profiles.load(name)
    sc = ref.scene
    tg = ref.target_record()
    assert tg["met"] and not tg["below"], (name, tg)
    assert tg["stopped_by"] == "target", (name, tg["stopped_by"])
    assert ref.result.geometry == sc.geometry and ref.plane_tally == "plane_strip"
    assert (ref.result.options.get("variance") or {}).get("method") == (sc.variance.name if sc.variance else None)
    manifest = json.loads(path.with_suffix(".json").read_text())
    assert manifest["geometry"] == {"kind": "sphere", "radius": sc.geometry.radius}
