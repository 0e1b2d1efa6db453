"""The tally of exit direction by position (:class:`montecarlo.tallies.DirectionByPosition`, issue 31).

Physics first: summed over its direction bins it is the analog strip (or radial) tally of the
same run bin by bin; at normal incidence the azimuth is flat and the run is mirror symmetric,
at oblique incidence it is not; at eta = 1, g = 0 its sum over positions holds against the exact
angular distribution of the half-space (Chandrasekhar's law of diffuse reflection, single order
and all orders); a slab scores it on both faces. Statistical checks use the tally's own
batch-means standard errors, fixed seeds, and state their false-failure rate.
"""

import math

import numpy as np
import pytest
from scipy import stats

from bssrdf_ref import Medium
from bssrdf_ref.geometry import Slab
from bssrdf_ref.models.exact_halfspace import exit_cosine_density, single_scattering_albedo
from montecarlo import DirectionByPosition, PlaneStrip, Radial, TallySpec, simulate

#: p-value below which a chi-square check fails: its false-failure rate (per test, nominal)
P_FAIL = 1e-3


def _run(medium, theta_i, photons, seed, geometry=None, **tallies):
    return simulate(medium, theta_i, photons, seed, tallies=TallySpec(**tallies), progress=False, variance=None,
                    geometry=geometry)


def _chi2_p(resid, se):
    """(chi-square, dof, upper-tail p) of the residuals ``resid`` with standard errors ``se``."""
    chi2 = float(np.sum((resid / se) ** 2))
    return chi2, resid.size, float(stats.chi2.sf(chi2, resid.size))


# ---- validation -----------------------------------------------------------------------------------
@pytest.mark.parametrize("kw, word", [
    ({}, "exactly one of x"),
    ({"x": (-1, 1, 4), "r": (0, 1, 4)}, "exactly one of x"),
    ({"x": (-1, 1, 4), "n_mu": 0}, "n_mu"),
    ({"x": (-1, 1, 4), "n_phi": 0}, "n_phi"),
    ({"x": (-1, 1, 4), "n_mu": 2.5}, "n_mu"),
    ({"x": (-1, 1, 4), "n_phi": "8"}, "n_phi"),
    ({"x": (-1, 1, 4), "width": 0.0}, "width"),
    ({"x": (1, -1, 4)}, "x"),
    ({"r": (-1, 1, 4)}, "r start"),
    ({"r": (0, 1, 4), "width": 0.5}, "width"),
    ({"x": (-1, 1, 1000), "n_mu": 1000, "n_phi": 1000}, "at most 1e7 bins"),
])
def test_bad_parameters_raise_naming_the_parameter(kw, word):
    with pytest.raises(ValueError, match=word):
        DirectionByPosition(**kw)


def test_the_specification_round_trips_and_measures_its_bins():
    for t in (DirectionByPosition(x=(-2.0, 2.0, 4), width=0.25, n_mu=3, n_phi=6),
              DirectionByPosition(r=(0.0, 3.0, 3), n_mu=2, n_phi=1)):
        spec = TallySpec(direction_by_position=t, orders=2)
        assert TallySpec.from_dict(spec.to_dict()) == spec
        # the bins tile the positions x the hemisphere: area x 1 x 2 pi in all
        assert math.isclose(t.area().sum(), t.position_area().sum() * 2 * math.pi, rel_tol=1e-12)
    assert math.isclose(DirectionByPosition(r=(0.0, 3.0, 3)).position_area().sum(), math.pi * 9, rel_tol=1e-12)


def test_a_run_without_the_tally_says_so():
    res = _run(Medium(1.0, 1.0), 0.0, 640, 1, radial=Radial((0, 2, 4)))
    with pytest.raises(ValueError, match="no direction_by_position tally"):
        res.angles()


# ---- the same photons, the same scores ---------------------------------------------------------------
X = (-3.0, 3.0, 12)


@pytest.fixture(scope="module")
def oblique():
    """60 degrees, a forward-peaked phase function (g = 0.8), eta = 1.3: strip and angles on the same bins."""
    return _run(Medium(2.0, 0.5, g=0.8, eta=1.3), 60.0, 2_000_000, 11, plane_strip=PlaneStrip(X, 0.5),
                direction_by_position=DirectionByPosition(x=X, width=0.5, n_mu=6, n_phi=8), orders=2)


