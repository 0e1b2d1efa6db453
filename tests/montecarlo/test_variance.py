"""montecarlo.variance: the window object, the window step, the registry, and what a run records.

Unbiasedness of lateral splitting against the analog estimator is tested in test_estimators.py;
here: the pieces every technique shares.
"""

import math

import numpy as np
import pytest

from bssrdf_ref import Medium
from montecarlo import PlaneNEE, Radial, TallySpec, simulate, variance
from montecarlo.kernel import kernel_modules
from montecarlo.variance import Splitting, WeightWindows, WindowGenerator
from montecarlo.variance.splitting import LateralLevels, lateral_windows
from montecarlo.variance.windows import apply_window

M = Medium(1.0, 0.01)
SPEC = TallySpec(plane_nee=PlaneNEE((-8.25, 8.25, 33)))


def _mesh(levels=2):
    return LateralLevels(0.3, 0.0, 1.0, 8.0, 0.3, levels)


def test_windows_validate_their_fields():
    mesh = _mesh()
    ok = WeightWindows(mesh, np.full(5, 0.25), upper_bound_ratio=4.0)
    assert np.array_equal(ok.upper_bounds, np.full(5, 1.0))
    bad = [
        (dict(lower_bounds=np.full(4, 0.25), upper_bound_ratio=4.0), "one value per mesh cell"),
        (dict(lower_bounds=[0.25, 0.25, 0.0, 0.25, 0.25], upper_bound_ratio=4.0), "lower_bounds"),
        (dict(lower_bounds=np.full(5, np.nan), upper_bound_ratio=4.0), "lower_bounds"),
        (dict(lower_bounds=np.full(5, 0.25)), "exactly one"),
        (dict(lower_bounds=np.full(5, 0.25), upper_bounds=np.full(5, 1.0), upper_bound_ratio=4.0), "exactly one"),
        (dict(lower_bounds=np.full(5, 0.25), upper_bound_ratio=1.0), "upper_bound_ratio"),
        (dict(lower_bounds=np.full(5, 0.25), upper_bounds=np.full(5, 0.2)), "exceed"),
        (dict(lower_bounds=np.full(5, 0.25), upper_bound_ratio=4.0, survival_ratio=5.0), "survival_ratio"),
        (dict(lower_bounds=np.full(5, 0.25), upper_bound_ratio=4.0, survival_ratio=1.0), "survival_ratio"),
        (dict(lower_bounds=np.full(5, 0.25), upper_bound_ratio=4.0, max_split=1), "max_split"),
        (dict(lower_bounds=np.full(5, 0.25), upper_bound_ratio=4.0, max_split=2.5), "max_split"),
        (dict(lower_bounds=np.full(5, 0.25), upper_bound_ratio=4.0, max_stack=0), "max_stack"),
    ]
    for kw, match in bad:
        with pytest.raises(ValueError, match=match):
            WeightWindows(mesh, **kw)
    with pytest.raises(ValueError, match="mesh"):
        WeightWindows(object(), np.full(5, 0.25), upper_bound_ratio=4.0)


def test_windows_are_frozen_and_serialize_compare_and_digest():
    ww = lateral_windows(**Splitting().resolve(M, SPEC))
    with pytest.raises(AttributeError):
        ww.max_split = 3
    with pytest.raises(ValueError):
        ww.lower_bounds[0] = 1.0  # the arrays are read-only
    back = WeightWindows.from_dict(ww.to_dict())
    assert back == ww and back.digest() == ww.digest() and np.array_equal(back.vector(), ww.vector())
    other = WeightWindows(ww.mesh, ww.lower_bounds, upper_bounds=ww.upper_bounds, survival_ratio=2.0, max_split=63)
    assert other != ww and other.digest() != ww.digest()
    moved = lateral_windows(**{**Splitting().resolve(M, SPEC), "kappa": 0.3})
    assert moved != ww and moved.digest() != ww.digest()


def test_generator_methods_come_from_the_techniques():
    assert "lateral" in WindowGenerator.methods()
    gen = WindowGenerator("lateral", kappa=0.25)
    assert gen.generate(M, SPEC) == Splitting(kappa=0.25).windows(M, SPEC)
    with pytest.raises(ValueError, match="method"):
        WindowGenerator("magic-wand")


def test_apply_window_splits_conserving_weight_and_roulette_is_fair():
    """A split conserves weight exactly; roulette conserves it in expectation. 100000 draws of
    roulette at w / survival = 0.3: the mean weight after roulette is within 4.5 standard errors
    (0.0015) of w (false-failure rate below 1e-5); a survival weight 5% too high is 10 standard
    errors off."""
    rng = np.array([1, 2, 3, 4], dtype=np.uint64)
    n, w, bal = apply_window(10.0, 0.5, 2.0, 1.0, 64, 4096, rng)
    assert (n, w, bal) == (10, 1.0, 0.0)
    assert apply_window(10.0, 0.5, 2.0, 1.0, 4, 4096, rng)[:2] == (4, 2.5)  # max_split caps the copies
    assert apply_window(10.0, 0.5, 2.0, 1.0, 64, 5, rng)[:2] == (1, 10.0)  # no room on the stack: no split
    assert apply_window(1.0, 0.5, 2.0, 1.0, 64, 4096, rng) == (1, 1.0, 0.0)  # inside the window
    w0 = 0.3
    kept = []
    for _ in range(100_000):
        n, w, bal = apply_window(w0, 0.5, 2.0, 1.0, 64, 4096, rng)
        assert (n, w, bal) in ((1, 1.0, -(1.0 - w0)), (0, 0.0, w0))
        kept.append(w)
    kept = np.array(kept)
    se = kept.std(ddof=1) / math.sqrt(kept.size)
    assert abs(kept.mean() - w0) < 4.5 * se


