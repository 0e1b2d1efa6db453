"""Stored windows: trace again with the weight windows of an earlier run (issue 15).

``StoredWindows(window)`` runs with a given :class:`~montecarlo.variance.windows.WeightWindows`,
e.g. one of ``Result.windows()`` of a run whose windows came from pilot rounds
(:mod:`~montecarlo.variance.pilot`), so that a run can be re-done with the same windows. The
record holds the window's digest, so a changed window changes the run's inputs hash.

* configuration: :class:`StoredWindows` (``"stored"``);
* kernel hook: the window's mesh lookup (:func:`montecarlo.variance.hooks.collision_window`);
* registry entry: :data:`TECHNIQUE`.
"""

from __future__ import annotations

from dataclasses import dataclass

from .technique import Technique
from .windows import MESH_TYPES, WeightWindows

__all__ = ["StoredWindows", "TECHNIQUE"]


@dataclass(frozen=True)
class StoredWindows(Technique):
    """A run with the weight windows ``window`` (a :class:`WeightWindows`)."""

    window: WeightWindows | None = None

    name = "stored"
    geometries = ("halfspace", "slab")  # windows as stored: unbiased in any body their mesh covers

    def resolve(self, medium, tallies, geometry=None) -> dict:
        """Nothing to resolve; ``ValueError`` naming ``window`` when it is not a window whose
        depth-lateral mesh covers the plane tally's bins."""
        ww = self.window
        if not isinstance(ww, WeightWindows):
            raise ValueError(f"stored window must be a montecarlo.variance.WeightWindows; got {type(ww).__name__}")
        mesh = ww.mesh
        if mesh.kind == "depth_lateral":
            name = tallies.plane_tally()
            plane = None if name is None else getattr(tallies, name)
            if plane is not None and (mesh.x0 > plane.x.start + 1e-12 or mesh.x1 < plane.x.stop - 1e-12):
                raise ValueError(f"stored window mesh x range [{mesh.x0:g}, {mesh.x1:g}] does not cover the plane "
                                 f"tally's bins [{plane.x.start:g}, {plane.x.stop:g}]")
        return {}

    def windows(self, medium, tallies, theta_i: float = 0.0, geometry=None) -> WeightWindows:
        self.resolve(medium, tallies)
        return self.window

    def to_dict(self) -> dict:
        return {"window": None if self.window is None else self.window.to_dict()}

    @classmethod
    def from_dict(cls, d: dict):
        unknown = set(d) - {"window"}
        if unknown:
            raise ValueError(f"stored options must be among ['window']; got {sorted(unknown)}")
        w = d.get("window")
        return cls(WeightWindows.from_dict(w, MESH_TYPES) if isinstance(w, dict) else w)


#: the registry entry (montecarlo.variance.TECHNIQUES)
TECHNIQUE = StoredWindows
