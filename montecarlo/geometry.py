"""The body the photons walk in, as the kernel sees it (DESIGN §1, "Beyond the half-space").

A geometry (:mod:`bssrdf_ref.geometry`) is packed into a float64 vector (:func:`geometry_vector`);
the kernel unpacks it once into a tuple of scalars (:func:`geometry_scalars`: a value, not an
array, so the steps that read it on every flight count no references), and these njit functions
answer from it, so that no step of the walk assumes a surface at z = 0:

* :func:`flight_face`: which face a straight flight of length s from (x, y, z) along u reaches
  (-1: none; :func:`face_hit` on planes, :func:`sphere_reached` on a sphere);
* on a plane face, :func:`move_to_face` (the point where the flight meets it, exactly on it) and
  :func:`face_normal_cos` (the cosine between the direction and its outward normal); the
  surface coordinates are (x, y) and a reflection flips uz;
* on a sphere, :func:`sphere_crossing` (the point, put radially onto the sphere, and the cosine),
  :func:`sphere_reflect` (u - 2 (u·n) n) and :func:`sphere_chart` (the chart coordinates).

The kernel compiles its walk twice (:func:`montecarlo.kernel._trace`): for plane faces and for a
curved body, the choice a literal of each, so that the half-space's walk holds none of the
sphere's code. With the sphere's branches in one walk, chosen at run time, the half-space lost
7-12% of its events/s (benchmarks/bench_tracer.py --against, whatever the order or inlining of
the branches).

Faces are numbered in the order of :data:`bssrdf_ref.geometry.SIDES`: 0 is the top face z = 0
(outward normal +z, the side ``reflect``), 1 the bottom face z = -T of a slab (outward normal
-z, ``transmit``); a sphere has one face, 0, its whole surface. A plane face reflects by flipping
uz and a photon moved to it lies exactly on it. The half-space's test is the kernel's original
one, ``uz > 0 and z + s uz >= 0``, so that its walks are bit for bit those of the kernel before
geometries.

The sphere of radius R is centred at (0, 0, -R), so that the entry point is the origin with the
normal +z (:class:`bssrdf_ref.geometry.Sphere`). The distance to its surface along u from a point
p inside is t = -b + sqrt(b² - c) with q = p - centre, b = q·u and c = |q|² - R² = x² + y² + z(z + 2R)
(written so, c is accurate next to the surface, where |q|² - R² would cancel), taken as
-c / (b + sqrt(b² - c)) for b > 0 (a flight toward the nearer surface, without the cancellation).
A photon moved to the surface is put back on it radially (q scaled to length R). Its tallies bin
the azimuthal-equidistant chart (u, v) = Rγ (cos φ, sin φ) of the exit point (γ the polar angle
from the entry point at the centre, φ = atan2(y, x)).

The vector: ``[kind, thickness, η below, images, radius, distant]`` (kind 0: the half-space, 1: the
slab, 2: the sphere; distant 1 for a sphere under the distant light, whose photons enter across its
disk, :func:`sphere_distant_entry`, instead of at P; η below the relative index n_medium / n_below across the bottom face; the top
face's is the medium's η of the launch parameters; images the reflections between a slab's faces
that a vertex's next-event estimate follows, :func:`reflection_images`).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from bssrdf_ref.geometry import SIDES, as_geometry

__all__ = ["geometry_vector", "geometry_scalars", "face_hit", "flight_face", "distance_to_face", "move_to_face",
           "face_normal_cos", "sphere_exit_distance", "sphere_reached", "sphere_crossing", "sphere_reflect",
           "sphere_chart", "sphere_distant_entry", "face_z", "reflection_images", "G_KIND", "G_THICKNESS", "G_ETA_BELOW", "G_IMAGES",
           "G_RADIUS", "G_DISTANT", "G_SIZE", "IMAGES_MAX", "HALFSPACE", "SLAB", "SPHERE", "TOP", "BOTTOM", "face_names"]

G_KIND, G_THICKNESS, G_ETA_BELOW, G_IMAGES, G_RADIUS, G_DISTANT = range(6)
G_SIZE = 6
#: the most reflections between a slab's faces a next-event estimate follows
IMAGES_MAX = 64
#: the widest inside angle (degrees) at which light crosses a face that reflects without total
#: internal reflection (eta < 1): Fresnel's reflectance beyond it is above 0.5 for eta >= 0.5
_WIDEST_DEG = 80.0
HALFSPACE, SLAB, SPHERE = 0.0, 1.0, 2.0
TOP, BOTTOM = 0, 1
_KIND_CODE = {"halfspace": HALFSPACE, "slab": SLAB, "sphere": SPHERE}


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
    if g.kind == "sphere":
        v[G_RADIUS] = g.radius
        v[G_DISTANT] = 1.0 if g.lit else 0.0
    return v


def face_names(geometry) -> tuple[str, ...]:
    """The sides of ``geometry``'s faces, by face index."""
    return tuple(s for s in SIDES if s in as_geometry(geometry).sides)


