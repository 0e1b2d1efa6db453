"""Stored tracer images of the lit disk for the Jensen et al. 2001 materials (issue 9, answer (c)).

The study: every material of Jensen et al. 2001's table (RGB, :data:`bssrdf_ref.materials.JENSEN_2001`
without Spectralon, which is not in the paper), a collimated disk of radius 1 mm at θi = 0° and
45°, the frame [-3, 3]² mm on 36 x 36 pixels; each channel's image is
:func:`montecarlo.disk_source.trace_disk_image` (the pencil beam's 2D map convolved with the disk)
of 300,000 photons. ``python -m profiles.disk_images`` regenerates them (resumable) into
``profiles/data/disk-<material>-t<θ>.npz`` with a JSON manifest; loading checks the arrays'
checksums and that the study has not changed, and a mismatch is an error, never a silent rerun.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

import bssrdf_ref
from bssrdf_ref import Medium
from bssrdf_ref.materials import CHANNELS, JENSEN_2001
from bssrdf_ref.render import Frame, Light
from bssrdf_ref.storage import array_digest, atomic_write, mismatched_arrays
from montecarlo.disk_source import default_oversample, trace_disk_image
from montecarlo.simulate import kernel_hash

from .store import DATA_DIR

__all__ = ["STUDY", "MATERIALS", "DiskStudy", "DiskReference", "disk_image_path", "load_disk_image",
           "stored_disk_images", "trace_disk_reference", "regenerate_disk_images"]

FORMAT = "bssrdf-ref-disk-image/1"
MATERIALS = tuple(m for m in JENSEN_2001 if m != "spectralon")


@dataclass(frozen=True)
class DiskStudy:
    """The scenes of the stored disk images (lengths in mm, the tables' unit)."""

    radius: float = 1.0
    extent: float = 3.0
    pixels: int = 36
    thetas: tuple = (0.0, 45.0)
    photons: int = 300_000
    seed: int = 20260901

    def light(self, theta: float) -> Light:
        return Light("disk", self.radius, theta)

    @property
    def frame(self) -> Frame:
        return Frame(self.extent, self.pixels)

    def as_dict(self) -> dict:
        d = asdict(self)
        d["thetas"] = list(self.thetas)
        return d


STUDY = DiskStudy()


@dataclass(frozen=True)
class DiskReference:
    """One material at one angle: ``image`` and ``stderr`` are P x P x 3 (channels r, g, b),
    ``total`` / ``total_stderr`` the pencil beam's diffuse reflectance per channel."""

    material: str
    theta_i: float
    image: np.ndarray
    stderr: np.ndarray
    total: np.ndarray
    total_stderr: np.ndarray
    manifest: dict

    @property
    def media(self) -> list[Medium]:
        return [Medium.from_material(self.material, ch) for ch in CHANNELS]


def disk_image_path(material: str, theta: float, data_dir=DATA_DIR) -> Path:
    return Path(data_dir) / f"disk-{material}-t{int(round(theta))}.npz"


def _want(material: str, theta: float, study: DiskStudy) -> dict:
    media = [Medium.from_material(material, ch) for ch in CHANNELS]
    return {"format": FORMAT, "material": material, "theta_i": float(theta), "study": study.as_dict(),
            "media": [m.as_dict() for m in media], "oversample": [default_oversample(m, study.frame) for m in media]}


def load_disk_image(material: str, theta: float, data_dir=DATA_DIR, study: DiskStudy = STUDY) -> DiskReference:
    """The stored image; ``ValueError`` if missing, corrupt, or made for another study."""
    path = disk_image_path(material, theta, data_dir)
    js = path.with_suffix(".json")
    if not path.exists() or not js.exists():
        raise ValueError(f"no stored disk image for {material} at {theta:g}° ({path}); "
                         "run 'python -m profiles.disk_images'")
    try:
        man = json.loads(js.read_text())
        with np.load(path, allow_pickle=False) as z:
            arrays = {k: z[k] for k in z.files}
    except Exception as exc:
        raise ValueError(f"{path}: unreadable stored disk image ({type(exc).__name__}: {exc})") from None
    want = _want(material, theta, study)
    diff = [k for k in want if man.get(k) != want[k]]
    if diff:
        raise ValueError(f"{path}: stored for another study ({', '.join(diff)} differ); regenerate it with "
                         "'python -m profiles.disk_images'")
    for k in mismatched_arrays(arrays, man.get("sha256", {}))[:1]:
        raise ValueError(f"{path}: array {k!r} does not match its checksum (corrupt file)")
    return DiskReference(material, float(theta), arrays["image"], arrays["stderr"], arrays["total"],
                         arrays["total_stderr"], man)


def stored_disk_images(data_dir=DATA_DIR, study: DiskStudy = STUDY) -> list[tuple[str, float]]:
    out = []
    for m in MATERIALS:
        for t in study.thetas:
            try:
                load_disk_image(m, t, data_dir, study)
            except ValueError:
                continue
            out.append((m, t))
    return out


def trace_disk_reference(material: str, theta: float, study: DiskStudy = STUDY, progress: bool = False) -> DiskReference:
    """A fresh (not stored) :class:`DiskReference` of the study's scene."""
    arrays, run = _trace(material, theta, study, progress)
    man = dict(_want(material, theta, study), run=run, version=bssrdf_ref.__version__, fresh=True)
    return DiskReference(material, float(theta), arrays["image"], arrays["stderr"], arrays["total"],
                         arrays["total_stderr"], man)


def _trace(material: str, theta: float, study: DiskStudy, progress: bool) -> tuple[dict, dict]:
    imgs, ses, tot, tot_se, stats = [], [], [], [], []
    for k, ch in enumerate(CHANNELS):
        d = trace_disk_image(Medium.from_material(material, ch), study.light(theta), study.frame, study.photons,
                             seed=study.seed + k, progress=progress)
        imgs.append(d.image)
        ses.append(d.stderr)
        tot.append(d.total)
        tot_se.append(d.total_stderr)
        stats.append({"seconds": d.seconds, "oversample": d.oversample, "trace_seed": d.seeds[0]})
    arrays = {"image": np.stack(imgs, -1), "stderr": np.stack(ses, -1), "total": np.array(tot),
              "total_stderr": np.array(tot_se)}
    return arrays, {"channels": stats}


def regenerate_disk_images(materials=None, thetas=None, data_dir=DATA_DIR, study: DiskStudy = STUDY,
                           force: bool = False, progress: bool = True, log=print) -> list[str]:
    """Trace and store the images (default: the whole study); stored ones that match are kept
    unless ``force``. Returns the names traced."""
    jobs = [(m, t) for m in (materials or MATERIALS) for t in (thetas or study.thetas)]
    done = []
    for i, (m, t) in enumerate(jobs, 1):
        path = disk_image_path(m, t, data_dir)
        if not force and path.exists():
            try:
                load_disk_image(m, t, data_dir, study)
                log(f"[{i}/{len(jobs)}] {path.stem}: up to date, kept")
                continue
            except ValueError as exc:
                log(f"[{i}/{len(jobs)}] {path.stem}: {exc}; tracing again")
        t0 = time.perf_counter()
        arrays, run = _trace(m, t, study, progress)
        man = dict(_want(m, t, study), run=run, version=bssrdf_ref.__version__, kernel_hash=kernel_hash(),
                   sha256={k: array_digest(v) for k, v in arrays.items()})
        atomic_write(path, lambda f: np.savez_compressed(f, **arrays))
        atomic_write(path.with_suffix(".json"), lambda f: f.write(json.dumps(man, indent=1).encode()))
        log(f"[{i}/{len(jobs)}] {path.stem}: totals {', '.join(f'{v:.4f}' for v in arrays['total'])}, "
            f"{time.perf_counter() - t0:.1f} s")
        done.append(path.stem)
    return done


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m profiles.disk_images", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--only", nargs="+", metavar="MATERIAL", help="these materials only")
    ap.add_argument("--force", action="store_true", help="trace again even where the stored image is up to date")
    args = ap.parse_args(argv)
    bad = [m for m in (args.only or []) if m not in MATERIALS]
    if bad:
        print(f"error: --only must name materials of {', '.join(MATERIALS)}; got {', '.join(bad)}", file=sys.stderr)
        return 2
    t0 = time.perf_counter()
    done = regenerate_disk_images(args.only, force=args.force)
    print(f"{len(done)} image(s) traced in {time.perf_counter() - t0:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
