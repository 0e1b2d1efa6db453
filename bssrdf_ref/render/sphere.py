"""The sphere lit by a distant light, evaluated by each analytic model (issue 28, deliverable 6).

The scene. The medium fills the ball of radius R centred at c = (0, 0, -R)
(:class:`bssrdf_ref.geometry.Sphere`; its top pole P = 0 has the outward normal +z). A distant
collimated light travels along -z with irradiance 1 on a plane perpendicular to it, so it covers
the sphere's whole disk (incident power πR²). A surface point at polar angle γ from P (the angle at
c) is lit at incidence θi = γ when γ < π/2 and is dark beyond. With a model's two-point exitance
E(x_i, n_i, ω_i; x_o, n_o) (``Model.exitance_between``: per unit area at x_o per unit beam power
entering at x_i), the exitance per unit area of the sphere per unit irradiance (DESIGN §1's units,
the specular reflection excluded) is the reflected radiance equation of Frisvad's slides (slide 3)
integrated over exit directions:

    M(x_o) = ∫_{γ_i < π/2} cos γ_i · E(x_i, n_i, -ẑ; x_o, n_o) dA_i.                           (1)

It depends on γ_o alone (symmetry about z); x_o is taken at azimuth φ = 0.

Quadrature (:func:`lit_sphere_exitance`). A model takes one entry beam per call, and a call costs
about 0.1 ms against 0.1-3 µs per exit point (benchmarks/bench_lit_sphere.py), so (1) is written
with the entry points on circles about P rather than about x_o: x_i at (γ_i, φ_i) is lit at
θi = γ_i, and the rotation about z by -φ_i (which keeps the light) takes it to (γ_i, 0) and x_o to
(γ_o, -φ_i). With the mirror symmetry y -> -y of every model (DESIGN §1),

    M(γ_o) = R² ∫_0^{π/2} sin γ_i cos γ_i · 2 ∫_0^π E(x(γ_i, 0); x(γ_o, φ)) dφ dγ_i,              (2)

one model call per γ_i node, vectorized over the φ nodes; the lit part is exactly γ_i < π/2 (the
terminator is a circle of constant γ_i). E peaks at x_i = x_o (a 1/r singularity for Burley's and
the beam models, a peak a mean free path ℓ wide for the dipoles), so Gauss-Legendre panels are graded
geometrically toward γ_i = γ_o from both sides, from 1e-5 ℓ/R to π (3 panels a decade, 8 points
each), and in φ toward 0 from the peak's angular width |γ_i - γ_o| / sqrt(sin γ_i sin γ_o) (3 panels
a decade, 8 points, from the width to π). Accuracy, by refinement (``refine=2`` doubles every order
and panel count; measured at Rσt' = 2 and 8, σs = 1, σa = 0.1; tests/render/test_sphere.py holds
it): the radial models change by < 1e-7 relative at every γ_o; the directional dipole by < 1e-5 on
the lit side and up to 7e-4 on the dark side (γ_o > 110°), where its E jumps along the curve
μ0 = -n_o·ω12 = 0 (its front- and back-lit distance corrections) and Gauss-Legendre converges
only slowly across the jump.

Bin averages (:func:`lit_sphere_bin_average`): M averaged over annuli [ρ_a, ρ_b] of arc length
ρ = Rγ, weighted by the sphere's area (dA ∝ sin γ dγ), as the tracer's radial tallies bin a sphere.

Monte Carlo (:func:`lit_sphere_estimate`): the slides' estimator (slides 19-21) on the sphere,

    M̂(x_o) = (1/N) Σ_p 4πR² cos⁺γ_p · E(x_p; x_o) · 1[ξ < P_p] / P_p,                        (3)

x_p uniform by area over the whole sphere (pdf 1/(4πR²); a dark point carries cos⁺ = 0 and costs no
evaluation), rejection control (slide 19; REFERENCES.md) keeping the pair with probability
P_p = exp(-σtr |x_o - x_p|) and dividing by it (P = 1 without it). Frames of N samples are
independent (``SeedSequence(seed)`` child k for frame k), the estimate is their mean and its
standard error their spread; the acceptance draws are a hash of (frame, sample, exit point)
(:func:`bssrdf_ref.render.draws.hash_uniform`), so a seed gives the same numbers on any machine.

References
----------
Frisvad, "Directional Subsurface Scattering" (slides, 2020): slide 3 (reflected radiance), slides
19-21 (rejection control, samples of transmitted light, the pixel x sample loop).
Frisvad, Hachisuka & Kjeldsen 2014, ACM TOG 34(1) 5 (the directional dipole between two points).

Examples
--------
>>> from bssrdf_ref import Medium
>>> from bssrdf_ref.models import get_model
>>> m = lit_sphere_exitance(get_model("standard-dipole"), Medium(1.0, 0.1), 8.0, [0.0, 3.0])
>>> bool(m[0] > 100 * m[1] > 0)       # the lit pole, and a point well past the terminator
True
"""

