"""The body the photons walk in, as the kernel sees it (DESIGN §1, "Beyond the half-space").

A geometry (:mod:`bssrdf_ref.geometry`) is packed into a float64 vector (:func:`geometry_vector`);
the kernel unpacks it once into a tuple of scalars (:func:`geometry_scalars`: a value, not an
array, so the steps that read it on every flight count no references), and four njit functions
answer from it, so that no step of the walk assumes a surface at z = 0:

* :func:`face_hit`: which face a straight flight of length s from (z, uz) reaches (-1: none);
* :func:`distance_to_face`: the distance along the flight to that face;
* :func:`face_normal_cos`: the cosine between the direction and the face's outward normal;
* :func:`surface_coordinates`: the coordinates of a point of a face in which its tallies bin.

Faces are numbered in the order of :data:`bssrdf_ref.geometry.SIDES`: 0 is the top face z = 0
(outward normal +z, the side ``reflect``), 1 the bottom face z = -T of a slab (outward normal
-z, ``transmit``). Both are planes, so a reflection flips uz and a photon moved to a face lies
exactly on it. The half-space's test is the kernel's original one, ``uz > 0 and z + s uz >= 0``,
so that its walks are bit for bit those of the kernel before geometries.

The vector: ``[kind, thickness, η below, images]`` (kind 0: the half-space, 1: the slab; η below
the relative index n_medium / n_below across the bottom face; the top face's is the medium's η of
the launch parameters; images the reflections between a slab's faces that a vertex's next-event
estimate follows, :func:`reflection_images`).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from bssrdf_ref.geometry import SIDES, as_geometry

__all__ = ["geometry_vector", "geometry_scalars", "face_hit", "distance_to_face", "face_normal_cos", "surface_coordinates",
           "face_z", "reflection_images", "G_KIND", "G_THICKNESS", "G_ETA_BELOW", "G_IMAGES", "G_SIZE",
           "IMAGES_MAX", "HALFSPACE", "SLAB", "TOP", "BOTTOM",
           "face_names"]

G_KIND, G_THICKNESS, G_ETA_BELOW, G_IMAGES = range(4)
G_SIZE = 4
#: the most reflections between a slab's faces a next-event estimate follows
IMAGES_MAX = 64
#: the widest inside angle (degrees) at which light crosses a face that reflects without total
#: internal reflection (eta < 1): Fresnel's reflectance beyond it is above 0.5 for eta >= 0.5
_WIDEST_DEG = 80.0
HALFSPACE, SLAB = 0.0, 1.0
TOP, BOTTOM = 0, 1
_KIND_CODE = {"halfspace": HALFSPACE, "slab": SLAB}


def reflection_images(geometry, eta: float, lateral: float) -> int:
    """How many reflections between the faces of a slab a vertex's next-event estimate follows
    (its images, :func:`montecarlo.kernel.nee_image`) so that it covers exits up to ``lateral``
    from the vertex: ceil(lateral / (T tan θ)), θ the widest angle at which light leaves through
    a face that also reflects (the critical angle for η > 1, 80° for η < 1), in [1, IMAGES_MAX];
    0 where no face reflects (η = 1 on both) and for the half-space.

    The image of m reflections lies at least m T below the scored face, so it reaches the exits
    within m T tan θ of the vertex; an exit beyond reaches the tally only as an analog score, a
    rare heavy weight whose error bar misses it (with two images, the single order of a 2-mfp slab
    at η = 1.3 read 25% low 7 mean free paths out, with error bars of 6%).

    Examples
    --------
    >>> from bssrdf_ref.geometry import Slab
    >>> reflection_images(Slab(2.0), 1.3, 8.25)  # tan θc = 1/sqrt(1.3² - 1) = 1.20
    4
    >>> reflection_images(Slab(2.0), 1.0, 8.25), reflection_images(None, 1.3, 8.25)
    (0, 0)
    """
    g = as_geometry(geometry)
    if g.kind != "slab":
        return 0
    tangents = [1.0 / math.sqrt(e * e - 1.0) if e > 1.0 else math.tan(math.radians(_WIDEST_DEG))
                for e in (g.eta_of_side(eta, side) for side in SIDES) if e != 1.0]
    if not tangents:
        return 0
    return int(min(IMAGES_MAX, max(1, math.ceil(lateral / (g.thickness * max(tangents))))))


def geometry_vector(geometry, eta: float, lateral: float = 0.0) -> np.ndarray:
    """The kernel's vector of ``geometry`` (None: the half-space) for a medium of relative index
    ``eta``, its next-event estimates covering exits up to ``lateral`` from a vertex
    (:func:`reflection_images`)."""
    g = as_geometry(geometry)
    v = np.zeros(G_SIZE)
    v[G_KIND] = _KIND_CODE[g.kind]
    if g.kind == "slab":
        v[G_THICKNESS] = g.thickness
        v[G_ETA_BELOW] = g.eta_of_side(eta, "transmit")
        v[G_IMAGES] = reflection_images(g, eta, lateral)
    return v


def face_names(geometry) -> tuple[str, ...]:
    """The sides of ``geometry``'s faces, by face index."""
    return tuple(s for s in SIDES if s in as_geometry(geometry).sides)


@njit(cache=True, inline="always")
def geometry_scalars(gv):
    """The geometry vector as the tuple (kind, thickness, η below) the other functions take."""
    return gv[G_KIND], gv[G_THICKNESS], gv[G_ETA_BELOW]


@njit(cache=True, inline="always")
def face_hit(gs, z, uz, s):
    """The face a flight of length ``s`` from depth ``z`` with direction cosine ``uz`` reaches, or -1
    (``gs``: :func:`geometry_scalars`)."""
    if uz > 0.0 and z + s * uz >= 0.0:
        return TOP
    if gs[G_KIND] == SLAB and uz < 0.0 and z + s * uz <= -gs[G_THICKNESS]:
        return BOTTOM
    return -1


@njit(cache=True, inline="always")
def distance_to_face(gs, face, z, uz):
    """Distance along the direction (cosine ``uz``) from depth ``z`` to ``face``."""
    if face == TOP:
        return -z / uz
    return (-gs[G_THICKNESS] - z) / uz


@njit(cache=True, inline="always")
def face_z(gs, face):
    """The height of a plane face."""
    return 0.0 if face == TOP else -gs[G_THICKNESS]


@njit(cache=True, inline="always")
def face_normal_cos(face, ux, uy, uz):
    """Cosine between the direction and the outward normal of ``face`` (> 0 for a photon leaving)."""
    return uz if face == TOP else -uz


@njit(cache=True, inline="always")
def surface_coordinates(face, x, y, z):
    """The coordinates in which the tallies of ``face`` bin a point of it: (x, y) on both plane
    faces (the bottom face's centred under the entry point)."""
    return x, y


@njit(cache=True, inline="always")
def depth_below(gs, face, z):
    """Distance of a point at height ``z`` from the plane of ``face`` (> 0 inside)."""
    if face == TOP:
        return -z
    return z + gs[G_THICKNESS]
