"""The model interface (DESIGN §3) and the registry of models by name.

A model returns the one quantity of DESIGN §1: ``Rd(x, y)``, the radiant exitance leaving the
surface at (x, y) per unit area per unit power of the incident beam (specular reflection
excluded), for the beam hitting the origin with direction (sin θi, 0, -cos θi).

Implementing a model: subclass :class:`Model` (or :class:`RadialModel` for models that depend on
r = |x| only), set the class attributes, implement ``_rd`` (or ``_rd_radial``) on validated,
broadcast float64 arrays, and ``_total`` where a closed form exists. A built-in model is listed
in ``_REGISTRY`` of ``bssrdf_ref/models/__init__.py``; another package registers its model
through the entry-point group ``bssrdf_ref.models`` (see there and docs/validate.md).

Geometries (:mod:`bssrdf_ref.geometry`). :meth:`Model.exitance` is the exitance per unit area on
one side of any geometry; ``rd`` is its half-space case and stays the one method a plane model
implements (a plug-in written against ``rd(medium, x, y, theta_i)`` works unchanged). A model
derived for another geometry lists its kind in ``geometries`` and implements ``_exitance_on``
(``_radial_on`` for a :class:`RadialModel`) and, where a closed form exists, ``_total_on``. A
model evaluated on a geometry it was not derived for gives its half-space reflectance as it is
and says so with a :class:`DomainWarning` ("ignores the slab's thickness"); it has no
transmittance, and asking for one is a ``ValueError``, never a made-up number.
"""

from __future__ import annotations

import math
import warnings

import numpy as np

from ..geometry import as_geometry, check_side
from ..medium import Medium
from ..validation import as_float_arrays, check_theta_i

__all__ = ["Model", "RadialModel", "DomainWarning"]


class DomainWarning(UserWarning):
    """A model is evaluated outside the domain its paper claims; the numbers are still finite."""


