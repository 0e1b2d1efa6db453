"""Stability where methods fail (issue 4): property-based tests over the valid parameter space.

Every registered model, for any valid medium, angle and surface point: finite (no NaN, no inf),
non-negative (no model here produces negative values: the directional dipole clamps with
max(0, .) as published, see its tests for where), and continuous in the limits r -> 0,
θi -> 90°, η -> 1, α' -> 0 and α' -> 1.
"""

import math
import warnings

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from bssrdf_ref import Medium
from bssrdf_ref.integrate import plane_integral
from bssrdf_ref.models import DomainWarning, all_models, get_model, model_names

MODELS = model_names()

#: published models whose plane integral exceeds 1 for some media (measured, see
#: docs/exact-totals.md); recorded as the published models' own behaviour, never patched away
KNOWN_EXCESS = {"directional-dipole", "photon-beam-diffusion"}


@pytest.fixture(autouse=True)
def _quiet_domain_warnings():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DomainWarning)
        yield


media = st.builds(
    lambda ss_red, alpha_red, g, eta: Medium(sigma_s=ss_red / (1 - g), sigma_a=ss_red * (1 / alpha_red - 1), g=g, eta=eta),
    st.floats(1e-3, 1e3), st.floats(1e-3, 1.0), st.floats(-0.9, 0.95), st.floats(1.0, 2.0),
)
angles = st.floats(0.0, 89.9)
offsets = st.lists(st.floats(-60.0, 60.0), min_size=2, max_size=2)


@pytest.mark.parametrize("name", MODELS)
@settings(max_examples=60, deadline=None)
@given(medium=media, theta=angles, xy=offsets)
def test_finite_and_non_negative_everywhere(name, medium, theta, xy):
    model = get_model(name)
    # points spread over the medium's own scales: near the entry point and far out
    scale = medium.mean_free_path
    x = np.array([xy[0], xy[0] * 1e-6, 0.0, xy[0] * 30]) * scale
    y = np.array([xy[1], xy[1] * 1e-6, 0.0, -xy[1] * 30]) * scale
    rd = model.rd(medium, x, y, theta)
    assert np.all(np.isfinite(rd)), rd
    assert np.all(rd >= 0.0), rd


@pytest.mark.parametrize("name", MODELS)
def test_no_absorption_is_finite(name):
    """σa = 0 (α' = 1, σtr = 0): every model stays finite, and positive out to r = 30 (beyond, single
    scattering underflows as e^{-σt r})."""
    r = np.geomspace(1e-6, 1e3, 40)
    rd = get_model(name).rd(Medium(1.0, 0.0, 0.0, 1.3), r, 0.0, 30.0)
    assert np.all(np.isfinite(rd)) and np.all(rd >= 0) and np.all(rd[r <= 30] > 0)


@pytest.mark.parametrize("name", MODELS)
def test_continuity_as_absorption_vanishes(name):
    """α' -> 1: Rd at σa = 1e-12 equals Rd at σa = 0 to 1e-4 (no branch switch at σa = 0)."""
    model, x = get_model(name), np.array([0.3, 1.0, 3.0, 10.0])
    a, b = model.rd(Medium(1.0, 1e-12), x, 0.0, 20.0), model.rd(Medium(1.0, 0.0), x, 0.0, 20.0)
    np.testing.assert_allclose(a, b, rtol=1e-4)


@pytest.mark.parametrize("name", sorted(set(MODELS) - {"directional-dipole"}))
def test_continuity_as_scattering_vanishes(name):
    """α' -> 0: Rd -> 0 smoothly (σs = 1e-9 gives ~1e-9 of the σs = 1e-3 value or less)."""
    model, x = get_model(name), np.array([0.3, 1.0, 3.0])
    tiny = model.rd(Medium(1e-9, 1.0), x, 0.0, 0.0)
    small = model.rd(Medium(1e-3, 1.0), x, 0.0, 0.0)
    assert np.all(np.isfinite(tiny)) and np.all(tiny <= small * 1e-5 + 1e-300)
    assert np.all(model.rd(Medium(0.0, 1.0), x, 0.0, 0.0) == 0.0)


def test_directional_dipole_does_not_vanish_without_scattering():
    """As published, S'_d has no α' factor: the ray source emits the whole refracted power however
    little the medium scatters, so Rd tends to a non-zero limit as α' -> 0 (and the model returns 0
    only at σs' = 0 exactly, where d_e is infinite). Recorded as the published model's behaviour."""
    model, x = get_model("directional-dipole"), np.array([0.3, 1.0, 3.0])
    tiny = model.rd(Medium(1e-9, 1.0), x, 0.0, 0.0)
    small = model.rd(Medium(1e-3, 1.0), x, 0.0, 0.0)
    np.testing.assert_allclose(tiny, small, rtol=0.01)
    assert np.all(tiny > 0) and np.all(model.rd(Medium(0.0, 1.0), x, 0.0, 0.0) == 0.0)


