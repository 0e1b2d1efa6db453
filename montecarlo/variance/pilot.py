"""Pilot windows: weight windows from pilot rounds of the tracer itself (issue 15).

A forward weight-window generator: the workflow of OpenMC's ``WeightWindowGenerator(method=
"magic")`` (windows from a forward run of the tracer itself, cells with too few samples left to
a fallback), with the importance estimate of MCNP's generator (Booth 1982, "Importance
estimation in forward Monte Carlo calculations"; Booth & Hendricks 1984) and the bin weighting
of FW-CADIS (Wagner, Peplow & Mosher 2014), aimed at an even relative error over the counted
bins and the total. MAGIC itself (Davis & Turner 2011) sets the lower bounds to φ / (2 max φ)
from a flux mesh tally, which evens the track population over the whole mesh; here only the
surface bins count, so the importance is measured for them instead. On the x, |y|, depth mesh
of :class:`~montecarlo.variance.adjoint.DepthLateral`:

1. **Round 0** runs with the prior windows (the dipole FW-CADIS windows of
   :class:`~montecarlo.variance.adjoint.AdjointWindows`, so that the far bins get tracks). From
   its reduced tallies the forward responses R̂_b of the plane bins and R̂_T of the total are
   measured, and each bin's score is weighted q_b = 1 / R̂_b (bins with R̂_b / area below the
   target's floor, or within ``r_min`` of the entry point, weigh 0), the total's q_T =
   ``total_weight`` / R̂_T.
2. **Round 1** runs with the same windows and the importance tally on: the kernel keeps, per
   collision, the cell, the photon's weight w_j and the photon family's weighted score so far; an
   escape at (x, y) adds w (q_T + q_b(x) [|y| <= half the strip width]) to the family's score; a
   visit is closed once none of its descendants (copies split after it) waits on the stack, and
   adds its future score S_j and w_j to its cell. The importance of a cell is
   I(c) = Σ S_j / Σ w_j over its visits (the expected weighted score per unit weight, Booth's
   estimate), and that of the source I_s = Σ S / Σ w0 over the photons.
3. **Rounds 2 on** run with windows [w̄/2, 2 w̄], w̄(c) = I_s / I(c) (CADIS's centre R/φ†, a
   photon born inside its window), clamped to [2^-``max_gain``, 2^``max_gain``]. A cell with
   fewer than ``min_visits`` visits or no score takes the importance of its block of 2 x 2 x 2
   cells when that has them, else the prior's, scaled to the pilot's by the median ratio over
   the cells estimated; no centre moves more than 2^``trust`` from the prior's.
4. With ``relearn = m`` > 0, rounds 2 to m + 1 also keep the importance tally on (with the
   learnt windows and bin weights from the sums of all rounds so far), and after each of them
   the windows are learnt again, as in step 3, from the importance tallied over all rounds
   since round 1. A target run's pilot rounds are as small as its first round (a fixed number
   of photons, whatever the scene's cost), so the windows of step 3 rest on few visits where
   photons are cheap; the target run's later rounds grow geometrically, and relearning after
   them lets the windows rest on many times more. Importance sums from rounds with different
   windows pool: Booth's estimate is the weighted future score per unit weight, whatever game
   the photons played.

Unbiased: within a round the windows are fixed before its first photon (the kernel reads a copy
of them), and the windows of round k+1 are a function of the sums of rounds <= k reduced over
all batches in batch order; a window changes variances only. Every round's tallies are kept: a
round's batches are independent given its windows and unbiased for any windows, so the batch
sums over all rounds stay uncorrelated with equal means and the batch-means errors stand
(tests/montecarlo/test_pilot.py). The windows are computed from the reduced sums alone, so one
seed gives the same windows, and the same tallies, at any thread or worker count.

* configuration: :class:`PilotWindows` (``"pilot"``); its ``after_round`` hook is what
  :func:`montecarlo.simulate.run_rounds` calls after each round;
* kernel hook: :func:`exit_importance`, :func:`close_visits` (the importance tally of round 1;
  the windows use :func:`~montecarlo.variance.adjoint.depth_lateral_cell` through
  :func:`montecarlo.variance.hooks.collision_window`);
* registry entry: :data:`TECHNIQUE`, and the window generator method ``"forward"``.

The pilot block of the kernel window vector (from the slot its header's ``V_PILOT`` names, after
the bounds): ``[x0, dx, nx, half width, faces, q_T, q_0 ... q_{nx-1}]``, the plane bins' geometry
and the weights of the top face, then on a slab (faces = 2) ``q'_T, q'_0 ... q'_{nx-1}``, the
bottom face's (its plane bins and its total, weighted as the top's). On a slab the prior is the
slab's adjoint (:mod:`~montecarlo.variance.adjoint`), whose mesh spans the thickness.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from ..tallies import tally_name
from .adjoint import AdjointWindows, DepthLateral
from .technique import Technique
from .windows import CHECKPOINT, V_PILOT, WeightWindows, WindowGenerator, kernel_window_vector

__all__ = ["PilotWindows", "PilotHook", "pilot_windows", "exit_importance", "close_visits", "importance_on",
           "VISITS", "TECHNIQUE"]

#: most open visits kept per photon family; later collisions of a longer chain are not tallied
#: (the importance estimate then misses them; the tallies are untouched)
VISITS = 4096

# slots of the pilot block, after the bounds; a face's weights start at Q_TOTAL + face (nx + 1)
Q_X0, Q_DX, Q_NX, Q_HW, Q_FACES, Q_TOTAL = range(6)


@dataclass(frozen=True)
class PilotWindows(Technique):
    """Windows from pilot rounds of the tracer (module docstring).

    Parameters: the mesh, weighting and clamps of :class:`~montecarlo.variance.adjoint.AdjointWindows`
    (``nx``, ``ny``, ``nz``, ``y_max``, ``depth_max``, ``r_min``, ``total_weight``, ``max_split``,
    ``max_gain``, ``max_tracks``, ``checkpoint``, ``at_reflections``: the prior's and the pilot's); ``pilot_fraction`` the share of a
    fixed photon budget each of the two pilot rounds gets (in (0, 0.4]; a target run's rounds
    are sized by its target); ``min_visits`` the visits a cell needs before its own importance is
    used (>= 1); ``trust`` how far, in octaves, the pilot may move a window centre from the
    prior's (a cell's importance estimated from few scores is heavy-tailed, and an importance
    underestimated by 2^k lets a photon there grow 2^k heavier than its neighbours).
    """

    nx: int = 66
    ny: int = 8
    nz: int = 16
    y_max: float | None = None
    depth_max: float | None = None
    r_min: float | None = None
    total_weight: float = 1.0
    max_split: int = 16
    max_gain: int = 20
    max_tracks: int = 4096
    checkpoint: float | None = CHECKPOINT
    pilot_fraction: float = 0.1
    min_visits: int = 50
    trust: float = 3.0
    relearn: int = 2
    at_reflections: bool | None = None

    name = "pilot"
    geometries = ("halfspace", "slab")
    #: rounds the windows are learnt from (a target run gives each the first round's photons)
    pilot_rounds = 2

    def prior(self) -> AdjointWindows:
        """The windows of the pilot rounds: the dipole FW-CADIS windows on the same mesh, with every
        option the two share (:data:`PRIOR_OPTIONS`) and no far step."""
        return AdjointWindows(**{k: getattr(self, k) for k in PRIOR_OPTIONS}, far_step=None)

    def resolve(self, medium, tallies, geometry=None) -> dict:
        """The prior's parameters and the pilot's, validated."""
        out = self.prior().resolve(medium, tallies, geometry)
        f = self.pilot_fraction
        if isinstance(f, bool) or not isinstance(f, (int, float)) or not (math.isfinite(f) and 0.0 < f <= 0.4):
            raise ValueError(f"pilot pilot_fraction must be in (0, 0.4]; got {f!r}")
        v = self.min_visits
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 1:
            raise ValueError(f"pilot min_visits must be an integer >= 1; got {v!r}")
        t = self.trust
        if isinstance(t, bool) or not isinstance(t, (int, float)) or not (math.isfinite(t) and 0 <= t <= 30):
            raise ValueError(f"pilot trust must be in [0, 30] octaves; got {t!r}")
        r = self.relearn
        if isinstance(r, bool) or not isinstance(r, (int, np.integer)) or not 0 <= r <= 16:
            raise ValueError(f"pilot relearn must be an integer in [0, 16] (rounds); got {r!r}")
        out = {**out, "pilot_fraction": float(f), "min_visits": int(v), "trust": float(t)}
        return {**out, "relearn": int(r)} if r else out

    def windows(self, medium, tallies, theta_i: float = 0.0, geometry=None) -> WeightWindows:
        """The windows of the pilot rounds (the prior's); later rounds' come from :class:`PilotHook`."""
        self.resolve(medium, tallies, geometry)
        return self.prior().windows(medium, tallies, theta_i, geometry)

    def round_sizes(self, photons: int, batches: int) -> list[int]:
        """A fixed budget of ``photons`` in rounds: two pilots of ``pilot_fraction`` each, ``relearn``
        more of the same size, the rest."""
        n = max(int(round(self.pilot_fraction * photons)), batches)
        k = 2 + self.relearn
        rest = photons - k * n
        return [n] * k + [rest] if rest >= batches else [photons]

    def after_round(self, plan) -> "PilotHook":
        """The hook of :func:`montecarlo.simulate.run_rounds` that turns the pilot rounds into windows."""
        return PilotHook(self, plan)


#: the options a pilot gives its prior (the fields of both configurations)
PRIOR_OPTIONS = tuple(sorted(set(PilotWindows.__dataclass_fields__) & set(AdjointWindows.__dataclass_fields__)))


def _plane(tallies):
    name = tallies.plane_tally()
    return name, getattr(tallies, name)


class PilotHook:
    """``after_round(k, sums, n_b, imp) -> new window vector or None`` for :class:`PilotWindows`.

    After round 0: the bin weights (module docstring, step 1) and the importance tally switched
    on for round 1. After round 1: the windows of step 3, kept as :attr:`windows` (None before);
    after rounds 2 to ``relearn`` + 1, those windows learnt again (step 4).
    """

    def __init__(self, cfg: PilotWindows, plan):
        self.cfg = cfg
        self.plan = plan
        self.params = cfg.resolve(plan.medium, plan.tallies, plan.geometry)
        self.prior = cfg.windows(plan.medium, plan.tallies, plan.theta_i, plan.geometry)
        self.windows: WeightWindows | None = None
        self._used: list = [([], self.prior)]
        self._imp = None  # the importance tallied so far (rounds 1 on), summed over batches

    def used(self) -> list:
        """[(rounds, WeightWindows)]: the windows each round ran with."""
        return [(list(r), w) for r, w in self._used if r]

    def __call__(self, k: int, sums: dict, n_b, imp) -> np.ndarray | None:
        self._used[-1][0].append(k)
        photons = float(np.sum(n_b))
        if k == 0:
            return self.with_importance_tally(self.prior, sums, photons)
        last = 1 + self.params.get("relearn", 0)
        if 1 <= k <= last:
            round_imp = np.sum(imp, axis=0)
            self._imp = round_imp if self._imp is None else self._imp + round_imp
            self.windows = pilot_windows(self.prior, self._imp, self.params)
            self._used.append(([], self.windows))
            if k == last:
                return self.windows.vector()
            return self.with_importance_tally(self.windows, sums, photons)
        return None

    def with_importance_tally(self, windows: WeightWindows, sums: dict, photons: float) -> np.ndarray:
        """The kernel vector of ``windows`` with the pilot block appended (the importance tally on)."""
        return kernel_window_vector(windows, pilot=self.score_weights(sums, photons))

    def score_weights(self, sums: dict, photons: float) -> np.ndarray:
        """The pilot block (module docstring) from the per-batch sums of the rounds so far."""
        name, plane = _plane(self.plan.tallies)
        edges = plane.x.edges
        xc = 0.5 * (edges[1:] + edges[:-1])
        half = 0.5 * getattr(plane, "width", 0.0) if name != "plane_sector" else 0.0
        sides = self.plan.geometry.sides
        head = [float(edges[0]), float(edges[1] - edges[0]), float(len(xc)), half, float(len(sides))]
        return np.concatenate([head] + [self.face_weights(sums, photons, side) for side in sides])

    def face_weights(self, sums: dict, photons: float, side: str) -> np.ndarray:
        """``[q_T, q_0 ... q_{nx-1}]`` of the face of ``side`` (module docstring, step 1); the bottom
        face's total weighs only where one of its bins does (as the target holds a face)."""
        name, plane = _plane(self.plan.tallies)
        edges = plane.x.edges
        xc = 0.5 * (edges[1:] + edges[:-1])
        r_hat = np.sum(sums[tally_name(name, side)], axis=(0, 1)) / photons  # per photon, all orders
        t_hat = float(np.sum(sums[tally_name("total", side)])) / photons
        area = plane.area()
        floor = 0.0 if self.plan.target is None else self.plan.target.floor
        counted = (np.abs(xc) >= self.params["r_min"]) & (r_hat > 0) & (r_hat / area >= floor)
        q = np.where(counted, 1.0 / np.where(r_hat > 0, r_hat, 1.0), 0.0)
        if np.any(counted):  # bins the pilot did not reach, beyond the reached ones: the largest weight
            reach = (np.abs(xc) >= self.params["r_min"]) & (r_hat == 0)
            q[reach] = q[counted].max()
        weighs = t_hat > 0 and (side == "reflect" or bool(np.any(counted)))
        q_tot = self.params["total_weight"] / t_hat if weighs else 0.0
        return np.concatenate([[q_tot], q])


def pilot_windows(prior: WeightWindows, imp: np.ndarray, params: dict) -> WeightWindows:
    """Windows [w̄/2, 2 w̄], w̄ = I_s / I(c), from the importance tally ``imp`` (3, cells + 1)
    summed over batches (module docstring, step 3); ``prior`` supplies the mesh and the fallback.

    A cell with fewer than ``min_visits`` visits takes the importance of its block of 2 x 2 x 2
    cells when that has them, else the prior's; every centre stays within 2^``trust`` of the prior's."""
    n = prior.mesh.n_cells
    src = imp[0, n] / imp[1, n] if imp[1, n] > 0 else 0.0
    prior_imp = 1.0 / (2.0 * prior.lower_bounds)  # ∝ φ† of the prior (its centre is R / φ†)
    importance = np.zeros(n)
    done = np.zeros(n, dtype=bool)
    for f in (1, 2):
        own, good = _blocked(prior.mesh, imp[:, :n], f, params["min_visits"])
        use = good & ~done
        importance[use] = own[use]
        done |= good
    if src <= 0 or not np.any(done):  # nothing scored: the prior stands
        centre = 2.0 * prior.lower_bounds
    else:
        scale = float(np.median(importance[done] / prior_imp[done]))
        importance = np.where(done, importance, scale * prior_imp)
        centre = src / importance
    trust = 2.0 ** params["trust"]  # the pilot corrects the prior by at most this factor either way
    centre = np.clip(centre, 2.0 * prior.lower_bounds / trust, 2.0 * prior.lower_bounds * trust)
    g = params["max_gain"]
    centre = np.clip(centre, 2.0 ** -g, 2.0 ** g)
    return prior.with_bounds(0.5 * centre)


def _blocked(mesh: DepthLateral, imp: np.ndarray, f: int, min_visits: int) -> tuple[np.ndarray, np.ndarray]:
    """(importance, enough visits) per cell from the sums over its block of f x f x f cells."""
    ix, iy, iz = np.unravel_index(np.arange(mesh.n_cells), (mesh.nx, mesh.ny, mesh.nz))
    shape = (-(-mesh.nx // f), -(-mesh.ny // f), -(-mesh.nz // f))
    block = np.ravel_multi_index((ix // f, iy // f, iz // f), shape)
    sums = np.zeros((3, int(np.prod(shape))))
    for r in range(3):
        np.add.at(sums[r], block, imp[r])
    score, weight, visits = sums[:, block]
    good = (visits >= min_visits) & (score > 0) & (weight > 0)
    return np.where(good, score / np.where(weight > 0, weight, 1.0), 0.0), good


WindowGenerator.register("forward", lambda medium, tallies, theta_i=0.0, geometry=None, **kw:
                         PilotWindows(**kw).windows(medium, tallies, theta_i, geometry))


@njit(cache=True, inline="always")
def importance_on(wp):
    """True when the window vector ``wp`` carries a pilot block (the importance tally is on)."""
    return wp[V_PILOT] != 0.0


@njit(cache=True, inline="always")
def exit_importance(face, x, y, wp):
    """Weighted score per unit weight of an escape through ``face`` at (x, y): the face's q_T, plus
    its q_b when (x, y) is in plane bin b; 0 through a face the block has no weights for."""
    q0 = int(wp[V_PILOT])
    if face >= int(wp[q0 + Q_FACES]):
        return 0.0
    nx = int(wp[q0 + Q_NX])
    base = q0 + Q_TOTAL + face * (nx + 1)
    out = wp[base]
    if abs(y) <= wp[q0 + Q_HW]:
        k = int(math.floor((x - wp[q0 + Q_X0]) / wp[q0 + Q_DX]))
        if 0 <= k < nx:
            out += wp[base + 1 + k]
    return out


@njit(cache=True, inline="always")
def close_visits(visits, n_vis, depth, score, imp):
    """Close the open visits made when more than ``depth`` copies waited (none of their descendants
    waits any more): each adds its future score and weight to its cell of ``imp``; returns the
    visits still open. ``depth = -1`` closes all (the family is done)."""
    while n_vis > 0 and visits[n_vis - 1, 3] > depth:
        n_vis -= 1
        c = int(visits[n_vis, 0])
        imp[0, c] += score - visits[n_vis, 2]
        imp[1, c] += visits[n_vis, 1]
        imp[2, c] += 1.0
    return n_vis


#: the registry entry (montecarlo.variance.TECHNIQUES)
TECHNIQUE = PilotWindows
