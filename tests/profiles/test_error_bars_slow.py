"""Every offered variance technique earns its error bars on the hard scenes (issue 30, deliverable 3).

Each technique that ``trace --variance`` offers (:func:`profiles.error_bars.offered`) traces each
scene of :data:`profiles.error_bars.HARD_SCENES` with the scene's tallies, batches and target, a
fixed seed and a photon cap, and is held against an independent estimate of the same bins: the
stored reference where another technique made it, else a Dwivedi-walk run (for the store's own technique).
chi²/dof over the counted bins, with both standard errors, must lie in its band: the two-sided
[ALPHA/2, 1 - ALPHA/2] quantiles of the moment-matched law of correlated bins
(:mod:`profiles.error_bars`); so must the cells of each technique pooled over the scenes.
False-failure rate: ALPHA = 4e-4 per cell and per pooled technique (two-sided; the band's upper
end checked against draws of the exact law, profiles.error_bars), at most 1.1% over the 24 cells
and 4 pools. Runs are fixed by their seeds and photon caps (a time limit only guards the test's length).

What it caught (benchmarks/bench_error_bars.py): lateral splitting on plane faces with windows at
collisions only, on the σa = 1 panels, chi²/dof 4.2-15.8 at 45° (three seeds) and 3.2 at 60°, the
far bins 15-50% low; with its flight checkpoints (montecarlo/variance/splitting.py) 0.8-1.2.
"""

from functools import lru_cache

import numpy as np
import pytest

import profiles
from profiles.error_bars import HARD_SCENES, chi2_band, held_against, independent_estimate, offered, trace_for_check

ALPHA = 4e-4
PHOTONS = 2_000_000
SEED = 7
TIME_GUARD = 300.0

CELLS = [(t, s) for s in HARD_SCENES for t in offered()]


@lru_cache(maxsize=None)
def _independent(name: str, technique: str):
    ref = profiles.load(name)
    return independent_estimate(ref.scene, ref.result, technique, SEED + 1000, PHOTONS)


@lru_cache(maxsize=None)
def _check(technique: str, name: str):
    """(check, what it was held against) of one cell, traced once per test session."""
    ref = profiles.load(name)
    run = trace_for_check(ref.scene, technique, SEED, PHOTONS, TIME_GUARD)
    assert run.stats["target"]["stopped_by"] != "time_limit", (technique, name, run.photons)
    other, vs = _independent(name, technique)
    return held_against(ref.scene, run, other), vs


@pytest.mark.slow
@pytest.mark.parametrize("technique,name", CELLS)
def test_chi_square_of_a_technique_against_an_independent_estimate(technique, name):
    c, vs = _check(technique, name)
    lo, hi = c.band(ALPHA)
    assert c.dof >= 8, (technique, name, c.dof)
    assert lo <= c.per_dof <= hi, (technique, name, vs, c.per_dof, (lo, hi), c.dof, dict(zip(c.x, c.z)))


@pytest.mark.slow
@pytest.mark.parametrize("technique", offered())
def test_chi_square_of_a_technique_over_all_the_hard_scenes(technique):
    """The cells of one technique pooled: the scenes are independent, so chi² adds and its law is
    Σ λ χ²_1 over all the scenes' eigenvalues; some 150 bins of 25-60 effective degrees of freedom
    see a smaller misstatement of the errors than one scene's 7-30."""
    checks = [_check(technique, name)[0] for name in HARD_SCENES]
    chi2 = sum(c.chi2 for c in checks)
    dof = sum(c.dof for c in checks)
    lo, hi = chi2_band(np.concatenate([c.weights for c in checks]), ALPHA)
    assert lo <= chi2 / dof <= hi, (technique, chi2 / dof, (lo, hi), dof, [round(c.per_dof, 2) for c in checks])
