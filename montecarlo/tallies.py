"""What the tracer measures: the tally specification and the scoring kernels (DESIGN §1, §3).

Every tally is in DESIGN §1 units: radiant exitance per unit area per unit incident beam power
(the beam's specular reflection excluded), i.e. a bin's escaped weight divided by the number of
photons and by the bin's area. Bins are histogram bins: a value is the *average* of Rd over its
bin, and a bin that averages over y or over an angle says how wide it is.

Tallies (each optional; the total and the energy balance are always kept)

=================  ==========================================================================
``Map2D``          Rd(x, y) on a uniform grid of rectangles.
``Radial``         Rd(r): exits binned in annuli around the entry point (the azimuthal average;
                   the radial profile at normal incidence).
``PlaneStrip``     plane-of-incidence Rd(x): exits with |y| < width/2, binned in x (analog).
``PlaneSector``    plane-of-incidence Rd(x): exits with |y| < |x| tan(half_angle), binned in x
                   (analog); the bin at x covers a y-range that grows with |x|.
``PlaneNEE``       the same rectangles as ``PlaneStrip``, estimated by next-event estimation:
                   every scattering vertex adds an unbiased estimate of the exitance that its
                   next free flight leaves in the bins (see below). Far fewer photons for the
                   same error far from the beam.
``DirectionHist``  exit directions (outside the medium), per unit solid angle per unit incident
                   power, in bins of (cos theta_o, phi_o).
``DirectionByPosition``
                   exit directions by exit position: the exitance per unit area per unit
                   cos theta_o per unit phi_o (analog), in bins of (position, cos theta_o, phi_o),
                   the position a plane-of-incidence strip bin or an annulus; summed over its
                   direction bins times d(cos theta_o) d(phi_o) it is that position bin's Rd.
=================  ==========================================================================

Next-event estimation (``PlaneNEE``)
-----------------------------------
A photon of weight w scatters at V = (vx, vy, -d), d > 0, arriving with direction u. The expected
exitance density that its next flight (no further collision, transmitted by the boundary) leaves
at a surface point Q is the kernel of a next-event (point-detector) estimator (Kalos & Whitlock,
"Monte Carlo Methods", 2nd ed. 2008; Spanier & Gelbard, "Monte Carlo Principles and Neutron
Transport Problems", 1969)

    K(V, Q) = w p(u·s) exp(-σt R) T(μ) μ / R²,   R = |Q - V|, s = (Q - V) / R, μ = d / R,

with p the HG phase function and T(μ) = 1 - F(μ, 1/η) the Fresnel transmittance from inside; K
vanishes outside the escape cone μ > μc = sqrt(1 - 1/η²) (μc = 0 for η <= 1). A bin B holds
(1 / |B|) ∫_B K dQ. The actual exits are not scored in this tally: summed over all vertices of all
photons the estimates are unbiased for every bin's Rd, and already per unit area.

``method = "mixture"`` (default, :func:`nee_point`): one point Q per vertex, drawn from a
defensive mixture f = Σ c_i f_i on the plane and scored as K(V, Q) / (f(Q) |B_k|) into the one bin
B_k that holds it; every f_i is evaluated at the drawn Q (one-sample multiple importance sampling
with the balance heuristic: Veach 1997, PhD thesis, ch. 9, eq. 9.8 and the one-sample model of
§9.2.4; defensive mixtures: Hesterberg 1995, Technometrics 37, 185).
This is unbiased for every bin at once, and K / f <= min_i K / (c_i f_i) keeps the variance finite.
Divided by the solid-angle-to-area Jacobian μ / R², the components are

1. cone (c_h = 0.2): a direction uniform in the escape cone, f_h = 1 / (2π (1 - μc)); then
   K / (c_h f_h) <= 2π (1 - μc) w p / c_h, bounded near the vertex (vertices just below Q);
2. strip (the rest): y uniform on the part [ya, yb] of the strip that the cone reaches, and
   x - vx = h t / sqrt(1 - t²), t uniform on (-tc, tc), h² = d² + (y - vy)² (the x-law
   h² / (2 R³) of an isotropic point source, cut to the cone), f_s = h² / (2 (yb - ya) tc d):
   puts the points on the strip for deep and lateral vertices;
3. phase function (c_p = 0.2 for g != 0, none at g = 0 where it would repeat the cone): the
   direction drawn from HG around u, the next flight's own law, f_p = p, so K / (c_p f_p) <=
   w / c_p however peaked p is (g = 0.9).

A vertex that the cone keeps off the tallied rectangle is skipped exactly. Distance roulette:
with D the distance from V to the tallied rectangle, the vertex is evaluated with probability
q = min(1, exp(L - σt D)) (L = ``reach``) and its score divided by q; unbiased, it saves the work
for vertices that barely reach the strip. Random numbers come from the batch's tally stream, so
the tally never changes the walks.

``method = "per-bin"`` (:func:`nee_per_bin`, the method of the stored references): every bin
within reach gets one point per vertex, uniform in the bin when it is far and uniform in the solid
angle it subtends when it is near (:func:`spherical_rectangle`). Also unbiased, but its work
grows with the number of bins within reach and it has heavy tails for peaked phase functions.

Each tally is split by scattering order: ``orders = K`` keeps orders 1..K and "> K" apart; the
views offered are ``all``, ``single`` (order 1), ``multiple`` (order >= 2) and, for K > 1,
``order_1`` .. ``order_K`` and ``order_gt_K``.

Examples
--------
>>> spec = TallySpec(plane_strip=PlaneStrip((-16.25, 16.25, 65), width=0.5))
>>> float(spec.plane_strip.centres[32])
0.0
>>> TallySpec.from_dict(spec.to_dict()) == spec
True
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields

import numpy as np
from numba import njit

from bssrdf_ref.geometry import as_geometry
from bssrdf_ref.validation import require_finite, require_positive

from .phase import hg_phase, spin
from .rng import uniform, uniform_disc, uniform_open

__all__ = [
    "UniformGrid",
    "Map2D",
    "Radial",
    "PlaneStrip",
    "PlaneSector",
    "PlaneNEE",
    "DirectionHist",
    "DirectionByPosition",
    "TallySpec",
    "SPHERE_TALLIES",
    "sphere_areas",
    "score_exit",
    "nee_geometry",
    "nee_point",
    "nee_per_bin",
    "spherical_rectangle",
]


# ---------------------------------------------------------------------------------------------
# specification (plain, frozen, JSON-serialisable)
# ---------------------------------------------------------------------------------------------
def _grid(name: str, g) -> tuple[float, float, int]:
    try:
        start, stop, n = g
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be (start, stop, n) with start < stop and n >= 1; got {g!r}") from None
    start = require_finite(f"{name} start", start, "a finite number")
    stop = require_finite(f"{name} stop", stop, "a finite number > start")
    if isinstance(n, float) and not n.is_integer():
        raise ValueError(f"{name} n must be an integer >= 1; got {n}")
    n = int(n)
    if not stop > start:
        raise ValueError(f"{name} must have start < stop; got {start}:{stop}")
    if not 1 <= n <= 10_000_000:
        raise ValueError(f"{name} n must be in [1, 1e7]; got {n}")
    return (start, stop, n)


@dataclass(frozen=True)
class UniformGrid:
    """``n`` equal bins from ``start`` to ``stop``: edges, centres and width."""

    start: float
    stop: float
    n: int

    @property
    def width(self) -> float:
        return (self.stop - self.start) / self.n

    @property
    def edges(self) -> np.ndarray:
        return np.linspace(self.start, self.stop, self.n + 1)

    @property
    def centres(self) -> np.ndarray:
        return self.start + (np.arange(self.n) + 0.5) * self.width


def _as_grid(name, g) -> UniformGrid:
    if isinstance(g, UniformGrid):
        g = (g.start, g.stop, g.n)
    return UniformGrid(*_grid(name, g))


@dataclass(frozen=True)
class Map2D:
    """Rd(x, y) on ``x`` x ``y`` rectangles; ``x`` and ``y`` are (start, stop, n)."""

    x: UniformGrid
    y: UniformGrid

    def __init__(self, x, y):
        object.__setattr__(self, "x", _as_grid("map2d x", x))
        object.__setattr__(self, "y", _as_grid("map2d y", y))

    def area(self) -> np.ndarray:
        return np.full((self.x.n, self.y.n), self.x.width * self.y.width)


@dataclass(frozen=True)
class Radial:
    """Rd(r) in annuli ``r`` = (start, stop, n) with start >= 0 (azimuthal average around the origin)."""

    r: UniformGrid

    def __init__(self, r):
        g = _as_grid("radial r", r)
        if g.start < 0:
            raise ValueError(f"radial r start must be >= 0; got {g.start}")
        object.__setattr__(self, "r", g)

    @property
    def centres(self) -> np.ndarray:
        return self.r.centres

    def area(self) -> np.ndarray:
        e = self.r.edges
        return np.pi * (e[1:] ** 2 - e[:-1] ** 2)


@dataclass(frozen=True)
class PlaneStrip:
    """Plane-of-incidence bins ``x`` = (start, stop, n) times |y| < ``width``/2, analog scoring."""

    x: UniformGrid
    width: float = 0.5

    def __init__(self, x, width=0.5):
        object.__setattr__(self, "x", _as_grid("plane x", x))
        object.__setattr__(self, "width", require_positive("strip width", width))

    @property
    def centres(self) -> np.ndarray:
        return self.x.centres

    def area(self) -> np.ndarray:
        return np.full(self.x.n, self.x.width * self.width)


@dataclass(frozen=True)
class PlaneSector:
    """Plane-of-incidence bins ``x`` times the double sector |y| < |x| tan(``half_angle_deg``)."""

    x: UniformGrid
    half_angle_deg: float = 5.0

    def __init__(self, x, half_angle_deg=5.0):
        object.__setattr__(self, "x", _as_grid("plane x", x))
        a = require_finite("sector half_angle_deg", half_angle_deg, "degrees in (0, 45]")
        if not 0.0 < a <= 45.0:
            raise ValueError(f"sector half_angle_deg must be in (0, 45] degrees; got {a}")
        object.__setattr__(self, "half_angle_deg", a)

    @property
    def centres(self) -> np.ndarray:
        return self.x.centres

    def area(self) -> np.ndarray:
        e = self.x.edges
        a, b = e[:-1], e[1:]
        # area of {x in [a, b], |y| < |x| t} = t * |∫ 2|x| dx| = t * (sgn-aware) (b|b| - a|a|)
        t = math.tan(math.radians(self.half_angle_deg))
        return t * np.abs(b * np.abs(b) - a * np.abs(a))


#: next-event methods (module docstring)
NEE_METHODS = ("mixture", "per-bin")


@dataclass(frozen=True)
class PlaneNEE:
    """The ``PlaneStrip`` rectangles, estimated by next-event estimation at every scattering vertex.

    Parameters
    ----------
    x : (start, stop, n)
        Bins in x. Each bin is the rectangle [x_k, x_k+1] x [-width/2, width/2].
    width : float
        The strip width in y.
    reach : float
        Optical distance L beyond which a vertex (``"mixture"``: its distance to the tallied
        rectangle; ``"per-bin"``: its distance to each bin) is subject to Russian roulette
        (module docstring): unbiased, it only saves work. ``inf`` evaluates everything. Default 3:
        for ``"per-bin"`` it halves the work of 6 at the same variance (sigma_s = 1, sigma_a = 0.01,
        bins to |x| = 16); for ``"mixture"`` L = 2, 3 and 4 gave the same FOM within the noise.
    method : {"mixture", "per-bin"}
        The estimator (module docstring). A manifest without ``method`` was written before the
        field existed and means ``"per-bin"``.
    """

    x: UniformGrid
    width: float = 0.5
    reach: float = 3.0
    method: str = "mixture"

    def __init__(self, x, width=0.5, reach=3.0, method="mixture"):
        if method not in NEE_METHODS:
            raise ValueError(f"nee method must be one of {', '.join(NEE_METHODS)}; got {method!r}")
        object.__setattr__(self, "x", _as_grid("plane x", x))
        object.__setattr__(self, "width", require_positive("nee width", width))
        d = float(reach)
        if math.isnan(d) or d <= 0:
            raise ValueError(f"nee reach must be > 0 (inf = off); got {reach}")
        object.__setattr__(self, "reach", d)
        object.__setattr__(self, "method", method)

    @property
    def centres(self) -> np.ndarray:
        return self.x.centres

    def area(self) -> np.ndarray:
        return np.ones(self.x.n)  # already a density: see the module docstring


class _DirectionBins:
    """The exit-direction bins of a tally with ``n_mu`` and ``n_phi``: uniform in mu_o = cos theta_o
    over [0, 1] and in phi_o over [-pi, pi)."""

    @property
    def mu_edges(self) -> np.ndarray:
        return np.linspace(0.0, 1.0, self.n_mu + 1)

    @property
    def phi_edges(self) -> np.ndarray:
        return np.linspace(-np.pi, np.pi, self.n_phi + 1)

    def direction_measure(self) -> float:
        """d(mu_o) x d(phi_o) of one direction bin."""
        return (1.0 / self.n_mu) * (2.0 * np.pi / self.n_phi)


@dataclass(frozen=True)
class DirectionHist(_DirectionBins):
    """Exit directions outside the medium: ``n_mu`` bins in cos(theta_o) in [0, 1], ``n_phi`` in phi in [-pi, pi)."""

    n_mu: int = 10
    n_phi: int = 1

    def __init__(self, n_mu=10, n_phi=1):
        for name, v in (("n_mu", n_mu), ("n_phi", n_phi)):
            if int(v) != v or not 1 <= int(v) <= 100_000:
                raise ValueError(f"direction {name} must be an integer in [1, 1e5]; got {v}")
        object.__setattr__(self, "n_mu", int(n_mu))
        object.__setattr__(self, "n_phi", int(n_phi))

    def area(self) -> np.ndarray:
        return np.full((self.n_mu, self.n_phi), self.direction_measure())


def _count(name: str, v, largest: int) -> int:
    """``v`` as an integer in [1, ``largest``], or ``ValueError`` naming ``name``."""
    try:
        ok = int(v) == v and 1 <= int(v) <= largest
    except (TypeError, ValueError, OverflowError):
        ok = False
    if not ok:
        raise ValueError(f"{name} must be an integer in [1, {largest:.0e}]; got {v!r}")
    return int(v)


@dataclass(frozen=True)
class DirectionByPosition(_DirectionBins):
    """Exit directions by exit position: bins of (position, cos theta_o, phi_o), analog scoring.

    The position is either a plane-of-incidence bin (``x`` = (start, stop, n) times |y| <
    ``width``/2, the bins of :class:`PlaneStrip`) or an annulus (``r`` = (start, stop, n), start
    >= 0, the bins of :class:`Radial`, meant for normal incidence). The direction is that outside
    the medium (refracted out with eta = n_medium / n_outside; refraction keeps the azimuth):
    ``n_mu`` uniform bins of mu_o = cos theta_o in [0, 1] and ``n_phi`` of phi_o = atan2(u_y, u_x)
    in [-pi, pi), phi_o = 0 toward +x (the forward side of an oblique beam). Every exit of every
    order is scored, as by :class:`PlaneStrip`.

    A value is the weight of its bin per photon per unit area per unit mu_o per unit phi_o, so that
    the sum of value x d_mu x d_phi over a position's direction bins is that bin's Rd (the strip
    or radial tally's value on the same bins); the radiance outside is value / mu_o.

    Examples
    --------
    >>> t = DirectionByPosition(x=(-4.0, 4.0, 8), n_mu=10, n_phi=4)
    >>> t.area().shape
    (8, 10, 4)
    >>> float(t.area()[0, 0, 0])  # 1 x 0.5 in area times 0.1 in mu_o times pi/2 in phi_o
    0.07853981633974483
    """

    x: UniformGrid | None = None
    r: UniformGrid | None = None
    width: float | None = None
    n_mu: int = 10
    n_phi: int = 8

    def __init__(self, x=None, r=None, width=None, n_mu=10, n_phi=8):
        if (x is None) == (r is None):
            raise ValueError("direction_by_position takes exactly one of x (plane-of-incidence bins) and r (annuli)")
        if x is not None:
            object.__setattr__(self, "x", _as_grid("direction_by_position x", x))
            object.__setattr__(self, "r", None)
            object.__setattr__(self, "width", require_positive("direction_by_position width",
                                                               0.5 if width is None else width))
        else:
            g = _as_grid("direction_by_position r", r)
            if g.start < 0:
                raise ValueError(f"direction_by_position r start must be >= 0; got {g.start}")
            if width is not None:
                raise ValueError(f"direction_by_position width is for x bins (a strip); annuli r take none; "
                                 f"got {width}")
            object.__setattr__(self, "x", None)
            object.__setattr__(self, "r", g)
            object.__setattr__(self, "width", None)
        object.__setattr__(self, "n_mu", _count("direction_by_position n_mu", n_mu, 100_000))
        object.__setattr__(self, "n_phi", _count("direction_by_position n_phi", n_phi, 100_000))
        if self.positions.n * self.n_mu * self.n_phi > 10_000_000:
            raise ValueError(f"direction_by_position must have at most 1e7 bins (positions x n_mu x n_phi); got "
                             f"{self.positions.n} x {self.n_mu} x {self.n_phi}")

    @property
    def position(self) -> str:
        """``"x"`` (plane-of-incidence bins) or ``"r"`` (annuli)."""
        return "x" if self.x is not None else "r"

    @property
    def positions(self) -> UniformGrid:
        """The position bins: ``x`` or ``r``."""
        return self.x if self.x is not None else self.r

    def position_area(self) -> np.ndarray:
        """Area of each position bin: the strip rectangle, or the annulus."""
        if self.x is not None:
            return np.full(self.x.n, self.x.width * self.width)
        e = self.r.edges
        return np.pi * (e[1:] ** 2 - e[:-1] ** 2)

    def area(self) -> np.ndarray:
        """(positions, n_mu, n_phi) measure of a bin: area x d(mu_o) x d(phi_o)."""
        shape = (self.positions.n, self.n_mu, self.n_phi)
        return np.broadcast_to(self.position_area()[:, None, None] * self.direction_measure(), shape).copy()


#: the plane-of-incidence tallies, in the order :meth:`TallySpec.plane_tally` takes the first
PLANE_TALLIES = ("plane_nee", "plane_strip", "plane_sector")

_KINDS = {"map2d": Map2D, "radial": Radial, "plane_strip": PlaneStrip, "plane_sector": PlaneSector,
          "plane_nee": PlaneNEE, "direction": DirectionHist, "direction_by_position": DirectionByPosition}


@dataclass(frozen=True)
class TallySpec:
    """Which tallies a run keeps. ``None`` switches a tally off; ``orders`` = K splits orders 1..K, > K.

    The total diffuse reflectance and the energy balance (escaped, absorbed, cut off, specular)
    are always kept.
    """

    map2d: Map2D | None = None
    radial: Radial | None = None
    plane_strip: PlaneStrip | None = None
    plane_sector: PlaneSector | None = None
    plane_nee: PlaneNEE | None = None
    direction: DirectionHist | None = None
    direction_by_position: DirectionByPosition | None = None
    orders: int = 1

    def __post_init__(self):
        for f in fields(self):
            if f.name == "orders":
                continue
            v = getattr(self, f.name)
            if v is not None and not isinstance(v, _KINDS[f.name]):
                raise ValueError(f"tallies.{f.name} must be a {_KINDS[f.name].__name__} or None; got {type(v).__name__}")
        if int(self.orders) != self.orders or not 1 <= int(self.orders) <= 1000:
            raise ValueError(f"orders must be an integer in [1, 1000]; got {self.orders}")
        object.__setattr__(self, "orders", int(self.orders))

    @classmethod
    def default(cls, geometry=None) -> "TallySpec":
        """Plane-of-incidence NEE bins (x in [-16.25, 16.25], 65 bins of 0.5, width 0.5) and radial
        annuli (r in [0, 16.5], 33 bins). On a sphere (which keeps no next-event tally) the analog
        strip on the same bins and the same annuli, both cut to the arc length πR of its chart.

        NEE (method "mixture") rather than the analog strip: at sigma_s = 1, sigma_a = 0.01,
        theta_i = 45 the median figure of merit of the far bins (|x| in [8, 16]) was 9x the strip's,
        of all bins 5x, while the walk keeps ~64% of the strip's events/s (per bin: 21%);
        benchmarks/bench_tracer.py --tally. At g = 0.9, sigma_s = 10 with lateral splitting the two
        were even per photon and the strip cheaper.
        """
        g = as_geometry(geometry)
        if g.kind == "sphere":
            k = min(32, int((g.arc_max - 0.25) // 0.5))  # strip bins 0.25 + 0.5 k from the entry point
            m = min(33, int(g.arc_max // 0.5))
            if k < 1 or m < 1:
                raise ValueError(f"a {g.describe()} is too small for the default bins of 0.5: give tallies")
            return cls(plane_strip=PlaneStrip((-0.25 - 0.5 * k, 0.25 + 0.5 * k, 2 * k + 1), 0.5),
                       radial=Radial((0.0, 0.5 * m, m)))
        return cls(plane_nee=PlaneNEE((-16.25, 16.25, 65), 0.5), radial=Radial((0.0, 16.5, 33)))

    @property
    def n_classes(self) -> int:
        return self.orders + 1

    def views(self) -> list[str]:
        """Names of the order views, in storage order."""
        v = ["all", "single", "multiple"]
        if self.orders > 1:
            v += [f"order_{k}" for k in range(1, self.orders + 1)] + [f"order_gt_{self.orders}"]
        return v

    def view_weights(self) -> np.ndarray:
        """(n_views, n_classes) 0/1 matrix: view = weights @ classes."""
        k = self.orders
        names = self.views()
        m = np.zeros((len(names), k + 1))
        m[0, :] = 1
        m[1, 0] = 1
        m[2, 1:] = 1
        for i in range(k + 1):
            if k > 1:
                m[3 + i, i] = 1
        return m

    def active(self) -> list[str]:
        return [f.name for f in fields(self) if f.name != "orders" and getattr(self, f.name) is not None]

    def plane_tally(self) -> str | None:
        """The name of the run's plane-of-incidence tally, the first of ``plane_nee``, ``plane_strip``
        and ``plane_sector`` it has (the one a window technique weights and a profile reads), or None."""
        return next((n for n in PLANE_TALLIES if getattr(self, n) is not None), None)

    def to_dict(self) -> dict:
        """Plain JSON-able form (every field of every active tally)."""
        out: dict = {"orders": self.orders}
        for name in self.active():
            d = asdict(getattr(self, name))
            out[name] = {k: (list(v.values()) if isinstance(v, dict) else v) for k, v in d.items()}
        return out

    @classmethod
    def from_dict(cls, d: dict) -> "TallySpec":
        kw = {"orders": int(d.get("orders", 1))}
        for name, kind in _KINDS.items():
            if d.get(name) is not None:
                kw[name] = kind(**d[name])
        return cls(**kw)

    # ---- packing for the kernels ---------------------------------------------------------
    def layout(self, sides=("reflect",)) -> "TallyLayout":
        """Where each tally lives in the kernel's flat buffer, on the face of each of ``sides``
        (:class:`TallyLayout`)."""
        return TallyLayout(self, tuple(sides))

    def shapes(self, sides=("reflect",)) -> dict[str, tuple[int, ...]]:
        """Per-batch raw array shape of each tally (leading axis: order class), by name
        (:func:`tally_name`), in buffer order."""
        return self.layout(sides).shapes

    def names(self, sides=("reflect",)) -> list[str]:
        """The tallies of a run on ``sides``: per face ``total`` first, then :meth:`active`."""
        return list(self.layout(sides).shapes)

    def nee_lateral(self) -> float:
        """The farthest a point of the next-event tally lies from the beam's axis (0: no such
        tally): how far its estimates through a slab's reflections must reach
        (:func:`montecarlo.geometry.reflection_images`)."""
        if self.plane_nee is None:
            return 0.0
        e = self.plane_nee.x.edges
        return float(math.hypot(max(abs(e[0]), abs(e[-1])), 0.5 * self.plane_nee.width))

    def areas(self, geometry=None) -> dict[str, np.ndarray]:
        """Bin measure (area, or solid angle for the direction histogram, area x d(mu_o) x d(phi_o)
        for the direction-by-position bins) of each active tally, by its name on either face
        (:func:`tally_name`); on a sphere the area of the sphere over each bin of its chart
        (:func:`sphere_areas`)."""
        g = as_geometry(geometry)
        if g.kind == "sphere":
            return sphere_areas(self, g)
        out = {"total": np.array(1.0)}
        for name in self.active():
            out[name] = getattr(self, name).area()
        return {**out, **{tally_name(n, "transmit"): a for n, a in out.items()}}

    def check_geometry(self, geometry=None) -> None:
        """``ValueError`` in one line for a tally that ``geometry`` cannot hold: on a sphere the
        next-event and sector tallies (their estimates and bins are those of a plane) and the
        direction tallies (they bin directions against +z, not the local normal), and a bin that
        lies beyond the sphere's chart (arc length πR from the entry point)."""
        g = as_geometry(geometry)
        if g.kind != "sphere":
            return
        bad = [n for n in self.active() if n not in SPHERE_TALLIES]
        if bad:
            raise ValueError(f"tally {bad[0]} cannot serve a {g.describe()}: a sphere keeps "
                             f"{', '.join(SPHERE_TALLIES)} only")
        for name, a in sphere_areas(self, g).items():
            if np.any(~(a > 0.0)):
                raise ValueError(f"tally {name} has bins beyond the {g.describe()}'s chart: its bins must lie "
                                 f"within the arc length πR = {g.arc_max:.6g} of the entry point")


