"""The kernel's variance-reduction hooks: the named points of the walk where a technique acts.

* ``collision``: after absorption and next-event scoring, before the new direction is drawn.
  :func:`collision_window` finds the photon's cell of the run's weight-window mesh (dispatch on
  the mesh kind of the window vector, :data:`montecarlo.variance.windows.MESH_KINDS`), and the
  kernel applies :func:`montecarlo.variance.windows.apply_window` with that cell's bounds.

* ``flight``: the free path of every flight. :func:`guided_flight` draws it, and returns the
  weight factor of the step it leads to (boundary or collision), for a run whose window vector has
  a guide (slot ``V_GUIDE`` not 0, :mod:`montecarlo.variance.dwivedi`); without one the kernel
  draws the classical exponential itself.
  A flight longer than the windows' checkpoint step stops at the step's end
  (:mod:`montecarlo.variance.windows`, "Checkpoints along a flight"); :func:`guided_survival` is
  the factor of a guided flight that went past it, which replaces the one ``guided_flight`` gave.
* ``scatter``: the new direction at a collision (for the photon and for each copy of a split).
  :func:`guided_direction` draws it and returns its weight factor, for a run with a guide.

A technique with a new mesh adds its kind to ``MESH_KINDS`` and its cell lookup here; one with a
new guide adds its kind code and its branches to the two guide hooks.
"""

from __future__ import annotations

from numba import njit

from .adjoint import depth_lateral_cell
from .dwivedi import C_SIZE, G_NU, G_P_DIRECTION, G_P_DISTANCE, GUIDES, dwivedi_direction, dwivedi_flight, \
    dwivedi_survival
from .splitting import chord_level, lateral_level
from .windows import MESH_KINDS, V_CELLS, V_GUIDE, V_HEADER, V_KIND

__all__ = ["collision_window", "guided_flight", "guided_survival", "guided_direction"]

_LATERAL = MESH_KINDS["lateral_levels"]
_DEPTH_LATERAL = MESH_KINDS["depth_lateral"]
_CHORD = MESH_KINDS["chord_levels"]
_IMPORTANCE = GUIDES["importance"]


@njit(cache=True, inline="always")
def collision_window(x, y, z, ux, uy, uz, wv):
    """Cell of the window mesh that holds a photon at (x, y, z) moving along (ux, uy, uz)
    (``wv``: the kernel's window vector; its kind is not 0)."""
    kind = wv[V_KIND]
    if kind == _LATERAL:
        return lateral_level(x, y, wv)
    if kind == _DEPTH_LATERAL:
        return depth_lateral_cell(x, y, z, wv)
    if kind == _CHORD:
        return chord_level(x, y, z, wv)
    return 0


@njit(cache=True, inline="always")
def _guide_axis(x, y, z, ux, uy, uz, wv):
    """(axis x, y, z, ν) of the guide at (x, y, z): the surface normal and the run's ν, or the
    photon's window cell's axis (mirrored in y for y < 0) and ν."""
    if wv[V_GUIDE] == _IMPORTANCE:
        n = int(wv[V_CELLS])
        b = V_HEADER + 2 * n + C_SIZE * collision_window(x, y, z, ux, uy, uz, wv)
        ay = wv[b + 1] if y >= 0.0 else -wv[b + 1]
        return wv[b], ay, wv[b + 2], wv[b + 3]
    return 0.0, 0.0, 1.0, wv[V_GUIDE + G_NU]


@njit(cache=True)  # not inlined: the unguided walk keeps only the branch (bench_tracer.py --against)
def guided_flight(x, y, z, ux, uy, uz, sigma_t, wv, rng):
    """(free path, weight factor) of a flight from (x, y, z) along (ux, uy, uz) (hook ``flight``;
    the guide slot of ``wv`` is not 0; today's guide: Dwivedi's, :mod:`montecarlo.variance.dwivedi`)."""
    ax, ay, az, nu = _guide_axis(x, y, z, ux, uy, uz, wv)
    return dwivedi_flight(z, uz, ax * ux + ay * uy + az * uz, nu, wv[V_GUIDE + G_P_DISTANCE], sigma_t, rng)


@njit(cache=True)  # not inlined, as guided_flight
def guided_survival(x, y, z, ux, uy, uz, t, sigma_t, wv):
    """Weight factor of a flight from (x, y, z) along (ux, uy, uz), drawn by :func:`guided_flight`,
    that went past ``t`` (a window checkpoint; the guide slot of ``wv`` is not 0)."""
    ax, ay, az, nu = _guide_axis(x, y, z, ux, uy, uz, wv)
    return dwivedi_survival(ax * ux + ay * uy + az * uz, nu, wv[V_GUIDE + G_P_DISTANCE], sigma_t, t)


@njit(cache=True)  # not inlined, as guided_flight
def guided_direction(x, y, z, ux, uy, uz, g, wv, rng):
    """(new direction, weight factor) of a scattering at (x, y, z) from (ux, uy, uz) (hook
    ``scatter``; the guide slot of ``wv`` is not 0)."""
    ax, ay, az, nu = _guide_axis(x, y, z, ux, uy, uz, wv)
    return dwivedi_direction(ux, uy, uz, ax, ay, az, nu, wv[V_GUIDE + G_P_DIRECTION], g, rng)
