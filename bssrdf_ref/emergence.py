"""The diffuse-emergence shape of separable BSSRDFs (pbrt's S_w), and how far an angular
distribution of exitance is from it.

Every separable BSSRDF assumes the light leaving the surface has one angular shape at every
distance from the entry point. pbrt-v3 (``SeparableBSSRDF::Sw``) writes it as

    S_w(ωo) = (1 - F_r(cos θo; η)) / (c π),   c = 1 - 2 FresnelMoment1(1/η),

F_r(cos θo; η) the reflectance of light arriving from outside at θo (η = n_medium / n_outside);
by reciprocity 1 - F_r(cos θo; η) = T21(θ) at the inside angle θ that refracts to θo.
pbrt's FresnelMoment1(1/η) is d'Eon's fit of ∫_0^1 F_r(μ; η) μ dμ, here
:func:`~bssrdf_ref.fresnel.fresnel_moment` (1, 1/η) (``moment="exact"``, the default) or
:func:`~bssrdf_ref.fresnel.fresnel_moment_fit` (1, 1/η) (``moment="fit"``, pbrt's polynomial), so
c π = ∫ (1 - F_r) cos θo dωo and ∫ S_w cos θo dωo = 1 (exactly with the exact moment).

The comparison works with densities of exitance in (μo, φo), μo = cos θo, φo the azimuth
(DESIGN §1: φo = 0 toward +x): the diffuse density is q(μo, φo) = S_w(μo) μo, whose integral
over μo in [0, 1] and φo in [-π, π) is 1. A traced or modelled distribution p (one position
bin's exitance density per direction bin, the tally's units) is normalised the same way,
p̂ = p / Σ p Δμ Δφ, and its distance to the diffuse shape is

    D = Σ_bins |p̂ - q̄| Δμ Δφ   (q̄ the bin average of q),

the L1 distance of the two normalised densities, equal to ∫ |L̂ - Ŝ_w| cos θo dωo for the
radiances L̂ = p̂ / μo and Ŝ_w normalised to unit exitance; 0 <= D <= 2. "Diffuse beyond" is the
smallest distance from the entry point beyond which every position bin has D <= 5%.

References
----------
Pharr, Jakob, Humphreys, *Physically Based Rendering*, 3rd ed. 2016, §11.4 and pbrt-v3
``src/core/bssrdf.h`` (``SeparableBSSRDF::Sw``, ``FresnelMoment1``); d'Eon & Irving 2011, eq. 36
(the moment fit pbrt uses); Efron & Tibshirani 1993, *An Introduction to the Bootstrap*, §6.5
(parametric bootstrap).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from .fresnel import fresnel_moment, fresnel_moment_fit, fresnel_transmittance
from .validation import check_direction_edges

__all__ = ["sw", "sw_normalization", "diffuse_shape", "L1Distance", "l1_to_diffuse", "DiffuseBeyond",
           "diffuse_beyond", "bin_distances", "TOLERANCE"]

#: the L1 distance within which emergent light counts as diffuse
TOLERANCE = 0.05


def _check_eta(eta) -> float:
    e = float(eta)
    if not (math.isfinite(e) and e > 0):
        raise ValueError(f"eta must be finite and > 0; got {eta!r}")
    return e


def sw_normalization(eta: float, moment: str = "exact") -> float:
    """pbrt's c = 1 - 2 FresnelMoment1(1/η): the hemispherical transmittance of diffuse light
    from outside, with the exact moment or d'Eon's fit (pbrt's polynomial)."""
    eta = _check_eta(eta)
    if moment == "exact":
        return 1.0 - 2.0 * fresnel_moment(1, 1.0 / eta)
    if moment == "fit":
        return 1.0 - 2.0 * float(fresnel_moment_fit(1, 1.0 / eta))
    raise ValueError(f"moment must be 'exact' or 'fit'; got {moment!r}")


def sw(mu_o, eta: float, moment: str = "exact") -> np.ndarray:
    """pbrt's S_w(ωo) = (1 - F_r(μo; η)) / (c π) at exit cosines ``mu_o`` (outside, in [0, 1]).

    Examples
    --------
    >>> round(float(sw(1.0, 1.0)) * math.pi, 12)   # no boundary: Lambertian, 1/π
    1.0
    """
    mu = np.asarray(mu_o, dtype=np.float64)
    if np.any(~np.isfinite(mu)) or np.any((mu < 0.0) | (mu > 1.0)):
        raise ValueError("mu_o must be finite and in [0, 1]")
    return fresnel_transmittance(mu, _check_eta(eta)) / (sw_normalization(eta, moment) * math.pi)


def diffuse_shape(mu_edges, phi_edges, eta: float) -> np.ndarray:
    """Bin averages q̄ (n_mu, n_phi) of the diffuse exitance density q = S_w(μo) μo in (μo, φo).

    q is normalised over the whole exit hemisphere (∫_0^1 dμo ∫_{-π}^{π} dφo q = 1, the exact
    moment); each bin's value is (1/(Δμ Δφ)) ∫_bin q dμo dφo, by adaptive quadrature to 1e-12.
    On edges covering μo in [0, 1] and φo in [-π, π], Σ q̄ Δμ Δφ = 1.

    Examples
    --------
    >>> q = diffuse_shape([0.0, 0.5, 1.0], [-math.pi, math.pi], 1.0)   # η = 1: q = μo/π
    >>> [round(float(v) * math.pi, 12) for v in q[:, 0]]
    [0.25, 0.75]
    """
    mu, ph = check_direction_edges(mu_edges, phi_edges)
    per_mu = _diffuse_per_mu(tuple(mu.tolist()), _check_eta(eta))
    return np.repeat(np.array(per_mu)[:, None], ph.size - 1, axis=1)


@functools.lru_cache(maxsize=64)
def _diffuse_per_mu(mu_edges: tuple, eta: float) -> tuple:
    """The μo bin averages of q (flat in φo) for :func:`diffuse_shape`, kept per (edges, η): a report
    asks for the same few binnings many times."""
    from scipy import integrate

    mu = np.array(mu_edges)
    # for η < 1 light from outside is totally reflected below the critical cosine: a kink there
    kink = math.sqrt(1.0 - eta * eta) if eta < 1.0 else None

    def f(m):
        return float(fresnel_transmittance(m, eta)) * m

    def g(v):  # f in v = sqrt(μ - kink): smooth where 1 - F_r ~ sqrt(μ - kink)
        return f(kink + v * v) * 2.0 * v

    vals = []
    for a, b in zip(mu[:-1], mu[1:]):
        if kink is None:
            v, _ = integrate.quad(f, a, b, epsabs=0.0, epsrel=1e-12, limit=200)
        elif b <= kink:
            v = 0.0
        else:
            v, _ = integrate.quad(g, math.sqrt(max(a - kink, 0.0)), math.sqrt(b - kink), epsabs=0.0, epsrel=1e-12,
                                  limit=200)
        vals.append(v)
    norm = math.pi * sw_normalization(eta)  # c = 2 ∫_0^1 (1 - F_r) μ dμ, so 2π ∫ (1 - F_r) μ dμ = π c
    return tuple((np.array(vals) / (norm * np.diff(mu))).tolist())


@dataclass(frozen=True)
class L1Distance:
    """Per position bin: the L1 distance ``distance`` of the normalised distribution to the diffuse
    shape, its standard error ``stderr`` and noise bias ``bias`` (mean of the bootstrap draws minus
    ``distance``), and the bootstrap draws ``draws`` (n_boot, n_pos). NaN where a bin has no light."""

    distance: np.ndarray
    stderr: np.ndarray
    bias: np.ndarray
    draws: np.ndarray


def _l1(values, w, q):
    total = np.einsum("...ij,ij->...", values, w)
    with np.errstate(divide="ignore", invalid="ignore"):
        p = values / total[..., None, None]
        d = np.einsum("...ij,ij->...", np.abs(p - q), w)
    return np.where(total > 0.0, d, np.nan)


def l1_to_diffuse(values, stderr, mu_edges, phi_edges, eta: float, n_boot: int = 400, seed: int = 20261222
                  ) -> L1Distance:
    """L1 distance of each position bin's angular distribution to the diffuse shape, with error bars.

    Parameters
    ----------
    values, stderr : array_like, (n_pos, n_mu, n_phi)
        Exitance density per direction bin (the direction-by-position tally's units, or a model's)
        and its standard errors (zeros for an exact distribution).
    mu_edges, phi_edges : array_like
        The direction bin edges.
    eta : float
        η = n_medium / n_outside of the diffuse shape.
    n_boot, seed : int
        Parametric bootstrap size and its fixed seed.

    Returns
    -------
    L1Distance
        What is normalised: each position bin's values so that Σ p̂ Δμ Δφ = 1 over the given
        bins, and the diffuse shape q̄ (:func:`diffuse_shape`) the same way over the same bins
        (a no-op when they cover the hemisphere); ``distance`` = Σ |p̂ - q̄| Δμ Δφ. The error bar
        is a parametric bootstrap: each draw replaces every bin by value + stderr × N(0, 1),
        independently (bins of one tally are treated as uncorrelated), and recomputes the
        distance; ``stderr`` is the draws' standard deviation. Noise biases D upward (|·| of a
        noisy difference): ``bias`` estimates by how much.

    Examples
    --------
    >>> mu, ph = np.linspace(0, 1, 5), np.linspace(-np.pi, np.pi, 5)
    >>> q = diffuse_shape(mu, ph, 1.3)[None]
    >>> r = l1_to_diffuse(3.0 * q, np.zeros_like(q), mu, ph, 1.3)
    >>> float(r.distance[0]) < 1e-12, float(r.stderr[0])
    (True, 0.0)
    """
    mu, ph = check_direction_edges(mu_edges, phi_edges)
    v = np.asarray(values, dtype=np.float64)
    se = np.asarray(stderr, dtype=np.float64)
    shape = (mu.size - 1, ph.size - 1)
    if v.ndim != 3 or v.shape[1:] != shape:
        raise ValueError(f"values must have shape (n_pos, {shape[0]}, {shape[1]}); got {v.shape}")
    if se.shape != v.shape:
        raise ValueError(f"stderr must have the shape of values {v.shape}; got {se.shape}")
    if not (np.all(np.isfinite(v)) and np.all(np.isfinite(se)) and np.all(se >= 0)):
        raise ValueError("values and stderr must be finite, stderr >= 0")
    if int(n_boot) != n_boot or n_boot < 2:
        raise ValueError(f"n_boot must be an integer >= 2; got {n_boot!r}")
    w = np.diff(mu)[:, None] * np.diff(ph)[None, :]
    q = diffuse_shape(mu, ph, eta)
    q = q / np.sum(q * w)
    d = _l1(v, w, q)
    rng = np.random.default_rng(seed)
    # all draws at once: the same normal deviates, in the same order, as one draw of v.shape after another
    draws = _l1(v[None] + se[None] * rng.standard_normal((int(n_boot),) + v.shape), w, q)
    return L1Distance(distance=d, stderr=np.std(draws, axis=0, ddof=1), bias=np.mean(draws, axis=0) - d,
                      draws=draws)


@dataclass(frozen=True)
class DiffuseBeyond:
    """The distance from the entry point beyond which every position bin is within ``tolerance``
    of the diffuse shape: ``distance`` (``math.inf`` when the outermost bin is not: it never holds
    in the range), its bootstrap ``stderr`` (over the draws that cross in the range), the
    fraction of draws that never hold ``never_fraction``, and ``status``: ``"crossing"``,
    ``"everywhere"`` (the innermost bin already holds: ``distance`` is its position) or
    ``"never"``."""

    distance: float
    stderr: float
    never_fraction: float
    status: str
    tolerance: float


def bin_distances(bins) -> np.ndarray:
    """Distance of each position bin from the entry point: |centre| of a plane bin, the mid
    radius of an annulus (duck-typed on ``x_edges`` / ``r_edges``)."""
    if hasattr(bins, "x_edges"):
        e = np.asarray(bins.x_edges, dtype=np.float64)
        return np.abs(0.5 * (e[:-1] + e[1:]))
    if hasattr(bins, "r_edges"):
        e = np.asarray(bins.r_edges, dtype=np.float64)
        return 0.5 * (e[:-1] + e[1:])
    raise ValueError("bins must have x_edges (plane bins) or r_edges (annuli)")


def _beyond(r, d, tol):
    """(distance, status) for one set of L1 distances ``d`` at positions ``r`` (NaN bins skipped)."""
    ok = np.isfinite(d)
    r, d = r[ok], d[ok]
    if r.size == 0:
        return math.nan, "no light"
    rs = np.unique(r)
    dm = np.array([d[r == x].max() for x in rs])  # both sides of the entry point at one |x|
    fail = np.nonzero(dm > tol)[0]
    if fail.size == 0:
        return float(rs[0]), "everywhere"
    k = fail[-1]
    if k == rs.size - 1:
        return math.inf, "never"
    # the crossing of D = tol between the last failing position and the next (linear in D)
    f = (dm[k] - tol) / (dm[k] - dm[k + 1])
    return float(rs[k] + f * (rs[k + 1] - rs[k])), "crossing"


def _beyond_draws(r, draws, tol) -> np.ndarray:
    """:func:`_beyond`'s distance for every row of ``draws`` (n_boot, n_pos) at once."""
    rs, inv = np.unique(r, return_inverse=True)
    dm = np.full((draws.shape[0], rs.size), -np.inf)
    np.maximum.at(dm, (slice(None), inv), np.where(np.isfinite(draws), draws, -np.inf))
    present = np.isfinite(dm)
    fail = present & (dm > tol)
    idx = np.arange(rs.size)
    k = np.where(fail, idx, -1).max(axis=1)  # the farthest failing position, -1 for none
    last = np.where(present, idx, -1).max(axis=1)
    first = np.where(present, idx, rs.size).min(axis=1)
    nxt = np.where(present & (idx > k[:, None]), idx, rs.size).min(axis=1)  # the next position measured
    rows = np.arange(draws.shape[0])
    kk, nn = np.clip(k, 0, rs.size - 1), np.clip(nxt, 0, rs.size - 1)
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):  # rows the np.where below replace
        f = (dm[rows, kk] - tol) / (dm[rows, kk] - dm[rows, nn])
        out = rs[kk] + f * (rs[nn] - rs[kk])
    out = np.where(k < 0, rs[np.clip(first, 0, rs.size - 1)], out)
    out = np.where((k >= 0) & (k == last), math.inf, out)
    return np.where(last < 0, math.nan, out)


