"""Answer (b) of issue 9: the Monte Carlo estimator of Frisvad's slides, with rejection control,
accumulated progressively frame by frame.

The estimator (slides 3, 20, 21, with N = 1 direction per entry point) of the exitance at xo is

    M̂(xo) = (1/N) Σ_p Rd(xo - xi_p; ω_p) E(ω_p) / (pdf(xi_p) pdf(ω_p)) · 1[ξ < P_p] / P_p,

* entry points xi_p uniform on the lit disk, pdf(xi) = 1/A (slide 20's 1/A_l);
* directions: the collimated light's own direction (a δ in pdf(ω), E = 1 per unit area), or for
  the sky cosine-weighted ones, pdf(ω) = cos θ/π, so that L_i cos θ / pdf(ω) = 1 for the sky's
  radiance 1/π (slide 4's cancellation). Each sample therefore carries the transmitted power
  A (slide 20's "L_t = T12 L_i π A_l"; the models' Rd holds T12 and the exit integral of T21);
* rejection control (slide 19): the pair (xo, xi_p) is kept with probability
  P_p = exp(-σtr |xo - xi_p|) and divided by it (Russian roulette: unbiased since P_p > 0), so
  the BSSRDF is evaluated only for the pairs kept; without it P_p = 1.

The directions' azimuth φ enters by rotating the offset xo - xi into the frame where the light
travels toward +x (DESIGN §1), u = R(-φ)(xo - xi).

A frame draws N fresh samples (the stored "samples of transmitted light", slide 20) and
evaluates every pixel against them (slide 21's loop); frames are independent, and the image
after K frames is their mean, with the standard error of the mean from their spread.

The pixel x sample loop (distances, acceptance, the kept pairs' offsets) is a numba kernel; the
models' Rd is evaluated vectorized on the kept pairs (all at once for the collimated light, one
call per sample for the sky, whose samples each have their own θ). The acceptance draws are a
counter-based hash of (frame, sample, pixel), so an image does not depend on how the work is
blocked; one seed gives the same image on any machine.

Examples
--------
>>> from bssrdf_ref import Medium
>>> from bssrdf_ref.models import get_model
>>> from bssrdf_ref.render import Frame, Light
>>> run = render(get_model("standard-dipole"), Medium(1.0, 0.1), Light("disk", 1.0), Frame(2.0, 8),
...              samples=64, frames=4, seed=1)
>>> run.image.shape, run.frames, 0.0 < run.acceptance < 1.0
((8, 8), 4, True)
"""

from __future__ import annotations

import math
import sys
import time
from dataclasses import dataclass, field

import numpy as np
from numba import njit

from ..medium import Medium
from .draws import hash_uniform
from .scene import Frame, Light

__all__ = ["Progressive", "Render", "render", "select_pairs"]

_BLOCK_PAIRS = 1 << 20  # kept-pair buffers per block of samples


@njit(cache=True)
def select_pairs(px, py, sx, sy, cos_phi, sin_phi, sigma_tr, rejection, key, first, pix, smp, ux, uy, inv_p):
    """The pixel x sample loop of slide 21 for samples ``first .. first + len(sx) - 1``.

    For each sample s and pixel o, keeps the pair with probability exp(-σtr |xo - xi_s|) when
    ``rejection`` (else always) and writes its pixel, sample (local index), offset rotated into
    the sample's light frame, and 1/P. Pairs come out grouped by sample. Returns their count.
    (The acceptance probabilities of a sample are computed in a loop of their own, which the
    compiler vectorizes.)
    """
    n = 0
    p = np.ones(px.size)
    for s in range(sx.size):
        c, si, x0, y0 = cos_phi[s], sin_phi[s], sx[s], sy[s]
        if rejection:
            for o in range(px.size):
                dx = px[o] - x0
                dy = py[o] - y0
                p[o] = math.exp(-sigma_tr * math.sqrt(dx * dx + dy * dy))
        for o in range(px.size):
            if rejection and hash_uniform(key, first + s, o) >= p[o]:
                continue
            dx = px[o] - x0
            dy = py[o] - y0
            pix[n] = o
            smp[n] = s
            ux[n] = dx * c + dy * si
            uy[n] = -dx * si + dy * c
            inv_p[n] = 1.0 / p[o]
            n += 1
    return n


