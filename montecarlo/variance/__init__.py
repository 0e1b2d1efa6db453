"""Variance reduction for the tracer: one module per technique, one registry, one argument.

:func:`montecarlo.simulate` takes ``variance=``: ``None`` (analog transport), a technique's
name (its default configuration), or a technique's configuration object, e.g.
``variance=Splitting(kappa=0.3)``. A technique changes variances only, never expected values.

Techniques: ``"splitting"`` (:mod:`~montecarlo.variance.splitting`, a lateral importance),
``"adjoint"`` (:mod:`~montecarlo.variance.adjoint`, FW-CADIS windows from the dipole adjoint in
depth and lateral position) and ``"pilot"`` (:mod:`~montecarlo.variance.pilot`, windows from the
tracer's own pilot rounds, Booth's forward importance estimate with FW-CADIS weighting) and
``"dwivedi"`` (:mod:`~montecarlo.variance.dwivedi`, directions and free paths biased toward the
surface after Dwivedi, mixed with classical sampling by MIS, inside the adjoint windows); which
one a scene gets is :func:`montecarlo.estimators.choose`'s rule (benchmarks/estimators.md).

Every technique is one module of this package and gives three things:

* **a validated, frozen configuration**: a frozen dataclass with a class attribute ``name``
  (its key in :data:`TECHNIQUES`), ``resolve(medium, tallies) -> dict`` (the parameters for a
  scene, defaults filled in, ``ValueError`` naming a bad one), ``windows(medium, tallies,
  theta_i) -> WeightWindows`` (its weight windows, :mod:`montecarlo.variance.windows`), and
  ``to_dict()`` / ``from_dict()`` from its base :class:`~montecarlo.variance.technique.Technique`;
* **a kernel hook called at a named point** of the walk (:mod:`montecarlo.variance.hooks`):
  the ``collision`` point, where the photon's window cell is looked up and
  :func:`~montecarlo.variance.windows.apply_window` splits or roulettes it (also at the
  windows' checkpoints along a flight, every ``checkpoint_step`` mean free paths: a window
  technique sets the step, :mod:`~montecarlo.variance.windows`), and the ``flight``
  and ``scatter`` points, where a guided technique draws the free path and the new direction and
  returns their weight factors; a guided technique's configuration also has ``guide(params,
  windows)``, the kernel vector's guide slots (``windows.V_GUIDE``) and any per-cell guide data
  appended to the vector;
* **a registry entry**: the module's ``TECHNIQUE`` (its configuration class), listed in
  :data:`TECHNIQUES` below.

A technique that learns from the run itself adds two optional methods to its configuration:
``after_round(plan)``, a hook ``hook(k, sums, n_b, imp) -> window vector or None`` that
:func:`montecarlo.simulate.run_rounds` calls after round k (a vector returned is the window of
the rounds after k; ``imp`` is the round's importance tally, see :mod:`~montecarlo.variance.pilot`),
with ``hook.used()`` the (rounds, windows) it ran with; and ``round_sizes(photons, batches)``, the
rounds a fixed budget is split into.

What a run records (``Result.options["variance"]``, see :func:`record`) is the technique's
name, its resolved parameters and the digest of its windows; that record is part of the run's
inputs hash and of what makes a stored reference stale (``profiles.store``). The kernel hash
and the numba cache check read the technique modules from this registry
(:func:`kernel_modules`), so a new module cannot leave a stale cache or hash unnoticed.

To add a technique (as ``bssrdf_ref/models/base.py`` says for models):

1. write ``montecarlo/variance/<name>.py`` with its configuration class (above), its mesh
   class if it brings a new kind of window mesh (``kind``, ``n_cells``, ``parameters()``,
   ``to_dict()``/``from_dict()``) and the njit cell lookup of that mesh, and a
   ``TECHNIQUE = <ConfigClass>`` line; register any window generator method with
   ``WindowGenerator.register``;
2. add the module to :data:`TECHNIQUES` below (its name is what ``variance=``, the catalogue's
   ``variance`` table and the CLI accept);
3. if it brings a new mesh kind: add the kind to ``windows.MESH_KINDS`` and a branch to
   ``hooks.collision_window``; if it brings a new guide: its kind code in the guide slot and a
   branch to ``hooks.guided_flight`` and ``hooks.guided_direction``;
4. test it against the analog estimator bin by bin and against an exact total
   (tests/montecarlo/test_variance.py shows how).

Examples
--------
>>> from bssrdf_ref import Medium
>>> from montecarlo import TallySpec
>>> rec = record("splitting", Medium(1.0, 0.01), TallySpec.default())
>>> rec["method"], rec["kappa"] > Medium(1.0, 0.01).sigma_tr, len(rec["windows"])
('splitting', True, 16)
"""