@pytest.mark.parametrize("order", ["all", "single", "multiple", "order_1", "order_2", "order_gt_2"])
def test_summed_over_directions_it_is_the_strip_tally_bin_by_bin(oblique, order):
    a = oblique.angles(order)
    rd, _ = oblique.value("plane_strip", order)
    assert a.value.shape == (12, 6, 8) and a.stderr.shape == a.heavy_tail.shape == a.value.shape
    np.testing.assert_array_equal(a.position_edges, np.linspace(*X[:2], X[2] + 1))
    assert rd.max() > 0
    np.testing.assert_allclose(a.exitance(), rd, rtol=1e-12, atol=1e-15 * rd.max())


def test_radial_positions_sum_to_the_radial_tally():
    r = (0.0, 3.0, 6)
    res = _run(Medium(1.0, 0.3, eta=1.4), 0.0, 100_000, 5, radial=Radial(r),
               direction_by_position=DirectionByPosition(r=r, n_mu=4, n_phi=3))
    a = res.angles()
    rd, _ = res.value("radial")
    assert a.position == "r" and a.width is None
    np.testing.assert_allclose(a.exitance(), rd, rtol=1e-12, atol=1e-15 * rd.max())


def test_the_tally_does_not_change_the_walks():
    m = Medium(1.0, 0.2, g=0.5, eta=1.3)
    off = _run(m, 45.0, 20_000, 3, plane_strip=PlaneStrip(X))
    on = _run(m, 45.0, 20_000, 3, plane_strip=PlaneStrip(X), direction_by_position=DirectionByPosition(x=X))
    for k in ("plane_strip/all", "plane_strip/all/stderr", "total/all", "energy/absorbed"):
        np.testing.assert_array_equal(on.arrays[k], off.arrays[k])


