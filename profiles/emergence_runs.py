"""Stored angular runs of the stability grid: exit direction by exit position on every map scene
(issue 31, part 3; docs/emergence.md).

Each cell (α', θi, η) of the stability maps is a catalogue scene ``map-ap<α'>-t<θi>-eta<η>``
(g = 0, σt' = 1). Its angular run traces the scene's medium and beam with the
:class:`montecarlo.DirectionByPosition` tally on the scene's own plane-of-incidence bins (the
x bins and the strip of its stored reference, out to |x| = 8 mean free paths: like with like, so a
model's bin averages on the reference are its exitance on these bins), :data:`N_MU` bins of
μo = cos θo and :data:`N_PHI` of φo. The weight windows are the dipole adjoint's
(:class:`montecarlo.AdjointWindows`, ``variance="adjoint"``), steered by a plane strip tally on
the same bins: they change variances only (tests/profiles/test_emergence_runs.py holds the
tally under them against the analog one bin by bin, and the stored single order against exact
single scattering). With them the far bins' figure of merit was 7-10x the analog tally's at
α' = 0.99, θi = 45°, η = 1.3, and a few hundred times at α' = 0.5.

A run's **definition** (:func:`definition`: the scene, its medium and θi, the bins, the photons,
the seed, the batches, the technique) is what makes its numbers; the stored file keeps it, with
a checksum of every array and a record of the run (runtime, threads, code version, the energy
balance's total, the windows' digest). :func:`load` refuses a file whose definition is not the
current one, whose arrays do not match their checksums, or whose values are not finite: a stale
or corrupt run is an error, never silently traced again.

One file per cell, ``profiles/data/emergence/<scene>.npz``, float32 (the values, their standard
errors and heavy-tail flags of the ``all`` and ``single`` order views; the manifest as JSON
bytes under ``__manifest__``), written atomically. ``python -m profiles.emergence_runs`` traces
the cells that are missing or stale (resumable: an up-to-date cell is kept), with a line per cell.

Photons per cell (:data:`PHOTONS`) are set by reduced albedo so that each cell costs about the
same, :data:`CPU_SECONDS` CPU seconds at η = 1.3 and normal incidence (the dearest θi and η),
from the measured cost per photon with the windows (:data:`COST_US`, one thread).

Examples
--------
>>> d = definition("map-ap0p9-t45-eta1p3")
>>> d["x"], d["width"], d["n_mu"], d["n_phi"], d["variance"]
([-8.25, 8.25, 33], 0.5, 5, 6, 'adjoint')
>>> len(cells()), cells()[0]
(84, 'map-ap0p1-t0-eta1')
"""

from __future__ import annotations

import argparse
import sys
import time
import zlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from bssrdf_ref.storage import read_defined_run, save_defined_run

from .catalogue import scene, scene_names
from .store import DATA_DIR

__all__ = ["EMERGENCE_DIR", "FORMAT", "N_MU", "N_PHI", "BATCHES", "VARIANCE", "PHOTONS", "COST_US", "CPU_SECONDS",
           "VIEWS", "cells", "definition", "run_path", "tally_spec", "trace", "save", "load", "AngularRun",
           "stored_cells", "regenerate", "main"]

EMERGENCE_DIR = DATA_DIR / "emergence"
FORMAT = "bssrdf-ref-emergence/1"
#: exit cosine bins (uniform in μo over [0, 1])
N_MU = 5
#: azimuth bins (uniform in φo over [-π, π); even, so that the mirror y -> -y folds bin j onto n - 1 - j)
N_PHI = 6
BATCHES = 64
#: the variance technique (montecarlo.variance): the dipole adjoint's FW-CADIS windows
VARIANCE = "adjoint"
#: the order views kept
VIEWS = ("all", "single")
#: measured µs per photon with the windows, one thread, η = 1.3, θi = 0 (the dearest; θi = 85° costs
#: the same at η = 1.3, 40-60% at η = 1), on the reduced albedo's tag
COST_US = {"0p1": 0.14, "0p3": 0.30, "0p5": 0.44, "0p7": 0.58, "0p9": 0.89, "0p95": 1.12, "0p99": 2.03}
#: the CPU seconds a cell is given at the dearest θi and η
CPU_SECONDS = 24.0
#: photons per cell, by the reduced albedo's tag: CPU_SECONDS / COST_US, rounded to a million
PHOTONS = {a: int(round(CPU_SECONDS / c)) * 1_000_000 for a, c in COST_US.items()}


def cells() -> list[str]:
    """The stability grid's cells: the catalogue's map scenes, in catalogue order."""
    return [n for n in scene_names() if n.startswith("map-")]


def _albedo_tag(name: str) -> str:
    return name.split("-")[1][2:]


