"""The tracer in a slab -T < z < 0 (issue 27): reflectance on the top face, transmittance on the
bottom, the unscattered beam apart, against physical facts and exact totals.

False-failure rates are stated per test; a fixed seed makes each test deterministic.
"""

import math
import warnings

import numpy as np
import pytest
from scipy import stats

from bssrdf_ref import Medium
from bssrdf_ref.geometry import Slab
from montecarlo import PlaneNEE, PlaneStrip, Radial, TallySpec, simulate

X = (-4.25, 4.25, 17)


def _balance(res) -> float:
    en = res.energy()
    return en["escaped"][0] + en["absorbed"][0] + en["cut_off"][0] + en["specular"][0] - 1.0


@pytest.mark.parametrize("medium, slab, theta, options", [
    (Medium(1.8, 0.2, g=0.75), Slab(1.0), 0.0, {}),
    (Medium(0.9, 0.1, g=0.5, eta=1.4), Slab(0.5), 30.0, {}),
    (Medium(0.9, 0.1, g=0.5, eta=1.4), Slab(0.5), 30.0, {"absorption": "implicit", "boundary": "split"}),
    (Medium(0.99, 0.01, eta=1.3), Slab(2.0, eta_below=1.0), 60.0, {}),
    (Medium(0.5, 0.5, eta=1.5), Slab(0.1, eta_below=2.0), 0.0, {"boundary": "split"}),
])
def test_the_energy_balance_closes_to_round_off(medium, slab, theta, options):
    """Every weight that enters leaves through a face (scattered or not), is absorbed or is cut off:
    the balance closes to round-off, escaped is the sum of its parts, and those parts are the
    tallies' totals of both faces."""
    res = simulate(medium, theta, 6400, 1, tallies=TallySpec(plane_strip=PlaneStrip(X)), geometry=slab,
                   progress=False, **options)
    en = res.energy()
    assert abs(_balance(res)) < 1e-12
    r, t = res.total()[0], res.total(side="transmit")[0]
    parts = r + t + en["unscattered_transmitted"][0] + en["unscattered_reflected"][0]
    assert math.isclose(parts, en["escaped"][0], rel_tol=1e-12)
    assert math.isclose(t, en["transmitted"][0], rel_tol=1e-12)
    assert en["unscattered_transmitted"][0] > 0
    if medium.eta == 1.0:
        assert en["unscattered_reflected"][0] == 0.0  # no face reflects the beam back


def test_van_de_hulst_slab():
    """MCML's check (Wang, Jacques & Zheng 1995, table against van de Hulst 1980): albedo 0.9,
    g = 0.75, sigma_t T = 2, matched index, normal incidence: Rd = 0.09739, Tt = 0.66096 (the
    unscattered e^-2 included). |z| <= 3 on each (false-failure rate 2.7e-3 each)."""
    res = simulate(Medium(1.8, 0.2, g=0.75), 0.0, 640_000, 7, tallies=TallySpec(), geometry=Slab(1.0),
                   progress=False)
    rd, rd_se = res.total()
    tt, tt_se = res.total(side="transmit")
    un, un_se = res.energy()["unscattered_transmitted"]
    assert abs(rd - 0.09739) < 3 * rd_se, (rd, rd_se)
    # the total transmittance: the diffuse part and the unscattered beam, one photon's weight goes to
    # one or the other, so their errors add at most linearly
    assert abs(tt + un - 0.66096) < 3 * (tt_se + un_se), (tt, un, tt_se, un_se)
    assert abs(un - math.exp(-2.0)) < 4 * un_se, (un, un_se)  # the unscattered beam alone: e^-(sigma_t T)


@pytest.mark.parametrize("medium, slab, theta", [
    (Medium(0.9, 0.1, g=0.5, eta=1.4), Slab(0.5), 30.0),
    (Medium(0.95, 0.05, eta=1.3), Slab(2.0, eta_below=1.0), 0.0),
])
def test_next_event_bins_agree_with_the_analog_strip_on_both_faces(medium, slab, theta, batch_sums, paired):
    """The next-event estimate (its vertices' first crossings of each face, and the exits after a
    reflection as they happen) and the analog strip are two estimators of the same bins on each
    face, in the same photons: their difference is tested batch by batch (Hotelling, the bins'
    covariance counted), p > 1e-4 on each face and order (false-failure rate 1e-4 per test)."""
    spec = TallySpec(plane_nee=PlaneNEE(X, 0.5), plane_strip=PlaneStrip(X, 0.5))
    sums, n_b = batch_sums(medium, theta, 320_000, 3, spec, geometry=slab)
    for side in ("", "transmit/"):
        for order in ("single", "multiple"):
            a, b = sums[f"{side}plane_nee/{order}"], sums[f"{side}plane_strip/{order}"]
            use = (b.sum(axis=0) > 0) & (np.count_nonzero(b, axis=0) > 16)
            p, k = paired(a, b, n_b, use)
            assert k >= (3 if order == "single" else 6), (side, order, k)
            assert p > 1e-4, (side, order, p, k)


