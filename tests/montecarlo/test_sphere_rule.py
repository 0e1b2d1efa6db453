"""The technique the rule picks on a sphere (montecarlo.estimators.choose_sphere_variance) and the two
splitting settings it brought, measured in its docstring:

* the picks over the catalogue's 36 spheres: at α' < 0.7 splitting from R = 4 mean free paths with
  κ = 0.75 σtr below R = 32 and the defaults above, analog below R = 4; at α' >= 0.7 the defaults from
  R = 8, with ``min_level`` = 0 from α' 0.95 and R = 32; analog below R = 8;
* ``min_level``: the windows of the levels below it are its own, the others unchanged, recorded only
  when set, validated;
* both settings against analog transport on a sphere: chi-square of independent runs' great-circle
  bins over the bins both resolve, between its 0.001 and 0.999 quantiles (false failure 0.002 per
  case), totals |z| < 4 (6.3e-5); at α' = 0.5, R = 4 the splitting run's bins scaled by 0.97 gave
  chi-square 105 against the 0.999 quantile 64 (33 bins), unscaled 45;
* the low-albedo κ on R = 8, α' = 0.5 makes a few tracks a photon where the default makes tens (the
  work that put the far arc out of reach of the 120 s limit).
"""

import math

import numpy as np
import pytest

import profiles
from bssrdf_ref import Medium
from bssrdf_ref.geometry import Sphere
from montecarlo import TallySpec, simulate, variance
from montecarlo.estimators import (SPHERE_LOW_ALBEDO_KAPPA, SPHERE_NO_HEAVY_ROULETTE_ALBEDO, choose,
                                   choose_sphere_variance)
from montecarlo.variance.splitting import lateral_windows

LOW = Medium(sigma_s=0.5, sigma_a=0.5, g=0.0, eta=1.3)  # α' = 0.5, σt' = 1


def _config(medium, theta_i, sphere):
    return variance.parse(choose_sphere_variance(medium, theta_i, sphere)[0])


@pytest.mark.parametrize("radius", [1.0, 2.0, 4.0, 8.0, 16.0, 64.0])
@pytest.mark.parametrize("albedo", [0.5, 0.9, 0.99])
def test_the_picks_on_the_catalogue_radii(albedo, radius):
    m = Medium(sigma_s=albedo, sigma_a=1.0 - albedo, g=0.0, eta=1.3)
    cfg = _config(m, 45.0, Sphere(radius))
    if albedo < 0.7:
        split = radius >= 4.0
        kappa = SPHERE_LOW_ALBEDO_KAPPA * m.sigma_tr if radius < 32.0 else None
        min_level = None
    else:
        split = radius >= 8.0
        kappa = None
        min_level = 0 if albedo >= SPHERE_NO_HEAVY_ROULETTE_ALBEDO and radius >= 32.0 else None
    assert (cfg is not None) == split
    if split:
        assert cfg.name == "splitting" and cfg.kappa == (None if kappa is None else pytest.approx(kappa))
        assert cfg.min_level == min_level
        assert choose(m, 45.0, r_max=8.0, geometry=Sphere(radius))["variance"] == \
            choose_sphere_variance(m, 45.0, Sphere(radius))[0]


def test_the_catalogue_scenes_use_the_rule():
    for sc in profiles.scenes(geometry="sphere").values():
        want = _config(sc.medium, sc.theta_i, sc.geometry)
        assert sc.variance == want, sc.name


def test_min_level_takes_its_window_below_it():
    kw = dict(kappa=1.0, power=0.0, rho0=1.0, rho_max=8.0, plane=1.0, max_level=30, radius=8.0)
    a, b = lateral_windows(**kw), lateral_windows(**kw, min_level=-3)
    j = np.arange(-30, 31)
    below = j < -3
    assert np.all(b.lower_bounds[below] == a.lower_bounds[j == -3])
    assert np.array_equal(b.lower_bounds[~below], a.lower_bounds[~below])
    assert np.max(b.lower_bounds) == 0.5 * 2.0**3  # no survivor heavier than 2^-min_level launch weights
    spec = TallySpec.default(Sphere(8.0))
    assert "min_level" not in variance.Splitting().resolve(LOW, spec, Sphere(8.0))  # old records still match
    assert variance.Splitting(min_level=0).resolve(LOW, spec, Sphere(8.0))["min_level"] == 0


@pytest.mark.parametrize("bad", [1, -31, 0.5, True, "0"])
def test_a_bad_min_level_is_refused(bad):
    with pytest.raises(ValueError, match="min_level"):
        variance.Splitting(min_level=bad).resolve(LOW, TallySpec.default(Sphere(8.0)), Sphere(8.0))


def _z(a, b):
    (va, ea), (vb, eb) = a, b
    return (va - vb) / math.hypot(ea, eb)


@pytest.mark.parametrize("medium, radius, cfg, n_analog, n_split", [
    (LOW, 4.0, variance.Splitting(kappa=SPHERE_LOW_ALBEDO_KAPPA * LOW.sigma_tr), 8_000_000, 1_600_000),
    (Medium(sigma_s=0.9, sigma_a=0.1, g=0.0, eta=1.3), 2.0, variance.Splitting(min_level=0), 160_000, 40_000),
])
def test_the_settings_agree_with_analog(medium, radius, cfg, n_analog, n_split, bins_chi2):
    sph = Sphere(radius)
    spec = TallySpec(plane_strip=TallySpec.default(sph).plane_strip)
    a = simulate(medium, 45.0, n_analog, seed=41, tallies=spec, geometry=sph, progress=False)
    b = simulate(medium, 45.0, n_split, seed=42, tallies=spec, geometry=sph, progress=False, variance=cfg)
    assert b.stats["tracks"] > 1.1 * b.photons  # it did split
    c, dof, lo, hi = bins_chi2(a, b, "plane_strip")
    assert dof >= 10 and lo < c < hi, (c, dof)
    assert abs(_z(a.total(), b.total())) < 4


def test_the_low_albedo_kappa_keeps_the_tracks_few():
    sph = Sphere(8.0)
    spec = profiles.scene("sphere-ap0p5-r8-t0-eta1p3").tally_spec()
    low = simulate(LOW, 0.0, 6_400, seed=51, tallies=spec, geometry=sph, progress=False,
                   variance=_config(LOW, 0.0, sph))
    default = simulate(LOW, 0.0, 6_400, seed=51, tallies=spec, geometry=sph, progress=False, variance="splitting")
    # measured: 1.9 against 41 tracks a photon (3e7 and 2e6 photons)
    assert low.stats["tracks"] < 4 * low.photons and default.stats["tracks"] > 15 * default.photons
