"""Bit-identity of the tracer across a reshaping of its code (issue 15, "Shape").

Runs a fixed set of small runs (several scenes and estimator options: lateral splitting on and
off, next-event and strip plane tallies, the per-bin and mixture methods, implicit capture and
Fresnel splitting, a target run in several rounds, catalogue scenes through
``profiles.trace_scene``, 1 and 2 threads) and either saves every tally array with the run's
photons, rounds, tracks and scatterings (``--save DIR``), or compares a fresh run of the code as
it is now with the saved files, bit for bit (``--check DIR``). Run ``--save`` with the code
before the change and ``--check`` after it; the same seed and options must give identical bytes.
Arrays and record entries the saved run lacks (data kept beside the tallies since, such as the
per-batch sums) are counted as added, not as differences; the heavy-tail flags (a test applied
to the tallies, ``<tally>/<view>/heavy_tail`` and the target record's ``bins_flagged`` and
``error_unflagged``) are compared and their changes printed apart, not counted as differences.

    .venv/bin/python benchmarks/reshape_identity.py --save /tmp/before
    .venv/bin/python benchmarks/reshape_identity.py --check /tmp/before

The script speaks both the old keyword (``splitting=True``) and the new one
(``variance=...``), whichever :func:`montecarlo.simulate` accepts.
"""

from __future__ import annotations

import argparse
import inspect
import json
import os
import sys
from dataclasses import replace
from pathlib import Path

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

import numpy as np  # noqa: E402

from bssrdf_ref import Medium  # noqa: E402
from montecarlo import DirectionHist, Map2D, PlaneNEE, PlaneSector, PlaneStrip, Radial, TallySpec, Target, \
    simulate  # noqa: E402

X = (-8.25, 8.25, 33)


def _split_kw(on: bool) -> dict:
    """The keyword that turns today's lateral splitting on, in the API of the code under test."""
    params = inspect.signature(simulate).parameters
    if "variance" in params:
        from montecarlo.variance import Splitting

        return {"variance": Splitting() if on else None}
    return {"splitting": True if on else None}


def _cases():
    m1 = Medium(1.0, 0.01)
    m2 = Medium(1.0, 0.1, g=0.5, eta=1.4)
    m3 = Medium(1.0, 1.0)
    m4 = Medium(10.0, 0.1, g=0.9, eta=1.3)
    full = TallySpec(map2d=Map2D((-4, 4, 8), (-4, 4, 8)), radial=Radial((0, 8, 16)), plane_strip=PlaneStrip(X),
                     plane_sector=PlaneSector(X), plane_nee=PlaneNEE(X), direction=DirectionHist(6, 2), orders=3)
    yield "default-nosplit-t2", lambda: simulate(m1, 0.0, 6400, 1, progress=False, threads=2, **_split_kw(False))
    for th in (1, 2):
        yield f"default-split-t{th}", lambda th=th: simulate(m1, 0.0, 6400, 1, progress=False, threads=th,
                                                            **_split_kw(True))
    yield "full-split-implicit", lambda: simulate(m2, 30.0, 6400, 2, tallies=full, progress=False, threads=2,
                                                  absorption="implicit", boundary="split", **_split_kw(True))
    yield "full-nosplit", lambda: simulate(m2, 30.0, 6400, 2, tallies=full, progress=False, threads=1,
                                           **_split_kw(False))
    for th in (1, 2):
        yield f"perbin-split-t{th}", lambda th=th: simulate(
            m3, 45.0, 3200, 3, tallies=TallySpec(plane_nee=PlaneNEE(X, method="per-bin")), progress=False,
            threads=th, **_split_kw(True))
    yield "strip-split-aniso", lambda: simulate(m4, 0.0, 3200, 4, tallies=TallySpec(plane_strip=PlaneStrip(X)),
                                                progress=False, threads=2, batches=32, **_split_kw(True))
    tgt = Target(0.25, r_min=0.5, r_max=6.0, max_photons=400_000)
    for th in (1, 2):
        yield f"target-split-t{th}", lambda th=th: simulate(
            m2, 45.0, None, 5, tallies=TallySpec(plane_nee=PlaneNEE(X)), progress=False, threads=th, target=tgt,
            batches=32, **_split_kw(True))
    yield "target-nosplit", lambda: simulate(m1, 0.0, 3200, 6, tallies=TallySpec(plane_strip=PlaneStrip(X)),
                                             progress=False, threads=2, target=Target(0.3, r_max=4.0,
                                                                                      max_photons=200_000),
                                             **_split_kw(False))
    # every technique of the registry, with every tally and the other estimator choices
    for tech in ("adjoint", "pilot", "dwivedi"):
        yield f"full-{tech}-implicit", lambda tech=tech: simulate(m2, 30.0, 12800, 7, tallies=full, progress=False,
                                                                threads=2, absorption="implicit", boundary="split",
                                                                variance=tech)
        yield f"nee-{tech}-t60", lambda tech=tech: simulate(m1, 60.0, 12800, 8, progress=False, threads=2,
                                                          variance=tech)
    for name, photons in (("paper-sa1-t45-eta1", 6400), ("jensen-ketchup-g-t0", 6400)):
        yield f"scene-{name}", lambda name=name, photons=photons: _scene_run(name, photons, None)
    yield "scene-target-paper-sa0p1-t45-eta1", lambda: _scene_run("paper-sa0p1-t45-eta1", None, 0.3)
    # the sphere under the pencil beam, analog and with its splitting (skipped by code before spheres)
    try:
        from bssrdf_ref.geometry import Sphere
    except ImportError:
        return
    yield "sphere-r4-t45", lambda: simulate(m2, 45.0, 6400, 9, geometry=Sphere(4.0), progress=False, threads=2)
    yield "sphere-r16-split", lambda: simulate(m1, 0.0, 3200, 10, geometry=Sphere(16.0), progress=False, threads=2,
                                               variance="splitting")


