"""Unit checks of the transport pieces: Fresnel, HG sampling, the random stream, the solid-angle sampler.

Statistical checks are z-tests with |z| < 4 (false-failure rate 6.3e-5 each; fixed seeds).
"""

import math

import numpy as np
import pytest
from numba import njit

from bssrdf_ref.fresnel import fresnel_reflectance
from montecarlo.phase import hg_phase, sample_hg_cos, spin
from montecarlo.rng import batch_states, next_u64, uniform
from montecarlo.tallies import fresnel_unpolarized, spherical_rectangle


# ---- Fresnel ------------------------------------------------------------------------------
@pytest.mark.parametrize("eta", [1.0, 1.3, 1.4, 1.5, 1 / 1.3, 1 / 1.5, 2.5])
def test_fresnel_matches_analytic(eta):
    """The kernels' scalar Fresnel equals bssrdf_ref.fresnel.fresnel_reflectance (incl. TIR) to 1e-12
    (rounding differs only just below the critical angle, where the formula is ill-conditioned)."""
    cos = np.concatenate([np.linspace(0.0, 1.0, 2001), [1e-12, 0.5 * (1 - 1e-9)]])
    mine = np.array([fresnel_unpolarized(c, eta) for c in cos])
    ref = np.asarray(fresnel_reflectance(cos, eta))
    np.testing.assert_allclose(mine, ref, rtol=0, atol=1e-12)


def test_fresnel_total_internal_reflection():
    eta_out = 1 / 1.5
    crit = math.sqrt(1 - eta_out**2)  # cos of the critical angle
    assert fresnel_unpolarized(crit * 0.999, eta_out) == 1.0
    assert fresnel_unpolarized(crit * 1.001, eta_out) < 1.0


# ---- HG sampling --------------------------------------------------------------------------
@njit
def _hg_moments(g, n, seed_state):
    s1 = 0.0
    s2 = 0.0
    for _ in range(n):
        c = sample_hg_cos(g, seed_state)
        s1 += c
        s2 += c * c
    return s1 / n, s2 / n


@pytest.mark.parametrize("g", [0.0, 0.5, 0.9, -0.7])
def test_hg_mean_cosine(g):
    """Sample mean of cos = g (z-test), and <cos^2> = (1 + 2 g^2)/3 (the HG second moment)."""
    n = 400_000
    st = batch_states(3, 1)[0, :4].copy()
    m1, m2 = _hg_moments(g, n, st)
    var = m2 - m1 * m1
    assert abs(m1 - g) < 4 * math.sqrt(var / n)
    m2_ref = (1 + 2 * g * g) / 3
    assert abs(m2 - m2_ref) < 0.01


def test_hg_isotropic_is_exact_uniform():
    """g = 0 samples cos = 2u - 1 exactly (no HG formula): the same stream gives 2u - 1."""
    a = batch_states(9, 1)[0, :4].copy()
    b = a.copy()
    for _ in range(100):
        assert sample_hg_cos(0.0, a) == 2.0 * uniform(b) - 1.0


@njit
def _spin_many(g, n, st):
    ux, uy, uz = 0.0, 0.0, -1.0
    worst = 0.0
    mean_cos = 0.0
    for _ in range(n):
        nx, ny, nz = spin(ux, uy, uz, g, st)
        mean_cos += nx * ux + ny * uy + nz * uz
        worst = max(worst, abs(nx * nx + ny * ny + nz * nz - 1.0))
        ux, uy, uz = nx, ny, nz
    return worst, mean_cos / n


def test_spin_keeps_unit_length_and_mean_cosine():
    st = batch_states(4, 1)[0, :4].copy()
    worst, mc = _spin_many(0.8, 200_000, st)
    assert worst < 1e-9
    assert abs(mc - 0.8) < 0.005


def test_hg_phase_normalised():
    for g in (0.0, 0.3, 0.9):
        c = np.linspace(-1, 1, 200_001)
        p = np.array([hg_phase(x, g) for x in c[::50]])
        integral = 2 * math.pi * np.trapezoid(p, c[::50])
        assert integral == pytest.approx(1.0, rel=1e-3)


