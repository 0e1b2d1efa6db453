"""Every model's total against the exact half-space values: Chandrasekhar at η = 1, g = 0, and
adding-doubling at η = 1.3.

What physics says, asserted here; the full table of errors is docs/exact-totals.md
(regenerate with ``python docs/make_exact_totals.py``; a test below checks it is current).
"""

import importlib.util
import warnings
from pathlib import Path

import numpy as np
import pytest

from bssrdf_ref import Medium
from bssrdf_ref.exact_errors import compare_with_exact, compare_with_reference
from bssrdf_ref.models import DomainWarning
from bssrdf_ref.numtext import text_differences

CONVERGING = ["standard-dipole", "better-dipole", "quantized-diffusion"]
ALPHAS = [0.9, 0.99, 0.999]
DOCS = Path(__file__).resolve().parents[1] / "docs"


def _compare(name, albedo, eta):
    if eta != 1.0:
        pytest.importorskip("iadpython")
    return compare_with_reference(name, Medium(sigma_s=albedo, sigma_a=1.0 - albedo, eta=eta))


@pytest.mark.parametrize("eta", [1.0, 1.3])
@pytest.mark.parametrize("name", CONVERGING)
def test_diffusion_totals_converge_to_the_exact_albedo_as_albedo_goes_to_one(name, eta):
    """Diffusion is asymptotically exact for the total reflectance as α -> 1 (its relative error
    shrinks towards the quantization/fit floor); its error is largest at low albedo. At η = 1.3
    the same holds against adding-doubling."""
    errs = [abs(_compare(name, a, eta).error_all) for a in [0.5, *ALPHAS]]
    assert all(e1 > e2 for e1, e2 in zip(errs, errs[1:])), errs
    # floor at α = 0.999: 0.05% (standard), 0.14% (better dipole), 1.9% (QD: the golden-ratio
    # quantization bias of the sum of Gaussians, -(ln s)^2/12) at η = 1; 0.88%, 0.27%, 1.97% at
    # η = 1.3 (the standard dipole's polynomial F_dr boundary); bound = measured + margin
    assert errs[-1] < 0.025


@pytest.mark.parametrize("name", ["standard-dipole", "better-dipole", "quantized-diffusion"])
def test_multiple_scattering_labels_hold_single_scattering_too(name):
    """These curves are labelled multiple scattering, but at α -> 1 their totals sit ~20% above
    the exact multiple-scattering part ((1 - ln 2)/2 / 0.913 = 17% of the total at α = 0.999 is
    single scattering): the diffusion source counts once-scattered light as diffusing."""
    r = compare_with_exact(name, 0.999)
    assert r.orders == "multiple"
    assert r.error_same_orders > 0.15


@pytest.mark.parametrize("eta", [1.0, 1.3])
def test_directional_dipole_overshoots_the_exact_albedo_as_published(eta):
    """The published directional dipole is not energy conserving near the entry point: its plane
    integral exceeds the exact albedo at every α (by > 30% at η = 1, > 25% at η = 1.3) and
    exceeds 1 as α -> 1 (recorded, not patched)."""
    rows = [_compare("directional-dipole", a, eta) for a in [0.5, 0.9, 0.99, 0.999]]
    assert all(r.error_all > 0.25 for r in rows)
    assert rows[-1].total > 1.0


def test_photon_beam_diffusion_overshoots_the_exact_albedo_as_published():
    """PBD (Habel et al. 2013) adds the exact single-scattering term to a kappa-corrected beam of
    dipoles whose source already holds once-scattered light: its total stays 10-15% above the exact
    albedo as α -> 1 and exceeds 1 at α = 0.999 (recorded as the published model's behaviour)."""
    rows = [compare_with_exact("photon-beam-diffusion", a) for a in [0.5, 0.9, 0.99, 0.999]]
    assert all(0.05 < r.error_all < 0.2 for r in rows), [r.error_all for r in rows]
    assert rows[-1].total > 1.0


@pytest.mark.parametrize("theta", [0.0, 45.0, 75.0])
def test_single_scattering_is_the_exact_first_order(theta):
    for a in (0.3, 0.9, 0.99):
        r = compare_with_exact("single-scattering", a, theta)
        assert r.total == pytest.approx(r.exact_single, rel=1e-4)


def test_burley_angle_dependence_is_only_the_entry_transmittance():
    """Burley's A is the normal-incidence albedo; at η = 1 its oblique total stays put while the
    exact albedo grows with θi, so its oblique error is negative and grows with θi."""
    errs = [compare_with_exact("burley", 0.9, t).error_all for t in (0.0, 45.0, 75.0)]
    assert abs(errs[0]) < 1e-6  # A is defined as the exact normal-incidence albedo
    assert 0 > errs[1] > errs[2]
    assert np.isclose(errs[2], 0.41495 / 0.57246 - 1, atol=2e-4)  # REFERENCES.md table ratio


def test_docs_page_is_current():
    """docs/exact-totals.md is what docs/make_exact_totals.py renders now (the generator is the
    page's single source): after a model or reference change, rerun the generator. The words must
    match exactly and every number within one unit in its last printed digit, so that round-off
    on another machine or with other library versions (a last digit, the sign of a zero) passes."""
    pytest.importorskip("iadpython")
    spec = importlib.util.spec_from_file_location("make_exact_totals", DOCS / "make_exact_totals.py")
    generator = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(generator)
    with warnings.catch_warnings():  # Burley outside its fitted albedo range (ketchup, spectralon)
        warnings.simplefilter("ignore", DomainWarning)
        page = generator.render()
    diffs = text_differences(page, (DOCS / "exact-totals.md").read_text(encoding="utf-8"))
    assert not diffs, f"docs/exact-totals.md is stale (run python docs/make_exact_totals.py): {'; '.join(diffs)}"


def test_the_page_check_sees_a_changed_number_and_not_round_off():
    """The check above fails for a number changed by two units in its last digit or a changed
    word, and passes a flipped sign of zero and one unit of round-off."""
    row = "| standard-dipole | multiple | 0.5 | 0 | 0.31234 | 0.30000 | 0.20000 | 0.00% | +4.12% |"
    assert text_differences(row, row.replace("0.00%", "-0.00%").replace("0.31234", "0.31235")) == []
    assert text_differences(row, row.replace("0.31234", "0.31236"))
    assert text_differences(row, row.replace("+4.12%", "+4.14%"))
    assert text_differences(row, row.replace("multiple", "single"))
    assert text_differences(row, row + "\n| extra | row |")
