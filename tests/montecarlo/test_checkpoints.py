"""Weight-window checkpoints along a flight (montecarlo.variance.windows, "Checkpoints along a
flight"): a flight longer than the step stops there and meets its window; variances change,
expected values do not."""

import math

import numpy as np
import pytest
from numba import njit

from bssrdf_ref import Medium
from bssrdf_ref.models.exact_halfspace import plane_albedo
from montecarlo import PlaneNEE, PlaneStrip, TallySpec, simulate
from montecarlo.rng import batch_states
from montecarlo.variance import AdjointWindows, DwivediWalk, PilotWindows, Splitting, WeightWindows
from montecarlo.variance.dwivedi import dwivedi_flight, dwivedi_survival
from montecarlo.variance.eigenvalue import dwivedi_nu, medium_nu
from montecarlo.variance.adjoint import FAR_STEP
from montecarlo.variance.windows import CHECKPOINT, V_CHECKPOINT

X = (-8.25, 8.25, 33)
NEE = TallySpec(plane_nee=PlaneNEE(X))


def _windows():
    return AdjointWindows(checkpoint=None).windows(Medium(1.0, 0.3), NEE, 0.0)


def test_windows_validate_serialize_and_pack_the_step():
    ww = _windows()
    assert ww.checkpoint_step is None and "checkpoint_step" not in ww.to_dict()  # stored windows keep their digest
    assert ww.vector()[V_CHECKPOINT] == 0.0
    stepped = WeightWindows(ww.mesh, ww.lower_bounds, upper_bounds=ww.upper_bounds, max_split=ww.max_split,
                            max_tracks=ww.max_tracks, checkpoint_step=1.5)
    back = WeightWindows.from_dict(stepped.to_dict())
    assert back == stepped and back.checkpoint_step == 1.5 and back.vector()[V_CHECKPOINT] == 1.5
    assert stepped.digest() != ww.digest() and not stepped.close_to(ww)
    for bad in (0, -1.0, math.nan, math.inf, True, "1"):
        with pytest.raises(ValueError, match="checkpoint_step"):
            WeightWindows(ww.mesh, ww.lower_bounds, upper_bound_ratio=4.0, checkpoint_step=bad)


def test_techniques_give_the_step_in_importance_lengths():
    """The step is ``checkpoint`` x ν0(α') σt/σt' mean free paths: one e-fold of the far-field
    importance (1.0444 mean free paths at α = 0.5, g = 0), recorded only when set."""
    m = Medium(1.0, 1.0)
    assert medium_nu(m) == pytest.approx(dwivedi_nu(0.5))
    assert AdjointWindows(far_step=None).resolve(m, NEE)["checkpoint_step"] == pytest.approx(CHECKPOINT * 1.0444,
                                                                                              abs=1e-4)
    assert AdjointWindows(checkpoint=2.0, far_step=None).windows(m, NEE, 0.0).checkpoint_step == pytest.approx(
        2 * 1.0444, abs=1e-4)
    assert "checkpoint_step" not in AdjointWindows(checkpoint=None).resolve(m, NEE)
    g = Medium(1.0, 0.1, g=0.5)  # similarity: ν0(α') σt / σt'
    assert PilotWindows().resolve(g, NEE)["checkpoint_step"] == pytest.approx(dwivedi_nu(0.5 / 0.6) * 1.1 / 0.6)
    assert DwivediWalk().windows(g, NEE, 30.0).checkpoint_step == pytest.approx(min(medium_nu(g), FAR_STEP))
    assert "checkpoint_step" not in DwivediWalk(window_method="splitting", axis="surface").resolve(m, NEE)
    with pytest.raises(ValueError, match="checkpoint needs window_method 'adjoint'"):
        DwivediWalk(window_method="splitting", axis="surface", checkpoint=0.5).resolve(m, NEE)
    for bad in (0.0, -1.0, math.nan, "1"):
        with pytest.raises(ValueError, match="checkpoint"):
            AdjointWindows(checkpoint=bad).resolve(m, NEE)