#: the tallies a sphere keeps, in the chart of :class:`bssrdf_ref.geometry.Sphere`
SPHERE_TALLIES = ("plane_strip", "radial", "map2d")


def sphere_areas(spec: TallySpec, sphere) -> dict[str, np.ndarray]:
    """The area of ``sphere`` over each bin of the tallies of ``spec`` (the chart's strip |v| < w/2
    over [u_k, u_k+1], annuli in ρ, rectangles of (u, v); :class:`bssrdf_ref.geometry.Sphere`); the
    total's measure 1. A tally a sphere does not keep has no entry."""
    out = {"total": np.array(1.0)}
    if spec.plane_strip is not None:
        e, h = spec.plane_strip.x.edges, 0.5 * spec.plane_strip.width
        out["plane_strip"] = sphere.cell_area(e[:-1], e[1:], -h, h)
    if spec.radial is not None:
        e = spec.radial.r.edges
        out["radial"] = sphere.annulus_area(e[:-1], e[1:])
    if spec.map2d is not None:
        ex, ey = spec.map2d.x.edges, spec.map2d.y.edges
        out["map2d"] = sphere.cell_area(ex[:-1, None], ex[1:, None], ey[None, :-1], ey[None, 1:])
    return out


#: prefix of a tally's name on the bottom face of a slab (the side ``transmit``)
TRANSMIT = "transmit/"