from __future__ import annotations

import math
import time
import warnings
from dataclasses import dataclass

import numpy as np
from numba import njit

from ..geometry import Sphere
from ..integrate import gauss_panels
from ..medium import Medium
from .draws import hash_uniform
from .estimator import Render
from .quadrature import peak_length

__all__ = ["lit_sphere_exitance", "lit_sphere_bin_average", "lit_sphere_estimate", "select_sphere_pairs", "Rule", "FINE",
           "COARSE", "binned_curve_at"]

_DOWN = np.array([0.0, 0.0, -1.0])  # the light's direction of travel


@dataclass(frozen=True)
class Rule:
    """The resolution of the quadrature (2): Gauss-Legendre points per panel and geometric panels
    per decade (in γ_i and in φ), and the innermost γ_i panel edge in units of ℓ/R."""

    order: int = 8
    per_decade: int = 3
    inner: float = 1e-5

    def refined(self, k: int) -> "Rule":
        """Every order and panel count times ``k`` (the convergence check ``refine``)."""
        return Rule(self.order * k, self.per_decade * k, self.inner)


#: the default rule (the accuracy of the module docstring)
FINE = Rule()
#: a quarter to a third of FINE's cost; against FINE refined twice, on white grapefruit juice at
#: R = 10 and 40 mm (Rσt' 1.8 and 7.2, green) for the standard and directional dipoles, photon beam
#: diffusion and Burley's model at 8 polar angles: < 6e-6 relative on the lit side (γ_o < 86°) and
#: < 7e-4 beyond the terminator
COARSE = Rule(6, 2, 1e-3)
_BLOCK_PAIRS = 1 << 20  # kept-pair buffer of the estimator


def _check(model, medium: Medium, radius) -> Sphere:
    if not isinstance(medium, Medium):
        raise ValueError(f"medium must be a bssrdf_ref.Medium; got {type(medium).__name__}")
    if not getattr(model, "has_exitance_between", False):
        raise ValueError(f"model {getattr(model, 'name', model)!r} has no evaluation between two surface points, "
                         f"so none on a sphere")
    r = float(radius)
    if not (math.isfinite(r) and r > 0.0):
        raise ValueError(f"radius R must be finite and > 0 (a length in the medium's unit); got {radius!r}")
    return Sphere(r)


def _gammas(gamma) -> np.ndarray:
    g = np.asarray(gamma, dtype=np.float64)
    if not np.all(np.isfinite(g)) or np.any(g < 0.0) or np.any(g > math.pi):
        raise ValueError("gamma (the polar angle of x_o from P, radians) must be finite and in [0, pi]")
    return g


def _surface(sphere: Sphere, gamma, phi):
    """Points and outward normals at polar angle ``gamma`` from P and azimuth ``phi`` (radians)."""
    s = sphere.radius * np.asarray(gamma)
    u, v = s * np.cos(phi), s * np.sin(phi)
    return sphere.point(u, v), sphere.normal(u, v)


class _OnceWarnings:
    """Collect the warnings of many model calls and give each distinct message once."""

    def __enter__(self):
        self._ctx = warnings.catch_warnings(record=True)
        self._seen = self._ctx.__enter__()
        warnings.simplefilter("always")
        return self

    def __exit__(self, *exc):
        self._ctx.__exit__(*exc)
        for msg in {(str(w.message), w.category): None for w in self._seen}:
            warnings.warn(msg[0], msg[1], stacklevel=3)
        return False


def _graded_edges(lo: float, hi: float, centre: float, inner: float, per_decade: int) -> np.ndarray:
    """Panel edges on [lo, hi] graded geometrically toward ``centre`` from both sides, the
    innermost at ``inner`` from it."""
    n = max(2, int(math.ceil(per_decade * math.log10(math.pi / inner))) + 1)
    d = np.geomspace(inner, math.pi, n)
    e = np.concatenate([[lo, hi, centre], centre - d, centre + d])
    return np.unique(e[(e >= lo) & (e <= hi)])


