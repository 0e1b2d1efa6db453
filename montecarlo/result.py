"""The outcome of a run: tallies with standard errors, the run's record, and its storage (DESIGN §3).

A stored run is two files: ``run.npz`` (the arrays, plus a copy of the manifest under
``__manifest__``) and ``run.json`` (the manifest: scene, photons, seed, code version, a hash of
the inputs and a SHA-256 checksum of every array). Both are written atomically (temporary file,
then ``os.replace``). Loading checks everything and raises ``ValueError`` on any mismatch: a
stored reference is never silently regenerated or half-read.

Array names: ``<tally>/<view>`` (values, DESIGN §1 units) and ``<tally>/<view>/stderr``, for spatial
tallies the heavy-tail diagnostic ``<tally>/<view>/max_share`` and ``<tally>/<view>/heavy_tail``
(:mod:`montecarlo.precision`), the bin edges as ``<tally>/x_edges`` (``y_edges``, ``r_edges``, ``mu_edges``, ``phi_edges``), and the
energy balance as ``energy/<name>`` (fractions of the incident power) with ``/stderr``. On a slab
every tally of the bottom face is named ``transmit/<tally>`` (:func:`montecarlo.tallies.tally_name`)
and the energy balance adds ``transmitted``, ``unscattered_transmitted`` and
``unscattered_reflected`` (:func:`energy_names`); the manifest records the geometry (a half-space
run's manifest has none, as before geometries).
Per-batch sums: ``<tally>/all/batch_sums`` (batches, bins...) of the total and of the tallies a
target counts (the tally's scores summed over each batch's photons of all rounds, before the
division by the bin area) and ``batch_photons`` (photons per batch), so that errors and flags
can be computed again without tracing (:meth:`Result.batch_sums`, :meth:`Result.batch_precision`);
runs stored before them have neither.
The weight windows of a run with variance reduction: ``windows/<i>/lower_bounds`` (and
``windows/<i>/upper_bounds`` unless they are one ratio times the lower ones), the rest of each
window, its digest and its rounds in ``stats["windows"]`` (:meth:`Result.windows`); a stored
reference keeps them compactly (:meth:`Result.with_compact_windows`).
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from bssrdf_ref.geometry import HalfSpace, as_geometry, check_side, geometry_from_dict
from bssrdf_ref.medium import Medium
from bssrdf_ref.storage import array_manifest, atomic_write, mismatched_arrays

from .tallies import PLANE_TALLIES, TallySpec, tally_name

__all__ = ["Result", "ExitAngles", "FORMAT", "run_paths", "read_run_files", "BATCH_PHOTONS", "energy_names"]

FORMAT = "bssrdf-ref-mc/1"
_MANIFEST_KEY = "__manifest__"
ENERGY_NAMES = ("escaped", "absorbed", "cut_off", "specular", "roulette")
#: the slab's parts of ``escaped`` kept apart: the diffuse transmittance (scattered at least once,
#: out through the bottom face) and the unscattered beam out through either face
SLAB_ENERGY_NAMES = ("transmitted", "unscattered_transmitted", "unscattered_reflected")
#: the sphere's part of ``escaped`` kept apart: the beam that crosses it unscattered and leaves
SPHERE_ENERGY_NAMES = ("unscattered",)


def energy_names(geometry=None) -> tuple[str, ...]:
    """The energy balance of a run in ``geometry`` (None: the half-space): ``escaped`` is every weight
    that left, so escaped + absorbed + cut_off + specular = 1 in any geometry."""
    kind = as_geometry(geometry).kind
    return ENERGY_NAMES + {"slab": SLAB_ENERGY_NAMES, "sphere": SPHERE_ENERGY_NAMES}.get(kind, ())
#: array name of the photons per batch (beside the ``<tally>/all/batch_sums``)
BATCH_PHOTONS = "batch_photons"


def inputs_hash(medium: Medium, theta_i: float, photons: int, seed: int, tallies: TallySpec, options: dict,
                geometry=None) -> str:
    """SHA-256 of the canonical JSON of everything that determines a run's numbers (a half-space
    adds nothing, so the hashes of runs stored before geometries stand)."""
    doc = {"medium": medium.as_dict(), "theta_i": float(theta_i), "photons": int(photons), "seed": int(seed),
           "tallies": tallies.to_dict(), "options": options}
    g = as_geometry(geometry)
    if g.kind != "halfspace":
        doc["geometry"] = g.to_dict()
    return hashlib.sha256(json.dumps(doc, sort_keys=True).encode()).hexdigest()


def run_paths(path) -> tuple[Path, Path]:
    """(the .npz, the .json manifest) that :meth:`Result.save` writes for ``path``."""
    return _paths(path)


def _paths(path) -> tuple[Path, Path]:
    p = Path(path)
    if p.suffix == ".json":
        p = p.with_suffix(".npz")
    if p.suffix != ".npz":
        p = p.with_name(p.name + ".npz")
    return p, p.with_suffix(".json")


@dataclass(frozen=True)
class ExitAngles:
    """The exit directions by position of one order view on one face (:meth:`Result.angles`).

    ``value[k, i, j]`` is the exitance per unit area per unit mu_o per unit phi_o in position bin
    ``k`` (``position`` ``"x"``: the plane-of-incidence bins of ``position_edges`` times |y| <
    ``width``/2; ``"r"``: the annuli of ``position_edges``), exit cosine bin ``i`` (``mu_edges``,
    the direction outside) and azimuth bin ``j`` (``phi_edges``, phi_o = 0 toward +x), with its
    standard error and heavy-tail flag. The radiance outside is value / mu_o.
    """

    position: str
    position_edges: np.ndarray
    width: float | None
    mu_edges: np.ndarray
    phi_edges: np.ndarray
    value: np.ndarray
    stderr: np.ndarray
    heavy_tail: np.ndarray

    @property
    def position_centres(self) -> np.ndarray:
        return 0.5 * (self.position_edges[1:] + self.position_edges[:-1])

    def exitance(self) -> np.ndarray:
        """Rd of each position bin: the sum of value x d(mu_o) x d(phi_o) over its direction bins."""
        return np.einsum("kij,i,j->k", self.value, np.diff(self.mu_edges), np.diff(self.phi_edges))


@dataclass
class Result:
    """Tallies of one run (values and standard errors, DESIGN §1 units) and the run's record.

    Attributes
    ----------
    medium, theta_i, seed, tallies, options
        The inputs (``options``: estimator choices, event cap, batches).
    photons : int
        Photons in the finished batches (all of ``photons_requested`` unless ``partial``).
    partial : bool
        True when the run was interrupted: the finished batches only.
    arrays : dict of str -> ndarray
        See the module docstring for the names.
    stats : dict
        runtime_s, threads, batches_done, scatterings, boundary_hits, photons_cut,
        max_scatterings, photons_per_s, events_per_s.
    version, kernel_hash : str
        ``bssrdf_ref.__version__`` and a hash of the kernel sources.
    geometry : bssrdf_ref.geometry.HalfSpace or Slab
        The body the medium filled (sides: :attr:`sides`).
    """

    medium: Medium
    theta_i: float
    photons: int
    photons_requested: int
    seed: int
    tallies: TallySpec
    options: dict
    partial: bool
    arrays: dict = field(repr=False)
    stats: dict
    version: str
    kernel_hash: str
    geometry: object = field(default_factory=HalfSpace)

    @property
    def sides(self) -> tuple[str, ...]:
        """The faces the run tallied: ``("reflect",)``, or ``("reflect", "transmit")`` on a slab."""
        return self.geometry.sides

    # ---- reading the tallies ------------------------------------------------------------------
    def value(self, tally: str, order: str = "all", side: str = "reflect") -> tuple[np.ndarray, np.ndarray]:
        """(values, standard errors) of ``tally`` (e.g. ``"plane_nee"``) for the order view ``order``
        on ``side`` (``"transmit"``: the bottom face of a slab; or name it ``"transmit/plane_nee"``)."""
        check_side(self.geometry, side)
        key = f"{tally_name(tally, side)}/{order}"
        if key not in self.arrays:
            have = sorted({k.rsplit("/", 1)[0] for k in self.arrays if k.endswith("/all")})
            if f"{tally_name(tally, side)}/all" not in self.arrays:
                raise ValueError(f"tally must be one of {', '.join(have)}; got {tally!r}")
            raise ValueError(f"order must be one of {', '.join(self.tallies.views())}; got {order!r}")
        return self.arrays[key], self.arrays[key + "/stderr"]

    def heavy_tail(self, tally: str, order: str = "all", side: str = "reflect") -> np.ndarray:
        """Per-bin heavy-tail flags of ``tally`` (:func:`montecarlo.precision.heavy_tail`): True where
        the batch-means error is not to be trusted. All False for runs stored before the diagnostic."""
        v, _ = self.value(tally, order, side)
        flag = self.arrays.get(f"{tally_name(tally, side)}/{order}/heavy_tail")
        return np.zeros(np.shape(v), dtype=bool) if flag is None else flag.astype(bool)

    def max_share(self, tally: str, order: str = "all") -> np.ndarray | None:
        """Per-bin share of the sum that comes from the largest batch (None for older runs)."""
        self.value(tally, order)
        return self.arrays.get(f"{tally}/{order}/max_share")

    def windows(self) -> list:
        """[(rounds, montecarlo.variance.WeightWindows)]: the weight windows the run's rounds used
        (arrays ``windows/<i>/...``, record ``stats["windows"]``; [] for analog runs). A window's
        digest is checked against its arrays, or, for one kept as its configuration
        (:meth:`with_compact_windows`), against the windows computed again from the run's inputs;
        ``simulate(..., variance=montecarlo.variance.StoredWindows(w))`` traces again with it."""
        from .variance import parse, stored_windows

        def rebuild(configuration: dict):
            return parse(configuration).windows(self.medium, self.tallies, self.theta_i, self.geometry)

        return stored_windows(self.stats, self.arrays, rebuild)

    def with_compact_windows(self, variance) -> "Result":
        """This run with its weight windows kept compactly, as the store of references keeps them
        (:func:`montecarlo.variance.compact_windows`: a window that the run's technique ``variance``
        computes again is kept as its configuration, a learnt one as float32); the tallies, the
        inputs and :meth:`windows` are unchanged but for the float32 rounding of learnt windows."""
        from .variance import compact_windows

        stats, arrays = compact_windows(self.stats, self.arrays, variance, self.medium, self.tallies,
                                        self.theta_i, self.geometry)
        return replace(self, stats=stats, arrays=arrays)

    def batch_sums(self, tally: str = "total") -> tuple[np.ndarray, np.ndarray] | None:
        """(per-batch sums (batches, bins...), photons per batch) of the ``all`` view of ``tally``,
        as the run reduced them; None when the run did not keep them (a tally no target counts,
        or a run stored before they were kept)."""
        self.value(tally)
        sums = self.arrays.get(f"{tally}/all/batch_sums")
        if sums is None or BATCH_PHOTONS not in self.arrays:
            return None
        return sums, self.arrays[BATCH_PHOTONS]

    def batch_precision(self, tally: str = "total") -> dict | None:
        """The ``all`` view of ``tally`` computed again from its per-batch sums (value, stderr and,
        for a spatial tally, max_share and heavy_tail by :func:`montecarlo.precision.heavy_tail`
        as it is now); None when the run did not keep the sums."""
        from .precision import batch_means, heavy_tail, is_flagged

        got = self.batch_sums(tally)
        if got is None:
            return None
        sums, n_b = got
        area = self.tallies.areas(self.geometry)[tally]
        m, se = batch_means(sums, n_b)
        out = {"value": m / area, "stderr": se / area}
        if is_flagged(tally):
            share, _, flag = heavy_tail(sums, n_b)
            out["max_share"], out["heavy_tail"] = share, flag
        return out

    def total(self, order: str = "all", side: str = "reflect") -> tuple[float, float]:
        """Total diffuse reflectance (∫ Rd dA, specular excluded), or on ``"transmit"`` the slab's
        diffuse transmittance (the unscattered beam excluded), and its standard error."""
        v, e = self.value("total", order, side)
        return float(v), float(e)

    def energy(self) -> dict[str, tuple[float, float]]:
        """Fractions of the incident power (each with stderr): escaped (through every face),
        absorbed, cut_off, specular, roulette, and on a slab also the parts of escaped kept apart:
        transmitted (diffuse, the bottom face), unscattered_transmitted and unscattered_reflected.

        ``absorbed`` includes the Russian-roulette balance ``roulette`` (mean zero), so that
        escaped + absorbed + cut_off + specular = 1 to rounding.
        """
        return {n: (float(self.arrays[f"energy/{n}"]), float(self.arrays[f"energy/{n}/stderr"]))
                for n in energy_names(self.geometry)}

    def plane_profile(self, order: str = "all", tally: str | None = None,
                      side: str = "reflect") -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Plane-of-incidence profile on ``side``: (x bin centres, Rd or Tt, standard error).

        ``tally`` is ``plane_nee``, ``plane_strip``, ``plane_sector`` or ``radial`` (normal
        incidence only: Rd(x, 0) = Rd(|x|), mirrored to negative x); by default the first of
        these that the run has. Each value is the average of Rd over its bin (see the tally for
        the bin's width in y).
        """
        check_side(self.geometry, side)
        choices = PLANE_TALLIES + ("radial",)
        if tally is None:
            tally = self.tallies.plane_tally()
            if tally is None and self.tallies.radial is not None and self.theta_i == 0.0:
                tally = "radial"
            if tally is None:
                raise ValueError("this run has no plane-of-incidence tally (plane_nee, plane_strip, plane_sector, "
                                 "or radial at theta_i = 0)")
        if tally not in choices:
            raise ValueError(f"tally must be one of {', '.join(choices)}; got {tally!r}")
        if tally == "radial":
            if self.theta_i != 0.0:
                raise ValueError(f"the radial tally gives Rd(x, 0) only at theta_i = 0; this run has theta_i = {self.theta_i}")
            r, v, e = self.radial_profile(order, side)
            return np.concatenate([-r[::-1], r]), np.concatenate([v[::-1], v]), np.concatenate([e[::-1], e])
        v, e = self.value(tally, order, side)
        edges = self.arrays[f"{tally_name(tally, side)}/x_edges"]
        return 0.5 * (edges[1:] + edges[:-1]), v, e

    def radial_profile(self, order: str = "all", side: str = "reflect") -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(annulus centres r, Rd(r), standard error): the azimuthal average around the entry point
        (on ``"transmit"``: around the point under it)."""
        v, e = self.value("radial", order, side)
        edges = self.arrays[f"{tally_name('radial', side)}/r_edges"]
        return 0.5 * (edges[1:] + edges[:-1]), v, e

    def map2d(self, order: str = "all", side: str = "reflect") -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(x centres, y centres, Rd[x, y], standard error[x, y])."""
        v, e = self.value("map2d", order, side)
        name = tally_name("map2d", side)
        xe, ye = self.arrays[f"{name}/x_edges"], self.arrays[f"{name}/y_edges"]
        return 0.5 * (xe[1:] + xe[:-1]), 0.5 * (ye[1:] + ye[:-1]), v, e

    def angles(self, order: str = "all", side: str = "reflect") -> ExitAngles:
        """The exit directions by position (:class:`montecarlo.tallies.DirectionByPosition`) of the
        order view ``order`` on ``side``; ``ValueError`` when the run has no such tally."""
        check_side(self.geometry, side)
        t = self.tallies.direction_by_position
        if t is None:
            raise ValueError("this run has no direction_by_position tally (trace it with "
                             "TallySpec(direction_by_position=...) or `bssrdf-ref trace --angles`)")
        v, e = self.value("direction_by_position", order, side)
        name = tally_name("direction_by_position", side)
        return ExitAngles(position=t.position, position_edges=self.arrays[f"{name}/{t.position}_edges"],
                          width=t.width, mu_edges=self.arrays[f"{name}/mu_edges"],
                          phi_edges=self.arrays[f"{name}/phi_edges"], value=v, stderr=e,
                          heavy_tail=self.heavy_tail("direction_by_position", order, side))

    def summary(self) -> str:
        t, te = self.total()
        en = self.energy()
        s = self.stats
        return self.target_line() + (f"Rd total = {t:.6f} ± {te:.6f}  (single {self.total('single')[0]:.6f}, "
                f"multiple {self.total('multiple')[0]:.6f}); specular {en['specular'][0]:.6f}, "
                f"absorbed {en['absorbed'][0]:.6f}, cut off {en['cut_off'][0]:.3g}; "
                f"{self.photons} photons{' (partial)' if self.partial else ''}, {s['runtime_s']:.2f} s, "
                f"{s['photons_per_s']:.3g} photons/s, {s['events_per_s']:.3g} events/s")

    def target_line(self) -> str:
        """One line on a target run's outcome ('' for a run of fixed photons), ending in a newline."""
        tg = self.stats.get("target")
        if not tg:
            return ""
        if tg["met"]:
            how = "target met" + {"target": "", "time_limit": " when the time limit stopped the run",
                                  "max_photons": " at the photon cap"}.get(tg["stopped_by"], " when interrupted")
        elif tg["stopped_by"] == "time_limit":
            how = f"stopped by the time limit ({tg['time_limit']:g} s) before the target"
        elif tg["stopped_by"] == "max_photons":
            how = f"stopped at the photon cap ({tg['max_photons']:,d}) before the target"
        else:
            how = "interrupted before the target"
        worst = tg.get("error_reached")
        worst = "n/a" if worst is None else f"{worst:.3%}"
        share = "all" if tg["fraction"] >= 1 else f"{tg['fraction']:.0%} of"
        total = ""
        if tg.get("total_error") is not None:
            reached = tg.get("total_reached")
            total = f"; the total {'n/a' if reached is None else f'{reached:.3%}'} against {tg['total_error']:.3%}"
        flags = ""
        if tg.get("max_flagged") is not None:
            from .precision import flags_allowed
            flags = f", at most {flags_allowed(tg['max_flagged'], tg['bins_counted'])} allowed"
        return (f"{how}: {worst} reached against {tg['error']:.3%} in {share} {tg['bins_counted']} bins with "
                f"Rd >= {tg['floor']:g} ({tg['bins_met']} met, {tg['bins_flagged']} flagged heavy-tailed{flags}){total}, "
                f"{len(self.stats.get('rounds', []))} rounds\n")

    # ---- storage --------------------------------------------------------------------------------
    def manifest(self) -> dict:
        return {
            "format": FORMAT,
            "medium": self.medium.as_dict(),
            "theta_i": self.theta_i,
            "photons": self.photons,
            "photons_requested": self.photons_requested,
            "seed": self.seed,
            "partial": self.partial,
            "tallies": self.tallies.to_dict(),
            "options": self.options,
            "version": self.version,
            "kernel_hash": self.kernel_hash,
            "inputs_hash": inputs_hash(self.medium, self.theta_i, self.photons_requested, self.seed, self.tallies,
                                       self.options, self.geometry),
            "stats": self.stats,
            "arrays": array_manifest(self.arrays),
            **({} if self.geometry.kind == "halfspace" else {"geometry": self.geometry.to_dict()}),
        }

    def save(self, path) -> Path:
        """Write ``<path>.npz`` and ``<path>.json`` atomically; return the .npz path."""
        npz, js = _paths(path)
        man = self.manifest()
        text = json.dumps(man, indent=1, sort_keys=True)
        payload = dict(self.arrays)
        payload[_MANIFEST_KEY] = np.frombuffer(text.encode(), dtype=np.uint8)
        atomic_write(npz, lambda f: np.savez_compressed(f, **payload))
        atomic_write(js, lambda f: f.write(text.encode()))
        return npz

    @classmethod
    def load(cls, path) -> "Result":
        """Read a stored run; ``ValueError`` if a file is missing, corrupt, or the manifest and arrays disagree."""
        man, arrays = read_run_files(path)
        return cls.from_manifest(man, arrays, _paths(path)[0])

    @classmethod
    def from_manifest(cls, man: dict, arrays: dict, npz="run file", check_inputs_hash: bool = True) -> "Result":
        """The run of a manifest and its arrays (:func:`read_run_files`); ``ValueError`` naming
        ``npz`` when the manifest is incomplete or (``check_inputs_hash``) its inputs do not give its
        ``inputs_hash``."""
        try:
            medium = Medium(**man["medium"])
            tallies = TallySpec.from_dict(man["tallies"])
            res = cls(medium=medium, theta_i=float(man["theta_i"]), photons=int(man["photons"]),
                      photons_requested=int(man["photons_requested"]), seed=int(man["seed"]), tallies=tallies,
                      options=man["options"], partial=bool(man["partial"]), arrays=arrays, stats=man["stats"],
                      version=man["version"], kernel_hash=man["kernel_hash"],
                      geometry=geometry_from_dict(man.get("geometry")))
        except (KeyError, TypeError) as exc:
            raise ValueError(f"{npz}: incomplete manifest ({exc})") from None
        if check_inputs_hash and inputs_hash(res.medium, res.theta_i, res.photons_requested, res.seed, res.tallies,
                                             res.options, res.geometry) != man.get("inputs_hash"):
            raise ValueError(f"{npz}: the inputs recorded in the manifest do not match its inputs_hash")
        return res


