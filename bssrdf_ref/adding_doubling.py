"""Exact totals of the half-space and of the slab for any η >= 1 and g, by adding-doubling.

The half-space is a slab thick enough that the light it transmits is negligible (checked: the
collimated-incidence transmission UT1 is held below 1e-12). The adding-doubling engine is Prahl's
``iadpython`` (optional extra ``adding-doubling``: ``pip install 'bssrdf-ref[adding-doubling]'``):
``Sample(a, b, g, n, quad_pts).rt_matrices()`` builds the reflection matrix of the slab between
air and a medium of index ``n``, delta-M Henyey-Greenstein phase function, smooth Fresnel
boundaries. What this module adds, and why:

* **Conventions checked in iadpython 0.5.3.** ``n`` is the slab's index with air outside
  (``n_above = n_below = 1``), i.e. our η = n_medium / n_outside. ``a`` is the single-scattering
  albedo σs/σt, ``b`` the optical thickness σt·d. Its reflectances *include* the specular
  reflection at the entry (``add_same_slides`` adds ``R01``), so the exact Fresnel reflectance at
  θi is subtracted to get the quantity of DESIGN §1 (that of the tracer's ``Result.total()``).
* **Oblique incidence.** ``Sample.rt`` handles normal incidence only (for ``nu_0 != 1`` its
  ``rt_matrices`` means to return an empty layer, and raises AttributeError in 0.5.3). The
  reflection matrix R[i, j] holds the reflection for light arriving from air in the direction
  that refracts to the quadrature cosine ν_j, so a quadrature with a node at the refracted cosine
  ν_t = cos θt gives the oblique albedo Σ_i 2ν_i w_i R[i, j] (sum over the directions that leave,
  ν_i above the critical cosine) exactly as ``UX1_and_UXU`` does for the column ν = 1.
* **Own quadrature.** iadpython's ``radau`` computes its weights from ``scipy.special.legendre``
  power-series polynomials and loses accuracy beyond ~24 nodes per interval (on [0, 1] the
  moments Σ w x^k are off by 9e-9 with 24 nodes, 5e-5 with 32, 0.39 with 48), which is why its
  64-point results (32 per interval at η ≠ 1) go astray. Nodes here are Gauss-Jacobi based
  (``scipy.special.roots_jacobi``), exact to 1e-15. And the internal Fresnel transmittance
  behaves like sqrt(ν - ν_c) just above the critical cosine ν_c, which limits plain Gauss/Radau
  rules on [ν_c, 1] to an algebraic n⁻³ convergence (~2e-5 at 32 to 48 points). The rule here
  is Radau in s with ν = ν_c + (1 - ν_c) s², which makes that integrand smooth: with g = 0 or 0.5
  the totals converge to ~1e-12 by 36 to 48 points. Layout (n points): η = 1, normal: Radau on
  [0, 1]; η = 1, oblique: Radau on [0, μ0] and on [μ0, 1]; η > 1: Gauss on [0, ν_c] (n/2, or n/3
  when oblique), then Radau in s on [0, 1] (normal) or on [0, s_t] and [s_t, 1] (oblique, s_t the
  value of s at ν_t).
* **Convergence rule.** Delta-M truncates the phase function to n Legendre terms, so strongly
  forward scattering converges more slowly (roughly like g^n: at g = 0.9, η = 1.5 the relative
  error is ~2e-5 at 64 points and ~4e-8 at 96). The total is computed for the sizes in
  ``quadrature`` in turn; it is accepted at the first size where it and the two sizes before
  agree to ``max(atol, rtol · value)`` (spread of the three), and that spread is its error
  estimate.
  Sizes whose smallest node is below 2e-4 are skipped: iadpython then starts the doubling from a
  layer thinner than 1e-4 with its first-order ("igi") initialisation, whose O(d) error shows as
  jumps of ~1e-7 in the total (so at η = 1 and normal incidence at most 80 points are used, and
  a short first interval, [0, ν_c] for η near 1 or [0, μ0] at grazing incidence, gets fewer
  points). ``ConvergenceError`` when no three sizes agree.
* **Redistribution matrix.** Wiscombe's delta-M expansion of the azimuth-averaged HG phase
  function, h±(ν_i, ν_j) = Σ_{k<n} χ_k (±1)^k P_k(ν_i) P_k(ν_j), χ_k = (2k + 1)(g^k - g^n)/(1 - g^n),
  the same sum as iadpython's ``hg_legendre`` (which loops over i, j, k in Python, O(n³)) as two
  matrix products; it is handed to the ``Sample`` as its ``hp``/``hm``.
* **α = 1** (no absorption) returns the exact T12(θi) = 1 - R12(θi): all power that enters
  leaves again (no slab is thick enough for that limit).

**Slabs** (:func:`slab_totals`, the slab -T < z < 0 of :class:`~bssrdf_ref.geometry.Slab`):

* **What iadpython's collimated totals hold.** UR1 = Σ 2ν_i w_i R[i, j] and UT1 = Σ 2ν_i w_i T[i, j]
  (column j at ν_t, rows leaving through the top or the bottom face) hold *everything* that
  leaves: the layer's transmission matrix carries the unscattered beam on its diagonal (its zero
  layer is diag(1/(2ν_i w_i)), the diamond start adds (1 - d/2ν)/(1 + d/2ν) there), the faces'
  internal reflections are added to it like to any light, and ``add_same_slides`` adds the entry's
  R01. So UR1 = specular + unscattered_R + R and UT1 = unscattered_T + T, and the closed-form
  specular and unscattered parts (:func:`unscattered_slab`: Fresnel at cos θt at both faces,
  e^(-σt·T/cos θt) per crossing, all bounces summed) are subtracted. Checked: with α = 0 the
  remainders R and T are 0 within their error (about 1e-10). Delta-M moves the forward peak g^n of
  the phase function into the unscattered diagonal (attenuation (1 - α g^n)σt instead of σt);
  that light did scatter, and subtracting the exact unscattered series leaves it in R and T.
* **Starting layer.** iadpython starts the doubling from the largest σt·T/2^k at or below the
  smallest quadrature cosine. The diamond start's O(d²) error (in the unscattered beam up to 2e-6
  of the incident power at 24 points, 1e-7 at 64) does not change between sizes whose smallest
  cosine gives the same k (96, 112 and 128 points at η = 1.5 give the same totals), so the spread
  of successive sizes cannot see it. The slab's first layer is that thickness halved ``START_HALVINGS`` = 3 times
  (64 times smaller error; diamond start always, so the half-space's 2e-4 limit on the smallest
  cosine does not apply), and the change against a first layer twice as thick is added to the
  error estimate, which is at least ``ROUND_OFF`` = 1e-10.
* **A semi-infinite medium below** (``eta_below`` = n_medium / n_below). iadpython's ``n_below``
  is a glass slide with air beyond it, not this. The bottom face is one interface: its Fresnel
  arrays (R·2νw and T = 1 - R per quadrature direction, iadpython's boundary convention) go to
  ``add_slide_below`` after the top face's ``add_slide_above``; its critical cosine is a second
  break of the quadrature (:func:`slab_quadrature_rule`), and transmitted light is summed over the
  directions above it.
* Oblique incidence as for the half-space (a node at ν_t); α = 1 needs no special case.

Checked by tests/test_adding_doubling.py: at η = 1, g = 0 the result reproduces Chandrasekhar's
plane albedo (:mod:`bssrdf_ref.models.exact_halfspace`) to 3e-10 with the default rule (1e-12 at
64 points), normal, oblique and grazing; its first order is the exact single-scattering total at
any η and g; and at η = 1.3-1.5 it agrees with the photon tracer within the tracer's standard
error (tests/montecarlo/test_adding_doubling_totals.py). The slab totals by
tests/test_adding_doubling_slab.py: van de Hulst's benchmark, energy conservation at α = 1, the
exact first order (R1, T1 of the finite slab with its faces) at any η, g, θi and index below, the
half-space limit, and error estimates that cover the difference to a much finer rule.

References
----------
S. A. Prahl, "The adding-doubling method", in Welch & van Gemert (eds.), *Optical-Thermal
Response of Laser-Irradiated Tissue*, Plenum 1995, ch. 5; iadpython 0.5.3 (``ad.py``,
``start.py``, ``combine.py``, ``fresnel.py``). H. C. van de Hulst, *Multiple Light Scattering:
Tables, Formulas and Applications*, Academic Press 1980 (slab benchmark: α = 0.9, g = 0.75,
σt·T = 2, Rd = 0.09739, Tt = 0.66096). W. J. Wiscombe, "The delta-M method", J. Atmos. Sci. 34, 1408
(1977). Gauss-Radau rules: Abramowitz & Stegun 25.4.31 (interior nodes = zeros of the Jacobi
polynomial P^(0,1)_{n-1}, weights w_i/(1 + x_i), end weight 2/n²).

Examples
--------
>>> from bssrdf_ref import Medium
>>> round(total_reflectance(Medium(sigma_s=0.9, sigma_a=0.1)), 6)   # η = 1: 1 - sqrt(0.1) H(1)
0.414947
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.polynomial.legendre import legvander
from scipy.special import roots_jacobi, roots_legendre

from .fresnel import fresnel_reflectance, refracted_cos
from .geometry import Slab
from .medium import Medium
from .validation import check_theta_i, require_finite, require_positive

__all__ = ["QUADRATURE", "AddingDoublingTotal", "ConvergenceError", "quadrature_rule", "redistribution",
           "adding_doubling_total", "total_reflectance", "SlabTotals", "slab_totals", "slab_quadrature_rule",
           "unscattered_slab", "SlabBenchmark", "SLAB_BENCHMARK_MEDIA", "slab_benchmark_totals"]

#: quadrature sizes tried in turn (points per hemisphere, i.e. iadpython's ``quad_pts``)
QUADRATURE = (24, 32, 48, 64, 80, 96, 112, 128)
#: the slab counts as a half-space when its collimated transmission is below this
MAX_TRANSMISSION = 1e-12
#: smallest quadrature cosine that keeps iadpython on its second-order ("diamond") start
MIN_NODE = 2e-4
_MAX_THICKNESS = 1e6  # iadpython's AD_MAX_THICKNESS: beyond it, its own stopping rule takes over
_INSTALL_HINT = "the adding-doubling reference needs iadpython: pip install 'bssrdf-ref[adding-doubling]'"


class ConvergenceError(RuntimeError):
    """No three successive quadrature sizes gave totals within the requested tolerance."""


@dataclass(frozen=True)
class AddingDoublingTotal:
    """Half-space total diffuse reflectance by adding-doubling, with its convergence record.

    ``value`` is ∫ Rd dA of DESIGN §1 (specular reflection excluded, all orders); ``error`` the
    spread of the last three sizes (0 when exact); ``sizes``/``values`` every size tried and its
    total; ``thickness`` the optical thickness σt·d of the slab used and ``transmission`` its
    collimated transmission; ``specular`` the Fresnel reflectance R12(θi) that was subtracted.
    """

    value: float
    error: float
    converged: bool
    sizes: tuple[int, ...]
    values: tuple[float, ...]
    thickness: float
    transmission: float
    specular: float


# ---- quadrature ---------------------------------------------------------------------------
def _radau(n: int, a: float, b: float) -> tuple[np.ndarray, np.ndarray]:
    """n-point Gauss-Radau rule on [a, b] with the end b a node; nodes ascending."""
    if n == 1:
        return np.array([b]), np.array([b - a])
    x, w = roots_jacobi(n - 1, 0.0, 1.0)  # weight (1 + x) on [-1, 1]: the interior nodes
    x = np.concatenate([[-1.0], x])
    w = np.concatenate([[2.0 / n**2], w / (1.0 + x[1:])])
    nodes = b - 0.5 * (b - a) * (x + 1.0)  # x = -1 -> b
    order = np.argsort(nodes)
    return nodes[order], (0.5 * (b - a) * w)[order]


def _gauss(n: int, a: float, b: float) -> tuple[np.ndarray, np.ndarray]:
    """n-point Gauss-Legendre rule on [a, b]; nodes ascending."""
    x, w = roots_legendre(n)
    return a + 0.5 * (b - a) * (x + 1.0), 0.5 * (b - a) * w


def _above_critical(nodes_s, weights_s, nu_c: float):
    """A rule in s mapped to ν = ν_c + (1 - ν_c) s² (smooths sqrt(ν - ν_c) behaviour)."""
    return nu_c + (1.0 - nu_c) * nodes_s**2, weights_s * 2.0 * (1.0 - nu_c) * nodes_s


def _from_zero(rule, k: int, b: float) -> tuple[np.ndarray, np.ndarray]:
    """``rule`` (``_gauss`` or ``_radau``) on [0, b] with at most k points, as many as keep the
    smallest node >= MIN_NODE (at least one): a short first interval (η near 1, grazing
    incidence at η = 1) needs few points, and more would start iadpython's doubling too thin."""
    for m in range(k, 1, -1):
        nodes, weights = rule(m, 0.0, b)
        if nodes[0] >= MIN_NODE:
            return nodes, weights
    return rule(1, 0.0, b)


