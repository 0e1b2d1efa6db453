"""The stored slab references (issue 27) against what is exact: adding-doubling's totals and the
first order.

* Every slab scene's stored reference meets its whole target (both faces' counted bins, the
  counted totals) and was not stopped by its time limit.
* Its diffuse R and T totals agree with adding-doubling (:func:`bssrdf_ref.adding_doubling.slab_totals`),
  z = (MC - AD) / sqrt(se² + err_AD²): |z| below the two-sided 1e-5 quantile (4.4) for each of the
  84 totals (8.4e-4 together), and z²/dof over them within the chi-square's 1e-5 and 1 - 1e-5 quantiles.
* Single scattering is exact in a slab too: the model's bin averages on each face against the
  reference's single-order bins, sigma² = se² + e² (e the bin average's own error estimate), the
  chi-square over the bins the reference resolves to 10% below its 1 - 1e-5 quantile per scene and
  face, and the chi-square per degree of freedom over every slab scene at most 1.5 (the issue's goal);
  the first-order totals likewise by z.
"""

import math
import warnings

import numpy as np
import pytest
from scipy import stats

import profiles
from bssrdf_ref.models import get_model
from profiles.compare import model_bin_averages
from profiles.store import reference_path

SLABS = profiles.scene_names(geometry="slab")
ALPHA = 1e-5


def _ref(name):
    return profiles.load(name)


def test_every_slab_scene_meets_its_target():
    missing = [n for n in SLABS if not reference_path(n).exists()]
    assert not missing, f"{len(missing)} slab scenes have no stored reference, e.g. {missing[:3]}"
    for name in SLABS:
        tg = _ref(name).target_record()
        assert tg["met"] and not tg["below"], (name, tg)
        assert tg["stopped_by"] == "target", (name, tg["stopped_by"])


def test_slab_totals_agree_with_adding_doubling():
    pytest.importorskip("iadpython")
    from bssrdf_ref.adding_doubling import slab_totals

    zs = {}
    for name in SLABS:
        ref = _ref(name)
        sc = ref.scene
        exact = slab_totals(sc.medium, sc.geometry.thickness, sc.theta_i)
        for side, want, err in (("reflect", exact.R, exact.R_error), ("transmit", exact.T, exact.T_error)):
            v, se = ref.result.total(side=side)
            if se > 0:
                zs[(name, side)] = (v - want) / math.hypot(se, err)
    z = np.array(list(zs.values()))
    worst = max(zs, key=lambda k: abs(zs[k]))
    assert np.max(np.abs(z)) <= stats.norm.isf(ALPHA / 2), (worst, zs[worst])
    dof = z.size
    assert stats.chi2.ppf(ALPHA, dof) <= np.sum(z * z) <= stats.chi2.isf(ALPHA, dof), (np.sum(z * z) / dof, dof)


def _single_chi2(name, side):
    """(chi-square, dof) of the exact first order against the reference's single-order bins."""
    ref = _ref(name)
    _, rd, se = ref.profile("single", side)
    use = (rd > 0) & (se < 0.1 * rd) & ~ref.heavy_tail("single", side)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        avg = model_bin_averages(get_model("single-scattering"), ref, order="single", side=side)
    model, err = avg.values, avg.errors
    z = (model[use] - rd[use]) / np.hypot(se[use], err[use])
    return float(np.sum(z * z)), int(use.sum())


@pytest.mark.slow
def test_single_scattering_matches_the_single_order_bins_on_every_slab():
    total, dof_all, per = 0.0, 0, {}
    for name in SLABS:
        for side in ("reflect", "transmit"):
            c, dof = _single_chi2(name, side)
            if dof == 0:
                continue
            per[(name, side)] = c / dof
            assert c <= stats.chi2.isf(ALPHA, dof), (name, side, c, dof)
            total, dof_all = total + c, dof_all + dof
    print(f"single scattering: chi2/dof {total / dof_all:.3f} over {dof_all} bins; worst per face "
          f"{max(per.values()):.2f} ({max(per, key=per.get)})")
    assert total / dof_all <= 1.5, total / dof_all


@pytest.mark.parametrize("name", SLABS[3::7])
def test_single_scattering_matches_the_single_order_bins(name):
    """A seventh of the slab scenes in the default run (both faces): the 2-mfp slab of each albedo
    and case (under a second a face; the model's profile of a thin slab at η = 1.3 sums many
    internally reflected paths, 1-3 minutes a face, and is in the slow test)."""
    for side in ("reflect", "transmit"):
        c, dof = _single_chi2(name, side)
        assert c <= stats.chi2.isf(ALPHA, max(dof, 1)), (side, c, dof)


@pytest.mark.parametrize("name", SLABS)
def test_the_first_order_totals_match(name):
    ref = _ref(name)
    sc = ref.scene
    model = get_model("single-scattering")
    for side in ("reflect", "transmit"):
        t, se = ref.result.total("single", side)
        if se == 0:
            continue
        z = (model.total_on(sc.medium, sc.theta_i, sc.geometry, side) - t) / se
        assert abs(z) <= stats.norm.isf(ALPHA / 2), (side, z, t, se)