def tally_name(tally: str, side: str = "reflect") -> str:
    """The name of ``tally`` (``"plane_nee"``) on ``side``: itself on the top face, ``transmit/<tally>``
    on the bottom face."""
    return tally if side == "reflect" else TRANSMIT + tally


def split_name(name: str) -> tuple[str, str]:
    """(tally, side) of a name of :func:`tally_name`."""
    return (name[len(TRANSMIT):], "transmit") if name.startswith(TRANSMIT) else (name, "reflect")


# The kernel's tally vector: a header, then one entry per (face, tally), after OpenMC's filters x
# scores: a face filter and a bin filter, the score a weight, over one flat buffer per batch.
TG_NCLS, TG_NENTRIES, TG_BUFFER, TG_NEE_TOP, TG_NEE_BOTTOM = range(5)
TG_HEADER = 8
TE_KIND, TE_FACE, TE_OFFSET, TE_BINS, TE_P = range(5)
TE_SIZE = 12
#: kernel codes of the tally kinds; slot TE_P + i of an entry holds its kind's i-th parameter
K_TOTAL, K_MAP2D, K_RADIAL, K_STRIP, K_SECTOR, K_NEE, K_DIRECTION, K_DIR_POS = range(1, 9)
_KIND_CODES = {"total": K_TOTAL, "map2d": K_MAP2D, "radial": K_RADIAL, "plane_strip": K_STRIP,
               "plane_sector": K_SECTOR, "plane_nee": K_NEE, "direction": K_DIRECTION,
               "direction_by_position": K_DIR_POS}