@njit(cache=True, inline="always")
def geometry_scalars(gv):
    """The geometry vector as the tuple (kind, thickness, η below, images, radius, distant) the
    other functions take."""
    return gv[G_KIND], gv[G_THICKNESS], gv[G_ETA_BELOW], gv[G_IMAGES], gv[G_RADIUS], gv[G_DISTANT]


@njit(cache=True, inline="always")
def sphere_exit_distance(radius, x, y, z, ux, uy, uz):
    """Distance along the unit direction u from a point inside the sphere (centre (0, 0, -R)) to its
    surface (module docstring: the form without cancellation on both sides)."""
    b = x * ux + y * uy + (z + radius) * uz
    c = x * x + y * y + z * (z + 2.0 * radius)
    h = max(b * b - c, 0.0)
    if b > 0.0:
        return -c / (b + math.sqrt(h))
    return math.sqrt(h) - b


@njit(cache=True, inline="always")
def sphere_reached(radius, x, y, z, ux, uy, uz, s):
    """True when a flight of length ``s`` from (x, y, z) along the unit u reaches the sphere's surface:
    its end lies outside, |q + s u|² - R² = c + s (2b + s) >= 0, beyond the far root, s >= -b (for a
    point that rounding left just outside, the near root lies at s <= -b), the test that
    :func:`sphere_exit_distance`'s root answers, without its square root and division."""
    b = x * ux + y * uy + (z + radius) * uz
    c = x * x + y * y + z * (z + 2.0 * radius)
    return c + s * (2.0 * b + s) >= 0.0 and s + b >= 0.0


@njit(cache=True, inline="always")
def face_hit(gs, z, uz, s):
    """The plane face a flight of length ``s`` from depth ``z`` with direction cosine ``uz`` reaches,
    or -1 (``gs``: :func:`geometry_scalars`)."""
    if uz > 0.0 and z + s * uz >= 0.0:
        return TOP
    if gs[G_KIND] == SLAB and uz < 0.0 and z + s * uz <= -gs[G_THICKNESS]:
        return BOTTOM
    return -1


@njit(cache=True, inline="always")
def flight_face(curved, gs, x, y, z, ux, uy, uz, s):
    """The face a flight of length ``s`` from (x, y, z) along u reaches, or -1: the sphere's surface
    in the walk of a curved body (``curved``, a constant of the compiled walk), else a plane face."""
    if curved:
        return TOP if sphere_reached(gs[G_RADIUS], x, y, z, ux, uy, uz, s) else -1
    return face_hit(gs, z, uz, s)


@njit(cache=True, inline="always")
def distance_to_face(gs, face, z, uz):
    """Distance along the direction (cosine ``uz``) from depth ``z`` to the plane ``face``."""
    if face == TOP:
        return -z / uz
    return (-gs[G_THICKNESS] - z) / uz


