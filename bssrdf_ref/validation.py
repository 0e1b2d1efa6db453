"""Input checks shared by the library, the models and the CLI (DESIGN §3, "Errors").

Each check raises a ``ValueError`` whose message names the parameter and its allowed range,
so the CLI can print it as one line.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["require_finite", "require_positive", "check_theta_i", "as_float_arrays", "check_direction_edges"]


def require_finite(name: str, value: float, allowed: str) -> float:
    """Return ``value`` as a float, or raise ``ValueError`` naming ``name`` and ``allowed``."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number ({allowed}); got {value!r}") from None
    if not math.isfinite(v):
        raise ValueError(f"{name} must be finite ({allowed}); got {v}")
    return v


def require_positive(name: str, value: float, allowed: str = "> 0") -> float:
    """:func:`require_finite` and > 0."""
    v = require_finite(name, value, allowed)
    if not v > 0:
        raise ValueError(f"{name} must be {allowed}; got {v:g}")
    return v


def check_theta_i(theta_i: float) -> float:
    """Validate an incidence angle in degrees: finite and in [0, 90)."""
    allowed = "degrees in [0, 90)"
    t = require_finite("theta_i", theta_i, allowed)
    if not 0.0 <= t < 90.0:
        raise ValueError(f"theta_i must be in [0, 90) degrees; got {t}")
    return t


def as_float_arrays(x, y):
    """Broadcast surface coordinates ``x``, ``y`` to float64 arrays; reject non-finite values."""
    xa, ya = np.broadcast_arrays(np.asarray(x, dtype=np.float64), np.asarray(y, dtype=np.float64))
    for name, a in (("x", xa), ("y", ya)):
        if not np.all(np.isfinite(a)):
            raise ValueError(f"{name} must be finite (any real surface coordinate)")
    return xa, ya


def check_direction_edges(mu_edges, phi_edges):
    """Exit-direction bin edges as float arrays (mu_o = cos theta_o, phi_o): each strictly
    increasing, at least two, mu within [0, 1] and phi within [-pi, pi]; ``ValueError`` otherwise."""
    mu = np.asarray(mu_edges, dtype=np.float64)
    ph = np.asarray(phi_edges, dtype=np.float64)
    if mu.ndim != 1 or mu.size < 2 or np.any(np.diff(mu) <= 0) or mu[0] < 0.0 or mu[-1] > 1.0:
        raise ValueError("mu_edges must be strictly increasing within [0, 1], at least two of them")
    if ph.ndim != 1 or ph.size < 2 or np.any(np.diff(ph) <= 0) or ph[0] < -math.pi or ph[-1] > math.pi:
        raise ValueError("phi_edges must be strictly increasing within [-pi, pi], at least two of them")
    return mu, ph
