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
=============  ===============================================================================

The *side* of a quantity names the face it is measured on: ``"reflect"`` (the top face, every
geometry) and ``"transmit"`` (the bottom face of a slab).

Examples
--------
>>> Slab(2.0).sides
('reflect', 'transmit')
>>> geometry_from_dict(Slab(2.0, eta_below=1.5).to_dict()) == Slab(2.0, eta_below=1.5)
True
>>> Slab(0.0)
Traceback (most recent call last):
...
ValueError: thickness must be a length > 0 in the medium's unit; got 0
"""

from __future__ import annotations

from dataclasses import dataclass

from .validation import require_positive

__all__ = ["HalfSpace", "Slab", "SIDES", "as_geometry", "geometry_from_dict", "check_side"]

#: every side a geometry may have, in face order: the top face, then the bottom face
SIDES = ("reflect", "transmit")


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


_KINDS = {"halfspace": HalfSpace, "slab": Slab}


def as_geometry(geometry) -> HalfSpace | Slab:
    """``geometry`` checked: None is the half-space; ``ValueError`` for anything but a geometry."""
    if geometry is None:
        return HalfSpace()
    if not isinstance(geometry, tuple(_KINDS.values())):
        raise ValueError(f"geometry must be None, bssrdf_ref.geometry.HalfSpace() or Slab(thickness); "
                         f"got {type(geometry).__name__}")
    return geometry


def geometry_from_dict(d: dict | None) -> HalfSpace | Slab:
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
