"""What the stored angular runs hold, held against exact answers by chi-square with their own
standard errors (profiles.emergence_runs, issue 31 part 3).

- **The single order is exact single scattering**
  (:func:`bssrdf_ref.models.single_scattering_angles.single_scattering_angles`) bin by bin, on a
  few cells in the default run (normal, oblique and grazing light, η = 1 and 1.3; |x| <= 3 mean
  free paths with a quicker quadrature, :data:`QUICK`) and on more cells, every bin, when slow tests run.
  Under the runs' weight windows this is also a check that the tally stays unbiased there.
- **The mirror halves agree**: y -> -y maps bin φo to -φo, so the two halves are two estimates of
  one value; their differences over their combined errors are the check that folding them
  (reports.emergence.fold) may take the two as independent (a chi-square far below its dof would
  mean correlated halves, and a folded error bar too small).
- **The tally under the windows is the analog tally** (slow): a fresh analog run and a fresh run with
  the stored runs' windows agree bin by bin.

A bin takes part where its relative error is under 10% and it is not flagged heavy-tailed. Each
check fails at p < 1e-3.
"""

import numpy as np
import pytest
from scipy import stats

from bssrdf_ref import Medium
from bssrdf_ref.models.single_scattering_angles import PlaneBins, single_scattering_angles
from profiles import emergence_runs as er

P_FAIL = 1e-3
MAX_REL_ERROR = 0.1
#: the default run's cells (normal incidence at η = 1.3, oblique at η = 1, grazing at η = 1.3)
FAST = ("map-ap0p5-t0-eta1p3", "map-ap0p9-t45-eta1", "map-ap0p3-t85-eta1p3")
#: the slow run's: a cell of every albedo, both η, every angle once
SLOW = ("map-ap0p1-t30-eta1", "map-ap0p3-t60-eta1p3", "map-ap0p5-t75-eta1", "map-ap0p7-t0-eta1",
        "map-ap0p9-t85-eta1p3", "map-ap0p95-t45-eta1p3", "map-ap0p99-t30-eta1", "map-ap0p99-t60-eta1p3")


#: the default run's quadrature of the exact single order: half the area panels and depth order of the
#: model's defaults, within 1.2e-4 of them per bin on map-ap0p9-t45-eta1 (|x| <= 3), ten times sooner,
#: far inside the tracer's 0.5-10% error bars
QUICK = {"area_panels": 8, "depth_order": 8}


def _single_order(name, x_max=None, quadrature=None):
    """(traced value, stderr, flags, exact) of the single order of a stored cell, positions |x| <= x_max."""
    run = er.load(name)
    a = run.angles("single")
    keep = np.ones(a.value.shape[0], bool) if x_max is None else (np.abs(a.position_centres) <= x_max)
    k = np.nonzero(keep)[0]
    edges = a.position_edges[k[0]:k[-1] + 2]
    m = Medium(**run.definition["medium"])
    want = single_scattering_angles(m, run.theta_i, PlaneBins(edges, run.definition["width"]), a.mu_edges,
                                    a.phi_edges, **(quadrature or {}))
    return a.value[k], a.stderr[k], a.heavy_tail[k], want


def _chi2(got, se, flag, want):
    use = (got > 0) & (se < MAX_REL_ERROR * got) & ~flag
    z = (got[use] - want[use]) / se[use]
    return float(np.sum(z * z)), int(use.sum())


@pytest.fixture(scope="module")
def fast_orders():
    return {n: _single_order(n, x_max=3.0, quadrature=QUICK) for n in FAST}


@pytest.mark.parametrize("name", FAST)
def test_the_stored_single_order_is_exact_single_scattering(fast_orders, name):
    c, dof = _chi2(*fast_orders[name])
    assert dof >= 30, f"{name}: only {dof} bins"
    assert c <= stats.chi2.isf(P_FAIL, dof), (name, c / dof, dof)


def test_a_single_order_10_percent_low_on_the_most_normal_exits_fails(fast_orders):
    got, se, flag, want = fast_orders["map-ap0p9-t45-eta1"]
    want = want.copy()
    want[:, -1, :] *= 0.9
    c, dof = _chi2(got, se, flag, want)
    assert c > stats.chi2.isf(P_FAIL, dof)


@pytest.mark.slow
@pytest.mark.parametrize("name", SLOW)
def test_the_stored_single_order_is_exact_single_scattering_on_every_bin(name):
    c, dof = _chi2(*_single_order(name))
    assert dof >= 30, f"{name}: only {dof} bins"
    assert c <= stats.chi2.isf(P_FAIL, dof), (name, c / dof, dof)


def _mirror_chi2(name):
    a = er.load(name).angles("all")
    n = a.value.shape[2]
    h = n // 2
    v1, v2 = a.value[:, :, h:], a.value[:, :, h - 1::-1]
    s1, s2 = a.stderr[:, :, h:], a.stderr[:, :, h - 1::-1]
    use = (v1 > 0) & (v2 > 0) & (s1 < MAX_REL_ERROR * v1) & (s2 < MAX_REL_ERROR * v2) & ~a.heavy_tail[:, :, h:] \
        & ~a.heavy_tail[:, :, h - 1::-1]
    z = (v1 - v2)[use] / np.hypot(s1, s2)[use]
    return float(np.sum(z * z)), int(use.sum())


def test_the_mirror_halves_agree_as_independent_estimates():
    """Over the grid: neither too far apart (a broken symmetry) nor too close (correlated halves)."""
    c, dof = map(sum, zip(*(_mirror_chi2(n) for n in er.cells())))
    assert stats.chi2.isf(1 - P_FAIL, dof) <= c <= stats.chi2.isf(P_FAIL, dof), (c / dof, dof)


@pytest.mark.slow
@pytest.mark.parametrize("name", ["map-ap0p9-t45-eta1p3", "map-ap0p3-t85-eta1"])
def test_the_tally_under_the_windows_is_the_analog_tally(name):
    """A fresh run with the stored runs' technique against a fresh analog run, bin by bin (both views)."""
    from montecarlo import simulate

    d = er.definition(name, scale=0.25)
    m = Medium(**d["medium"])
    w = er.trace(d, threads=1)
    a = simulate(m, d["theta_i"], 2 * d["photons"], d["seed"] + 1, tallies=er.tally_spec(d), threads=1, progress=False,
                 variance=None)
    for view in er.VIEWS:
        x, y = a.angles(view), w.angles(view)
        use = (x.value > 0) & (y.value > 0) & (x.stderr < MAX_REL_ERROR * x.value) & (y.stderr < MAX_REL_ERROR * y.value) \
            & ~x.heavy_tail & ~y.heavy_tail
        z = (x.value - y.value)[use] / np.hypot(x.stderr, y.stderr)[use]
        assert use.sum() >= 30
        assert float(np.sum(z * z)) <= stats.chi2.isf(P_FAIL, int(use.sum())), (view, float(np.mean(z * z)))
