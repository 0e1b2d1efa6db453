"""Answer (c) of issue 9: the photon tracer's exitance image of the lit disk (collimated light).

Method: the pencil beam's 2D map, traced fresh by :func:`montecarlo.simulate`, convolved with the
disk. The half-space is linear and translation invariant, so the image of a source of power
density 1 on the disk is exactly the convolution of the pencil beam's Rd with the disk:

    M(xo) = ∫_{|xo - u| <= R} Rd(u) du = Σ_bins ∫_bin Rd(u) 1[|xo - u| <= R] du.

The map's bins are a lattice of pitch h = (pixel pitch)/``oversample`` whose corners include
every pixel centre, and the map covers every offset xo - xi of the frame, so each pixel's sum
runs over the same bins. A bin wholly inside or outside the disk about xo contributes its exact
integral (bin average x area); only the bins that the disk's rim cuts are split, in proportion
to their exact overlap area with the disk (:func:`rectangle_disk_overlap`), as if Rd were uniform
inside them. That split is the one approximation. It errs only at the pixels whose disk's rim
passes near the entry point, where the pencil beam's Rd is singular (low scattering orders):
measured by binning the same photons finer (:func:`default_oversample`) and by feeding the same
convolution a model's exact bin averages (tests/montecarlo/test_disk_source.py).

Why not a finite source traced directly: :func:`simulate` traces a pencil beam at the origin,
and the convolution is the same estimator with the entry points integrated out exactly instead
of sampled, so it has less variance for the same photons.

Standard errors: Var M = Σ overlap² Var(bin average). The map scores each photon's exit in one
bin (multinomial counts), whose negative covariances make this an upper bound.

The uniform sky is not traced here: the tracer's beam is collimated (θi fixed per run).
"""

from __future__ import annotations

import math
import sys
import time
from dataclasses import dataclass

import numpy as np
from scipy import signal

from bssrdf_ref.medium import Medium
from bssrdf_ref.render.scene import Frame, Light

from .simulate import simulate
from .tallies import Map2D, TallySpec

__all__ = ["rectangle_disk_overlap", "aligned_map", "convolve_map", "DiskImage", "default_oversample",
           "trace_disk_image"]


def _quadrant_area(x, y, radius):
    """Area of the disk |u| <= R inside [0, x] x [0, y], oriented (odd in x and in y)."""
    sx, sy = np.sign(x), np.sign(y)
    x = np.minimum(np.abs(x), radius)
    y = np.minimum(np.abs(y), radius)
    r2 = radius * radius
    u = np.sqrt(np.maximum(r2 - y * y, 0.0))  # where the circle's height equals y
    u = np.minimum(u, x)

    def seg(t):  # ∫_0^t sqrt(R² - s²) ds
        return 0.5 * (t * np.sqrt(np.maximum(r2 - t * t, 0.0)) + r2 * np.arcsin(np.clip(t / radius, -1.0, 1.0)))

    return sx * sy * (y * u + seg(x) - seg(u))


def rectangle_disk_overlap(x0, x1, y0, y1, radius: float) -> np.ndarray:
    """Exact area of [x0, x1] x [y0, y1] inside the disk |u| <= ``radius`` centred on the origin.

    Examples
    --------
    >>> round(float(rectangle_disk_overlap(-2, 2, -2, 2, 1.0)), 12) == round(math.pi, 12)
    True
    >>> round(float(rectangle_disk_overlap(0, 0.5, 0, 0.5, 1.0)), 12)
    0.25
    """
    return (_quadrant_area(x1, y1, radius) - _quadrant_area(x0, y1, radius)
            - _quadrant_area(x1, y0, radius) + _quadrant_area(x0, y0, radius))


@dataclass(frozen=True)
class _Lattice:
    """The map's bin lattice for a frame and a disk: pitch h, margin k0 bins, J bins per radius."""

    h: float
    oversample: int
    half_bins: int  # J = ceil(R / h)
    margin: int  # k0 = J + 1
    n: int  # bins per axis

    @classmethod
    def make(cls, frame: Frame, light: Light, oversample: int) -> "_Lattice":
        if isinstance(oversample, bool) or int(oversample) != oversample or oversample < 1:
            raise ValueError(f"oversample must be an integer >= 1; got {oversample!r}")
        s = int(oversample)
        h = frame.spacing / s
        J = int(math.ceil(light.radius / h - 1e-9))
        k0 = J + 1
        return cls(h, s, J, k0, (frame.pixels - 1) * s + 2 * k0)

    def grid(self, frame: Frame) -> tuple[float, float, int]:
        lo = frame.centres[0] - self.margin * self.h
        return (lo, lo + self.n * self.h, self.n)


def aligned_map(frame: Frame, light: Light, oversample: int = 2) -> Map2D:
    """The square Map2D whose bin corners include every pixel centre and that covers every
    offset between a pixel centre and a point of the disk."""
    g = _Lattice.make(frame, light, oversample).grid(frame)
    return Map2D(g, g)


def _kernel(lat: _Lattice, radius: float) -> np.ndarray:
    j = np.arange(-lat.half_bins, lat.half_bins + 1) * lat.h  # bin edges about a lattice point
    X0, Y0 = np.meshgrid(j[:-1], j[:-1], indexing="ij")
    return rectangle_disk_overlap(X0, X0 + lat.h, Y0, Y0 + lat.h, radius)