def test_a_thick_slab_is_the_half_space_on_its_top_face():
    """At 1000 mean free paths no photon of these reaches the bottom: the walks are those of the
    half-space (the same draws), so the top face's analog bins and total are bit for bit the
    half-space's and the bottom face sees nothing."""
    m = Medium(1.0, 0.1, g=0.3, eta=1.3)
    spec = TallySpec(plane_strip=PlaneStrip(X), radial=Radial((0.0, 4.0, 8)))
    half = simulate(m, 30.0, 6400, 5, tallies=spec, progress=False)
    slab = simulate(m, 30.0, 6400, 5, tallies=spec, geometry=Slab(1000.0 * m.mean_free_path), progress=False)
    for name in ("total", "plane_strip", "radial"):
        assert np.array_equal(half.value(name)[0], slab.value(name)[0]), name
    assert slab.total(side="transmit")[0] == 0.0
    assert half.energy()["absorbed"] == slab.energy()["absorbed"]


def test_the_unscattered_beam_is_never_a_bin():
    """With no scattering at all (sigma_s = 0) every photon is absorbed or leaves unscattered: the
    bins and totals of both faces are empty, and the unscattered beam is e^(-sigma_a T / cos t)
    times the entry and exit transmittances summed over the internal reflections."""
    from bssrdf_ref.adding_doubling import unscattered_slab

    m = Medium(0.0, 0.7, eta=1.4)
    res = simulate(m, 40.0, 64_000, 2, tallies=TallySpec(plane_strip=PlaneStrip(X), plane_nee=PlaneNEE(X)),
                   geometry=Slab(1.5), progress=False)
    for side in ("reflect", "transmit"):
        assert res.total(side=side)[0] == 0.0
        for t in ("plane_strip", "plane_nee"):
            assert not np.any(res.value(t, side=side)[0]), (side, t)
    en = res.energy()
    _, exact_r, exact_t = unscattered_slab(m.eta, m.sigma_t * 1.5, math.cos(math.radians(40.0)))
    for name, want in (("unscattered_transmitted", exact_t), ("unscattered_reflected", exact_r)):
        v, se = en[name]
        assert abs(v - want) < 4 * se, (name, v, want, se)  # false-failure rate 6e-5 each


def test_every_order_is_in_its_class_on_both_faces():
    """Orders split on both faces as on the top: single + multiple = all, bin by bin."""
    res = simulate(Medium(0.9, 0.1, g=0.5, eta=1.4), 30.0, 6400, 4, tallies=TallySpec(plane_nee=PlaneNEE(X)),
                   geometry=Slab(0.5), progress=False)
    for side in ("reflect", "transmit"):
        a = res.value("plane_nee", "all", side)[0]
        s, mu = res.value("plane_nee", "single", side)[0], res.value("plane_nee", "multiple", side)[0]
        np.testing.assert_allclose(s + mu, a, rtol=1e-12, atol=0)


def test_a_slab_run_round_trips_through_its_files(tmp_path):
    from montecarlo import Result

    res = simulate(Medium(1.0, 0.1), 0.0, 3200, 1, tallies=TallySpec(plane_nee=PlaneNEE(X)),
                   geometry=Slab(2.0, eta_below=1.2), progress=False)
    back = Result.load(res.save(tmp_path / "slab"))
    assert back.geometry == Slab(2.0, eta_below=1.2)
    assert np.array_equal(back.value("plane_nee", side="transmit")[0], res.value("plane_nee", side="transmit")[0])
    assert back.energy() == res.energy()


def test_a_half_space_manifest_has_no_geometry(tmp_path):
    """A half-space run's manifest and inputs hash are those of the runs stored before geometries."""
    import json

    res = simulate(Medium(1.0, 0.1), 0.0, 3200, 1, tallies=TallySpec(), progress=False)
    npz = res.save(tmp_path / "half")
    assert "geometry" not in json.loads(npz.with_suffix(".json").read_text())


