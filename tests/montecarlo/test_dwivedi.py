"""montecarlo.variance.dwivedi: the Dwivedi walk (directions and free paths biased toward the
surface, mixed with classical sampling by MIS, inside weight windows) changes variances only."""

import math

import numba
import numpy as np
import pytest
from numba import njit

from bssrdf_ref import Medium
from bssrdf_ref.models.exact_halfspace import plane_albedo
from montecarlo import PlaneNEE, PlaneStrip, TallySpec, simulate, variance
from montecarlo.rng import batch_states
from montecarlo.variance import DwivediWalk
from montecarlo.variance.dwivedi import dwivedi_direction, dwivedi_flight, dwivedi_nu, importance_axes

X = (-8.25, 8.25, 33)


@pytest.mark.parametrize("albedo", [0.2, 0.3, 0.5, 0.9, 0.99, 0.999])
def test_nu_is_the_discrete_eigenvalue(albedo):
    """ν solves α ν atanh(1/ν) = 1 (Case & Zweifel's dispersion relation for isotropic scattering);
    near α = 1 it approaches the diffusion value 1/sqrt(3(1 - α)) (to 1% at α = 0.999); at α = 0.5
    it is 1.0444 (the issue's and Křivánek & d'Eon's value)."""
    nu = dwivedi_nu(albedo)
    assert nu > 1.0
    assert albedo * nu * math.atanh(1.0 / nu) == pytest.approx(1.0, abs=1e-10)
    if albedo == 0.5:
        assert nu == pytest.approx(1.0444, abs=1e-4)
    if albedo == 0.999:
        assert nu == pytest.approx(1.0 / math.sqrt(3 * (1 - albedo)), rel=0.01)


def test_nu_is_clamped_where_it_is_not_representable():
    """Below α ≈ 0.14, ν - 1 ~ 2 e^(-2/α) < 1e-6: ν is held at 1 + 1e-6; at α = 1 at its maximum."""
    assert dwivedi_nu(0.05) == 1.0 + 1e-6 and dwivedi_nu(0.0) == 1.0 + 1e-6
    assert dwivedi_nu(1.0) == 1e6
    with pytest.raises(ValueError, match="albedo"):
        dwivedi_nu(1.5)


@njit  # not cached: numba would not see a change in the dwivedi module it calls
def _directions(u, a, nu, p, g, rng, n):
    out = np.empty((n, 4))
    for i in range(n):
        out[i, 0], out[i, 1], out[i, 2], out[i, 3] = dwivedi_direction(u[0], u[1], u[2], a[0], a[1], a[2], nu, p,
                                                                       g, rng)
    return out


@njit  # not cached: numba would not see a change in the dwivedi module it calls
def _flights(z, uz, cos_a, nu, p, sigma_t, rng, n):
    out = np.empty((n, 2))
    for i in range(n):
        out[i, 0], out[i, 1] = dwivedi_flight(z, uz, cos_a, nu, p, sigma_t, rng)
    return out


def _z(samples, exact):
    """z-score of the mean of ``samples`` against ``exact``, with the samples' own standard error
    (0 for constant samples equal to ``exact``, e.g. no escape on a flight away from the surface)."""
    if samples.std() == 0.0:
        return 0.0 if samples[0] == exact else math.inf
    return (samples.mean() - exact) / (samples.std(ddof=1) / math.sqrt(samples.size))


@pytest.mark.parametrize("g, nu, axis", [(0.0, 1.0444, (0.0, 0.0, 1.0)), (0.6, 3.0, (0.0, 0.0, 1.0)),
                                         (-0.3, 1.0 + 1e-6, (0.0, 0.0, 1.0)), (0.5, 1.01, (0.8, -0.36, 0.48))])
def test_direction_step_is_unbiased(g, nu, axis):
    """The weighted mixture (about the normal or an oblique axis) reproduces the HG moments of the
    scattered direction: E[f] = 1 and
    E[f ω] = g ω' (HG's mean cosine along the incoming ω'), E[f μ²] = (1 + 2 g2)/3 with g2 the
    HG's second Legendre moment g² projected on the z axis. 200000 draws, |z| < 4.5 for each
    of 5 moments (false-failure rate about 3e-5 per case)."""
    u = np.array([0.6, 0.0, -0.8])
    rng = batch_states(7, 1)[0, :4].copy()
    s = _directions(u, np.array(axis), nu, 0.6, g, rng, 200_000)
    f = s[:, 3]
    assert np.all(f > 0) and np.all(f <= 1.0 / (1 - 0.6) + 1e-12)  # the MIS bound 1/(1 - p)
    p2 = 0.5 * (3 * u[2] ** 2 - 1)  # Legendre P2 of the incoming cosine with z
    second = (1.0 + 2.0 * g * g * p2) / 3.0  # E[μ²] = 1/3 + (2/3) g² P2(u_z) for HG
    for samples, exact in ((f, 1.0), (f * s[:, 0], g * u[0]), (f * s[:, 1], 0.0), (f * s[:, 2], g * u[2]),
                           (f * s[:, 2] ** 2, second)):
        assert abs(_z(samples, exact)) < 4.5, (samples.mean(), exact)