def definition(name: str, scale: float = 1.0) -> dict:
    """Everything that makes cell ``name``'s numbers (``scale`` multiplies the photons, for quick
    runs into another directory). ``ValueError`` for a name that is not a map scene."""
    if name not in cells():
        raise ValueError(f"emergence cell must be a map scene of the catalogue (map-ap<a>-t<theta>-eta<e>); got {name!r}")
    if not (np.isfinite(scale) and scale > 0):
        raise ValueError(f"scale must be finite and > 0; got {scale!r}")
    sc = scene(name)
    spec = sc.tally_spec()
    plane = getattr(spec, spec.plane_tally())
    photons = max(int(round(PHOTONS[_albedo_tag(name)] * scale)), BATCHES)
    return {"format": FORMAT, "scene": name, "medium": sc.medium.as_dict(), "theta_i": float(sc.theta_i),
            "x": [float(plane.x.start), float(plane.x.stop), int(plane.x.n)], "width": float(plane.width),
            "n_mu": N_MU, "n_phi": N_PHI, "photons": photons, "seed": zlib.crc32(name.encode()),
            "batches": BATCHES, "variance": VARIANCE}


def run_path(name: str, data_dir=EMERGENCE_DIR) -> Path:
    """Where cell ``name``'s run is stored."""
    return Path(data_dir) / f"{name}.npz"


def tally_spec(d: dict):
    """The tallies of a definition: the direction-by-position tally, and the plane strip on the same
    bins that the adjoint windows are built for."""
    from montecarlo import DirectionByPosition, PlaneStrip, TallySpec

    x = tuple(d["x"])
    return TallySpec(direction_by_position=DirectionByPosition(x=x, width=d["width"], n_mu=d["n_mu"], n_phi=d["n_phi"]),
                     plane_strip=PlaneStrip(x, width=d["width"]))


def trace(d: dict, threads: int | None = None, progress: bool = False):
    """Trace a definition (:func:`definition`): the :class:`montecarlo.Result`."""
    from bssrdf_ref import Medium
    from montecarlo import simulate

    return simulate(Medium(**d["medium"]), d["theta_i"], d["photons"], d["seed"], tallies=tally_spec(d),
                    threads=threads, progress=progress, batches=d["batches"], variance=d["variance"])


def _arrays(res) -> dict:
    """The stored arrays of a run: per view the values, standard errors (float32) and flags."""
    out = {}
    for view in VIEWS:
        a = res.angles(view)
        out[f"{view}/value"] = a.value.astype(np.float32)
        out[f"{view}/stderr"] = a.stderr.astype(np.float32)
        out[f"{view}/heavy_tail"] = np.asarray(a.heavy_tail, dtype=bool)
    a = res.angles("all")
    out["x_edges"], out["mu_edges"], out["phi_edges"] = (np.asarray(a.position_edges, dtype=np.float64),
                                                         np.asarray(a.mu_edges, dtype=np.float64),
                                                         np.asarray(a.phi_edges, dtype=np.float64))
    return out


def _record(res, cpu_seconds: float) -> dict:
    """What the run did: photons, runtime, CPU time, threads, tracks, code version, total, flags."""
    s = res.stats
    wins = s.get("windows") or []
    return {"photons": res.photons, "runtime_s": s["runtime_s"], "cpu_s": cpu_seconds, "threads": s["threads"],
            "tracks": s.get("tracks"), "events_per_s": s["events_per_s"], "version": res.version,
            "kernel_hash": res.kernel_hash, "total": list(res.total()),
            "windows_digest": [w.get("digest") for w in wins if isinstance(w, dict)],
            "flagged": {v: int(np.count_nonzero(res.angles(v).heavy_tail)) for v in VIEWS}}


def save(d: dict, res, path, cpu_seconds: float = float("nan")) -> Path:
    """Store the run ``res`` of definition ``d`` at ``path`` (atomically); refuse a partial run."""
    if res.partial:
        raise ValueError(f"{d['scene']}: the run was interrupted; a partial run is not stored")
    return save_defined_run(path, d, _arrays(res), _record(res, cpu_seconds))


@dataclass(frozen=True)
class AngularRun:
    """One stored cell: its definition, the run's record and the arrays (float64 on load).

    ``angles(view)`` gives the view (``"all"``, ``"single"``) as a :class:`montecarlo.ExitAngles`.
    """

    definition: dict
    record: dict
    arrays: dict

    @property
    def name(self) -> str:
        return self.definition["scene"]

    @property
    def theta_i(self) -> float:
        return self.definition["theta_i"]

    @property
    def eta(self) -> float:
        return self.definition["medium"]["eta"]

    def angles(self, view: str = "all"):
        from montecarlo import ExitAngles

        if view not in VIEWS:
            raise ValueError(f"view must be one of {', '.join(VIEWS)}; got {view!r}")
        a = self.arrays
        return ExitAngles(position="x", position_edges=a["x_edges"], width=self.definition["width"],
                          mu_edges=a["mu_edges"], phi_edges=a["phi_edges"], value=a[f"{view}/value"],
                          stderr=a[f"{view}/stderr"], heavy_tail=a[f"{view}/heavy_tail"])


