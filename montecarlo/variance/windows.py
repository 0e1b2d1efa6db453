"""Weight windows: the one object every window technique produces, and the one kernel step that applies it.

After OpenMC's ``openmc.WeightWindows`` (``openmc/weight_windows.py``, ``src/weight_windows.cpp``):
a window is a mesh over the photon's phase space and, per mesh cell, a lower and an upper weight
bound; a photon above its cell's upper bound is split, one below the lower bound plays Russian
roulette. Weights here are relative to the launch weight T12 (the kernel multiplies them by it),
so one window serves every incidence angle and index of the scene's medium.

* :class:`WeightWindows` is frozen: its setters validate once, at construction; it serializes
  (:meth:`~WeightWindows.to_dict`, :meth:`~WeightWindows.from_dict`), compares (``==``) and has a
  :meth:`~WeightWindows.digest` that goes into a run's inputs (so a changed window makes a stored
  reference stale), and :meth:`~WeightWindows.vector` packs it for the kernel.
* :class:`WindowGenerator` makes windows for a scene by a named method (``method=``), the way
  ``openmc.WeightWindowGenerator`` does; each technique module registers its methods.
* :func:`apply_window` is the njit step the kernel calls at a collision (after absorption, before
  the scattering direction is drawn) and, for windows with a ``checkpoint_step``, at checkpoints
  along a flight (below); the mesh lookup that feeds it is
  :func:`montecarlo.variance.hooks.collision_window`.

Checkpoints along a flight (after the surface-crossing checkpoints of OpenMC's
``settings.weight_window_checkpoints`` and MCNP's windows at surfaces). Windows applied at
collisions only cannot act on a photon that crosses a steep importance in one flight: a photon
that flies 8 mean free paths from the beam to a far bin uncollided (probability e^-8, as in
analog transport) arrives with its launch weight in a cell whose window is 1e-4 of it, and
scores there 1e5-1e6 times a typical photon before its first split (measured:
benchmarks/heavy_tail.md, "Checkpoints along flights"). With ``checkpoint_step`` = ℓ a flight
longer than ℓ mean free paths stops after ℓ (unless the surface comes first), a photon above
its window's upper bound there is split (the copies keep its direction and draw free paths of
their own), and the photon flies on with the rest of its free path. A checkpoint never
roulettes: that would thin the uncollided beam before its first collision, where the
single-scattering order is scored (tried: the single order's far bins of ketchup g at 45° then
came out 7 standard errors below the exact first order, with error bars that did not show it);
a light photon waits for its next collision's window. Unbiased: the classical free path is
memoryless, so the remainder of a flight that went past ℓ is again exponential and independent
of the path before, whether the photon keeps it or a copy draws one afresh. Keeping it saves a
draw and a logarithm a checkpoint: a 1-mfp step on the σa = 0.01 panel at 45° added 36% to the
seconds of the same photons when every checkpoint drew afresh, 20% with the remainder kept. A
guided flight (:mod:`montecarlo.variance.dwivedi`) takes the factor of the event "past ℓ", the
survival ratio e^(-σt ℓ) / P_mix(s > ℓ), and draws its remainder afresh. No collision happens
at a checkpoint (no absorption, scattering order or next-event score).

The kernel vector (float64): ``[mesh kind, survival ratio, max split, max waiting copies, number
of cells, max tracks per photon (0: no cap), start of the pilot block (0: no importance tally,
only), 1 when a reflection at a face meets the window (0: not), GUIDE_SLOTS guide parameters, MESH_SLOTS mesh
parameters, lower bounds (cells), upper bounds (cells)]``; all zero (kind 0) when no window is
used. The guide slots (from ``V_GUIDE``: guide kind, then its parameters) belong to a technique
that biases the walk's directions and free paths (:mod:`montecarlo.variance.dwivedi`); they are
zero (guide off) unless that technique sets them, with or without windows.
"""

from __future__ import annotations

import hashlib
import json
import math

import numpy as np
from numba import njit

from ..rng import uniform

