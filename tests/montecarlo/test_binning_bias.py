"""The bias of the tallies that average over y or over an angle, measured.

A plane-of-incidence bin is a rectangle [a, b] x [-w/2, w/2] (``PlaneStrip``, ``PlaneNEE``) or a
double sector |y| < |x| tan(phi) (``PlaneSector``); Rd(x, 0) averaged over [a, b] alone is what
it stands for. At normal incidence Rd(x, y) = Rd(r), so the bias of each bin follows from the
radial profile: bias = <Rd(sqrt(x^2 + y^2))>_bin / <Rd(|x|)>_[a,b] - 1, computed here by
quadrature over the run's own radial tally (annuli of 0.25, log-linear interpolation), for
sigma_s = 1, sigma_a = 0.01, g = 0, eta = 1.

1. The prediction is checked against the measured ratio of a wide strip (w = 2) and a 10-degree
   sector to a narrow NEE strip (w = 0.1) in the same run, in the bins 1 <= |x| <= 4 where the
   bias is large. The tallies score the same photons, so the check is batch by batch: the
   prediction says E[wide] = (1 + pred) E[narrow], and Hotelling's T² of wide - (1 + pred) narrow
   over the batches counts the correlation of the two tallies and of neighbouring bins
   (tests/conftest.py ``paired``); fail if its survival probability < 1e-4 (false-failure rate
   1e-4 per tally; the radial profile behind ``pred`` is taken as exact, its errors are < 1%).
2. With that method, the biases of the bins the suite uses (x bins of 0.5) are bounded. Measured
   (400k photons, two seeds):

   ======  ========================  ==========================
   |x|     strip, width 0.5          sector, half-angle 5 deg
   ======  ========================  ==========================
   1       -1.8 %                    -3.6 %
   2       -0.51 %                   -1.2 %
   4       -0.17 %                   -0.6 ... -0.7 %
   8       -0.06 %                   -0.5 ... -0.6 %
   16      -0.02 %                   -0.1 ... -0.9 % (noisy)
   ======  ========================  ==========================

   The strip's bias falls like w^2 / (24 x) (curvature of Rd in y); the sector's does not fall
   at large |x|: its y-range grows with |x|, and its area weight inside a bin favours the larger
   |x|. Asserted: strip |bias| < 2.5% at |x| >= 1, < 0.7% at |x| >= 2, < 0.1% at |x| >= 8;
   sector < 4.5% at |x| >= 1, < 1.2% at |x| >= 3. So for 1%-level references the narrow strip (or
   its NEE estimate) is the plane-of-incidence tally; the sector is a quick-look tally only.
"""

import math

import numpy as np
import pytest

from bssrdf_ref import Medium
from montecarlo import PlaneNEE, PlaneSector, PlaneStrip, Radial, TallySpec, simulate

X = (-4.25, 4.25, 17)


@pytest.fixture(scope="module")
def run():
    spec = TallySpec(radial=Radial((0.0, 17.0, 68)), plane_strip=PlaneStrip(X, 2.0),
                     plane_sector=PlaneSector(X, 10.0), plane_nee=PlaneNEE(X, 0.1))
    return simulate(Medium(1.0, 0.01), 0.0, 400_000, seed=31, tallies=spec, progress=False)


def _rd_of_r(run):
    r, v, _ = run.radial_profile()
    lv = np.log(v)
    return lambda q: np.exp(np.interp(q, r, lv))


def _bias(rd, a, b, half_width=None, tan_phi=None, n=400):
    """Relative bias of the bin [a, b] x (strip or sector) against Rd(|x|, 0) averaged over [a, b]."""
    xs = a + (np.arange(n) + 0.5) * (b - a) / n
    line = rd(np.abs(xs)).mean()
    t = (np.arange(n) + 0.5) / n * 2 - 1  # midpoints in (-1, 1)
    tot = 0.0
    area = 0.0
    for x in xs:
        h = half_width if half_width is not None else abs(x) * tan_phi
        tot += rd(np.hypot(x, t * h)).mean() * 2 * h
        area += 2 * h
    return (tot / area) / line - 1


def test_predicted_bias_matches_measured(run, batch_sums, paired):
    rd = _rd_of_r(run)
    x, n, ne = run.plane_profile(tally="plane_nee")
    edges = run.arrays["plane_nee/x_edges"]
    sel = (np.abs(x) >= 1) & (np.abs(x) <= 4)
    sums, n_b = batch_sums(run.medium, run.theta_i, run.photons, run.seed, run.tallies)  # run's own batches
    for tally, kw in (("plane_strip", dict(half_width=1.0)), ("plane_sector", dict(tan_phi=math.tan(math.radians(10))))):
        v, ve = run.value(tally)
        meas = v / n - 1
        # reference for the narrow NEE strip itself (w = 0.1): its own, tiny, bias
        pred = np.array([(1 + _bias(rd, edges[i], edges[i + 1], **kw)) /
                         (1 + _bias(rd, edges[i], edges[i + 1], half_width=0.05)) - 1 for i in range(len(x))])
        p, df = paired(sums[f"{tally}/all"], (1 + pred) * sums["plane_nee/all"], n_b, sel)
        assert df == 14 and p > 1e-4, (tally, p, meas[sel], pred[sel])
        if tally == "plane_strip":
            assert np.all(pred[sel] < -0.02)  # a 2-wide strip is visibly biased low at 1 <= |x| <= 4


def test_bias_bounds_of_the_suite_bins(run):
    rd = _rd_of_r(run)
    xs = np.arange(1.0, 16.01, 0.5)
    strip = np.array([_bias(rd, x - 0.25, x + 0.25, half_width=0.25) for x in xs])
    sector = np.array([_bias(rd, x - 0.25, x + 0.25, tan_phi=math.tan(math.radians(5))) for x in xs])
    assert np.all(np.abs(strip) < 0.025), strip
    assert np.all(np.abs(strip[xs >= 2]) < 0.007), strip
    assert np.all(np.abs(strip[xs >= 8]) < 0.001), strip
    assert np.all(np.abs(sector) < 0.045), sector
    assert np.all(np.abs(sector[xs >= 3]) < 0.012), sector
