"""The converged bin average (profiles.bin_average, issue 18): exact on closed-form integrals with a
corner singularity and a thin ridge, honest about its error, loud about NaN and an exhausted
budget, and exact against brute force on the hardest bins of the catalogue."""

import warnings

import numpy as np
import pytest

import profiles
from bssrdf_ref.models import get_model
from profiles.bin_average import NODES, RTOL, SE_FRAC, BinAverageWarning, bin_averages

EDGES = np.array([-1.0, -0.5, 0.0, 0.5, 1.0])
HALF = 0.25


def _mean_inverse_r(a0, a1, b):
    """Mean of 1/sqrt(x² + y²) over [a0, a1] x [0, b] (0 <= a0 < a1), from
    ∫∫_[0,a]x[0,b] dx dy / r = a asinh(b/a) + b asinh(a/b)."""
    def corner(a):
        return 0.0 if a == 0 else a * np.arcsinh(b / a) + b * np.arcsinh(a / b)
    return (corner(a1) - corner(a0)) / ((a1 - a0) * b)


def _mean_ridge(a0, a1, b, k):
    """Mean of 1/sqrt(y² + (k x)²) over [a0, a1] x [0, b]: the inner integral is asinh(b/(k x)),
    and ∫_0^a asinh(c/x) dx = a asinh(c/a) + c asinh(a/c), c = b/k (a pinching ridge, like single
    scattering's along y = 0 at grazing light, whose width is |x| cot θt)."""
    c = b / k
    def prim(a):
        return 0.0 if a == 0 else a * np.arcsinh(c / a) + c * np.arcsinh(a / c)
    return (prim(a1) - prim(a0)) / ((a1 - a0) * b)


def test_polynomials_are_exact_at_once():
    """A bilinear-plus-quadratic function is averaged exactly (to round-off) in one pass."""
    res = bin_averages(lambda x, y: 2.0 + 3.0 * x + x * x + y * y, EDGES, HALF)
    lo, hi = EDGES[:-1], EDGES[1:]
    exact = 2.0 + 1.5 * (hi + lo) + (hi**3 - lo**3) / (3 * (hi - lo)) + HALF**2 / 3
    np.testing.assert_allclose(res.values, exact, rtol=1e-13)
    assert res.converged.all()


def test_corner_singularity_of_the_entry_point():
    """1/r at the entry point (single scattering's r -> 0 behaviour): every bin to its tolerance, and
    the error estimate is not smaller than the true error."""
    res = bin_averages(lambda x, y: 1.0 / np.hypot(x, y), EDGES, HALF)
    exact = np.array([_mean_inverse_r(abs(b), abs(a), HALF) if b <= 0 else _mean_inverse_r(a, b, HALF)
                      for a, b in zip(EDGES[:-1], EDGES[1:])])
    true_err = np.abs(res.values - exact)
    assert np.all(true_err <= RTOL * exact), true_err / exact
    assert np.all(true_err <= res.errors * (1 + 1e-9)), (true_err, res.errors)


@pytest.mark.parametrize("k", [0.087, 0.01])
def test_pinching_ridge_at_grazing_light(k):
    """A ridge along y = 0 whose width k|x| vanishes at the entry point (θt = 85° gives k = 0.087)."""
    edges = np.array([0.0, 0.5, 1.0, 1.5])
    res = bin_averages(lambda x, y: 1.0 / np.hypot(y, k * x), edges, HALF)
    exact = np.array([_mean_ridge(a, b, HALF, k) for a, b in zip(edges[:-1], edges[1:])])
    np.testing.assert_allclose(res.values, exact, rtol=RTOL)
    assert res.converged.all()


def test_tolerance_follows_the_reference_error():
    """A bin whose reference standard error is large is held to 0.2 of it, not to RTOL."""
    f = lambda x, y: 1.0 / np.hypot(x, y)  # noqa: E731
    tight = bin_averages(f, EDGES, HALF)
    loose = bin_averages(f, EDGES, HALF, stderr=np.full(4, 0.5))
    np.testing.assert_allclose(loose.tolerance, SE_FRAC * 0.5)
    assert loose.evaluations < tight.evaluations
    assert np.all(loose.errors <= loose.tolerance)


