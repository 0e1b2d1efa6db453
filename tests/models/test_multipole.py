"""The multipole of Donner & Jensen 2005 (bssrdf_ref.models.multipole).

Checks: on the half-space it is the standard dipole (the same numbers), and a slab of 1000 mean
free paths is the half-space to 1e-9; the series' truncation (one more pair, or mode, changes no
value by more than 1e-6), the image and mode sums against each other where both are accurate;
the closed-form totals against the plane integral of the profile and against the plane-source
diffusion solution between the extrapolated boundaries; energy, signs (and the DomainWarning
exactly where they fail), monotonicity in the thickness, and what the index below changes.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

from bssrdf_ref import Medium
from bssrdf_ref.fresnel import classical_A, entry_transmittance
from bssrdf_ref.geometry import HalfSpace, Slab
from bssrdf_ref.integrate import plane_integral
from bssrdf_ref.models import DomainWarning, get_model, same_on_halfspace
from bssrdf_ref.models import multipole as mp
from bssrdf_ref.models.cards import card_of, model_card

MODEL = mp.MODEL
DIPOLE = get_model("standard-dipole")
SIDES = ("reflect", "transmit")
#: (sigma_s', sigma_a, g, eta): high and low albedo, strong forward scattering, index mismatch
MEDIA = [(1.0, 0.01, 0.0, 1.0), (1.0, 0.1, 0.0, 1.3), (1.0, 1.0, 0.0, 1.5), (10.0, 0.05, 0.9, 1.3),
         (1.0, 0.0, 0.0, 1.0)]
#: thicknesses in mean free paths 1/sigma_t', with the index below (None: the medium's)
SLABS = [(2.0, None), (5.0, None), (20.0, None), (2.0, 1.0), (5.0, 1.5)]


def _medium(sp, sa, g, eta):
    return Medium(sigma_s=sp / (1.0 - g), sigma_a=sa, g=g, eta=eta)


def _slab(medium, mfp, eta_below):
    return Slab(mfp * medium.mean_free_path, eta_below)


def _cases(absorbing=False):
    for c in MEDIA:
        m = _medium(*c)
        if absorbing and m.sigma_a == 0.0:
            continue
        for mfp, eb in SLABS:
            yield m, _slab(m, mfp, eb)


def test_registered_and_flags():
    assert get_model("multipole") is MODEL
    assert MODEL.orders == "multiple" and not MODEL.directional and MODEL.geometries == ("halfspace", "slab")
    assert MODEL.derived_for(Slab(1.0)) and MODEL.supports(Slab(1.0), "transmit")
    assert MODEL.has_total and MODEL.has_total_on(Slab(1.0))
    assert same_on_halfspace("multipole") == "standard-dipole" and same_on_halfspace("standard-dipole") is None
    assert model_card("multipole") == card_of(MODEL)


@pytest.mark.parametrize("theta_i", [0.0, 45.0, 80.0])
def test_halfspace_is_the_standard_dipole(theta_i):
    r = np.concatenate([[0.0], np.geomspace(1e-9, 1e3, 50)])
    for c in MEDIA:
        m = _medium(*c)
        want = DIPOLE.rd_radial(m, r, theta_i)
        assert np.array_equal(MODEL.rd_radial(m, r, theta_i), want)
        assert np.array_equal(MODEL.exitance(m, r, 0.0, theta_i, HalfSpace()), want)
        assert MODEL.total(m, theta_i) == DIPOLE.total(m, theta_i)
        assert MODEL.total_on(m, theta_i, HalfSpace()) == DIPOLE.total(m, theta_i)


@pytest.mark.parametrize("eta_below", [None, 1.0, 1.5])
def test_a_slab_of_1000_mean_free_paths_is_the_halfspace(eta_below):
    r = np.concatenate([[0.0], np.geomspace(1e-6, 50.0, 60)])
    for c in MEDIA:
        m = _medium(*c)
        if m.sigma_a == 0.0:  # no absorption: the far face is felt at O(l/T) (the 1D total below)
            continue
        slab = _slab(m, 1000.0, eta_below)
        got = MODEL.exitance(m, r, 0.0, 30.0, slab, "reflect")
        np.testing.assert_allclose(got, DIPOLE.rd_radial(m, r, 30.0), rtol=1e-9, atol=0)
        assert MODEL.total_on(m, 30.0, slab, "reflect") == pytest.approx(DIPOLE.total(m, 30.0), rel=1e-9)


def test_pole_depths_are_donner_jensen_s():
    """z_r,i = 2i(T + z_b0 + z_bT) + l, z_v,i = z_r,i - 2(l + z_b0) (z_b = 2AD per face), and the
    face offsets are those depths, seen from each face."""
    m = Medium(1.0, 0.1, 0.0, 1.3)
    slab = Slab(3.0, eta_below=1.5)
    p = mp.slab_poles(m, slab)
    D, ell = 1.0 / (3.0 * m.sigma_t_reduced), 1.0 / m.sigma_t_reduced
    zb0, zbT = 2 * classical_A(1.3) * D, 2 * classical_A(1.5) * D
    i, zr, zv = p.pole_depths(3)
    np.testing.assert_allclose(zr, 2 * i * (3.0 + zb0 + zbT) + ell, rtol=1e-14)
    np.testing.assert_allclose(zv, zr - 2 * (ell + zb0), rtol=1e-14)
    b_r, b_v = p.offsets("reflect")
    assert (b_r, b_v) == pytest.approx((zr[3], zv[3]), rel=1e-14)
    b_r, b_v = p.offsets("transmit")
    assert (b_r, b_v) == pytest.approx((3.0 - zr[3], 3.0 - zv[3]), rel=1e-14)


def _series(m, slab, side, r):
    p = mp.slab_poles(m, slab)
    return p, p.offsets(side), mp.slab_flux(r, p, side)


R_POINTS = np.concatenate([[0.0], np.geomspace(1e-4, 200.0, 41)])


def test_one_more_pair_or_mode_changes_no_value_by_more_than_the_tolerance():
    """Summed by hand with one more pair (and with 50 more) where the pairs were summed, and with
    one more mode where the modes were: every value within TOLERANCE = 1e-6 (the rule's bound is
    on all the rest, so more terms stay within it too)."""
    def rel(a, b):  # relative change; 0 where both underflowed to 0
        return float(np.max(np.where(b != 0.0, np.abs(a - b) / np.where(b != 0.0, np.abs(b), 1.0), np.abs(a))))

    worst, pairs_seen, modes_seen = 0.0, 0, 0
    for m, slab in _cases():
        for side in SIDES:
            p, off, s = _series(m, slab, side, R_POINTS)
            img = s.pairs >= 0
            for n in np.unique(s.pairs[img]):
                at = img & (s.pairs == n)
                for extra in (1, 50):
                    more = mp.image_sum(R_POINTS[at], off, p.period, p.sigma_tr, n + extra)
                    worst = max(worst, rel(more, s.value[at]))
            for k in np.unique(s.modes[~img]):
                at = ~img & (s.modes == k)
                more = mp.mode_sum(R_POINTS[at], off, p.period, p.sigma_tr, k + 1)
                worst = max(worst, rel(more, s.value[at]))
            pairs_seen, modes_seen = pairs_seen + img.sum(), modes_seen + (~img).sum()
    assert pairs_seen > 0 and modes_seen > 0
    assert worst <= 1e-6  # the docstring's rule, not the module's constant


def test_the_series_is_not_cut_too_soon_for_the_rule_to_matter():
    """The rule is what decides: with a tolerance of 1e-3 at σa = 0 (the slowest tail) one more
    pair moves a value by more than 1e-6, so the test above could fail."""
    m, slab = Medium(1.0, 0.0), Slab(2.0)
    p, off, s = _series(m, slab, "reflect", np.array([0.5]))
    n = int(s.pairs[0])
    loose = mp.image_sum(np.array([0.5]), off, p.period, p.sigma_tr, n // 30)
    assert abs(loose[0] / s.value[0] - 1.0) > 1e-6


def test_the_documented_pair_counts():
    """The module docstring's counts on profiles r <= 16 l of slabs 1.5-20 l thick."""
    r = np.linspace(0.0, 16.0, 161)
    for sa, pairs, modes in ((0.01, (2, 19), (1, 5)), (0.0, (18, 2602), (1, 5))):
        got_p, got_m = [], []
        for eta in (1.0, 1.3):
            m = Medium(1.0, sa, 0.0, eta)
            for mfp in (1.5, 2.0, 5.0, 20.0):
                p = mp.slab_poles(m, _slab(m, mfp, None))
                for side in SIDES:
                    s = mp.slab_flux(r * m.mean_free_path, p, side)
                    got_p += list(s.pairs[s.pairs >= 0])
                    got_m += list(s.modes[s.pairs < 0])
        assert (min(got_p), max(got_p)) == pairs and (min(got_m), max(got_m)) == modes


