"""The kernel's variance-reduction hooks: the named points of the walk where a technique acts.

* ``collision``: after absorption and next-event scoring, before the new direction is drawn.
  :func:`collision_window` finds the photon's cell of the run's weight-window mesh (dispatch on
  the mesh kind of the window vector, :data:`montecarlo.variance.windows.MESH_KINDS`), and the
  kernel applies :func:`montecarlo.variance.windows.apply_window` with that cell's bounds.

A technique with a new mesh adds its kind to ``MESH_KINDS`` and its cell lookup here.
"""

from __future__ import annotations

from numba import njit

from .adjoint import depth_lateral_cell
from .splitting import lateral_level
from .windows import MESH_KINDS, V_KIND

__all__ = ["collision_window"]

_LATERAL = MESH_KINDS["lateral_levels"]
_DEPTH_LATERAL = MESH_KINDS["depth_lateral"]


@njit(cache=True, inline="always")
def collision_window(x, y, z, ux, uy, uz, wv):
    """Cell of the window mesh that holds a photon at (x, y, z) moving along (ux, uy, uz)
    (``wv``: the kernel's window vector; its kind is not 0)."""
    kind = wv[V_KIND]
    if kind == _LATERAL:
        return lateral_level(x, y, wv)
    if kind == _DEPTH_LATERAL:
        return depth_lateral_cell(x, y, z, wv)
    return 0