from __future__ import annotations

import numpy as np

from bssrdf_ref.geometry import as_geometry

from . import adjoint, dwivedi, hooks, pilot, splitting, stored, windows
from .adjoint import AdjointWindows
from .dwivedi import DwivediWalk
from .pilot import PilotWindows
from .splitting import Splitting
from .stored import StoredWindows
from .windows import WeightWindows, WindowGenerator, off_vector

__all__ = ["TECHNIQUES", "Splitting", "AdjointWindows", "DwivediWalk", "PilotWindows", "StoredWindows", "WeightWindows",
           "WindowGenerator", "configuration", "record", "prepare", "setup", "serves", "shapes", "window_arrays", "window_stats",
           "stored_windows", "first_stored_window", "record_matches", "compact_windows", "parse", "kernel_modules", "mesh_types", "names", "off_vector"]

#: the techniques by name: name -> module (its ``TECHNIQUE`` is the configuration class)
TECHNIQUES = {"splitting": splitting, "adjoint": adjoint, "dwivedi": dwivedi, "pilot": pilot, "stored": stored}


def names() -> list[str]:
    """Names of the registered techniques."""
    return list(TECHNIQUES)


def configuration(variance):
    """The technique configuration of a ``variance=`` argument: None, a registered name, or a
    configuration object; ``ValueError`` naming ``variance`` otherwise."""
    if variance is None:
        return None
    if isinstance(variance, str):
        if variance not in TECHNIQUES:
            raise ValueError(f"variance must be None, one of {names()} or a technique configuration; "
                             f"got {variance!r}")
        return TECHNIQUES[variance].TECHNIQUE()
    if isinstance(variance, tuple(m.TECHNIQUE for m in TECHNIQUES.values())):
        return variance
    raise ValueError(f"variance must be None, one of {names()} or a technique configuration "
                     f"(e.g. montecarlo.variance.Splitting()); got {variance!r}")


def _record(name: str, params: dict, ww: WeightWindows | None) -> dict:
    return {"method": name, **params, **({"windows": ww.digest()} if ww is not None else {})}


def setup(variance, medium, tallies, theta_i: float = 0.0, geometry=None) -> tuple:
    """(configuration, record, weight windows of the first round) of a ``variance=`` argument for
    ``medium``, ``tallies`` and the incidence angle ``theta_i`` (degrees) in ``geometry`` (None:
    the half-space); (None, None, None) for analog transport. A technique that cannot serve the
    geometry (its configuration's ``geometries``) is refused with a ``ValueError`` saying why.

    The record is JSON-safe: the technique's name (``method``), its resolved parameters and the
    digest of its weight windows (``windows``). A technique whose windows come from pilot rounds
    (:mod:`~montecarlo.variance.pilot`) records its pilot rounds' windows: the later ones are a
    function of the run's inputs and code, and the run file keeps them (``Result.windows``)."""
    cfg = configuration(variance)
    if cfg is None:
        return None, None, None
    serves(cfg, geometry)
    params = cfg.resolve(medium, tallies, geometry)
    ww = cfg.windows(medium, tallies, theta_i, geometry)
    return cfg, _record(cfg.name, params, ww), ww