# ---- random stream --------------------------------------------------------------------------
def _xoshiro_py(s, n):
    """Reference xoshiro256** in pure Python (Blackman & Vigna), for comparison."""
    M = (1 << 64) - 1
    s = [int(v) for v in s]
    rotl = lambda x, k: ((x << k) | (x >> (64 - k))) & M  # noqa: E731
    out = []
    for _ in range(n):
        out.append((rotl((s[1] * 5) & M, 7) * 9) & M)
        t = (s[1] << 17) & M
        s[2] ^= s[0]
        s[3] ^= s[1]
        s[1] ^= s[2]
        s[0] ^= s[3]
        s[2] ^= t
        s[3] = rotl(s[3], 45)
    return out


def test_xoshiro_matches_reference():
    st = np.array([1, 2, 3, 4], dtype=np.uint64)
    ref = _xoshiro_py([1, 2, 3, 4], 50)
    assert ref[0] == 11520 and ref[1] == 0  # the published first outputs for state {1, 2, 3, 4}
    got = [int(next_u64(st)) for _ in range(50)]
    assert got == ref
    st = batch_states(12345, 3)[2, 4:].copy()
    ref = _xoshiro_py(st, 20)
    assert [int(next_u64(st)) for _ in range(20)] == ref


def test_batch_states_distinct_and_reproducible():
    a = batch_states(7, 64)
    assert np.array_equal(a, batch_states(7, 64))
    assert len({tuple(r) for r in a[:, :4]} | {tuple(r) for r in a[:, 4:]}) == 128
    assert not np.array_equal(a, batch_states(8, 64))
    with pytest.raises(ValueError, match="seed"):
        batch_states(-1, 4)


# ---- spherical rectangle sampling (next-event estimator) --------------------------------------
def _solid_angle_quadrature(px, py, depth, x0, x1, y0, y1, n=801):
    xs = np.linspace(x0, x1, n)
    ys = np.linspace(y0, y1, n)
    X, Y = np.meshgrid(xs, ys, indexing="ij")
    r2 = (X - px) ** 2 + (Y - py) ** 2 + depth**2
    f = depth / r2**1.5
    return np.trapezoid(np.trapezoid(f, ys, axis=1), xs)


@pytest.mark.parametrize("geom", [(0.1, 0.05, 0.3), (0.0, 0.0, 0.02), (2.0, -1.0, 0.7), (0.25, 0.25, 1e-3)])
def test_spherical_rectangle_solid_angle_and_uniformity(geom):
    """S equals the quadrature of d/R^3 over the rectangle; samples are uniform in solid angle:
    the mean of (S / |B|) * f(Q) equals the area average of f(Q) d / R^3 (z-test) for a smooth f."""
    px, py, depth = geom
    x0, x1, y0, y1 = 0.0, 0.5, -0.25, 0.25
    S, _, _ = spherical_rectangle(px, py, depth, x0, x1, y0, y1, 0.5, 0.5)
    if depth >= 0.01:
        assert S == pytest.approx(_solid_angle_quadrature(px, py, depth, x0, x1, y0, y1), rel=2e-3)
    assert 0 < S < 2 * math.pi
    rng = np.random.default_rng(1)
    n = 40_000
    u, v = rng.random(n), rng.random(n)
    q = np.array([spherical_rectangle(px, py, depth, x0, x1, y0, y1, a, b)[1:] for a, b in zip(u, v)])
    assert np.all((q[:, 0] >= x0 - 1e-12) & (q[:, 0] <= x1 + 1e-12) & (q[:, 1] >= y0 - 1e-12) & (q[:, 1] <= y1 + 1e-12))
    f = lambda x, y: np.exp(-((x - 0.2) ** 2) - 2 * y)  # noqa: E731  any smooth weight
    est = S * f(q[:, 0], q[:, 1])
    # reference: ∫ f dΩ = ∫ f d/R^3 dA by fine quadrature (well resolved for depth >= 0.01)
    if depth >= 0.01:
        xs = np.linspace(x0, x1, 1201)
        ys = np.linspace(y0, y1, 1201)
        X, Y = np.meshgrid(xs, ys, indexing="ij")
        g = f(X, Y) * depth / ((X - px) ** 2 + (Y - py) ** 2 + depth**2) ** 1.5
        ref = np.trapezoid(np.trapezoid(g, ys, axis=1), xs)
        assert abs(est.mean() - ref) < 4 * est.std() / math.sqrt(n) + 2e-3 * ref


