"""The single order of exit direction by position against exact single scattering (issue 31).

On the half-space the first order is exact: the line integral along the refracted beam, each depth
sending its light to an exit point in one direction
(:func:`bssrdf_ref.models.single_scattering_angles.single_scattering_angles`, docs/emergence.md).
The tracer's single-order view of :class:`montecarlo.tallies.DirectionByPosition` is held against it
bin by bin, by chi-square with the tally's own batch-means standard errors, on six scenes: normal,
oblique and grazing light, eta = 1 and 1.3, isotropic and forward-peaked scattering. A bin takes
part where its relative error is under 10% and it is not flagged heavy-tailed.

False-failure rate: each scene fails at p < 1e-3 (0.6% for the six, nominal); the pooled
chi-square/dof must be at most 1.5 (the issue's goal; far beyond the pooled noise of ~1000 bins).
"""

import math

import numpy as np
import pytest
from scipy import stats

from bssrdf_ref import Medium
from bssrdf_ref.models.single_scattering_angles import PlaneBins, RadialBins, single_scattering_angles
from montecarlo import DirectionByPosition, TallySpec, simulate

P_FAIL = 1e-3
MAX_REL_ERROR = 0.1

#: (theta_i, sigma_s, sigma_a, g, eta, position bins, n_mu, n_phi, photons, seed)
SCENES = {
    "normal-eta1": (0.0, 1.0, 1.0, 0.0, 1.0, ("r", (0.0, 3.0, 12)), 6, 4, 1_000_000, 3),
    "normal-eta1.3-g0.8": (0.0, 1.0, 1.0, 0.8, 1.3, ("r", (0.0, 3.0, 12)), 6, 4, 8_000_000, 5),
    "oblique-eta1": (45.0, 1.0, 1.0, 0.0, 1.0, ("x", (-3.0, 3.0, 12)), 5, 6, 1_000_000, 7),
    "oblique-eta1.3-g0.5": (60.0, 1.0, 0.5, 0.5, 1.3, ("x", (-3.0, 3.0, 12)), 5, 6, 1_000_000, 11),
    "grazing-eta1": (80.0, 1.0, 1.0, 0.0, 1.0, ("x", (-3.0, 3.0, 12)), 5, 6, 1_000_000, 13),
    "grazing-eta1.3-g0.8": (80.0, 1.0, 0.2, 0.8, 1.3, ("x", (-3.0, 3.0, 12)), 5, 6, 8_000_000, 17),
}


def _chi2(name):
    """(chi-square, dof) of the exact single order against the traced single-order bins of ``name``."""
    theta_i, s, a, g, eta, (kind, grid), n_mu, n_phi, photons, seed = SCENES[name]
    m = Medium(s, a, g=g, eta=eta)
    t = (DirectionByPosition(x=grid, width=0.5, n_mu=n_mu, n_phi=n_phi) if kind == "x"
         else DirectionByPosition(r=grid, n_mu=n_mu, n_phi=n_phi))
    res = simulate(m, theta_i, photons, seed, tallies=TallySpec(direction_by_position=t), progress=False,
                   variance=None)
    got = res.angles("single")
    edges = t.positions.edges
    bins = PlaneBins(edges, t.width) if kind == "x" else RadialBins(edges)
    want = single_scattering_angles(m, theta_i, bins, got.mu_edges, got.phi_edges)
    use = (got.value > 0) & (got.stderr < MAX_REL_ERROR * got.value) & ~got.heavy_tail
    z = (got.value[use] - want[use]) / got.stderr[use]
    return float(np.sum(z * z)), int(use.sum())


@pytest.fixture(scope="module")
def chi2s():
    return {name: _chi2(name) for name in SCENES}


@pytest.mark.parametrize("name", SCENES)
def test_the_single_order_by_direction_is_exact_single_scattering(chi2s, name):
    c, dof = chi2s[name]
    assert dof >= 30, f"{name}: only {dof} bins at {MAX_REL_ERROR:.0%}"
    assert c <= stats.chi2.isf(P_FAIL, dof), (name, c / dof, dof)


def test_pooled_over_the_scenes_chi_square_per_bin_is_at_most_1p5(chi2s):
    c = sum(v[0] for v in chi2s.values())
    dof = sum(v[1] for v in chi2s.values())
    assert c / dof <= 1.5, (c / dof, dof)
    assert math.isfinite(c)


def test_a_model_scaled_by_0p9_in_one_row_of_direction_bins_fails():
    """The check sees a 10% error confined to the most normal exits (mu_o > 0.8), the breakage it exists for."""
    theta_i, s, a, g, eta, (kind, grid), n_mu, n_phi, photons, seed = SCENES["oblique-eta1"]
    m = Medium(s, a, g=g, eta=eta)
    t = DirectionByPosition(x=grid, width=0.5, n_mu=n_mu, n_phi=n_phi)
    res = simulate(m, theta_i, photons, seed, tallies=TallySpec(direction_by_position=t), progress=False,
                   variance=None)
    got = res.angles("single")
    want = single_scattering_angles(m, theta_i, PlaneBins(t.positions.edges, t.width), got.mu_edges, got.phi_edges)
    want[:, -1, :] *= 0.9  # the most normal exits only
    use = (got.value > 0) & (got.stderr < MAX_REL_ERROR * got.value) & ~got.heavy_tail
    c = float(np.sum(((got.value[use] - want[use]) / got.stderr[use]) ** 2))
    assert c > stats.chi2.isf(P_FAIL, int(use.sum()))
