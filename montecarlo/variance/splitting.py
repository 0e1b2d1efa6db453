"""Lateral splitting: weight windows from a closed-form importance in the lateral position (issue 3).

The importance of a photon at lateral position (x, y), rho = sqrt(x² + y²), is

    ln I = kappa (rho_c - rho0) + power ln(rho_c / rho0)   (0 for rho_c <= rho0)
           - plane |y|,                                    rho_c = min(rho, rho_max),

and the levels j = floor(log2 I) (clamped to +-``max_level``) are the cells of the window mesh
(:class:`LateralLevels`). Level j has the target weight W_j = 2^-j (times the launch weight):
its window is [W_j / 2, 2 W_j], survival weight W_j, at most 64 copies per split. Moving up a
level doubles the tracks and halves their weight; moving down is Russian roulette.

On a sphere of radius R (centre (0, 0, -R), entry point at the origin) the same importance is
evaluated at the photon's radial projection q onto the surface: rho is the chord |q| from the entry
point and |y| the distance |q_y| from the plane of incidence (:class:`ChordLevels`; as R grows both
become the chart's arc length and |v|). The chord, not the arc length the tallies bin: diffusion
from the entry point falls off with the straight distance (Rd ~ exp(-sigma_tr d)), and an
importance exponential in the arc over-splits a small sphere's far side by orders of magnitude
(measured: R = 4 mean free paths, alpha' = 0.5, 45°: 79 tracks a photon and 0.2x the analog
figure of merit). Weight windows are unbiased for any importance.

* configuration: :class:`Splitting` (frozen; :meth:`Splitting.resolve` fills the defaults for
  a scene and validates);
* kernel hook: :func:`lateral_level` (:func:`chord_level` on a sphere), the mesh's cell lookup,
  called through :func:`montecarlo.variance.hooks.collision_window` at every collision and at the
  windows' checkpoints along a flight (:func:`lateral_windows`);
* registry entry: :data:`TECHNIQUE` (``"splitting"``), and the window generator method
  ``"lateral"``.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np
from numba import njit

from bssrdf_ref.geometry import as_geometry

from .technique import Technique
from .windows import CHECKPOINT, V_MESH, WeightWindows, WindowGenerator, register_mesh

__all__ = ["Splitting", "LateralLevels", "ChordLevels", "lateral_level", "chord_level", "lateral_windows", "TECHNIQUE",
           "SPHERE_MAX_TRACKS"]

_INV_LN2 = 1.0 / math.log(2.0)

# mesh parameter slots in the kernel vector (after V_MESH); M_RADIUS: the sphere's (ChordLevels only)
M_KAPPA, M_POWER, M_RHO0, M_RHOMAX, M_PLANE, M_MAXLEVEL, M_RADIUS = range(7)

#: on a sphere, most tracks one photon's family may make (:func:`lateral_windows`): a photon trapped
#: by total internal reflection flies chords across many levels, each reflection a split
SPHERE_MAX_TRACKS = 65536


@dataclass(frozen=True)
class Splitting(Technique):
    """Lateral splitting (weight windows) for far-field tallies.

    Defaults (``None``): rho0 = one transport mean free path 1/sigma_t'; rho_max = the largest
    |x|, r of the run's spatial tallies; kappa = sigma_tr + ln(rho_max / rho0) / rho_max, i.e.
    the diffusion decay rate sigma_tr (at least 0.05 sigma_t') plus a gain of rho_max / rho0
    over the tallied range, which makes up for the power-law part of Rd's fall-off; plane =
    kappa when the run has a plane-of-incidence tally (the importance then also falls away from
    y = 0, where that tally cannot use a photon), else 0. With a radial tally beside the plane
    one the window serves the plane tally, the one a target counts
    (:func:`montecarlo.precision.target_tallies`): sigma_s = 1, sigma_a = 0.01, normal incidence,
    plane and radial tallies, 1e6 photons, the worst plane bin's FOM was 1.7-2.5x and the
    median's 2.4-2.9x that of plane = 0 (its radial annuli far out get fewer tracks).
    Measured for sigma_s = 1, sigma_a = 0.01, theta_i = 45, bins to |x| = 16: ~3 tracks per
    photon, and 1% in every NEE bin ~20x sooner than without splitting
    (benchmarks/bench_tracer.py --study).

    Why power = 0: with I ~ 1/Rd(rho) (power 2) the density of tracks *inside* the medium grows
    like rho (the fluence falls more slowly than the surface exitance) and the work explodes
    (measured: > 1e4 tracks per photon out to rho = 16 at alpha = 0.99). With I = exp(sigma_tr rho)
    the tracks per photon stay at a few, and the relative error of a far bin grows slowly instead
    of exponentially (benchmarks/bench_tracer.py --study).

    ``min_level`` (None: -max_level, the levels' own windows): the levels below it take its window,
    so the windows never roulette a photon to more than 2^-min_level launch weights. With the plane
    term a photon that wanders far from the plane of incidence reaches levels far below 0, and the
    roulette survivor there carries 2^-j launch weights into the total (measured on a sphere of
    R = 64 mean free paths, α' = 0.99, 45°: a batch of 440,000 photons 4.5% above the median from one
    family, the total at 0.17% after 120 s; 3e6 photons: the roulette's standard error 2.4e-3 with
    the levels' own windows, 4.0e-4 with min_level = -3, 2.1e-4 with 0; the total's figure of merit
    4.7x and 6.3x, the worst bins' within the runs' spread: montecarlo.estimators.choose_sphere_variance).

    It changes only the variance, never the expected values (tests/montecarlo/test_estimators.py).
    """

    kappa: float | None = None
    power: float = 0.0
    rho0: float | None = None
    rho_max: float | None = None
    plane: float | None = None
    max_level: int = 30
    min_level: int | None = None

    name = "splitting"
    geometries = ("halfspace", "slab", "sphere")  # lateral on plane faces, in the chart on a sphere
    geometry_note = "its importance is lateral (planes) or in the surface chart (a sphere)"

    def resolve(self, medium, tallies, geometry=None) -> dict:
        """The parameters for ``medium`` and ``tallies`` (defaults filled in), validated (the same on
        every plane face: the importance is lateral; on a sphere also its ``radius``, the chart's)."""
        mfp = medium.mean_free_path
        rho0 = mfp if self.rho0 is None else float(self.rho0)
        if self.rho_max is None:
            ext = [0.0]
            for name in ("plane_strip", "plane_sector", "plane_nee"):
                t = getattr(tallies, name)
                if t is not None:
                    ext.append(max(abs(t.x.start), abs(t.x.stop)))
            if tallies.radial is not None:
                ext.append(tallies.radial.r.stop)
            if tallies.map2d is not None:
                m = tallies.map2d
                ext.append(math.hypot(max(abs(m.x.start), abs(m.x.stop)), max(abs(m.y.start), abs(m.y.stop))))
            rho_max = max(ext)
        else:
            rho_max = float(self.rho_max)
        if self.kappa is None:
            kappa = max(medium.sigma_tr, 0.05 / mfp)
            if rho_max > rho0:
                kappa += math.log(rho_max / rho0) / rho_max
        else:
            kappa = float(self.kappa)
        if self.plane is None:
            has_plane = any(getattr(tallies, n) is not None for n in ("plane_strip", "plane_sector", "plane_nee"))
            plane = kappa if has_plane else 0.0
        else:
            plane = float(self.plane)
        for name, v in (("kappa", kappa), ("power", self.power), ("rho0", rho0), ("rho_max", rho_max),
                        ("plane", plane)):
            if not (math.isfinite(v) and v >= 0):
                raise ValueError(f"splitting {name} must be finite and >= 0; got {v}")
        if rho0 <= 0:
            raise ValueError(f"splitting rho0 must be > 0; got {rho0}")
        out = {"kappa": kappa, "power": float(self.power), "rho0": rho0, "rho_max": rho_max, "plane": plane,
               "max_level": _max_level(self.max_level)}
        if self.min_level is not None:  # recorded only when set: the runs before it keep their records
            out["min_level"] = _min_level(self.min_level, out["max_level"])
        g = as_geometry(geometry)
        if g.kind == "sphere":  # the tallies' reach in arc length as the chord of the importance
            if self.rho_max is None:
                out["rho_max"] = 2.0 * g.radius * math.sin(min(rho_max, g.arc_max) / (2.0 * g.radius))
                if self.kappa is None:
                    out["kappa"] = max(medium.sigma_tr, 0.05 / mfp) + (
                        math.log(out["rho_max"] / rho0) / out["rho_max"] if out["rho_max"] > rho0 else 0.0)
                if self.plane is None and plane > 0.0:
                    out["plane"] = out["kappa"]
            out["radius"] = float(g.radius)
        return out

    def windows(self, medium, tallies, theta_i: float = 0.0, geometry=None) -> WeightWindows:
        """The weight windows of this configuration for ``medium`` and ``tallies`` in ``geometry``
        (the same at every ``theta_i``)."""
        return lateral_windows(**self.resolve(medium, tallies, geometry))


def _max_level(v) -> int:
    if isinstance(v, bool) or not (isinstance(v, (int, np.integer)) or (isinstance(v, float) and v.is_integer())):
        raise ValueError(f"splitting max_level must be an integer >= 0; got {v!r}")
    if not 0 <= int(v) <= 60:
        raise ValueError(f"splitting max_level must be an integer in [0, 60]; got {int(v)}")
    return int(v)


def _min_level(v, max_level: int) -> int:
    if isinstance(v, bool) or not (isinstance(v, (int, np.integer)) or (isinstance(v, float) and v.is_integer())):
        raise ValueError(f"splitting min_level must be an integer in [-max_level, 0]; got {v!r}")
    if not -max_level <= int(v) <= 0:
        raise ValueError(f"splitting min_level must be an integer in [{-max_level}, 0]; got {int(v)}")
    return int(v)


@register_mesh
@dataclass(frozen=True)
class LateralLevels:
    """The mesh of lateral splitting: cell ``j + max_level`` holds the photons whose importance
    level (module docstring) is j, j in [-max_level, max_level]."""

    kappa: float
    power: float
    rho0: float
    rho_max: float
    plane: float
    max_level: int

    kind = "lateral_levels"

    @property
    def n_cells(self) -> int:
        return 2 * self.max_level + 1

    def parameters(self) -> list[float]:
        """The kernel's mesh slots (``M_*`` order)."""
        return [self.kappa, self.power, self.rho0, self.rho_max, self.plane, float(self.max_level)]

    def to_dict(self) -> dict:
        return {"kind": self.kind, **asdict(self)}

    @classmethod
    def from_dict(cls, d: dict) -> "LateralLevels":
        return cls(**{k: v for k, v in d.items() if k != "kind"})


@register_mesh
@dataclass(frozen=True)
class ChordLevels(LateralLevels):
    """The mesh of lateral splitting on a sphere of ``radius``: the levels of :class:`LateralLevels`
    with rho the chord from the entry point to the photon's radial projection onto the surface and
    |y| that projection's distance from the plane of incidence (module docstring)."""

    radius: float = 1.0

    kind = "chord_levels"

    def parameters(self) -> list[float]:
        return super().parameters() + [self.radius]


def lateral_windows(kappa, power, rho0, rho_max, plane, max_level, radius=None, min_level=None) -> WeightWindows:
    """Windows [W_j / 2, 2 W_j], W_j = 2^-max(j, min_level) (``min_level`` None: 2^-j), survival W_j,
    on the levels of :class:`LateralLevels` (``radius`` None), or of :class:`ChordLevels` on a sphere
    of ``radius``. A flight meets its window
    every :data:`~montecarlo.variance.windows.CHECKPOINT` mean free paths as well as at collisions
    (on a sphere also at each internal reflection, and a family makes at most
    :data:`SPHERE_MAX_TRACKS` tracks: a chord across the sphere, straight or reflected, spans many
    levels without a collision).

    Why checkpoints on plane faces too (issue 30, ``benchmarks/bench_error_bars.py``): with windows
    at collisions only, a photon that crosses many levels in one flight arrives far from the beam
    far above its window, as in analog transport, and the far bins' means rest on such rare
    photons. On the σa = 1 panel at 45° (α' = 0.5, bins to |x| = 6.5), 2e6 photons, seeds 101-103,
    held against the stored reference: chi²/dof 15.8, 5.6 and 4.2 over 15-21 resolved bins, the
    worst bins 15-50% low at z down to -10.8 and none flagged; with checkpoints every mean free
    path 0.78, 0.80 and 1.20 over all 24 bins, at 17 tracks a photon instead of 5-7 (2.5x the
    seconds). A checkpoint only splits (``apply_window``), so the windows stay unbiased."""
    j = np.arange(-max_level, max_level + 1)
    if min_level is not None:
        j = np.maximum(j, min_level)
    target = 0.5 ** j.astype(np.float64)
    if radius is None:
        mesh = LateralLevels(kappa, power, rho0, rho_max, plane, max_level)
        return WeightWindows(mesh, 0.5 * target, upper_bound_ratio=4.0, survival_ratio=2.0, max_split=64,
                             max_stack=4096, checkpoint_step=CHECKPOINT)
    mesh = ChordLevels(kappa, power, rho0, rho_max, plane, max_level, float(radius))
    return WeightWindows(mesh, 0.5 * target, upper_bound_ratio=4.0, survival_ratio=2.0, max_split=64,
                         max_stack=4096, max_tracks=SPHERE_MAX_TRACKS, checkpoint_step=CHECKPOINT,
                         at_reflections=True)


WindowGenerator.register("lateral", lambda medium, tallies, **kw: Splitting(**kw).windows(medium, tallies))


@njit(cache=True, inline="always")
def chord_level(x, y, z, wv):
    """Cell of :class:`ChordLevels` for a photon at (x, y, z) inside the sphere: :func:`lateral_level`
    at the chord from the entry point to its radial projection q onto the surface, |y| = |q_y| (the
    centre itself projected to the far pole)."""
    r = wv[V_MESH + M_RADIUS]
    zc = z + r
    n = math.sqrt(x * x + y * y + zc * zc)
    if n == 0.0:
        return lateral_level(2.0 * r, 0.0, wv)
    qx, qy, qz = r * x / n, r * y / n, r * zc / n - r
    return lateral_level(math.sqrt(qx * qx + qz * qz), qy, wv)


@njit(cache=True, inline="always")
def lateral_level(x, y, wv):
    """Cell of :class:`LateralLevels` for a photon at (x, y): floor(log2 I(x, y)), clamped to
    [-max_level, max_level], plus max_level; ``wv`` is the kernel's window vector."""
    rc = min(math.sqrt(x * x + y * y), wv[V_MESH + M_RHOMAX])
    l2 = 0.0
    if rc > wv[V_MESH + M_RHO0]:
        l2 = wv[V_MESH + M_KAPPA] * (rc - wv[V_MESH + M_RHO0])
        if wv[V_MESH + M_POWER] != 0.0:
            l2 += wv[V_MESH + M_POWER] * math.log(rc / wv[V_MESH + M_RHO0])
    l2 -= wv[V_MESH + M_PLANE] * abs(y)
    top = wv[V_MESH + M_MAXLEVEL]
    return int(math.floor(max(-top, min(top, l2 * _INV_LN2)))) + int(top)


#: the registry entry (montecarlo.variance.TECHNIQUES)
TECHNIQUE = Splitting