def _scene_run(name, photons, error):
    """A catalogue scene through the one scene-to-run path, made small: a fixed photon count, or
    a loose target of ``error`` (time limit off, so the rounds are decided by the numbers alone)."""
    import profiles

    sc = profiles.scene(name)
    if error is None:
        sc = replace(sc, photons=photons, target_spec=(), time_limit=None)
    else:
        spec = dict(sc.target_spec)
        spec["error"] = error
        sc = replace(sc, photons=None, target_spec=tuple(sorted(spec.items())), time_limit=None)
    return profiles.trace_scene(sc, threads=2, progress=False)


def _record(res) -> tuple[dict, dict]:
    s = res.stats
    meta = {"photons": res.photons, "rounds": s["rounds"], "tracks": s["tracks"], "scatterings": s["scatterings"],
            "boundary_hits": s["boundary_hits"], "photons_per_batch": s["photons_per_batch"],
            "target": {k: v for k, v in (s.get("target") or {}).items() if k != "time_limit"}}
    # the tallies; the window arrays a run file now keeps (windows/<i>/...) are the run's record,
    # not a tally, and runs saved before they were kept have none
    return {k: np.asarray(v) for k, v in res.arrays.items() if not k.startswith("windows/")}, meta


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    g = ap.add_mutually_exclusive_group(required=True)
    g.add_argument("--save", metavar="DIR")
    g.add_argument("--check", metavar="DIR")
    ap.add_argument("--only", nargs="+", metavar="CASE")
    args = ap.parse_args(argv)
    out = Path(args.save or args.check)
    out.mkdir(parents=True, exist_ok=True)
    bad = 0
    for name, run in _cases():
        if args.only and name not in args.only:
            continue
        arrays, meta = _record(run())
        if args.save:
            np.savez(out / f"{name}.npz", **arrays)
            (out / f"{name}.json").write_text(json.dumps(meta, sort_keys=True))
            print(f"saved {name}: {meta['photons']} photons, {len(meta['rounds'])} round(s), {len(arrays)} arrays")
            continue
        with np.load(out / f"{name}.npz") as z:
            old = {k: z[k] for k in z.files}
        old_meta = json.loads((out / f"{name}.json").read_text())
        # arrays and record entries that the baseline lacks are additions (new data kept beside
        # the tallies, e.g. per-batch sums); every one the baseline has must be the same bytes
        # the heavy-tail flags are a test applied to the tallies, not tallies: a change of that
        # test shows apart (flags, and the target record's counts of flagged bins) and passes
        added = sorted(set(arrays) - set(old))
        diff = sorted(k for k in old
                      if k not in arrays or old[k].dtype != arrays[k].dtype
                      or old[k].shape != arrays[k].shape or old[k].tobytes() != arrays[k].tobytes())
        flags = [k for k in diff if k.endswith("/heavy_tail") and k in arrays and old[k].shape == arrays[k].shape]
        diff = [k for k in diff if k not in flags]
        now = json.loads(json.dumps(meta))
        was = json.loads(json.dumps(old_meta))
        flag_meta = {"bins_flagged", "error_unflagged"}
        moved = {k: (was["target"].get(k), now["target"].get(k)) for k in flag_meta & set(was.get("target", {}))
                 if was["target"].get(k) != now["target"].get(k)}
        now["target"] = {k: v for k, v in now["target"].items() if k in was.get("target", {}) and k not in flag_meta}
        was["target"] = {k: v for k, v in was.get("target", {}).items() if k not in flag_meta}
        mdiff = sorted(k for k in set(was) | set(now) if was.get(k) != now.get(k))
        ok = not diff and not mdiff
        bad += not ok
        changed = sum(int(np.sum(old[k] != arrays[k])) for k in flags)
        print(f"{'identical' if ok else 'DIFFERENT'} {name}: {len(old) - len(flags)} arrays bit for bit, "
              f"{meta['photons']} photons, {len(meta['rounds'])} round(s)"
              + (f", {len(added)} added" if added else "")
              + (f"; heavy-tail flags changed in {changed} bins of {len(flags)} arrays {moved or ''}" if flags else "")
              + (f"; differ: arrays {diff[:6]} meta {mdiff}" if not ok else ""))
    if args.check:
        print("all identical" if bad == 0 else f"{bad} case(s) differ")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
