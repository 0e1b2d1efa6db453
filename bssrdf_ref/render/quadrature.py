"""Answer (a) of issue 9: the exitance image of the lit disk by quadrature of a model's Rd.

For the collimated disk light (incident power 1 per unit area on |xi| <= R, see
:mod:`bssrdf_ref.render.scene`), the exitance at xo is the convolution of the model's Rd with the
disk, by linearity and translation invariance of the half-space:

    M(xo) = ∫_{|xi| <= R} Rd(xo - xi; θi) dA_i = ∫_{|xo - u| <= R} Rd(u; θi) dA_u.

In polar coordinates u = ρ(cos ψ, sin ψ) about the exit point (d = |xo|, α = arg xo) the disk is,
for each ρ, the arc |ψ - α| <= h(ρ) with cos h = (d² + ρ² - R²)/(2dρ) (the whole circle for
ρ < R - d), so

    M(xo) = C(R - d) + ∫_{|R - d|}^{R + d} ρ ∫_{α - h(ρ)}^{α + h(ρ)} Rd dψ dρ,
    C(s) = ∫_0^s ρ ∫_0^{2π} Rd dψ dρ   (only when xo is inside the disk, s = R - d > 0).

C is one cumulative Gauss-Legendre sum over geometric panels from 1e-7 mean free paths (Rd's
peak at the entry point) whose edges include every R - d asked for. The arc part substitutes
ρ = a + (b - a)(1 - cos πt)/2 on [a, b] = [|R - d|, R + d]: the square-root behaviour of h at
both ends becomes analytic in t, and panels graded geometrically toward t = 0 and 1 resolve Rd's
peak when the exit point is near the rim (a -> 0). Radial models integrate ψ in closed form (2h
Rd(ρ)); directional models use Gauss-Legendre in ψ (the full circle as 2 ∫_0^π, since every
model is even in y, DESIGN §1).

The uniform sky (radiance 1/π, irradiance 1) is azimuthally symmetric, so its response to an
entry point is the radial kernel

    K(ρ) = ∫_0^1 2μ Rd̄(ρ; arccos μ) dμ,   Rd̄(ρ; θ) = (1/2π) ∫_0^{2π} Rd(ρ cos ψ, ρ sin ψ; θ) dψ,

(cos θ dω/π = 2μ dμ dφ/2π), Gauss-Legendre in μ, and M is K convolved with the disk as above.

Symmetry: a radial kernel's M depends on d only, a directional one's is even in y; each distinct
point is computed once. Under the disk light at normal incidence a directional model's kernel is
radial too (a vertical beam on the half-space is axially symmetric, so Rd(x, y; 0) = Rd(r, 0; 0);
tests/render/test_quadrature.py holds every built-in model to it). Accuracy (the same tests):
exact to 1e-9 against closed forms (a Gaussian Rd, an offset Gaussian), and refining every order
changes the images of the paper's models by < 1e-7 relative.

References
----------
Frisvad, "Directional Subsurface Scattering" (slides, 2020), slide 3 (the reflected radiance
equation this integrates) and slide 20 (the uniform lit area and cosine-weighted sky).
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np

from ..integrate import gauss_panels, plane_integral
from ..medium import Medium
from .scene import Frame, Light

__all__ = ["exitance", "exitance_image", "light_total", "expected_power", "sky_directions", "peak_length"]

_T_HALF = np.array([0.0, 1e-5, 1e-4, 1e-3, 4e-3, 0.012, 0.03, 0.06, 0.1, 0.16, 0.24, 0.34, 0.5])
_CHUNK = 1 << 21  # kernel evaluations per block


@lru_cache(maxsize=16)
def _t_nodes(order: int):
    """Gauss nodes and weights on [0, 1], panels graded toward both ends (the arc variable t)."""
    edges = np.concatenate([_T_HALF, 1.0 - _T_HALF[-2::-1]])
    return gauss_panels(edges, order)


@lru_cache(maxsize=16)
def sky_directions(order: int = 16):
    """(θ in degrees, weights) for ∫_0^1 2μ f(arccos μ) dμ by Gauss-Legendre in μ; weights sum to 1."""
    mu, w = gauss_panels(np.array([0.0, 1.0]), order)
    return np.degrees(np.arccos(mu)), 2.0 * mu * w


class _RadialKernel:
    """A kernel that depends on ρ only: ``k(ρ)`` (vectorized)."""

    radial = True

    def __init__(self, k):
        self.k = k

    def full(self, rho):
        return 2.0 * math.pi * self.k(rho)

    def arc(self, rho, alpha, h):
        return 2.0 * h * self.k(rho)


class _DirectionalKernel:
    """Rd(ρ cos ψ, ρ sin ψ; θ) of a directional model, integrated over circles and arcs in ψ."""

    radial = False

    def __init__(self, model, medium, theta_i, order):
        self.rd = lambda x, y: model.rd(medium, x, y, theta_i)
        self.psi_full, self.w_full = gauss_panels(np.linspace(0.0, math.pi, 5), order)
        self.t_arc, self.w_arc = gauss_panels(np.array([-1.0, 0.0, 1.0]), order)

    def full(self, rho):
        rho = np.asarray(rho)[..., None]
        v = self.rd(rho * np.cos(self.psi_full), rho * np.sin(self.psi_full))
        return 2.0 * (v * self.w_full).sum(-1)

    def arc(self, rho, alpha, h):
        psi = alpha[..., None] + h[..., None] * self.t_arc
        rho = rho[..., None]
        v = self.rd(rho * np.cos(psi), rho * np.sin(psi))
        return h * (v * self.w_arc).sum(-1)


def _kernel(model, medium: Medium, light: Light, refine: int, psi_order: int):
    if light.kind == "disk":
        if model.directional and light.theta_i != 0.0:  # under a vertical beam every model is radial
            return _DirectionalKernel(model, medium, light.theta_i, psi_order * refine)
        return _RadialKernel(lambda rho: model.rd(medium, rho, 0.0, light.theta_i))
    thetas, weights = sky_directions(16 * refine)
    if model.directional:
        per_theta = [_DirectionalKernel(model, medium, t, psi_order * refine) for t in thetas]
        return _RadialKernel(lambda rho: sum(w * k.full(rho) for w, k in zip(weights, per_theta)) / (2.0 * math.pi))
    return _RadialKernel(lambda rho: sum(w * model.rd(medium, rho, 0.0, t) for t, w in zip(thetas, weights)))


def peak_length(medium: Medium) -> float:
    """The shortest length of Rd's peak: the mean free path, reduced or not."""
    return min(1.0 / medium.sigma_t_reduced, 1.0 / medium.sigma_t)


