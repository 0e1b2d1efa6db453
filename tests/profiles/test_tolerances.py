"""Tolerance checks: each built-in model, on each stored scene inside its domain, keeps the
per-bin errors recorded in profiles/tolerances-scenes.npz to within the scene's own noise
(:func:`profiles.tolerances.check`); single scattering, the exact first order, matches the
single-order reference; a non-finite curve fails naming its bins; and mutated models (x 0.9,
x 1.5, forward half zeroed, NaN bins) fail on at least 95% of their scenes.

False-failure rates (Gaussian, honest standard errors): the record check fails a pair with
probability <= ALPHA_PAIR = 1e-6 when its reference is regenerated with new noise (calibration
measured below by simulation), <= 0.11% for the 1,069 pairs of the catalogue together (union
bound); with the references and the bin average as recorded, the errors do not move at all. The
single-scattering chi-square and total z-test: 1e-5 per scene each, 3.1e-3 for the 153 scenes.

Cost: the mutation tests run on two scenes of every regime by default (28 tests, ~10 s on the
project's 2-core machine) and on the whole catalogue under ``slow`` (28 tests, ~100 s;
benchmarks/bench_tolerance_mutations.py prints the catch rates and times).
"""

import dataclasses
import math
import warnings
from functools import lru_cache

import numpy as np
import pytest
from scipy import stats

import profiles
from bssrdf_ref.models import DomainWarning, get_model
from profiles.bin_average import BinAverageWarning
from profiles.tolerances import (ALPHA_PAIR, MUTATIONS, Measured, Mutant, builtin_models, check, drift_of,
                                 in_domain, measure_pair, records, tolerances)

TOL = tolerances()
STORED = profiles.stored(geometry="halfspace")  # the models' records are the half-space's
CAT = profiles.scenes()
RECORDS = records()
MODELS = [m.name for m in builtin_models()]
ALPHA_SINGLE = 1e-5  # per scene, for each single-scattering check


@lru_cache(maxsize=None)
def _ref(name):
    return profiles.load(name)


@lru_cache(maxsize=None)
def _measured(model_name, name):
    return measure_pair(get_model(model_name), _ref(name))


def _in_domain(name):
    return [m for m in MODELS if in_domain(get_model(m), CAT[name])]


def _subset(per_regime=2):
    """A stratified subset of the stored scenes: the first ``per_regime`` of every regime."""
    seen, out = {}, []
    for name in STORED:
        k = CAT[name].regime
        if seen.get(k, 0) < per_regime:
            seen[k] = seen.get(k, 0) + 1
            out.append(name)
    return out


def test_references_are_stored():
    """The committed store covers the whole catalogue (make references)."""
    missing = sorted(set(profiles.scene_names()) - set(profiles.stored()))
    assert not missing, f"{len(missing)} scenes have no up-to-date stored reference, e.g. {missing[:3]}"


def test_every_regime_has_a_summary_line_with_a_reason():
    for name in STORED:
        for m in _in_domain(name):
            t = TOL.get((m, CAT[name].regime))
            assert t is not None, f"no summary line for ({m}, {CAT[name].regime}) in tolerances.toml"
            assert t.reason and not t.reason.startswith("TODO")


def test_records_cover_every_in_domain_pair():
    """Every (stored scene, built-in model in its domain) has a record, and no record is stale."""
    want = {(name, m) for name in STORED for m in _in_domain(name)}
    assert not want - set(RECORDS), f"pairs without a record: {sorted(want - set(RECORDS))[:5]}"
    assert not set(RECORDS) - want, f"records of no stored in-domain pair: {sorted(set(RECORDS) - want)[:5]}"


@pytest.mark.parametrize("name", STORED)
def test_models_keep_their_recorded_errors(name):
    """Every in-domain model's per-bin errors on this scene are where the record has them,
    within the reference's noise (false-failure rate 1e-6 per model after a regeneration)."""
    ref = _ref(name)
    fails = [check(get_model(m), ref, RECORDS.get((name, m)), _measured(m, name)) for m in _in_domain(name)]
    fails = [f for f in fails if f]
    assert not fails, "\n".join(fails)