def test_images_and_modes_agree_where_both_hold():
    """Poisson summation: the two sums of the same lattice agree to 1e-9 where neither cancels
    (r (κ1 - σtr) between π/4 and 2π), every point summed well past the rule."""
    for m, slab in _cases():
        p = mp.slab_poles(m, slab)
        r = np.linspace(0.25, 2.0, 8) * math.pi / p.mode_decay()
        for side in SIDES:
            off = p.offsets(side)
            img = mp.image_sum(r, off, p.period, p.sigma_tr, 20000 if m.sigma_a == 0 else 400)
            modes = mp.mode_sum(r, off, p.period, p.sigma_tr, 400)
            np.testing.assert_allclose(modes, img, rtol=1e-7 if m.sigma_a == 0 else 1e-9, atol=0)


def test_a_point_does_not_depend_on_the_others_in_the_call():
    m, slab = Medium(1.0, 0.01, 0.0, 1.3), Slab(3.0)
    alone = MODEL.exitance(m, 0.5, 0.0, 0.0, slab, "transmit")
    along = MODEL.exitance(m, [0.5, 0.0, 40.0, 1e3], 0.0, 0.0, slab, "transmit")
    assert float(alone) == along[0]


def test_incidence_enters_only_through_the_entry_transmittance():
    m, slab = Medium(1.0, 0.05, 0.0, 1.4), Slab(3.0)
    r = np.linspace(0.0, 10.0, 11)
    for side in SIDES:
        ratio = MODEL.exitance(m, r, 0.0, 70.0, slab, side) / MODEL.exitance(m, r, 0.0, 0.0, slab, side)
        np.testing.assert_allclose(ratio, entry_transmittance(70.0, 1.4) / entry_transmittance(0.0, 1.4), rtol=1e-13)