def serves(cfg, geometry) -> None:
    """``ValueError`` in one line when technique ``cfg`` cannot serve ``geometry`` (its
    ``geometries``, with the reason its ``geometry_note`` gives)."""
    g = as_geometry(geometry)
    if g.kind not in cfg.geometries:
        raise ValueError(f"variance {cfg.name} cannot serve a {g.describe()}: {cfg.geometry_note}")
    if getattr(g, "lit", False):
        raise ValueError(f"variance {cfg.name} cannot serve a {g.describe()}: its importance is about one entry "
                         f"point, and the distant light enters everywhere on the lit half")


def kernel_vector(cfg, params: dict, ww) -> np.ndarray:
    """The kernel window vector of a technique's first round: its windows', and the guide slots
    and per-cell guide data of a technique with a ``guide`` (:mod:`~montecarlo.variance.dwivedi`)."""
    guide = getattr(cfg, "guide", None)
    return windows.kernel_window_vector(ww, None if guide is None else guide(params, ww))


def prepare(variance, medium, tallies, theta_i: float = 0.0, geometry=None) -> tuple[dict | None, np.ndarray]:
    """(record, kernel window vector) of a ``variance=`` argument (:func:`setup`, :func:`kernel_vector`)."""
    cfg, rec, ww = setup(variance, medium, tallies, theta_i, geometry)
    if cfg is None:
        return None, off_vector()
    return rec, kernel_vector(cfg, cfg.resolve(medium, tallies, geometry), ww)


def record(variance, medium, tallies, theta_i: float = 0.0) -> dict | None:
    """What a run with this ``variance=`` argument records (:func:`setup`'s second part)."""
    return setup(variance, medium, tallies, theta_i)[1]


def record_matches(variance, medium, tallies, theta_i: float, stored: dict | None, stored_window=None,
                   geometry=None) -> bool:
    """Whether a stored run's variance record ``stored`` is what a run with this ``variance=``
    argument records now (:func:`record`), judged without the windows' digest where the run's
    first-round window is at hand (``stored_window``, :func:`first_stored_window`): its name and
    resolved parameters equal, and its windows :meth:`~WeightWindows.close_to` the ones computed
    now (or, for a window the run file rebuilds from its configuration, matching its
    :meth:`~WeightWindows.fingerprint`). The digest hashes every bit of the bounds, and the bounds' last bits depend on the
    machine's ``exp`` (another libm, numpy's AVX-512 loops): a digest compared across machines
    would make every stored reference stale on some of them. Without ``stored_window``, the
    digests are compared."""
    cfg = configuration(variance)
    if cfg is None or stored is None:
        return cfg is None and stored is None
    if as_geometry(geometry).kind not in cfg.geometries:
        return False
    params = cfg.resolve(medium, tallies, geometry)
    if not _same_parameters({"method": cfg.name, **params}, {k: v for k, v in stored.items() if k != "windows"}):
        return False
    ww = cfg.windows(medium, tallies, theta_i, geometry)
    if ww is None or "windows" not in stored:
        return ww is None and "windows" not in stored
    if isinstance(stored_window, dict):
        return ww.matches(stored_window)
    if stored_window is not None:
        return ww.close_to(stored_window)
    return ww.digest() == stored["windows"]


def _same_parameters(now: dict, stored: dict, rtol: float = 1e-9) -> bool:
    """Equal keys and values, floats within ``rtol`` (a parameter computed from ``math.log`` and a
    root finder, the Dwivedi ν and the checkpoint step, may differ in the last bits on another
    libm, as the windows' bounds do)."""
    return now.keys() == stored.keys() and all(windows.values_close(a, stored[k], rtol) for k, a in now.items())


def first_stored_window(stats: dict, arrays: dict, digest: str | None):
    """The window a stored run's first round ran with, when the run file keeps it under the
    recorded ``digest`` (else None): a :class:`WeightWindows`, or the window's
    :meth:`~WeightWindows.fingerprint` where the file rebuilds it from its configuration
    (:func:`compact_windows`). Its arrays are not hashed again here (:func:`stored_windows`
    does that): this is the cheap read of the staleness check, :func:`record_matches`."""
    recs = stats.get("windows") or []
    if digest is None or not recs or recs[0].get("digest") != digest or 0 not in recs[0].get("rounds", ()):
        return None
    if "configuration" in recs[0]:
        return recs[0]["fingerprint"]
    return _window_from_arrays(recs[0], arrays, 0)