@pytest.mark.parametrize("z, uz, cos_a", [(-1.0, 0.5, 0.5), (-0.3, 0.9, 0.9), (-2.0, -0.7, -0.7), (-0.5, 0.25, 0.25),
                                          (-1.0, 0.4, -0.6), (-0.7, -0.2, 0.95)])
def test_flight_step_is_unbiased(z, uz, cos_a):
    """The weighted mixture of free paths (stretched along an axis at cosine ``cos_a``) reproduces
    the analog step: the probability of reaching the surface e^(-σt t) (t = -z/uz), the mean of the collision distance ∫_0^t s σt e^(-σt s) ds,
    and the collision probability. 200000 draws, |z| < 4.5 for each of 3 (false-failure rate
    about 2e-5 per case)."""
    sigma_t = 2.0
    rng = batch_states(8, 1)[0, :4].copy()
    out = _flights(z, uz, cos_a, 1.0444, 0.6, sigma_t, rng, 200_000)
    s, f = out[:, 0], out[:, 1]
    assert np.all(f > 0) and np.all(f <= 1.0 / (1 - 0.6) + 1e-12)
    t = -z / uz if uz > 0 else math.inf
    esc = (uz > 0) & (z + s * uz >= 0)
    p_esc = math.exp(-sigma_t * t)
    mean_s = (1 - math.exp(-sigma_t * t) * (1 + sigma_t * t)) / sigma_t if uz > 0 else 1 / sigma_t
    for samples, exact in ((f * esc, p_esc), (f * ~esc, 1 - p_esc), (f * s * ~esc, mean_s)):
        assert abs(_z(samples, exact)) < 4.5, (samples.mean(), exact)


@pytest.mark.parametrize("sigma_a, theta, window, axis", [(1.0, 45.0, "adjoint", "surface"),
                                                          (0.1, 0.0, "adjoint", "surface"),
                                                          (1.0, 80.0, "adjoint", "surface"),
                                                          (2.333, 60.0, "splitting", "surface"),
                                                          (1.0, 45.0, "none", "surface"),
                                                          (1.0, 45.0, "adjoint", "importance"),
                                                          (0.1, 0.0, "adjoint", "importance"),
                                                          (2.333, 80.0, "adjoint", "importance")])
def test_total_is_the_exact_plane_albedo(sigma_a, theta, window, axis):
    """η = 1, g = 0: the diffuse reflectance is Chandrasekhar's plane albedo 1 - sqrt(1 - α) H(α, μ0),
    at albedo 0.5, 0.91 and 0.3, normal, oblique and grazing incidence, inside each kind of window.
    |z| < 4 with the run's own standard error (false-failure rate 6e-5 per case)."""
    m = Medium(1.0, sigma_a)
    res = simulate(m, theta, 64_000, 11, tallies=TallySpec(plane_nee=PlaneNEE(X)), progress=False,
                   variance=DwivediWalk(window_method=window, axis=axis))
    t, se = res.total()
    exact = float(plane_albedo(m.albedo, np.cos(np.radians(theta))))
    assert abs(t - exact) < 4 * se, (t, se, exact)
    e = res.energy()
    assert e["escaped"][0] + e["absorbed"][0] == pytest.approx(1.0 - e["specular"][0], abs=1e-9)


_ANALOG: dict = {}


def _analog(medium, theta, grid):
    """The analog strip run of a scene (1e6 photons), made once for both axes."""
    key = (medium, theta, grid)
    if key not in _ANALOG:
        _ANALOG[key] = simulate(medium, theta, 1_000_000, 3, tallies=TallySpec(plane_strip=PlaneStrip(grid, width=0.25)),
                                progress=False)
    return _ANALOG[key]


SCENES = [(Medium(1.0, 1.0), 45.0, (-2.125, 2.125, 17)), (Medium(1.0, 0.1, g=0.5, eta=1.3), 60.0, X),
          (Medium(0.3, 0.7, eta=1.5), 80.0, (-2.125, 2.125, 17)), (Medium(3.0, 0.3, g=0.8, eta=1.3), 30.0, X)]