def test_record_check_false_failure_rate_by_simulation():
    """Regenerating a reference, simulated: for every recorded pair the reference bins are drawn
    twice as T (1 + eps), eps ~ N(0, s) (s: the stored relative standard error, T the stored
    value) and the model's bin averages twice as m (1 + delta), delta ~ N(0, a), a the bin
    average's recorded relative error estimate.
    At a test level alpha = 0.05 the two limits (alpha/2 each, correlated) fail a pair at a rate
    in [alpha/2, alpha]: over 1,069 pairs x 2 draws the count lies in that range widened by the
    binomial 1e-6 quantiles. Measured: 4.6% (chi-square 2.4%, shift 2.5%); with 1,069 x 8 draws
    1.18% at alpha = 0.01, with 1,069 x 40 draws 0.098% at alpha = 1e-3."""
    rng = np.random.default_rng(18)
    alpha, draws, fails, n = 0.05, 2, 0, 0
    for rec in RECORDS.values():
        k = rec.bins.size
        for _ in range(draws):
            e0, e1 = rng.standard_normal((2, k)) * rec.ref_rel_se
            a = rec.curve_rel_err
            m0, m1 = (1 + rec.rel_error) * (1 + a * rng.standard_normal((2, k)))
            d = drift_of(m0 / (1 + e0) - 1, rec.ref_rel_se / (1 + e0), a, m1 / (1 + e1) - 1, rec.ref_rel_se / (1 + e1),
                         a, np.zeros(k), alpha)
            fails += not d.ok
            n += 1
    lo, hi = stats.binom.ppf(1e-6, n, alpha / 2), stats.binom.isf(1e-6, n, alpha)
    assert lo <= fails <= hi, f"{fails} of {n} simulated regenerations fail at alpha = {alpha} ([{lo}, {hi}])"


def test_the_shift_of_correlated_bins_keeps_its_false_failure_rate():
    """Next-event bins share their noise (one vertex scores into every bin in reach). Simulated:
    30 bins whose reference errors are equicorrelated (rho = 0.3, 1'R1/k = 9.7) and drawn twice,
    4,000 times. With the correlation given, the shift exceeds its alpha = 0.05 limit at its
    nominal alpha/2 (the count within the binomial 1e-6 quantiles); treated as independent bins,
    the same draws would fail it 16 times as often (measured: 2.5% and 40.8%)."""
    rng = np.random.default_rng(23)
    k, rho, n, alpha = 30, 0.3, 4000, 0.05
    R = np.full((k, k), rho) + (1 - rho) * np.eye(k)
    L = np.linalg.cholesky(R)
    s = rng.uniform(0.005, 0.03, k)
    zero = np.zeros(k)
    with_corr = without = 0
    for _ in range(n):
        e0, e1 = (L @ rng.standard_normal((k, 2))).T * s
        r0, r1 = 1.1 / (1 + e0) - 1, 1.1 / (1 + e1) - 1  # a model 10% high, seen through two references
        lim = drift_of(r0, s, zero, r1, s, zero, np.arange(k), alpha, corr=R)
        with_corr += abs(lim.shift) > lim.shift_limit
        without += abs(drift_of(r0, s, zero, r1, s, zero, np.arange(k), alpha).shift) > lim.shift_limit
    lo, hi = stats.binom.ppf(1e-6, n, alpha / 2), stats.binom.isf(1e-6, n, alpha / 2)
    assert lo <= with_corr <= hi, (with_corr, lo, hi)
    assert without > 4 * hi, without


def test_a_next_event_reference_knows_its_bins_correlation():
    """The correlation from a stored reference's batch sums is a correlation matrix (unit
    diagonal, symmetric, entries in [-1, 1]) and, for next-event bins, positive between
    neighbours on average (64 batches: each entry is known to about 0.13; the mean over a
    profile's neighbours to about 0.02)."""
    from profiles.tolerances import bin_correlation

    name = next(n for n in STORED if _ref(n).plane_tally == "plane_nee" and _ref(n).result.batch_sums("plane_nee"))
    ref = _ref(name)
    x, v, _ = ref.profile()
    b = np.flatnonzero(v > 0)
    R = bin_correlation(ref, "all", b)
    assert R.shape == (b.size, b.size) and np.allclose(np.diag(R), 1) and np.allclose(R, R.T)
    assert np.all(np.abs(R) <= 1 + 1e-9)
    assert np.mean(np.diag(R, 1)) > 0.1, (name, np.mean(np.diag(R, 1)))
    assert bin_correlation(ref, "single", b) is None


def test_a_nonfinite_curve_fails_naming_the_bin():
    name = STORED[0]
    ref = _ref(name)
    m = get_model("standard-dipole")
    curve = profiles.model_curve(m, ref)
    c0 = profiles.compare(curve, ref)
    used = np.flatnonzero(np.isfinite(c0.rel_error))
    for bad in (np.nan, np.inf):
        broken = curve.copy()
        broken[used[3]] = bad
        c = profiles.compare(broken, ref)
        assert c.max_rel_error == math.inf and c.rms_rel_error == math.inf and c.bins == c0.bins
        assert c.nonfinite_x == (pytest.approx(ref.x[used[3]]),)
        msg = check(m, ref, RECORDS[(name, m.name)], Measured(c, np.zeros(curve.size)))
        assert msg and f"x = {ref.x[used[3]]:g}" in msg
    # a NaN outside the compared bins is not compared
    broken = curve.copy()
    broken[np.flatnonzero(np.isnan(c0.rel_error))[0]] = np.nan
    assert profiles.compare(broken, ref).nonfinite_x == ()


