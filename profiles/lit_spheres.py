"""Stored traces of the lit sphere (issue 28, deliverable 6): a sphere of white grapefruit juice
under a distant light that covers its whole disk, the reference of docs/lit-sphere.md.

The scene (:class:`bssrdf_ref.geometry.Sphere` with ``light="distant"``): the light travels -z
with unit irradiance across it; the point P facing it is the chart's centre, and a point at polar
angle γ < π/2 from P is lit at incidence θi = γ. By symmetry the exitance depends on γ alone, so
each run tallies annuli of the chart in arc length ρ = Rγ over the whole sphere (0 to πR,
:data:`BINS` of them). A photon carries the power πR²/N, so a bin's value (escaped weight per
photon per unit area of the sphere) times πR² is the bin average of the exitance M(γ) per unit
area of the sphere per unit irradiance; the specular reflection is excluded, and the light that
crosses unscattered is a total of its own (``unscattered``), never a bin (DESIGN §1).

The material: white grapefruit juice, Narasimhan et al. 2006's raw values
(:mod:`bssrdf_ref.materials`, η = 1.33, the Henyey-Greenstein g of its table traced as it is),
whose bunny is the first figure of Frisvad, Hachisuka and Kjeldsen's technical report. The bunny's
size is not published; :data:`RADII` are two sphere sizes in the material's length unit (mm),
R σt' from 1.7 to 10.7 over the channels. One run per (radius, channel), analog (the lit sphere
refuses the tracer's variance techniques: their importance is about one entry point).

A run's **definition** (:func:`definition`) is what makes its numbers; the file keeps it with a
checksum of every array and the run's record (:func:`bssrdf_ref.storage.save_defined_run`), and
:func:`load` refuses a stale, corrupt or non-finite one. ``python -m profiles.lit_spheres`` traces
the runs that are missing or stale.

Examples
--------
>>> d = definition(10.0, "g")
>>> d["radius"], d["bins"], d["medium"]["eta"]
(10.0, 45, 1.33)
>>> [run_name(r, c) for r, c in runs()][:2]
['lit-wgj-r10-r', 'lit-wgj-r10-g']
"""

from __future__ import annotations

import argparse
import math
import sys
import time
import zlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from bssrdf_ref.materials import CHANNELS, material_parameters
from bssrdf_ref.storage import read_defined_run, save_defined_run

from .store import DATA_DIR

__all__ = ["LIT_DIR", "FORMAT", "MATERIAL", "RADII", "BINS", "BATCHES", "PHOTONS", "runs", "run_name", "definition",
           "tally_spec", "trace", "save", "load", "LitSphereRun", "regenerate", "main"]

LIT_DIR = DATA_DIR / "lit-sphere"
FORMAT = "bssrdf-ref-lit-sphere/1"
MATERIAL = "white-grapefruit-juice"
#: sphere radii in the material's length unit (mm)
RADII = (10.0, 40.0)
#: annuli of the chart over the whole sphere (4° each)
BINS = 45
BATCHES = 64
#: photons per run, by radius
PHOTONS = {10.0: 16_000_000, 40.0: 32_000_000}


def runs() -> list[tuple[float, str]]:
    """Every (radius, channel) of the study, radius first."""
    return [(r, c) for r in RADII for c in CHANNELS]


def run_name(radius: float, channel: str) -> str:
    return f"lit-wgj-r{radius:g}-{channel}"


def definition(radius: float, channel: str, scale: float = 1.0) -> dict:
    """Everything that makes run (``radius``, ``channel``)'s numbers (``scale`` multiplies the
    photons, for quick runs into another directory); ``ValueError`` for a run not in :func:`runs`."""
    if (radius, channel) not in runs():
        raise ValueError(f"lit-sphere run must be one of radius {', '.join(f'{r:g}' for r in RADII)} and channel "
                         f"{', '.join(CHANNELS)}; got {radius!r}, {channel!r}")
    if not (np.isfinite(scale) and scale > 0):
        raise ValueError(f"scale must be finite and > 0; got {scale!r}")
    name = run_name(radius, channel)
    return {"format": FORMAT, "name": name, "material": MATERIAL, "channel": channel,
            "medium": material_parameters(MATERIAL, channel), "radius": float(radius), "bins": BINS,
            "photons": max(int(round(PHOTONS[radius] * scale)), BATCHES), "seed": zlib.crc32(name.encode()),
            "batches": BATCHES}


def _sphere(d: dict):
    from bssrdf_ref.geometry import Sphere

    return Sphere(d["radius"], light="distant")


def tally_spec(d: dict):
    """The annuli over the whole sphere, in arc length."""
    from montecarlo import Radial, TallySpec

    return TallySpec(radial=Radial((0.0, math.pi * d["radius"], d["bins"])))


def trace(d: dict, threads: int | None = None, progress: bool = False):
    """Trace a definition: the :class:`montecarlo.Result`."""
    from bssrdf_ref import Medium
    from montecarlo import simulate

    return simulate(Medium(**d["medium"]), 0.0, d["photons"], d["seed"], tallies=tally_spec(d), threads=threads,
                    progress=progress, batches=d["batches"], geometry=_sphere(d))


def _arrays(res, d: dict) -> dict:
    """Per order view (all, single) the exitance per unit irradiance and its standard error."""
    power = math.pi * d["radius"] ** 2
    out = {"edges": np.asarray(res.tallies.radial.r.edges, dtype=np.float64)}
    for view in ("all", "single"):
        v, se = res.value("radial", view)
        out[f"{view}/value"] = np.asarray(v, dtype=np.float64) * power
        out[f"{view}/stderr"] = np.asarray(se, dtype=np.float64) * power
        out[f"{view}/heavy_tail"] = np.asarray(res.heavy_tail("radial", view), dtype=bool)
    return out