@pytest.mark.parametrize("axis", ["surface", "importance"])
@pytest.mark.parametrize("medium, theta, grid", SCENES)
def test_bins_agree_with_the_analog_estimator(medium, theta, grid, axis, same_profile):
    """The analog strip tally with the Dwivedi walk (adjoint windows, either axis) against the same tally without
    any variance reduction, at albedo 0.5, α' = 0.3 and grazing 80°, η = 1.3 and 1.5, g up to 0.8:
    chi-square over the bins both resolve (relative error < 30%) lies between its 0.001 and 0.999
    quantiles (false-failure rate 2e-3), and the totals agree within 4 combined standard errors
    (6e-5); per case 2e-3."""
    spec = TallySpec(plane_strip=PlaneStrip(grid, width=0.25))
    a = _analog(medium, theta, grid)
    b = simulate(medium, theta, 200_000, 4, tallies=spec, progress=False, variance=DwivediWalk(axis=axis))
    same_profile(a, b, min_dof=10)


def test_one_and_two_threads_are_bit_identical():
    """The guided walk draws only from the batch's own stream: 1 and 2 numba threads give the same bytes."""
    assert numba.config.NUMBA_NUM_THREADS >= 2
    m = Medium(sigma_s=2.0, sigma_a=0.5, g=0.6, eta=1.3)
    spec = TallySpec(plane_nee=PlaneNEE((-5, 5, 20)), plane_strip=PlaneStrip((-5, 5, 20), 0.5))
    var = DwivediWalk(axis="importance")
    a = simulate(m, 40.0, 6_400, seed=11, tallies=spec, threads=1, progress=False, variance=var)
    b = simulate(m, 40.0, 6_400, seed=11, tallies=spec, threads=2, progress=False, variance=var)
    for k in a.arrays:
        assert np.array_equal(a.arrays[k], b.arrays[k], equal_nan=True), k
    assert a.stats["tracks"] == b.stats["tracks"] and a.stats["scatterings"] == b.stats["scatterings"]


def test_configuration_is_recorded_and_validated():
    """The resolved parameters and the windows' digest are the run's record (so a changed option
    makes a stored reference stale); the configuration round-trips; bad options are named."""
    m = Medium(1.0, 1.0)
    spec = TallySpec(plane_nee=PlaneNEE(X))
    rec = variance.record("dwivedi", m, spec, 45.0)
    assert rec["method"] == "dwivedi" and rec["nu"] == pytest.approx(dwivedi_nu(0.5))
    assert rec["windows"] == variance.record("adjoint", m, spec, 45.0)["windows"]
    assert variance.record(DwivediWalk(p_direction=0.3), m, spec, 45.0) != rec
    assert "windows" not in variance.record(DwivediWalk(window_method="none", axis="surface"), m, spec, 45.0)
    cfg = DwivediWalk(p_distance=0.25, nu=2.0)
    assert DwivediWalk.from_dict(cfg.to_dict()) == cfg
    assert variance.parse({"method": "dwivedi", "p_distance": 0.25, "nu": 2.0}) == cfg
    assert rec["p_direction"] == 0.4 and rec["axis"] == "importance"
    g = Medium(1.0, 0.1, g=0.9)  # the similarity relation: ν0(α') σt/σt'; p_direction 0.4 (1 - |g|)²
    assert variance.record("dwivedi", g, spec)["p_direction"] == pytest.approx(0.4 * 0.01)
    nu = dwivedi_nu(g.albedo_reduced) * 1.1 / 0.2  # σt = 1.1, σt' = 0.1 + 0.1
    assert variance.record("dwivedi", g, spec)["nu"] == pytest.approx(nu, rel=1e-9)
    for kw, word in ((dict(axis="importance", window_method="splitting"), "axis"), (dict(axis="x"), "axis"),
                     (dict(p_direction=1.0), "p_direction"), (dict(p_distance=-0.1), "p_distance"),
                     (dict(nu=1.0), "nu"), (dict(nu=float("nan")), "nu"), (dict(window_method="x"), "window_method")):
        with pytest.raises(ValueError, match=word):
            DwivediWalk(**kw).resolve(m, spec)


def test_importance_axes_point_to_the_far_bins_and_up():
    """The axes from the adjoint windows' importance: between 2 mean free paths and 1.5 short of
    the last bin (|x| <= 8.25) the walk is guided outward, toward the far bins, in the deep cells
    up; each axis is a unit vector and ν > 1."""
    m = Medium(1.0, 0.1)
    spec = TallySpec(plane_nee=PlaneNEE(X))
    ww = variance.AdjointWindows().windows(m, spec, 0.0)
    mesh = ww.mesh
    a = importance_axes(ww, m.sigma_t).reshape(mesh.nx, mesh.ny, mesh.nz, 4)
    xc, _, dc = mesh.centres()
    mid = mesh.nz // 2
    x = xc[:, 0, 0]
    assert np.all(a[(x > 2.0) & (x < 6.75), 0, mid, 0] > 0)
    assert np.all(a[(x < -2.0) & (x > -6.75), 0, mid, 0] < 0)
    assert np.all(a[mesh.nx // 2, 0, dc[0, 0] > 2 * m.mean_free_path, 2] > 0)
    assert np.allclose(np.linalg.norm(a[..., :3], axis=-1), 1.0) and np.all(a[..., 3] > 1.0)