def test_registry_arguments_and_records():
    assert variance.names() == list(variance.TECHNIQUES)
    assert variance.configuration(None) is None
    assert variance.configuration("splitting") == Splitting()
    cfg = Splitting(kappa=0.2)
    assert variance.configuration(cfg) is cfg
    for bad in ("yes", True, 1, {"method": "splitting"}):
        with pytest.raises(ValueError, match="variance"):
            variance.configuration(bad)
    assert variance.parse("none") is None
    assert variance.parse({"method": "splitting", "kappa": 0.2}) == cfg
    with pytest.raises(ValueError, match="method"):
        variance.parse({"method": "guessing"})
    with pytest.raises(ValueError, match="splitting options"):
        variance.parse({"method": "splitting", "kapa": 0.2})
    rec, wp = variance.prepare(cfg, M, SPEC)
    assert rec == {"method": "splitting", **cfg.resolve(M, SPEC), "windows": cfg.windows(M, SPEC).digest()}
    assert np.array_equal(wp, cfg.windows(M, SPEC).vector())


def test_a_run_records_its_technique_and_a_changed_window_changes_the_inputs_hash():
    from montecarlo.result import inputs_hash

    a = simulate(M, 0.0, 3200, 1, tallies=SPEC, progress=False, batches=32, variance="splitting")
    b = simulate(M, 0.0, 3200, 1, tallies=SPEC, progress=False, batches=32, variance=Splitting(kappa=0.2))
    c = simulate(M, 0.0, 3200, 1, tallies=SPEC, progress=False, batches=32)
    assert c.options["variance"] is None and a.options["variance"]["method"] == "splitting"
    h = {inputs_hash(r.medium, r.theta_i, r.photons_requested, r.seed, r.tallies, r.options) for r in (a, b, c)}
    assert len(h) == 3


def test_the_kernel_hash_covers_every_registered_technique():
    names = {m.__name__ for m in kernel_modules()}
    for m in variance.kernel_modules():
        assert m.__name__ in names
    assert {"montecarlo.rng", "montecarlo.phase", "montecarlo.tallies", "montecarlo.kernel"} <= names


def test_splitting_defaults():
    m = Medium(1.0, 0.01)
    plane = TallySpec(plane_nee=PlaneNEE((-16.25, 16.25, 65)))
    opts = Splitting().resolve(m, plane)
    assert opts["rho_max"] == 16.25 and opts["rho0"] == pytest.approx(m.mean_free_path)
    assert opts["kappa"] == pytest.approx(m.sigma_tr + math.log(16.25 / m.mean_free_path) / 16.25)
    assert opts["plane"] == opts["kappa"]  # a plane tally: importance falls away from y = 0
    both = TallySpec(radial=Radial((0, 16.5, 33)), plane_nee=PlaneNEE((-16.25, 16.25, 65)))
    assert Splitting().resolve(m, both)["plane"] == Splitting().resolve(m, both)["kappa"]  # serves the plane
    assert Splitting().resolve(m, TallySpec(radial=Radial((0, 16.5, 33))))["plane"] == 0.0
    assert Splitting(kappa=0.2, plane=0.1).resolve(m, plane)["kappa"] == 0.2
    with pytest.raises(ValueError, match="kappa"):
        Splitting(kappa=-1.0).resolve(m, plane)
    with pytest.raises(ValueError, match="max_level"):
        Splitting(max_level=61).resolve(m, plane)


@pytest.mark.parametrize("extra, word", [
    (["--variance", "guessing"], "--variance"),
    (["--variance", "splitting", "--split"], "--split"),
])
def test_trace_rejects_a_bad_variance_option_in_one_line(extra, word, tmp_path, capsys):
    from bssrdf_ref.cli import main

    code = main(["trace", "--sigma-s", "1", "--sigma-a", "0.1", "--photons", "6400", "--quiet",
                 "--output", str(tmp_path / "r.npz"), *extra])
    out, err = capsys.readouterr()
    assert code == 2 and len(err.strip().splitlines()) == 1 and word in err, err
    assert not (tmp_path / "r.npz").exists()


def test_trace_records_the_technique_asked_for(tmp_path, capsys):
    from bssrdf_ref.cli import main
    from montecarlo import Result

    from montecarlo.estimators import choose

    default = choose(Medium(1.0, 0.1), 0.0)["variance"]  # the rule's pick for the medium
    for flag, want in ((["--variance", "none"], None), (["--split"], "splitting"), ([], default)):
        path = tmp_path / f"r{len(flag)}{want}.npz"
        assert main(["trace", "--sigma-s", "1", "--sigma-a", "0.1", "--photons", "3200", "--batches", "32",
                     "--grid", "-2.25:2.25:9", "--quiet", "--output", str(path), *flag]) == 0
        rec = Result.load(path).options["variance"]
        assert (rec and rec["method"]) == want