def _phi_nodes(gamma_i: float, gamma_o: float, rule: Rule):
    """Nodes and weights on [0, π] graded toward φ = 0 from the angular width of E's peak."""
    s = math.sin(gamma_i) * math.sin(gamma_o)
    width = abs(gamma_i - gamma_o) / math.sqrt(s) if s > 0.0 else math.pi
    if width < 0.5 * math.pi:
        edges = _graded_edges(0.0, math.pi, 0.0, width, rule.per_decade)
    else:  # E hardly depends on φ (x_o or x_i near a pole)
        edges = np.array([0.0, 0.5 * math.pi, math.pi])
    return gauss_panels(edges, rule.order)


def _pairs_at(medium: Medium, sphere: Sphere, gamma_o: float, rule: Rule):
    """The entry and exit points, normals and weights of (2) at γ_o: M(γ_o) = Σ weight · E(pair)."""
    scale = peak_length(medium) / sphere.radius
    gi, wi = gauss_panels(_graded_edges(0.0, 0.5 * math.pi, gamma_o, rule.inner * scale, rule.per_decade),
                          rule.order)
    xi, ni = _surface(sphere, gi, 0.0)
    phi = [_phi_nodes(g, gamma_o, rule) for g in gi]
    counts = [p.size for p, _ in phi]
    xo, no = _surface(sphere, gamma_o, np.concatenate([p for p, _ in phi]))
    ring = 2.0 * sphere.radius ** 2 * wi * np.sin(gi) * np.cos(gi)
    weight = np.concatenate([ring[k] * w for k, (_, w) in enumerate(phi)])
    return np.repeat(xi, counts, axis=0), np.repeat(ni, counts, axis=0), xo, no, weight


def _exitance_many(model, medium: Medium, sphere: Sphere, gammas, rule: Rule) -> np.ndarray:
    """M at each of ``gammas`` by (2), the pairs of several exit points in one
    :meth:`~bssrdf_ref.models.base.Model.exitance_pairs` call (a call per ring and exit point
    costs 0.1-1 ms before its first evaluation)."""
    out = np.empty(len(gammas))
    start = 0
    while start < len(gammas):
        parts, owners, n = [], [], 0
        stop = start
        while stop < len(gammas) and n < _BLOCK_PAIRS:
            parts.append(_pairs_at(medium, sphere, float(gammas[stop]), rule))
            owners.append(np.full(parts[-1][4].size, stop - start))
            n += parts[-1][4].size
            stop += 1
        xi, ni, xo, no, w = (np.concatenate([p[j] for p in parts]) for j in range(5))
        e = model.exitance_pairs(medium, xi, ni, _DOWN, xo, no)
        out[start:stop] = np.bincount(np.concatenate(owners), weights=w * e, minlength=stop - start)
        start = stop
    return out


def lit_sphere_exitance(model, medium: Medium, radius: float, gamma, refine: int = 1,
                        rule: Rule = FINE) -> np.ndarray:
    """M(γ_o) of the lit sphere (module docstring, eq. 1) by the quadrature (2).

    Parameters
    ----------
    model : a registered model with a two-point evaluation (``has_exitance_between``).
    medium : Medium
    radius : float
        R > 0, in the medium's length unit.
    gamma : array_like
        Polar angles γ_o of the exit points from P, radians in [0, π].
    refine : int
        Multiplies every order and panel count (a convergence check).
    rule : Rule
        The resolution: :data:`FINE` (default) or :data:`COARSE` (its accuracy beside it).

    Returns
    -------
    ndarray of ``gamma``'s shape: exitance per unit area of the sphere per unit irradiance of the
    light. Accuracy: see the module docstring (< 2e-6 relative by refinement on the lit side).
    """
    sphere = _check(model, medium, radius)
    g = _gammas(gamma)
    if isinstance(refine, bool) or int(refine) != refine or refine < 1:
        raise ValueError(f"refine must be an integer >= 1; got {refine!r}")
    uniq, inv = np.unique(g.ravel(), return_inverse=True)
    with _OnceWarnings():
        vals = _exitance_many(model, medium, sphere, uniq, rule.refined(int(refine)))
    return vals[inv.ravel()].reshape(g.shape)


