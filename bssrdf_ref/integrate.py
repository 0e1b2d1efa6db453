"""Numerical plane integral ∫ Rd dA of any model, for checking closed-form totals (DESIGN §1).

Composite Gauss-Legendre on geometrically growing radial panels (so both the r -> 0 region and
the exponential tail are resolved) and, for directional models, on azimuthal panels over
[0, pi] using the y -> -y symmetry of every model.
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np

from .medium import Medium

__all__ = ["gauss_panels", "radial_nodes", "plane_integral"]

_BLOCK = 1 << 18  # model evaluations per call of a directional model in plane_integral


@lru_cache(maxsize=64)
def _legendre(order: int):
    """Gauss-Legendre nodes and weights on [-1, 1] (read-only: shared between calls)."""
    t, w = np.polynomial.legendre.leggauss(order)
    t.flags.writeable = w.flags.writeable = False
    return t, w


def gauss_panels(edges, order: int):
    """Nodes and weights of ``order``-point Gauss-Legendre on each panel between consecutive
    ``edges`` (along the last axis; leading axes are kept, one set of panels each)."""
    t, w = _legendre(int(order))
    edges = np.asarray(edges, dtype=np.float64)
    a, b = edges[..., :-1, None], edges[..., 1:, None]
    half = 0.5 * (b - a)
    shape = edges.shape[:-1] + (-1,)
    return (a + half * (t + 1.0)).reshape(shape), (half * w).reshape(shape)


def radial_nodes(medium: Medium, panels: int = 240, order: int = 24):
    """Quadrature nodes and weights for ∫_0^∞ f(r) dr on the scales of ``medium``.

    Panels grow geometrically from 1e-7 mean free paths to 80 diffusion lengths (or 1e6 mean
    free paths when sigma_a = 0, where the tail decays as a power law).
    """
    ell = 1.0 / medium.sigma_t_reduced
    ell = min(ell, 1.0 / medium.sigma_t)  # resolve the unreduced free path as well
    r_max = 80.0 / medium.sigma_tr if medium.sigma_tr > 0 else 1e6 / medium.sigma_t_reduced
    r_max = max(r_max, 200.0 / medium.sigma_t_reduced)
    edges = np.concatenate([[0.0], np.geomspace(1e-7 * ell, r_max, panels)])
    return gauss_panels(edges, order)


def plane_integral(model, medium: Medium, theta_i: float = 0.0, azimuth_panels: int = 8,
                   azimuth_order: int = 16, geometry=None, side: str = "reflect") -> float:
    """∫∫ Rd(x, y) dx dy of ``model`` by quadrature.

    Radial models use 2 pi ∫ Rd(r) r dr; directional models integrate in polar coordinates
    about the entry point, 2 ∫_0^pi ∫_0^∞ Rd(r cos phi, r sin phi) r dr dphi. With a ``geometry``
    (:mod:`bssrdf_ref.geometry`) the integrand is ``model.exitance`` on its ``side``: a slab's
    transmittance integrates over the bottom face.

    The default 8 azimuthal panels of 16 points (128 azimuths) give the directional dipole's total
    within 2.4e-6 of 32 panels (512 azimuths) on every scene of the catalogue, the largest at
    grazing incidence (tests/test_integrate.py holds 1e-5); four times the panels cost four times
    as much (0.2 s a total) for nothing the totals' 0.1% comparisons can see.
    """
    if getattr(geometry, "kind", None) == "sphere":
        raise ValueError(f"geometry must be flat for plane_integral (a half-space or a slab); got a "
                         f"{geometry.describe()}, whose surface integral needs its area element")
    r, wr = radial_nodes(medium)
    if geometry is not None:
        def rd(m, x, y, t):
            return model.exitance(m, x, y, t, geometry, side)
    else:
        rd = model.rd
    if not model.directional:
        return float(2.0 * math.pi * np.sum(wr * r * rd(medium, r, 0.0, theta_i)))
    phi, wphi = gauss_panels(np.linspace(0.0, math.pi, azimuth_panels + 1), azimuth_order)
    rw = wr * r
    cos = np.array([math.cos(v) for v in phi])[:, None]  # math's, as one ring at a time would use
    sin = np.array([math.sin(v) for v in phi])[:, None]
    step = max(1, _BLOCK // r.size)  # azimuths per call of the model (its per-call cost is paid once a block)
    total = 0.0
    for i in range(0, phi.size, step):
        blk = slice(i, i + step)
        ring_sums = np.sum(rw * rd(medium, r * cos[blk], r * sin[blk], theta_i), axis=-1)
        for w, s in zip(wphi[i:i + step], ring_sums):  # the rings in order, as one ring at a time would add them
            total += w * s
    return float(2.0 * total)