@pytest.mark.parametrize("technique", ["dwivedi"])
def test_a_technique_that_cannot_serve_a_slab_is_refused_in_one_line(technique):
    with pytest.raises(ValueError, match=f"variance {technique} cannot serve a slab") as exc:
        simulate(Medium(1.0, 0.1), 0.0, 3200, 1, geometry=Slab(2.0), variance=technique, progress=False)
    assert "\n" not in str(exc.value)


@pytest.mark.parametrize("bad", [0.0, -1.0, float("nan"), float("inf")])
def test_a_bad_thickness_is_refused(bad):
    with pytest.raises(ValueError, match="thickness"):
        Slab(bad)


@pytest.mark.parametrize("technique, medium, thickness", [
    ("splitting", Medium(0.9, 0.1, eta=1.3), 2.0),
    ("adjoint", Medium(0.9, 0.1, eta=1.3), 2.0),
    ("pilot", Medium(0.9, 0.1, eta=1.3), 2.0),
    # a thin slab that traps by total internal reflection: the windows meet reflections too
    ("adjoint", Medium(0.5, 0.5, eta=1.3), 0.25),
    ("pilot", Medium(0.5, 0.5, eta=1.3), 0.25),
    ("adjoint", Medium(0.99, 0.01, eta=1.5), 0.5),
])
def test_window_techniques_on_a_slab_agree_with_analog(technique, medium, thickness):
    """Each window technique that serves a slab changes variances only: its bins on both faces and
    its totals agree with an analog run's (chi-square between its 0.001 and 0.999 quantiles,
    totals within 4 combined standard errors: false-failure rate 2e-3 per face)."""
    m = medium
    spec = TallySpec(plane_strip=PlaneStrip(X, 0.5))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ref = simulate(m, 20.0, 400_000, 11, tallies=spec, geometry=Slab(thickness), progress=False)
        run = simulate(m, 20.0, 200_000, 12, tallies=spec, geometry=Slab(thickness), progress=False,
                       variance=technique)
    for side in ("reflect", "transmit"):
        (va, ea), (vb, eb) = ref.value("plane_strip", side=side), run.value("plane_strip", side=side)
        use = (va > 0) & (vb > 0) & (ea < 0.3 * va) & (eb < 0.3 * vb)
        dof = int(use.sum())
        c = float(np.sum((va[use] - vb[use]) ** 2 / (ea[use] ** 2 + eb[use] ** 2)))
        assert dof >= 6, (side, dof)
        assert stats.chi2.ppf(0.001, dof) < c < stats.chi2.ppf(0.999, dof), (side, c, dof)
        (ta, sa), (tb, sb) = ref.total(side=side), run.total(side=side)
        assert abs(ta - tb) < 4 * math.hypot(sa, sb), (side, ta, sa, tb, sb)


@pytest.mark.parametrize("variance", [None, "adjoint"])
def test_the_single_order_of_a_thin_slab_is_exact_with_honest_error_bars(variance):
    """A slab of 2 mean free paths at η = 1.3, normal incidence, both faces: the single-order
    next-event bins at 0.5 <= |x| <= 3 against exact single scattering (the model's bin averages),
    chi-square below its 1 - 1e-4 quantile (false-failure rate 1e-4 per face and case), and at most
    one of those bins flagged heavy-tailed. The part of the single order that reflects once at the
    other face is estimated at each vertex; scored as analog exits instead, it came in rare heavy
    exits, and a run read 10% low two mean free paths out with 2% error bars."""
    from bssrdf_ref.models import get_model
    from profiles.bin_average import bin_averages

    m, slab = Medium(0.9, 0.1, eta=1.3), Slab(2.0)
    spec = TallySpec(plane_nee=PlaneNEE((-3.25, 3.25, 13), width=0.5))
    res = simulate(m, 0.0, 400_000, 17, tallies=spec, geometry=slab, progress=False, variance=variance)
    model = get_model("single-scattering")
    for side in ("reflect", "transmit"):
        x, v, e = res.plane_profile("single", tally="plane_nee", side=side)
        flags = res.heavy_tail("plane_nee", "single", side)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            avg = bin_averages(lambda px, py: model.exitance(m, px, py, 0.0, slab, side),
                               res.arrays[f"{'transmit/' if side == 'transmit' else ''}plane_nee/x_edges"], 0.25,
                               stderr=e)
        use = (np.abs(x) >= 0.5) & (v > 0)
        z = (v[use] - avg.values[use]) / np.hypot(e[use], avg.errors[use])
        assert np.sum(z * z) < stats.chi2.isf(1e-4, use.sum()), (side, variance, np.round(z, 2))
        assert flags[use].sum() <= 1, (side, variance, x[use][flags[use]])
