"""simulate(): input checks, stored record, units, and Ctrl-C returning the finished batches."""

import math
import os
import signal
import threading

import numpy as np
import pytest

from bssrdf_ref import Medium
from montecarlo import Map2D, PlaneStrip, Radial, TallySpec, simulate

M = Medium(1.0, 0.1)


@pytest.mark.parametrize("kw, match", [
    (dict(theta_i=90.0), "theta_i"),
    (dict(theta_i=-1.0), "theta_i"),
    (dict(theta_i=float("nan")), "theta_i"),
    (dict(photons=10), "photons"),
    (dict(photons=0), "photons"),
    (dict(seed=-3), "seed"),
    (dict(batches=16), "batches"),
    (dict(absorption="none"), "absorption"),
    (dict(boundary="mirror"), "boundary"),
    (dict(max_events=0), "max_events"),
    (dict(threads=10_000), "threads"),
    (dict(tallies="plane"), "tallies"),
    (dict(variance="yes"), "variance"),
    (dict(variance=True), "variance"),
])
def test_bad_input_names_the_parameter(kw, match):
    args = dict(medium=M, theta_i=0.0, photons=6400, seed=1, progress=False)
    args.update(kw)
    with pytest.raises(ValueError, match=match):
        simulate(**args)


def test_bad_tally_specs():
    with pytest.raises(ValueError, match="start < stop"):
        PlaneStrip((4, -4, 10))
    with pytest.raises(ValueError, match="width"):
        PlaneStrip((-4, 4, 10), width=0)
    with pytest.raises(ValueError, match="r start"):
        Radial((-1, 4, 10))
    with pytest.raises(ValueError, match="orders"):
        TallySpec(orders=0)


def test_record_and_units():
    """A uniform 2D map covering everything that escapes integrates to the total (units: per area)."""
    spec = TallySpec(map2d=Map2D((-60, 60, 60), (-60, 60, 60)), radial=Radial((0, 60, 30)))
    res = simulate(Medium(1.0, 1.0), 30.0, 6400, seed=2, tallies=spec, progress=False)
    x, y, v, e = res.map2d()
    area = (x[1] - x[0]) * (y[1] - y[0])
    assert v.sum() * area == pytest.approx(res.total()[0], rel=1e-9)
    r, rv, _ = res.radial_profile()
    edges = res.arrays["radial/r_edges"]
    assert np.sum(rv * np.pi * (edges[1:] ** 2 - edges[:-1] ** 2)) == pytest.approx(res.total()[0], rel=1e-9)
    for k in ("runtime_s", "scatterings", "photons_per_s", "events_per_s", "threads", "batches_done"):
        assert res.stats[k] > 0
    assert res.photons == 6400 and not res.partial and res.stats["batches_done"] == 64
    assert len(res.kernel_hash) == 16 and res.version
    assert np.all(np.isfinite(e)) and np.all(e >= 0)


def test_ctrl_c_returns_finished_batches():
    m = Medium(sigma_s=10.0, sigma_a=0.01, g=0.9)
    before = signal.getsignal(signal.SIGINT)  # default_int_handler; SIG_IGN under nohup
    timer = threading.Timer(1.0, lambda: os.kill(os.getpid(), signal.SIGINT))
    timer.start()
    try:
        res = simulate(m, 0.0, 2_000_000, seed=3, tallies=TallySpec(plane_strip=PlaneStrip((-4, 4, 8))),
                       progress=False, batches=256)
    finally:
        timer.cancel()
    assert res.partial
    assert 0 < res.photons < res.photons_requested
    assert res.stats["batches_done"] >= 1
    assert math.isfinite(res.total()[0])
    # the SIGINT handler from before the run is back
    assert signal.getsignal(signal.SIGINT) is before


def test_direction_histogram_and_orders():
    """The exit-direction histogram is per unit solid angle: Σ value dΩ = total; orders 1..K add up."""
    from montecarlo import DirectionHist

    spec = TallySpec(direction=DirectionHist(8, 6), plane_strip=PlaneStrip((-3, 3, 12)), orders=3)
    res = simulate(Medium(1.0, 0.2, g=0.3, eta=1.3), 20.0, 6400, seed=4, tallies=spec, progress=False)
    v, _ = res.value("direction")
    assert v.shape == (8, 6)
    assert v.sum() * (1 / 8) * (2 * np.pi / 6) == pytest.approx(res.total()[0], rel=1e-9)
    # eta = 1.3: light leaving into air has an exitance ~ cos(theta_o), so the histogram per
    # solid angle rises towards the normal
    assert v[-1].sum() > v[0].sum()
    parts = sum(res.value("plane_strip", o)[0] for o in ("order_1", "order_2", "order_3", "order_gt_3"))
    np.testing.assert_allclose(parts, res.value("plane_strip", "all")[0], rtol=1e-12)
    np.testing.assert_array_equal(res.value("plane_strip", "order_1")[0], res.value("plane_strip", "single")[0])
    assert set(res.tallies.views()) == {"all", "single", "multiple", "order_1", "order_2", "order_3", "order_gt_3"}