#: the direction-by-position entry's parameters: position kind (DP_STRIP or DP_ANNULI), the position
#: grid (start, width, n), the strip's half width, n_mu, n_phi
DP_KIND, DP_HW, DP_NMU, DP_NPHI = 0, 4, 5, 6
DP_STRIP, DP_ANNULI = 0.0, 1.0
#: the next-event entry's parameters after its grid (x0, dx, n): half width, reach, near, method
NEE_HW, NEE_REACH, NEE_NEAR, NEE_METHOD = 3, 4, 5, 6
NEE_PER_BIN, NEE_MIXTURE = 0.0, 1.0
#: mixture weights of the hemisphere (cone) and, for g != 0, the phase-function component; the strip
#: component has the rest (benchmarks/bench_tracer.py --tally)
NEE_MIX_HEMI, NEE_MIX_PHASE = 0.2, 0.2


def _kernel_parameters(name: str, t) -> tuple[tuple[int, ...], tuple[float, ...]]:
    """(bins per order class, the kernel's parameters) of tally ``name`` with specification ``t``."""
    if name == "total":
        return (), ()
    if name == "map2d":
        return (t.x.n, t.y.n), (t.x.start, t.x.width, t.x.n, t.y.start, t.y.width, t.y.n)
    if name == "radial":
        return (t.r.n,), (t.r.start, t.r.width, t.r.n)
    if name == "plane_strip":
        return (t.x.n,), (t.x.start, t.x.width, t.x.n, 0.5 * t.width)
    if name == "plane_sector":
        return (t.x.n,), (t.x.start, t.x.width, t.x.n, math.tan(math.radians(t.half_angle_deg)))
    if name == "plane_nee":
        return (t.x.n,), (t.x.start, t.x.width, t.x.n, 0.5 * t.width, min(t.reach, 1e300), max(t.x.width, t.width),
                          NEE_MIXTURE if t.method == "mixture" else NEE_PER_BIN)
    if name == "direction_by_position":
        g = t.positions
        return (g.n, t.n_mu, t.n_phi), (DP_STRIP if t.x is not None else DP_ANNULI, g.start, g.width, g.n,
                                        0.5 * t.width if t.x is not None else 0.0, t.n_mu, t.n_phi)
    return (t.n_mu, t.n_phi), (t.n_mu, t.n_phi)


