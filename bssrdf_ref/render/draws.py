"""The acceptance draws of rejection control (Frisvad's slides, slide 19), shared by the plane's
and the sphere's estimators: a uniform number from a counter-based hash of (key, i, j), so that a
pair's draw depends on the pair alone and not on how the work is blocked or on the machine.

Examples
--------
>>> import numpy as np
>>> u = hash_uniform(np.uint64(7), 3, 5)
>>> 0.0 <= u < 1.0 and u == hash_uniform(np.uint64(7), 3, 5)
True
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["hash_uniform"]


@njit(cache=True, inline="always")
def hash_uniform(key, i, j):
    """A uniform in [0, 1) from (key, i, j): splitmix64's finaliser of a Weyl-sequence sum."""
    z = key + np.uint64(i) * np.uint64(0x9E3779B97F4A7C15) + np.uint64(j) * np.uint64(0xD1B54A32D192ED03)
    z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    z = z ^ (z >> np.uint64(31))
    return float(z >> np.uint64(11)) * (1.0 / 9007199254740992.0)