@pytest.mark.parametrize("side", SIDES)
def test_closed_form_totals_equal_the_plane_integral_of_the_profile(side):
    for m, slab in _cases(absorbing=True):
        num = plane_integral(MODEL, m, 30.0, geometry=slab, side=side)
        assert num == pytest.approx(MODEL.total_on(m, 30.0, slab, side), rel=1e-5), (m, slab)


def _plane_source_diffusion(m, slab):
    """(R, T) per unit power entering from the 1D diffusion equation D φ'' = σa φ - δ(u - u_s) on
    0 < u < P, φ(0) = φ(P) = 0 (u from the top extrapolated boundary, source at u_s = l + z_b0):
    φ = sinh(k u<) sinh(k (P - u>)) / (D k sinh(kP)), k = sqrt(σa/D); the flux D |φ'| at the real
    faces u = z_b0 and u = P - z_bT, times α' (σa = 0: the linear limit)."""
    D = 1.0 / (3.0 * m.sigma_t_reduced)
    zb0 = 2 * classical_A(m.eta) * D
    zbT = 2 * classical_A(slab.eta_of_side(m.eta, "transmit")) * D
    P, us = slab.thickness + zb0 + zbT, m.mean_free_path + zb0
    k = math.sqrt(m.sigma_a / D)
    if k == 0.0:
        top, bottom = (P - us) / P, us / P
    else:
        top = math.sinh(k * (P - us)) * math.cosh(k * zb0) / math.sinh(k * P)
        bottom = math.sinh(k * us) * math.cosh(k * zbT) / math.sinh(k * P)
    return m.albedo_reduced * top, m.albedo_reduced * bottom


def test_totals_are_the_plane_source_diffusion_solution():
    for m, slab in _cases():
        R, T = _plane_source_diffusion(m, slab)
        assert MODEL.total_on(m, 0.0, slab, "reflect") == pytest.approx(R * entry_transmittance(0.0, m.eta), rel=1e-12)
        assert MODEL.total_on(m, 0.0, slab, "transmit") == pytest.approx(T * entry_transmittance(0.0, m.eta), rel=1e-12)


def test_energy_reflected_plus_transmitted_at_most_what_enters():
    """R + T <= T12 α' in the model's domain, and = T12 without absorption (all that enters leaves)."""
    for theta_i in (0.0, 60.0):
        for m, slab in _cases():
            t12 = entry_transmittance(theta_i, m.eta)
            out = sum(MODEL.total_on(m, theta_i, slab, s) for s in SIDES)
            assert 0.0 < out <= t12 * m.albedo_reduced * (1 + 1e-12)
            if m.sigma_a == 0.0:
                assert out == pytest.approx(t12, rel=1e-12)


