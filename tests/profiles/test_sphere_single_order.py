"""Every stored sphere reference's single order against the exact single scattering of a sphere
(issue 28's goal: chi-square/dof <= 1.5 over every sphere scene, worst |z| <= 5).

A stored reference keeps its strip tally's ``single`` order view; the exact bin averages are
:func:`bssrdf_ref.models.single_scattering_sphere.sphere_strip_averages`. Bins with a relative
standard error under 10% and not flagged heavy-tailed count. Pooled over the 36 scenes the test
holds the chi-square below its 1 - 1e-4 quantile and every |z| <= 5 (false-failure rate about 1e-4
plus 5.7e-7 per bin, about 1e-3 in all); a scene's own chi-square/dof, on 8-11 bins, exceeds 1.5 by
chance on about one scene in eight, so the per-scene values are printed (``pytest -s``), not
asserted. About 10 s.
"""

import numpy as np
from scipy import stats

from bssrdf_ref.models.single_scattering_sphere import sphere_strip_averages


def _scene_z(name):
    from profiles.store import load

    ref = load(name)
    sc = ref.scene
    _x, v, se = ref.profile("single")
    want = sphere_strip_averages(sc.medium, sc.geometry, ref.x_edges, ref.strip_width, sc.theta_i)
    ok = (se > 0) & (se < 0.1 * np.abs(v)) & ~np.asarray(ref.heavy_tail("single"), dtype=bool)
    return (v[ok] - want[ok]) / se[ok]


def test_every_stored_sphere_reference_holds_the_exact_single_order():
    from profiles.store import stored

    names = list(stored(geometry="sphere"))
    assert len(names) == 36
    zs = {n: _scene_z(n) for n in names}
    for n, z in zs.items():
        print(f"{n}: chi2/dof {np.sum(z * z) / max(len(z), 1):.2f} over {len(z)} bins, worst |z| {np.max(np.abs(z)):.2f}")
    z = np.concatenate(list(zs.values()))
    assert np.max(np.abs(z)) <= 5.0, np.max(np.abs(z))
    assert np.sum(z * z) < stats.chi2.ppf(1 - 1e-4, len(z)), (np.sum(z * z), len(z))