def _record(res, cpu_seconds: float) -> dict:
    s = res.stats
    return {"photons": res.photons, "runtime_s": s["runtime_s"], "cpu_s": cpu_seconds, "threads": s["threads"],
            "events_per_s": s["events_per_s"], "version": res.version, "kernel_hash": res.kernel_hash,
            "energy": {k: list(v) for k, v in res.energy().items()}}


def save(d: dict, res, path, cpu_seconds: float = float("nan")) -> Path:
    """Store the run ``res`` of definition ``d`` at ``path``; refuse a partial run."""
    if res.partial:
        raise ValueError(f"{d['name']}: the run was interrupted; a partial run is not stored")
    return save_defined_run(path, d, _arrays(res, d), _record(res, cpu_seconds))


@dataclass(frozen=True)
class LitSphereRun:
    """One stored run: its definition, record and arrays (edges in arc length; ``value`` and
    ``stderr`` per view, the exitance per unit area of the sphere per unit irradiance)."""

    definition: dict
    record: dict
    arrays: dict

    @property
    def radius(self) -> float:
        return self.definition["radius"]

    @property
    def edges(self) -> np.ndarray:
        return self.arrays["edges"]

    def exitance(self, view: str = "all") -> tuple[np.ndarray, np.ndarray]:
        """(bin averages of M, their standard errors) of order view ``view`` (all, single)."""
        if view not in ("all", "single"):
            raise ValueError(f"view must be all or single; got {view!r}")
        return self.arrays[f"{view}/value"], self.arrays[f"{view}/stderr"]


def run_path(radius: float, channel: str, data_dir=LIT_DIR) -> Path:
    return Path(data_dir) / f"{run_name(radius, channel)}.npz"


def load(radius: float, channel: str, data_dir=LIT_DIR, scale: float = 1.0) -> LitSphereRun:
    """The stored run; ``ValueError`` when missing, corrupt, non-finite or stale."""
    want = definition(radius, channel, scale)
    path = run_path(radius, channel, data_dir)
    arrays, man = read_defined_run(path, want, f"lit-sphere run {want['name']}", "run python -m profiles.lit_spheres")
    n = want["bins"]
    for view in ("all", "single"):
        for part in ("value", "stderr"):
            a = arrays.get(f"{view}/{part}")
            if a is None or a.shape != (n,) or not (np.all(np.isfinite(a)) and np.all(a >= 0)):
                raise ValueError(f"{path}: {view}/{part} must be {n} finite values >= 0")
    return LitSphereRun(definition=want, record=man["record"], arrays=arrays)


def regenerate(which=None, data_dir=LIT_DIR, force: bool = False, threads: int | None = None, scale: float = 1.0,
               log=print) -> list[str]:
    """Trace and store the runs ``which`` (default all) that are missing or stale; resumable."""
    which = runs() if which is None else list(which)
    for r, c in which:
        definition(r, c, scale)
    done, t_all = [], time.perf_counter()
    for i, (r, c) in enumerate(which, 1):
        name, path = run_name(r, c), run_path(r, c, data_dir)
        if not force and path.exists():
            try:
                load(r, c, data_dir, scale)
                log(f"[{i}/{len(which)}] {name}: up to date, kept")
                continue
            except ValueError as exc:
                log(f"[{i}/{len(which)}] {name}: {exc}; tracing again")
        d = definition(r, c, scale)
        c0, t0 = time.process_time(), time.perf_counter()
        res = trace(d, threads=threads, progress=True)
        if res.partial:
            log(f"[{i}/{len(which)}] {name}: interrupted; nothing stored for it")
            raise KeyboardInterrupt
        save(d, res, path, time.process_time() - c0)
        done.append(name)
        v, se = res.value("radial")
        worst = float(np.max(se[v > 0] / v[v > 0]))
        log(f"[{i}/{len(which)}] {name}: {res.photons:,d} photons in {time.perf_counter() - t0:.1f} s, worst bin "
            f"{100 * worst:.1f}%; {time.perf_counter() - t_all:.0f} s so far")
    return done


def main(argv=None) -> int:
    """``python -m profiles.lit_spheres``: trace the missing or stale runs (or ``--check`` them)."""
    ap = argparse.ArgumentParser(prog="python -m profiles.lit_spheres", description=__doc__.split("\n\n")[0])
    ap.add_argument("--force", action="store_true", help="trace again even where the stored run is up to date")
    ap.add_argument("--threads", type=int, help="numba threads (default: all)")
    ap.add_argument("--dir", default=str(LIT_DIR), help="where the runs are stored")
    ap.add_argument("--scale", type=float, default=1.0, help="photons times this (quick runs into another --dir)")
    ap.add_argument("--check", action="store_true", help="trace nothing; list the runs not up to date, exit 1 if any")
    args = ap.parse_args(argv)
    if args.check:
        stale = []
        for r, c in runs():
            try:
                load(r, c, args.dir, args.scale)
            except ValueError as exc:
                stale.append(str(exc))
        print("\n".join(stale) or "every lit-sphere run is up to date")
        return 1 if stale else 0
    try:
        regenerate(data_dir=args.dir, force=args.force, threads=args.threads, scale=args.scale)
    except KeyboardInterrupt:
        print("stopped; the runs stored so far are kept", file=sys.stderr)
        return 130
    return 0


if __name__ == "__main__":
    sys.exit(main())