def kernel_modules() -> list:
    """The modules of this package whose numba code the kernel compiles in: the hooks, the
    windows and every registered technique."""
    mods = {hooks.__name__: hooks, windows.__name__: windows}
    for m in TECHNIQUES.values():
        mods[m.__name__] = m
    return list(mods.values())


def mesh_types() -> dict:
    """Window mesh classes by kind, as the registered techniques' modules declare them."""
    return dict(windows.MESH_TYPES)


def parse(entry):
    """The configuration of a written ``variance`` entry (a catalogue's ``variance`` table, a
    command-line value): ``"none"`` or None (off), a technique's name (its defaults), or a table
    ``{method = name, <option> = value, ...}``; ``ValueError`` naming ``variance`` otherwise."""
    if entry is None or entry == "none":
        return None
    if isinstance(entry, str):
        return configuration(entry)
    if isinstance(entry, dict):
        d = dict(entry)
        method = d.pop("method", None)
        if method not in TECHNIQUES:
            raise ValueError(f"variance method must be one of {names()}; got {method!r}")
        return TECHNIQUES[method].TECHNIQUE.from_dict(d)
    raise ValueError(f"variance must be 'none', one of {names()} or a table with a method; got {entry!r}")


def shapes(tally_shapes: dict, wp: np.ndarray) -> dict:
    """The per-batch array shapes of a round with window vector ``wp``: the tallies', and
    ``window`` (the pilot importance tally, :mod:`~montecarlo.variance.pilot`) when ``wp`` asks for it."""
    if wp[windows.V_PILOT] != 0:
        return {**tally_shapes, "window": (3, int(wp[windows.V_CELLS]) + 1)}
    return tally_shapes


def _ratio(ww: WeightWindows) -> float | None:
    """The upper / lower ratio when ``lower * ratio`` gives the upper bounds bit for bit, else None."""
    r = float(ww.upper_bounds[0] / ww.lower_bounds[0])
    return r if np.array_equal(ww.lower_bounds * r, ww.upper_bounds) else None


def window_arrays(used: list) -> dict:
    """Run-file arrays of the windows a run used (``[(rounds, WeightWindows)]``):
    ``windows/<i>/lower_bounds``, and ``windows/<i>/upper_bounds`` unless they are the lower
    bounds times one ratio (recorded by :func:`window_stats`)."""
    out = {}
    for i, (_, ww) in enumerate(used):
        out[f"windows/{i}/lower_bounds"] = np.array(ww.lower_bounds)
        if _ratio(ww) is None:
            out[f"windows/{i}/upper_bounds"] = np.array(ww.upper_bounds)
    return out


def window_stats(used: list) -> list:
    """The run record's ``stats["windows"]``: per window its rounds, digest, upper-bound ratio
    (or None) and the rest of :meth:`WeightWindows.to_dict` (the bounds are in the arrays,
    :func:`window_arrays`)."""
    out = []
    for rounds, ww in used:
        d = ww.to_dict()
        del d["lower_bounds"], d["upper_bounds"]
        out.append({"rounds": list(rounds), "digest": ww.digest(), "upper_bound_ratio": _ratio(ww), **d})
    return out


def _window_from_arrays(rec: dict, arrays: dict, i: int) -> WeightWindows:
    """Window ``i`` of a run file from its record in ``stats["windows"]`` and its arrays (float64,
    or float32 in a compact file: :func:`compact_windows`)."""
    d = {k: v for k, v in rec.items() if k not in _RECORD_ONLY}
    d["lower_bounds"] = lower = np.asarray(arrays[f"windows/{i}/lower_bounds"], dtype=np.float64)
    ratio = rec.get("upper_bound_ratio")
    d["upper_bounds"] = np.asarray(arrays[f"windows/{i}/upper_bounds"], dtype=np.float64) if ratio is None \
        else lower * ratio
    return WeightWindows.from_dict(d, mesh_types())