def test_a_non_finite_function_gives_nan_and_a_warning():
    f = lambda x, y: np.where(x > 0.5, np.nan, 1.0 + 0 * y)  # noqa: E731
    with pytest.warns(BinAverageWarning, match="not finite in 1 of 4 bins"):
        res = bin_averages(f, EDGES, HALF)
    assert np.isnan(res.values[3]) and not res.converged[3]
    np.testing.assert_allclose(res.values[:3], 1.0)


def test_an_exhausted_budget_is_reported():
    """With no refinement allowed the 1/r bins cannot converge: a warning names the first."""
    with pytest.warns(BinAverageWarning, match=r"not converged in \d+ of 4 bins"):
        res = bin_averages(lambda x, y: 1.0 / np.hypot(x, y), EDGES, HALF, max_levels=0)
    assert not res.converged.all()


@pytest.mark.parametrize("kwargs, match", [
    ({"x_edges": [0.0]}, "x_edges"), ({"x_edges": [0.0, 1.0, 0.5]}, "x_edges"),
    ({"x_edges": [0.0, np.nan]}, "x_edges"), ({"half_width": 0.0}, "half_width"),
    ({"rtol": 0.0}, "rtol"), ({"stderr": [1.0, 2.0]}, "stderr"),
])
def test_bad_input_names_the_parameter(kwargs, match):
    args = {"x_edges": [0.0, 1.0], "half_width": 0.25, **kwargs}
    with pytest.raises(ValueError, match=match):
        bin_averages(lambda x, y: x + y, args.pop("x_edges"), args.pop("half_width"), **args)


# -- the hardest bins of the catalogue, against brute force ------------------------------------

def _brute_force(f, x0, x1, half, panels=40, order=12):
    """Composite Gauss-Legendre on panels graded geometrically toward y = 0 (the ridge) and toward
    x = 0 when the bin touches the entry point; 40 x 40 panels of 12 x 12 nodes."""
    def graded(a, b):  # from a (the singular end) to b
        return a + (b - a) * np.concatenate([[0.0], np.geomspace(1e-9, 1.0, panels)])
    if x0 < 0.0 < x1:
        xs = np.concatenate([graded(0.0, x0)[::-1], graded(0.0, x1)[1:]])
    elif x0 == 0.0 or x1 == 0.0:
        xs = graded(0.0, x1) if x0 == 0.0 else graded(0.0, x0)[::-1]
    else:
        xs = np.linspace(x0, x1, panels + 1)
    ys = graded(0.0, half)
    t, w = np.polynomial.legendre.leggauss(order)
    t, w = 0.5 * (t + 1.0), 0.5 * w
    X = (xs[:-1, None] + np.diff(xs)[:, None] * t).ravel()
    WX = (np.diff(xs)[:, None] * w).ravel()
    Y = (ys[:-1, None] + np.diff(ys)[:, None] * t).ravel()
    WY = (np.diff(ys)[:, None] * w).ravel()
    return float(WX @ f(X[:, None], Y[None, :]) @ WY) / ((x1 - x0) * half)


HARD_BINS = [("map-ap0p95-t85-eta1", 0.0), ("map-ap0p95-t85-eta1", 0.5), ("map-ap0p1-t85-eta1", 1.0),
             ("map-ap0p1-t85-eta1p3", 0.0), ("stress-ap0p1-t80-eta1", 0.5)]


@pytest.mark.parametrize("name, x_mfp", HARD_BINS)
def test_hard_bins_against_brute_force(name, x_mfp):
    """Single scattering at grazing light, where the fixed 8 x 4 rule erred by up to 46%: the
    adaptive average agrees with a brute-force graded rule within the bin's own tolerance."""
    ref = profiles.load(name)
    sc, model = ref.scene, get_model("single-scattering")
    res = profiles.model_bin_averages(model, ref)
    k = int(np.argmin(np.abs(ref.x / sc.medium.mean_free_path - x_mfp)))
    f = lambda x, y: model.rd(sc.medium, x, y, sc.theta_i)  # noqa: E731
    brute = _brute_force(f, ref.x_edges[k], ref.x_edges[k + 1], 0.5 * ref.strip_width)
    assert abs(res.values[k] - brute) <= res.tolerance[k], (res.values[k], brute, res.tolerance[k])