def test_spherical_rectangle_is_finite_in_degenerate_places():
    """Vertices just below edges and corners, very shallow or deep: S in (0, 2 pi], points inside."""
    rng = np.random.default_rng(5)
    x0, x1, y0, y1 = 0.0, 0.5, -0.25, 0.25
    pts = [(x0, y0), (x1, y1), (x0, 0.0), (0.25, y1), (0.25, 0.0), (-1e-9, 0.0), (0.5 + 1e-12, 0.25)]
    for px, py in pts:
        for depth in (1e-12, 1e-6, 1e-3, 0.1, 10.0, 1e3):
            for _ in range(20):
                S, qx, qy = spherical_rectangle(px, py, depth, x0, x1, y0, y1, rng.random(), rng.random())
                assert math.isfinite(S) and 0 < S <= 2 * math.pi + 1e-9, (px, py, depth, S)
                assert x0 - 1e-9 <= qx <= x1 + 1e-9 and y0 - 1e-9 <= qy <= y1 + 1e-9, (px, py, depth, qx, qy)



def _nee_per_bin_scores(vertex, direction, n_draws, seed=3):
    """Per-bin mean and standard error of nee_per_bin at one vertex (unit weight, sigma_t = 2,
    g = 0, eta = 1) on the bins of the sigma_a = 1 paper panels: [-16.25, 16.25] in 65, width 0.5."""
    from montecarlo.tallies import TG_NEE_TOP, PlaneNEE, TallySpec, nee_per_bin

    layout = TallySpec(plane_nee=PlaneNEE((-16.25, 16.25, 65), 0.5, reach=float("inf"), method="per-bin")).layout()
    tg, off = layout.vector, layout.offsets["plane_nee"]
    st = batch_states(seed, 1, 0)[0, 4:].copy()
    acc = np.zeros((n_draws, layout.size))
    for i in range(n_draws):
        nee_per_bin(*vertex, *direction, 1.0, 0, 2.0, 0.0, 1.0, tg, int(tg[TG_NEE_TOP]), acc[i], st)
    nee = acc[:, off:off + 65]
    return nee.mean(axis=0), nee.std(axis=0) / math.sqrt(n_draws)


def test_nee_per_bin_at_a_vertex_seen_edge_on():
    """The first vertex of a 45-degree photon after a flight of 3.6e-10 (depth 2.6e-10) sees the
    bin [-0.75, -0.25] nearly edge-on; the spherical-rectangle sampler once divided by zero there.
    The scores are finite, and that bin's mean equals (1 / |B|) int_B exp(-2 R) d / (4 pi R^3) dA
    by quadrature (z-test, |z| < 4: false-failure rate 6.3e-5)."""
    d = 2.572484625401565e-10
    mean, se = _nee_per_bin_scores((d, 0.0, -d), (math.sqrt(0.5), 0.0, -math.sqrt(0.5)), 4000)
    assert np.all(np.isfinite(mean)) and mean[32] > 0
    xs = np.linspace(-0.75, -0.25, 801)
    ys = np.linspace(-0.25, 0.25, 801)
    X, Y = np.meshgrid(xs, ys, indexing="ij")
    R = np.sqrt((X - d) ** 2 + Y**2 + d**2)
    ref = np.trapezoid(np.trapezoid(np.exp(-2 * R) * d / (4 * math.pi * R**3), ys, axis=1), xs) / 0.25
    assert abs(mean[31] - ref) < 4 * se[31], (mean[31], ref, se[31])
