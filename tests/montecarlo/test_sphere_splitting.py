"""Lateral splitting on a sphere (its importance in the surface chart) changes only the variance.

* The mesh: a photon's level is the lateral level at the chord from the entry point to its radial
  projection onto the surface, |y| that projection's distance from the plane of incidence (no
  kernel); on planes the lateral mesh as before.
* Splitting against analog transport on a sphere of R = 2 mean free paths, α' = 0.9, η = 1.3 at 45°
  and at 0°: chi-square of the independent runs' great-circle bins (and annuli at 0°) over the bins
  both resolve, between its 0.001 and 0.999 quantiles (false failure 0.002 per tally); totals |z| < 4
  (6.3e-5); energy balance escaped + absorbed + cut_off + specular = 1 to 1e-12 (the splitting run).
* Where the analog walk cannot reach (α' = 0.5, R = 8, the far bins), splitting gives smaller relative
  errors per photon.
"""

import math

import numpy as np
import pytest

from bssrdf_ref import Medium
from bssrdf_ref.geometry import Sphere
from montecarlo import TallySpec, simulate, variance
from montecarlo.variance.splitting import ChordLevels, chord_level, lateral_level
from montecarlo.variance.windows import V_MESH

MEDIUM = Medium(sigma_s=0.9, sigma_a=0.1, g=0.0, eta=1.3)
SPHERE = Sphere(2.0)


def _z(a, b):
    (va, ea), (vb, eb) = a, b
    return (va - vb) / math.hypot(ea, eb)


def test_the_level_is_the_lateral_level_at_the_chord():
    spec = TallySpec.default(SPHERE)
    cfg, rec, ww = variance.setup("splitting", MEDIUM, spec, 0.0, SPHERE)
    assert isinstance(ww.mesh, ChordLevels) and rec["radius"] == 2.0
    # the tallies' reach in arc length as a chord
    reach = max(spec.plane_strip.x.stop, spec.radial.r.stop)
    assert rec["rho_max"] == pytest.approx(2.0 * SPHERE.radius * math.sin(reach / (2.0 * SPHERE.radius)))
    wv = ww.vector()
    assert wv[V_MESH + 6] == SPHERE.radius
    rng = np.random.default_rng(3)
    c = SPHERE.centre
    levels = set()
    for _ in range(300):
        d = rng.normal(size=3)
        p = c + rng.uniform(0.01, 1.0) * SPHERE.radius * d / np.linalg.norm(d)  # inside the ball
        q = c + SPHERE.radius * (p - c) / np.linalg.norm(p - c)  # its radial projection
        chord = np.linalg.norm(q)
        level = chord_level.py_func(*p, wv)
        assert level == lateral_level.py_func(math.sqrt(max(chord**2 - q[1] ** 2, 0.0)), q[1], wv)
        levels.add(level)
    assert len(levels) > 5
    assert chord_level.py_func(0.0, 0.0, -SPHERE.radius, wv) == lateral_level.py_func(2.0 * SPHERE.radius, 0.0, wv)


def test_plane_faces_keep_the_lateral_mesh():
    spec = TallySpec.default()
    _, rec, ww = variance.setup("splitting", MEDIUM, spec, 0.0, None)
    assert ww.mesh.kind == "lateral_levels" and "radius" not in rec


@pytest.mark.parametrize("theta_i", [45.0, 0.0])
def test_splitting_on_a_sphere_agrees_with_analog(theta_i, bins_chi2):
    spec = TallySpec.default(SPHERE)
    a = simulate(MEDIUM, theta_i, 160_000, seed=21, tallies=spec, geometry=SPHERE, progress=False)
    b = simulate(MEDIUM, theta_i, 40_000, seed=22, tallies=spec, geometry=SPHERE, progress=False,
                 variance="splitting")
    assert b.stats["tracks"] > 1.3 * b.photons  # it did split
    tallies = ["plane_strip"] + (["radial"] if theta_i == 0.0 else [])
    for tally in tallies:
        c, dof, lo, hi = bins_chi2(a, b, tally)
        assert dof >= 10 and lo < c < hi, (tally, c, dof)
    assert abs(_z(a.total(), b.total())) < 4
    e = b.energy()
    assert sum(e[k][0] for k in ("escaped", "absorbed", "cut_off", "specular")) == pytest.approx(1.0, abs=1e-12)


def test_splitting_reaches_the_far_arc_sooner_per_photon():
    m = Medium(sigma_s=0.5, sigma_a=0.5, g=0.0, eta=1.3)
    sph = Sphere(8.0)
    spec = TallySpec.default(sph)
    a = simulate(m, 0.0, 20_000, seed=31, tallies=spec, geometry=sph, progress=False)
    b = simulate(m, 0.0, 5_000, seed=32, tallies=spec, geometry=sph, progress=False, variance="splitting")
    x = a.plane_profile(tally="plane_strip")[0]
    (va, ea), (vb, eb) = a.value("plane_strip"), b.value("plane_strip")
    far = (np.abs(x) > 3) & (np.abs(x) < 6) & (vb > 0)
    assert np.any(far)
    # bins analog never reached count as worse for it
    rel_a = np.where(va[far] > 0, ea[far] / np.where(va[far] > 0, va[far], 1.0), np.inf) * np.sqrt(a.photons)
    rel_b = eb[far] / vb[far] * np.sqrt(b.photons)
    assert np.median(rel_b) < np.median(rel_a)