def read_run_files(path) -> tuple[dict, dict]:
    """(manifest, arrays) of a run's ``.npz`` and ``.json``, checked as :meth:`Result.load` checks
    them (readable, the two manifests equal, the format, every array listed and matching its
    checksum); ``ValueError`` otherwise."""
    npz, js = _paths(path)
    if not npz.exists():
        raise ValueError(f"run file not found: {npz}")
    try:
        with np.load(npz, allow_pickle=False) as z:
            arrays = {k: z[k] for k in z.files}
    except Exception as exc:  # zipfile.BadZipFile, OSError, ValueError, EOFError, ...
        raise ValueError(f"{npz}: not a readable .npz run file ({type(exc).__name__}: {exc})") from None
    if _MANIFEST_KEY not in arrays:
        raise ValueError(f"{npz}: no manifest inside the .npz (not a montecarlo run file)")
    try:
        man = json.loads(arrays.pop(_MANIFEST_KEY).tobytes().decode())
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ValueError(f"{npz}: the embedded manifest is corrupt ({exc})") from None
    if js.exists():
        try:
            side = json.loads(js.read_text())
        except (UnicodeDecodeError, json.JSONDecodeError) as exc:
            raise ValueError(f"{js}: the manifest is not valid JSON ({exc})") from None
        if side != man:
            raise ValueError(f"{js} does not match the manifest stored in {npz}: the two files are from different "
                             "runs or one was changed")
    if man.get("format") != FORMAT:
        raise ValueError(f"{npz}: format {man.get('format')!r}, expected {FORMAT!r}")
    listed = man.get("arrays", {})
    if set(listed) != set(arrays):
        missing, extra = sorted(set(listed) - set(arrays)), sorted(set(arrays) - set(listed))
        raise ValueError(f"{npz}: arrays do not match the manifest (missing {missing}, unlisted {extra})")
    for k in mismatched_arrays(arrays, listed)[:1]:
        raise ValueError(f"{npz}: array {k!r} does not match its checksum in the manifest")
    return man, arrays