def diffuse_beyond(distances, l1: L1Distance, tolerance: float = TOLERANCE) -> DiffuseBeyond:
    """Smallest distance from the entry point beyond which every position bin's L1 distance is
    within ``tolerance``.

    ``distances`` are the position bins' distances (:func:`bin_distances`). Bins at one distance
    (x and -x) count by the larger L1 distance. Between the farthest failing position and the
    next one the crossing of D = tolerance is interpolated linearly, so the answer moves
    smoothly with the data; the error bar is the standard deviation of the same construction
    over the bootstrap draws of :func:`l1_to_diffuse`.

    Examples
    --------
    >>> r = np.array([0.5, 1.5, 2.5, 3.5])
    >>> d = np.array([0.3, 0.1, 0.03, 0.01])
    >>> res = diffuse_beyond(r, L1Distance(d, np.zeros(4), np.zeros(4), np.tile(d, (3, 1))))
    >>> round(res.distance, 6), res.status   # 1.5 + (0.1 - 0.05) / (0.1 - 0.03)
    (2.214286, 'crossing')
    """
    tol = float(tolerance)
    if not (math.isfinite(tol) and tol > 0):
        raise ValueError(f"tolerance must be finite and > 0; got {tolerance!r}")
    r = np.asarray(distances, dtype=np.float64)
    if r.shape != l1.distance.shape or np.any(~np.isfinite(r)) or np.any(r < 0):
        raise ValueError(f"distances must be finite, >= 0, one per position bin ({l1.distance.shape[0]})")
    dist, status = _beyond(r, l1.distance, tol)
    boot = _beyond_draws(r, np.asarray(l1.draws, dtype=np.float64), tol)
    never = float(np.mean(np.isinf(boot)))
    fin = boot[np.isfinite(boot)]
    se = float(np.std(fin, ddof=1)) if fin.size > 1 else math.nan
    return DiffuseBeyond(distance=dist, stderr=se, never_fraction=never, status=status, tolerance=tol)