#: the keys of a window's record that are not :meth:`WeightWindows.to_dict`'s
_RECORD_ONLY = ("rounds", "digest", "upper_bound_ratio", "bounds", "stored_digest", "configuration", "fingerprint")


def stored_windows(stats: dict, arrays: dict, rebuild=None) -> list:
    """[(rounds, WeightWindows)] of a stored run (inverse of :func:`window_arrays` and
    :func:`window_stats`, and of :func:`compact_windows`). A window kept as its configuration is
    computed again by ``rebuild(configuration)`` (the run's medium, tallies, angle and geometry:
    ``Result.windows``) and must match its recorded digest or, on a machine whose ``exp`` differs
    in the last bits, its fingerprint; a window kept as arrays must give its digest (for float32
    bounds, the digest of the bounds as stored). ``ValueError`` otherwise."""
    out = []
    for i, rec in enumerate(stats.get("windows", [])):
        if "configuration" in rec:
            if rebuild is None:
                raise ValueError(f"stored windows {i} are kept as their configuration; the run's inputs rebuild them")
            ww = rebuild(rec["configuration"])
            if ww is None or not (ww.digest() == rec["digest"] or ww.matches(rec["fingerprint"])):
                raise ValueError(f"stored windows {i}: the configuration {rec['configuration']} no longer gives "
                                 f"the windows of digest {rec['digest']}")
        else:
            ww = _window_from_arrays(rec, arrays, i)
            if ww.digest() != rec.get("stored_digest", rec["digest"]):
                raise ValueError(f"stored windows {i}: the arrays do not match the recorded digest "
                                 f"{rec.get('stored_digest', rec['digest'])}")
        out.append((list(rec["rounds"]), ww))
    return out


def compact_windows(stats: dict, arrays: dict, variance, medium, tallies, theta_i: float = 0.0,
                    geometry=None) -> tuple[dict, dict]:
    """(stats, arrays) of a run file whose windows take little room, for a store of references
    (``profiles/data``). A window that the run's technique ``variance`` computes again, bit for
    bit on this machine, from the run's inputs (the first round's windows of every technique but
    :class:`StoredWindows`) keeps no arrays: its record gains the technique's ``configuration``
    and a :meth:`~WeightWindows.fingerprint`. A window learnt from pilot rounds keeps its bounds
    as float32 (``bounds``), with the digest of those bounds (``stored_digest``) beside the
    digest of the ones the run used: tracing again with it (:class:`StoredWindows`) changes the
    run's variance by the rounding, never its expectation. The inputs are not changed."""
    stats, arrays = dict(stats), dict(arrays)
    cfg = configuration(variance)
    prior = None
    if cfg is not None and cfg.name != StoredWindows.name:
        prior = cfg.windows(medium, tallies, theta_i, geometry)
    recs = []
    for i, rec in enumerate(stats.get("windows") or []):
        rec = dict(rec)
        if "configuration" in rec or "bounds" in rec:  # already compact
            recs.append(rec)
            continue
        ww = _window_from_arrays(rec, arrays, i)
        arrays.pop(f"windows/{i}/lower_bounds")
        arrays.pop(f"windows/{i}/upper_bounds", None)
        if prior is not None and prior.digest() == rec["digest"]:
            rec["configuration"] = {"method": cfg.name, **cfg.to_dict()}
            rec["fingerprint"] = ww.fingerprint()
        else:
            lower = ww.lower_bounds.astype(np.float32)
            arrays[f"windows/{i}/lower_bounds"] = lower
            if rec.get("upper_bound_ratio") is None:
                arrays[f"windows/{i}/upper_bounds"] = ww.upper_bounds.astype(np.float32)
            rec["bounds"] = "float32"
            rec["stored_digest"] = _window_from_arrays(rec, arrays, i).digest()
        recs.append(rec)
    if recs:
        stats["windows"] = recs
    return stats, arrays
