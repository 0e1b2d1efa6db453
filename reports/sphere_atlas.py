"""The sphere atlas (issue 28, item 6): how each model's great-circle profile errs as the radius of
curvature shrinks (the data; the figures, tables and files: :mod:`reports.sphere_figures`).

The scenes are the catalogue's spheres (``profiles.scenes(geometry="sphere")``): σt' = 1, g = 0,
η = 1.3, the ball of radius R = R σt' mean free paths, for each reduced albedo α' and θi. The
quantity is the great-circle profile: the exitance per unit area of the sphere in the strip
|v| < 0.25 of the chart about the great circle of the plane of incidence, against the signed arc
length s = R γ (docs/spheres.md). What the atlas shows:

- **RMS error against R** (:func:`rms_data`): ``profiles.compare`` of each model's bin averages on
  the sphere's strip bins (``profiles.model_curve``: per unit area of the sphere) against the traced
  reference, on the bins with a relative standard error under 5%, not flagged heavy-tailed, with
  |s| in [0.5, min(8, πR)] mean free paths (:func:`arc_range`). Its limit R → ∞ is the same metric on
  the half-space catalogue scene of the same medium and θi (:func:`halfspace_scene`, the stability
  maps' ``map-ap*-t*-eta1p3``), on its plane bins at the |x| the largest sphere's comparison compared
  (the bins of both grids are centred on the same multiples of 0.5 mean free paths; a bin the
  half-space reference does not resolve to 5% is left out there too).
- **Where a model passes 5%** (:func:`radius_threshold`): the radius below which its RMS error is over
  :data:`TOLERANCE`, the crossing of :func:`reports.common.crossing` (log error linear in log R
  between the catalogue's radii), ``never`` where it holds at every radius, ``always`` where it
  fails at the largest.

The models are the report's (``ev.models``, the paper's six by default): radial models evaluated at
the chord |x_o - x_i| between the entry and exit points, photon beam diffusion at the chord's length
and azimuth, the directional dipole with its own geometry (``Model.exitance`` on a
:class:`bssrdf_ref.geometry.Sphere`). A plug-in written against the plane only is refused on a
sphere; its cells say so. Single scattering, exact in a sphere, is left out: it is a single order
(to be held against the tracer's single-order view, which tests/montecarlo/test_sphere.py does bin by
bin) and its sphere exitance, with the internally reflected chord series, costs about 1 ms a point
(measured: the bins of one R = 1 scene did not converge in 2 minutes of one core), beyond the report's
budget.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

import profiles
from profiles.compare import FLAT_RANGE, SPHERE_S_MAX

from .common import crossing, holds_from

__all__ = ["TOLERANCE", "S_MIN", "S_MAX", "PROFILE_RADII", "PROFILE_THETA", "FIGURES", "SphereGrid", "sphere_grid", "arc_range",
           "halfspace_scene", "scene_names", "missing_scenes", "rms_data", "RadiusThreshold", "radius_threshold"]

#: the RMS relative error a model may reach before it is said to fail
TOLERANCE = 0.05
#: the compared arc lengths |s|, mean free paths: from S_MIN to min(S_MAX, πR) (``profiles.compared_range``,
#: the range ``compare`` and ``advise`` use on a sphere)
S_MIN, S_MAX = FLAT_RANGE[0], SPHERE_S_MAX
#: the radii (R σt') of the profile figures
PROFILE_RADII = (1.0, 4.0, 64.0)
#: the entry angle of the profile figure
PROFILE_THETA = 45.0
FIGURES = ("sphere-rms", "sphere-profiles")


@dataclass(frozen=True)
class SphereGrid:
    """The catalogue's sphere scenes: ``angles`` θi, ``albedos`` α', ``radii`` R σt', and
    ``names[(theta_i, albedo, radius)]`` the scene (where the catalogue has it)."""

    angles: tuple[float, ...]
    albedos: tuple[float, ...]
    radii: tuple[float, ...]
    names: dict = field(default_factory=dict)

    def scene(self, theta_i, albedo, radius) -> str | None:
        return self.names.get((theta_i, albedo, radius))

    def column(self, theta_i, albedo) -> list[str | None]:
        """The scenes of one (θi, α'), smallest radius first (None where the catalogue has none)."""
        return [self.scene(theta_i, albedo, r) for r in self.radii]

    def all_names(self) -> list[str]:
        return [n for t in self.angles for a in self.albedos for n in self.column(t, a) if n]


def sphere_grid(scenes=None) -> SphereGrid:
    """The grid of the sphere scenes (default: the catalogue's)."""
    scenes = profiles.scenes(geometry="sphere") if scenes is None else scenes
    names, angles, albedos, radii = {}, set(), set(), set()
    for n, sc in scenes.items():
        t, a = float(sc.theta_i), round(sc.medium.albedo_reduced, 9)
        r = round(sc.geometry.radius * sc.medium.sigma_t_reduced, 9)
        angles.add(t)
        albedos.add(a)
        radii.add(r)
        names[(t, a, r)] = n
    return SphereGrid(tuple(sorted(angles)), tuple(sorted(albedos)), tuple(sorted(radii)), names)


def arc_range(sc) -> tuple[float, float]:
    """The compared |s| of a sphere scene in mean free paths: [0.5, min(8, πR)]
    (:func:`profiles.compared_range`)."""
    return profiles.compared_range(sc)


def halfspace_scene(sc) -> str | None:
    """The half-space catalogue scene with the medium and θi of the sphere scene ``sc`` (None when
    the catalogue has none)."""
    for n, h in profiles.scenes(geometry="halfspace").items():
        if h.medium.as_dict() == sc.medium.as_dict() and h.theta_i == sc.theta_i:
            return n
    return None


def scene_names() -> list[str]:
    """The scenes the family reads: every sphere scene, then the half-space scenes of their media."""
    spheres = sphere_grid().all_names()
    limits = dict.fromkeys(halfspace_scene(profiles.scene(n)) for n in spheres)
    return spheres + [n for n in limits if n]


def missing_scenes(ev, grid: SphereGrid) -> list[str]:
    return [n for n in grid.all_names() if ev.refs.get(n) is None]


def _comparison(ev, model: str, name: str, x_range, at=None):
    """(``profiles.compare`` or None, status) of ``model`` on scene ``name``'s profile; ``at``: the
    bin centres (mean free paths) to which the comparison is restricted, where given."""
    ref = ev.refs.get(name)
    if ref is None:
        return None, "missing"
    e = ev.evaluation(model, name)
    if e.status != "ok":
        return None, e.status
    only = None if at is None else np.isin(np.round(ref.x / ref.scene.medium.mean_free_path, 6), at)
    return profiles.compare(e.curve, ref, x_range=x_range, curve_bins=only), "ok"


def _compared_centres(c, ref) -> np.ndarray:
    """The centres (mean free paths) of the bins a comparison compared."""
    return np.round(ref.x[np.isfinite(c.rel_error)] / ref.scene.medium.mean_free_path, 6)


def rms_data(ev, grid: SphereGrid, theta_i, albedo) -> dict:
    """Per model the RMS relative error of the great-circle profile against R σt' (NaN where there
    is no reference or no value), the bins compared, each cell's status, and the half-space limit
    (the same metric on :func:`halfspace_scene`, |x| in [0.5, 8])."""
    names = grid.column(theta_i, albedo)
    first = profiles.scene(next(n for n in names if n))
    hs = halfspace_scene(first)
    out = {"theta_i": theta_i, "albedo": albedo, "radii": np.array(grid.radii), "scenes": names, "halfspace_scene": hs,
           "models": {}}
    for m in ev.models:
        rms, bins, st, at = np.full(len(names), np.nan), np.zeros(len(names), int), [], None
        for j, n in enumerate(names):
            c, status = (None, "missing") if n is None else _comparison(ev, m, n, arc_range(profiles.scene(n)))
            st.append(status)
            if c is not None:
                rms[j], bins[j], at = c.rms_rel_error, c.bins, _compared_centres(c, ev.refs.get(n))
        # the limit on the bins the largest sphere with a comparison compared (the same |s|; every bin
        # of [0.5, 8] that qualifies where there is none)
        c, status = _comparison(ev, m, hs, (S_MIN, S_MAX), at) if hs else (None, "no half-space scene")
        out["models"][m] = {"rms": rms, "bins": bins, "status": st, "halfspace": np.nan if c is None else c.rms_rel_error,
                            "halfspace_bins": 0 if c is None else c.bins, "halfspace_status": status,
                            "threshold": radius_threshold(grid.radii, rms)}
    return out


@dataclass(frozen=True)
class RadiusThreshold:
    """Where a model's RMS error passes :data:`TOLERANCE` as R shrinks: ``kind`` is ``"crossing"``
    (``radius`` the log-interpolated R below which it fails, ``holds_from`` the smallest catalogue
    radius from which it holds at every larger one), ``"never"`` (within 5% at every radius with a
    value), ``"always"`` (over 5% at the largest) or ``"no data"``."""

    kind: str
    radius: float | None = None
    holds_from: float | None = None

    def text(self) -> str:
        if self.kind != "crossing":
            return self.kind
        return f"R σt' < {self.radius:.2g}"


def radius_threshold(radii, rms, tolerance: float = TOLERANCE) -> RadiusThreshold:
    """The :class:`RadiusThreshold` of RMS errors ``rms`` (NaN: unknown) at increasing ``radii``.

    >>> radius_threshold([1, 4, 16], [0.2, 0.0125, 0.01]).radius  # 5% is the geometric mean of 20% and 1.25%
    2.0
    >>> radius_threshold([1, 4, 16], [0.01, 0.02, 0.03]).kind, radius_threshold([1, 4], [0.01, 0.06]).kind
    ('never', 'always')
    """
    radii, rms = np.asarray(radii, float), np.asarray(rms, float)
    known = np.isfinite(rms)
    if not known.any():
        return RadiusThreshold("no data")
    ok = [None if not k else bool(v <= tolerance) for v, k in zip(rms, known)]
    start = holds_from(radii, ok)
    if start is None:
        return RadiusThreshold("always")
    if all(o in (True, None) for o in ok):
        return RadiusThreshold("never", holds_from=float(start))
    return RadiusThreshold("crossing", crossing(radii, rms, tolerance), float(start))
