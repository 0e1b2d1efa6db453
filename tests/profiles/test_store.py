"""profiles: the catalogue, the store (atomic, checked against the catalogue) and the metrics."""

import numpy as np
import pytest

import profiles
import profiles.catalogue as scenes_mod
from bssrdf_ref.models import get_model
from montecarlo import variance
from profiles.store import reference_path

TINY = """
[defaults]
seed = 5
batches = 32
x_max = 4.0
bin_width = 0.5
strip_width = 0.5

[scene.tiny-a]
regime = "high-albedo"
theta_i = 0.0
photons = 6400
medium = { sigma_s = 1.0, sigma_a = 0.1, g = 0.0, eta = 1.0 }
tallies = ["plane", "radial", "total"]

[scene.tiny-b]
regime = "oblique"
theta_i = 45.0
photons = 6400
medium = { sigma_s = 1.0, sigma_a = 0.1, g = 0.0, eta = 1.3 }
"""


@pytest.fixture
def tiny(tmp_path, monkeypatch):
    cat = tmp_path / "scenes.toml"
    cat.write_text(TINY)
    monkeypatch.setattr(scenes_mod, "CATALOGUE", cat)
    data = tmp_path / "data"
    return data


def test_the_real_catalogue_is_valid():
    cat = profiles.scenes()
    assert len(cat) >= 60
    regimes = {s.regime for s in cat.values()}
    assert {"high-albedo", "mid-albedo", "low-albedo", "oblique", "grazing", "stress", "anisotropic", "slab",
            "sphere"} == regimes
    assert all((s.regime == "slab") == (s.geometry.kind == "slab") for s in cat.values())
    assert all((s.regime == "sphere") == (s.geometry.kind == "sphere") for s in cat.values())
    for s in cat.values():
        spec = s.tally_spec()
        assert (spec.plane_nee if s.plane_estimator == "nee" else spec.plane_strip) is not None
        assert ("radial" in s.tallies) == (spec.radial is not None)
        if "radial" in s.tallies:
            assert s.theta_i == 0.0  # a radial profile is Rd(x, 0) only at normal incidence


def test_every_stored_reference_still_matches_its_scene():
    """Every stored reference loads (intact, inputs hash and scene match), was traced with the
    estimator its scene names (montecarlo.estimators.choose) and to its scene's target, and
    records how far it got."""
    names = [n for n in profiles.scene_names() if reference_path(n).exists()]
    assert len(names) >= 100
    assert profiles.stored() == names
    for n in names:
        ref = profiles.load(n)
        sc = ref.scene
        assert ref.plane_tally == ("plane_nee" if sc.plane_estimator == "nee" else "plane_strip")
        if sc.plane_estimator == "nee":
            assert ref.result.tallies.plane_nee.method == sc.nee_method
        assert (ref.result.options.get("variance") is not None) == (sc.variance is not None)
        tg = ref.result.stats["target"]
        assert tg["error"] == sc.target().error and tg["stopped_by"] in ("target", "time_limit")
        assert tg["met"] or tg["stopped_by"] == "time_limit"


