"""The scene catalogue (``profiles/scenes.toml``, issue 4): named scenes, each one medium, one
incidence angle, the tallies it needs, the grid, and either a precision target (traced in rounds
until it is met, :class:`montecarlo.Target`) or a fixed photon budget.

Grids are given in mean free paths ℓ = 1/σt' (``units = "mfp"``, the default) or in the
medium's length unit (``units = "length"``, used by the paper's panels, whose axis is x in
[-16, 16]).

Examples
--------
>>> s = scene("paper-sa0p01-t0-eta1")
>>> s.medium.sigma_a, s.theta_i
(0.01, 0.0)
>>> s.tally_spec().plane_nee.width
0.5
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field, replace
from functools import lru_cache
from pathlib import Path

from bssrdf_ref import Medium
from bssrdf_ref.geometry import HalfSpace, Slab, Sphere, as_geometry
from bssrdf_ref.validation import check_theta_i
from montecarlo import PlaneNEE, PlaneStrip, Radial, TallySpec, Target, variance as _variance
from montecarlo.estimators import choose

__all__ = ["Scene", "scene", "scene_names", "scenes", "CATALOGUE", "regime_of", "scene_for_medium", "sphere_x_max",
           "GEOMETRIES"]

#: the ``geometry`` filters of :func:`scenes` and :func:`scene_names`
GEOMETRIES = ("all", "halfspace", "slab", "sphere")

CATALOGUE = Path(__file__).with_name("scenes.toml")
#: what a scene's ``tallies`` may name: every reference keeps the plane-of-incidence profile and
#: the total, and ``radial`` adds the radial profile (:meth:`Scene.tally_spec`); no other tally is
#: read, so no other name is accepted
TALLY_NAMES = ("plane", "radial", "total")
PLANE_ESTIMATORS = ("nee", "strip")
TARGET_KEYS = {"error", "fraction", "x_min", "x_max", "floor"}


@dataclass(frozen=True)
class Scene:
    """One catalogue entry (see ``scenes.toml`` for the fields)."""

    name: str
    regime: str
    medium: Medium
    theta_i: float
    photons: int | None
    seed: int
    tallies: tuple[str, ...] = ("plane", "total")
    x_max: float = 16.0
    bin_width: float = 0.5
    strip_width: float = 0.5
    units: str = "mfp"
    batches: int = 64
    material: str | None = None
    channel: str | None = None
    target_spec: tuple = ()  # ((key, value), ...) of the TOML table ``target``; x_min, x_max: bin centres, grid units
    time_limit: float | None = None
    total_error: float | None = None  # the total's relative standard error the target asks for too (None: not asked)
    max_flagged: float | None = None  # share of the counted bins the target lets be flagged heavy-tailed (None: any)
    plane_estimator: str = "nee"
    variance: object = None  # a montecarlo.variance configuration, or None (analog)
    nee_method: str = "mixture"  # PlaneNEE's method (the catalogue's default: montecarlo.estimators.choose)
    geometry: object = field(default_factory=HalfSpace)  # bssrdf_ref.geometry: HalfSpace(), Slab(T) or Sphere(R)
    note: str = field(default="", compare=False)

    def target(self) -> Target | None:
        """The precision target of the scene, distances converted to the medium's length unit
        (``x_max`` defaults to the grid's), or None for a fixed photon budget."""
        if not self.target_spec:
            return None
        t = dict(self.target_spec)
        u = self.length_scale
        x_max = t.get("x_max", self.x_max)
        return Target(t["error"], floor=t.get("floor", 1e-8), fraction=t.get("fraction", 1.0),
                      r_min=t.get("x_min", 0.0) * u, r_max=x_max * u, time_limit=self.time_limit,
                      total_error=self.total_error, max_flagged=self.max_flagged)

    def simulate_options(self) -> dict:
        """Keyword arguments of :func:`montecarlo.simulate` for this scene (besides the tallies)."""
        return {"batches": self.batches, "target": self.target(), "variance": self.variance,
                "geometry": self.geometry}

    @property
    def sides(self) -> tuple[str, ...]:
        """The faces the scene's tallies are kept on (``reflect``; on a slab also ``transmit``)."""
        return self.geometry.sides

    @property
    def length_scale(self) -> float:
        """Grid unit in the medium's length unit: ℓ = 1/σt' for ``mfp``, 1 for ``length``."""
        return self.medium.mean_free_path if self.units == "mfp" else 1.0

    def tally_spec(self) -> TallySpec:
        """The tracer tallies this scene needs: the plane-of-incidence profile by next-event
        estimation (or the analog strip, ``plane_estimator``; on a sphere the great-circle strip of
        its chart) on bins of ``bin_width`` x ``strip_width`` out to ``x_max``, and the radial
        profile at normal incidence when asked for."""
        u = self.length_scale
        n = int(round(2 * self.x_max / self.bin_width)) + 1
        half = 0.5 * self.bin_width * u
        x = (-self.x_max * u - half, self.x_max * u + half, n)
        radial = None
        if "radial" in self.tallies:
            m = int(round(self.x_max / self.bin_width))
            radial = Radial((0.0, (self.x_max + 0.5 * self.bin_width) * u, m + 1))
        if self.plane_estimator == "strip":
            return TallySpec(plane_strip=PlaneStrip(x, width=self.strip_width * u), radial=radial)
        return TallySpec(plane_nee=PlaneNEE(x, width=self.strip_width * u, method=self.nee_method), radial=radial)

    def describe(self) -> str:
        what = f"{self.material}/{self.channel}" if self.material else \
            f"σs={self.medium.sigma_s:g} σa={self.medium.sigma_a:g} g={self.medium.g:g} η={self.medium.eta:g}"
        t = self.target()
        if t is None:
            budget = f"{self.photons:>11,d} photons"
        else:
            share = "every bin" if t.fraction == 1.0 else f"{t.fraction:.0%} of bins"
            budget = f"{t.error:.0%} in {share}" + ("" if t.total_error is None else f", total {t.total_error:.1%}") \
                + ("" if t.max_flagged is None else f", flagged <= {t.max_flagged:.0%}")
        body = "" if self.geometry.kind == "halfspace" else f"  {self.geometry.describe()}"
        return f"{self.name:38s} {self.regime:12s} θi={self.theta_i:4.0f}°  {what:32s} {budget}{body}"


def regime_of(medium: Medium, theta_i: float, g_anisotropic: float = 0.5, geometry=None) -> str:
    """The tolerance class of a medium and angle, by the rules written at the top of scenes.toml
    (the stress set excepted, which is named, not derived); every slab is of regime ``slab``, every
    sphere of regime ``sphere``."""
    if geometry is not None and geometry.kind in ("slab", "sphere"):
        return geometry.kind
    if medium.g >= g_anisotropic:
        return "anisotropic"
    if theta_i >= 75.0:
        return "grazing"
    if medium.albedo_reduced < 0.5:
        return "low-albedo"
    if theta_i > 0.0:
        return "oblique"
    return "high-albedo" if medium.albedo_reduced >= 0.95 else "mid-albedo"


def scene_for_medium(medium: Medium, theta_i: float, error: float = 0.03, time_limit: float | None = 60.0,
                     seed: int = 0, estimator: dict | None = None, geometry=None) -> Scene:
    """A scene that is not in the catalogue: ``medium`` at ``theta_i`` (in ``geometry``, None: the
    half-space), the catalogue's default grid (bins of 0.5 mean free paths out to 16, strip 0.5),
    traced to ``error`` in 95% of the bins out to 8 mean free paths within ``time_limit`` seconds.
    On a sphere the grid ends within the arc length πR, as the catalogue's spheres do (its last
    bin's outer edge at most πR, and at most 10 mean free paths: :func:`sphere_x_max`), the target's
    bins out to min(8, x_max). ``estimator``
    (plane_estimator, variance, nee_method) defaults to the choice of
    :func:`montecarlo.estimators.choose`."""
    theta_i = check_theta_i(theta_i)
    geometry = as_geometry(geometry)
    x_max = 16.0
    if geometry.kind == "sphere":
        x_max = sphere_x_max(geometry, medium)
        if x_max < 0.5:
            raise ValueError(f"a {geometry.describe()} is R σt' = {geometry.radius / medium.mean_free_path:.3g} mean "
                             "free paths: its chart holds no bin of 0.5 mean free paths beyond the entry point's "
                             "(R σt' >= 0.75/π needed)")
    est = choose(medium, theta_i, r_max=8.0 * medium.mean_free_path, geometry=geometry) if estimator is None \
        else estimator
    sc = Scene(name="traced-medium", regime=regime_of(medium, theta_i, geometry=geometry), medium=medium,
               theta_i=theta_i, geometry=geometry, x_max=x_max,
                 photons=None, seed=int(seed), target_spec=(("error", float(error)), ("fraction", 0.95),
                                                            ("x_max", min(8.0, x_max))),
                 time_limit=time_limit, plane_estimator=est["plane_estimator"],
                 variance=_variance.parse(est["variance"]),
                 nee_method=est.get("nee_method", "mixture"),
                 note="traced for a medium with no catalogue scene near it")
    sc.target()  # ValueError for a bad error or time limit
    return sc


def sphere_x_max(sphere, medium: Medium, bin_width: float = 0.5, limit: float = 10.0) -> float:
    """The grid's ``x_max`` (mean free paths, a multiple of ``bin_width``) of a scene on ``sphere``,
    as the catalogue's spheres have it: ``limit`` (10), or less, the largest whose last bin, centred
    at x_max, ends within the arc length πR (x_max + bin_width/2 <= πR σt'; R σt' = 1: 2.5)."""
    reach = sphere.arc_max / medium.mean_free_path - 0.5 * bin_width
    return float(min(limit, bin_width * math.floor(reach / bin_width + 1e-9)))


def medium_of(name: str, d: dict) -> Medium:
    """The medium of a catalogue entry: ``medium = {...}`` or ``material`` + ``channel``."""
    if ("medium" in d) == ("material" in d):
        raise ValueError(f"scene {name}: give either medium = {{...}} or material + channel")
    if "medium" in d:
        return Medium(**d["medium"])
    return Medium.from_material(d["material"], d["channel"])


def _number(v):
    """A TOML number as a float; anything else is left for :class:`montecarlo.Target` to refuse."""
    return float(v) if isinstance(v, (int, float)) and not isinstance(v, bool) else v


def _target_number(d: dict, key: str):
    """The scene-level target key ``key`` (``total_error``, ``max_flagged``) as a number, None
    when it is not given or the scene has no target (a photon budget asks nothing of it)."""
    return None if d.get("target") is None or d.get(key) is None else _number(d[key])


def _build(name: str, entry: dict, defaults: dict) -> Scene:
    d = {**defaults, **entry}
    unknown = set(d) - {"regime", "theta_i", "photons", "seed", "tallies", "x_max", "bin_width", "strip_width",
                        "units", "batches", "medium", "material", "channel", "note", "target", "time_limit",
                        "plane_estimator", "variance", "nee_method", "total_error", "max_flagged", "thickness",
                        "eta_below", "radius"}
    if unknown:
        raise ValueError(f"scene {name}: unknown keys {sorted(unknown)}")
    target = d.get("target")
    if target is None and d.get("photons") is None:
        raise ValueError(f"scene {name}: give a target = {{ error = ... }} or a photon count")
    if target is not None:
        if not isinstance(target, dict) or "error" not in target or set(target) - TARGET_KEYS:
            raise ValueError(f"scene {name}: target must be a table with error and optionally "
                             f"{sorted(TARGET_KEYS - {'error'})}; got {target!r}")
    medium = medium_of(name, d)
    tallies = tuple(d.get("tallies", ("plane", "total")))
    bad = set(tallies) - set(TALLY_NAMES)
    if bad:
        raise ValueError(f"scene {name}: tallies must be among {TALLY_NAMES} (a reference keeps no other); "
                         f"got {sorted(bad)}")
    units = d.get("units", "mfp")
    if units not in ("mfp", "length"):
        raise ValueError(f"scene {name}: units must be 'mfp' or 'length'; got {units!r}")
    photons = d.get("photons")
    try:
        geometry = _geometry_of(d, medium.mean_free_path if units == "mfp" else 1.0)
    except ValueError as exc:
        raise ValueError(f"scene {name}: {exc}") from None
    sc = Scene(name=name, regime=str(d["regime"]), medium=medium, theta_i=check_theta_i(d.get("theta_i", 0.0)),
                 photons=None if photons is None else int(photons), seed=int(d["seed"]), tallies=tallies, x_max=float(d.get("x_max", 16.0)),
                 bin_width=float(d.get("bin_width", 0.5)), strip_width=float(d.get("strip_width", 0.5)),
                 units=units, batches=int(d.get("batches", 64)), material=d.get("material"),
                 channel=d.get("channel"), note=str(d.get("note", "")),
                 target_spec=tuple(sorted((target or {}).items())),
                 time_limit=None if d.get("time_limit") is None else float(d["time_limit"]),
                 total_error=_target_number(d, "total_error"), max_flagged=_target_number(d, "max_flagged"),
                 geometry=geometry)
    try:
        t = sc.target()  # a bad target or tally is an error of the catalogue, not of a later run
    except ValueError as exc:
        raise ValueError(f"scene {name}: {exc}") from None
    reach = t.r_max if t is not None else sc.x_max * sc.length_scale  # the farthest counted bin
    choice = choose(medium, sc.theta_i, r_max=reach, geometry=geometry)
    est = d.get("plane_estimator", choice["plane_estimator"])
    if est not in PLANE_ESTIMATORS:
        raise ValueError(f"scene {name}: plane_estimator must be one of {PLANE_ESTIMATORS}; got {est!r}")
    try:
        var = _variance.parse(d.get("variance", choice["variance"]))
    except ValueError as exc:
        raise ValueError(f"scene {name}: {exc}") from None
    sc = replace(sc, plane_estimator=est, variance=var,
                 nee_method=str(d.get("nee_method", choice["nee_method"])))
    sc.tally_spec()
    return sc


def _geometry_of(d: dict, unit: float):
    """The scene's geometry: a slab of ``thickness`` (grid units, ``unit`` in the medium's length
    unit), with ``eta_below`` the relative index across its bottom face, a sphere of ``radius``
    (grid units), or the half-space."""
    if d.get("radius") is not None:
        if d.get("thickness") is not None or d.get("eta_below") is not None:
            raise ValueError("give either a radius (a sphere) or a thickness (a slab)")
        r = d["radius"]
        if isinstance(r, bool) or not isinstance(r, (int, float)):
            raise ValueError(f"radius must be a number > 0 (grid units); got {r!r}")
        return Sphere(float(r) * unit)
    if d.get("thickness") is None:
        if d.get("eta_below") is not None:
            raise ValueError("eta_below needs a thickness (a slab)")
        return HalfSpace()
    t = d["thickness"]
    if isinstance(t, bool) or not isinstance(t, (int, float)):
        raise ValueError(f"thickness must be a number > 0 (grid units); got {t!r}")
    return Slab(float(t) * unit, eta_below=d.get("eta_below"))


@lru_cache(maxsize=4)
def _load(path: str) -> dict[str, Scene]:
    with open(path, "rb") as fh:
        doc = tomllib.load(fh)
    defaults = doc.get("defaults", {})
    return {name: _build(name, entry, defaults) for name, entry in doc.get("scene", {}).items()}


def _catalogue(path) -> dict[str, Scene]:
    return _load(str(CATALOGUE if path is None else path))


def scenes(path: Path | str | None = None, geometry: str = "all") -> dict[str, Scene]:
    """The scenes of the catalogue (default ``CATALOGUE``), by name, in file order: all of them, or
    those whose geometry is of kind ``geometry`` (:data:`GEOMETRIES`: ``"halfspace"``, ``"slab"``,
    ``"sphere"``)."""
    if geometry not in GEOMETRIES:
        raise ValueError(f"geometry must be one of {', '.join(GEOMETRIES)}; got {geometry!r}")
    return {n: s for n, s in _catalogue(path).items() if geometry in ("all", s.geometry.kind)}


def scene_names(path: Path | str | None = None, geometry: str = "all") -> list[str]:
    """Names of the scenes of :func:`scenes`, in file order."""
    return list(scenes(path, geometry))


def scene(name: str, path: Path | str | None = None) -> Scene:
    """The scene called ``name``; ``ValueError`` listing the catalogue otherwise."""
    cat = _catalogue(path)
    if name not in cat:
        raise ValueError(f"scene must be one of the catalogue's {len(cat)} scenes (see 'bssrdf-ref scenes'); "
                         f"got {name!r}")
    return cat[name]
