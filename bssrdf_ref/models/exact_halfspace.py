"""Exact results for a semi-infinite, isotropically scattering half-space with no refractive
boundary (η = 1): Chandrasekhar's H-function and the albedos built from it.

This is not a registered ``Rd(x, y)`` model: it gives the *plane integrals* (and the angular
distributions) that every model's total is held against at η = 1, g = 0 (DESIGN §1:
∫ Rd dA = plane albedo). Notation follows van de Hulst (1980): α the single-scattering albedo,
μ0 the cosine of the incidence angle, μ the cosine of the exit angle, R(μ, μ0) the reflection
function (reflected radiance = μ0 R F for an incident flux πF per unit area normal to the beam,
so the BRDF is R/π), A(μ0) = 2∫₀¹ R(μ, μ0) μ dμ the plane albedo, A* = 2∫₀¹ A(μ0) μ0 dμ0 the
spherical albedo.

Formulas
--------
* H-equation (Chandrasekhar 1960, ch. V, characteristic function Ψ = α/2):
  H(μ) = 1 + (α/2) μ H(μ) ∫₀¹ H(μ')/(μ + μ') dμ';
  alternative form 1/H(μ) = √(1−α) + (α/2) ∫₀¹ μ' H(μ')/(μ + μ') dμ'.
* Moment relation (ch. V): H₀ = ∫₀¹ H dμ = (2/α)(1 − √(1−α)); at α = 1, H₁ = 2/√3.
* Integral representation (ch. V; Stibbs & Weir 1959 use the same one for their tables)::

    ln H(μ) = −(μ/π) ∫₀^{π/2} ln(1 − α t cot t) / (cos²t + μ² sin²t) dt
            = −(μ/π) ∫₀^∞ ln T(x) / (1 + μ²x²) dx,   T(x) = 1 − α arctan(x)/x   (x = tan t).

* Law of diffuse reflection for isotropic scattering (ch. IV): R(μ, μ0) = (α/4) H(μ) H(μ0)/(μ + μ0);
  first order alone: R₁(μ, μ0) = (α/4)/(μ + μ0).
* Plane albedo A(μ0) = 1 − √(1−α) H(μ0) (all orders), its first-order part
  A₁(μ0) = (α/2)[1 − μ0 ln((1 + μ0)/μ0)], spherical albedo A* = 1 − 2√(1−α) H₁.

Equation numbers in Chandrasekhar's book were not checked here; chapters are cited.

Numerics
--------
The integral representation is evaluated in the variable s = ln x:
ln H(μ) = −(μ/π) ∫ ln T(eˢ) eˢ / (1 + μ²e²ˢ) ds over the real line. The integrand is analytic in
the strip |Im s| < π/2 (the nearest singularities: arctan's branch points x = ±i, the poles
x = ±i/μ, and the zero of T at x = ±ik, k the diffusion eigenvalue) and decays exponentially at
both ends, so the trapezoidal rule converges like exp(−π²/h). The log singularity of the
t-form at t = 0 when α = 1 (1 − t cot t ≈ t²/3) becomes the harmless (2s − ln 3) eˢ as s → −∞,
and the peak of width μ near t = π/2 when μ is small becomes a plateau of length ln(1/μ).
A fixed grid s ∈ [−40, 44], h = 1/4 (337 nodes) is used for every α and μ: halving h changes H
by < 2e−15 over α ∈ (0, 1], μ ∈ [1e−12, 1]; h = 1/2 already gives 3e−8. The truncation at
s = 44 costs < 1e−17 for μ ≥ 1e−20 and < μ ln(1/μ) below (H = 1 to double precision there).
1 − arctan(x)/x is summed from its series for x < 0.1 so that T stays accurate as α → 1.
Moments ∫₀¹ H μⁿ dμ use 48-point Gauss-Legendre in u with μ = u³ (H has a μ ln μ term at
μ = 0); the moment relation then holds to 1e−14.

References
----------
S. Chandrasekhar, *Radiative Transfer*, Oxford 1950 / Dover 1960, ch. IV (law of diffuse
reflection for isotropic scattering) and ch. V (theory of the H-functions).
H. C. van de Hulst, *Multiple Light Scattering: Tables, Formulas and Applications*, Academic
Press 1980, vol. 1 (reflection function, plane and spherical albedo of a semi-infinite medium).
D. W. N. Stibbs & R. E. Weir, MNRAS 119, 512 (1959) (the integral representation, tables of H).
E. d'Eon, *A Hitchhiker's Guide to Multiple Scattering* (notebook
``code/3D_medium/halfspace/AlbedoProblem/HalfspaceAlbedoProblem.nb``): same formulas.

Examples
--------
>>> from bssrdf_ref.models import exact_halfspace as ex
>>> round(float(ex.h_function(1.0, 1.0)), 4)
2.9078
>>> round(float(ex.plane_albedo(0.99, 1.0)), 5)
0.75272
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np

from ..medium import Medium
from ..validation import check_theta_i, require_finite

__all__ = [
    "h_function",
    "h_moment",
    "plane_albedo",
    "single_scattering_albedo",
    "multiple_scattering_albedo",
    "spherical_albedo",
    "reflection_function",
    "exit_cosine_density",
    "exact_total",
]

# trapezoidal grid in s = ln x for the integral representation (see module docstring)
_S_MIN, _S_MAX, _S_STEP = -40.0, 44.0, 0.25
_X = np.exp(np.arange(_S_MIN, _S_MAX + 0.5 * _S_STEP, _S_STEP))
_X2 = _X * _X
# Gauss-Legendre nodes for moments, mapped by mu = u**3 onto [0, 1]
_U, _WU = np.polynomial.legendre.leggauss(48)
_U = 0.5 * (_U + 1.0)
_MOMENT_MU = _U**3
_MOMENT_W = 0.5 * _WU * 3.0 * _U**2
_CHUNK = 4096  # mu values per block in the (mu x nodes) sum
_ORDERS = ("all", "single", "multiple")


# ---- validation ---------------------------------------------------------------------------
def _check_albedo(albedo) -> float:
    a = require_finite("albedo", albedo, "0 < albedo <= 1")
    if not 0.0 < a <= 1.0:
        raise ValueError(f"albedo must be in (0, 1]; got {a}")
    return a


def _check_cosines(name: str, mu) -> np.ndarray:
    try:
        m = np.asarray(mu, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number or array of numbers in [0, 1]; got {mu!r}") from None
    if not np.all(np.isfinite(m)):
        raise ValueError(f"{name} must be finite, in [0, 1]")
    if m.size and (m.min() < 0.0 or m.max() > 1.0):
        bad = m.min() if m.min() < 0.0 else m.max()
        raise ValueError(f"{name} must be in [0, 1]; got {bad}")
    return m


def _check_orders(orders: str) -> str:
    if orders not in _ORDERS:
        raise ValueError(f"orders must be one of {', '.join(_ORDERS)}; got {orders!r}")
    return orders


def _out(a: np.ndarray):
    """0-d results as numpy float64 scalars, arrays unchanged."""
    return a[()] if a.ndim == 0 else a


# ---- the H-function -----------------------------------------------------------------------
def _one_minus_atan_ratio(x: np.ndarray) -> np.ndarray:
    """1 − arctan(x)/x, accurate also for small x (series x²/3 − x⁴/5 + ...)."""
    out = 1.0 - np.arctan(x) / x
    small = x < 0.1
    x2 = x[small] ** 2
    acc = np.zeros_like(x2)
    for n in range(9, 0, -1):  # Horner: x²(1/3 − x²(1/5 − x²(1/7 − ...)))
        acc = x2 * (1.0 / (2 * n + 1) - acc)
    out[small] = acc
    return out


@lru_cache(maxsize=64)
def _weights(albedo: float) -> np.ndarray:
    """h · ln T(x_j) · x_j on the s-grid, so that ln H(μ) = −(μ/π) Σ_j w_j / (1 + μ² x_j²)."""
    g = np.arctan(_X) / _X
    one_minus_g = _one_minus_atan_ratio(_X.copy())
    ag = albedo * g
    log_t = np.where(
        ag < 0.5,
        np.log1p(-np.minimum(ag, 0.5)),
        np.log((1.0 - albedo) + albedo * one_minus_g),
    )
    w = _S_STEP * log_t * _X
    w.setflags(write=False)
    return w


def _log_h(albedo: float, mu: np.ndarray) -> np.ndarray:
    """ln H(α, μ) for validated α and μ (any shape)."""
    w = _weights(albedo)
    flat = mu.reshape(-1)
    out = np.empty_like(flat)
    for i in range(0, flat.size, _CHUNK):
        m = flat[i : i + _CHUNK]
        s = (w / (1.0 + (m * m)[:, None] * _X2)).sum(axis=1)
        out[i : i + _CHUNK] = -(m / math.pi) * s
    return out.reshape(mu.shape)


def h_function(albedo, mu):
    """Chandrasekhar's H-function H(α, μ) for isotropic scattering.

    Parameters
    ----------
    albedo : float
        Single-scattering albedo α in (0, 1] (α = 1: conservative scattering).
    mu : float or array_like
        Direction cosine(s) μ in [0, 1].

    Returns
    -------
    float or ndarray
        H(α, μ), same shape as ``mu``; H(α, 0) = 1. Absolute error below 1e−13.

    References
    ----------
    Chandrasekhar 1960, ch. V (H-equation with Ψ = α/2, and its integral representation
    ln H(μ) = −(μ/π) ∫₀^{π/2} ln(1 − α t cot t)/(cos²t + μ² sin²t) dt); evaluated as the module
    docstring describes.

    Examples
    --------
    >>> round(float(h_function(1.0, 1.0)), 5)
    2.90781
    >>> h_function(0.5, [0.0, 0.5]).round(5).tolist()
    [1.0, 1.18774]
    """
    a = _check_albedo(albedo)
    m = _check_cosines("mu", mu)
    return _out(np.exp(_log_h(a, m)))


def h_moment(albedo, n=0):
    """Moment Hₙ = ∫₀¹ H(α, μ) μⁿ dμ.

    Parameters
    ----------
    albedo : float
        α in (0, 1].
    n : float
        Order n >= 0 (integer or not).

    Returns
    -------
    float
        Hₙ. Identities (Chandrasekhar 1960, ch. V): H₀ = (2/α)(1 − √(1−α)); H₁(α = 1) = 2/√3.

    Examples
    --------
    >>> round(h_moment(1.0, 1), 6)
    1.154701
    """
    a = _check_albedo(albedo)
    k = require_finite("n", n, "n >= 0")
    if k < 0:
        raise ValueError(f"n must be >= 0; got {k}")
    h = np.exp(_log_h(a, _MOMENT_MU))
    return float(np.sum(_MOMENT_W * h * _MOMENT_MU**k))


# ---- albedos ------------------------------------------------------------------------------
def plane_albedo(albedo, mu0):
    """Plane albedo A(α, μ0) = 1 − √(1−α) H(α, μ0): total diffuse reflectance, all orders.

    For a collimated beam with incidence cosine μ0 on the half-space (η = 1, isotropic
    scattering); equals ∫ Rd dA of DESIGN §1 with unit beam power.

    Parameters
    ----------
    albedo : float
        α in (0, 1].
    mu0 : float or array_like
        Incidence cosine(s) in [0, 1].

    Returns
    -------
    float or ndarray
        A(α, μ0) in (0, 1]; A(1, μ0) = 1 (no absorption). Computed as
        (1 − √(1−α)) − √(1−α)(H − 1) with H − 1 = expm1(ln H), accurate also for small α.

    References
    ----------
    Chandrasekhar 1960, ch. IV-V; van de Hulst 1980, vol. 1 (A(μ0) = 2∫₀¹ R(μ, μ0) μ dμ).

    Examples
    --------
    >>> round(float(plane_albedo(0.9, 0.5)), 5)
    0.50794
    """
    a = _check_albedo(albedo)
    m = _check_cosines("mu0", mu0)
    y = math.sqrt(1.0 - a)
    return _out(a / (1.0 + y) - y * np.expm1(_log_h(a, m)))


def single_scattering_albedo(albedo, mu0):
    """First-order part of the plane albedo: A₁(α, μ0) = (α/2)[1 − μ0 ln((1 + μ0)/μ0)].

    From single scattering at depth τ (optical units) with the beam attenuated by e^{−τ/μ0},
    isotropic emission into the upward hemisphere and escape with e^{−τ/μ}:
    A₁ = ∫₀^∞ dτ (α/μ0) e^{−τ/μ0} ∫₀¹ ½ e^{−τ/μ} dμ = 2∫₀¹ R₁(μ, μ0) μ dμ. The grazing limit
    μ0 → 0 is α/2 (μ0 = 0 is returned as exactly α/2).

    Parameters
    ----------
    albedo : float
        α in (0, 1].
    mu0 : float or array_like
        Incidence cosine(s) in [0, 1].

    Returns
    -------
    float or ndarray

    References
    ----------
    Chandrasekhar 1960, ch. IV (first-order scattering in the law of diffuse reflection);
    van de Hulst 1980, vol. 1.

    Examples
    --------
    >>> round(float(single_scattering_albedo(1.0, 1.0)), 5)
    0.15343
    """
    a = _check_albedo(albedo)
    m = _check_cosines("mu0", mu0)
    pos = m > 0.0
    safe = np.where(pos, m, 1.0)
    term = np.where(pos, safe * (np.log1p(safe) - np.log(safe)), 0.0)
    return _out(0.5 * a * (1.0 - term))


def multiple_scattering_albedo(albedo, mu0):
    """Orders >= 2 of the plane albedo: A(α, μ0) − A₁(α, μ0).

    Parameters and conventions as :func:`plane_albedo`.

    Examples
    --------
    >>> round(float(multiple_scattering_albedo(1.0, 1.0)), 5)
    0.84657
    """
    return _out(np.asarray(plane_albedo(albedo, mu0)) - np.asarray(single_scattering_albedo(albedo, mu0)))


def spherical_albedo(albedo):
    """Spherical (white-sky) albedo A* = 2∫₀¹ A(μ0) μ0 dμ0 = 1 − 2√(1−α) H₁.

    Examples
    --------
    >>> round(spherical_albedo(0.9), 5)
    0.47802
    """
    a = _check_albedo(albedo)
    return 1.0 - 2.0 * math.sqrt(1.0 - a) * h_moment(a, 1)


# ---- angular distributions ----------------------------------------------------------------
def reflection_function(albedo, mu, mu0, orders="all"):
    """Reflection function R(μ, μ0) of the half-space (van de Hulst's R; the BRDF is R/π).

    ``orders="all"``: R = (α/4) H(μ) H(μ0)/(μ + μ0) (Chandrasekhar 1960, ch. IV: S = 4μμ0 R);
    ``"single"``: R₁ = (α/4)/(μ + μ0); ``"multiple"``: R − R₁. Symmetric in (μ, μ0);
    2∫₀¹ R(μ, μ0) μ dμ is the plane albedo of the same orders.

    Parameters
    ----------
    albedo : float
        α in (0, 1].
    mu, mu0 : float or array_like (broadcast)
        Exit and incidence cosines in [0, 1], not both 0 (R diverges there).
    orders : {"all", "single", "multiple"}

    Returns
    -------
    float or ndarray

    Examples
    --------
    >>> round(float(reflection_function(1.0, 1.0, 1.0, "single")), 3)
    0.125
    """
    a = _check_albedo(albedo)
    orders = _check_orders(orders)
    m, m0 = np.broadcast_arrays(_check_cosines("mu", mu), _check_cosines("mu0", mu0))
    s = m + m0
    if np.any(s <= 0.0):
        raise ValueError("mu and mu0 must not both be 0 (R diverges as 1/(mu + mu0))")
    r1 = 0.25 * a / s
    if orders == "single":
        return _out(r1)
    hh1 = np.expm1(_log_h(a, np.ascontiguousarray(m)) + _log_h(a, np.ascontiguousarray(m0)))
    return _out(r1 * hh1 if orders == "multiple" else r1 * (1.0 + hh1))


def exit_cosine_density(albedo, mu, mu0, orders="all"):
    """Reflected power per unit exit cosine, per unit incident power: dA/dμ = 2 μ R(μ, μ0).

    The distribution a tracer's histogram of exit cosines estimates (η = 1); its integral over
    μ ∈ [0, 1] is the plane albedo of the chosen orders. Arguments as
    :func:`reflection_function`, except that μ = 0 is allowed with any μ0 and gives 0 (the
    density has no limit at μ = μ0 = 0; a single point does not change the integral).

    Examples
    --------
    >>> round(float(exit_cosine_density(1.0, 1.0, 1.0, "single")), 3)
    0.25
    """
    m, m0 = np.broadcast_arrays(_check_cosines("mu", mu), _check_cosines("mu0", mu0))
    pos = m > 0.0
    safe_m = np.where(pos, m, 1.0)
    r = np.asarray(reflection_function(albedo, safe_m, m0, orders))
    return _out(np.where(pos, 2.0 * m * r, 0.0))


def exact_total(medium: Medium, theta_i: float = 0.0, orders: str = "all") -> float:
    """The exact ∫ Rd dA for a :class:`Medium` with η = 1 and g = 0 at incidence θi (degrees).

    ``orders``: ``"all"`` (plane albedo), ``"single"`` or ``"multiple"``. Raises ``ValueError``
    for η ≠ 1 or g ≠ 0, where these exact results do not apply.

    Examples
    --------
    >>> round(exact_total(Medium(1.0, 0.01)), 5)
    0.75376
    """
    if not isinstance(medium, Medium):
        raise ValueError(f"medium must be a bssrdf_ref.Medium; got {type(medium).__name__}")
    if medium.eta != 1.0:
        raise ValueError(f"eta must be 1 for the exact half-space results; got {medium.eta}")
    if medium.g != 0.0:
        raise ValueError(f"g must be 0 for the exact half-space results; got {medium.g}")
    orders = _check_orders(orders)
    mu0 = math.cos(math.radians(check_theta_i(theta_i)))
    f = {"all": plane_albedo, "single": single_scattering_albedo, "multiple": multiple_scattering_albedo}[orders]
    return float(f(medium.albedo, mu0))