def quadrature_rule(n: int, eta: float, mu0: float) -> tuple[np.ndarray, np.ndarray, float, float]:
    """Quadrature cosines and weights inside the medium for ``n`` points (layout: module docstring).

    Returns ``(nu, w, nu_c, nu_t)``: ascending cosines in (0, 1] with 1 and the refracted cosine
    ``nu_t`` of the beam among them, weights summing to 1, the critical cosine ``nu_c``
    (0 for η = 1).
    """
    if eta == 1.0:
        nu_c, nu_t = 0.0, mu0
        if mu0 == 1.0:
            parts = [_radau(n, 0.0, 1.0)]
        else:
            low = _from_zero(_radau, n // 2, mu0)
            parts = [low, _radau(n - len(low[0]), mu0, 1.0)]
    else:
        nu_c = math.sqrt(1.0 - 1.0 / eta**2)
        nu_t = math.sqrt(1.0 - (1.0 - mu0 * mu0) / eta**2) if mu0 < 1.0 else 1.0
        if nu_t == 1.0:
            low = _from_zero(_gauss, n // 2, nu_c)
            parts = [low, _above_critical(*_radau(n - len(low[0]), 0.0, 1.0), nu_c)]
        else:
            k = n // 3
            low = _from_zero(_gauss, k, nu_c)
            s_t = math.sqrt((nu_t - nu_c) / (1.0 - nu_c))
            parts = [low, _above_critical(*_radau(k, 0.0, s_t), nu_c),
                     _above_critical(*_radau(n - k - len(low[0]), s_t, 1.0), nu_c)]
    nu = np.concatenate([p[0] for p in parts])
    w = np.concatenate([p[1] for p in parts])
    return nu, w, nu_c, nu_t


def redistribution(nu: np.ndarray, g: float) -> tuple[np.ndarray, np.ndarray]:
    """Delta-M HG redistribution matrices (h+, h-) on the cosines ``nu`` (Wiscombe 1977).

    n = len(nu) Legendre terms, χ_k = (2k + 1)(g^k - g^n)/(1 - g^n); h+ couples directions in the
    same hemisphere, h- opposite ones. g = 0 gives matrices of ones.
    """
    n = len(nu)
    k = np.arange(n)
    chi = (2 * k + 1) * (g**k - g**n) / (1.0 - g**n)
    p = legvander(nu, n - 1)  # p[i, k] = P_k(nu_i)
    return (p * chi) @ p.T, (p * (chi * (-1.0) ** k)) @ p.T


# ---- one adding-doubling evaluation -------------------------------------------------------
def _iadpython():
    try:
        import iadpython
    except ImportError as exc:
        raise ImportError(_INSTALL_HINT) from exc
    return iadpython


def _slab_reflectance(iad, medium: Medium, mu0: float, n: int, thickness: float) -> tuple[float, float]:
    """(UR1, UT1) of a slab of optical thickness ``thickness`` for light from air at cosine mu0.

    UR1 includes the specular reflection at the entry, as iadpython's reflectances do.
    """
    nu, w, nu_c, nu_t = quadrature_rule(n, medium.eta, mu0)
    sample = iad.Sample(a=medium.albedo, b=thickness, g=medium.g, n=medium.eta, quad_pts=n)
    sample.nu, sample.twonuw = nu, 2.0 * nu * w  # own rule; nu_0 stays 1 so rt_matrices runs
    sample.hp, sample.hm = redistribution(nu, medium.g)
    r, _, t, _ = sample.rt_matrices()
    j = int(np.argmin(np.abs(nu - nu_t)))
    leave = nu > nu_c  # directions below the critical cosine are totally reflected inside
    return float(sample.twonuw[leave] @ r[leave, j]), float(sample.twonuw[leave] @ t[leave, j])


def _initial_thickness(medium: Medium) -> float:
    """Optical thickness with diffusion attenuation e^-35: sqrt(3 (1 - α)(1 - α g)) per σt."""
    a = medium.albedo
    decay = math.sqrt(3.0 * (1.0 - a) * (1.0 - a * medium.g))
    return min(_MAX_THICKNESS, max(64.0, 35.0 / decay))


def _half_space_reflectance(iad, medium: Medium, mu0: float, n: int, thickness: float) -> tuple[float, float, float]:
    """UR1 of a slab made thicker (x4 at a time) until UT1 <= MAX_TRANSMISSION: (UR1, UT1, b)."""
    while True:
        ur, ut = _slab_reflectance(iad, medium, mu0, n, thickness)
        if ut <= MAX_TRANSMISSION:
            return ur, ut, thickness
        if thickness >= _MAX_THICKNESS:
            raise ValueError(f"sigma_a / sigma_t must be larger for a half-space by adding-doubling: a slab of "
                             f"optical thickness {thickness:g} still transmits {ut:.1e} (albedo {medium.albedo!r})")
        thickness = min(_MAX_THICKNESS, 4.0 * thickness)


# ---- public functions ---------------------------------------------------------------------
def adding_doubling_total(medium: Medium, theta_i: float = 0.0, quadrature=QUADRATURE, rtol: float = 1e-5,
                          atol: float = 1e-9, strict: bool = True) -> AddingDoublingTotal:
    """Half-space total diffuse reflectance by adding-doubling, with its convergence record.

    Parameters
    ----------
    medium : Medium
        σs, σa, g, η; η >= 1 (air outside, the medium denser).
    theta_i : float
        Incidence angle in degrees, [0, 90).
    quadrature : sequence of int
        Quadrature sizes (points per hemisphere, >= 3) tried in increasing order; the default
        :data:`QUADRATURE`.
    rtol, atol : float
        Convergence: three successive sizes agree within ``max(atol, rtol * value)``.
    strict : bool
        Raise :class:`ConvergenceError` when they never do (else return ``converged=False`` and
        the last total).

    Returns
    -------
    AddingDoublingTotal

    References
    ----------
    Prahl 1995 (adding-doubling); Wiscombe 1977 (delta-M); module docstring for the method.
    """
    if not isinstance(medium, Medium):
        raise ValueError(f"medium must be a bssrdf_ref.Medium; got {type(medium).__name__}")
    if medium.eta < 1.0:
        raise ValueError(f"eta must be >= 1 for the adding-doubling reference (air outside); got {medium.eta}")
    mu0 = math.cos(math.radians(check_theta_i(theta_i)))
    sizes = sorted({int(n) for n in quadrature})
    if not sizes or sizes[0] < 3:
        raise ValueError(f"quadrature must be a sequence of sizes >= 3; got {quadrature!r}")
    if not (rtol >= 0 and atol >= 0 and math.isfinite(rtol) and math.isfinite(atol)):
        raise ValueError(f"rtol and atol must be finite and >= 0; got {rtol}, {atol}")
    specular = float(fresnel_reflectance(mu0, medium.eta))
    if medium.sigma_a == 0.0:  # everything that enters leaves again
        value = 1.0 - specular
        return AddingDoublingTotal(value, 0.0, True, (), (), math.inf, 0.0, specular)
    usable = [n for n in sizes if quadrature_rule(n, medium.eta, mu0)[0][0] >= MIN_NODE]
    if len(usable) < 3:
        raise ValueError(f"quadrature must hold at least 3 sizes whose smallest cosine is >= {MIN_NODE} at "
                         f"theta_i = {theta_i} and eta = {medium.eta}; usable: {usable}")
    iad = _iadpython()
    thickness = _initial_thickness(medium)
    done, values = [], []
    spread, ut = math.inf, math.nan
    for n in usable:
        ur, ut, thickness = _half_space_reflectance(iad, medium, mu0, n, thickness)
        done.append(n)
        values.append(ur - specular)
        if len(values) >= 3:
            spread = max(values[-3:]) - min(values[-3:])
            if spread <= max(atol, rtol * abs(values[-1])):
                return AddingDoublingTotal(values[-1], spread, True, tuple(done), tuple(values), thickness, ut,
                                           specular)
    if strict:
        raise ConvergenceError(
            f"adding-doubling did not converge to rtol={rtol}, atol={atol} for {medium} at theta_i={theta_i}: "
            f"sizes {done} gave {[f'{v:.8f}' for v in values]} (last three spread {spread:.1e}); "
            "pass larger quadrature sizes or a looser tolerance")
    return AddingDoublingTotal(values[-1], spread, False, tuple(done), tuple(values), thickness, ut, specular)


def total_reflectance(medium: Medium, theta_i: float = 0.0, quadrature=QUADRATURE, rtol: float = 1e-5,
                      atol: float = 1e-9) -> float:
    """Half-space total diffuse reflectance ∫ Rd dA (DESIGN §1) by adding-doubling.

    The same quantity as the tracer's ``Result.total()``: power per unit incident power that
    leaves the surface after entering it (specular reflection at the entry excluded), all
    scattering orders. Arguments as :func:`adding_doubling_total`; raises
    :class:`ConvergenceError` when the quadrature sizes do not agree to the tolerance.

    Examples
    --------
    >>> from bssrdf_ref import Medium
    >>> round(total_reflectance(Medium(1.0, 0.1, g=0.0, eta=1.3)), 5)
    0.30139
    """
    return adding_doubling_total(medium, theta_i, quadrature, rtol, atol).value


# ---- slabs --------------------------------------------------------------------------------
#: halvings of iadpython's starting thickness (the largest σt·T/2^k at or below the smallest
#: quadrature cosine) for the slab's first layer; its O(d²) error falls 4x per halving
START_HALVINGS = 3
#: floor of a slab total's error: round-off in the doubling scatters the totals by up to 5e-11
#: (measured at 128 points between starting layers 8, 16 and 32 times thinner)
ROUND_OFF = 1e-10


@dataclass(frozen=True)
class SlabTotals:
    """Totals of a slab per unit incident power, by adding-doubling (diffuse) and in closed form.

    ``R``/``T``: diffuse reflectance and transmittance (light scattered at least once that leaves
    through the top or the bottom face), each with its error estimate ``R_error``/``T_error``
    (spread of the last three quadrature sizes plus the starting-layer step). ``unscattered_R``
    (light that never scattered and leaves through the top after reflecting at the bottom),
    ``unscattered_T`` (never scattered, leaves through the bottom) and ``specular`` (R12(θi) at
    the entry) are exact. ``sizes``/``R_values``/``T_values``: every quadrature size tried and its
    diffuse totals; ``optical_thickness``: σt·T.
    """

    R: float
    R_error: float
    T: float
    T_error: float
    unscattered_R: float
    unscattered_T: float
    specular: float
    converged: bool
    sizes: tuple[int, ...]
    R_values: tuple[float, ...]
    T_values: tuple[float, ...]
    optical_thickness: float

    @property
    def absorbed(self) -> float:
        """The rest: 1 - specular - R - T - unscattered_R - unscattered_T (error R_error + T_error)."""
        return 1.0 - self.specular - self.R - self.T - self.unscattered_R - self.unscattered_T


def _critical_cosine(eta: float) -> float:
    """Cosine inside of the critical angle at a face of relative index ``eta`` (0: none)."""
    return math.sqrt(1.0 - 1.0 / eta**2) if eta > 1.0 else 0.0


def unscattered_slab(eta: float, optical_thickness: float, mu0: float, eta_below: float | None = None):
    """Exact light that never scatters in a slab: ``(specular, unscattered_R, unscattered_T)``.

    The beam enters at cos θt = ν_t (Snell), crosses the slab with attenuation E = e^(-σt·T/ν_t)
    and meets the bottom (internal Fresnel reflectance r_b at ν_t, relative index 1/η_below)
    and the top (r_t at ν_t, relative index 1/η) in turn; summing the bounces,
    unscattered_T = (1 - R12) E (1 - r_b) / (1 - r_t r_b E²) and
    unscattered_R = (1 - R12) E² r_b (1 - r_t) / (1 - r_t r_b E²), with R12 = R12(μ0) the specular
    reflection. ``eta_below`` None: η.

    >>> [round(x, 6) for x in unscattered_slab(1.5, 1.0, 1.0)]   # R12 = 0.04 = r_t = r_b, E = e^-1
    [0.04, 0.00499, 0.339111]
    """
    eta = require_positive("eta", eta, "n_medium / n_outside > 0")
    eta_b = eta if eta_below is None else require_positive("eta_below", eta_below, "n_medium / n_below > 0")
    if not (require_finite("optical_thickness", optical_thickness, ">= 0") >= 0.0):
        raise ValueError(f"optical_thickness must be >= 0; got {optical_thickness}")
    if not 0.0 < require_finite("mu0", mu0, "a cosine in (0, 1]") <= 1.0:
        raise ValueError(f"mu0 must be a cosine in (0, 1]; got {mu0}")
    specular = float(fresnel_reflectance(mu0, eta))
    nu_t = float(refracted_cos(mu0, eta))
    if nu_t == 0.0:  # totally reflected outside (η < 1): nothing enters
        return specular, 0.0, 0.0
    r_t = float(fresnel_reflectance(nu_t, 1.0 / eta))
    r_b = float(fresnel_reflectance(nu_t, 1.0 / eta_b))
    e = math.exp(-optical_thickness / nu_t)
    bounce = 1.0 / (1.0 - r_t * r_b * e * e)
    return specular, (1.0 - specular) * e * e * r_b * (1.0 - r_t) * bounce, (1.0 - specular) * e * (1.0 - r_b) * bounce


def _two_face_rule(n: int, eta: float, mu0: float, eta_below: float) -> tuple[np.ndarray, np.ndarray, float]:
    """Quadrature for faces of two critical cosines (module docstring): ``(nu, w, nu_t)``.

    Gauss on [0, c1]; above each critical cosine c_k up to the next one (or 1), the rule in s with
    ν = c_k + (c_next - c_k) s², split at the value of s at ν_t; Radau (right end a node) on the
    pieces that end at ν_t or 1, Gauss on those that end at a critical cosine.
    """
    nu_t = float(refracted_cos(mu0, eta))
    crit = sorted(c for c in {_critical_cosine(eta), _critical_cosine(eta_below)} if c > 0.0)
    pieces = []  # (rule, s_from, s_to, c_lo, c_hi)
    for lo, hi in zip(crit, crit[1:] + [1.0]):
        end_rule = _radau if hi == 1.0 else _gauss
        if lo < nu_t <= hi:
            s_t = math.sqrt((nu_t - lo) / (hi - lo))
            pieces.append((_radau, 0.0, s_t, lo, hi))
            if s_t < 1.0:
                pieces.append((end_rule, s_t, 1.0, lo, hi))
        else:
            pieces.append((end_rule, 0.0, 1.0, lo, hi))
    k = n // (len(pieces) + 1)
    parts = [_from_zero(_gauss, k, crit[0])]
    for i, (rule, s0, s1, lo, hi) in enumerate(pieces):
        m = k if i < len(pieces) - 1 else n - sum(len(p[0]) for p in parts)
        s, ws = rule(m, s0, s1)
        parts.append((lo + (hi - lo) * s**2, ws * 2.0 * (hi - lo) * s))
    nu = np.concatenate([p[0] for p in parts])
    w = np.concatenate([p[1] for p in parts])
    order = np.argsort(nu)
    return nu[order], w[order], nu_t


def slab_quadrature_rule(n: int, eta: float, mu0: float, eta_below: float | None = None):
    """Quadrature cosines and weights inside a slab: ``(nu, w, nu_c, nu_c_below, nu_t)``.

    The faces' critical cosines ``nu_c`` (top) and ``nu_c_below`` (bottom; 0 where a face has
    none) are break points of the rule, and the refracted beam's cosine ``nu_t`` and 1 are nodes.
    One critical cosine (``eta_below`` None, equal to η, or <= 1): :func:`quadrature_rule`.
    """
    nu_c = _critical_cosine(eta)
    nu_c_below = nu_c if eta_below is None else _critical_cosine(eta_below)
    if nu_c_below in (0.0, nu_c):
        nu, w, _, nu_t = quadrature_rule(n, eta, mu0)
    else:
        nu, w, nu_t = _two_face_rule(n, eta, mu0, eta_below)
    return nu, w, nu_c, nu_c_below, nu_t


def _slab_matrices(iad, sample, eta_below: float | None, start: float):
    """Reflection and transmission matrices, for light from above, of the slab and its faces.

    iadpython's diamond start on a layer of optical thickness ``start`` (= σt*·T / 2^k, delta-M
    thickness), doubled to the whole slab; faces: air above (``boundary_layer``), and below either
    the same (``add_same_slides``) or a semi-infinite medium of relative index ``eta_below``
    (Fresnel arrays of that one interface, ``add_slide_below``).
    """
    sample.b_thinnest = start
    r, t = iad.start.diamond(sample)
    r, t = iad.combine.double_until(sample, r, t, start, sample.b_delta_M())
    if eta_below is None:
        if sample.n == 1.0:
            return r, t
        r01, r10, t01, t10 = iad.start.boundary_layer(sample, top=True)
        return iad.add_same_slides(sample, r01, r10, t01, t10, r, t)
    r_up, t_up = r, t
    if sample.n != 1.0:
        r01, r10, t01, t10 = iad.start.boundary_layer(sample, top=True)
        r, r_up, t, t_up = iad.add_slide_above(sample, r01, r10, t01, t10, r, r, t, t)
    r_face = np.asarray(fresnel_reflectance(sample.nu, 1.0 / eta_below), dtype=np.float64)
    r23, t23 = r_face * sample.twonuw, 1.0 - r_face  # iadpython's arrays: R (x 2νw) and T per direction
    r03, _, t03, _ = iad.add_slide_below(sample, r, r_up, t, t_up, r23, r23, t23, t23)
    return r03, t03


def _slab_collimated(iad, medium: Medium, b: float, mu0: float, eta_below: float | None, n: int,
                     halvings: int) -> tuple[float, float]:
    """(UR1, UT1): all reflection and transmission of the collimated beam, specular and unscattered
    light included, for ``n`` quadrature points and the starting layer halved ``halvings`` times."""
    nu, w, nu_c, nu_c_below, nu_t = slab_quadrature_rule(n, medium.eta, mu0, eta_below)
    sample = iad.Sample(a=medium.albedo, b=b, g=medium.g, n=medium.eta, quad_pts=n)
    sample.nu, sample.twonuw = nu, 2.0 * nu * w
    sample.hp, sample.hm = redistribution(nu, medium.g)
    b_dm = sample.b_delta_M()
    k = 0
    while b_dm / 2.0**k > nu[0]:  # iadpython's starting_thickness: halve until <= the smallest cosine
        k += 1
    r, t = _slab_matrices(iad, sample, eta_below, b_dm / 2.0 ** (k + halvings))
    j = int(np.argmin(np.abs(nu - nu_t)))
    up, down = nu > nu_c, nu > nu_c_below  # directions that leave through the top, the bottom
    return float(sample.twonuw[up] @ r[up, j]), float(sample.twonuw[down] @ t[down, j])


def slab_totals(medium: Medium, thickness: float, theta_i: float = 0.0, eta_below: float | None = None,
                quadrature=QUADRATURE, rtol: float = 1e-5, atol: float = 1e-9, strict: bool = True) -> SlabTotals:
    """Diffuse reflectance and transmittance of the slab -T < z < 0 by adding-doubling, exact rest.

    The beam of unit power hits the top face at θi from outside (relative index η =
    n_medium / n_outside); the bottom face has the same outside index, or a semi-infinite medium
    of relative index ``eta_below`` = n_medium / n_below beneath it (:class:`~bssrdf_ref.geometry.Slab`).
    iadpython's collimated totals UR1 and UT1 hold everything that leaves: UR1 = specular +
    unscattered_R + R, UT1 = unscattered_T + T (its transmission matrix carries the unscattered
    beam on its diagonal, and the faces' internal reflections are added to all of it); the
    closed-form specular and unscattered parts (:func:`unscattered_slab`) are subtracted.

    Parameters
    ----------
    medium : Medium
        σs, σa, g, η; η >= 1.
    thickness : float
        T > 0, in the medium's length unit (σt·T <= 1e6).
    theta_i : float
        Incidence angle in degrees, [0, 90).
    eta_below : float or None
        n_medium / n_below > 0 for a semi-infinite medium of another index below; None: the
        outside of the top face (η).
    quadrature, rtol, atol, strict
        As :func:`adding_doubling_total`: R and T are accepted at the first size where they and the
        two sizes before agree, and where that spread plus the starting-layer step (the change
        when the first layer is twice as thick) is within ``max(atol, rtol * value)``. A
        non-finite total at any size raises :class:`ConvergenceError`, whatever ``strict``.

    Returns
    -------
    SlabTotals

    References
    ----------
    Prahl 1995 and iadpython 0.5.3 (adding-doubling); H. C. van de Hulst, *Multiple Light
    Scattering*, Academic Press 1980 (the slab benchmark of tests/test_adding_doubling_slab.py);
    module docstring for the method.

    Examples
    --------
    >>> from bssrdf_ref import Medium
    >>> s = slab_totals(Medium(sigma_s=0.9, sigma_a=0.1, g=0.75), 2.0)   # van de Hulst: 0.09739, 0.66096
    >>> round(s.R, 5), round(s.T + s.unscattered_T, 5)
    (0.09739, 0.66096)
    """
    if not isinstance(medium, Medium):
        raise ValueError(f"medium must be a bssrdf_ref.Medium; got {type(medium).__name__}")
    if medium.eta < 1.0:
        raise ValueError(f"eta must be >= 1 for the adding-doubling reference (air outside); got {medium.eta}")
    thickness = require_positive("thickness", thickness, "a length > 0 in the medium's unit")
    b = medium.sigma_t * thickness
    if b > _MAX_THICKNESS:
        raise ValueError(f"thickness must be at most {_MAX_THICKNESS:g} / sigma_t (optical thickness <= "
                         f"{_MAX_THICKNESS:g}); got optical thickness {b:g}")
    if eta_below is not None:
        eta_below = require_positive("eta_below", eta_below, "n_medium / n_below > 0")
        if eta_below == medium.eta:
            eta_below = None
    mu0 = math.cos(math.radians(check_theta_i(theta_i)))
    sizes = sorted({int(n) for n in quadrature})
    if len(sizes) < 3 or sizes[0] < 8:
        raise ValueError(f"quadrature must be a sequence of at least 3 sizes >= 8; got {quadrature!r}")
    if not (rtol >= 0 and atol >= 0 and math.isfinite(rtol) and math.isfinite(atol)):
        raise ValueError(f"rtol and atol must be finite and >= 0; got {rtol}, {atol}")
    iad = _iadpython()
    specular, unscattered_r, unscattered_t = unscattered_slab(medium.eta, b, mu0, eta_below)

    def diffuse(n, halvings):
        ur, ut = _slab_collimated(iad, medium, b, mu0, eta_below, n, halvings)
        if not (math.isfinite(ur) and math.isfinite(ut)):
            raise ConvergenceError(f"adding-doubling broke down for {medium}, thickness {thickness:g}, theta_i="
                                   f"{theta_i} at {n} quadrature points: UR1 = {ur}, UT1 = {ut}")
        return ur - specular - unscattered_r, ut - unscattered_t

    done, rs, ts = [], [], []
    errors, converged = (math.inf, math.inf), False
    for n in sizes:
        r, t = diffuse(n, START_HALVINGS)
        done.append(n)
        rs.append(r)
        ts.append(t)
        if len(done) < 3:
            continue
        spread = [max(v[-3:]) - min(v[-3:]) for v in (rs, ts)]
        tol = [max(atol, rtol * abs(v[-1])) for v in (rs, ts)]
        if all(s <= e for s, e in zip(spread, tol)) or n == sizes[-1]:
            coarse = diffuse(n, START_HALVINGS - 1)
            errors = tuple(max(ROUND_OFF, s + abs(v - c)) for s, v, c in zip(spread, (r, t), coarse))
            converged = all(e <= x for e, x in zip(errors, tol))
            if converged or n == sizes[-1]:
                break
    if not converged and strict:
        raise ConvergenceError(
            f"adding-doubling did not converge to rtol={rtol}, atol={atol} for {medium}, thickness {thickness:g}, "
            f"theta_i={theta_i}: sizes {done} gave R {[f'{v:.8f}' for v in rs]}, T {[f'{v:.8f}' for v in ts]} "
            f"(errors {errors[0]:.1e}, {errors[1]:.1e}); pass larger quadrature sizes or a looser tolerance")
    return SlabTotals(rs[-1], errors[0], ts[-1], errors[1], unscattered_r, unscattered_t, specular, converged,
                      tuple(done), tuple(rs), tuple(ts), b)


# ---- the slab benchmark media ---------------------------------------------------------------
@dataclass(frozen=True)
class SlabBenchmark:
    """One slab of :data:`SLAB_BENCHMARK_MEDIA`: a medium with σt = 1, so ``thickness`` is σt·T."""

    name: str
    albedo: float
    g: float
    eta: float
    thickness: float
    theta_i: float

    @property
    def medium(self) -> Medium:
        return Medium(sigma_s=self.albedo, sigma_a=1.0 - self.albedo, g=self.g, eta=self.eta)

    @property
    def geometry(self) -> Slab:
        return Slab(self.thickness)


def _benchmark(albedo, g, eta, thickness, theta_i) -> SlabBenchmark:
    name = f"a{albedo:g}-g{g:g}-eta{eta:g}-tau{thickness:g}-t{theta_i:g}"
    return SlabBenchmark(name, albedo, g, eta, thickness, theta_i)


#: slabs for the tracer's totals (docs/exact-totals.md, "Slabs"): τ = σt·T from 0.1 to 32,
#: η = 1, 1.3, 1.5, g from 0 to 0.9, θi = 0 and 45°, α from 0.5 to 0.99; every diffuse total R and T
#: is >= 0.03, so an analog tracer reaches 0.1% on it with at most ~3e7 photons. All 14 by
#: slab_benchmark_totals(): 0.2-0.7 s with one BLAS thread (OPENBLAS_NUM_THREADS=1), 3-9 s with
#: OpenBLAS's threads on a loaded two-core machine
SLAB_BENCHMARK_MEDIA = (
    _benchmark(0.9, 0.75, 1.0, 2.0, 0.0),  # van de Hulst's benchmark
    _benchmark(0.9, 0.0, 1.0, 0.1, 0.0),
    _benchmark(0.99, 0.5, 1.5, 0.1, 45.0),
    _benchmark(0.95, 0.0, 1.3, 0.5, 0.0),
    _benchmark(0.5, 0.0, 1.0, 1.0, 45.0),
    _benchmark(0.5, 0.3, 1.3, 1.0, 45.0),
    _benchmark(0.95, 0.9, 1.5, 1.0, 0.0),
    _benchmark(0.9, 0.75, 1.5, 2.0, 45.0),
    _benchmark(0.99, 0.5, 1.3, 4.0, 0.0),
    _benchmark(0.7, 0.3, 1.0, 4.0, 45.0),
    _benchmark(0.99, 0.75, 1.5, 8.0, 45.0),
    _benchmark(0.99, 0.0, 1.3, 8.0, 45.0),
    _benchmark(0.99, 0.9, 1.3, 16.0, 0.0),
    _benchmark(0.99, 0.9, 1.0, 32.0, 45.0),
)


def slab_benchmark_totals(cases=SLAB_BENCHMARK_MEDIA) -> dict[str, SlabTotals]:
    """:func:`slab_totals` of every case (default :data:`SLAB_BENCHMARK_MEDIA`), by case name."""
    return {c.name: slab_totals(c.medium, c.thickness, c.theta_i) for c in cases}
