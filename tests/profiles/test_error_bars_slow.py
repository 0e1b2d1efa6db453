"""Every offered variance technique earns its error bars on the hard scenes (issue 30, deliverable 3).

Each technique that ``trace --variance`` offers (:func:`profiles.error_bars.offered`) traces each
scene of :data:`profiles.error_bars.HARD_SCENES` with the scene's tallies, batches and target, a
fixed seed and a photon cap, and is held against an independent estimate of the same bins: the
stored reference where another technique made it, else a Dwivedi-walk run (for the store's own technique).
chi²/dof over the counted bins, with both standard errors, must lie in its band: the two-sided
[ALPHA/2, 1 - ALPHA/2] quantiles of the moment-matched law of correlated bins
(:mod:`profiles.error_bars`). False-failure rate: ALPHA = 4e-4 per cell (two-sided; the band's
upper end checked against draws of the exact law, profiles.error_bars), at most 1% over the 24
cells. Runs are fixed by their seeds and photon caps (a time limit only guards the test's length).

What it caught (benchmarks/bench_error_bars.py): lateral splitting on plane faces with windows at
collisions only, on the σa = 1 panels, chi²/dof 4.2-15.8 at 45° (three seeds) and 3.2 at 60°, the
far bins 15-50% low; with its flight checkpoints (montecarlo/variance/splitting.py) 0.8-1.2.
"""

from functools import lru_cache

import pytest

import profiles
from profiles.error_bars import HARD_SCENES, held_against, independent_estimate, offered, trace_for_check

ALPHA = 4e-4
PHOTONS = 2_000_000
SEED = 7
TIME_GUARD = 300.0

CELLS = [(t, s) for s in HARD_SCENES for t in offered()]


@lru_cache(maxsize=None)
def _independent(name: str, technique: str):
    ref = profiles.load(name)
    return independent_estimate(ref.scene, ref.result, technique, SEED + 1000, PHOTONS)


@pytest.mark.slow
@pytest.mark.parametrize("technique,name", CELLS)
def test_chi_square_of_a_technique_against_an_independent_estimate(technique, name):
    ref = profiles.load(name)
    sc = ref.scene
    run = trace_for_check(sc, technique, SEED, PHOTONS, TIME_GUARD)
    assert run.stats["target"]["stopped_by"] != "time_limit", (technique, name, run.photons)
    other, vs = _independent(name, technique)
    c = held_against(sc, run, other)
    lo, hi = c.band(ALPHA)
    assert c.dof >= 8, (technique, name, c.dof)
    assert lo <= c.per_dof <= hi, (technique, name, vs, c.per_dof, (lo, hi), c.dof, dict(zip(c.x, c.z)))
