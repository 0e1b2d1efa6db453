"""Answer (c): the tracer's pencil-beam map convolved with the disk (montecarlo.disk_source)."""

import math

import numpy as np
import pytest
from scipy import integrate, stats

from bssrdf_ref import Medium
from bssrdf_ref.integrate import gauss_panels
from bssrdf_ref.models import get_model
from bssrdf_ref.render import Frame, Light, exitance_image
from montecarlo.disk_source import (aligned_map, convolve_map, default_oversample, rectangle_disk_overlap,
                                    trace_disk_image)


def _overlap_by_chords(x0, x1, y0, y1, r):
    def chord(x):
        s = math.sqrt(max(r * r - x * x, 0.0))
        return max(0.0, min(y1, s) - max(y0, -s))
    lo, hi = max(x0, -r), min(x1, r)
    if hi <= lo:
        return 0.0
    kinks = [k * math.sqrt(r * r - y * y) for y in (y0, y1) if abs(y) < r for k in (-1, 1)]
    kinks = [k for k in kinks if lo < k < hi]  # where the circle crosses y0 or y1
    return integrate.quad(chord, lo, hi, points=kinks or None, epsabs=1e-13, epsrel=1e-12, limit=200)[0]


def test_overlap_area_is_exact():
    rng = np.random.default_rng(3)
    for _ in range(200):
        x0, y0 = rng.uniform(-1.5, 1.2, 2)
        x1, y1 = x0 + rng.uniform(0.01, 1.5), y0 + rng.uniform(0.01, 1.5)
        got = float(rectangle_disk_overlap(x0, x1, y0, y1, 1.0))
        assert got == pytest.approx(_overlap_by_chords(x0, x1, y0, y1, 1.0), abs=1e-10)


def test_overlaps_of_a_grid_add_up_to_the_disk():
    e = np.linspace(-1.3, 1.3, 27)
    X0, Y0 = np.meshgrid(e[:-1], e[:-1], indexing="ij")
    a = rectangle_disk_overlap(X0, X0 + 0.1, Y0, Y0 + 0.1, 1.2)
    assert a.sum() == pytest.approx(math.pi * 1.44, rel=1e-12)
    assert np.all((a >= -1e-15) & (a <= 0.01 + 1e-15))


def test_aligned_map_has_pixel_centres_on_bin_corners():
    fr, light = Frame(2.0, 8), Light("disk", 1.3)
    mp = aligned_map(fr, light, 3)
    e = mp.x.edges
    for c in fr.centres:
        assert np.min(np.abs(e - c)) < 1e-12
    assert e[0] <= fr.centres[0] - light.radius and e[-1] >= fr.centres[-1] + light.radius


def _bin_averages(model, medium, theta, mp, order=6):
    xn, xw = gauss_panels(mp.x.edges, order)
    X, Y = np.meshgrid(xn, xn, indexing="ij")
    n = mp.x.n
    s = (model.rd(medium, X, Y, theta) * np.outer(xw, xw)).reshape(n, order, n, order).sum((1, 3))
    return s / mp.x.width ** 2


def test_convolution_of_exact_bin_averages_matches_the_quadrature():
    """The one approximation of (c), splitting the rim's bins by area, measured on a model whose
    exact image is known: <= 0.5% at every pixel for h = ℓ/16, falling as h² (a ratio of 3 to 5
    between h and h/2)."""
    m = Medium(1.0, 0.1)
    model = get_model("directional-dipole")
    light, fr = Light("disk", 1.5, 45.0), Frame(3.0, 12)
    ref = exitance_image(model, m, light, fr)
    err = []
    for s in (4, 8):
        mp = aligned_map(fr, light, s)
        rd = _bin_averages(model, m, 45.0, mp)
        img, se = convolve_map(rd, np.zeros_like(rd), fr, light, s)
        assert np.all(se == 0)
        err.append(np.max(np.abs(img - ref) / ref))
    assert err[1] < 5e-3
    assert 3.0 < err[0] / err[1] < 5.0


def test_large_disk_centre_sees_the_tracer_total():
    """At the centre of a disk of 12 diffusion lengths (σs = σa = 1) M equals the pencil beam's
    total diffuse reflectance (the light from beyond the disk is ~1e-6 of it): z-test with both
    standard errors, |z| < 4.5 (false failure ~1e-5)."""
    m = Medium(1.0, 1.0)
    light = Light("disk", 12.0 / m.sigma_tr, 30.0)
    fr = Frame(0.2, 1)
    d = trace_disk_image(m, light, fr, photons=40_000, seed=4, oversample=4)
    z = (d.image[0, 0] - d.total) / math.hypot(d.stderr[0, 0], d.total_stderr)
    assert abs(z) < 4.5, (d.image[0, 0], d.total, z)


def test_two_seeds_agree_within_the_propagated_errors():
    """Independent traces differ by no more than their propagated standard errors allow. Pixels
    whose disks overlap share map bins and are correlated, so the test uses the four pixels
    (1, 1), (1, 6), (6, 1), (6, 6): 2.5 apart, more than the disk's diameter (2) plus a bin,
    they share none. Their sum of z² against chi-square(4), one-sided: the propagated error is an
    upper bound (multinomial counts, module docstring), which makes the false-failure rate at most
    1e-4; for the same reason a lower bound would have no stated rate and is not tested."""
    m = Medium(1.0, 0.3)
    light, fr = Light("disk", 1.0, 45.0), Frame(2.0, 8)
    a = trace_disk_image(m, light, fr, photons=20_000, seed=1)
    b = trace_disk_image(m, light, fr, photons=20_000, seed=2, frames=2)
    z = (a.image - b.image) / np.hypot(a.stderr, b.stderr)
    c = fr.centres
    pick = np.ix_([1, 6], [1, 6])
    assert c[6] - c[1] > 2 * light.radius + 2 * fr.spacing / default_oversample(m, fr)
    assert np.sum(z[pick] ** 2) < stats.chi2.isf(1e-4, 4), z[pick]


def test_sky_and_bad_input():
    m = Medium(1.0, 0.3)
    with pytest.raises(ValueError, match="collimated disk"):
        trace_disk_image(m, Light("sky", 1.0), Frame(1.0, 4), photons=1000)
    with pytest.raises(ValueError, match="photons"):
        trace_disk_image(m, Light("disk", 1.0), Frame(1.0, 4), photons=10)
    with pytest.raises(ValueError, match="aligned_map"):
        convolve_map(np.zeros((3, 3)), np.zeros((3, 3)), Frame(1.0, 4), Light("disk", 1.0))
