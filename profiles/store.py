"""The stored reference curves: ``profiles/data/<scene>.npz`` and its JSON manifest (DESIGN §3).

A stored reference is a :class:`montecarlo.Result` saved by :func:`regenerate`. Loading checks
that the file is intact (the tracer's own checks) *and* that it was made from the scene as the
catalogue defines it now; a mismatch is an error that says to regenerate, never a silent rerun.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from montecarlo import Result, simulate, variance as _variance
from montecarlo.precision import flags_allowed

from .catalogue import Scene, scene, scene_names

__all__ = ["DATA_DIR", "Reference", "load", "stored", "regenerate", "reference_path", "trace_scene"]

DATA_DIR = Path(__file__).with_name("data")


def reference_path(name: str, data_dir: Path | str = DATA_DIR) -> Path:
    """Where the scene's reference is stored (the .npz; the manifest is beside it as .json)."""
    return Path(data_dir) / f"{name}.npz"


@dataclass(frozen=True)
class Reference:
    """A scene and its stored photon-traced curves.

    ``plane_tally`` is the tracer's plane-of-incidence tally (``plane_nee`` or ``plane_strip``,
    the scene's estimator), ``x`` its bin centres, ``x_edges`` their edges and ``strip_width``
    the y-extent of every bin; ``rd`` / ``rd_stderr`` the bin averages of Rd(x, y) and their
    standard errors, ``heavy_tail`` the bins whose error bar is not to be trusted;
    ``total`` / ``total_stderr`` the diffuse reflectance.
    """

    scene: Scene
    result: Result

    @property
    def plane_tally(self) -> str:
        return self.result.tallies.plane_tally()

    @property
    def sides(self) -> tuple[str, ...]:
        """The faces the reference has: ``("reflect",)``, or ``("reflect", "transmit")`` on a slab."""
        return self.result.sides

    @property
    def x_edges(self) -> np.ndarray:
        return self.result.arrays[f"{self.plane_tally}/x_edges"]

    @property
    def x(self) -> np.ndarray:
        e = self.x_edges
        return 0.5 * (e[1:] + e[:-1])

    @property
    def strip_width(self) -> float:
        return getattr(self.result.tallies, self.plane_tally).width

    def profile(self, order: str = "all", side: str = "reflect") -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(x, Rd or Tt, standard error) of the plane-of-incidence profile for ``order`` on ``side``."""
        return self.result.plane_profile(order, tally=self.plane_tally, side=side)

    def heavy_tail(self, order: str = "all", side: str = "reflect") -> np.ndarray:
        """Bins flagged as heavy-tailed (:func:`montecarlo.precision.heavy_tail`) for ``order``."""
        return self.result.heavy_tail(self.plane_tally, order, side)

    @property
    def rd(self) -> np.ndarray:
        return self.profile()[1]

    @property
    def rd_stderr(self) -> np.ndarray:
        return self.profile()[2]

    @property
    def total(self) -> float:
        return self.result.total()[0]

    @property
    def total_stderr(self) -> float:
        return self.result.total()[1]

    def target_record(self) -> dict | None:
        """The run's record against its target (``stats["target"]``; the store holds the run's
        target inputs equal to the scene's), with ``below``: what is not met (the bins, the total,
        the flags); None for a fixed photon budget."""
        tg = self.result.stats.get("target")
        if not tg:
            return None
        tg = dict(tg)
        below = []
        reached, err = tg.get("error_reached"), tg["error"]
        if reached is None or reached > err:
            below.append("bins")
        if tg.get("total_error") is not None:
            tr = tg.get("total_reached")
            if tr is None or tr > tg["total_error"]:
                below.append("total")
        if tg.get("max_flagged") is not None:
            if tg["bins_flagged"] > flags_allowed(tg["max_flagged"], tg["bins_counted"]):
                below.append("flags")
        tg["below"] = below
        return tg


def _variance_matches(sc: Scene, res: Result) -> bool:
    """Whether the stored run's variance record is the one the scene's run makes now
    (:func:`montecarlo.variance.record_matches`: its windows compared by value with the run's
    stored first-round window, so that a reference stays current on a machine whose ``exp``
    differs in the last bit)."""
    rec = res.options.get("variance")
    window = None if rec is None else _variance.first_stored_window(res.stats, res.arrays, rec.get("windows"))
    return _variance.record_matches(sc.variance, sc.medium, sc.tally_spec(), sc.theta_i, rec, window, sc.geometry)


def _check_matches(sc: Scene, res: Result, path: Path) -> None:
    target = sc.target()
    want = {"medium": sc.medium.as_dict(), "theta_i": sc.theta_i, "seed": sc.seed, "geometry": sc.geometry.to_dict(),
            "tallies": sc.tally_spec().to_dict(), "batches": sc.batches,
            "target": None if target is None else target.inputs(),
            "variance": True}
    have = {"medium": res.medium.as_dict(), "theta_i": res.theta_i, "seed": res.seed,
            "geometry": res.geometry.to_dict(), "tallies": res.tallies.to_dict(), "batches": res.options.get("batches"),
            "target": res.options.get("target"), "variance": _variance_matches(sc, res)}
    if target is None or sc.photons is not None:
        want["photons"], have["photons"] = sc.photons, res.photons_requested
    diff = [k for k in want if want[k] != have[k]]
    if diff:
        raise ValueError(f"{path}: stored reference does not match scene {sc.name!r} of the catalogue "
                         f"({', '.join(diff)} differ); regenerate it with 'make references'")
    if res.partial:
        raise ValueError(f"{path}: stored reference of {sc.name!r} is partial (interrupted); regenerate it")


def load(name: str, data_dir: Path | str = DATA_DIR) -> Reference:
    """The stored reference of scene ``name``; ``ValueError`` if missing, corrupt or out of date."""
    sc = scene(name)
    path = reference_path(name, data_dir)
    if not path.exists():
        raise ValueError(f"no stored reference for scene {name!r} ({path}); run 'make references'")
    res = Result.load(path)
    _check_matches(sc, res, path)
    return Reference(sc, res)


def stored(data_dir: Path | str = DATA_DIR, geometry: str = "all") -> list[str]:
    """Scenes (of ``geometry``: :data:`profiles.catalogue.GEOMETRIES`) whose reference is stored and
    matches the catalogue."""
    out = []
    for name in scene_names(geometry=geometry):
        try:
            load(name, data_dir)
        except ValueError:
            continue
        out.append(name)
    return out


def trace_scene(sc: Scene, threads: int | None = None, progress: bool = True, client=None,
                photons: int | None = None) -> Result:
    """Trace a scene (a catalogue entry or one made for a medium) with its tallies, target and
    estimator, on local threads or on the dask cluster of ``client``; with ``photons``, a fixed
    budget of that many photons instead of the scene's target or photon count (a quick run).

    The one path from a scene to :func:`montecarlo.simulate`."""
    opts = sc.simulate_options()
    if photons is not None:
        opts["target"] = None
    return simulate(sc.medium, sc.theta_i, sc.photons if photons is None else photons, sc.seed,
                    tallies=sc.tally_spec(), threads=threads, progress=progress, client=client, **opts)


def regenerate(names: list[str] | None = None, data_dir: Path | str = DATA_DIR, force: bool = False,
               threads: int | None = None, progress: bool = True, log=print, client=None) -> list[str]:
    """Trace and store the references of ``names`` (default: every scene). Resumable: a scene whose
    stored reference already matches the catalogue is kept unless ``force``. Returns the names traced."""
    names = scene_names() if names is None else list(names)
    done = []
    for i, name in enumerate(names, 1):
        sc = scene(name)
        path = reference_path(name, data_dir)
        if not force and path.exists():
            try:
                load(name, data_dir)
                log(f"[{i}/{len(names)}] {name}: stored reference is up to date, kept")
                continue
            except ValueError as exc:
                log(f"[{i}/{len(names)}] {name}: {exc}; tracing again")
        t0 = time.perf_counter()
        res = trace_scene(sc, threads=threads, progress=progress, client=client)
        if res.partial:
            log(f"[{i}/{len(names)}] {name}: interrupted; nothing stored for it")
            raise KeyboardInterrupt
        res.with_compact_windows(sc.variance).save(path)
        t, e = res.total()
        log(f"[{i}/{len(names)}] {name}: Rd = {t:.5f} ± {e:.5f}, {res.photons:,d} photons, "
            f"{time.perf_counter() - t0:.1f} s" + (f"; {res.target_line().strip()}" if sc.target() else ""))
        done.append(name)
    return done