# -- the exact case: single scattering against the single-order references ---------------------

def _grazing_scenes():
    cat = profiles.scenes()
    return [n for n in profiles.stored() if cat[n].theta_i >= 80.0]


def _single_scattering_z(name):
    """z = (bin average - reference) / standard error on the bins profiles.compare uses."""
    ref = profiles.load(name)
    curve = profiles.model_curve(get_model("single-scattering"), ref)
    _, rd, se = ref.profile("single")
    use = np.isfinite(profiles.compare(curve, ref, order="single").rel_error)
    return (curve[use] - rd[use]) / se[use]


def test_single_scattering_is_exact_against_the_single_order_references():
    """The metric's own check (issue 18): on the 20 scenes at θi >= 80° (the grazing stress set and
    the 85° stability-map scenes, η = 1 and 1.3), single scattering against the tracer's order-1
    tally. With honest error bars z ~ N(0, 1) per bin, so:

    - pooled chi-square/dof <= 1.5 over the ~310 bins (the issue's bound; the 99.9% quantile of
      chi-square/dof at 300 dof is 1.27, so this fails falsely with probability < 1e-9);
    - each scene's chi-square has p > 1e-4 (20 scenes: false failure 2e-3);
    - no bin beyond |z| = 5 (two-sided 5.7e-7 a bin, 2e-4 over the bins).
    The fixed 8 x 4 rule gave chi-square/dof up to 116,093 and z down to -1,803 here.
    """
    from scipy import stats

    names = _grazing_scenes()
    assert len(names) >= 20
    zs = {n: _single_scattering_z(n) for n in names}
    allz = np.concatenate(list(zs.values()))
    assert np.all(np.isfinite(allz))
    pooled = float(np.mean(allz**2))
    assert pooled <= 1.5, pooled
    for n, z in zs.items():
        assert z.size > 0, n
        p = stats.chi2.sf(float(np.sum(z**2)), df=z.size)
        assert p > 1e-4, (n, float(np.sum(z**2)), z.size)
        assert np.max(np.abs(z)) <= 5.0, (n, np.round(z, 1))


def test_the_old_fixed_rule_fails_the_same_check():
    """The check has power: the 8 x 4 Gauss-Legendre rule that preceded the adaptive one fails it
    on the 85° map scene of α' = 0.95 (z = -204 at x = 0.5 mfp)."""
    ref = profiles.load("map-ap0p95-t85-eta1")
    sc, model = ref.scene, get_model("single-scattering")
    tx, wx = np.polynomial.legendre.leggauss(8)
    ty, wy = np.polynomial.legendre.leggauss(4)
    e = ref.x_edges
    xs = e[:-1, None] + 0.5 * (e[1:] - e[:-1])[:, None] * (tx + 1.0)
    ys = 0.5 * ref.strip_width * ty
    old = np.einsum("bij,i,j->b", model.rd(sc.medium, xs[:, :, None], ys[None, None, :], sc.theta_i), wx, wy) / 4
    _, rd, se = ref.profile("single")
    use = np.isfinite(profiles.compare(old, ref, order="single").rel_error)
    assert np.max(np.abs((old[use] - rd[use]) / se[use])) > 5.0


def test_every_model_converges_on_a_grazing_scene():
    """No built-in model leaves a bin unconverged (which would warn) on the hardest scene."""
    from bssrdf_ref.models import DomainWarning, all_models

    ref = profiles.load("stress-ap0p1-t80-eta1p5")
    for m in all_models():
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", DomainWarning)
            warnings.simplefilter("error", BinAverageWarning)
            res = profiles.model_bin_averages(m, ref)
        assert res.converged.all(), m.name
        assert res.evaluations >= ref.x.size * 5 * NODES**2