def _check_values(arrays: dict, d: dict, path) -> None:
    """Shapes as the definition says, values and errors finite and >= 0: ``ValueError`` naming the array."""
    n = d["x"][2]
    shape = (n, d["n_mu"], d["n_phi"])
    for view in VIEWS:
        for part in ("value", "stderr", "heavy_tail"):
            a = arrays.get(f"{view}/{part}")
            if a is None or a.shape != shape:
                raise ValueError(f"{path}: {view}/{part} must have shape {shape}")
            if part != "heavy_tail" and not (np.all(np.isfinite(a)) and np.all(a >= 0)):
                raise ValueError(f"{path}: {view}/{part} has non-finite or negative values")
    t = tally_spec(d).direction_by_position
    want = {"x_edges": t.positions.edges, "mu_edges": t.mu_edges, "phi_edges": t.phi_edges}
    for k, v in want.items():
        if arrays.get(k) is None or arrays[k].shape != v.shape or not np.allclose(arrays[k], v, rtol=0, atol=1e-12):
            raise ValueError(f"{path}: {k} are not the bins of the definition")


def load(name: str, data_dir=EMERGENCE_DIR, scale: float = 1.0) -> AngularRun:
    """The stored run of cell ``name``; ``ValueError`` when it is missing, corrupt, not finite, or
    made from another definition than :func:`definition` (``name``, ``scale``) gives now."""
    want = definition(name, scale)
    path = run_path(name, data_dir)
    arrays, man = read_defined_run(path, want, f"emergence run for {name}", "run python -m profiles.emergence_runs")
    _check_values(arrays, want, path)
    out = {k: (v.astype(np.float64) if v.dtype == np.float32 else v) for k, v in arrays.items()}
    return AngularRun(definition=want, record=man["record"], arrays=out)


def stored_cells(data_dir=EMERGENCE_DIR) -> dict:
    """{cell: AngularRun or the one-line reason it is not usable} over the whole grid."""
    out = {}
    for n in cells():
        try:
            out[n] = load(n, data_dir)
        except ValueError as exc:
            out[n] = str(exc)
    return out


def regenerate(names=None, data_dir=EMERGENCE_DIR, force: bool = False, threads: int | None = None,
               scale: float = 1.0, log=print) -> list[str]:
    """Trace and store the cells ``names`` (default: the grid) that are missing or stale (all with
    ``force``); resumable. Returns the names traced."""
    names = cells() if names is None else list(names)
    for n in names:
        definition(n, scale)  # ValueError for an unknown cell before any tracing
    done, t_all = [], time.perf_counter()
    for i, n in enumerate(names, 1):
        path = run_path(n, data_dir)
        if not force and path.exists():
            try:
                load(n, data_dir, scale)
                log(f"[{i}/{len(names)}] {n}: up to date, kept")
                continue
            except ValueError as exc:
                log(f"[{i}/{len(names)}] {n}: {exc}; tracing again")
        d = definition(n, scale)
        c0, t0 = time.process_time(), time.perf_counter()
        res = trace(d, threads=threads)
        cpu = time.process_time() - c0
        if res.partial:
            log(f"[{i}/{len(names)}] {n}: interrupted; nothing stored for it")
            raise KeyboardInterrupt
        save(d, res, path, cpu)
        done.append(n)
        flagged = int(np.count_nonzero(res.angles("all").heavy_tail))
        log(f"[{i}/{len(names)}] {n}: {res.photons:,d} photons in {time.perf_counter() - t0:.1f} s "
            f"({cpu:.0f} CPU s), {flagged} bins flagged; {time.perf_counter() - t_all:.0f} s so far")
    return done


def main(argv=None) -> int:
    """``python -m profiles.emergence_runs``: trace the missing or stale cells (or ``--check`` them)."""
    ap = argparse.ArgumentParser(prog="python -m profiles.emergence_runs", description=__doc__.split("\n\n")[0],
                                 epilog="example: python -m profiles.emergence_runs --only map-ap0p9-t45-eta1p3")
    ap.add_argument("--only", nargs="+", metavar="CELL", help="these map scenes only")
    ap.add_argument("--force", action="store_true", help="trace again even where the stored run is up to date")
    ap.add_argument("--threads", type=int, help="numba threads (default: all)")
    ap.add_argument("--dir", default=str(EMERGENCE_DIR), help="where the runs are stored")
    ap.add_argument("--scale", type=float, default=1.0, help="photons times this (quick runs into another --dir)")
    ap.add_argument("--check", action="store_true", help="trace nothing; list the cells not up to date, exit 1 if any")
    args = ap.parse_args(argv)
    try:
        if args.scale != 1.0 and Path(args.dir).resolve() == EMERGENCE_DIR.resolve():
            raise ValueError("--scale is for quick runs into another --dir; the store holds full runs only")
        if args.check:
            names = args.only or cells()
            for n in names:
                definition(n, args.scale)
            bad = {}
            for n in names:
                try:
                    load(n, args.dir, args.scale)
                except ValueError as exc:
                    bad[n] = str(exc)
            for n, why in bad.items():
                print(f"{n}: {why}")
            print(f"{len(names) - len(bad)} of {len(names)} cells up to date")
            return 1 if bad else 0
        regenerate(args.only, args.dir, force=args.force, threads=args.threads, scale=args.scale)
    except ValueError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
