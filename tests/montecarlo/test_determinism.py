"""The same seed gives bit-identical tallies at any thread count; another seed gives other numbers."""

import numba
import numpy as np
import pytest

from bssrdf_ref import Medium
from montecarlo import DirectionHist, Map2D, PlaneNEE, PlaneSector, PlaneStrip, Radial, TallySpec, simulate

SPEC = TallySpec(map2d=Map2D((-3, 3, 12), (-3, 3, 12)), radial=Radial((0, 5, 10)),
                 plane_strip=PlaneStrip((-5, 5, 20), 0.5), plane_sector=PlaneSector((-5, 5, 20), 10.0),
                 plane_nee=PlaneNEE((-5, 5, 20), 0.5), direction=DirectionHist(5, 4), orders=3)


@pytest.mark.parametrize("kw", [dict(), dict(absorption="implicit", boundary="split", variance="splitting"),
                                dict(variance="pilot")])
def test_bit_identical_across_threads(kw):
    """1 and 2 numba threads, even on one CPU (tests/conftest.py sets 2 threads: they oversubscribe);
    with pilot windows the learnt windows too (they come from the reduced sums only)."""
    assert numba.config.NUMBA_NUM_THREADS >= 2, "tests/conftest.py sets NUMBA_NUM_THREADS=2 before numba loads"
    m = Medium(sigma_s=2.0, sigma_a=0.1, g=0.6, eta=1.3)
    a = simulate(m, 40.0, 6_400, seed=11, tallies=SPEC, threads=1, progress=False, **kw)
    b = simulate(m, 40.0, 6_400, seed=11, tallies=SPEC, threads=2, progress=False, **kw)
    assert a.arrays.keys() == b.arrays.keys()
    for k in a.arrays:
        assert np.array_equal(a.arrays[k], b.arrays[k], equal_nan=True), k
    for k in ("scatterings", "boundary_hits", "tracks", "max_scatterings", "windows"):
        assert a.stats.get(k) == b.stats.get(k)
    c = simulate(m, 40.0, 6_400, seed=12, tallies=SPEC, threads=2, progress=False, **kw)
    assert not np.array_equal(a.arrays["plane_strip/all"], c.arrays["plane_strip/all"])


def test_tally_choice_does_not_change_the_walks():
    """Tallies draw from their own stream: adding the NEE tally leaves the analog tallies unchanged."""
    m = Medium(sigma_s=1.0, sigma_a=0.1)
    a = simulate(m, 0.0, 3_200, seed=5, tallies=TallySpec(plane_strip=PlaneStrip((-5, 5, 20))), progress=False)
    b = simulate(m, 0.0, 3_200, seed=5, tallies=TallySpec(plane_strip=PlaneStrip((-5, 5, 20)),
                                                          plane_nee=PlaneNEE((-5, 5, 20))), progress=False)
    assert np.array_equal(a.arrays["plane_strip/all"], b.arrays["plane_strip/all"])
    assert a.total() == b.total()


def test_a_batch_is_a_pure_function_of_its_inputs():
    """Batches traced one at a time (as separate tasks would) equal the same batches traced together."""
    from montecarlo.geometry import geometry_vector
    from montecarlo.kernel import launch_parameters
    from montecarlo.rng import batch_states
    from montecarlo.simulate import DEFAULTS, trace_batches
    from montecarlo.variance import Splitting

    m = Medium(sigma_s=1.0, sigma_a=0.05, g=0.3, eta=1.3)
    p = launch_parameters(m, 30.0, absorption=DEFAULTS["absorption"], boundary=DEFAULTS["boundary"],
                          w_min=DEFAULTS["w_min"], roulette_survival=DEFAULTS["roulette_survival"],
                          max_events=DEFAULTS["max_events"])
    layout = SPEC.layout()
    tg, gv = layout.vector, geometry_vector(None, m.eta)
    wp = Splitting().windows(m, SPEC).vector()
    states = batch_states(5, 4)
    n = np.full(4, 200, dtype=np.int64)
    diag, raw = trace_batches(p, gv, tg, wp, states, n, layout.shapes)
    for b in range(4):
        d1, r1 = trace_batches(p, gv, tg, wp, states[b:b + 1], n[b:b + 1], layout.shapes)
        assert np.array_equal(d1[0], diag[b])
        for k in raw:
            assert np.array_equal(r1[k][0], raw[k][b]), k
    assert np.array_equal(states, batch_states(5, 4))  # the caller's states are not advanced