@dataclass
class _Samples:
    """One frame's samples of transmitted light: entry points and directions."""

    x: np.ndarray
    y: np.ndarray
    theta: np.ndarray  # degrees
    cos_phi: np.ndarray
    sin_phi: np.ndarray


def _draw_samples(light: Light, n: int, rng: np.random.Generator) -> _Samples:
    u = rng.random((4, n))
    r = light.radius * np.sqrt(u[0])
    a = 2.0 * math.pi * u[1]
    if light.kind == "disk":
        theta = np.full(n, light.theta_i)
        cphi, sphi = np.ones(n), np.zeros(n)
    else:  # cosine-weighted: sin²θ uniform; cos θ = sqrt(1 - u) > 0
        theta = np.degrees(np.arccos(np.sqrt(1.0 - u[2])))
        phi = 2.0 * math.pi * u[3]
        cphi, sphi = np.cos(phi), np.sin(phi)
    return _Samples(r * np.cos(a), r * np.sin(a), theta, cphi, sphi)


@dataclass
class Render:
    """The estimator's image after ``frames`` frames and what it cost.

    ``image`` is the mean of the frame images, ``stderr`` its standard error (None for one
    frame), ``frame_sums`` each frame's image sum (for tests on the image's power),
    ``seconds`` each frame's wall time, ``kept`` each frame's kept pairs (of ``pairs`` = P² N).
    """

    image: np.ndarray
    stderr: np.ndarray | None
    frames: int
    samples: int
    pairs: int
    rejection_control: bool
    seconds: np.ndarray
    kept: np.ndarray
    frame_sums: np.ndarray
    seed: int = 0
    extra: dict = field(default_factory=dict)

    @property
    def acceptance(self) -> float:
        """Fraction of the pixel-sample pairs kept by rejection control (1 without it)."""
        return float(self.kept.sum() / (self.pairs * self.frames))

    @property
    def pairs_per_second(self) -> float:
        return float(self.pairs * self.frames / self.seconds.sum()) if self.seconds.sum() > 0 else 0.0