__all__ = ["WeightWindows", "WindowGenerator", "apply_window", "kernel_window_vector", "V_KIND", "V_SURVIVAL", "V_MAX_SPLIT", "V_STACK",
           "V_CELLS", "V_MAX_TRACKS", "MESH_TYPES", "register_mesh", "V_MESH", "MESH_SLOTS", "V_HEADER", "off_vector",
           "MESH_KINDS", "V_GUIDE", "GUIDE_SLOTS", "V_PILOT", "V_CHECKPOINT", "V_REFLECTIONS", "valid_checkpoint_step", "CHECKPOINT",
           "values_close"]

# kernel vector layout
V_KIND, V_SURVIVAL, V_MAX_SPLIT, V_STACK, V_CELLS, V_MAX_TRACKS, V_PILOT, V_CHECKPOINT, V_REFLECTIONS = range(9)
V_GUIDE = 9
GUIDE_SLOTS = 4
V_MESH = V_GUIDE + GUIDE_SLOTS
MESH_SLOTS = 8
V_HEADER = V_MESH + MESH_SLOTS

#: the window techniques' default checkpoint step, in importance lengths ν/σt (module docstring,
#: "Checkpoints along a flight"; measured: benchmarks/heavy_tail.md)
CHECKPOINT = 1.0

#: mesh kinds the kernel knows (montecarlo.variance.hooks.collision_window dispatches on the code)
MESH_KINDS = {"lateral_levels": 1, "depth_lateral": 2, "chord_levels": 3}


#: cells whose bounds a window's fingerprint keeps (:meth:`WeightWindows.fingerprint`)
FINGERPRINT_SAMPLES = 16
#: how far a fingerprint's sums of log bounds may lie from the ones computed again
FINGERPRINT_LOG_ATOL = 1e-8

#: mesh classes by kind, as the technique modules register them (:func:`register_mesh`)
MESH_TYPES: dict = {}


def register_mesh(cls):
    """Make a mesh class known to :meth:`WeightWindows.from_dict` (its ``kind`` must be in :data:`MESH_KINDS`)."""
    if cls.kind not in MESH_KINDS:
        raise ValueError(f"mesh kind must be one of {sorted(MESH_KINDS)}; got {cls.kind!r}")
    MESH_TYPES[cls.kind] = cls
    return cls


def off_vector() -> np.ndarray:
    """The kernel vector of a run without weight windows."""
    return np.zeros(V_HEADER)


def kernel_window_vector(windows=None, guide=None, pilot=None) -> np.ndarray:
    """The whole kernel vector of a round, assembled in one place: the windows' (:meth:`WeightWindows.vector`,
    or :func:`off_vector` for None), the guide's slots and per-cell data (``guide`` = (slots, cells),
    :mod:`montecarlo.variance.dwivedi`) after the bounds, then the pilot block
    (:mod:`montecarlo.variance.pilot`), whose start the header's ``V_PILOT`` records."""
    vec = off_vector() if windows is None else windows.vector()
    if guide is not None:
        slots, cells = guide
        vec[V_GUIDE:V_GUIDE + GUIDE_SLOTS] = slots
        vec = np.concatenate([vec, cells])
    if pilot is not None:
        vec[V_PILOT] = vec.shape[0]
        vec = np.concatenate([vec, pilot])
    return vec


