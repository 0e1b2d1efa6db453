"""Adjoint windows: FW-CADIS weight windows in depth and lateral position from a diffusion adjoint (issue 15).

By reciprocity, the importance of a photon at depth d = -z and lateral position (x, y) for a
surface bin b at (x_b, 0) is, to diffusion accuracy, the exitance at the bin due to a point
source at the photon: the half-space dipole (Farrell, Patterson & Wilson 1992; Jensen et al.
2001, eq. 5 with the real source at depth d),

    G(d, ρ) = 1/(4π) [ d (1 + σtr r1) e^(-σtr r1) / r1³ + (d + 2 z_b)(1 + σtr r2) e^(-σtr r2) / r2³ ],
    r1 = sqrt(ρ² + d²),  r2 = sqrt(ρ² + (d + 2 z_b)²),  z_b = 2 A D,  ρ = sqrt((x - x_b)² + y²),

with A = (1 + F_dr)/(1 - F_dr) and Egan & Hilgeman's fit of F_dr. FW-CADIS (Wagner, Peplow &
Mosher 2014) weights each bin's adjoint source by the inverse of its forward response, so that
the relative errors come out even across the bins:

    φ†(x, y, d) = Σ_b G(d, ρ_b) / R̂_b  +  w_total T(d) / R̂_total,

where R̂_b = G(d_s, |x_b - x_s|) is the same dipole seen from the first collision of the beam
(depth d_s = cos θt / σt', offset x_s = sin θt / σt'), T(d) = (e^(-σtr d) + e^(-σtr (d + 2 z_b)))/2
is the dipole's total escape from depth d, and the total counts like ``total_weight`` bins.
CADIS (Wagner & Haghighat 1998) then sets the window centres w̄ = R / φ†, R = ∫ q φ† (the
source's importance along the refracted beam, q(s) = σt e^(-σt s)), so that a photon is born
inside its window.

On a slab of thickness T (:class:`bssrdf_ref.geometry.Slab`) the importance has a term for each
face: the exitance at a top bin is the slab's diffusion Green's function, the image series of
Donner & Jensen 2005 (the multipole; zero fluence on the extrapolated planes z_b0 above the top and
z_bT below the bottom, L = T + z_b0 + z_bT),

    G_slab(d, ρ) = 1/(4π) Σ_k [ P(d + 2kL, ρ) + P(d + 2 z_b0 - 2kL, ρ) ],  P(a, ρ) = a (1 + κ r) e^(-κ r) / r³,

r = sqrt(ρ² + a²) (P odd in a; k = 0 is the dipole), and at a bottom bin the same seen from the
bottom (depth T - d, z_b0 and z_bT exchanged); each face's total escape is Σ_k of the poles'
plane integrals sgn(a) e^(-κ|a|)/2. Both faces' bins and both totals enter φ† with FW-CADIS's
weights, a bin only where its forward response reaches the target's floor
(:data:`RESPONSE_FLOOR`) and the bottom face's total only where one of its bins does (as the
target holds a face: :func:`montecarlo.precision.counted_sides`), so that a face the signal
hardly reaches does not take the windows. The
slab's decay rate is transport's far field, κ = σt/ν (:func:`~montecarlo.variance.eigenvalue.medium_nu`),
which the deep transmittance of a thick slab follows where diffusion's σtr does not (at α' = 0.5,
σtr = 1.22 σt' against 0.96 σt'). The mesh's depth spans the slab.

The windows live on a regular mesh in x, |y| and depth (:class:`DepthLateral`) over the plane
tally's reach; outside it a photon takes the nearest cell. Window [w̄/2, 2 w̄], survival w̄,
at most ``max_split`` copies per split; w̄ is clamped to [2^-``max_gain``, 2^``max_gain``] of
the launch weight, and the kernel stops splitting a photon's family once it has ``max_tracks``
tracks (the family is still rouletted, so nothing is biased).

* configuration: :class:`AdjointWindows`;
* kernel hook: :func:`depth_lateral_cell`, called through
  :func:`montecarlo.variance.hooks.collision_window`;
* registry entry: :data:`TECHNIQUE` (``"adjoint"``), and the window generator method ``"fw_cadis"``.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np
from numba import njit

from bssrdf_ref.fresnel import diffuse_reflectance_groenhuis
from bssrdf_ref.geometry import as_geometry

from .eigenvalue import medium_nu
from .technique import Technique
from .windows import CHECKPOINT, V_MESH, WeightWindows, WindowGenerator, register_mesh, valid_checkpoint_step

__all__ = ["AdjointWindows", "DepthLateral", "depth_lateral_cell", "dipole_green", "slab_green", "TECHNIQUE",
           "FAR_STEP", "RESPONSE_FLOOR"]

#: the forward response (per unit area, for a bin) below which a slab's bin or face total does not
#: drive the importance: the catalogue's target floor (profiles/scenes.toml)
RESPONSE_FLOOR = 1e-8

#: the checkpoint step, in mean free paths, of windows whose plane tally reaches beyond one
#: importance length ν/σt (:class:`AdjointWindows`), where ν/σt is longer: there the bins span
#: several of the far field's e-folds, and a photon that flies across a few mean free paths of
#: them is split on the way. Measured in target runs (benchmarks/heavy_tail.md, "A shorter step
#: where the tally reaches the far field"): the σa = 0.01 panels (ν = 5.8, 16 mfp) reach their
#: targets 1.1-1.7x sooner with 2 mfp than with ν, and sooner than with 1 mfp (at 45°: 16.3 s,
#: 21.6 s and 27.2 s, medians of four seeds)
FAR_STEP = 2.0

# mesh parameter slots in the kernel vector (after V_MESH)
M_X0, M_INV_DX, M_NX, M_INV_DY, M_NY, M_INV_DZ, M_NZ = range(7)


def _boundary_a(eta: float) -> float:
    """A = (1 + F_dr)/(1 - F_dr) with Egan & Hilgeman's fit of the diffuse Fresnel reflectance F_dr(η)
    (:func:`bssrdf_ref.fresnel.diffuse_reflectance_groenhuis`), 1 at η = 1."""
    f = diffuse_reflectance_groenhuis(eta) if eta != 1.0 else 0.0
    return (1.0 + f) / (1.0 - f)


def dipole_green(depth, rho, sigma_tr, zb):
    """Exitance at lateral distance ``rho`` from a unit point source at ``depth`` (module docstring)."""
    d = np.maximum(depth, 1e-6)
    rho2 = rho * rho
    return (_dipole_pole(d, rho2, sigma_tr) + _dipole_pole(d + 2.0 * zb, rho2, sigma_tr)) / (4 * math.pi)


def _dipole_pole(depth, rho2, sigma_tr):
    """One pole of :func:`dipole_green` times 4π, from the squared lateral distance ``rho2`` (odd in
    ``depth``: a pole above the face enters with its sign)."""
    r2 = rho2 + depth * depth
    r = np.sqrt(r2)
    return depth * (1 + sigma_tr * r) * np.exp(-sigma_tr * r) / (r2 * r)


def _image_count(kappa, period, reach) -> int:
    """Image pairs k = -K..K of the slab's series: K such that the first left out lies more than
    15 / κ beyond ``reach`` (its poles then weigh < e^-15 of the nearest), at most 64."""
    return int(min(64, max(1, math.ceil((15.0 / kappa + reach) / period))))


def slab_green(depth, rho, kappa, zb_near, zb_far, thickness):
    """Exitance at lateral distance ``rho`` on a face of a slab from a unit point source at ``depth``
    below that face (module docstring: the image series, ``zb_near`` the face's extrapolation
    distance and ``zb_far`` the other face's)."""
    d = np.maximum(depth, 1e-6)
    rho2 = rho * rho
    period = 2.0 * (thickness + zb_near + zb_far)
    k_max = _image_count(kappa, period, thickness + 2 * zb_near)
    out = 0.0
    for k in range(-k_max, k_max + 1):
        out = out + _dipole_pole(d + k * period, rho2, kappa) + _dipole_pole(d + 2.0 * zb_near - k * period, rho2,
                                                                             kappa)
    return out / (4 * math.pi)


def slab_escape(depth, kappa, zb_near, zb_far, thickness):
    """The total escape through a face of a slab from a unit point source at ``depth`` below it: the
    plane integral of :func:`slab_green`, which is the one-dimensional diffusion solution with zero
    fluence on the extrapolated planes, sinh(κ(T + z_b,far - d)) cosh(κ z_b,near) / sinh(κ L) (the
    image series summed in closed form; exact as κ -> 0, where it is (T + z_b,far - d) / L)."""
    d = np.clip(depth, 0.0, thickness)
    big_l = thickness + zb_near + zb_far
    a = thickness + zb_far - d
    if kappa * big_l < 1e-8:
        return a / big_l
    # sinh(κa) cosh(κb) / sinh(κL) in exponentials that cannot overflow (a + b <= L)
    b = zb_near
    num = np.exp(kappa * (a + b - big_l)) + np.exp(kappa * (a - b - big_l)) - np.exp(-kappa * (a - b + big_l)) \
        - np.exp(-kappa * (a + b + big_l))
    return num / (2.0 * (1.0 - math.exp(-2.0 * kappa * big_l)))


@dataclass(frozen=True)
class AdjointWindows(Technique):
    """FW-CADIS weight windows from the dipole adjoint (module docstring).

    Parameters (``None``: from the scene): ``nx``, ``ny``, ``nz`` mesh cells in x, |y| and depth;
    ``y_max``, ``depth_max`` the mesh's extent (default 4 and 8 transport mean free paths);
    ``r_min`` the distance from the entry point inside which bins do not drive the importance
    (default 0.5 mean free path, the catalogue's counted range); ``total_weight`` how many bins the
    total counts as (default 1); ``max_split`` copies per split; ``max_gain`` the clamp of the
    window centres in octaves; ``max_tracks`` tracks per photon family past which it is no longer
    split; ``checkpoint`` the flight, in importance lengths ν/σt (the far-field importance's
    e-folding length, :func:`~montecarlo.variance.eigenvalue.medium_nu`), after which a photon
    meets its window without a collision (None: at collisions only; recorded as the windows'
    ``checkpoint_step`` in mean free paths, :mod:`montecarlo.variance.windows`); ``far_step`` a
    shorter step, in mean free paths, for a plane tally that reaches beyond one importance length
    from the entry point (:data:`FAR_STEP`; None: ``checkpoint`` alone); ``at_reflections``
    whether a reflection at a face meets the window (None: on a slab, where a photon trapped by
    total internal reflection crosses many cells between collisions; recorded only when on).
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
    far_step: float | None = FAR_STEP
    at_reflections: bool | None = None

    name = "adjoint"

    geometries = ("halfspace", "slab")

    def resolve(self, medium, tallies, geometry=None) -> dict:
        """The mesh and weighting for ``medium`` and ``tallies`` in ``geometry`` (None: the
        half-space; on a slab the mesh's depth is the thickness unless given), validated."""
        name = tallies.plane_tally()
        plane = None if name is None else getattr(tallies, name)
        if plane is None:
            raise ValueError("adjoint windows need a plane-of-incidence tally (plane_nee, plane_strip or "
                             "plane_sector) to weight")
        mfp = medium.mean_free_path
        for name in ("nx", "ny", "nz", "max_split", "max_gain", "max_tracks"):
            v = getattr(self, name)
            lo = 2 if name == "max_split" else 1
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < lo:
                raise ValueError(f"adjoint {name} must be an integer >= {lo}; got {v!r}")
        if self.nx * self.ny * self.nz > 200_000:
            raise ValueError(f"adjoint mesh must have at most 200000 cells; got {self.nx * self.ny * self.nz}")
        g = as_geometry(geometry)
        depth = 8.0 * mfp if g.kind == "halfspace" else g.thickness
        out = {"x0": float(plane.x.start), "x1": float(plane.x.stop), "nx": int(self.nx),
               "y_max": 4.0 * mfp if self.y_max is None else float(self.y_max), "ny": int(self.ny),
               "depth_max": depth if self.depth_max is None else float(self.depth_max), "nz": int(self.nz),
               "r_min": 0.5 * mfp if self.r_min is None else float(self.r_min),
               "total_weight": float(self.total_weight), "max_split": int(self.max_split),
               "max_gain": int(self.max_gain), "max_tracks": int(self.max_tracks)}
        for name in ("y_max", "depth_max"):
            if not (math.isfinite(out[name]) and out[name] > 0):
                raise ValueError(f"adjoint {name} must be finite and > 0; got {out[name]}")
        for name in ("r_min", "total_weight"):
            if not (math.isfinite(out[name]) and out[name] >= 0):
                raise ValueError(f"adjoint {name} must be finite and >= 0; got {out[name]}")
        c = valid_checkpoint_step(self.checkpoint)
        try:
            far = valid_checkpoint_step(self.far_step)
        except ValueError:
            raise ValueError(f"adjoint far_step must be None or a number > 0 (mean free paths); "
                             f"got {self.far_step!r}") from None
        reflections = g.kind == "slab" if self.at_reflections is None else self.at_reflections
        if not isinstance(reflections, bool):
            raise ValueError(f"adjoint at_reflections must be None, True or False; got {self.at_reflections!r}")
        if reflections:
            out["at_reflections"] = True
        if c is None:
            return out
        nu = medium_nu(medium)
        step = c * nu
        if far is not None and max(abs(out["x0"]), abs(out["x1"])) > nu * mfp:
            step = min(step, far)
        return {**out, "checkpoint_step": step}

    def windows(self, medium, tallies, theta_i: float = 0.0, geometry=None) -> WeightWindows:
        """The FW-CADIS windows for ``medium`` and ``tallies`` in ``geometry`` (module docstring)."""
        return fw_cadis_windows(medium, tallies, theta_i, **self.resolve(medium, tallies, geometry),
                                geometry=geometry)


@register_mesh
@dataclass(frozen=True)
class DepthLateral:
    """A regular mesh in x (``nx`` cells over [x0, x1]), |y| (``ny`` over [0, y_max]) and depth
    (``nz`` over [0, depth_max]); cell index (ix ny + iy) nz + iz, points outside take the nearest cell."""

    x0: float
    x1: float
    nx: int
    y_max: float
    ny: int
    depth_max: float
    nz: int

    kind = "depth_lateral"

    @property
    def n_cells(self) -> int:
        return self.nx * self.ny * self.nz

    def axes(self):
        """(x, |y|, depth) of the cell centres along each axis, shaped (nx, 1, 1), (1, ny, 1) and
        (1, 1, nz) to broadcast to the mesh."""
        x = self.x0 + (np.arange(self.nx) + 0.5) * (self.x1 - self.x0) / self.nx
        y = (np.arange(self.ny) + 0.5) * self.y_max / self.ny
        d = (np.arange(self.nz) + 0.5) * self.depth_max / self.nz
        return x[:, None, None], y[None, :, None], d[None, None, :]

    def centres(self):
        """(x, |y|, depth) cell centres, each of shape (nx, ny, nz)."""
        return np.broadcast_arrays(*self.axes())

    def parameters(self) -> list[float]:
        return [self.x0, self.nx / (self.x1 - self.x0), float(self.nx), self.ny / self.y_max, float(self.ny),
                self.nz / self.depth_max, float(self.nz)]

    def to_dict(self) -> dict:
        return {"kind": self.kind, **asdict(self)}

    @classmethod
    def from_dict(cls, d: dict) -> "DepthLateral":
        return cls(**{k: v for k, v in d.items() if k != "kind"})


_BINS_AT_ONCE = 8


def _bin_sum(x, y, d, bins_x, weights, sigma_tr, zb):
    """Σ_b weights_b G(d, ρ_b) (:func:`dipole_green`), ρ_b = sqrt((x - x_b)² + y²), for ``x``, ``y``,
    ``d`` broadcast together; ρ² is formed on the broadcast of ``x`` and ``y`` alone, so a mesh whose
    depth is its own axis forms it once per lateral cell."""
    xb = np.asarray(bins_x, dtype=np.float64).reshape((-1,) + (1,) * np.ndim(x))
    w = np.asarray(weights, dtype=np.float64).reshape(xb.shape)
    out = 0.0
    for k in range(0, len(xb), _BINS_AT_ONCE):  # a block of bins at a time: temporaries that stay in cache
        rho = np.sqrt((x - xb[k:k + _BINS_AT_ONCE]) ** 2 + y * y)
        out = out + np.sum(dipole_green(d, rho, sigma_tr, zb) * w[k:k + _BINS_AT_ONCE], axis=0)
    return out


def slab_importance(medium, theta_i, mesh: DepthLateral, bins_x, total_weight, slab) -> tuple[np.ndarray, float]:
    """(φ† on the mesh's cell centres, the source importance R) on a slab (module docstring)."""
    st = math.sin(math.radians(theta_i)) / medium.eta
    ct = math.sqrt(max(1.0 - st * st, 0.0))
    kappa = medium.sigma_t / medium_nu(medium)
    big_d = medium.diffusion_coefficient
    t = slab.thickness
    zb = (2.0 * _boundary_a(medium.eta) * big_d, 2.0 * _boundary_a(slab.eta_of_side(medium.eta, "transmit")) * big_d)
    xb = np.asarray(bins_x, dtype=np.float64)
    area = 1.0  # the adjoint's bins are points: a floor per unit area
    d_s = min(ct * medium.mean_free_path, 0.5 * t)  # the first collision, inside the slab
    faces = []
    for near, far, depth_of in ((0, 1, lambda d: d), (1, 0, lambda d: t - d)):
        r_hat = slab_green(depth_of(d_s), np.abs(xb - st * d_s / max(ct, 1e-12)), kappa, zb[near], zb[far], t)
        q = np.where(r_hat / area >= RESPONSE_FLOOR, 1.0 / np.maximum(r_hat, 1e-300), 0.0)
        e_hat = float(slab_escape(depth_of(d_s), kappa, zb[near], zb[far], t))
        q_tot = total_weight / e_hat if near == 0 or np.any(q > 0) else 0.0  # as the target holds a face
        faces.append((near, far, depth_of, q, q_tot))

    def phi(x, y, d):
        out = 0.0
        for near, far, depth_of, q, q_tot in faces:
            for k in range(0, len(xb), _BINS_AT_ONCE):
                rho = np.sqrt((x - xb[k:k + _BINS_AT_ONCE].reshape((-1,) + (1,) * np.ndim(x))) ** 2 + y * y)
                w = q[k:k + _BINS_AT_ONCE].reshape((-1,) + (1,) * np.ndim(x))
                out = out + np.sum(slab_green(depth_of(d), rho, kappa, zb[near], zb[far], t) * w, axis=0)
            if q_tot > 0:
                out = out + q_tot * slab_escape(depth_of(d), kappa, zb[near], zb[far], t)
        return out

    x, y, d = mesh.axes()
    adj = phi(x, y, d)
    s_max = min(12.0 / medium.sigma_t, t / max(ct, 1e-12))  # the first-collision density along ω12, in the slab
    s = (np.arange(256) + 0.5) * s_max / 256
    q = medium.sigma_t * np.exp(-medium.sigma_t * s) * s_max / 256
    source = float(np.sum(q * phi(s * st, 0.0 * s, s * ct)) / np.sum(q))
    return adj, source


def importance(medium, theta_i, mesh: DepthLateral, bins_x, total_weight) -> tuple[np.ndarray, float]:
    """(φ† on the mesh's cell centres, the source importance R) of the module docstring."""
    st = math.sin(math.radians(theta_i)) / medium.eta
    ct = math.sqrt(max(1.0 - st * st, 0.0))
    sig_tr = max(medium.sigma_tr, 0.05 / medium.mean_free_path)
    zb = 2.0 * _boundary_a(medium.eta) * medium.diffusion_coefficient
    ell = medium.mean_free_path

    def phi(x, y, d):
        out = _bin_sum(x, y, d, bins_x, 1.0 / r_hat, sig_tr, zb)
        if total_weight > 0:
            out = out + total_weight * 0.5 * (np.exp(-sig_tr * d) + np.exp(-sig_tr * (d + 2 * zb))) / t_hat
        return out

    r_hat = dipole_green(ct * ell, np.abs(np.asarray(bins_x) - st * ell), sig_tr, zb)
    t_hat = 0.5 * (np.exp(-sig_tr * ct * ell) + np.exp(-sig_tr * (ct * ell + 2 * zb)))
    x, y, d = mesh.axes()
    adj = phi(x, y, d)
    s = (np.arange(256) + 0.5) * (12.0 / medium.sigma_t) / 256  # the first-collision density along ω12
    q = medium.sigma_t * np.exp(-medium.sigma_t * s) * (12.0 / medium.sigma_t) / 256
    source = float(np.sum(q * phi(s * st, 0.0 * s, s * ct)) / np.sum(q))
    return adj, source


def fw_cadis_windows(medium, tallies, theta_i, x0, x1, nx, y_max, ny, depth_max, nz, r_min, total_weight,
                     max_split, max_gain, max_tracks, checkpoint_step=None, geometry=None,
                     at_reflections=False) -> WeightWindows:
    """Windows [w̄/2, 2 w̄] with w̄ = R / φ† (module docstring), relative to the launch weight."""
    plane = getattr(tallies, tallies.plane_tally())
    edges = plane.x.edges
    xc = 0.5 * (edges[1:] + edges[:-1])
    bins = xc[np.abs(xc) >= r_min]
    mesh = DepthLateral(x0, x1, nx, y_max, ny, depth_max, nz)
    g = as_geometry(geometry)
    if g.kind == "slab":
        adj, source = slab_importance(medium, theta_i, mesh, bins, total_weight, g)
    else:
        adj, source = importance(medium, theta_i, mesh, bins, total_weight)
    centre = np.clip(source / adj, 2.0 ** -max_gain, 2.0 ** max_gain).reshape(-1)
    return WeightWindows(mesh, 0.5 * centre, upper_bound_ratio=4.0, survival_ratio=2.0, max_split=max_split,
                         max_stack=4096, max_tracks=max_tracks, checkpoint_step=checkpoint_step,
                         at_reflections=at_reflections)


WindowGenerator.register("fw_cadis", lambda medium, tallies, theta_i=0.0, geometry=None, **kw:
                         AdjointWindows(**kw).windows(medium, tallies, theta_i, geometry))


@njit(cache=True, inline="always")
def depth_lateral_cell(x, y, z, wv):
    """Cell of :class:`DepthLateral` for a photon at (x, y, z); ``wv`` is the kernel's window vector."""
    nx = int(wv[V_MESH + M_NX])
    ny = int(wv[V_MESH + M_NY])
    nz = int(wv[V_MESH + M_NZ])
    ix = min(max(int((x - wv[V_MESH + M_X0]) * wv[V_MESH + M_INV_DX]), 0), nx - 1)
    iy = min(int(abs(y) * wv[V_MESH + M_INV_DY]), ny - 1)
    iz = min(int(-z * wv[V_MESH + M_INV_DZ]), nz - 1)
    return (ix * ny + iy) * nz + iz


#: the registry entry (montecarlo.variance.TECHNIQUES)
TECHNIQUE = AdjointWindows