class TallyLayout:
    """The tallies of a :class:`TallySpec` on the face of each of ``sides``, in one flat buffer per batch.

    ``shapes``: name (:func:`tally_name`) -> per-batch shape (order classes, bins...), in buffer
    order (per face: ``total``, then the active tallies); ``offsets``: name -> its first float;
    ``size``: floats per batch; ``vector``: the kernel's tally vector (``TG_*``, ``TE_*``).
    :meth:`views` cuts a buffer (batches, size) into the named arrays without copying.
    """

    def __init__(self, spec: TallySpec, sides: tuple):
        faces = [s for s in ("reflect", "transmit") if s in sides]
        if not faces or len(faces) != len(sides):
            raise ValueError(f"tally sides must be among reflect, transmit; got {sides!r}")
        c = spec.n_classes
        self.shapes, self.offsets, entries = {}, {}, []
        size = 0
        for face, side in enumerate(faces):
            for tally in ["total"] + spec.active():
                bins, par = _kernel_parameters(tally, None if tally == "total" else getattr(spec, tally))
                n = int(np.prod(bins, dtype=np.int64))
                name = tally_name(tally, side)
                self.shapes[name] = (c,) + bins
                self.offsets[name] = size
                entries.append((_KIND_CODES[tally], face, size, n, par))
                size += c * n
        self.size = size
        v = np.zeros(TG_HEADER + TE_SIZE * len(entries))
        v[TG_NCLS] = c
        v[TG_NENTRIES] = len(entries)
        v[TG_BUFFER] = size
        v[TG_NEE_TOP] = v[TG_NEE_BOTTOM] = -1
        for e, (kind, face, off, n, par) in enumerate(entries):
            b = TG_HEADER + TE_SIZE * e
            v[b + TE_KIND], v[b + TE_FACE], v[b + TE_OFFSET], v[b + TE_BINS] = kind, face, off, n
            v[b + TE_P:b + TE_P + len(par)] = par
            if kind == K_NEE:
                v[TG_NEE_TOP + face] = b
        self.vector = v

    def views(self, buf: np.ndarray) -> dict[str, np.ndarray]:
        """The named per-batch arrays of a buffer (batches, >= size), views into it."""
        nb = buf.shape[0]
        return {n: buf[:, o:o + int(np.prod(self.shapes[n], dtype=np.int64))].reshape((nb,) + self.shapes[n])
                for n, o in self.offsets.items()}