class WeightWindows:
    """Weight windows on a mesh (after ``openmc.WeightWindows``), relative to the launch weight.

    Parameters
    ----------
    mesh : object
        The phase-space mesh: anything with ``kind`` (a key of :data:`MESH_KINDS`), ``n_cells``,
        ``parameters()`` (at most :data:`MESH_SLOTS` floats the kernel's cell lookup reads) and
        ``to_dict()``; e.g. :class:`montecarlo.variance.splitting.LateralLevels`.
    lower_bounds : array of float, shape (mesh.n_cells,)
        Lower weight bound per cell, > 0, in units of the launch weight.
    upper_bounds : array of float, optional
        Upper weight bound per cell (> lower bound). Exactly one of ``upper_bounds`` and
        ``upper_bound_ratio`` is given.
    upper_bound_ratio : float, optional
        Upper bound / lower bound, > 1, the same in every cell.
    survival_ratio : float
        Weight of a photon that survives roulette, and the weight that splitting aims at, as a
        multiple of the lower bound; in (1, upper / lower] (default 2).
    max_split : int
        Most copies one split makes, >= 2 (default 64).
    max_stack : int
        Most copies waiting per photon, >= 1 (default 4096); a photon that would overflow it is
        not split (unbiased: splitting is optional).
    max_tracks : int or None
        Most tracks one photon and its copies may make (None: no cap but the stack's); past it
        the family is no longer split, only rouletted, so the work per photon is bounded and
        nothing is biased.
    checkpoint_step : float or None
        Mean free paths (1/σt) of flight after which a photon meets its window again without a
        collision, > 0 (module docstring, "Checkpoints along a flight"); None: windows at
        collisions only.
    at_reflections : bool
        A photon reflected at a face meets its window's upper bound there, as at a checkpoint
        (split, never rouletted; the copies leave along the reflected direction): in a thin slab a
        photon trapped by total internal reflection crosses many cells between collisions.
    """

    _frozen = False

    def __init__(self, mesh, lower_bounds, upper_bounds=None, upper_bound_ratio=None, survival_ratio=2.0,
                 max_split=64, max_stack=4096, max_tracks=None, checkpoint_step=None, at_reflections=False):
        self.mesh = mesh
        self.lower_bounds = lower_bounds
        if (upper_bounds is None) == (upper_bound_ratio is None):
            raise ValueError("weight windows: give exactly one of upper_bounds and upper_bound_ratio")
        if upper_bound_ratio is not None:
            r = float(upper_bound_ratio)
            if not (math.isfinite(r) and r > 1.0):
                raise ValueError(f"weight windows upper_bound_ratio must be finite and > 1; got {upper_bound_ratio!r}")
            upper_bounds = self.lower_bounds * r
        self.upper_bounds = upper_bounds
        self.survival_ratio = survival_ratio
        self.max_split = max_split
        self.max_stack = max_stack
        self.max_tracks = max_tracks
        self.checkpoint_step = checkpoint_step
        if not isinstance(at_reflections, bool):
            raise ValueError(f"weight windows at_reflections must be True or False; got {at_reflections!r}")
        self.at_reflections = at_reflections
        self._frozen = True

    def __setattr__(self, name, value):
        if self._frozen:
            raise AttributeError(f"WeightWindows is frozen; make a new one instead of setting {name}")
        object.__setattr__(self, name, value)

    # ---- validated fields ---------------------------------------------------------------------
    @property
    def mesh(self):
        return self._mesh

    @mesh.setter
    def mesh(self, mesh):
        for attr in ("kind", "n_cells", "parameters", "to_dict"):
            if not hasattr(mesh, attr):
                raise ValueError(f"weight windows mesh must have {attr!r}; got {type(mesh).__name__}")
        if mesh.kind not in MESH_KINDS:
            raise ValueError(f"weight windows mesh kind must be one of {sorted(MESH_KINDS)}; got {mesh.kind!r}")
        if len(mesh.parameters()) > MESH_SLOTS:
            raise ValueError(f"weight windows mesh has more than {MESH_SLOTS} parameters")
        object.__setattr__(self, "_mesh", mesh)

    @property
    def lower_bounds(self) -> np.ndarray:
        return self._lower

    @lower_bounds.setter
    def lower_bounds(self, bounds):
        a = _bounds("lower_bounds", bounds, self.mesh.n_cells)
        object.__setattr__(self, "_lower", a)

    @property
    def upper_bounds(self) -> np.ndarray:
        return self._upper

    @upper_bounds.setter
    def upper_bounds(self, bounds):
        a = _bounds("upper_bounds", bounds, self.mesh.n_cells)
        if np.any(a <= self.lower_bounds):
            raise ValueError("weight windows upper_bounds must exceed lower_bounds in every cell")
        object.__setattr__(self, "_upper", a)

    @property
    def survival_ratio(self) -> float:
        return self._survival

    @survival_ratio.setter
    def survival_ratio(self, v):
        v = float(v)
        ratio = np.min(self.upper_bounds / self.lower_bounds)
        if not (math.isfinite(v) and 1.0 < v <= ratio):
            raise ValueError(f"weight windows survival_ratio must be in (1, {ratio:g}] (the upper/lower ratio); "
                             f"got {v}")
        object.__setattr__(self, "_survival", v)

    @property
    def max_split(self) -> int:
        return self._max_split

    @max_split.setter
    def max_split(self, v):
        object.__setattr__(self, "_max_split", _integer("max_split", v, 2))

    @property
    def max_stack(self) -> int:
        return self._max_stack

    @max_stack.setter
    def max_stack(self, v):
        object.__setattr__(self, "_max_stack", _integer("max_stack", v, 1))

    @property
    def max_tracks(self) -> int | None:
        return self._max_tracks

    @max_tracks.setter
    def max_tracks(self, v):
        object.__setattr__(self, "_max_tracks", None if v is None else _integer("max_tracks", v, 1))

    @property
    def checkpoint_step(self) -> float | None:
        return self._checkpoint

    @checkpoint_step.setter
    def checkpoint_step(self, v):
        object.__setattr__(self, "_checkpoint", valid_checkpoint_step(v))

    # ---- serialization, comparison, digest ----------------------------------------------------
    def to_dict(self) -> dict:
        """JSON-safe description (bounds as lists of floats; exact: ``repr`` round-trips floats)."""
        return {"mesh": self.mesh.to_dict(), "lower_bounds": [float(v) for v in self.lower_bounds],
                "upper_bounds": [float(v) for v in self.upper_bounds], "survival_ratio": self.survival_ratio,
                "max_split": self.max_split, "max_stack": self.max_stack,
                **({} if self.max_tracks is None else {"max_tracks": self.max_tracks}),
                **({} if self.checkpoint_step is None else {"checkpoint_step": self.checkpoint_step}),
                **({"at_reflections": True} if self.at_reflections else {})}

    @classmethod
    def from_dict(cls, d: dict, mesh_types: dict | None = None) -> "WeightWindows":
        """Inverse of :meth:`to_dict`; ``mesh_types`` maps a mesh kind to its class (default: the
        meshes the technique modules registered with :func:`register_mesh`)."""
        mesh_types = MESH_TYPES if mesh_types is None else mesh_types
        kind = d["mesh"].get("kind")
        if kind not in mesh_types:
            raise ValueError(f"weight windows mesh kind must be one of {sorted(mesh_types)}; got {kind!r}")
        return cls(mesh_types[kind].from_dict(d["mesh"]), d["lower_bounds"], upper_bounds=d["upper_bounds"],
                   survival_ratio=d["survival_ratio"], max_split=d["max_split"], max_stack=d["max_stack"],
                   max_tracks=d.get("max_tracks"), checkpoint_step=d.get("checkpoint_step"),
                   at_reflections=bool(d.get("at_reflections", False)))

    def with_bounds(self, lower_bounds, upper_bound_ratio: float = 4.0, survival_ratio: float = 2.0) -> "WeightWindows":
        """These windows (mesh, caps, checkpoints) with other bounds: lower bounds per cell and one
        upper / lower ratio (how a generator turns an importance into windows)."""
        return WeightWindows(self.mesh, lower_bounds, upper_bound_ratio=upper_bound_ratio,
                             survival_ratio=survival_ratio, max_split=self.max_split, max_stack=self.max_stack,
                             max_tracks=self.max_tracks, checkpoint_step=self.checkpoint_step,
                             at_reflections=self.at_reflections)

    def __eq__(self, other) -> bool:
        return isinstance(other, WeightWindows) and self.to_dict() == other.to_dict()

    def __hash__(self):
        return hash(self.digest())

    def close_to(self, other, rtol: float = 1e-9) -> bool:
        """The same windows but for floating-point rounding: equal mesh, survival ratio and caps,
        and every bound within ``rtol`` of the other's. Windows computed from the same formula
        on another machine (another libm, numpy's AVX-512 ``exp``) differ in the last bits, so
        their digests differ while this holds; a changed importance moves bounds by far more."""
        if not isinstance(other, WeightWindows):
            return False
        same = (self.mesh.to_dict() == other.mesh.to_dict() and self.survival_ratio == other.survival_ratio
                and self.max_split == other.max_split and self.max_stack == other.max_stack
                and self.max_tracks == other.max_tracks and self.at_reflections == other.at_reflections
                and values_close(self.checkpoint_step, other.checkpoint_step, rtol))
        return bool(same and np.allclose(self.lower_bounds, other.lower_bounds, rtol=rtol, atol=0.0)
                    and np.allclose(self.upper_bounds, other.upper_bounds, rtol=rtol, atol=0.0))

    def fingerprint(self, samples: int = FINGERPRINT_SAMPLES) -> dict:
        """A small JSON-safe likeness of these windows, for a store that rebuilds them from their
        technique's configuration instead of keeping the bounds: everything :meth:`to_dict` holds
        but the bounds, the bounds of ``samples`` cells spread evenly over the mesh, and the sum of
        the logarithms of each bound array, which a relative change ε in any one cell moves by ε.
        :meth:`matches` compares windows computed again with it as :meth:`close_to` compares whole
        windows."""
        d = self.to_dict()
        del d["lower_bounds"], d["upper_bounds"]
        cells = np.unique(np.linspace(0, self.mesh.n_cells - 1, samples).round().astype(np.int64))
        return {**d, "cells": [int(c) for c in cells],
                "lower": [float(v) for v in self.lower_bounds[cells]], "upper": [float(v) for v in self.upper_bounds[cells]],
                "lower_log_sum": float(np.sum(np.log(self.lower_bounds))),
                "upper_log_sum": float(np.sum(np.log(self.upper_bounds)))}

    def matches(self, fingerprint: dict, rtol: float = 1e-9) -> bool:
        """Whether these windows are the ones ``fingerprint`` (:meth:`fingerprint`) was taken of, but
        for floating-point rounding: the sampled bounds within ``rtol`` (as in :meth:`close_to`),
        the log sums within :data:`FINGERPRINT_LOG_ATOL` (a bound's last bit moves its logarithm
        by 2e-16; a change of 1e-8 in any one bound is seen)."""
        mine = self.fingerprint(len(fingerprint.get("cells", ())))
        if mine.keys() != fingerprint.keys() or mine["cells"] != fingerprint["cells"]:
            return False
        exact = [k for k in mine if k not in ("checkpoint_step", "lower", "upper", "lower_log_sum", "upper_log_sum")]
        return bool(all(mine[k] == fingerprint[k] for k in exact)
                    and values_close(mine.get("checkpoint_step"), fingerprint.get("checkpoint_step"), rtol)
                    and all(abs(mine[k] - fingerprint[k]) <= FINGERPRINT_LOG_ATOL
                            for k in ("lower_log_sum", "upper_log_sum"))
                    and np.allclose(mine["lower"], fingerprint["lower"], rtol=rtol, atol=0.0)
                    and np.allclose(mine["upper"], fingerprint["upper"], rtol=rtol, atol=0.0))

    def digest(self) -> str:
        """First 16 hex digits of the SHA-256 of the canonical JSON of :meth:`to_dict`."""
        return hashlib.sha256(json.dumps(self.to_dict(), sort_keys=True).encode()).hexdigest()[:16]

    def __repr__(self) -> str:
        return (f"WeightWindows(mesh={self.mesh!r}, cells={self.mesh.n_cells}, survival_ratio={self.survival_ratio:g}, "
                f"max_split={self.max_split}, max_stack={self.max_stack}, checkpoint_step={self.checkpoint_step}, "
                f"digest={self.digest()})")

    def vector(self) -> np.ndarray:
        """The kernel vector (module docstring)."""
        n = self.mesh.n_cells
        v = np.zeros(V_HEADER + 2 * n)
        v[V_KIND] = MESH_KINDS[self.mesh.kind]
        v[V_SURVIVAL] = self.survival_ratio
        v[V_MAX_SPLIT] = self.max_split
        v[V_STACK] = self.max_stack
        v[V_CELLS] = n
        v[V_MAX_TRACKS] = 0 if self.max_tracks is None else self.max_tracks
        v[V_CHECKPOINT] = 0 if self.checkpoint_step is None else self.checkpoint_step
        v[V_REFLECTIONS] = 1.0 if self.at_reflections else 0.0
        par = self.mesh.parameters()
        v[V_MESH:V_MESH + len(par)] = par
        v[V_HEADER:V_HEADER + n] = self.lower_bounds
        v[V_HEADER + n:] = self.upper_bounds
        return v