def test_a_tally_reaching_beyond_one_importance_length_takes_the_far_step():
    """At α' = 0.99 one importance length is 5.8 mean free paths: a plane tally reaching 8.25 of
    them gets checkpoints every FAR_STEP, one reaching 4.25 keeps ν; so does a tally at α = 0.5
    (ν = 1.04) when FAR_STEP is longer than ν, and the pilot windows' prior, which has no far step."""
    m = Medium(1.0, 0.01)  # mean free path 1/1.01
    nu = medium_nu(m)
    assert 5.7 < nu < 5.9 and FAR_STEP < nu
    near = TallySpec(plane_nee=PlaneNEE((-4.25, 4.25, 17)))
    assert AdjointWindows().resolve(m, NEE)["checkpoint_step"] == FAR_STEP
    assert AdjointWindows().windows(m, NEE, 45.0).checkpoint_step == FAR_STEP
    assert AdjointWindows().resolve(m, near)["checkpoint_step"] == pytest.approx(nu)
    assert AdjointWindows(far_step=None).resolve(m, NEE)["checkpoint_step"] == pytest.approx(nu)
    assert AdjointWindows(far_step=0.5).resolve(m, NEE)["checkpoint_step"] == 0.5
    assert AdjointWindows(far_step=9.0).resolve(m, NEE)["checkpoint_step"] == pytest.approx(nu)  # never longer
    assert PilotWindows().resolve(m, NEE)["checkpoint_step"] == pytest.approx(nu)
    assert FAR_STEP > 1.0444
    assert AdjointWindows().resolve(Medium(1.0, 1.0), NEE)["checkpoint_step"] == pytest.approx(1.0444, abs=1e-4)
    assert "checkpoint_step" not in AdjointWindows(checkpoint=None).resolve(m, NEE)
    for bad in (0.0, -1.0, math.nan, math.inf, True, "1"):
        with pytest.raises(ValueError, match="adjoint far_step"):
            AdjointWindows(far_step=bad).resolve(m, NEE)


@njit  # not cached: numba would not see a change in the dwivedi module it calls
def _past(t, cos_a, nu, p, sigma_t, rng, n):
    """Weighted indicator of a mixture flight (away from the surface) going past ``t``."""
    out = np.zeros(n)
    for i in range(n):
        s, _ = dwivedi_flight(-1.0, -0.5, cos_a, nu, p, sigma_t, rng)
        if s > t:
            out[i] = dwivedi_survival(cos_a, nu, p, sigma_t, t)
    return out


@pytest.mark.parametrize("t, cos_a, nu", [(1.0, 0.9, 1.0444), (0.5, -0.7, 1.0444), (3.0, 0.99, 1.001),
                                          (2.0, 0.3, 5.0)])
def test_survival_factor_is_unbiased(t, cos_a, nu):
    """A flight drawn from the mixture that went past ``t``, weighted by the survival factor, has the
    analog probability e^(-σt t) of getting there: 400000 draws, |z| < 4.5 with the draws' own
    standard error (false-failure rate 7e-6 per case)."""
    sigma_t = 1.5
    w = _past(t, cos_a, nu, 0.4, sigma_t, batch_states(5, 1)[0, :4].copy(), 400_000)
    assert np.all(w <= 1.0 / 0.6 + 1e-12)
    z = (w.mean() - math.exp(-sigma_t * t)) / (w.std(ddof=1) / math.sqrt(w.size))
    assert abs(z) < 4.5, (w.mean(), math.exp(-sigma_t * t))


@pytest.mark.parametrize("variance", [AdjointWindows(checkpoint=0.25), DwivediWalk(checkpoint=0.25),
                                      AdjointWindows(checkpoint=None)])