@njit(cache=True, inline="always")
def face_z(gs, face):
    """The height of a plane face."""
    return 0.0 if face == TOP else -gs[G_THICKNESS]


@njit(cache=True, inline="always")
def move_to_face(gs, face, x, y, z, ux, uy, uz):
    """The point where the flight from (x, y, z) along (ux, uy, uz) meets the plane ``face``, on it
    exactly."""
    t = distance_to_face(gs, face, z, uz)
    return x + t * ux, y + t * uy, face_z(gs, face)


@njit(cache=True, inline="always")
def face_normal_cos(face, ux, uy, uz):
    """Cosine between the direction and the outward normal of the plane ``face`` (> 0 for a photon
    leaving)."""
    return uz if face == TOP else -uz


@njit(cache=True, inline="always")
def sphere_crossing(radius, x, y, z, ux, uy, uz):
    """The flight from (x, y, z) along u meeting the sphere: the point (put radially onto it) and the
    cosine between u and the outward normal there."""
    t = sphere_exit_distance(radius, x, y, z, ux, uy, uz)
    qx, qy, qz = x + t * ux, y + t * uy, z + t * uz + radius
    f = 1.0 / math.sqrt(qx * qx + qy * qy + qz * qz)
    nx, ny, nz = qx * f, qy * f, qz * f
    return nx * radius, ny * radius, nz * radius - radius, ux * nx + uy * ny + uz * nz


@njit(cache=True, inline="always")
def sphere_reflect(radius, x, y, z, ux, uy, uz):
    """u - 2 (u·n) n at the point (x, y, z) of the sphere (renormalised)."""
    nx, ny, nz = x / radius, y / radius, (z + radius) / radius
    d = 2.0 * (ux * nx + uy * ny + uz * nz)
    rx, ry, rz = ux - d * nx, uy - d * ny, uz - d * nz
    f = 1.0 / math.sqrt(rx * rx + ry * ry + rz * rz)
    return rx * f, ry * f, rz * f


@njit(cache=True, inline="always")
def sphere_chart(radius, x, y, z):
    """The coordinates in which the tallies bin a point (x, y, z) of the sphere: the azimuthal-
    equidistant chart (Rγ cos φ, Rγ sin φ) around the entry point."""
    lateral = math.sqrt(x * x + y * y)
    if lateral == 0.0:
        return (0.0 if z > -radius else math.pi * radius), 0.0
    rho = radius * math.atan2(lateral, z + radius)
    return rho * x / lateral, rho * y / lateral


@njit(cache=True, inline="always")
def sphere_distant_entry(radius, eta, xi1, xi2):
    """Where and how a photon of the distant light (travelling -z, unit irradiance across it)
    enters the sphere, from two uniforms: the point of the disk at ρ = R sqrt(ξ1), azimuth 2π ξ2
    (uniform over the disk, so each photon carries the power πR² / N), lifted onto the lit
    hemisphere, where cos θi = sqrt(1 - ξ1) (the normal's z); the refracted direction
    ω_t = d/η + (cos θi/η - cos θt) n (Snell's law in vector form, d = (0, 0, -1)). Returns
    (x, y, z, ux, uy, uz, cos θi); z = -R ξ1 / (1 + cos θi) (that is, R (cos θi - 1), without the
    cancellation near P). Needs η >= 1 (no total reflection on entry)."""
    cos_i = math.sqrt(1.0 - xi1)
    rho = radius * math.sqrt(xi1)
    phi = 2.0 * math.pi * xi2
    x = rho * math.cos(phi)
    y = rho * math.sin(phi)
    z = -radius * xi1 / (1.0 + cos_i)
    cos_t = math.sqrt(1.0 - xi1 / (eta * eta))
    k = cos_i / eta - cos_t
    inv_r = 1.0 / radius
    ux = k * x * inv_r
    uy = k * y * inv_r
    uz = -1.0 / eta + k * cos_i
    return x, y, z, ux, uy, uz, cos_i