# ---- symmetry ---------------------------------------------------------------------------------------
def _mirror_chi2(a):
    """Chi-square of each bin against its mirror image under x -> -x (phi_o -> pi - phi_o) over the
    bins where both have a relative standard error under 20%: (chi2, dof, p, forward minus backward Rd summed)."""
    n_phi = a.phi_edges.size - 1
    j = np.arange(n_phi)
    jm = (n_phi // 2 - 1 - j) % n_phi  # the bin of pi - phi for uniform bins on [-pi, pi), n_phi even
    v, s = a.value, a.stderr
    vm, sm = v[::-1][:, :, jm], s[::-1][:, :, jm]
    half = v.shape[0] // 2  # each pair once: the forward half (x > 0) against its mirror
    v, s, vm, sm = v[half:], s[half:], vm[half:], sm[half:]
    use = (s > 0) & (s < 0.2 * v) & (sm > 0) & (sm < 0.2 * vm)
    chi2, dof, p = _chi2_p((v - vm)[use], np.hypot(s, sm)[use])
    return chi2, dof, p, float((v - vm).sum())


def test_normal_incidence_is_mirror_symmetric_and_an_oblique_run_is_not(oblique):
    """At normal incidence the chi-square of every bin against its mirror is chi-square distributed
    (fails at p < 1e-3); the oblique run's asymmetry is significant (p < 1e-12), forward-peaked."""
    normal = _run(Medium(2.0, 0.5, g=0.8, eta=1.3), 0.0, 2_000_000, 12,
                  direction_by_position=DirectionByPosition(x=X, width=0.5, n_mu=6, n_phi=8))
    chi2, dof, p, _ = _mirror_chi2(normal.angles())
    assert dof > 50 and p > P_FAIL, (chi2, dof, p)
    chi2, dof, p, forward_excess = _mirror_chi2(oblique.angles())
    assert p < 1e-12, (chi2, dof, p)
    assert forward_excess > 0


def test_the_azimuth_is_flat_at_normal_incidence():
    """Annuli at normal incidence: in every (annulus, mu_o) bin with a standard error the n_phi values
    are one value within their errors; chi-square of the deviations from their error-weighted mean,
    dof = bins x (n_phi - 1), fails at p < 1e-3 (false-failure rate 0.1%)."""
    res = _run(Medium(1.0, 0.1, g=0.5, eta=1.3), 0.0, 300_000, 21,
               direction_by_position=DirectionByPosition(r=(0.0, 4.0, 8), n_mu=4, n_phi=6))
    a = res.angles()
    v, s = a.value.reshape(-1, 6), a.stderr.reshape(-1, 6)
    keep = (s > 0).all(axis=1) & (s < 0.2 * v).all(axis=1)
    v, s = v[keep], s[keep]
    assert v.shape[0] >= 20
    w = 1.0 / s**2
    mean = (w * v).sum(axis=1, keepdims=True) / w.sum(axis=1, keepdims=True)
    chi2 = float((((v - mean) / s) ** 2).sum())
    dof = v.shape[0] * (v.shape[1] - 1)
    assert stats.chi2.sf(chi2, dof) > P_FAIL, (chi2, dof)


# ---- exact: Chandrasekhar's law of diffuse reflection, summed over the plane ----------------------------
def _exact_bins(albedo, mu0, mu_edges, n_phi, orders):
    """Exitance per unit mu_o per unit phi_o averaged over each mu_o bin, integrated over the plane:
    dA/dmu / (2 pi) with dA/dmu = 2 mu R(mu, mu0) (isotropic scattering: no phi_o dependence after
    the integration over the plane, at any incidence), by 64-point Gauss-Legendre per bin."""
    t, wt = np.polynomial.legendre.leggauss(64)
    out = []
    for lo, hi in zip(mu_edges[:-1], mu_edges[1:]):
        mu = 0.5 * (hi - lo) * t + 0.5 * (hi + lo)
        out.append(0.5 * np.sum(wt * exit_cosine_density(albedo, mu, mu0, orders)) / (2 * math.pi))
    return np.repeat(np.array(out)[:, None], n_phi, axis=1)


@pytest.mark.parametrize("theta_i, sigma_s, sigma_a, orders", [(0.0, 1.0, 9.0, "single"), (60.0, 1.0, 9.0, "single"),
                                                               (30.0, 10.0, 5.0, "all")])
def test_summed_over_positions_it_is_the_exact_angular_distribution(theta_i, sigma_s, sigma_a, orders):
    """eta = 1, g = 0: annuli out to 40 (60) mean free paths (diffusion lengths) hold all but e^-40
    of the exitance;
    summed over them (value x area) every (mu_o, phi_o) bin holds against the exact first-order
    (or all-order) reflection of the half-space; chi-square over the 32 bins, fails at p < 1e-3
    (false-failure rate 0.1% per case)."""
    m = Medium(sigma_s, sigma_a)
    t = DirectionByPosition(r=(0.0, 4.0, 16), n_mu=8, n_phi=4)
    res = _run(m, theta_i, 2_000_000, 31, direction_by_position=t)
    a = res.angles("single" if orders == "single" else "all")
    area = t.position_area()[:, None, None]
    got = (a.value * area).sum(axis=0)
    se = np.sqrt(((a.stderr * area) ** 2).sum(axis=0))  # disjoint bins: covariances of order 1/photons
    want = _exact_bins(m.sigma_s / m.sigma_t, math.cos(math.radians(theta_i)), a.mu_edges, 4, orders)
    assert (se < 0.15 * want).all()
    chi2, dof, p = _chi2_p(got - want, se)
    assert p > P_FAIL, (chi2, dof, p)


def test_the_single_order_totals_the_first_order_albedo():
    """The single order summed over all bins (value x area x d_mu x d_phi) against A1(mu0) of
    Chandrasekhar by z-score (|z| < 4: false-failure rate 6e-5)."""
    m = Medium(1.0, 9.0)
    t = DirectionByPosition(r=(0.0, 4.0, 16), n_mu=5, n_phi=2)
    res = _run(m, 45.0, 1_000_000, 41, direction_by_position=t)
    a = res.angles("single")
    total = float((a.exitance() * t.position_area()).sum())
    _, se = res.total("single")
    z = (total - single_scattering_albedo(m.sigma_s / m.sigma_t, math.cos(math.radians(45.0)))) / se
    assert abs(z) < 4, z


# ---- a slab: both faces -----------------------------------------------------------------------------
def test_a_slab_scores_both_faces():
    m = Medium(1.0, 0.2, g=0.5, eta=1.3)
    res = _run(m, 30.0, 100_000, 7, geometry=Slab(1.0), plane_strip=PlaneStrip(X),
               direction_by_position=DirectionByPosition(x=X, n_mu=5, n_phi=4))
    for side in ("reflect", "transmit"):
        a = res.angles(side=side)
        rd, _ = res.value("plane_strip", side=side)
        assert rd.max() > 0
        np.testing.assert_allclose(a.exitance(), rd, rtol=1e-12, atol=1e-15 * rd.max())
    top, bottom = res.angles(), res.angles(side="transmit")
    assert not np.array_equal(top.value, bottom.value)
    with pytest.raises(ValueError, match="side"):
        _run(Medium(1.0, 1.0), 0.0, 640, 1, direction_by_position=DirectionByPosition(x=X)).angles(side="transmit")