def test_total_is_the_exact_plane_albedo(variance):
    """α = 0.5, 45°: Chandrasekhar's plane albedo with checkpoints every quarter importance length
    (several per flight), and without any; |z| < 4 (false-failure rate 6e-5 per case). Weight is
    booked: escaped + absorbed = 1 - specular. Checkpoints split: more tracks than without."""
    m = Medium(1.0, 1.0)
    res = simulate(m, 45.0, 64_000, 11, tallies=NEE, progress=False, variance=variance)
    t, se = res.total()
    exact = float(plane_albedo(m.albedo, math.cos(math.radians(45.0))))
    assert abs(t - exact) < 4 * se, (t, se, exact)
    e = res.energy()
    assert e["escaped"][0] + e["absorbed"][0] == pytest.approx(1.0 - e["specular"][0], abs=1e-9)
    if variance.checkpoint is not None:
        off = simulate(m, 45.0, 64_000, 11, tallies=NEE, progress=False,
                       variance=type(variance)(checkpoint=None))
        assert res.stats["tracks"] > 1.2 * off.stats["tracks"]


def test_lateral_splitting_on_a_plane_meets_its_window_along_flights_and_keeps_the_exact_total():
    """Lateral splitting's plane windows have flight checkpoints every CHECKPOINT mean free paths
    (issue 30: without them the σa = 1 panel's far bins read 15-50% low, benchmarks/heavy_tail.md,
    "Bins that read low"). α = 0.5, 45°: the total is Chandrasekhar's plane albedo, |z| < 4
    (false-failure rate 6e-5), and weight is booked."""
    m = Medium(1.0, 1.0)
    assert Splitting().windows(m, NEE, 45.0).checkpoint_step == CHECKPOINT
    res = simulate(m, 45.0, 64_000, 11, tallies=NEE, progress=False, variance="splitting")
    t, se = res.total()
    exact = float(plane_albedo(m.albedo, math.cos(math.radians(45.0))))
    assert abs(t - exact) < 4 * se, (t, se, exact)
    e = res.energy()
    assert e["escaped"][0] + e["absorbed"][0] == pytest.approx(1.0 - e["specular"][0], abs=1e-9)


@pytest.mark.parametrize("medium, theta, grid, variance", [
    (Medium(0.7, 0.3), 45.0, (-4.25, 4.25, 17), DwivediWalk(checkpoint=0.25)),
    (Medium(0.3, 0.7, eta=1.5), 80.0, (-2.125, 2.125, 17), AdjointWindows(checkpoint=0.25)),
])
def test_bins_agree_with_the_analog_estimator(medium, theta, grid, variance, same_profile):
    """The strip tally with checkpoints every quarter importance length against the analog run, at
    α' = 0.7 oblique and α' = 0.3 grazing with η = 1.5 (Fresnel-reflected flights are checked too):
    chi-square over the bins both resolve between its 0.001 and 0.999 quantiles (false-failure
    rate 2e-3), totals within 4 combined standard errors (6e-5)."""
    spec = TallySpec(plane_strip=PlaneStrip(grid, width=0.25))
    a = simulate(medium, theta, 1_000_000, 3, tallies=spec, progress=False)
    b = simulate(medium, theta, 200_000, 4, tallies=spec, progress=False, variance=variance)
    same_profile(a, b, min_dof=10)


def test_a_record_matches_across_the_last_bits_of_its_derived_parameters():
    """The Dwivedi ν and the checkpoint step come from math.log and a root finder: a stored record
    whose step differs by 4 ulp (another libm) still matches, one that differs by 1e-6 does not."""
    from montecarlo import variance

    m = Medium(0.7, 0.3)
    cfg = DwivediWalk()
    rec = variance.record(cfg, m, NEE, 45.0)
    assert variance.record_matches(cfg, m, NEE, 45.0, rec)
    for k, scale in (("checkpoint_step", 1 + 4e-16), ("nu", 1 + 4e-16)):
        assert rec[k] * scale != rec[k]
        assert variance.record_matches(cfg, m, NEE, 45.0, {**rec, k: rec[k] * scale}), k
    for k in ("checkpoint_step", "nu"):
        assert not variance.record_matches(cfg, m, NEE, 45.0, {**rec, k: rec[k] * (1 + 1e-6)}), k
    assert not variance.record_matches(DwivediWalk(checkpoint=None), m, NEE, 45.0, rec)