# ---------------------------------------------------------------------------------------------
# scoring kernels
# ---------------------------------------------------------------------------------------------
@njit(cache=True, inline="always")
def fresnel_unpolarized(cos_i, eta):
    """Exact unpolarized Fresnel reflectance, ``eta = n_t / n_i``; 1 under total internal reflection.

    The same function as :func:`bssrdf_ref.fresnel.fresnel_reflectance` (Born & Wolf §1.5),
    written for scalars inside the kernels.
    """
    if cos_i <= 0.0:
        return 1.0
    if eta == 1.0:
        return 0.0
    if cos_i > 1.0:
        cos_i = 1.0
    sin2_t = (1.0 - cos_i * cos_i) / (eta * eta)
    if sin2_t >= 1.0:
        return 1.0
    cos_t = math.sqrt(1.0 - sin2_t)
    rs = (cos_i - eta * cos_t) / (cos_i + eta * cos_t)
    rp = (eta * cos_i - cos_t) / (eta * cos_i + cos_t)
    return 0.5 * (rs * rs + rp * rp)


@njit(cache=True, inline="always")
def _bin(v, v0, dv, n):
    """Index of the uniform bin holding ``v``, or -1 outside."""
    t = (v - v0) / dv
    if t < 0.0 or t >= n:
        return -1
    return int(t)


@njit(cache=True, inline="always")
def _plane_bin(tg, b, x, y):
    """Bin of an exit at (x, y) in the strip |y| < half width of a plane-of-incidence entry, or -1."""
    if abs(y) < tg[b + TE_P + 3]:
        return _bin(x, tg[b + TE_P], tg[b + TE_P + 1], int(tg[b + TE_P + 2]))
    return -1


@njit(cache=True, inline="always")
def _exit_bin(kind, tg, b, x, y, ux, uy, uz, eta):
    """The bin (flat, within an order class) of an exit at surface coordinates (x, y) with inside
    direction (ux, uy, uz) in the tally entry at ``b`` of kind ``kind``, or -1: one scoring
    function per kind of tally."""
    if kind == K_TOTAL:
        return 0
    if kind == K_MAP2D:
        i = _bin(x, tg[b + TE_P], tg[b + TE_P + 1], int(tg[b + TE_P + 2]))
        ny = int(tg[b + TE_P + 5])
        j = _bin(y, tg[b + TE_P + 3], tg[b + TE_P + 4], ny)
        return i * ny + j if i >= 0 and j >= 0 else -1
    if kind == K_RADIAL:
        return _bin(math.sqrt(x * x + y * y), tg[b + TE_P], tg[b + TE_P + 1], int(tg[b + TE_P + 2]))
    if kind == K_STRIP or kind == K_NEE:
        return _plane_bin(tg, b, x, y)
    if kind == K_SECTOR:
        if abs(y) < abs(x) * tg[b + TE_P + 3]:
            return _bin(x, tg[b + TE_P], tg[b + TE_P + 1], int(tg[b + TE_P + 2]))
        return -1
    if kind == K_DIR_POS:
        if tg[b + TE_P + DP_KIND] == DP_STRIP:
            if not abs(y) < tg[b + TE_P + DP_HW]:
                return -1
            k = _bin(x, tg[b + TE_P + 1], tg[b + TE_P + 2], int(tg[b + TE_P + 3]))
        else:
            k = _bin(math.sqrt(x * x + y * y), tg[b + TE_P + 1], tg[b + TE_P + 2], int(tg[b + TE_P + 3]))
        if k < 0:
            return -1
        nmu = int(tg[b + TE_P + DP_NMU])
        nphi = int(tg[b + TE_P + DP_NPHI])
        return k * nmu * nphi + _direction_bin(ux, uy, uz, eta, nmu, nphi)
    # K_DIRECTION
    return _direction_bin(ux, uy, uz, eta, int(tg[b + TE_P]), int(tg[b + TE_P + 1]))


@njit(cache=True, inline="always")
def _direction_bin(ux, uy, uz, eta, nmu, nphi):
    """Bin (flat: mu_o major, phi_o minor) of the direction outside of an exit with inside direction
    (ux, uy, uz): refracted out, n_medium sin(theta_in) = n_out sin(theta_out), eta = n_medium / n_out,
    mu_o = cos(theta_out) in [0, 1], phi_o = atan2(uy, ux) in [-pi, pi) (refraction keeps it)."""
    s2 = eta * eta * (1.0 - uz * uz)
    mu_o = math.sqrt(max(0.0, 1.0 - s2))
    i = min(int(mu_o * nmu), nmu - 1)
    j = min(int((math.atan2(uy, ux) + math.pi) / (2.0 * math.pi) * nphi), nphi - 1)
    return i * nphi + j


@njit(cache=True)
def score_exit(face, x, y, ux, uy, uz, w, cls, eta, covered, tg, buf):
    """Score weight ``w`` leaving ``face`` at its surface coordinates (x, y), inside direction
    (ux, uy, uz), order class ``cls``, across relative index ``eta`` (n_medium / n_outside), into
    every tally entry of that face in the flat buffer ``buf``.

    Raw sums of weight; :mod:`montecarlo.simulate` divides by photons and bin area. A next-event
    tally (already a density) takes only the exits its estimates do not cover (``covered``
    False: the kernel knows the reflections since the flight's last vertex), as weight per unit
    area.
    """
    for e in range(int(tg[TG_NENTRIES])):
        b = TG_HEADER + TE_SIZE * e
        if int(tg[b + TE_FACE]) != face:
            continue
        kind = int(tg[b + TE_KIND])
        if kind == K_NEE and covered:
            continue
        i = _exit_bin(kind, tg, b, x, y, ux, uy, uz, eta)
        if i >= 0:
            v = w / (tg[b + TE_P + 1] * 2.0 * tg[b + TE_P + NEE_HW]) if kind == K_NEE else w
            buf[int(tg[b + TE_OFFSET]) + cls * int(tg[b + TE_BINS]) + i] += v