def test_a_record_on_other_bins_fails():
    """A record is tied to its reference's grid: the same indices on other x bins fail."""
    name, m = STORED[0], get_model("standard-dipole")
    rec = RECORDS[(name, m.name)]
    moved = dataclasses.replace(rec, x=rec.x + 0.25)
    assert "x bins are not those of the record" in check(m, _ref(name), moved, _measured(m.name, name))
    assert check(m, _ref(name), rec, _measured(m.name, name)) is None


def test_models_outside_their_domain_return_finite_bin_averages():
    """DESIGN §3: a model outside its domain still returns finite numbers (inside it, the record
    check fails on a non-finite bin); every built-in model on every stored scene outside its domain."""
    bad, n = [], 0
    for name in STORED:
        ref = _ref(name)
        for m in builtin_models():
            if in_domain(m, CAT[name]):
                continue
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", DomainWarning)
                v = profiles.model_curve(m, ref)
            n += 1
            if not np.all(np.isfinite(v)):
                bad.append(f"{m.name} on {name}: x = {ref.x[~np.isfinite(v)][:4]}")
    assert n > 0 and not bad, "\n".join(bad)


# ---- physics bounds: single scattering is the exact first order ------------------------------

@pytest.mark.parametrize("name", [n for n in STORED if "single-scattering" in _in_domain(n)])
def test_single_scattering_matches_the_single_order_reference(name):
    """z = (model - reference) / sigma per compared bin, sigma² = se² + e² (e: the bin average's
    own error estimate, converged to max(1e-3 relative, 0.2 se)); the chi-square over the
    compared bins stays below its 1 - 1e-5 quantile."""
    ref = _ref(name)
    meas = _measured("single-scattering", name)
    c = meas.comparison
    _, rd, se = ref.profile("single")
    use = np.isfinite(c.rel_error)
    model = rd[use] * (1 + c.rel_error[use])
    z = (model - rd[use]) / np.hypot(se[use], meas.curve_rel_err[use] * model)
    chi2, lim = float(np.sum(z * z)), float(stats.chi2.isf(ALPHA_SINGLE, use.sum()))
    worst = int(np.argmax(np.abs(z)))
    assert chi2 <= lim, (f"chi2 {chi2:.1f} > {lim:.1f} on {use.sum()} bins; worst z = {z[worst]:+.1f} "
                         f"at x = {ref.x[use][worst]:g}")


@pytest.mark.parametrize("name", [n for n in STORED if "single-scattering" in _in_domain(n)])
def test_single_scattering_total_matches_the_single_order_total(name):
    """The closed-form first-order total (exact: tests/models/test_single_scattering.py against
    Chandrasekhar, tests/test_adding_doubling.py against adding-doubling) against the reference's
    single-order total: |z| below the two-sided 1e-5 quantile (4.4). Measured: |z| <= 2.4,
    z²/dof = 0.84 over 153 scenes."""
    ref = _ref(name)
    sc = ref.scene
    t, se = ref.result.total("single")
    z = (get_model("single-scattering").total(sc.medium, sc.theta_i) - t) / se
    assert abs(z) <= stats.norm.isf(ALPHA_SINGLE / 2), f"z = {z:+.2f} (reference {t:.6g} +- {se:.2g})"


# ---- mutation tests: a broken model fails -----------------------------------------------------

def _catch_rate(model_name, kind, names):
    model, missed, n = get_model(model_name), [], 0
    for name in names:
        if model_name not in _in_domain(name):
            continue
        ref = _ref(name)
        n += 1
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", BinAverageWarning)  # the NaN mutant's bins never converge
            mutant = Mutant(model, kind, ref.x_edges)
            meas = measure_pair(mutant, ref)
        if not check(mutant, ref, RECORDS[(name, model_name)], meas):
            missed.append(name)
    return n, missed


@pytest.mark.parametrize("kind", list(MUTATIONS))
@pytest.mark.parametrize("model_name", MODELS)
def test_mutated_model_fails_on_a_stratified_subset(model_name, kind):
    """The mutant, through model_curve -> compare -> check, fails on at least 95% of a stratified
    subset (two scenes of every regime) where the model is in its domain."""
    n, missed = _catch_rate(model_name, kind, _subset())
    assert n > 0 and len(missed) <= 0.05 * n, f"{MUTATIONS[kind]} passes on {len(missed)} of {n}: {missed}"


@pytest.mark.slow
@pytest.mark.parametrize("kind", list(MUTATIONS))
@pytest.mark.parametrize("model_name", MODELS)
def test_mutated_model_fails_on_the_whole_catalogue(model_name, kind):
    """As above, on every stored scene where the model is in its domain."""
    n, missed = _catch_rate(model_name, kind, STORED)
    assert n > 0 and len(missed) <= 0.05 * n, f"{MUTATIONS[kind]} passes on {len(missed)} of {n}: {missed}"