def test_non_negative_where_no_domain_warning():
    """Over media (α' from 0.09 to 1, η and the index below in 0.8-2) and slabs from 1 to 1000 mean
    free paths: every value >= 0 wherever the model raises no DomainWarning (r from 0 to 3000 l)."""
    r = np.concatenate([[0.0], np.geomspace(1e-6, 3000.0, 120)])
    checked = 0
    for sa in (0.0, 1e-4, 0.01, 0.1, 1.0, 10.0):
        for eta in (0.8, 1.0, 1.3, 1.5):
            for eb in (None, 0.8, 1.0, 1.5, 2.0):
                for mfp in (1.01, 1.5, 2.0, 5.0, 20.0, 100.0, 1000.0):
                    m = Medium(1.0, sa, 0.0, eta)
                    slab = _slab(m, mfp, eb)
                    for side in SIDES:
                        with warnings.catch_warnings():
                            warnings.simplefilter("error", DomainWarning)
                            try:
                                v = MODEL.exitance(m, r * m.mean_free_path, 0.0, 0.0, slab, side)
                            except DomainWarning:
                                continue
                        checked += 1
                        assert np.all(np.isfinite(v)) and np.all(v >= 0.0), (sa, eta, eb, mfp, side, v.min())
    assert checked > 300


@pytest.mark.parametrize("case, side", [
    ((1.0, 0.01, 1.0, None, 0.5), "transmit"),   # T < l: the source below the slab
    ((1.0, 1.0, 1.0, 2.0, 1.5), "transmit"),     # z_bT > T + z_b0
    ((1.0, 1.0, 1.5, 0.8, 1.5), "reflect"),      # z_b0 > T + z_bT
])
def test_the_domain_warnings_mark_negative_exitance(case, side):
    ss, sa, eta, eb, mfp = case
    m = Medium(ss, sa, 0.0, eta)
    slab = _slab(m, mfp, eb)
    r = np.concatenate([[0.0], np.geomspace(1e-3, 200.0, 200)])
    with pytest.warns(DomainWarning, match="negative"):
        v = MODEL.exitance(m, r, 0.0, 0.0, slab, side)
    assert np.all(np.isfinite(v)) and v.min() < 0.0


def test_a_slab_exactly_one_mean_free_path_thick_is_finite():
    """The source on the bottom face: finite at the axis (that pole's limit there), warned."""
    m = Medium(1.0, 0.0)
    with pytest.warns(DomainWarning, match="on\\) the bottom face"):
        v = MODEL.exitance(m, [0.0, 1e-9, 0.5], 0.0, 0.0, Slab(1.0), "transmit")
    assert np.all(np.isfinite(v)) and v[0] == pytest.approx(v[1], rel=1e-12)


def test_no_warning_in_an_ordinary_slab():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for side in SIDES:
            MODEL.exitance(Medium(1.0, 0.01, 0.0, 1.3), [0.0, 1.0], 0.0, 0.0, Slab(2.0), side)
            MODEL.total_on(Medium(1.0, 0.01, 0.0, 1.3), 0.0, Slab(2.0), side)


def test_reflectance_grows_toward_the_halfspace_and_transmittance_falls_with_thickness():
    r = np.array([0.0, 0.5, 1.0, 2.0, 4.0, 8.0])
    for c in MEDIA:
        m = _medium(*c)
        half = DIPOLE.rd_radial(m, r * m.mean_free_path)
        thick = [1.5, 2.0, 3.0, 5.0, 10.0, 20.0, 50.0]
        R = np.array([MODEL.exitance(m, r * m.mean_free_path, 0.0, 0.0, _slab(m, t, None)) for t in thick])
        dR = np.diff(R, axis=0)
        assert np.all(dR[:4] > 0) and np.all(dR >= -1e-15 * R[1:]) and np.all(R <= half * (1 + 1e-12))
        Rt = [MODEL.total_on(m, 0.0, _slab(m, t, None), "reflect") for t in thick]
        Tt = [MODEL.total_on(m, 0.0, _slab(m, t, None), "transmit") for t in thick]
        # up to 10 mfp strictly (further, at high absorption, the change is below round-off)
        assert np.all(np.diff(Rt)[:4] > 0) and np.all(np.diff(Rt) >= 0) and Rt[-1] <= DIPOLE.total(m) * (1 + 1e-12)
        assert np.all(np.diff(Tt) < 0)