class WindowGenerator:
    """Makes :class:`WeightWindows` for a scene by a named method (after ``openmc.WeightWindowGenerator``).

    ``method`` is one of :meth:`methods` (each technique module registers its own with
    :meth:`register`); ``options`` are that method's keyword arguments. :meth:`generate` returns
    the windows for a medium and its tallies.
    """

    _methods: dict = {}

    def __init__(self, method: str, **options):
        if method not in self._methods:
            raise ValueError(f"window generator method must be one of {sorted(self._methods)}; got {method!r}")
        self.method = method
        self.options = dict(options)

    @classmethod
    def register(cls, name: str, make) -> None:
        """Register ``make(medium, tallies, **options) -> WeightWindows`` as method ``name``."""
        cls._methods[name] = make

    @classmethod
    def methods(cls) -> list[str]:
        return sorted(cls._methods)

    def generate(self, medium, tallies) -> WeightWindows:
        return self._methods[self.method](medium, tallies, **self.options)


def _bounds(name, bounds, n) -> np.ndarray:
    a = np.array(bounds, dtype=np.float64, copy=True).reshape(-1)
    if a.shape != (n,):
        raise ValueError(f"weight windows {name} must have one value per mesh cell ({n}); got {a.size}")
    if not (np.all(np.isfinite(a)) and np.all(a > 0)):
        raise ValueError(f"weight windows {name} must be finite and > 0")
    a.flags.writeable = False
    return a