def _inside_part(kernel, s, ell, refine):
    """C(s) = ∫_0^s ρ ∫_0^{2π} Rd dψ dρ for every s > 0 of ``s``: one cumulative sum."""
    s_max = float(s.max())
    lo = min(1e-7 * ell, 1e-3 * s_max)
    edges = np.unique(np.concatenate([[0.0], np.geomspace(lo, s_max, 64 * refine), s]))
    order = 12
    rho, w = gauss_panels(edges, order)
    f = np.empty_like(rho)
    step = max(1, _CHUNK // (1 if kernel.radial else 64))
    for i in range(0, rho.size, step):
        sl = slice(i, i + step)
        f[sl] = w[sl] * rho[sl] * kernel.full(rho[sl])
    cum = np.concatenate([[0.0], np.cumsum(f.reshape(-1, order).sum(1))])
    return cum[np.searchsorted(edges, s)]


def _arc_part(kernel, d, alpha, radius, refine, t_order):
    """∫_{|R-d|}^{R+d} ρ ∫_{arc} Rd dψ dρ for exit points at distance d > 0, angle α."""
    t, wt = _t_nodes(t_order * refine)
    out = np.empty(d.size)
    per_point = t.size * (1 if kernel.radial else kernel.w_arc.size)
    step = max(1, _CHUNK // per_point)
    for i in range(0, d.size, step):
        dd, al = d[i:i + step, None], alpha[i:i + step, None]
        a, b = np.abs(radius - dd), radius + dd
        rho = a + 0.5 * (b - a) * (1.0 - np.cos(math.pi * t))
        jac = 0.5 * math.pi * (b - a) * np.sin(math.pi * t)
        c = np.clip((dd * dd + rho * rho - radius * radius) / (2.0 * dd * rho), -1.0, 1.0)
        h = np.arccos(c)
        al = np.broadcast_to(al, rho.shape)
        out[i:i + step] = (wt * jac * rho * kernel.arc(rho, al, h)).sum(-1)
    return out


def _exitance_points(kernel, medium, radius, d, alpha, refine, t_order):
    out = np.zeros(d.size)
    inside = d < radius
    if inside.any():
        out[inside] = _inside_part(kernel, radius - d[inside], peak_length(medium), refine)
    pos = d > 0.0
    if pos.any():
        out[pos] += _arc_part(kernel, d[pos], alpha[pos], radius, refine, t_order)
    return out


#: (t order, ψ order per half-arc): the default, and ``fast`` (measured on the Jensen study's
#: images, marble and ketchup at 45°: <= 4e-8 relative for the directional dipole, <= 7e-6 for
#: photon beam diffusion, against refine = 2; a quarter of the evaluations)
_ORDERS = {False: (8, 12), True: (4, 6)}


def exitance(model, medium: Medium, light: Light, x, y, refine: int = 1, fast: bool = False) -> np.ndarray:
    """M(x, y) of ``model`` under ``light`` by quadrature (the module docstring), at any points.

    Parameters
    ----------
    model : a registered model (``bssrdf_ref.models``), or any object with ``rd(medium, x, y,
        theta_i)`` and ``directional``.
    medium : Medium
    light : Light
    x, y : array_like
        Exit points, broadcast against each other.
    refine : int
        Multiplies every quadrature order and panel count (a convergence check).
    fast : bool
        Lower orders in the arc variable and in ψ (about 1e-6 relative; see ``_ORDERS``).

    Returns
    -------
    ndarray of the broadcast shape: exitance per unit area (DESIGN §1 units) for incident
    power 1 per unit area on the lit disk.

    Examples
    --------
    >>> from bssrdf_ref import Medium
    >>> from bssrdf_ref.models import get_model
    >>> from bssrdf_ref.render import Light
    >>> m, model = Medium(1.0, 0.01), get_model("standard-dipole")
    >>> inside, outside = exitance(model, m, Light("disk", 2.0), [0.0, 4.0], 0.0)
    >>> bool(inside > outside > 0)
    True
    """
    xa, ya = np.broadcast_arrays(np.asarray(x, dtype=np.float64), np.asarray(y, dtype=np.float64))
    if not (np.all(np.isfinite(xa)) and np.all(np.isfinite(ya))):
        raise ValueError("x and y must be finite")
    if isinstance(refine, bool) or int(refine) != refine or refine < 1:
        raise ValueError(f"refine must be an integer >= 1; got {refine!r}")
    t_order, psi_order = _ORDERS[bool(fast)]
    kernel = _kernel(model, medium, light, int(refine), psi_order)
    if kernel.radial:  # M depends on d only
        keys = np.hypot(xa, ya).ravel()
        uniq, inv = np.unique(keys, return_inverse=True)
        vals = _exitance_points(kernel, medium, light.radius, uniq, np.zeros_like(uniq), int(refine), t_order)
    else:  # even in y
        pts = np.stack([xa.ravel(), np.abs(ya).ravel()], axis=1)
        uniq, inv = np.unique(pts, axis=0, return_inverse=True)
        vals = _exitance_points(kernel, medium, light.radius, np.hypot(uniq[:, 0], uniq[:, 1]),
                                np.arctan2(uniq[:, 1], uniq[:, 0]), int(refine), t_order)
    return vals[inv.ravel()].reshape(xa.shape)


def exitance_image(model, medium: Medium, light: Light, frame: Frame, refine: int = 1,
                   fast: bool = False) -> np.ndarray:
    """The P x P image M[iy, ix] at the pixel centres of ``frame`` (:func:`exitance`)."""
    X, Y = frame.grid()
    return exitance(model, medium, light, X, Y, refine, fast)


@lru_cache(maxsize=256)
def _model_total(model, medium: Medium, theta_i: float) -> float:
    if model.has_total:
        return float(model.total(medium, theta_i))
    return float(plane_integral(model, medium, theta_i))


def light_total(model, medium: Medium, light: Light) -> float:
    """The model's total diffuse reflectance under ``light``: ∫Rd dA at θi for the disk, its
    cosine-weighted average over the hemisphere (white-sky albedo) for the sky."""
    if light.kind == "disk":
        return _model_total(model, medium, light.theta_i)
    thetas, weights = sky_directions()
    return float(sum(w * _model_total(model, medium, float(t)) for t, w in zip(thetas, weights)))


def expected_power(model, medium: Medium, light: Light) -> float:
    """∫ M dA over the whole surface: :func:`light_total` times the incident power πR²."""
    return light_total(model, medium, light) * light.power
