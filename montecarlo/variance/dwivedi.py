"""Dwivedi walk: directions and free paths biased toward the surface, mixed with classical sampling
by one-sample MIS, inside weight windows that bound the weights the biasing lets drift (issue 15).

Far from the surface of a half-space the importance of a photon at depth d = -z moving with
direction cosine μ = uz toward the surface (the medium is z < 0) falls off as (Dwivedi 1982;
Křivánek & d'Eon 2014; Meng, Hanika & Dachsbacher 2016, §4)

    I(d, μ) ∝ e^(-σt d / ν) / (ν - μ),

where ν > 1 is the discrete eigenvalue of the transport equation: for isotropic scattering with
single-scattering albedo α it solves α ν atanh(1/ν) = 1, i.e. (α ν / 2) ln((ν + 1)/(ν - 1)) = 1
(ν ≈ 1.0444 at α = 0.5). Sampling a walk in proportion to it gives two biased samplers:

* **direction** (hook ``scatter``): the cosine μ toward the surface from the Dwivedi density
  p_D(μ) = 1 / ((ν - μ) ln((ν + 1)/(ν - 1))), by inversion μ = ν - (ν + 1) ((ν - 1)/(ν + 1))^u,
  with a uniform azimuth about the normal (per steradian p_D(μ) / 2π);
* **free path** (hook ``flight``): an exponential with the stretched extinction σ' = σt (1 - μ/ν),
  longer toward the surface, shorter into the medium.

Each is mixed with the classical sampler by one-sample MIS with the balance heuristic (Veach
1997, §9.2.4; as in Blender Cycles' subsurface random walk and Meng et al.): the biased sampler
is picked with probability p (``p_direction``, ``p_distance``), the classical one otherwise, and
the photon's weight is multiplied by true density / mixture density,

    direction:  f_HG(ω·ω') / ((1 - p) f_HG(ω·ω') + p p_D(μ)/2π)                        <= 1/(1 - p),
    collision:  σt e^(-σt s) / ((1 - p) σt e^(-σt s) + p σ' e^(-σ' s))                  <= 1/(1 - p),
    boundary:   e^(-σt t) / ((1 - p) e^(-σt t) + p e^(-σ' t)),  t = -z/μ the path to z = 0  <= 1/(1 - p),

with f_HG the Henyey-Greenstein density of the classical direction. The two mixtures are drawn
independently (each factor depends on the one step only, so a photon carries no sampler state
and the copies of a split draw their own). Fresnel reflection at the surface is left analog: a
reflected photon starts a fresh flight whose factor uses its new direction. Every factor is a
ratio of densities of the same random step, so expected tallies are those of analog transport;
the weights a walk accumulates drift as products of these factors, and the technique's weight
windows (``window_method``: the FW-CADIS windows of :mod:`~montecarlo.variance.adjoint` by
default, or the lateral :mod:`~montecarlo.variance.splitting`) split and roulette them back.
The windows act at a collision before the new direction is drawn, where the directional factor
of the importance is averaged out, so the windows' scalar importance φ†(x) is the consistent
target there (FLUKA manual §7.18: windows damp the weight fluctuations of other biasing).

The guide's axis (``axis``): ``"surface"`` is the surface normal above, the far-field
importance of the total. ``"importance"`` takes, per cell of the windows' depth-lateral mesh,
the gradient κ = ∇ ln I of the windows' own importance I = 1 / lower bound (finite differences on
the mesh; the |y| axis mirrored for y < 0): the axis is â = κ/|κ| and ν = σt/|κ|, clamped to
[1 + 1e-3, NU_MAX], so that the stretched extinction σt (1 - ω·â/ν) = σt - κ·ω is the
exponential transform along the importance (Levitt 1968; Dwivedi's scheme is its surface-normal
case with the angular biasing), and the direction density is Dwivedi's about â. It points the
walk toward the far bins, not only up.

Anisotropic scattering: ν is taken from the similarity relation, ν = ν0(α') σt / σt', with
ν0(α') the isotropic eigenvalue at the reduced albedo; it keeps the diffusion decay rate
σt'/ν0(α') of the depth importance. This is an approximation of the guide only; the weights
are exact for any ν > 1.

Bounded work: the walk makes no tracks of its own; only the windows split. With the adjoint
windows the family of one photon is capped at ``AdjointWindows.max_tracks`` = 4096 tracks (past
it the family is only rouletted, never dropped), at most 16 copies per split and 4096 waiting
copies (a stack of 4096 x 8 floats, 256 KB per thread); with the lateral splitting windows the
4096-row stack is the cap; every track is stopped by the event cap ``max_events``. Without
windows (``"none"``) nothing bounds the weights' drift, only the w_min roulette trims them.

* configuration: :class:`DwivediWalk`;
* kernel hooks: :func:`dwivedi_flight` and :func:`dwivedi_direction`, called (with the axis and
  ν of the photon's position) through
  :func:`montecarlo.variance.hooks.guided_flight` and :func:`~montecarlo.variance.hooks.guided_direction`;
* registry entry: :data:`TECHNIQUE` (``"dwivedi"``).

References
----------
Dwivedi 1982, "A new importance biasing scheme for deep-penetration Monte Carlo", Ann. Nucl.
Energy 9, 359; Křivánek & d'Eon 2014, "A zero-variance-based sampling scheme for Monte Carlo
subsurface scattering", SIGGRAPH Talks; Meng, Hanika & Dachsbacher 2016, "Improving the Dwivedi
sampling scheme", CGF 35(4).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from ..phase import hg_phase, spin
from ..rng import uniform, uniform_open
from .adjoint import AdjointWindows
from .eigenvalue import NU_MAX, NU_MIN_EXCESS, dwivedi_nu, medium_nu
from .splitting import Splitting
from .technique import Technique
from .windows import CHECKPOINT, GUIDE_SLOTS, V_GUIDE

__all__ = ["DwivediWalk", "dwivedi_nu", "dwivedi_flight", "dwivedi_survival", "dwivedi_direction", "importance_axes",
           "GUIDES", "TECHNIQUE"]

#: guide kind codes in the kernel vector's slot V_GUIDE (0: no guide), by the ``axis`` option:
#: "surface" (one axis, the normal, and one ν) and "importance" (an axis and a ν per window cell,
#: four floats per cell after the window's upper bounds)
GUIDES = {"surface": 1, "importance": 2}
#: the probability of a Dwivedi direction at g = 0 (the default ``p_direction`` is P_DIRECTION (1 - |g|)²)
P_DIRECTION = 0.4
#: the smallest ν of an importance axis
NU_MIN_IMPORTANCE = 1.0 + 1e-3
# guide parameter slots after V_GUIDE
G_NU, G_P_DIRECTION, G_P_DISTANCE = 1, 2, 3
# per-cell guide data (after the window's upper bounds): axis x, |y|, z and ν
C_SIZE = 4

#: the window techniques the walk can run inside, by the name ``window_method`` takes
WINDOW_METHODS = {"adjoint": AdjointWindows, "splitting": Splitting, "none": None}


@dataclass(frozen=True)
class DwivediWalk(Technique):
    """Dwivedi direction and free-path biasing mixed with classical sampling, inside weight windows
    (module docstring).

    Parameters
    ----------
    p_direction : float or None
        Probability of drawing a scattering direction from the Dwivedi density, in [0, 1) (0: the
        directions stay classical); None: P_DIRECTION (1 - |g|)², since a forward-peaked HG lobe
        and the broad Dwivedi density make a poor mixture (the guided samples land where f_HG is
        small and take tiny weights; measured on the g = 0.9 stress scenes, benchmarks/bench_adjoint.py).
    p_distance : float
        Probability of drawing a free path with the stretched extinction σt (1 - ω·â/ν), in [0, 1)
        (0: the free paths stay classical).
    nu : float or None
        The eigenvalue ν > 1 of the guide; None: from the medium (module docstring).
    window_method : str
        The weight windows the walk runs inside: ``"adjoint"`` (the default configuration of
        :class:`~montecarlo.variance.adjoint.AdjointWindows`), ``"splitting"``
        (:class:`~montecarlo.variance.splitting.Splitting`) or ``"none"``.
    axis : str
        The guide's axis: ``"surface"`` (the normal, with ``nu``) or ``"importance"`` (the
        gradient of the adjoint windows' importance per cell; needs ``window_method="adjoint"``).
    checkpoint : float or None
        The adjoint windows' checkpoint step in importance lengths ν/σt
        (:class:`~montecarlo.variance.adjoint.AdjointWindows`; None: windows at collisions only);
        used by ``window_method="adjoint"`` only (another value than the default with another
        window method is refused).
    """

    p_direction: float | None = None
    p_distance: float = 0.4
    nu: float | None = None
    window_method: str = "adjoint"
    axis: str = "importance"
    checkpoint: float | None = CHECKPOINT

    name = "dwivedi"
    geometry_note = "its guided flights' boundary factor assumes the one face at z = 0"

    def _window_config(self):
        if self.window_method not in WINDOW_METHODS:
            raise ValueError(f"dwivedi window_method must be one of {sorted(WINDOW_METHODS)}; "
                             f"got {self.window_method!r}")
        cls = WINDOW_METHODS[self.window_method]
        if self.checkpoint not in (None, CHECKPOINT) and cls is not AdjointWindows:
            raise ValueError(f"dwivedi checkpoint needs window_method 'adjoint'; got {self.window_method!r}")
        if cls is AdjointWindows:
            return cls(checkpoint=self.checkpoint)
        return None if cls is None else cls()

    def resolve(self, medium, tallies, geometry=None) -> dict:
        """ν, the two mixture probabilities and the window method for ``medium``, validated."""
        p_direction = P_DIRECTION * (1.0 - abs(medium.g)) ** 2 if self.p_direction is None else self.p_direction
        for name, v in (("p_direction", p_direction), ("p_distance", self.p_distance)):
            if isinstance(v, bool) or not isinstance(v, (int, float, np.floating)) or not (0.0 <= v < 1.0):
                raise ValueError(f"dwivedi {name} must be a number in [0, 1); got {v!r}")
        if self.nu is None:
            nu = medium_nu(medium)
        else:
            nu = self.nu
            if isinstance(nu, bool) or not isinstance(nu, (int, float, np.floating)) or not (
                    math.isfinite(nu) and 1.0 < nu <= NU_MAX):
                raise ValueError(f"dwivedi nu must be a number in (1, {NU_MAX:g}]; got {nu!r}")
        wcfg = self._window_config()
        window_params = {} if wcfg is None else wcfg.resolve(medium, tallies)
        if self.axis not in GUIDES:
            raise ValueError(f"dwivedi axis must be one of {sorted(GUIDES)}; got {self.axis!r}")
        if self.axis == "importance" and self.window_method != "adjoint":
            raise ValueError(f"dwivedi axis 'importance' needs window_method 'adjoint'; got {self.window_method!r}")
        out = {"nu": float(max(nu, 1.0 + NU_MIN_EXCESS)), "p_direction": float(p_direction),
               "p_distance": float(self.p_distance), "window_method": self.window_method, "axis": self.axis,
               "sigma_t": float(medium.sigma_t)}
        if "checkpoint_step" in window_params:  # the adjoint windows' step, resolved by them
            out["checkpoint_step"] = window_params["checkpoint_step"]
        return out

    def windows(self, medium, tallies, theta_i: float = 0.0, geometry=None):
        """The weight windows of ``window_method`` (None for ``"none"``)."""
        self.resolve(medium, tallies)
        wcfg = self._window_config()
        return None if wcfg is None else wcfg.windows(medium, tallies, theta_i)

    def guide(self, params: dict, ww) -> tuple[np.ndarray, np.ndarray]:
        """(the kernel vector's guide slots from ``V_GUIDE``, the per-cell guide data appended to
        the vector) for the resolved ``params`` and the windows ``ww``."""
        g = np.zeros(GUIDE_SLOTS)
        g[0] = GUIDES[params["axis"]]
        g[G_NU] = params["nu"]
        g[G_P_DIRECTION] = params["p_direction"]
        g[G_P_DISTANCE] = params["p_distance"]
        if params["axis"] == "surface":
            return g, np.zeros(0)
        return g, importance_axes(ww, params["sigma_t"]).reshape(-1)


def importance_axes(ww, sigma_t: float) -> np.ndarray:
    """Per cell of the depth-lateral windows ``ww``: (a_x, a_|y|, a_z, ν), the unit gradient of
    ln I = -ln(lower bound) and ν = σt/|∇ ln I| clamped to [NU_MIN_IMPORTANCE, NU_MAX] (module
    docstring); shape (cells, 4). A flat importance gives the normal and ν = NU_MAX (no guide)."""
    m = ww.mesh
    ln_i = -np.log(ww.lower_bounds).reshape(m.nx, m.ny, m.nz)
    steps = ((m.x1 - m.x0) / m.nx, m.y_max / m.ny, m.depth_max / m.nz)
    grad = [np.gradient(ln_i, h, axis=k) if ln_i.shape[k] > 1 else np.zeros_like(ln_i)
            for k, h in enumerate(steps)]
    kappa = np.stack([grad[0], grad[1], -grad[2]], axis=-1).reshape(-1, 3)  # z = -depth
    norm = np.linalg.norm(kappa, axis=1)
    out = np.zeros((kappa.shape[0], 4))
    flat = norm <= sigma_t / NU_MAX
    out[:, :3] = np.where(flat[:, None], (0.0, 0.0, 1.0), kappa / np.where(flat, 1.0, norm)[:, None])
    out[:, 3] = np.clip(sigma_t / np.where(flat, 1.0, norm), NU_MIN_IMPORTANCE, NU_MAX)
    out[flat, 3] = NU_MAX
    return out


@njit(cache=True, inline="always")
def dwivedi_flight(z, uz, cos_a, nu, p, sigma_t, rng):
    """Free path of a photon at depth -z moving with cosine ``uz`` toward the surface and ``cos_a``
    along the guide's axis, drawn from the mixture (probability ``p`` of the stretched
    extinction σt (1 - cos_a/ν)), and the weight factor of the step it leads to (module
    docstring): the boundary factor if the path reaches z = 0 (``uz > 0`` and ``z + s uz >= 0``,
    the kernel's test), else the collision factor."""
    if p == 0.0:
        return -math.log(uniform_open(rng)) / sigma_t, 1.0
    k = cos_a / nu  # σt - σ' = σt k
    if uniform(rng) < p:
        s = -math.log(uniform_open(rng)) / (sigma_t * (1.0 - k))
    else:
        s = -math.log(uniform_open(rng)) / sigma_t
    if uz > 0.0 and z + s * uz >= 0.0:
        e = math.exp(min(sigma_t * k * (-z / uz), 700.0))  # e^((σt - σ') t), t the path to z = 0
        return s, 1.0 / ((1.0 - p) + p * e)
    e = math.exp(min(sigma_t * s * k, 700.0))
    return s, 1.0 / ((1.0 - p) + p * (1.0 - k) * e)


@njit(cache=True, inline="always")
def dwivedi_survival(cos_a, nu, p, sigma_t, t):
    """Weight factor of a flight drawn by :func:`dwivedi_flight` that went past ``t`` (a window
    checkpoint, :mod:`montecarlo.variance.windows`): the true probability e^(-σt t) over the
    mixture's (1 - p) e^(-σt t) + p e^(-σ' t), the boundary factor's form."""
    if p == 0.0:
        return 1.0
    e = math.exp(min(sigma_t * (cos_a / nu) * t, 700.0))
    return 1.0 / ((1.0 - p) + p * e)


@njit(cache=True, inline="always")
def dwivedi_direction(ux, uy, uz, ax, ay, az, nu, p, g, rng):
    """New direction after a scattering from (ux, uy, uz), drawn from the mixture of the HG phase
    function (probability 1 - ``p``) and the Dwivedi density about the unit axis (ax, ay, az)
    with eigenvalue ``nu``, and its weight factor (module docstring)."""
    if p == 0.0:
        nx, ny, nz = spin(ux, uy, uz, g, rng)
        return nx, ny, nz, 1.0
    big_l = math.log1p(2.0 / (nu - 1.0))  # ln((ν + 1)/(ν - 1))
    if uniform(rng) < p:
        mu = min(max(nu - (nu + 1.0) * math.exp(-uniform(rng) * big_l), -1.0), 1.0)
        sm = math.sqrt(max(0.0, 1.0 - mu * mu))
        phi = 2.0 * math.pi * uniform(rng)
        cp = math.cos(phi)
        sp = math.sin(phi)
        if abs(az) > 0.99999:  # the frame of MCML's Spin about the axis
            nx = sm * cp
            ny = sm * sp
            nz = mu if az > 0.0 else -mu
        else:
            tmp = math.sqrt(1.0 - az * az)
            nx = sm * (ax * az * cp - ay * sp) / tmp + ax * mu
            ny = sm * (ay * az * cp + ax * sp) / tmp + ay * mu
            nz = -sm * cp * tmp + az * mu
    else:
        nx, ny, nz = spin(ux, uy, uz, g, rng)
    f_hg = hg_phase(min(max(nx * ux + ny * uy + nz * uz, -1.0), 1.0), g)
    cos_a = min(max(nx * ax + ny * ay + nz * az, -1.0), 1.0)
    p_d = 1.0 / ((nu - cos_a) * big_l * 2.0 * math.pi)
    return nx, ny, nz, f_hg / ((1.0 - p) * f_hg + p * p_d)


#: the registry entry (montecarlo.variance.TECHNIQUES)
TECHNIQUE = DwivediWalk