def test_bad_catalogue_entries_are_errors(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text('[scene.x]\nregime = "a"\nphotons = 10\nseed = 1\nmaterial = "marble"\n'
                   'channel = "r"\nmedium = { sigma_s = 1.0, sigma_a = 0.1 }\n')
    with pytest.raises(ValueError, match="either medium"):
        profiles.scenes(bad)
    with pytest.raises(ValueError, match="scene must be one of"):
        profiles.scene("no-such-scene")


def test_regenerate_is_resumable_and_load_checks_the_catalogue(tiny, monkeypatch):
    log = []
    assert profiles.regenerate(data_dir=tiny, progress=False, log=log.append) == ["tiny-a", "tiny-b"]
    assert profiles.regenerate(data_dir=tiny, progress=False, log=log.append) == []  # kept
    assert "up to date, kept" in log[-1]
    ref = profiles.load("tiny-a", tiny)
    x, rd, err = ref.profile()
    assert np.allclose(x / ref.scene.medium.mean_free_path, np.arange(-4, 4.01, 0.5)) and np.all(err >= 0)  # mfp units
    assert profiles.stored(tiny) == ["tiny-a", "tiny-b"]
    # the catalogue changes under a stored file: loading says so instead of using stale data
    cat = scenes_mod.CATALOGUE
    cat.write_text(TINY.replace("photons = 6400\nmedium = { sigma_s = 1.0, sigma_a = 0.1, g = 0.0, eta = 1.0 }",
                                "photons = 12800\nmedium = { sigma_s = 1.0, sigma_a = 0.1, g = 0.0, eta = 1.0 }"))
    scenes_mod._load.cache_clear()
    with pytest.raises(ValueError, match="does not match scene 'tiny-a'.*photons"):
        profiles.load("tiny-a", tiny)
    scenes_mod._load.cache_clear()


TARGETED = """
[defaults]
seed = 5
batches = 32
x_max = 3.0
bin_width = 0.5

[scene.tiny-t]
regime = "oblique"
theta_i = 30.0
medium = { sigma_s = 1.0, sigma_a = 0.3, g = 0.0, eta = 1.0 }
target = { error = 0.05, fraction = 0.9, x_min = 0.5 }
plane_estimator = "strip"
variance = "splitting"
"""


def _catalogue(tmp_path, monkeypatch, text: str):
    """(catalogue path, data directory): ``text`` as the catalogue, its cache cleared."""
    cat = tmp_path / "scenes.toml"
    cat.write_text(text)
    monkeypatch.setattr(scenes_mod, "CATALOGUE", cat)
    scenes_mod._load.cache_clear()
    return cat, tmp_path / "data"


def test_a_scene_with_a_target(tmp_path, monkeypatch):
    """A scene carries a target instead of a photon count: the stored run meets it, records it,
    and no longer matches once the target changes."""
    cat, data = _catalogue(tmp_path, monkeypatch, TARGETED)
    try:
        sc = profiles.scene("tiny-t")
        assert sc.photons is None and sc.target().error == 0.05
        assert sc.target().r_min == pytest.approx(0.5 * sc.medium.mean_free_path)
        assert "5% in 90% of bins" in sc.describe()
        profiles.regenerate(data_dir=data, progress=False, log=lambda s: None)
        ref = profiles.load("tiny-t", data)
        assert ref.plane_tally == "plane_strip" and ref.result.options["variance"]["method"] == "splitting"
        tg = ref.result.stats["target"]
        assert tg["met"] and tg["error_reached"] <= 0.05
        x, v, e = ref.profile()
        ax = np.abs(x) / sc.medium.mean_free_path
        use = (ax >= 0.5) & (ax <= 3.0 + 1e-9) & (v >= 1e-8)
        assert np.mean((e[use] / v[use] <= 0.05) & ~ref.heavy_tail()[use]) >= 0.9
        cat.write_text(TARGETED.replace("error = 0.05", "error = 0.04"))
        scenes_mod._load.cache_clear()
        with pytest.raises(ValueError, match="does not match scene 'tiny-t'.*target"):
            profiles.load("tiny-t", data)
        for changed in ('variance = "none"', 'variance = { method = "splitting", kappa = 0.5 }'):
            cat.write_text(TARGETED.replace('variance = "splitting"', changed))
            scenes_mod._load.cache_clear()
            with pytest.raises(ValueError, match="does not match scene 'tiny-t'.*variance"):
                profiles.load("tiny-t", data)
        cat.write_text(TARGETED.replace('variance = "splitting"', 'variance = "magic"'))
        scenes_mod._load.cache_clear()
        with pytest.raises(ValueError, match="scene tiny-t: variance"):
            profiles.scenes()
        cat.write_text(TARGETED.replace("target = { error = 0.05, fraction = 0.9, x_min = 0.5 }",
                                        "target = { error = 0.05, reach = 3 }"))
        scenes_mod._load.cache_clear()
        with pytest.raises(ValueError, match="target must be a table"):
            profiles.scenes()
    finally:
        scenes_mod._load.cache_clear()


def _refused(cat, key: str, bads) -> None:
    """Each of ``bads`` as the catalogue's ``key`` is refused when the catalogue loads, naming it."""
    for bad in bads:
        cat.write_text(TARGETED.replace("[scene.tiny-t]", f"{key} = {bad}\n\n[scene.tiny-t]"))
        scenes_mod._load.cache_clear()
        with pytest.raises(ValueError, match=f"scene tiny-t: target {key}"):
            profiles.scenes()

def test_a_total_target_is_part_of_the_reference_it_judges(tmp_path, monkeypatch):
    """A total target added to the catalogue makes a reference traced without one stale (there
    is no reading of older targets: the store was migrated once, profiles.migrate); a run traced
    with it records it and meets it, and a changed total target makes it stale again."""
    cat, data = _catalogue(tmp_path, monkeypatch, TARGETED)
    try:
        profiles.regenerate(data_dir=data, progress=False, log=lambda s: None)
        assert "total_error" not in profiles.load("tiny-t", data).result.options["target"]
        cat.write_text(TARGETED.replace("[scene.tiny-t]", "total_error = 0.05\n\n[scene.tiny-t]"))
        scenes_mod._load.cache_clear()
        with pytest.raises(ValueError, match="does not match scene 'tiny-t'.*target"):
            profiles.load("tiny-t", data)
        profiles.regenerate(data_dir=data, progress=False, log=lambda s: None)
        new = profiles.load("tiny-t", data)
        assert new.result.options["target"]["total_error"] == 0.05 and new.target_record()["met"]
        assert new.total_stderr / new.total <= 0.05
        cat.write_text(TARGETED.replace("[scene.tiny-t]", "total_error = 0.04\n\n[scene.tiny-t]"))
        scenes_mod._load.cache_clear()
        with pytest.raises(ValueError, match="does not match scene 'tiny-t'.*target"):
            profiles.load("tiny-t", data)
        _refused(cat, "total_error", ("0", "1.5", '"tight"'))
    finally:
        scenes_mod._load.cache_clear()



def test_a_flag_target_makes_older_references_stale_and_is_judged_in_the_record(tmp_path, monkeypatch):
    """Unlike a total target, a flag target changes which photons a run traces (it may trace on),
    so a reference traced without one is stale when the catalogue adds it; traced again, it
    records the allowance, meets it, and a record whose flags exceed it is below target in
    "flags" (the record judged as stored, with the allowance rounded down)."""
    cat, data = _catalogue(tmp_path, monkeypatch, TARGETED)
    try:
        profiles.regenerate(data_dir=data, progress=False, log=lambda s: None)
        cat.write_text(TARGETED.replace("[scene.tiny-t]", "max_flagged = 0.0\n\n[scene.tiny-t]"))
        scenes_mod._load.cache_clear()
        assert profiles.scene("tiny-t").target().max_flagged == 0.0
        with pytest.raises(ValueError, match="does not match scene 'tiny-t'.*target"):
            profiles.load("tiny-t", data)
        assert profiles.regenerate(data_dir=data, progress=False, log=lambda s: None) == ["tiny-t"]
        ref = profiles.load("tiny-t", data)
        tg = ref.target_record()
        assert tg["max_flagged"] == 0.0 and tg["bins_flagged"] == 0 and tg["met"] and tg["below"] == []
        ref.result.stats["target"] = {**ref.result.stats["target"], "bins_flagged": 1, "met": False}
        assert ref.target_record()["below"] == ["flags"]
        _refused(cat, "max_flagged", ("1.0", "-0.1", '"few"'))
    finally:
        scenes_mod._load.cache_clear()

ADJOINT = TINY.replace("[scene.tiny-a]", "[scene.tiny-w]\nvariance = \"adjoint\"\nregime = \"oblique\"\ntheta_i = 30.0\n"
                       "photons = 3200\nmedium = { sigma_s = 1.0, sigma_a = 0.1, g = 0.0, eta = 1.0 }\n\n[scene.tiny-a]")


def test_a_reference_with_windows_stays_current_where_exp_differs_in_the_last_bit(tmp_path, monkeypatch):
    """The staleness check compares a run's windows by value, not by the digest of their bits: the
    windows' last bits depend on the machine's ``exp`` (numpy's AVX-512 loops differ from libm by an
    ulp), and a reference must not read as stale on such a machine. The bins' part of the dipole
    adjoint scaled by 1 + 4 ulp changes the digest and keeps the reference; scaled by 1 + 1e-6 (an
    importance that changed), the reference is stale."""
    from montecarlo.variance import adjoint
    _, data = _catalogue(tmp_path, monkeypatch, ADJOINT)
    try:
        profiles.regenerate(["tiny-w"], data_dir=data, progress=False, log=lambda s: None)
        ref = profiles.load("tiny-w", data)
        digest = ref.result.options["variance"]["windows"]
        sc = ref.scene
        bins = adjoint._bin_sum
        for scale, stale in ((1 + 4 * 2.0 ** -52, False), (1 + 1e-6, True)):
            monkeypatch.setattr(adjoint, "_bin_sum", lambda *a, s=scale: bins(*a) * s)
            assert variance.record(sc.variance, sc.medium, sc.tally_spec(), sc.theta_i)["windows"] != digest
            if stale:
                with pytest.raises(ValueError, match="does not match scene 'tiny-w'.*variance"):
                    profiles.load("tiny-w", data)
            else:
                assert profiles.load("tiny-w", data).result.options["variance"]["windows"] == digest
        monkeypatch.setattr(adjoint, "_bin_sum", bins)
        assert profiles.load("tiny-w", data) is not None
    finally:
        scenes_mod._load.cache_clear()


def test_windows_close_to_tells_rounding_from_a_change():
    """``WeightWindows.close_to``: equal up to rtol in every bound and equal in the rest."""
    from bssrdf_ref import Medium
    from montecarlo import TallySpec
    ww = variance.configuration("adjoint").windows(Medium(1.0, 0.1), TallySpec.default(), 30.0)
    def like(lower, **kw):
        opts = dict(upper_bound_ratio=4.0, max_split=ww.max_split, max_stack=ww.max_stack, max_tracks=ww.max_tracks,
                    checkpoint_step=ww.checkpoint_step)
        return variance.WeightWindows(ww.mesh, lower, **{**opts, **kw})

    same = like(ww.lower_bounds * (1 + 2e-16), checkpoint_step=ww.checkpoint_step * (1 + 4e-16))
    assert same.digest() != ww.digest() and ww.close_to(same) and same.close_to(ww)
    one_cell = ww.lower_bounds.copy()
    one_cell[7] *= 1.001
    for other in (like(one_cell), like(ww.lower_bounds, max_tracks=ww.max_tracks + 1),
                  like(ww.lower_bounds, upper_bound_ratio=3.0), like(ww.lower_bounds, checkpoint_step=None),
                  like(ww.lower_bounds, checkpoint_step=ww.checkpoint_step * 1.001)):
        assert not ww.close_to(other)
    assert not ww.close_to("windows")


def test_the_catalogue_asks_every_target_scene_for_its_total():
    """The catalogue-wide default: 0.2% on every total."""
    cat = profiles.scenes()
    assert all(s.target().total_error == 0.002 for s in cat.values() if s.target() is not None)


def test_missing_and_corrupt_references_are_errors(tiny):
    with pytest.raises(ValueError, match="no stored reference"):
        profiles.load("tiny-a", tiny)
    profiles.regenerate(["tiny-a"], data_dir=tiny, progress=False, log=lambda s: None)
    path = reference_path("tiny-a", tiny)
    path.write_bytes(path.read_bytes()[:-100])
    with pytest.raises(ValueError):
        profiles.load("tiny-a", tiny)


def test_compare_metrics_by_hand(tiny):
    profiles.regenerate(["tiny-b"], data_dir=tiny, progress=False, log=lambda s: None)
    ref = profiles.load("tiny-b", tiny)
    x, rd, err = ref.profile()
    # a curve 10% high everywhere: max = RMS = 10% on the bins that pass the stderr, heavy-tail and range cuts
    c = profiles.compare(rd * 1.1, ref, total=ref.total * 1.1, max_rel_stderr=1.0)
    assert c.max_rel_error == pytest.approx(0.1) and c.rms_rel_error == pytest.approx(0.1)
    assert c.total_rel_error == pytest.approx(0.1)
    ax = np.abs(x) / ref.scene.medium.mean_free_path
    assert c.bins == np.sum((ax >= 0.5) & (ax <= 16) & (rd > 0) & ~ref.heavy_tail())
    with pytest.raises(ValueError, match="one value per reference bin"):
        profiles.compare(rd[:-1], ref)


def test_model_curve_is_the_bin_average(tiny):
    profiles.regenerate(["tiny-b"], data_dir=tiny, progress=False, log=lambda s: None)
    ref = profiles.load("tiny-b", tiny)
    model = get_model("directional-dipole")
    curve = profiles.model_curve(model, ref)
    e, w, sc = ref.x_edges, ref.strip_width, ref.scene
    k = 3  # brute-force midpoint average over one bin rectangle
    xs = np.linspace(e[k], e[k + 1], 401)[:-1] + (e[k + 1] - e[k]) / 800
    ys = np.linspace(-w / 2, w / 2, 101)[:-1] + w / 200
    brute = model.rd(sc.medium, xs[:, None], ys[None, :], sc.theta_i).mean()
    assert curve[k] == pytest.approx(brute, rel=1e-4)


@pytest.mark.parametrize("key, value, named", [("tallies", '["plane", "map"]', "'map'"),
                                               ("tallys", '["plane"]', "'tallys'")])
def test_a_catalogue_key_that_nothing_reads_is_refused_naming_it(tmp_path, monkeypatch, key, value, named):
    """A tally that no reference keeps (``map``: the catalogue once took it and ignored it) and an
    unknown key are refused when the catalogue loads, each named."""
    cat, _ = _catalogue(tmp_path, monkeypatch, TARGETED.replace('variance = "splitting"', f"{key} = {value}"))
    try:
        with pytest.raises(ValueError, match=f"scene tiny-t: .*{named}"):
            profiles.scenes()
    finally:
        scenes_mod._load.cache_clear()
