"""Exact single scattering in a sphere (bssrdf_ref.models.single_scattering_sphere).

Checks: R = 1e4 mean free paths is the half-space's single scattering (points and strip bins near
P), the deviation falling as 1/R; the total (2) against the sum of the map bins over the whole
sphere; at η = 1, g = 0 the total against the escape integral over the sphere's surface, written
apart; and the strip bins against a plain-numpy Monte Carlo of single scattering written here
(ray-sphere intersection, specular reflection, the library's Fresnel), by chi-square.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import integrate, stats

from bssrdf_ref import Medium
from bssrdf_ref.fresnel import entry_transmittance, fresnel_reflectance, refracted_direction
from bssrdf_ref.geometry import Sphere
from bssrdf_ref.models import single_scattering as ssm
from bssrdf_ref.models import single_scattering_sphere as sss


# ---- an independent Monte Carlo ---------------------------------------------------------------------------------

def _hg_cos(g, n, rng):
    xi = rng.random(n)
    if g == 0.0:
        return 1.0 - 2.0 * xi
    tmp = (1.0 - g * g) / (1.0 - g + 2.0 * g * xi)
    return (1.0 + g * g - tmp * tmp) / (2.0 * g)


def _turn(w, cos_t, phi):
    sin_t = np.sqrt(np.clip(1.0 - cos_t ** 2, 0.0, None))
    a = np.where(np.abs(w[:, 2:3]) < 0.9, np.array([[0.0, 0.0, 1.0]]), np.array([[1.0, 0.0, 0.0]]))
    e1 = np.cross(w, a)
    e1 /= np.linalg.norm(e1, axis=1)[:, None]
    e2 = np.cross(w, e1)
    return cos_t[:, None] * w + (sin_t * np.cos(phi))[:, None] * e1 + (sin_t * np.sin(phi))[:, None] * e2


def _to_surface(pos, w, radius):
    pc = pos + np.array([0.0, 0.0, radius])
    b = np.einsum("ij,ij->i", pc, w)
    cc = np.einsum("ij,ij->i", pc, pc) - radius * radius
    return -b + np.sqrt(np.clip(b * b - cc, 0.0, None))


def monte_carlo_strip(medium, radius, theta_i, edges, width, photons, seed, batches=32):
    """Single-order exitance per unit sphere area on strip bins, and its standard error (batch means).

    The first flight is sampled over the unfolded beam (its chords reflected with the weight
    R_b^j); one scattering (weight α, HG direction); then the path to the surface is followed
    deterministically: weight e^{-σt d} along each chord, T21 of it tallied at each hit, the rest
    reflected; a path past the critical angle is dropped (it never leaves unscattered)."""
    rng = np.random.default_rng(seed)
    sph = Sphere(radius)
    st, eta = medium.sigma_t, medium.eta
    w12 = refracted_direction(theta_i, eta)
    length = 2.0 * radius * (-w12[2])
    r_b = 0.0 if eta == 1.0 else float(fresnel_reflectance(-w12[2], 1.0 / eta))
    mu_c = math.sqrt(1.0 - 1.0 / eta ** 2) if eta > 1.0 else 0.0
    turn = math.pi - 2.0 * math.acos(-w12[2])
    nb = len(edges) - 1
    out = np.zeros((batches, nb))
    per = photons // batches
    for bt in range(batches):
        tt = rng.exponential(1.0 / st, per)
        j = np.floor(tt / length).astype(int)
        w = entry_transmittance(theta_i, eta) * medium.albedo * r_b ** j
        a = j * turn
        ca, sa = np.cos(a), np.sin(a)
        start = np.stack([radius * sa, np.zeros(per), radius * (ca - 1.0)], 1)
        beam = np.stack([w12[0] * ca + w12[2] * sa, np.zeros(per), w12[2] * ca - w12[0] * sa], 1)
        pos = start + (tt - j * length)[:, None] * beam
        wdir = _turn(beam, _hg_cos(medium.g, per, rng), 2.0 * math.pi * rng.random(per))
        alive = w > 0.0
        while alive.any():
            idx = np.nonzero(alive)[0]
            d = _to_surface(pos[idx], wdir[idx], radius)
            q = pos[idx] + d[:, None] * wdir[idx]
            nrm = (q + np.array([0.0, 0.0, radius])) / radius
            mu = np.einsum("ij,ij->i", wdir[idx], nrm)
            w[idx] *= np.exp(-st * d)
            refl = np.zeros_like(mu) if eta == 1.0 else np.asarray(fresnel_reflectance(mu, 1.0 / eta))
            u, v = sph.chart(q[:, 0], q[:, 1], q[:, 2])
            k = np.searchsorted(edges, u) - 1
            ok = (np.abs(v) < 0.5 * width) & (k >= 0) & (k < nb) & (mu >= mu_c)
            np.add.at(out[bt], k[ok], (w[idx] * (1.0 - refl))[ok])
            w[idx] *= refl
            wdir[idx] = wdir[idx] - 2.0 * mu[:, None] * nrm
            pos[idx] = q
            alive[idx[(w[idx] < 1e-10) | (mu < mu_c)]] = False
    area = sph.cell_area(edges[:-1], edges[1:], -0.5 * width, 0.5 * width)
    tal = out / per
    return tal.mean(0) / area, tal.std(0, ddof=1) / math.sqrt(batches) / area


# ---- scenes -----------------------------------------------------------------------------------------------------

def medium(eta, g):
    return Medium(sigma_s=0.9, sigma_a=0.1, g=g, eta=eta)


SCENES = [(r, eta, th, g) for r in (1.0, 4.0) for eta in (1.3, 1.0) for th in (0.0, 45.0) for g in (0.0, 0.5)]
FAST = [(1.0, 1.3, 45.0, 0.5), (4.0, 1.3, 0.0, 0.0)]
#: per-scene false-failure rate of the chi-square check (the |z| <= 5 check adds 24 x 5.7e-7)
P_FAIL = 1e-4


def _chi2_check(scene, photons=1_000_000, seed=20240528):
    radius, eta, th, g = scene
    m = medium(eta, g)
    u_max = min(math.pi * radius, 6.0)
    edges, width = np.linspace(-u_max, u_max, 25), 0.5
    mc, se = monte_carlo_strip(m, radius, th, edges, width, photons, seed)
    model = sss.sphere_strip_averages(m, Sphere(radius), edges, width, th)
    z = (mc - model) / se
    dof = z.size
    return float(np.sum(z ** 2)), dof, float(np.max(np.abs(z)))


@pytest.mark.parametrize("scene", FAST)
def test_strip_bins_against_independent_monte_carlo(scene):
    chi2, dof, zmax = _chi2_check(scene)
    assert chi2 <= stats.chi2.ppf(1.0 - P_FAIL, dof), (chi2 / dof, zmax)
    assert zmax <= 5.0


@pytest.mark.slow
@pytest.mark.parametrize("scene", [s for s in SCENES if s not in FAST])
def test_strip_bins_against_independent_monte_carlo_all_scenes(scene):
    chi2, dof, zmax = _chi2_check(scene)
    assert chi2 <= stats.chi2.ppf(1.0 - P_FAIL, dof), (chi2 / dof, zmax)
    assert zmax <= 5.0


# ---- the half-space limit ---------------------------------------------------------------------------------------

@pytest.mark.parametrize("eta, th, g", [(1.0, 0.0, 0.0), (1.3, 45.0, 0.5), (1.3, 0.0, 0.0)])
def test_large_sphere_is_the_half_space_at_points(eta, th, g):
    m = medium(eta, g)
    u = np.array([0.1, 0.5, 1.0, -0.7, 0.3, 0.0])
    v = np.array([0.0, 0.2, 0.0, 0.5, -0.3, 0.8])
    hs = entry_transmittance(th, eta) * ssm.first_order_exitance(m, u, v, th)
    dev4 = sss.sphere_single_exitance(m, Sphere(1e4), u, v, th) / hs - 1.0
    dev5 = sss.sphere_single_exitance(m, Sphere(1e5), u, v, th) / hs - 1.0
    # within 1e-3 but on the backward side at 45° with η = 1.3 (1.5e-3 at (-0.7, 0.5): exits near
    # the critical angle, where the normal's tilt of ρ/R moves T21 ~ sqrt(μ - μc) most) ...
    assert np.max(np.abs(dev4)) < 2e-3
    # ... and that is curvature, not error: it falls as 1/R
    np.testing.assert_allclose(dev4, 10.0 * dev5, rtol=0.05, atol=1e-7)


def test_large_sphere_is_the_half_space_on_strip_bins():
    from profiles.bin_average import bin_averages

    m, th = medium(1.3, 0.5), 45.0
    edges, width = np.linspace(-2.0, 2.0, 9), 0.5
    t12 = entry_transmittance(th, m.eta)
    hs = bin_averages(lambda x, y: t12 * ssm.first_order_exitance(m, x, y, th), edges, 0.5 * width, rtol=1e-5).values
    dev = {r: sss.sphere_strip_averages(m, Sphere(r), edges, width, th, rtol=1e-6) / hs - 1.0 for r in (1e4, 1e5)}
    assert np.max(np.abs(dev[1e4][3:])) < 1e-3  # the forward bins, and the backward one at u in [-0.5, 0]
    # the backward bins' larger deviation (5.6e-3 at u in [-2, -1.5], 1.1e-3 at [-1, -0.5]) is curvature: it falls as 1/R
    np.testing.assert_allclose(dev[1e4], 10.0 * dev[1e5], rtol=0.1, atol=2e-5)


def test_large_sphere_total_is_the_half_space_total():
    m, th = medium(1.3, 0.5), 45.0
    hs = entry_transmittance(th, m.eta) * ssm.first_order_total(m, th)
    assert abs(sss.sphere_single_total(m, Sphere(1e4), th) / hs - 1.0) < 3e-4


# ---- totals -----------------------------------------------------------------------------------------------------

def escape_matched_isotropic(m, radius, theta_i):
    """η = 1, g = 0: ∫_0^L σs e^{-σt t} P(b(t)) dt, P(b) the escape probability of isotropic
    emission at distance b from the centre as an integral over the sphere's surface."""
    st, length = m.sigma_t, 2.0 * radius * math.cos(math.radians(theta_i))
    s, c = math.sin(math.radians(theta_i)), math.cos(math.radians(theta_i))

    def escape(b):
        def f(th):
            d2 = radius ** 2 + b ** 2 - 2.0 * radius * b * math.cos(th)
            d = math.sqrt(d2)
            return (2.0 * math.pi * radius ** 2 * math.sin(th) * math.exp(-st * d) * (radius - b * math.cos(th)) / d
                    / (4.0 * math.pi * d2))
        return integrate.quad(f, 0.0, math.pi, epsrel=1e-11, limit=200)[0]

    g = lambda t: m.sigma_s * math.exp(-st * t) * escape(math.hypot(t * s, radius - t * c))  # noqa: E731
    return integrate.quad(g, 0.0, length, epsrel=1e-10, limit=200)[0]