def lit_sphere_bin_average(model, medium: Medium, radius: float, edges, refine: int = 1) -> np.ndarray:
    """The area-weighted average of M over each annulus [ρ_k, ρ_k+1] of arc length ρ = Rγ from P:
    ∫ M sin γ dγ / ∫ sin γ dγ over the bin, Gauss-Legendre (4 points) on sub-panels no wider
    than 4ℓ/R (ℓ the mean free path) and graded geometrically toward the terminator γ = π/2 from
    0.08ℓ/R, one panel a decade (the directional dipole's M falls by half within 0.2ℓ there).

    ``edges``: increasing arc lengths in [0, πR] (at least two). Returns one value per bin.
    Accuracy by refinement (``refine=2``; σs = 1, σa = 0.1, Rσt' = 2.2, bins 0-2-4-πR): the
    standard dipole changes by < 1e-5 relative, the directional dipole by < 1e-4 (its dark side, see
    the module docstring).
    """
    sphere = _check(model, medium, radius)
    e = np.asarray(edges, dtype=np.float64)
    if e.ndim != 1 or e.size < 2 or not np.all(np.isfinite(e)) or np.any(np.diff(e) <= 0.0):
        raise ValueError("edges must be at least two finite, increasing arc lengths")
    if e[0] < 0.0 or e[-1] > sphere.arc_max * (1.0 + 1e-12):
        raise ValueError(f"edges must lie in [0, pi R] = [0, {sphere.arc_max:g}] (arc length from P); "
                         f"got [{e[0]:g}, {e[-1]:g}]")
    g = np.minimum(e / sphere.radius, math.pi)
    step = 4.0 * peak_length(medium) / sphere.radius / refine
    nodes, weights, owner = [], [], []
    for k, (a, b) in enumerate(zip(g[:-1], g[1:])):
        panels = np.union1d(np.linspace(a, b, int(math.ceil((b - a) / step)) + 1),
                            _graded_edges(a, b, 0.5 * math.pi, 0.02 * step, refine))
        x, w = gauss_panels(panels, 4 * refine)
        nodes.append(x)
        weights.append(w * np.sin(x))
        owner.append(np.full(x.size, k))
    x, w, owner = np.concatenate(nodes), np.concatenate(weights), np.concatenate(owner)
    m = lit_sphere_exitance(model, medium, sphere.radius, x, refine)
    return np.bincount(owner, weights=w * m, minlength=g.size - 1) / (np.cos(g[:-1]) - np.cos(g[1:]))


# ---- the slides' estimator ---------------------------------------------------------------------
@njit(cache=True)
def select_sphere_pairs(xo, xi, ids, sigma_tr, rejection, key, o_out, s_out, inv_p):
    """Slide 21's exit-point x sample loop on the sphere: for each entry sample s (frame index
    ``ids[s]``) and exit point o, keeps the pair with probability exp(-σtr |xo - xi|) when
    ``rejection`` (else always) and writes its exit point, sample (local index) and 1/P. Pairs
    come out grouped by sample. Returns their count."""
    n = 0
    for s in range(xi.shape[0]):
        for o in range(xo.shape[0]):
            p = 1.0
            if rejection:
                dx = xo[o, 0] - xi[s, 0]
                dy = xo[o, 1] - xi[s, 1]
                dz = xo[o, 2] - xi[s, 2]
                p = math.exp(-sigma_tr * math.sqrt(dx * dx + dy * dy + dz * dz))
                if hash_uniform(key, ids[s], o) >= p:
                    continue
            o_out[n] = o
            s_out[n] = s
            inv_p[n] = 1.0 / p
            n += 1
    return n