@njit(cache=True)
def spherical_rectangle(px, py, depth, x0, x1, y0, y1, u, v):
    """Sample a point of the surface rectangle [x0, x1] x [y0, y1] uniformly in solid angle.

    Seen from (px, py, -depth), depth > 0. Returns (solid angle S, qx, qy) with (qx, qy) the
    sampled point (absolute surface coordinates). Ureña, Fajardo & King 2013, "An area-preserving
    parametrization for spherical rectangles", EGSR (Algorithm 1), written from the paper.
    """
    # local rectangle corner relative to the viewpoint, and the plane at distance z0 < 0
    lx0 = x0 - px
    ly0 = y0 - py
    lx1 = x1 - px
    ly1 = y1 - py
    z0 = -depth
    z2 = z0 * z0
    # unit normals of the four great-circle edges; their pairwise dot products reduce to the
    # z components because consecutive normals have complementary zero components
    n0y, n0z = z0, -ly0
    l0 = math.sqrt(n0y * n0y + n0z * n0z)
    n0y /= l0
    n0z /= l0
    n1x, n1z = -z0, lx1
    l1 = math.sqrt(n1x * n1x + n1z * n1z)
    n1x /= l1
    n1z /= l1
    n2y, n2z = -z0, ly1
    l2 = math.sqrt(n2y * n2y + n2z * n2z)
    n2y /= l2
    n2z /= l2
    n3x, n3z = z0, -lx0
    l3 = math.sqrt(n3x * n3x + n3z * n3z)
    n3x /= l3
    n3z /= l3
    g0 = math.acos(min(1.0, max(-1.0, -(n0z * n1z))))
    g1 = math.acos(min(1.0, max(-1.0, -(n1z * n2z))))
    g2 = math.acos(min(1.0, max(-1.0, -(n2z * n3z))))
    g3 = math.acos(min(1.0, max(-1.0, -(n3z * n0z))))
    b0 = n0z
    b1 = n2z
    k = 2.0 * math.pi - g2 - g3
    S = g0 + g1 - k
    # sample
    au = u * S + k
    fu = (math.cos(au) * b0 - b1) / math.sin(au)
    cu = 1.0 / math.sqrt(fu * fu + b0 * b0)
    if fu <= 0.0:
        cu = -cu
    cu = min(1.0, max(-1.0, cu))
    xu = -(cu * z0) / math.sqrt(max(1e-300, 1.0 - cu * cu))
    xu = min(lx1, max(lx0, xu))
    d = math.sqrt(xu * xu + z2)
    h0 = ly0 / math.sqrt(d * d + ly0 * ly0)
    h1 = ly1 / math.sqrt(d * d + ly1 * ly1)
    hv = h0 + v * (h1 - h0)
    hv2 = hv * hv
    if hv2 < 1.0 - 1e-12:
        yv = hv * d / math.sqrt(1.0 - hv2)
    else:
        yv = ly1
    return S, px + xu, py + yv


SR_MIN_SLOPE2 = 1e-6
"""(depth / horizontal distance)^2 below which :func:`nee_per_bin` estimates a near bin by a point
uniform in it: at depth/distance 1e-3 the solid angle of :func:`spherical_rectangle` is still
good to 4e-9 (relative, against the Van Oosterom-Strackee formula), at 1e-6 only to 3e-3, and
at 2.6e-10 it is 0 (a sampled direction then divides by zero)."""


@njit(cache=True)
def nee_per_bin(vx, vy, vz, ux, uy, uz, w, cls, sigma_t, g, eta, tg, b, buf, rng):
    """Next-event estimate, method ``"per-bin"``: one point in every bin within reach of the vertex.

    The photon of weight ``w`` scatters at V = (vx, vy, vz), vz < 0, arriving with direction
    (ux, uy, uz); the kernel K(V, Q) is that of the module docstring. Each bin B gets one point:

    * far bins (distance from V to B >= ``near``): Q uniform in B, estimate K(V, Q);
    * near bins: Q uniform in the solid angle S that B subtends at V (:func:`spherical_rectangle`),
      estimate (S / |B|) w p exp(-sigma_t R) T(mu), which is bounded, so the variance stays finite
      (a point estimate at Q would have infinite variance from vertices just below Q); but a near
      bin that V sees nearly edge-on (depth < 1e-3 of the horizontal distance, ``SR_MIN_SLOPE2``)
      takes the point estimate, which is bounded by depth / distance^3 there.

    Reach roulette (saves the work for far bins, unbiased): with E ~ Exp(1) drawn once per vertex,
    bin k is evaluated only if sigma_t R_k < L + E, R_k the distance from V to the bin rectangle and
    L = ``reach``; so with probability q_k = min(1, exp(L - sigma_t R_k)), and then divided by q_k.
    Its contribution times 1/q_k stays below exp(-L) p_max / R_k^2. Deep vertices (sigma_t depth
    > L + E) skip all bins. Adds into the next-event entry at ``b`` of the tally vector ``tg`` in the
    flat buffer ``buf``; random numbers come from the tally stream ``rng``.
    """
    depth = -vz
    if depth <= 0.0:
        return
    reach = tg[b + TE_P + NEE_REACH]
    lim = reach - math.log(uniform_open(rng))  # L + E
    if sigma_t * depth >= lim:
        return
    n = int(tg[b + TE_P + 2])
    x0 = tg[b + TE_P]
    dx = tg[b + TE_P + 1]
    hw = tg[b + TE_P + NEE_HW]
    near2 = tg[b + TE_P + NEE_NEAR] * tg[b + TE_P + NEE_NEAR]
    out = int(tg[b + TE_OFFSET]) + cls * n
    area = dx * 2.0 * hw
    eta_out = 1.0 / eta
    d2 = depth * depth
    ddy = max(0.0, max(-hw - vy, vy - hw))
    base2 = ddy * ddy + d2
    rlim = lim / sigma_t
    span2 = rlim * rlim - base2
    if span2 <= 0.0:
        return
    span = min(math.sqrt(span2), 1e12)
    k_lo = max(0, int(math.floor((vx - span - x0) / dx)))
    k_hi = min(n - 1, int(math.floor((vx + span - x0) / dx)))
    for k in range(k_lo, k_hi + 1):
        xa = x0 + k * dx
        xb = xa + dx
        ddx = max(0.0, max(xa - vx, vx - xb))
        rmin2 = ddx * ddx + base2
        tau_min = sigma_t * math.sqrt(rmin2)
        if tau_min >= lim:
            continue
        # seen nearly edge-on (depth < SR_MIN_SLOPE x the horizontal distance to B) the spherical
        # rectangle loses its solid angle to round-off; the point estimate is bounded there
        if rmin2 >= near2 or d2 < SR_MIN_SLOPE2 * (rmin2 - d2):
            qx = xa + uniform(rng) * dx
            qy = -hw + uniform(rng) * 2.0 * hw
            rx = qx - vx
            ry = qy - vy
            r2 = rx * rx + ry * ry + d2
            r = math.sqrt(r2)
            mu = depth / r
            val = mu / r2
        else:
            S, qx, qy = spherical_rectangle(vx, vy, depth, xa, xb, -hw, hw, uniform(rng), uniform(rng))
            rx = qx - vx
            ry = qy - vy
            r = math.sqrt(rx * rx + ry * ry + d2)
            mu = depth / r
            val = S / area
        cos_s = (rx * ux + ry * uy + depth * uz) / r
        # exp(-sigma_t r) / q_k in one exponential
        val *= hg_phase(cos_s, g) * math.exp(max(0.0, tau_min - reach) - sigma_t * r)
        if eta != 1.0:
            val *= 1.0 - fresnel_unpolarized(mu, eta_out)
        buf[out + k] += w * val