def convolve_map(rd: np.ndarray, rd_stderr: np.ndarray, frame: Frame, light: Light,
                 oversample: int = 2) -> tuple[np.ndarray, np.ndarray]:
    """The disk image (M, standard error), each P x P indexed [iy, ix], from the bin averages
    ``rd[ix, iy]`` (and their standard errors) of the map :func:`aligned_map` describes."""
    lat = _Lattice.make(frame, light, oversample)
    rd, rd_stderr = np.asarray(rd, float), np.asarray(rd_stderr, float)
    if rd.shape != (lat.n, lat.n) or rd_stderr.shape != rd.shape:
        raise ValueError(f"the map must be the {lat.n} x {lat.n} bins of aligned_map(frame, light, {oversample}); "
                         f"got {rd.shape}")
    A = _kernel(lat, light.radius)
    m = signal.correlate(rd, A, mode="valid")
    v = signal.correlate(rd_stderr ** 2, A ** 2, mode="valid")
    idx = 1 + np.arange(frame.pixels) * lat.oversample  # out[i] is the lattice point i + J
    pick = np.ix_(idx, idx)
    return m[pick].T.copy(), np.sqrt(np.maximum(v[pick], 0.0)).T.copy()


@dataclass
class DiskImage:
    """The tracer's disk image: mean over ``frames`` runs of ``photons`` photons each."""

    image: np.ndarray
    stderr: np.ndarray
    total: float  # diffuse reflectance of the pencil beam (tracer), mean over frames
    total_stderr: float
    photons: int
    frames: int
    seconds: float
    seeds: list
    oversample: int


def default_oversample(medium: Medium, frame: Frame, max_bins: int = 1024) -> int:
    """Bins per pixel pitch so that the bin is at most 1/16 of the mean free path ℓ = 1/σt', at
    least 2, and at most ``max_bins`` bins across the frame.

    Measured on tracer maps (the same 100,000 photons binned at h and at h/4; disk R = 1 mm,
    θi = 45°, frame [-3, 3]² mm on 36² pixels): at h = ℓ/8 the pixels whose centre lies on the rim
    differ by up to 4% (marble r) and 6% (skin1 b); at ℓ/16 the image's L2 difference is 0.17%
    (marble r), 0.37% (skin1 b), 0.54% (ketchup r), 0.72% (chicken1 b), below the images' own
    L2 noise (0.9%, 1.2%, 2.1%, 1.7%)."""
    s = math.ceil(16.0 * frame.spacing / min(medium.mean_free_path, 1.0 / medium.sigma_t))
    return int(max(2, min(s, max_bins // frame.pixels)))


def trace_disk_image(medium: Medium, light: Light, frame: Frame, photons: int, seed: int = 0, frames: int = 1,
                     oversample: int | None = None, threads: int | None = None, progress: bool = False) -> DiskImage:
    """Trace ``frames`` independent pencil-beam maps of ``photons`` photons at the light's θi and
    convolve each with the disk (module docstring); returns their mean.

    Frame k traces with the seed ``SeedSequence(seed, spawn_key=(k,)).generate_state(1)[0]``;
    ``oversample`` defaults to :func:`default_oversample`.
    """
    if not isinstance(light, Light) or not isinstance(frame, Frame):
        raise ValueError("light and frame must be a bssrdf_ref.render Light and Frame")
    if light.kind != "disk":
        raise ValueError("the photon tracer renders the collimated disk light only (its beam has one direction); "
                         "use a model for the sky")
    if isinstance(frames, bool) or int(frames) != frames or frames < 1:
        raise ValueError(f"frames K must be an integer >= 1; got {frames!r}")
    if isinstance(photons, bool) or int(photons) != photons or photons < 32:
        raise ValueError(f"photons per frame must be an integer >= 32 (one per batch); got {photons!r}")
    if oversample is None:
        oversample = default_oversample(medium, frame)
    tallies = TallySpec(map2d=aligned_map(frame, light, oversample))
    batches = min(64, int(photons))
    s1, v1, tot, tot_v, seeds = 0.0, 0.0, 0.0, 0.0, []
    bar = None
    if progress and sys.stderr.isatty():
        from tqdm import tqdm

        bar = tqdm(total=int(frames), unit="frame", desc="trace", leave=False)
    t0 = time.perf_counter()
    try:
        for k in range(int(frames)):
            sk = int(np.random.SeedSequence(seed, spawn_key=(k,)).generate_state(1)[0])
            res = simulate(medium, light.theta_i, int(photons), sk, tallies=tallies, threads=threads, progress=False,
                           batches=batches)
            _, _, rd, err = res.map2d()
            img, se = convolve_map(rd, err, frame, light, oversample)
            s1, v1 = s1 + img, v1 + se ** 2
            t, te = res.total()
            tot, tot_v = tot + t, tot_v + te ** 2
            seeds.append(sk)
            if bar is not None:
                bar.update(1)
    finally:
        if bar is not None:
            bar.close()
    K = int(frames)
    return DiskImage(s1 / K, np.sqrt(v1) / K, tot / K, math.sqrt(tot_v) / K, int(photons), K,
                     time.perf_counter() - t0, seeds, int(oversample))
