"""The stored lit-sphere traces (profiles.lit_spheres): each loads, is normalized as its docstring
says, and a stale or corrupt file is refused in one line."""

import math
import shutil

import numpy as np
import pytest

from profiles import lit_spheres


@pytest.mark.parametrize("radius, channel", lit_spheres.runs())
def test_each_stored_run_loads_and_is_normalized_per_unit_irradiance(radius, channel):
    """A bin holds M per unit irradiance, so Σ area x M over the whole sphere is the power that left
    as diffuse light, (escaped - unscattered) x πR² (the record's energy balance, the same photons):
    equal to 1e-9. The annuli cover the sphere, 0 to πR."""
    run = lit_spheres.load(radius, channel)
    e = run.edges
    assert e[0] == 0.0 and math.isclose(e[-1], math.pi * radius, rel_tol=1e-12)
    g = e / radius
    areas = 2.0 * math.pi * radius ** 2 * (np.cos(g[:-1]) - np.cos(g[1:]))
    value, se = run.exitance("all")
    en = run.record["energy"]
    diffuse = (en["escaped"][0] - en["unscattered"][0]) * math.pi * radius ** 2
    assert math.isclose(float(np.sum(areas * value)), diffuse, rel_tol=1e-9)
    assert np.all(se[value > 0] < value[value > 0])
    assert abs(en["escaped"][0] + en["absorbed"][0] + en["cut_off"][0] + en["specular"][0] - 1.0) < 1e-9
    single, _ = run.exitance("single")
    assert np.all(single <= value + 4 * se)


def test_a_stale_or_corrupt_run_is_refused(tmp_path, monkeypatch):
    src = lit_spheres.run_path(10.0, "g")
    shutil.copy(src, tmp_path / src.name)
    assert lit_spheres.load(10.0, "g", tmp_path).radius == 10.0
    with np.load(src) as z:
        arrays = {k: z[k] for k in z.files}
    arrays["all/value"] = arrays["all/value"] * 1.01
    np.savez(tmp_path / src.name, **arrays)
    with pytest.raises(ValueError, match="do not match their checksums"):
        lit_spheres.load(10.0, "g", tmp_path)
    monkeypatch.setitem(lit_spheres.PHOTONS, 10.0, 1000)
    with pytest.raises(ValueError, match="photons differ"):
        lit_spheres.load(10.0, "g")
    with pytest.raises(ValueError, match="lit-sphere run must be one of"):
        lit_spheres.definition(12.0, "g")