@pytest.mark.parametrize("radius, th", [(1.0, 0.0), (4.0, 45.0)])
def test_total_matched_isotropic_against_surface_integral(radius, th):
    m = medium(1.0, 0.0)
    assert abs(sss.sphere_single_total(m, Sphere(radius), th) / escape_matched_isotropic(m, radius, th) - 1) < 1e-8


@pytest.mark.parametrize("eta, tol", [(1.0, 2e-4), (1.3, 1e-3)])
def test_total_is_the_sum_of_the_map_over_the_whole_sphere(eta, tol):
    m, sph, th = medium(eta, 0.5), Sphere(1.0), 45.0
    e = np.linspace(-math.pi, math.pi, 7)
    cells = sss.sphere_map_averages(m, sph, e, e, th, per_area=False, rtol=1e-5)
    assert abs(cells.sum() / sss.sphere_single_total(m, sph, th) - 1.0) < tol


def test_no_scattering_no_exitance():
    m = Medium(sigma_s=0.0, sigma_a=1.0, eta=1.3)
    assert sss.sphere_single_total(m, Sphere(2.0), 30.0) == 0.0
    assert np.all(sss.sphere_single_exitance(m, Sphere(2.0), [0.5, 1.0], 0.0, 30.0) == 0.0)


def test_model_dispatch_on_a_sphere():
    m, sph = medium(1.3, 0.0), Sphere(2.0)
    u = np.array([0.5, 1.5])
    np.testing.assert_array_equal(ssm.MODEL.exitance(m, u, 0.0, 30.0, geometry=sph),
                                  sss.sphere_single_exitance(m, sph, u, 0.0, 30.0))
    assert ssm.MODEL.total_on(m, 30.0, geometry=sph) == sss.sphere_single_total(m, sph, 30.0)


def test_bad_input():
    with pytest.raises(ValueError, match="theta_i"):
        sss.sphere_single_total(medium(1.3, 0.0), Sphere(1.0), 95.0)
    with pytest.raises(ValueError, match="u_edges"):
        sss.sphere_strip_averages(medium(1.3, 0.0), Sphere(1.0), [1.0, 0.0], 0.5)
