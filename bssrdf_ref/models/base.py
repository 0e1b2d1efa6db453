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

Curved surfaces (a :class:`~bssrdf_ref.geometry.Sphere`). A model is evaluated between two
surface points through :meth:`Model.exitance_between` (x_i, n_i, ω_i; x_o, n_o), which a model
offers by implementing ``_exitance_between``: a :class:`RadialModel` at the chord |x_o - x_i|
(what renderers do, pbrt's ``Sr(|po - pi|)``), a directional plane model through
:meth:`Model._rd_at_chord`, the directional dipole with its own geometry. On a sphere
:meth:`Model.exitance` maps the chart point (u, v) to x_o, n_o and the beam to x_i = 0,
n_i = +z, ω_i = (sin θi, 0, -cos θi). A model with no two-point evaluation (a plug-in written
against ``rd`` alone) is refused on a curved surface with a ``ValueError``, never evaluated as if
the surface were flat.
"""

from __future__ import annotations

import math
import warnings

import numpy as np

from ..geometry import as_geometry, check_side
from ..medium import Medium
from ..validation import as_float_arrays, check_theta_i

__all__ = ["Model", "RadialModel", "DomainWarning", "CURVED", "beam_entry"]

#: geometry kinds whose surface is curved: a model is evaluated there between two surface points
CURVED = ("sphere",)
_KIND_WORDS = {"halfspace": "plane (half-space)", "slab": "slab"}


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
    #: how :meth:`exitance_between` evaluates the model on a curved surface, in words
    curved_rule: str = ""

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
        ``ValueError`` for a side it lacks (:meth:`supports`). On a curved geometry (:data:`CURVED`,
        the sphere) ``x``, ``y`` are the chart coordinates (u, v) of the exit point, and the model is
        evaluated between the beam's entry and that point (:meth:`exitance_between`); a model with
        no such evaluation is a ``ValueError``.
        """
        g = self._check_geometry(geometry, side)
        if g.kind == "halfspace":
            return self.rd(medium, x, y, theta_i)
        if g.kind in CURVED and g.kind not in self.geometries:
            return self._exitance_on_surface(medium, x, y, theta_i, g)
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
        if g.kind in CURVED and g.kind not in self.geometries:
            return self.has_exitance_between
        return side == "reflect" or g.kind in self.geometries

    def derived_for(self, geometry=None) -> bool:
        """True when the model's derivation includes ``geometry`` (not only its half-space limit)."""
        return as_geometry(geometry).kind in self.geometries

    def total_on(self, medium: Medium, theta_i: float = 0.0, geometry=None, side: str = "reflect") -> float:
        """Closed-form integral of :meth:`exitance` over ``side`` of ``geometry``; on a geometry
        the model was not derived for, its half-space :meth:`total` with a :class:`DomainWarning`.
        ``NotImplementedError`` when there is no closed form (:meth:`has_total_on`), as on a curved
        geometry the model was not derived for (the half-space total is not the sphere's)."""
        g = self._check_geometry(geometry, side)
        if g.kind in CURVED and g.kind not in self.geometries:
            raise NotImplementedError(f"model {self.name!r} has no closed-form total on a {g.describe()}")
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
        if g.kind in CURVED and g.kind not in self.geometries:
            return False
        if g.kind == "halfspace" or g.kind not in self.geometries:
            return self.has_total
        return type(self)._total_on is not Model._total_on

    def exitance_between(self, medium: Medium, xi, ni, wi, xo, no) -> np.ndarray:
        """Exitance per unit area at ``xo`` per unit incident power (DESIGN §1), for a beam that
        enters the surface at ``xi``, between two points of any surface.

        Parameters
        ----------
        medium : Medium
        xi, ni, wi : array_like, shape (3,)
            The entry point, the outward unit normal there, and the beam's unit direction of travel
            outside the surface (-ωi·ni = cos θi in (0, 1], θi < 90°).
        xo, no : array_like, shape (..., 3)
            Exit points and their outward unit normals, broadcast against each other.

        Returns
        -------
        ndarray of shape (...): radiant exitance at ``xo`` summed over the exit directions (the
        hemisphere about ``no``), the specular reflection at ``xi`` excluded. On DESIGN §1's plane
        (xi = 0, ni = no = +z, xo = (x, y, 0)) it is :meth:`rd`.

        ``ValueError`` for a model that has no evaluation between two points
        (:attr:`has_exitance_between`: a plane model implementing ``rd`` alone), or bad input.

        Examples
        --------
        >>> from bssrdf_ref import Medium
        >>> from bssrdf_ref.models import get_model
        >>> m, z = Medium(1.0, 0.01), [0.0, 0.0, 1.0]
        >>> dd = get_model("directional-dipole")
        >>> a = dd.exitance_between(m, [0, 0, 0], z, [0, 0, -1], [2.0, 0, 0], z)
        >>> bool(abs(a / dd.rd(m, 2.0) - 1) < 1e-12)
        True
        """
        self._check_medium(medium)
        if not self.has_exitance_between:
            raise ValueError(f"model {self.name} has no evaluation between two surface points: it is "
                             f"evaluated on the {self._flat_kinds()} only")
        xi, ni, wi = (_vector(n, v, unit=(n != "xi")) for n, v in (("xi", xi), ("ni", ni), ("wi", wi)))
        cos_i = -float(np.dot(wi, ni))
        if not cos_i > 0.0:
            raise ValueError(f"wi must travel into the surface at xi: -wi·ni in (0, 1]; got {cos_i:g}")
        theta_i = check_theta_i(math.degrees(math.acos(min(cos_i, 1.0))))
        xo, no = _points(xo, no)
        self._warn_domain(medium, theta_i)
        return self._between(medium, xi, ni, wi, xo, no, theta_i)

    def exitance_pairs(self, medium: Medium, xi, ni, wi, xo, no) -> np.ndarray:
        """:meth:`exitance_between` for N pairs at once: the beam k (entry point ``xi[k]``, normal
        ``ni[k]``, direction ``wi[k]``) seen at exit point ``xo[k]`` (normal ``no[k]``), arrays of
        shape (N, 3) broadcast against each other; returns shape (N,). Validated once for all the
        pairs; the domain warnings are those of the most oblique entry. The same numbers as N calls
        of :meth:`exitance_between` (to round-off): by default one call of the model's own
        evaluation per distinct entry; a model may evaluate all pairs at once (``_pairs``).
        Quadratures over entry points (:mod:`bssrdf_ref.render.sphere`) use it: a call of
        :meth:`exitance_between` costs 0.1-1 ms before its first exit point."""
        self._check_medium(medium)
        if not self.has_exitance_between:
            raise ValueError(f"model {self.name} has no evaluation between two surface points: it is "
                             f"evaluated on the {self._flat_kinds()} only")
        arrays = [np.asarray(a, dtype=np.float64) for a in (xi, ni, wi, xo, no)]
        try:
            xi, ni, wi, xo, no = (np.ascontiguousarray(a) for a in np.broadcast_arrays(*arrays))
        except ValueError:
            raise ValueError("xi, ni, wi, xo and no must broadcast against each other") from None
        if xi.ndim != 2 or xi.shape[1] != 3 or not all(np.all(np.isfinite(a)) for a in (xi, ni, wi, xo, no)):
            raise ValueError(f"pairs must be finite arrays of shape (N, 3); got shape {xi.shape}")
        for name, a in (("ni", ni), ("wi", wi), ("no", no)):
            if np.any(np.abs(np.sum(a * a, axis=-1) - 1.0) > 1e-9):
                raise ValueError(f"{name} must hold unit vectors")
        cos_i = -np.sum(wi * ni, axis=-1)
        if not np.all(cos_i > 0.0):
            raise ValueError(f"wi must travel into the surface at xi: -wi·ni in (0, 1]; got {float(cos_i.min()):g}")
        theta = np.degrees(np.arccos(np.minimum(cos_i, 1.0)))
        if theta.size:
            self._warn_domain(medium, check_theta_i(float(theta.max())))
        return self._pairs(medium, xi, ni, wi, xo, no, theta)

    def _pairs(self, medium, xi, ni, wi, xo, no, theta) -> np.ndarray:
        """:meth:`exitance_pairs` validated: one :meth:`_between` per distinct entry (xi, ni, wi)."""
        out = np.empty(xi.shape[0])
        if not out.size:
            return out
        _, first, inv = np.unique(np.concatenate([xi, ni, wi], axis=1), axis=0, return_index=True,
                                  return_inverse=True)
        inv = inv.ravel()
        order = np.argsort(inv, kind="stable")
        bounds = np.searchsorted(inv[order], np.arange(first.size + 1))
        for g, k in enumerate(first):
            idx = order[bounds[g]:bounds[g + 1]]
            out[idx] = self._between(medium, xi[k], ni[k], wi[k], xo[idx], no[idx], float(theta[k]))
        return out

    @property
    def has_exitance_between(self) -> bool:
        """True when the model is evaluated between two surface points (:meth:`exitance_between`),
        and so on a curved geometry."""
        return type(self)._exitance_between is not Model._exitance_between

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

    def _exitance_between(self, medium: Medium, xi: np.ndarray, ni: np.ndarray, wi: np.ndarray, xo: np.ndarray,
                          no: np.ndarray, theta_i: float) -> np.ndarray:
        """The exitance at ``xo`` (..., 3), normals ``no`` (..., 3), for the beam ``wi`` entering
        at ``xi`` (normal ``ni``) at incidence ``theta_i`` (degrees, = arccos(-wi·ni)); validated."""
        raise NotImplementedError

    def _rd_at_chord(self, medium: Medium, xi, ni, wi, xo, theta_i: float) -> np.ndarray:
        """The plane model ``_rd`` at the chord: at the plane point (x, y) = r (cos φ, sin φ), r =
        |xo - xi| the chord length and φ the chord's azimuth about ``ni`` from the plane of
        incidence (ê1 the tangential part of ``wi``, forward; ê2 = ni × ê1). A chord along ``ni``
        (no azimuth, the antipode of a sphere) is taken at φ = 0, and at normal incidence ê1 is
        any tangent (the plane model is then radially symmetric): stated choices.

        On a sphere hit at P = 0 this is r = |xo| and φ the chart azimuth atan2(v, u); on the
        plane it is (x, y) itself."""
        d = xo - xi
        r = np.sqrt(np.sum(d * d, axis=-1))
        e1, e2 = _tangent_frame(ni, wi)
        a, b = d @ e1, d @ e2
        lat = np.sqrt(a * a + b * b)
        safe = np.where(lat > 1e-12 * r, lat, 1.0)
        x = np.where(lat > 1e-12 * r, r * a / safe, r)
        y = np.where(lat > 1e-12 * r, r * b / safe, 0.0)
        return self._rd(medium, x, y, theta_i)

    def _between(self, medium, xi, ni, wi, xo, no, theta_i) -> np.ndarray:
        shape = np.broadcast_shapes(xo.shape, no.shape)[:-1]
        out = np.asarray(self._exitance_between(medium, xi, ni, wi, xo, no, theta_i), dtype=np.float64)
        return np.broadcast_to(out, shape).copy() if out.shape != shape else out

    def _flat_kinds(self) -> str:
        return " and the ".join(_KIND_WORDS.get(k, k) for k in self.geometries)

    def _exitance_on_surface(self, medium, u, v, theta_i, geometry) -> np.ndarray:
        """:meth:`exitance` on a curved ``geometry``: the chart point (u, v) is the exit point
        x_o = ``geometry.point(u, v)``, n_o = ``geometry.normal(u, v)``; the beam enters at
        :func:`beam_entry`."""
        if not self.has_exitance_between:
            raise ValueError(f"model {self.name} has no evaluation on a {geometry.describe()}: it is evaluated "
                             f"on the {self._flat_kinds()} only, not between two points of a curved surface")
        self._check_medium(medium)
        theta_i = check_theta_i(theta_i)
        ua, va = as_float_arrays(u, v)
        xo, no = geometry.point(ua, va), geometry.normal(ua, va)
        self._warn_domain(medium, theta_i)
        return self._between(medium, *beam_entry(theta_i), xo, no, theta_i)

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
        if g.kind in CURVED:
            if not self.has_exitance_between:
                return [f"a plane model on a {g.describe()}: it has no evaluation between two surface points"]
            return [f"a half-space model on a {g.describe()}: evaluated between the two surface points "
                    f"({self.curved_rule})"]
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
    """A model whose Rd depends on r = sqrt(x² + y²) only, scaled by the entry transmittance.

    Between two surface points (:meth:`Model.exitance_between`, a curved surface) it is evaluated
    at the chord r = |x_o - x_i|, as renderers do (pbrt's ``Sr(|po - pi|)``): a stated choice,
    blind to the curvature and to the normal at x_o.
    """

    curved_rule = "the plane profile at the chord |x_o - x_i|"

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

    def _exitance_between(self, medium, xi, ni, wi, xo, no, theta_i):
        """The plane profile at the chord r = |xo - xi| (renderers' rule, pbrt's Sr(|po - pi|)); a
        stated choice: the surface's curvature and ``no`` are ignored, θi enters as on the plane."""
        d = xo - xi
        return self._rd_radial(medium, np.sqrt(np.sum(d * d, axis=-1)), theta_i)

    @property
    def has_exitance_between(self) -> bool:
        """True once the radial profile is implemented (``_rd_radial``): it is evaluated at the chord."""
        cls = type(self)
        return cls._rd_radial is not RadialModel._rd_radial or cls._exitance_between is not RadialModel._exitance_between

    def _radial_on(self, medium: Medium, r: np.ndarray, theta_i: float, geometry, side: str) -> np.ndarray:
        """The exitance at distance r from the point under (``transmit``) or at (``reflect``) the entry."""
        raise NotImplementedError


def cos_theta(theta_i_deg: float) -> float:
    """cos θi for θi in degrees."""
    return math.cos(math.radians(theta_i_deg))


def beam_entry(theta_i_deg: float):
    """(x_i, n_i, ω_i) of DESIGN §1's beam: it hits the origin, where the outward normal is +z,
    travelling (sin θi, 0, -cos θi); the entry of every geometry (the sphere's P)."""
    t = math.radians(theta_i_deg)
    return np.zeros(3), np.array([0.0, 0.0, 1.0]), np.array([math.sin(t), 0.0, -math.cos(t)])


def _tangent_frame(n: np.ndarray, w: np.ndarray):
    """(ê1, ê2): ê1 the unit tangential part of ``w`` at normal ``n`` (forward in the plane of
    incidence), ê2 = n × ê1; at normal incidence ê1 is the tangent nearest the x axis."""
    t = w - np.dot(w, n) * n
    tl = math.sqrt(float(np.dot(t, t)))
    if tl <= 1e-12:
        axis = np.eye(3)[int(np.argmin(np.abs(n)))]
        t = axis - np.dot(axis, n) * n
        tl = math.sqrt(float(np.dot(t, t)))
    e1 = t / tl
    return e1, np.cross(n, e1)


def _vector(name: str, value, unit: bool) -> np.ndarray:
    """One finite 3-vector (a unit one when ``unit``, to 1e-9); ``ValueError`` naming it otherwise."""
    a = np.asarray(value, dtype=np.float64)
    if a.shape != (3,) or not np.all(np.isfinite(a)):
        raise ValueError(f"{name} must be one finite 3-vector; got shape {a.shape}")
    if unit and abs(float(np.dot(a, a)) - 1.0) > 1e-9:
        raise ValueError(f"{name} must be a unit vector; got length {math.sqrt(float(np.dot(a, a))):g}")
    return a


def _points(xo, no):
    """Exit points and unit normals, float arrays of shape (..., 3); ``ValueError`` otherwise."""
    xo, no = np.asarray(xo, dtype=np.float64), np.asarray(no, dtype=np.float64)
    for name, a in (("xo", xo), ("no", no)):
        if a.shape[-1:] != (3,) or not np.all(np.isfinite(a)):
            raise ValueError(f"{name} must be finite, of shape (..., 3); got shape {a.shape}")
    if np.any(np.abs(np.sum(no * no, axis=-1) - 1.0) > 1e-9):
        raise ValueError("no must hold unit vectors")
    try:
        np.broadcast_shapes(xo.shape, no.shape)
    except ValueError:
        raise ValueError(f"xo and no must broadcast against each other; got shapes {xo.shape}, {no.shape}") from None
    return xo, no