@njit(cache=True, inline="always")
def nee_point(vx, vy, vz, ux, uy, uz, sigma_t, g, eta, geo, rng, ratio_a, n_a, ratio_b, n_b):
    """Next-event estimate, method ``"mixture"``: one surface point Q for the vertex at (vx, vy, vz).

    ``geo`` is :func:`nee_geometry`. For a flight that reflects at faces parallel to the scored one
    before it leaves, the vertex and direction are their images in those faces
    (:func:`montecarlo.kernel.nee_image`), and the estimate is multiplied by ``n_a`` Fresnel
    reflectances at index ratio ``ratio_a`` and ``n_b`` at ``ratio_b`` (n_outside / n_medium of
    those faces), all at the same cosine (each 1 under total internal reflection); ``n_a = n_b =
    0`` for the direct flight. Returns the bin k of Q (-1: nothing to score) and the score per
    unit photon weight. It takes and returns no arrays but the stream: a numba function that is
    handed an array counts references to it on every call, which here would cost as much as the
    estimate itself.
    """
    x0, dx, n, hw, reach = geo
    depth = -vz
    if depth <= 0.0:
        return -1, 0.0
    d2 = depth * depth
    # the escape cone mu > mu_c reaches lateral offsets below depth * tan_c
    if eta > 1.0:
        mu_c = math.sqrt(1.0 - 1.0 / (eta * eta))
        tan2_c = 1.0 / (eta * eta * mu_c * mu_c)
    else:
        mu_c = 0.0
        tan2_c = math.inf
    ddx = max(0.0, max(x0 - vx, vx - (x0 + n * dx)))
    ddy = max(0.0, abs(vy) - hw)
    lat2 = ddx * ddx + ddy * ddy
    if lat2 >= d2 * tan2_c:
        return -1, 0.0  # no point of the tallied rectangle is inside the escape cone
    # distance roulette: evaluated with probability q = min(1, exp(L - sigma_t D)), weight / q
    tau2 = sigma_t * sigma_t * (d2 + lat2)
    if tau2 > reach * reach:
        q = math.exp(reach - math.sqrt(tau2))
        if uniform(rng) >= q:
            return -1, 0.0
        inv_q = 1.0 / q
    else:
        inv_q = 1.0
    yr = depth * math.sqrt(tan2_c)
    ya = max(-hw, vy - yr)  # the strip sampler's y-range: strip and cone overlap
    yb = min(hw, vy + yr)
    c_p = 0.0 if g == 0.0 else NEE_MIX_PHASE
    c_s = 1.0 - NEE_MIX_HEMI - c_p
    # ---- draw Q = V + (ddx_q, ddy_q, depth)
    xi = uniform(rng)
    if xi < NEE_MIX_HEMI:
        # uniform direction in the escape cone: (a, b) uniform in the unit disc, r2 uniform on (0, 1]
        # gives mu = 1 - (1 - mu_c) r2 and (cos 2psi, sin 2psi) a uniform azimuth
        a, b, r2 = uniform_disc(rng)
        mu = 1.0 - (1.0 - mu_c) * r2
        if mu <= mu_c:
            return -1, 0.0
        rho = depth * math.sqrt(1.0 - mu * mu) / (mu * r2)
        ddx_q = rho * (a * a - b * b)
        ddy_q = rho * 2.0 * a * b
    elif xi < NEE_MIX_HEMI + c_s:
        # on the strip: y uniform on [ya, yb]; x - vx = h t / sqrt(1 - t^2), t uniform on (-t_c, t_c)
        ddy_q = ya + (yb - ya) * uniform(rng) - vy
        t = _strip_t_max(d2 + ddy_q * ddy_q, depth, mu_c) * (2.0 * uniform(rng) - 1.0)
        if t * t >= 1.0:
            return -1, 0.0
        ddx_q = math.sqrt(d2 + ddy_q * ddy_q) * t / math.sqrt(1.0 - t * t)
    else:
        # the next flight's own law: HG around the arrival direction
        ox, oy, oz = spin(ux, uy, uz, g, rng)
        if oz <= mu_c:
            return -1, 0.0
        ddx_q = depth * ox / oz
        ddy_q = depth * oy / oz
    qy = vy + ddy_q
    k = (vx + ddx_q - x0) / dx
    if not (abs(qy) < hw and k >= 0.0 and k < n):
        return -1, 0.0
    # ---- score K / f_mix; every density is written divided by the Jacobian mu / R^2
    r = math.sqrt(ddx_q * ddx_q + ddy_q * ddy_q + d2)
    mu = depth / r
    if mu <= mu_c:
        return -1, 0.0
    p = hg_phase((ddx_q * ux + ddy_q * uy + depth * uz) / r, g)
    f_h = NEE_MIX_HEMI / (2.0 * math.pi * (1.0 - mu_c))
    h2 = d2 + ddy_q * ddy_q
    f_s = c_s * h2 / (2.0 * (yb - ya) * _strip_t_max(h2, depth, mu_c) * depth) if ya <= qy <= yb else 0.0
    val = p * math.exp(-sigma_t * r) / (f_h + f_s + c_p * p)
    if eta != 1.0:
        val *= 1.0 - fresnel_unpolarized(mu, 1.0 / eta)
    if n_a > 0:
        val *= fresnel_unpolarized(mu, ratio_a) ** n_a
    if n_b > 0:
        val *= fresnel_unpolarized(mu, ratio_b) ** n_b
    return int(k), inv_q * val / (dx * 2.0 * hw)


@njit(cache=True, inline="always")
def _strip_t_max(h2, depth, mu_c):
    """t_c = X / sqrt(h^2 + X^2) of the strip sampler: X the largest |x - vx| inside the escape cone
    on the line of the strip at distance h from V (1 without a cone; never 0)."""
    if mu_c == 0.0:
        return 1.0
    return max(1e-300, math.sqrt(max(0.0, depth * depth / (mu_c * mu_c) - h2)) * mu_c / depth)


@njit(cache=True, inline="always")
def nee_geometry(tg, b):
    """The scalars :func:`nee_point` reads from the next-event entry at ``b`` (an entry of
    ``TG_NEE_TOP``/``TG_NEE_BOTTOM``, or -1: none), as a tuple (x0, dx, n, half width, reach)."""
    if b < 0:
        return 0.0, 1.0, 0, 0.0, 0.0
    return tg[b + TE_P], tg[b + TE_P + 1], int(tg[b + TE_P + 2]), tg[b + TE_P + NEE_HW], tg[b + TE_P + NEE_REACH]
