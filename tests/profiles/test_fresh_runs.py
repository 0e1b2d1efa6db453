"""A fresh, short trace with the current kernel agrees with the stored reference (issues 4, 18).

The stored catalogue records the kernel hash it was traced with, and loading does not require it
to match; these runs are what catches a kernel that no longer gives the stored numbers. One scene
of every catalogue family (paper, jensen, narasimhan, stress, map, slab, sphere) in the default run
(256,000 photons each), and in the slow run those again at 1,024,000 photons plus a second scene
of each family (the per-bin next-event method, 45 deg, α' -> 1, η = 1.5 at 80 deg, η = 1.3, a
slab's pilot windows, a sphere's splitting). On a slab both faces are held, each on its own bins
and statistic.

Bins. Only bins that both runs resolve well: the stored bin has a relative standard error below
5%, is not flagged heavy-tailed, and the fresh run's relative error, predicted from the stored
one as rel_stored · sqrt(photons_stored / photons_fresh), is below 5% too. The choice uses the
stored run alone: choosing by the fresh run's own error bars would keep the bins whose error
came out small by chance (tests/montecarlo/test_precision.py measures that effect). At most
:data:`MAX_BINS` bins are used, the best resolved.

Correlation. The bins of one run are correlated (a photon's next-event scores and its exit land
in several bins). The fresh run is traced in :data:`BATCHES` batches, whose sums give the full
covariance C_f of its bins (:func:`montecarlo.precision.batch_covariance`); the stored run
keeps only its standard errors, so its covariance is taken as D_s R D_s, R the fresh run's
correlation matrix (the correlation of a mean is that of one photon's scores, whatever the
photon count: the same estimator, the same scene). The statistic is Hotelling's
T² = d' (C_f + D_s R D_s)⁻¹ d, d the difference, held against F(k, B - k) after the scaling of
:func:`tests.conftest.hotelling_p`; counting C_s as known makes the reference conservative.

False-failure rates: 1e-4 for the profile and 1e-4 for the total (z-test, |z| < 3.89) per
scene and face, so about 1.6e-3 for the default run's seven scenes (eight faces) and 3.2e-3 for
the slow run's fourteen (sixteen faces).
"""

import numpy as np
import pytest
from scipy import stats

import profiles
from montecarlo.precision import batch_covariance, batch_means, correlation_of

#: one scene per family for the default run (cheapest well-resolved ones: ~1 s each here)
DEFAULT = ["paper-sa0p01-t45-eta1p3", "jensen-skin1-r-t0", "narasimhan-white-grapefruit-juice-r-t0",
           "stress-ap0p3-t80-eta1", "map-ap0p9-t85-eta1", "slab-ap0p9-tau1-t0-eta1p3",
           "sphere-ap0p9-r2-t0-eta1p3"]
#: a second scene per family for the slow run
EXTRA = ["paper-sa1-t45-eta1", "jensen-marble-g-t45", "narasimhan-whole-milk-b-t0", "stress-ap0p5-t80-eta1p5",
         "map-ap0p95-t45-eta1p3", "slab-ap0p5-tau2-t45-eta1", "sphere-ap0p99-r16-t45-eta1p3"]
BATCHES = 128
MAX_BINS = 32
REL = 0.05
ALPHA = 1e-4  # per scene, for the profile and for the total each


def _well_resolved(ref, photons: int, side: str = "reflect") -> np.ndarray:
    """Indices of the bins compared on ``side``: chosen from the stored run alone (see the module
    docstring)."""
    _, v, e = ref.profile(side=side)
    with np.errstate(divide="ignore", invalid="ignore"):
        rel = np.where(v > 0, e / np.where(v > 0, v, 1.0), np.inf)
    predicted = rel * np.sqrt(ref.result.photons / photons)
    ok = np.flatnonzero((rel < REL) & (predicted < REL) & ~ref.heavy_tail(side=side))
    return np.sort(ok[np.argsort(predicted[ok], kind="stable")][:MAX_BINS])


def _agrees(name, photons, batch_sums, hotelling):
    try:
        ref = profiles.load(name)
    except ValueError as exc:
        pytest.fail(str(exc))
    sc = ref.scene
    sums, n_b = batch_sums(sc.medium, sc.theta_i, photons, sc.seed + 1, sc.tally_spec(), batches=BATCHES,
                           variance=sc.variance, geometry=sc.geometry)
    kernels = f"stored kernel {ref.result.kernel_hash}"
    for side in ref.sides:
        use = _well_resolved(ref, photons, side)
        assert use.size >= 8, (name, side, use.size)
        key = ref.plane_tally if side == "reflect" else f"transmit/{ref.plane_tally}"
        a, cov_f = batch_covariance(sums[f"{key}/all"][:, use], n_b)
        _, b, eb = ref.profile(side=side)
        b, eb = b[use], eb[use]
        sd = np.sqrt(np.diag(cov_f))
        corr = correlation_of(cov_f)
        p = hotelling(a - b, cov_f + corr * np.outer(eb, eb), BATCHES)
        assert p > ALPHA, (name, side, p, use.size, kernels, (a - b) / np.hypot(sd, eb))
    t1, e1 = (float(v) for v in batch_means(sums["total/all"], n_b))
    z = (t1 - ref.total) / np.hypot(e1, ref.total_stderr)
    assert abs(z) < stats.norm.isf(ALPHA / 2), (name, t1, ref.total, z, kernels)


@pytest.mark.parametrize("name", DEFAULT)
def test_fresh_run_agrees_with_the_store(name, batch_sums, hotelling):
    _agrees(name, 256_000, batch_sums, hotelling)


@pytest.mark.slow
@pytest.mark.parametrize("name", DEFAULT + EXTRA)
def test_longer_fresh_run_agrees_with_the_store(name, batch_sums, hotelling):
    _agrees(name, 1_024_000, batch_sums, hotelling)


def test_every_family_is_checked():
    """Each family of the catalogue has a scene in the default run and another in the slow run."""
    families = {n.split("-")[0] for n in profiles.scene_names()}
    assert {n.split("-")[0] for n in DEFAULT} == families == {n.split("-")[0] for n in EXTRA}
