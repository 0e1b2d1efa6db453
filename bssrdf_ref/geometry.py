"""The scene's geometry (DESIGN §1, "Beyond the half-space"): the body the medium fills.

A geometry is a frozen, validated object that the tracer and the models share. The beam always
hits the origin of the top face z = 0, travelling (sin θi, 0, -cos θi); lengths are in the
medium's length unit (the reciprocal unit of σ).

=============  ===============================================================================
``HalfSpace``  the medium fills z < 0 (every scene before the slab). Its one face is the top,
               where the reflectance Rd(x, y) is measured.
``Slab``       the medium fills -T < z < 0. Reflectance on the top face (z = 0, in today's
               coordinates) and transmittance Tt(x, y) on the bottom face (z = -T, (x, y)
               centred under the entry point). The index outside the bottom face is that of
               the top unless ``eta_below`` says otherwise.
``Sphere``     the medium fills the ball of radius R centred at (0, 0, -R): the beam hits the
               point P = 0 of its surface, whose outward normal there is +z, so the beam's
               incidence θi is to the local normal and its plane of incidence is the xz plane.
               One face, the whole sphere (the side ``reflect``).
=============  ===============================================================================

The sphere's surface chart (:meth:`Sphere.chart`) is azimuthal equidistant around P: a point at
polar angle γ from P (the angle at the centre) and azimuth φ = atan2(y, x) (0 on the forward
side) has chart coordinates u = Rγ cos φ, v = Rγ sin φ, so ρ = sqrt(u² + v²) = Rγ is the arc
length from P and, on the great circle of the plane of incidence (v = 0), u is the signed arc
length s = Rγ (forward positive, as x on the plane). The tallies bin exits in these coordinates
as they bin (x, y) on a plane (a strip |v| < w/2, annuli in ρ, a grid in (u, v)); a bin's value is
per unit area of the sphere, dA = J du dv with J = sin(ρ/R) / (ρ/R) (:meth:`Sphere.jacobian`).
As R → ∞ the chart becomes the plane's (x, y).

The *side* of a quantity names the face it is measured on: ``"reflect"`` (the top face, every
geometry) and ``"transmit"`` (the bottom face of a slab).

Examples
--------
>>> Slab(2.0).sides
('reflect', 'transmit')
>>> geometry_from_dict(Slab(2.0, eta_below=1.5).to_dict()) == Slab(2.0, eta_below=1.5)
True
>>> Sphere(2.0).chart(0.0, 0.0, -4.0)  # the antipode of P: arc length πR
(6.283185307179586, 0.0)
>>> Slab(0.0)
Traceback (most recent call last):
...
ValueError: thickness must be a length > 0 in the medium's unit; got 0
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .validation import require_positive

__all__ = ["HalfSpace", "Slab", "Sphere", "SIDES", "SPHERE_LIGHTS", "as_geometry", "geometry_from_dict", "check_side"]

#: every side a geometry may have, in face order: the top face, then the bottom face
SIDES = ("reflect", "transmit")
#: a sphere's lights: the pencil beam at P, or a distant light over its whole disk
SPHERE_LIGHTS = ("beam", "distant")


@dataclass(frozen=True)
class HalfSpace:
    """The medium fills z < 0; its surface z = 0 has the outward normal (0, 0, 1)."""

    kind = "halfspace"
    sides = ("reflect",)

    def to_dict(self) -> dict:
        return {"kind": self.kind}

    def eta_of_side(self, eta: float, side: str) -> float:
        """Relative index n_medium / n_outside across the face of ``side``."""
        check_side(self, side)
        return eta

    def describe(self) -> str:
        return "half-space"


@dataclass(frozen=True)
class Slab:
    """The medium fills -T < z < 0: top face z = 0 (outward normal +z), bottom face z = -T (-z).

    Parameters
    ----------
    thickness : float
        T > 0, in the medium's length unit.
    eta_below : float or None
        Relative index n_medium / n_below across the bottom face; None (the default): the
        medium's own η, the same outside index on both faces.
    """

    thickness: float
    eta_below: float | None = None

    kind = "slab"
    sides = SIDES

    def __post_init__(self):
        object.__setattr__(self, "thickness",
                           require_positive("thickness", self.thickness, "a length > 0 in the medium's unit"))
        if self.eta_below is not None:
            object.__setattr__(self, "eta_below", require_positive("eta_below", self.eta_below, "n_medium / n_below > 0"))

    def to_dict(self) -> dict:
        return {"kind": self.kind, "thickness": self.thickness,
                **({} if self.eta_below is None else {"eta_below": self.eta_below})}

    def eta_of_side(self, eta: float, side: str) -> float:
        """Relative index n_medium / n_outside across the face of ``side`` (``eta``: the medium's)."""
        check_side(self, side)
        return eta if side == "reflect" or self.eta_below is None else self.eta_below

    def describe(self) -> str:
        below = "" if self.eta_below is None else f", η below {self.eta_below:g}"
        return f"slab T={self.thickness:g}{below}"


@dataclass(frozen=True)
class Sphere:
    """The medium fills the ball |p - c| < R, c = (0, 0, -R); the beam enters at P = 0 (normal +z).

    Parameters
    ----------
    radius : float
        R > 0, in the medium's length unit.
    light : str
        ``"beam"`` (default): the pencil beam at P, as on every geometry. ``"distant"``: a distant
        collimated light travelling -z with unit irradiance across its direction, covering the
        sphere's whole disk (incident power πR²), so a point at polar angle γ < π/2 from P is lit
        at incidence θi = γ (the lit sphere; the tracer's launch
        :func:`montecarlo.geometry.sphere_distant_entry`). P is the point that faces the light.

    The surface chart (module docstring) maps a point of the sphere to (u, v) = Rγ (cos φ, sin φ);
    :meth:`point` is its inverse, :meth:`jacobian` its area element, :meth:`cell_area` and
    :meth:`annulus_area` the area of the sphere over a chart rectangle and a chart annulus.
    """

    radius: float
    light: str = "beam"

    kind = "sphere"
    sides = ("reflect",)

    def __post_init__(self):
        object.__setattr__(self, "radius", require_positive("radius", self.radius, "a length > 0 in the medium's unit"))
        if self.light not in SPHERE_LIGHTS:
            raise ValueError(f"light must be one of {', '.join(SPHERE_LIGHTS)}; got {self.light!r}")

    def to_dict(self) -> dict:
        return {"kind": self.kind, "radius": self.radius, **({} if self.light == "beam" else {"light": self.light})}

    @property
    def lit(self) -> bool:
        """True under the distant light (the lit sphere), False under the pencil beam at P."""
        return self.light == "distant"

    def eta_of_side(self, eta: float, side: str) -> float:
        """Relative index n_medium / n_outside across the surface."""
        check_side(self, side)
        return eta

    def describe(self) -> str:
        return f"sphere R={self.radius:g}" + (" lit by a distant light" if self.lit else "")

    @property
    def centre(self) -> np.ndarray:
        return np.array([0.0, 0.0, -self.radius])

    @property
    def arc_max(self) -> float:
        """The longest arc length from P, πR (the antipode): the chart covers ρ <= πR."""
        return math.pi * self.radius

    def chart(self, x, y, z):
        """Chart coordinates (u, v) of surface points (x, y, z) (projected radially onto the sphere)."""
        x, y, z = (np.asarray(a, dtype=np.float64) for a in (x, y, z))
        lateral = np.hypot(x, y)
        rho = self.radius * np.arctan2(lateral, z + self.radius)
        with np.errstate(invalid="ignore", divide="ignore"):
            cu = np.where(lateral > 0.0, x / lateral, 1.0)
            cv = np.where(lateral > 0.0, y / lateral, 0.0)
        u, v = rho * cu, rho * cv
        return (float(u), float(v)) if u.ndim == 0 else (u, v)

    def polar(self, u, v):
        """(γ, φ) of chart points: polar angle from P at the centre, and azimuth atan2(v, u)."""
        u, v = np.asarray(u, dtype=np.float64), np.asarray(v, dtype=np.float64)
        return np.hypot(u, v) / self.radius, np.arctan2(v, u)

    def point(self, u, v) -> np.ndarray:
        """The surface points of chart points (u, v), shape (..., 3); ``ValueError`` beyond ρ = πR."""
        gamma, phi = self.polar(u, v)
        if np.any(gamma > math.pi * (1.0 + 1e-12)):
            raise ValueError(f"chart points must lie within the arc length πR = {self.arc_max:g} of the entry point")
        s = self.radius * np.sin(gamma)
        return np.stack([s * np.cos(phi), s * np.sin(phi), self.radius * (np.cos(gamma) - 1.0)], axis=-1)

    def normal(self, u, v) -> np.ndarray:
        """The outward unit normals at chart points (u, v), shape (..., 3)."""
        return (self.point(u, v) - self.centre) / self.radius

    def jacobian(self, u, v) -> np.ndarray:
        """Area of the sphere per unit chart area at (u, v): sin(ρ/R) / (ρ/R), 0 beyond ρ = πR."""
        t = np.hypot(np.asarray(u, dtype=np.float64), np.asarray(v, dtype=np.float64)) / self.radius
        return np.where(t < math.pi, np.sinc(t / math.pi), 0.0)

    def annulus_area(self, r0, r1) -> np.ndarray:
        """Area of the sphere at arc lengths ρ in [r0, r1] from P: 2πR² (cos(r0/R) - cos(r1/R)),
        written as 4πR² sin((r1 + r0)/2R) sin((r1 - r0)/2R), free of cancellation at large R."""
        c = np.minimum(np.asarray(r0, dtype=np.float64), self.arc_max), np.minimum(np.asarray(r1, dtype=np.float64),
                                                                                    self.arc_max)
        return 4.0 * math.pi * self.radius ** 2 * (np.sin(0.5 * (c[1] + c[0]) / self.radius)
                                                    * np.sin(0.5 * (c[1] - c[0]) / self.radius))

    def cell_area(self, u0, u1, v0, v1, nodes: int = 12, panels: int = 8) -> np.ndarray:
        """Area of the sphere over the chart rectangles [u0, u1] x [v0, v1] (broadcast arrays):
        Gauss-Legendre of :meth:`jacobian` on ``panels`` x ``panels`` panels of ``nodes``² nodes each.
        The Jacobian is analytic inside ρ < πR and has a kink at ρ = πR, where the quadrature
        loses its order (relative error there below 1e-5 at the defaults)."""
        t, wt = np.polynomial.legendre.leggauss(nodes)
        a = (np.arange(panels)[:, None] + 0.5 * (t[None, :] + 1.0)).ravel() / panels  # in [0, 1]
        wa = np.tile(wt, panels) / (2.0 * panels)
        u0, u1, v0, v1 = np.broadcast_arrays(*(np.asarray(q, dtype=np.float64) for q in (u0, u1, v0, v1)))
        uu = u0[..., None, None] + (u1 - u0)[..., None, None] * a[:, None]
        vv = v0[..., None, None] + (v1 - v0)[..., None, None] * a[None, :]
        j = self.jacobian(uu, vv)
        return (u1 - u0) * (v1 - v0) * np.einsum("...ij,i,j->...", j, wa, wa)


_KINDS = {"halfspace": HalfSpace, "slab": Slab, "sphere": Sphere}


def as_geometry(geometry) -> HalfSpace | Slab | Sphere:
    """``geometry`` checked: None is the half-space; ``ValueError`` for anything but a geometry."""
    if geometry is None:
        return HalfSpace()
    if not isinstance(geometry, tuple(_KINDS.values())):
        raise ValueError(f"geometry must be None, bssrdf_ref.geometry.HalfSpace(), Slab(thickness) or "
                         f"Sphere(radius); "
                         f"got {type(geometry).__name__}")
    return geometry


def geometry_from_dict(d: dict | None) -> HalfSpace | Slab | Sphere:
    """Inverse of ``to_dict`` (None: the half-space); ``ValueError`` naming an unknown kind or key."""
    if d is None:
        return HalfSpace()
    d = dict(d)
    kind = d.pop("kind", None)
    if kind not in _KINDS:
        raise ValueError(f"geometry kind must be one of {', '.join(_KINDS)}; got {kind!r}")
    try:
        return _KINDS[kind](**d)
    except TypeError:
        raise ValueError(f"{kind} geometry takes {sorted(_KINDS[kind].__dataclass_fields__)}; got {sorted(d)}") from None


def check_side(geometry, side: str) -> str:
    """``side`` if ``geometry`` has it, else ``ValueError`` naming the sides it has."""
    if side not in geometry.sides:
        raise ValueError(f"side must be one of {', '.join(geometry.sides)} for a {geometry.describe()}; got {side!r}")
    return side