def test_the_index_below_changes_only_the_bottom_face():
    m = Medium(1.0, 0.05, 0.0, 1.3)
    r = np.array([0.0, 0.5, 2.0, 6.0, 30.0])
    for side in SIDES:
        assert np.array_equal(MODEL.exitance(m, r, 0.0, 0.0, Slab(3.0, 1.3), side),
                              MODEL.exitance(m, r, 0.0, 0.0, Slab(3.0), side))
    p, q = mp.slab_poles(m, Slab(3.0)), mp.slab_poles(m, Slab(3.0, 1.6))
    assert (p.ell, p.z_b_top, p.sigma_tr, p.alpha_p) == (q.ell, q.z_b_top, q.sigma_tr, q.alpha_p)
    assert q.z_b_bottom > p.z_b_bottom
    # more reflection at the bottom: less transmitted, more reflected
    Rt = [MODEL.total_on(m, 0.0, Slab(3.0, eb), "reflect") for eb in (1.0, 1.3, 1.6)]
    Tt = [MODEL.total_on(m, 0.0, Slab(3.0, eb), "transmit") for eb in (1.0, 1.3, 1.6)]
    assert np.all(np.diff(Rt) > 0) and np.all(np.diff(Tt) < 0)
    # the entry transmittance is the top face's
    assert MODEL.total_on(m, 40.0, Slab(3.0, 1.6)) / MODEL.total_on(m, 0.0, Slab(3.0, 1.6)) == pytest.approx(
        entry_transmittance(40.0, 1.3) / entry_transmittance(0.0, 1.3), rel=1e-13)


def test_bad_input():
    m = Medium(1.0, 0.01)
    with pytest.raises(ValueError, match="side"):
        MODEL.exitance(m, 1.0, 0.0, 0.0, Slab(2.0), "sideways")
    with pytest.raises(ValueError, match="side"):
        MODEL.exitance(m, 1.0, 0.0, 0.0, HalfSpace(), "transmit")
    with pytest.raises(ValueError, match="period"):
        mp.lattice_total(0.5, 0.0, 0.1)


def test_a_face_below_the_fit_s_range_is_warned_and_finite():
    """η_below = 0.6: Groenhuis' F_dr gives A < 0; the face is taken as zero-fluence, warned, finite."""
    m = Medium(1.0, 0.05, 0.0, 1.3)
    assert classical_A(0.6) < 0
    for thickness in (0.5, 3.0):
        for side in SIDES:
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always")
                v = MODEL.exitance(m, [0.0, 1.0, 50.0], 0.0, 0.0, Slab(thickness, 0.6), side)
                t = MODEL.total_on(m, 0.0, Slab(thickness, 0.6), side)
            said = [str(w.message) for w in caught if issubclass(w.category, DomainWarning)]
            assert sum("A <= 0" in w for w in said) == 2  # once per call
            assert np.all(np.isfinite(v)) and math.isfinite(t)


def test_lattice_total_is_the_sum_of_the_poles_integrals():
    """L(b) against the direct sum of sign(ζ) e^{-σ|ζ|}/2 over the lattice, for offsets on either
    side of P and beyond 2P (the same lattice), and σ = 0's limit against a small σ."""
    i = np.arange(-4000, 4001)
    for P, sig in ((3.0, 0.2), (1.0, 1.5)):
        for b in (0.3, -0.3, 2.5, -2.5 * P, 4.7 * P):
            z = 2 * i * P + b
            assert mp.lattice_total(b, P, sig) == pytest.approx(float(np.sum(np.sign(z) * np.exp(-sig * abs(z)) / 2)),
                                                                rel=1e-12)
    assert mp.lattice_total(0.7, 2.0, 0.0) == pytest.approx(mp.lattice_total(0.7, 2.0, 1e-9), rel=1e-8)


def test_the_command_line_profiles_it_on_the_halfspace(capsys):
    """``bssrdf-ref profile multipole`` and ``total multipole`` give the standard dipole's numbers."""
    from bssrdf_ref.cli import main

    out = {}
    for name in ("multipole", "standard-dipole"):
        assert main(["profile", name, "--sigma-s", "1", "--sigma-a", "0.01", "--eta", "1.3", "--x", "-4:4:9"]) == 0
        profile = capsys.readouterr().out
        assert main(["total", name, "--sigma-s", "1", "--sigma-a", "0.01", "--eta", "1.3"]) == 0
        out[name] = (profile.splitlines()[1:], capsys.readouterr().out)
    assert out["multipole"] == out["standard-dipole"] and len(out["multipole"][0]) == 9
    assert main(["models"]) == 0
    line = next(ln for ln in capsys.readouterr().out.splitlines() if ln.startswith("multipole "))
    assert "halfspace+slab" in line and "radial" in line