class Model:
    """Base class of the analytic models.

    Attributes
    ----------
    name : str
        Registry name (``standard-dipole`` ...).
    label : str
        Short legend label.
    reference : str
        Paper and equations.
    orders : str
        ``"all"``, ``"multiple"`` or ``"single"``: which scattering orders the curve holds.
    directional : bool
        True when Rd(x, y) depends on θi beyond the factor T12(θi) (not radially symmetric).
    geometries : tuple of str
        The geometry kinds (:mod:`bssrdf_ref.geometry`) the model is derived for; every model is
        derived for the half-space.
    """

    name: str = ""
    label: str = ""
    reference: str = ""
    orders: str = "all"
    directional: bool = False
    geometries: tuple = ("halfspace",)

    # ---- public API -----------------------------------------------------------------------
    def rd(self, medium: Medium, x, y=0.0, theta_i: float = 0.0) -> np.ndarray:
        """Rd(x, y; medium, θi) of DESIGN §1, vectorized over broadcastable ``x`` and ``y``.

        ``theta_i`` is in degrees, in [0, 90).
        """
        self._check_medium(medium)
        theta_i = check_theta_i(theta_i)
        xa, ya = as_float_arrays(x, y)
        self._warn_domain(medium, theta_i)
        out = np.asarray(self._rd(medium, xa, ya, theta_i), dtype=np.float64)
        return out

    def exitance(self, medium: Medium, x, y=0.0, theta_i: float = 0.0, geometry=None,
                 side: str = "reflect") -> np.ndarray:
        """Exitance per unit area per unit incident power on ``side`` of ``geometry`` (DESIGN §1).

        ``geometry`` is a :mod:`bssrdf_ref.geometry` object (None: the half-space, where this is
        :meth:`rd`); ``side`` is ``"reflect"`` (the top face, Rd) or ``"transmit"`` (the bottom
        face of a slab, Tt, at (x, y) under the entry point). On a geometry the model was not
        derived for it gives its half-space reflectance with a :class:`DomainWarning`, and a
        ``ValueError`` for a side it lacks (:meth:`supports`).
        """
        g = self._check_geometry(geometry, side)
        if g.kind == "halfspace":
            return self.rd(medium, x, y, theta_i)
        if g.kind not in self.geometries:
            self._warn_geometry(g)
            return self.rd(medium, x, y, theta_i)
        self._check_medium(medium)
        theta_i = check_theta_i(theta_i)
        xa, ya = as_float_arrays(x, y)
        self._warn_domain(medium, theta_i)
        self._warn_geometry(g, medium)
        return np.asarray(self._exitance_on(medium, xa, ya, theta_i, g, side), dtype=np.float64)

    def supports(self, geometry=None, side: str = "reflect") -> bool:
        """True when the model gives the exitance on ``side`` of ``geometry``: its own, or (on the
        reflecting side) its half-space reflectance, which ignores the geometry."""
        g = as_geometry(geometry)
        check_side(g, side)
        return side == "reflect" or g.kind in self.geometries

    def derived_for(self, geometry=None) -> bool:
        """True when the model's derivation includes ``geometry`` (not only its half-space limit)."""
        return as_geometry(geometry).kind in self.geometries

    def total_on(self, medium: Medium, theta_i: float = 0.0, geometry=None, side: str = "reflect") -> float:
        """Closed-form integral of :meth:`exitance` over ``side`` of ``geometry``; on a geometry
        the model was not derived for, its half-space :meth:`total` with a :class:`DomainWarning`.
        ``NotImplementedError`` when there is no closed form (:meth:`has_total_on`)."""
        g = self._check_geometry(geometry, side)
        if g.kind == "halfspace" or g.kind not in self.geometries:
            if g.kind != "halfspace":
                self._warn_geometry(g)
            return self.total(medium, theta_i)
        self._check_medium(medium)
        theta_i = check_theta_i(theta_i)
        self._warn_domain(medium, theta_i)
        self._warn_geometry(g, medium)
        return float(self._total_on(medium, theta_i, g, side))

    def has_total_on(self, geometry=None) -> bool:
        """True when :meth:`total_on` has a closed form on ``geometry``."""
        g = as_geometry(geometry)
        if g.kind == "halfspace" or g.kind not in self.geometries:
            return self.has_total
        return type(self)._total_on is not Model._total_on

    @property
    def has_total(self) -> bool:
        """True when the model has a closed-form plane integral."""
        return type(self)._total is not Model._total

    def total(self, medium: Medium, theta_i: float = 0.0) -> float:
        """Closed-form ∫ Rd dA (total diffuse reflectance of the curve's orders).

        Raises ``NotImplementedError`` when the model has none (see :attr:`has_total`).
        """
        self._check_medium(medium)
        theta_i = check_theta_i(theta_i)
        self._warn_domain(medium, theta_i)
        return float(self._total(medium, theta_i))

    def domain_issues(self, medium: Medium, theta_i: float = 0.0) -> list[str]:
        """Reasons why (medium, θi) lies outside the model's claimed domain; empty when inside."""
        return []

    # ---- to implement ---------------------------------------------------------------------
    def _rd(self, medium: Medium, x: np.ndarray, y: np.ndarray, theta_i: float) -> np.ndarray:
        raise NotImplementedError

    def _total(self, medium: Medium, theta_i: float) -> float:
        raise NotImplementedError(f"model {self.name!r} has no closed-form total")

    def _exitance_on(self, medium: Medium, x: np.ndarray, y: np.ndarray, theta_i: float, geometry,
                     side: str) -> np.ndarray:
        raise NotImplementedError

    def _total_on(self, medium: Medium, theta_i: float, geometry, side: str) -> float:
        raise NotImplementedError(f"model {self.name!r} has no closed-form total on a {geometry.describe()}")

    # ---- helpers --------------------------------------------------------------------------
    @staticmethod
    def _check_medium(medium):
        if not isinstance(medium, Medium):
            raise ValueError(f"medium must be a bssrdf_ref.Medium; got {type(medium).__name__}")

    def _warn_domain(self, medium, theta_i):
        for issue in self.domain_issues(medium, theta_i):
            warnings.warn(f"{self.name}: {issue}", DomainWarning, stacklevel=3)

    def geometry_issues(self, geometry=None, medium: Medium | None = None) -> list[str]:
        """Why ``geometry`` lies outside the model's derivation; empty when the model covers it. A
        model derived for ``geometry`` may name, given the ``medium``, where its own derivation
        fails there (a slab too thin for it)."""
        g = as_geometry(geometry)
        if g.kind in self.geometries:
            return []
        return [f"a half-space model on a {g.describe()}: its reflectance ignores the {g.kind}'s "
                f"{'thickness' if g.kind == 'slab' else 'shape'}, and it has no transmittance"]

    def _warn_geometry(self, geometry, medium=None):
        for issue in self.geometry_issues(geometry, medium):
            warnings.warn(f"{self.name}: {issue}", DomainWarning, stacklevel=4)

    def _check_geometry(self, geometry, side):
        """The geometry, checked; ``ValueError`` for a side it lacks or a side the model cannot give."""
        g = as_geometry(geometry)
        check_side(g, side)
        if side != "reflect" and g.kind not in self.geometries:
            what = "transmittance" if side == "transmit" else f"{side} side"
            raise ValueError(f"model {self.name} has no {what} on a {g.describe()}: it is derived for the "
                             f"{' and the '.join(self.geometries)} only")
        return g

    def __repr__(self):
        return f"<model {self.name}>"


class RadialModel(Model):
    """A model whose Rd depends on r = sqrt(x² + y²) only, scaled by the entry transmittance."""

    def _rd(self, medium, x, y, theta_i):
        return self._rd_radial(medium, np.sqrt(x * x + y * y), theta_i)  # faster than np.hypot

    def rd_radial(self, medium: Medium, r, theta_i: float = 0.0) -> np.ndarray:
        """Rd as a function of the distance r >= 0 from the entry point."""
        self._check_medium(medium)
        theta_i = check_theta_i(theta_i)
        r = np.asarray(r, dtype=np.float64)
        if not np.all(np.isfinite(r)) or np.any(r < 0):
            raise ValueError("r must be finite and >= 0")
        self._warn_domain(medium, theta_i)
        return np.asarray(self._rd_radial(medium, r, theta_i), dtype=np.float64)

    def _rd_radial(self, medium: Medium, r: np.ndarray, theta_i: float) -> np.ndarray:
        raise NotImplementedError

    def _exitance_on(self, medium, x, y, theta_i, geometry, side):
        return self._radial_on(medium, np.sqrt(x * x + y * y), theta_i, geometry, side)

    def _radial_on(self, medium: Medium, r: np.ndarray, theta_i: float, geometry, side: str) -> np.ndarray:
        """The exitance at distance r from the point under (``transmit``) or at (``reflect``) the entry."""
        raise NotImplementedError


def cos_theta(theta_i_deg: float) -> float:
    """cos θi for θi in degrees."""
    return math.cos(math.radians(theta_i_deg))