def _frame(model, medium, sphere, xo, no, samples, rejection, ss):
    """One frame of (3): the estimate at every exit point, the kept pairs, the model calls (one
    :meth:`~bssrdf_ref.models.base.Model.exitance_pairs` call per block of kept pairs)."""
    rng = np.random.default_rng(ss)
    key = ss.generate_state(1, np.uint64)[0]
    u = rng.random((2, samples))
    cos_g = 1.0 - 2.0 * u[0]  # uniform by area: cos γ uniform in [-1, 1]
    lit = np.flatnonzero(cos_g > 0.0)
    gamma = np.arccos(cos_g[lit])
    xi_all, ni_all = _surface(sphere, gamma, 2.0 * math.pi * u[1, lit])
    weight = 4.0 * math.pi * sphere.radius ** 2 * cos_g[lit]
    acc = np.zeros(xo.shape[0])
    kept = calls = 0
    block = max(1, _BLOCK_PAIRS // xo.shape[0])
    o_buf, s_buf, p_buf = np.empty(block * xo.shape[0], np.int64), np.empty(block * xo.shape[0], np.int64), \
        np.empty(block * xo.shape[0])
    for b0 in range(0, lit.size, block):
        sl = slice(b0, min(lit.size, b0 + block))
        n = select_sphere_pairs(xo, np.ascontiguousarray(xi_all[sl]), lit[sl], medium.sigma_tr, rejection, key,
                                o_buf, s_buf, p_buf)
        kept += n
        bounds = np.searchsorted(s_buf[:n], np.arange(sl.stop - sl.start + 1))
        for s in range(sl.stop - sl.start):
            lo, hi = bounds[s], bounds[s + 1]
            if hi == lo:
                continue
            o = o_buf[lo:hi]
            e = model.exitance_between(medium, xi_all[b0 + s], ni_all[b0 + s], _DOWN, xo[o], no[o])
            acc += np.bincount(o, weights=weight[b0 + s] * e * p_buf[lo:hi], minlength=acc.size)
            calls += 1
    return acc / samples, kept, calls


def lit_sphere_estimate(model, medium: Medium, radius: float, gamma, samples: int, seed: int = 0,
                        rejection: bool = True, frames: int = 16) -> Render:
    """The slides' estimator (3) of M(γ_o), ``frames`` independent frames of ``samples`` entry
    points each.

    Returns a :class:`~bssrdf_ref.render.Render` whose ``image`` is the estimate at each γ_o
    (``gamma``'s shape), ``stderr`` its standard error from the frames' spread (None for one
    frame), ``kept`` the kept pairs per frame (of ``pairs`` = exit points x samples) and ``extra``
    the γ_o and the model calls per frame. Deterministic for a seed on any machine.
    """
    sphere = _check(model, medium, radius)
    g = _gammas(gamma)
    for name, v, lo in (("samples N", samples, 1), ("frames K", frames, 1), ("seed", seed, 0)):
        if isinstance(v, bool) or int(v) != v or v < lo:
            raise ValueError(f"{name} must be an integer >= {lo}; got {v!r}")
    xo, no = _surface(sphere, g.ravel(), 0.0)
    xo, no = np.ascontiguousarray(xo), np.ascontiguousarray(no)
    images, seconds, kept, calls = [], [], [], []
    with _OnceWarnings():
        for k in range(int(frames)):
            t0 = time.perf_counter()
            img, n, c = _frame(model, medium, sphere, xo, no, int(samples), bool(rejection),
                               np.random.SeedSequence(int(seed), spawn_key=(k,)))
            seconds.append(time.perf_counter() - t0)
            images.append(img)
            kept.append(n)
            calls.append(c)
    a = np.array(images)
    stderr = a.std(0, ddof=1).reshape(g.shape) / math.sqrt(a.shape[0]) if a.shape[0] > 1 else None
    return Render(a.mean(0).reshape(g.shape), stderr, int(frames), int(samples), int(xo.shape[0] * samples),
                  bool(rejection), np.array(seconds), np.array(kept), a.sum(1), int(seed),
                  {"gamma": g, "calls": np.array(calls), "radius": sphere.radius})


def binned_curve_at(edges, values, radius: float, gamma) -> np.ndarray:
    """A curve binned over annuli of arc length ``edges`` (bin averages ``values``, as the tracer's
    radial tally of the lit sphere) at polar angles ``gamma``: linear in γ in log M between the bin
    centres, constant beyond the outer ones, 0 at NaN (off the sphere). Bins holding 0 are skipped."""
    e = np.asarray(edges, dtype=np.float64)
    centres = 0.5 * (e[1:] + e[:-1]) / radius
    v = np.asarray(values, dtype=np.float64)
    ok = v > 0
    if not np.any(ok):
        return np.zeros(np.shape(gamma))
    g = np.asarray(gamma, dtype=np.float64)
    out = np.exp(np.interp(np.nan_to_num(g, nan=0.0), centres[ok], np.log(v[ok])))
    return np.where(np.isnan(g), 0.0, out)
