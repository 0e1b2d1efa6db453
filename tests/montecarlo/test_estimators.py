"""The estimators agree with each other within their errors.

* implicit capture + roulette vs analog absorption (the default);
* Fresnel weight splitting vs stochastic reflection (the default) at the boundary;
* next-event estimation (``PlaneNEE``) vs analog scoring of the same rectangles (``PlaneStrip``);
* lateral splitting on vs off.

Totals: z-test on the difference of two independent runs, |z| < 4 (false-failure rate 6.3e-5
each). Profiles: Hotelling's T² of the bin differences over bins whose relative standard errors
are both < 0.3, fail if the survival probability < 1e-4 (false-failure rate 1e-4 each). The
covariance is that of the batch differences (tests/conftest.py): batch b of one independent run
against batch b of the other, or the two tallies of one run batch by batch, so the correlation
between bins (and between two estimators of the same photons) is counted.

Which default is cheapest for a given error is measured in ``benchmarks/bench_tracer.py
--estimators`` and stated in :mod:`montecarlo.simulate`.
"""

import numpy as np
import pytest

from bssrdf_ref import Medium
from montecarlo import PlaneNEE, PlaneStrip, TallySpec, simulate

MEDIUM = Medium(sigma_s=1.0, sigma_a=0.1, g=0.5, eta=1.4)
THETA = 30.0
X = (-6.25, 6.25, 25)


def _z(a, b):
    (va, ea), (vb, eb) = a, b
    return (va - vb) / np.hypot(ea, eb)


def _resolved(a, b):
    """Bins of two ``batch_sums`` tallies (sums, n_b) whose relative standard errors are both < 0.3."""
    from montecarlo.precision import batch_means

    (va, ea), (vb, eb) = batch_means(*a), batch_means(*b)
    return (va > 0) & (vb > 0) & (ea < 0.3 * va) & (eb < 0.3 * vb)


def _profiles_agree(a, b, independent, key, df_min):
    """Hotelling over the resolved bins of two independent runs (``batch_sums`` results)."""
    (sa, na), (sb, nb) = a, b
    p, df = independent(sa[key], na, sb[key], nb, _resolved((sa[key], na), (sb[key], nb)))
    assert df >= df_min and p > 1e-4, (p, df)


@pytest.mark.parametrize("kw", [dict(absorption="implicit"), dict(boundary="split"),
                                dict(absorption="implicit", boundary="split")])
def test_choices_agree_with_default(kw, batch_sums, independent):
    from montecarlo.precision import batch_means

    spec = TallySpec(plane_strip=PlaneStrip(X, 0.5))
    ref, alt = batch_sums(MEDIUM, THETA, 80_000, 1, spec), batch_sums(MEDIUM, THETA, 80_000, 2, spec, **kw)
    for order in ("all", "single", "multiple"):
        assert abs(_z(batch_means(ref[0][f"total/{order}"], ref[1]), batch_means(alt[0][f"total/{order}"], alt[1]))) < 4
    _profiles_agree(ref, alt, independent, "plane_strip/all", 15)


def test_nee_agrees_with_analog_strip(batch_sums, paired):
    """PlaneNEE and PlaneStrip estimate the same rectangles (here in one run, g = 0.5, eta = 1.4).
    The two score the same photons, so they are differenced batch by batch and Hotelling's T²
    counts their correlation and that between bins (tests/conftest.py ``paired``; failing below
    1e-4, false-failure rate 1e-4 per order view)."""
    from montecarlo.precision import batch_means

    spec = TallySpec(plane_strip=PlaneStrip(X, 0.5), plane_nee=PlaneNEE(X, 0.5), orders=2)
    sums, n_b = batch_sums(MEDIUM, THETA, 80_000, 3, spec, batches=128)
    for order, df_min in (("all", 15), ("single", 3), ("order_2", 5), ("order_gt_2", 12)):
        s, n = sums[f"plane_strip/{order}"], sums[f"plane_nee/{order}"]
        (a, ea), (b, eb) = batch_means(s, n_b), batch_means(n, n_b)
        p, df = paired(s, n, n_b, (a > 0) & (b > 0) & (ea < 0.3 * a) & (eb < 0.3 * b))
        assert df >= df_min and p > 1e-4, (order, p, df)
    # NEE is the lower-variance estimator of the two in every bin beyond the first mean free path
    x = 0.5 * (spec.plane_nee.x.edges[1:] + spec.plane_nee.x.edges[:-1])
    far = np.abs(x) > 1
    assert np.all(batch_means(sums["plane_nee/all"], n_b)[1][far] < batch_means(sums["plane_strip/all"], n_b)[1][far])


def test_nee_reach_roulette_unbiased(batch_sums, independent):
    """A short reach (heavy roulette of far bins) changes nothing but the variance."""
    spec_a = TallySpec(plane_nee=PlaneNEE(X, 0.5, reach=2.0))
    spec_b = TallySpec(plane_nee=PlaneNEE(X, 0.5, reach=float("inf")))
    _profiles_agree(batch_sums(MEDIUM, THETA, 40_000, 4, spec_a), batch_sums(MEDIUM, THETA, 40_000, 5, spec_b),
                    independent, "plane_nee/all", 20)


def test_lateral_splitting_unbiased(batch_sums, independent):
    m = Medium(sigma_s=1.0, sigma_a=0.02)
    spec = TallySpec(plane_nee=PlaneNEE((-10.25, 10.25, 41), 0.5))
    a = simulate(m, 45.0, 40_000, seed=6, tallies=spec, progress=False)
    b = simulate(m, 45.0, 10_000, seed=7, tallies=spec, progress=False, splitting=True)
    assert b.stats["tracks"] > b.photons  # it did split
    assert abs(_z(a.total(), b.total())) < 4
    # 41 bins: 128 batches, so that the covariance of up to 41 bins is estimated on enough of them
    _profiles_agree(batch_sums(m, 45.0, 40_000, 6, spec, batches=128),
                    batch_sums(m, 45.0, 10_000, 7, spec, batches=128, splitting=True), independent,
                    "plane_nee/all", 35)
    e = b.energy()
    assert sum(e[k][0] for k in ("escaped", "absorbed", "cut_off", "specular")) == pytest.approx(1.0, abs=1e-12)
    # far bins: splitting gives smaller relative errors per photon
    xa = a.plane_profile()[0]
    far = np.abs(xa) > 8
    rel_a = a.value("plane_nee")[1][far] / a.value("plane_nee")[0][far] * np.sqrt(a.photons)
    rel_b = b.value("plane_nee")[1][far] / b.value("plane_nee")[0][far] * np.sqrt(b.photons)
    assert np.median(rel_b) < np.median(rel_a)