def values_close(a, b, rtol: float = 1e-9) -> bool:
    """``a`` a float and ``b`` a number within ``rtol`` of it, or else ``a == b``: how a value
    computed again (a bound, a step, a resolved parameter, whose last bits depend on the machine's
    libm) is compared with the one stored."""
    if isinstance(a, float) and isinstance(b, (int, float)) and not isinstance(b, bool):
        return math.isclose(a, b, rel_tol=rtol, abs_tol=0.0)
    return a == b


def valid_checkpoint_step(v) -> float | None:
    """A window checkpoint step (mean free paths) as a float > 0, or None; ``ValueError`` otherwise.
    Shared by the windows and the configurations of the techniques that make them."""
    if v is None:
        return None
    ok = not isinstance(v, bool) and isinstance(v, (int, float, np.integer, np.floating)) and math.isfinite(v) and v > 0
    if not ok:
        raise ValueError(f"weight windows checkpoint_step must be None or a number > 0 (mean free paths); got {v!r}")
    return float(v)


def _integer(name, v, lo) -> int:
    if isinstance(v, bool) or not (isinstance(v, (int, np.integer)) or (isinstance(v, float) and v.is_integer())):
        raise ValueError(f"weight windows {name} must be an integer >= {lo}; got {v!r}")
    if int(v) < lo:
        raise ValueError(f"weight windows {name} must be an integer >= {lo}; got {v}")
    return int(v)


@njit(cache=True, inline="always")
def apply_window(w, lower, upper, survival, max_split, room, rng):
    """Split or roulette a photon of weight ``w`` against its window [``lower``, ``upper``].

    Returns ``(copies, weight, balance)``:

    * ``w > upper``: ``copies = min(floor(w / survival), max_split)`` tracks of weight
      ``w / copies`` (the caller launches ``copies - 1`` of them from the stack); no split when
      more than ``room`` copies would be needed (``copies = 1``);
    * ``w < lower``: Russian roulette, survival with probability ``w / survival`` at weight
      ``survival`` (``copies = 1``, ``balance = -(survival - w)``), else ``copies = 0`` and
      ``balance = w``, the weight the roulette removed;
    * otherwise the photon goes on unchanged.

    ``balance`` is what the caller books as absorbed by roulette (a mean-zero correction, kept
    apart as ``roulette``). Unbiased: weight is conserved exactly by a split and in expectation by
    the roulette.
    """
    if w > upper:
        n = min(int(w / survival), max_split)
        if n <= room:
            return n, w / n, 0.0
        return 1, w, 0.0
    if w < lower:
        if uniform(rng) * survival < w:
            return 1, survival, -(survival - w)
        return 0, 0.0, w
    return 1, w, 0.0
