"""Where emerging light is diffuse, on the stability grid (issue 31, part 3): the numbers (the
figures and the summary page: :mod:`reports.emergence_figures`).

Read from the stored angular runs (:mod:`profiles.emergence_runs`) only. For each cell:

- **Folded distributions** (:func:`fold`): the plane of incidence is a mirror plane (y -> -y,
  φo -> -φo), so each azimuth bin j and its mirror n - 1 - j hold one expected value; their mean,
  with the standard error of a mean of two (the halves come from different exits), halves the
  direction bins the noise spreads over. φo then runs over [0, π]: 0 forward (+x), π backward.
- **The L1 distance D to pbrt's S_w** per position bin (:func:`bssrdf_ref.emergence.l1_to_diffuse`,
  a parametric bootstrap for its error bar and its noise bias) in two forms
  (:func:`distance_to_diffuse`): ``"resolved"`` over (μo, φo), the issue's measure, and
  ``"averaged"`` over μo alone after averaging over φo (S_w's own variable: does the light leave
  with S_w's θo shape, whatever its azimuth?).
- **Diffuse beyond** (:func:`bssrdf_ref.emergence.diffuse_beyond`) over the position bins that are
  *measured* (:func:`measured`): light in the bin, and its direction bins flagged heavy-tailed (whose
  error bars are not to be trusted, DESIGN §3) holding at most :data:`FLAGGED_SHARE` of its light.
  Moving a share s of the light anywhere changes D by at most 2 s, so such a bin's D is good to
  about 2%; the flags sit in the direction bins with little light (grazing exits far from the beam
  at low albedo, relative errors of 10-100%). The *reach* is the farthest |x| measured. A ``"never"`` answer is
  *decided* where, at the reach, the worse side's bias-corrected D clears the tolerance by
  :data:`DECISIVE` standard errors; a ``"crossing"`` meets the issue's precision where its
  bootstrap error is at most :data:`PRECISION` of the distance and fewer than :data:`MAX_NEVER`
  of the draws never cross.
- **Radiance of a separable model** (:func:`radiance_errors`): S_w(ωo) Rd_model(x), i.e. the bin
  density Rd_model[k] q̄[i, j] (q̄ = :func:`bssrdf_ref.emergence.diffuse_shape`), against the traced
  density per bin; RMS relative error over the bins with |x| in :data:`X_RANGE` whose traced
  relative standard error is under :data:`MAX_REL_STDERR` and which are not flagged. Rd_model is the
  model's bin average on the map scene's reference bins, which are the run's bins (checked: like
  with like), from the report's :class:`reports.common.Evaluator`. The traced exitance itself times
  S_w (``TRACED``) is the floor any separable model meets: the angular assumption alone.

Examples
--------
>>> import numpy as np
>>> from montecarlo import ExitAngles
>>> v = np.ones((1, 2, 4)); v[0, :, 0] = 3.0                      # bin 0 and its mirror 3 differ
>>> a = ExitAngles("x", np.array([0.0, 1.0]), 0.5, np.linspace(0, 1, 3), np.linspace(-np.pi, np.pi, 5),
...                v, 0.1 * v, np.zeros(v.shape, bool))
>>> f = fold(a)
>>> f.value[0, 0].tolist(), [round(float(p), 4) for p in f.phi_edges]  # bins [0, π/2] and [π/2, π]
([1.0, 2.0], [0.0, 1.5708, 3.1416])
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from bssrdf_ref import emergence as em

__all__ = ["TOLERANCE", "FLAGGED_SHARE", "DECISIVE", "PRECISION", "MAX_NEVER", "N_BOOT", "X_RANGE", "MAX_REL_STDERR", "FORMS",
           "TRACED", "Folded", "fold", "azimuth_average", "flagged_share", "measured", "CellDistance", "distance_to_diffuse",
           "RadianceError", "radiance_errors", "cell_params", "collect", "companion"]

TOLERANCE = em.TOLERANCE
#: the largest share of a position bin's light its heavy-tailed direction bins may hold for it to be measured
FLAGGED_SHARE = 0.01
#: standard errors by which a "never" clears the tolerance at the reach to be decided
DECISIVE = 3.0
#: the issue's precision goal for a finite diffuse-beyond distance (relative standard error)
PRECISION = 0.10
#: the share of bootstrap draws that may never cross for a finite distance to count as precise
MAX_NEVER = 0.05
#: bootstrap draws of the L1 distances
N_BOOT = 400
#: the |x| range (mean free paths) of the radiance comparison: the stability maps'
X_RANGE = (0.5, 8.0)
#: the traced relative standard error under which a bin enters the radiance comparison
MAX_REL_STDERR = 0.10
#: the two forms of the distance: over (μo, φo), and over μo after averaging φo
FORMS = ("resolved", "averaged")
#: the name of the separable radiance built on the traced exitance itself
TRACED = "traced-rd"


@dataclass(frozen=True)
class Folded:
    """Direction-by-position densities folded over the mirror y -> -y: (n_pos, n_mu, n_phi) over
    φo in [0, π] (``phi_edges``), with standard errors and flags (a folded bin is flagged when
    either half is)."""

    value: np.ndarray
    stderr: np.ndarray
    heavy_tail: np.ndarray
    x_edges: np.ndarray
    mu_edges: np.ndarray
    phi_edges: np.ndarray

    @property
    def x(self) -> np.ndarray:
        return 0.5 * (self.x_edges[1:] + self.x_edges[:-1])

    @property
    def widths(self) -> np.ndarray:
        """Δμ Δφ of each direction bin."""
        return np.diff(self.mu_edges)[:, None] * np.diff(self.phi_edges)[None, :]

    def exitance(self) -> tuple[np.ndarray, np.ndarray]:
        """(Rd per position bin, its standard error) over the folded half: Σ value Δμ Δφ times 2."""
        w = self.widths
        return 2.0 * np.einsum("kij,ij->k", self.value, w), 2.0 * np.sqrt(np.einsum("kij,ij->k", self.stderr ** 2, w ** 2))


def fold(angles) -> Folded:
    """Mirror-fold a plane-of-incidence :class:`montecarlo.ExitAngles` (module docstring)."""
    if angles.position != "x":
        raise ValueError(f"fold takes plane-of-incidence bins (position 'x'); got {angles.position!r}")
    n = angles.value.shape[2]
    phi = np.asarray(angles.phi_edges, dtype=float)
    if n % 2 or not np.allclose(phi, -phi[::-1], rtol=0, atol=1e-12):
        raise ValueError("fold needs an even number of azimuth bins symmetric about phi = 0")
    h = n // 2
    v, s, f = angles.value, angles.stderr, angles.heavy_tail
    return Folded(value=0.5 * (v[:, :, h:] + v[:, :, h - 1::-1]),
                  stderr=0.5 * np.sqrt(s[:, :, h:] ** 2 + s[:, :, h - 1::-1] ** 2),
                  heavy_tail=f[:, :, h:] | f[:, :, h - 1::-1], x_edges=np.asarray(angles.position_edges, float),
                  mu_edges=np.asarray(angles.mu_edges, float), phi_edges=phi[h:])


def azimuth_average(f: Folded) -> Folded:
    """The φo average of each μo bin: one azimuth bin over [0, π]."""
    dphi = np.diff(f.phi_edges)
    span = f.phi_edges[-1] - f.phi_edges[0]
    return Folded(value=(np.einsum("kij,j->ki", f.value, dphi) / span)[:, :, None],
                  stderr=(np.sqrt(np.einsum("kij,j->ki", f.stderr ** 2, dphi ** 2)) / span)[:, :, None],
                  heavy_tail=np.any(f.heavy_tail, axis=2, keepdims=True), x_edges=f.x_edges, mu_edges=f.mu_edges,
                  phi_edges=np.array([f.phi_edges[0], f.phi_edges[-1]]))


def flagged_share(f: Folded) -> np.ndarray:
    """Per position bin: the share of its light in direction bins flagged heavy-tailed (NaN without light)."""
    light = f.value * f.widths
    tot = np.einsum("kij->k", light)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(tot > 0, np.einsum("kij->k", np.where(f.heavy_tail, light, 0.0)) / tot, np.nan)


def measured(f: Folded) -> np.ndarray:
    """Per position bin: light in it, and at most :data:`FLAGGED_SHARE` of it in heavy-tailed direction bins."""
    share = flagged_share(f)
    return np.isfinite(share) & (share <= FLAGGED_SHARE)


@dataclass(frozen=True)
class CellDistance:
    """One cell's L1 distances to S_w (``form`` :data:`FORMS`) and what they say.

    ``x`` the position bins' centres; ``l1`` the :class:`bssrdf_ref.emergence.L1Distance` of every
    bin; ``used`` the measured bins (:func:`measured`); ``beyond`` the
    :class:`bssrdf_ref.emergence.DiffuseBeyond` over them; ``reach`` the farthest |x| measured;
    ``outer`` (D, stderr, bias, x) of the worse side at the reach; ``z`` how many standard errors
    its bias-corrected D lies above the tolerance; ``verdict`` one of ``"diffuse beyond"``,
    ``"everywhere"``, ``"never"`` (decided), ``"undecided"`` (a "never" within :data:`DECISIVE`
    standard errors, a crossing less precise than :data:`PRECISION`, an "everywhere" with a bin
    within :data:`DECISIVE` standard errors of the tolerance), ``"no light"``.
    """

    form: str
    x: np.ndarray
    l1: em.L1Distance
    used: np.ndarray
    beyond: em.DiffuseBeyond
    reach: float
    outer: tuple
    z: float
    verdict: str

    @property
    def precision(self) -> float:
        """Relative standard error of a finite diffuse-beyond distance (NaN otherwise)."""
        b = self.beyond
        return b.stderr / b.distance if b.status == "crossing" and b.distance > 0 else math.nan


def _subset(l1: em.L1Distance, use: np.ndarray) -> em.L1Distance:
    return em.L1Distance(l1.distance[use], l1.stderr[use], l1.bias[use], l1.draws[:, use])


def _verdict(b: em.DiffuseBeyond, z: float, l1: em.L1Distance) -> str:
    """The cell's answer (:class:`CellDistance`) from the diffuse-beyond construction ``b`` over the
    measured bins ``l1``, and ``z`` at the reach."""
    if b.status == "never":
        return "never" if z >= DECISIVE else "undecided"
    if b.status == "crossing":
        ok = math.isfinite(b.stderr) and b.stderr <= PRECISION * b.distance and b.never_fraction < MAX_NEVER
        return "diffuse beyond" if ok else "undecided"
    if b.status == "everywhere":  # every measured bin below the tolerance by DECISIVE standard errors
        ok = np.all(l1.distance - l1.bias + DECISIVE * l1.stderr <= TOLERANCE)
        return "everywhere" if ok else "undecided"
    return b.status  # "no light"


def distance_to_diffuse(run, form: str = "resolved", n_boot: int = N_BOOT) -> CellDistance:
    """The L1 distances of a stored run (:class:`profiles.emergence_runs.AngularRun`) to S_w in
    ``form`` (:data:`FORMS`), and the diffuse-beyond distance over its measured bins."""
    if form not in FORMS:
        raise ValueError(f"form must be one of {', '.join(FORMS)}; got {form!r}")
    f = fold(run.angles("all"))
    ok = measured(f)  # both forms on the same bins: the flags' share of the light, direction by direction
    if form == "averaged":
        f = azimuth_average(f)
    l1 = em.l1_to_diffuse(f.value, f.stderr, f.mu_edges, f.phi_edges, run.eta, n_boot=n_boot)
    used = ok & np.isfinite(l1.distance)
    r = np.abs(f.x)
    if not used.any():
        nothing = em.DiffuseBeyond(math.nan, math.nan, math.nan, "no light", TOLERANCE)
        return CellDistance(form, f.x, l1, used, nothing, math.nan, (math.nan,) * 4, math.nan, "no light")
    beyond = em.diffuse_beyond(r[used], _subset(l1, used))
    reach = float(r[used].max())
    at = np.nonzero(used & (r == reach))[0]
    k = at[np.argmax(l1.distance[at])]
    outer = (float(l1.distance[k]), float(l1.stderr[k]), float(l1.bias[k]), float(f.x[k]))
    se = outer[1] if outer[1] > 0 else math.nan
    z = (outer[0] - outer[2] - TOLERANCE) / se
    return CellDistance(form, f.x, l1, used, beyond, reach, outer, float(z), _verdict(beyond, z, _subset(l1, used)))


@dataclass(frozen=True)
class RadianceError:
    """RMS relative error of a separable radiance against the traced one over ``bins`` bins, and the
    RMS relative standard error of the traced bins used (``noise``: the RMS a perfect model would
    show from the tracer's noise alone). NaN with ``bins`` = 0 when no bin qualifies."""

    rms: float
    bins: int
    noise: float


def radiance_errors(f: Folded, rd, eta: float, x_range=X_RANGE, max_rel_stderr: float = MAX_REL_STDERR
                    ) -> RadianceError:
    """S_w(ωo) Rd[k], as bin densities Rd[k] q̄[i, j], against the folded traced densities ``f``
    (module docstring); ``rd`` one exitance per position bin (a model's bin averages)."""
    rd = np.asarray(rd, dtype=float)
    if rd.shape != (f.value.shape[0],):
        raise ValueError(f"rd must have one value per position bin ({f.value.shape[0]}); got shape {rd.shape}")
    q = em.diffuse_shape(f.mu_edges, f.phi_edges, eta)
    pred = rd[:, None, None] * q[None]
    v, s = f.value, f.stderr
    ax = np.abs(f.x)[:, None, None]
    use = (ax >= x_range[0]) & (ax <= x_range[1]) & (v > 0) & (s < max_rel_stderr * v) & ~f.heavy_tail
    use = use & np.ones(v.shape, dtype=bool)
    if not use.any():
        return RadianceError(math.nan, 0, math.nan)
    with np.errstate(invalid="ignore"):
        rel = np.where(np.isfinite(pred), pred / np.where(use, v, 1.0) - 1.0, np.inf)[use]
    return RadianceError(float(np.sqrt(np.mean(rel ** 2))), int(use.sum()), float(np.sqrt(np.mean((s[use] / v[use]) ** 2))))


def cell_params(name: str) -> tuple[float, float, float]:
    """(α', θi, η) of a map scene."""
    import profiles

    sc = profiles.scene(name)
    return sc.medium.albedo_reduced, sc.theta_i, sc.medium.eta


def collect(data_dir=None) -> dict:
    """Every cell of the grid: {name: {"params", "run" (or None), "missing" (why), form: CellDistance}}."""
    from profiles import emergence_runs as er

    runs = er.stored_cells(er.EMERGENCE_DIR if data_dir is None else data_dir)
    out = {}
    for name, run in runs.items():
        rec = {"params": cell_params(name), "run": None, "missing": None}
        if isinstance(run, str):
            rec["missing"] = run
        else:
            rec["run"] = run
            for form in FORMS:
                rec[form] = distance_to_diffuse(run, form)
        out[name] = rec
    return out


def companion(ev, cells: dict) -> dict:
    """{(model or TRACED, cell): {"status", "radiance" (RadianceError), "exitance" (the stability
    map's RMS)}} for every model of ``ev`` and the traced exitance times S_w. A model's Rd is its bin
    average on the map reference (``ev.curve``); a reference whose bins are not the run's is an error."""
    out = {}
    for name, rec in cells.items():
        run = rec["run"]
        if run is None:
            for m in (*ev.models, TRACED):
                out[(m, name)] = {"status": "no run", "radiance": None, "exitance": None}
            continue
        f = fold(run.angles("all"))
        out[(TRACED, name)] = {"status": "ok", "radiance": radiance_errors(f, f.exitance()[0], run.eta),
                               "exitance": None}
        ref = ev.refs.get(name)
        if ref is not None and (not np.allclose(ref.x_edges, f.x_edges, rtol=0, atol=1e-9)
                                or not math.isclose(ref.strip_width, run.definition["width"])):
            raise ValueError(f"{name}: the reference's bins are not the angular run's (like with like)")
        for m in ev.models:
            st = ev.status(m, name)
            if st != "ok":
                out[(m, name)] = {"status": st, "radiance": None, "exitance": None}
                continue
            c = ev.comparison(m, name)
            out[(m, name)] = {"status": "ok", "radiance": radiance_errors(f, ev.curve(m, name), run.eta),
                              "exitance": c.rms_rel_error}
    return out