class Progressive:
    """The slides' progressive estimator: each :meth:`step` renders one more frame into the mean.

    Parameters
    ----------
    model : a registered model (``rd(medium, x, y, theta_i)``).
    medium : Medium
    light : Light
    frame : Frame
    samples : int
        N, samples of transmitted light per frame (>= 1).
    rejection_control : bool
        Keep pairs with probability exp(-σtr |xo - xi|) (slide 19), σtr the medium's.
    seed : int
        Frame k draws from ``SeedSequence(seed).spawn`` child k.
    """

    def __init__(self, model, medium: Medium, light: Light, frame: Frame, samples: int,
                 rejection_control: bool = True, seed: int = 0, block_pairs: int = _BLOCK_PAIRS):
        if not isinstance(medium, Medium):
            raise ValueError(f"medium must be a bssrdf_ref.Medium; got {type(medium).__name__}")
        if not isinstance(light, Light) or not isinstance(frame, Frame):
            raise ValueError("light and frame must be a bssrdf_ref.render Light and Frame")
        if isinstance(samples, bool) or int(samples) != samples or samples < 1:
            raise ValueError(f"samples N must be an integer >= 1; got {samples!r}")
        if isinstance(seed, bool) or int(seed) != seed or seed < 0:
            raise ValueError(f"seed must be an integer >= 0; got {seed!r}")
        self.model, self.medium, self.light, self.frame = model, medium, light, frame
        self.samples, self.rejection_control, self.seed = int(samples), bool(rejection_control), int(seed)
        X, Y = frame.grid()
        self._px, self._py = np.ascontiguousarray(X.ravel()), np.ascontiguousarray(Y.ravel())
        npix = self._px.size
        self._block = max(1, min(self.samples, int(block_pairs) // npix))
        cap = self._block * npix
        self._buf = (np.empty(cap, np.int64), np.empty(cap, np.int64), np.empty(cap), np.empty(cap), np.empty(cap))
        self._s1 = np.zeros(npix)
        self._s2 = np.zeros(npix)
        self.frames = 0
        self.seconds: list[float] = []
        self.kept: list[int] = []
        self.frame_sums: list[float] = []

    @property
    def pairs(self) -> int:
        """Pixel-sample pairs per frame, P² N."""
        return self._px.size * self.samples

    def _frame_image(self, ss: np.random.SeedSequence) -> tuple[np.ndarray, int]:
        rng = np.random.default_rng(ss)
        key = ss.generate_state(1, np.uint64)[0]
        smp_all = _draw_samples(self.light, self.samples, rng)
        sigma_tr = self.medium.sigma_tr
        pix, smp, ux, uy, inv_p = self._buf
        acc = np.zeros(self._px.size)
        kept = 0
        for b0 in range(0, self.samples, self._block):
            sl = slice(b0, min(self.samples, b0 + self._block))
            n = select_pairs(self._px, self._py, smp_all.x[sl], smp_all.y[sl], smp_all.cos_phi[sl],
                             smp_all.sin_phi[sl], sigma_tr, self.rejection_control, key, b0, pix, smp, ux, uy,
                             inv_p)
            kept += n
            if n == 0:
                continue
            rd = np.empty(n)
            if self.light.kind == "disk":
                rd[:] = self.model.rd(self.medium, ux[:n], uy[:n], self.light.theta_i)
            else:  # one direction per sample
                bounds = np.searchsorted(smp[:n], np.arange(sl.stop - sl.start + 1))
                for s in range(sl.stop - sl.start):
                    lo, hi = bounds[s], bounds[s + 1]
                    if hi > lo:
                        rd[lo:hi] = self.model.rd(self.medium, ux[lo:hi], uy[lo:hi], float(smp_all.theta[b0 + s]))
            acc += np.bincount(pix[:n], weights=rd * inv_p[:n], minlength=acc.size)
        return acc * (self.light.area / self.samples), kept

    def step(self) -> np.ndarray:
        """Render one more frame; returns that frame's image (P x P)."""
        t0 = time.perf_counter()
        # the frame's stream: child ``frames`` of SeedSequence(seed), i.e. SeedSequence(seed).spawn(K)[k]
        img, kept = self._frame_image(np.random.SeedSequence(self.seed, spawn_key=(self.frames,)))
        self.seconds.append(time.perf_counter() - t0)
        self._s1 += img
        self._s2 += img * img
        self.frames += 1
        self.kept.append(kept)
        self.frame_sums.append(float(img.sum()))
        return img.reshape(self.frame.pixels, self.frame.pixels)

    @property
    def image(self) -> np.ndarray:
        """The mean of the frames so far (P x P)."""
        if self.frames == 0:
            raise ValueError("no frame rendered yet; call step() first")
        return (self._s1 / self.frames).reshape(self.frame.pixels, self.frame.pixels)

    @property
    def stderr(self) -> np.ndarray | None:
        """Standard error of :attr:`image` from the spread of the frames (None before 2 frames)."""
        k = self.frames
        if k < 2:
            return None
        m = self._s1 / k
        var = np.maximum(self._s2 / k - m * m, 0.0) * k / (k - 1)
        return np.sqrt(var / k).reshape(self.frame.pixels, self.frame.pixels)

    def result(self) -> Render:
        return Render(self.image, self.stderr, self.frames, self.samples, self.pairs, self.rejection_control,
                      np.array(self.seconds), np.array(self.kept), np.array(self.frame_sums), self.seed)


def render(model, medium: Medium, light: Light, frame: Frame, samples: int, frames: int = 1,
           rejection_control: bool = True, seed: int = 0, progress: bool = False) -> Render:
    """Render ``frames`` frames of the slides' estimator (:class:`Progressive`) and return the mean.

    ``progress`` shows a bar over frames on stderr when it is a terminal.
    """
    if isinstance(frames, bool) or int(frames) != frames or frames < 1:
        raise ValueError(f"frames K must be an integer >= 1; got {frames!r}")
    prog = Progressive(model, medium, light, frame, samples, rejection_control, seed)
    bar = None
    if progress and sys.stderr.isatty():
        from tqdm import tqdm

        bar = tqdm(total=int(frames), unit="frame", desc="render", leave=False)
    try:
        for _ in range(int(frames)):
            prog.step()
            if bar is not None:
                bar.update(1)
    finally:
        if bar is not None:
            bar.close()
    return prog.result()