@pytest.mark.parametrize("name", MODELS)
def test_continuity_towards_grazing_incidence(name):
    """θi -> 90°: Rd changes smoothly (no jump between neighbouring angles) and goes to 0 with
    T12 for η > 1."""
    model, x = get_model(name), np.array([-2.0, 0.5, 2.0])
    theta = 90.0 - np.geomspace(1.0, 1e-4, 15)
    vals = np.array([model.rd(Medium(1.0, 0.01, 0.0, 1.3), x, 0.0, t) for t in theta])
    assert np.all(np.isfinite(vals))
    lit = vals[0] > 0  # single scattering cannot reach x = -2 at grazing light (exits past TIR)
    assert np.all(vals[-1][lit] < vals[0][lit]) and np.all(vals[:, ~lit] == 0)
    ratios = vals[1:, lit] / vals[:-1, lit]
    assert np.all((ratios > 0.2) & (ratios <= 1.0 + 1e-9)), ratios


# d'Eon's polynomial fits switch branch at η = 1 (2C1: 0.0002 below, 0.0043 just above; 3C2 too),
# so models built on them jump by up to ~1% there; the exact-moment models are continuous.
ETA_JUMP = {"better-dipole": 0.012, "quantized-diffusion": 0.012, "photon-beam-diffusion": 0.012,
            "directional-dipole": 0.012}


@pytest.mark.parametrize("name", MODELS)
def test_continuity_as_eta_goes_to_one(name):
    model, x = get_model(name), np.array([0.5, 2.0, 8.0])
    at_one = model.rd(Medium(1.0, 0.01, 0.0, 1.0), x, 0.0, 30.0)
    for eta in (1.0 + 1e-7, 1.0 - 1e-7):
        near = model.rd(Medium(1.0, 0.01, 0.0, eta), x, 0.0, 30.0)
        np.testing.assert_allclose(near, at_one, rtol=ETA_JUMP.get(name, 1e-4))


#: models with an integrable singularity at the entry point (single scattering ~1/r, Burley ~1/r,
#: PBD ~ln r: its single-scattering term); every other model is finite there
SINGULAR_AT_ENTRY = {"single-scattering", "burley", "photon-beam-diffusion"}


@pytest.mark.parametrize("name", MODELS)
def test_continuity_as_r_goes_to_zero(name):
    """r -> 0: values stay finite; models finite at r = 0 converge to rd(0) (a smooth Rd moves by
    O(r) or O(r²): at r = 1e-8 mean free paths by less than 1e-6 of rd(0), and the distance to
    rd(0) shrinks as r does); models with an integrable singularity grow no faster than 1/r."""
    model, m = get_model(name), Medium(1.0, 0.01, 0.0, 1.3)
    r = np.geomspace(1e-8, 1e-2, 13)
    vals = model.rd(m, r, 0.0, 0.0)
    at0 = float(model.rd(m, 0.0, 0.0, 0.0))
    assert np.all(np.isfinite(vals)) and math.isfinite(at0)
    if name in SINGULAR_AT_ENTRY:
        # integrable: r Rd(r) stays bounded as r -> 0 (it tends to a constant for a 1/r singularity)
        assert np.max(r * vals) <= 1.2 * (r * vals)[-1], r * vals
    else:
        assert at0 > 0
        gap = np.abs(vals / at0 - 1.0)
        assert gap[0] < 1e-6, (gap, at0)
        assert np.all(np.diff(gap) >= -1e-12), gap  # r grows along the array: the gap does not shrink


@pytest.mark.parametrize("name", sorted(set(MODELS) - KNOWN_EXCESS - {"single-scattering"}))
@settings(max_examples=8, deadline=None)
@given(medium=media, theta=st.sampled_from([0.0, 45.0, 80.0]))
def test_totals_do_not_exceed_one(name, medium, theta):
    model = get_model(name)
    total = model.total(medium, theta) if model.has_total else plane_integral(model, medium, theta)
    assert 0.0 <= total <= 1.0 + 1e-9


@pytest.mark.parametrize("name", sorted(KNOWN_EXCESS))
def test_recorded_excess_is_real(name):
    """The recorded excess is the published model's: at α' = 0.999, η = 1 its total exceeds 1."""
    model = get_model(name)
    medium = Medium(0.999, 0.001)
    total = model.total(medium) if model.has_total else plane_integral(model, medium)
    assert total > 1.0


def test_total_internal_reflection_at_entry_gives_no_light():
    """η < 1 past the critical angle: the beam is totally reflected, Rd = 0 for every model."""
    m = Medium(1.0, 0.1, 0.0, 0.8)
    for model in all_models():
        assert np.all(model.rd(m, [0.5, 1.0, 2.0], 0.0, 70.0) == 0.0)
