"""The multipole of Donner & Jensen 2005: classical diffusion in a slab by dipole images.

Poles (Donner & Jensen 2005, the multipole)
-------------------------------------------
Depth z > 0 below the top face; the slab is 0 < z < T. With l = 1/σt', D = 1/(3σt'),
σtr = sqrt(3 σa σt') and each face's extrapolation distance z_b = 2 A D, A = (1 + F_dr)/(1 - F_dr)
from Groenhuis' F_dr at that face's index (:func:`bssrdf_ref.fresnel.classical_A`: the top face at
η = n_medium/n_above, the bottom at ``slab.eta_of_side(eta, "transmit")``), the dipole pairs
i = -n ... n are a positive source at z_r,i and a negative one at z_v,i,

    z_r,i = 2i (T + z_b0 + z_bT) + l,      z_v,i = 2i (T + z_b0 + z_bT) - l - 2 z_b0,

the images of the source at depth l in the two extrapolated boundaries z = -z_b0 and z = T + z_bT
(the fluence vanishes on both when the sum is infinite). The outward flux -D ∂φ/∂n of each pole
through a face, at distance r along it from the foot of the axis, is the flux term of the
standard dipole with the pole's signed depth below that face (a pole above the face counts
negative): h(ζ) = ζ (1 + σtr d) e^{-σtr d} / (4π d³), d = sqrt(r² + ζ²). So

    R(r) = α' Σ_i [h(z_r,i) - h(z_v,i)]           (top face, ζ = z),
    T(r) = α' Σ_i [h(T - z_r,i) - h(T - z_v,i)]   (bottom face, ζ = T - z, r under the entry point),

Donner & Jensen's R and T (their d is T here), with the signs and indices as REFERENCES.md
transcribes them and as a public port evaluates them (pbrt-v2-skin's multipole profile code:
the virtual pole with a minus sign and its signed depth, T with d - z in place of z); the
distances of T are to the bottom face. At i = 0 and T -> infinity this is Jensen et al.
2001, eq. 4 (``standard-dipole``). In both sums the poles' signed depths below the face form two
lattices of period 2P, P = T + z_b0 + z_bT: ζ = 2iP + b_r and 2iP + b_v with (b_r, b_v) =
(l, -(l + 2 z_b0)) on the top face and (T - l, T + l + 2 z_b0) on the bottom (i renumbered).

Evaluation, and where the series is truncated
---------------------------------------------
For r < P the pairs are summed outward in shells (pairs +i and -i) until a bound on all the rest
is at most 1e-6 of the sum (``TOLERANCE``) at that point (or at most 1e-15 of the summed
magnitudes, the sum's own round-off, where it crosses zero). The bound: a pair is the integral
of h' over an interval of length δ = 2(l + z_b0) whose points are at least m_i = 2|i|P - c from
the face (c = max(|b_r|, |b_v|) < 2P), |h'| <= β(d) = e^{-σtr d}(3/d³ + 3σtr/d² + σtr²/d)/(4π),
decreasing in d, and d >= (r + m_i)/√2; summing over |i| > n by an integral,

    |Σ_{|i|>n} pair_i| <= (3 δ / (√2 P)) e^{-σtr w} (1 + σtr w) / (4π w²),   w = (r + 2nP - c)/√2.

So one more pair, or any number more, changes no value by more than 1e-6 relative.

The image sum samples a smooth function of ζ at spacing 2P; far from the axis its terms, of the
size of the envelope e^{-σtr r}, cancel down to the slab's first mode, e^{-κ_1 r}, and the sum
loses r (κ_1 - σtr) / ln 10 digits to round-off. Where r (κ_1 - σtr) >= π (r >= P when σa = 0)
the same infinite sum is evaluated instead by Poisson summation over the lattice, the slab's
modes, exact term by term (∫ e^{-σ d}/d e^{-iωζ} dζ = 2 K0(r sqrt(σ² + ω²))):

    Σ_i h(2iP + b) = (1/(2π P)) Σ_{k>=1} ω_k K0(r κ_k) sin(ω_k b),   ω_k = π k/P, κ_k = sqrt(σtr² + ω_k²),

summed until the bound (4/P) ω_k K0(r κ_k) / (4π) <= (4/P) ω_k sqrt(π/(2 r κ_k)) e^{-r κ_k} / (4π)
on every further term, summed as a geometric series (its ratio falls with k), is at most 1e-6 of
the sum. (Nearer the axis the modes cancel instead: in a thick absorbing slab many have nearly
the envelope's size.) :func:`slab_flux` returns the pairs or modes each point took. On profiles
r <= 16 mean free paths of slabs 1.5-20 mean free paths thick (σs = 1, η = 1 and 1.3): at
σa = 0.01, 2-19 pairs and 1-5 modes; at σa = 0, where the tail falls as 1/n², 18-2602 pairs.

Totals (closed form)
--------------------
A pole's flux integrates over the plane to sign(ζ) e^{-σtr |ζ|}/2 (2π ∫ h r dr, r dr = d dd), so a
lattice sums to L(b) = sign(b) sinh(σtr (P - |b|)) / (2 sinh(σtr P)) for 0 < |b| < 2P
((P - |b|)/(2P) at σtr = 0), and

    R_total = α' sinh(σtr (T + z_bT - l)) cosh(σtr z_b0) / sinh(σtr P),
    T_total = α' sinh(σtr (l + z_b0)) cosh(σtr z_bT) / sinh(σtr P)      (T >= l),

the plane-source diffusion solution between the extrapolated boundaries; T -> infinity gives
Jensen's (α'/2)(e^{-σtr l} + e^{-σtr (l + 4AD)}), and σa = 0 gives R + T = α' = 1.

Conversion to DESIGN §1
-----------------------
As the standard dipole (:mod:`bssrdf_ref.models.standard_dipole`): flux term only, per unit power
entering, so the exitance is T12(θi) R(r) on the top face and T12(θi) T(r) on the bottom face,
with T12 at the top face's η, the source at depth l below the entry point at every θi. On the
half-space this model *is* the standard dipole (the same code); the registry lists it as such
(:func:`bssrdf_ref.models.same_on_halfspace`).

Domain
------
Diffusion, with the standard dipole's approximations, is known to fail in slabs a few mean free
paths thin, where much of the light crosses after few scatterings (a textbook summary in
REFERENCES.md: the multipole was checked against Monte Carlo for slabs of 2-20 mean free paths);
the tracer shows where. Three thinner cases the model itself flags with a
:class:`~bssrdf_ref.models.DomainWarning`, because its exitance turns negative there (measured in
the tests; nowhere else over the tests' grid of media and slabs):

* T < l: the source at depth l lies below the slab; T(r) < 0 near the axis. At T = l it lies on
  the bottom face and half its power would leave at the axis as a point, which neither the
  profile (finite as r -> 0: that pole adds nothing for r > 0) nor the total holds.
* z_bT > T + z_b0: far from the axis the slab's lowest mode sin(π(z + z_b0)/P) dominates, and
  its peak lies below the bottom face, so the diffusive flux there points inward: T(r) < 0.
* z_b0 > T + z_bT: the same at the top face (its far-field coefficient is proportional to
  sin(π(l + z_b0)/P) cos(π z_b0/P)): R(r) < 0 far from the axis.

A face whose index ratio is below about 0.73 gets A <= 0 from Groenhuis' fit (made for η > 1); its
extrapolation distance is taken as 0 there, with a DomainWarning (the half-space, the standard
dipole's code, keeps the fit's A).

References
----------
Donner & Jensen 2005, "Light diffusion in multi-layered translucent materials", SIGGRAPH (the
multipole: pole depths, R(r), T(r)); Jensen, Marschner, Levoy, Hanrahan 2001 (the dipole,
A and F_dr); Contini, Martelli, Zaccanti 1997 (the same image series for a slab in tissue optics).

Examples
--------
>>> from bssrdf_ref import Medium
>>> from bssrdf_ref.geometry import Slab
>>> m = Medium(sigma_s=1.0, sigma_a=0.01)
>>> R, T = (MODEL.total_on(m, 0.0, Slab(4.0), side) for side in ("reflect", "transmit"))
>>> bool(0 < T < R < MODEL.total(m))          # the slab reflects less than the half-space
True
>>> bool(R + T <= 1.0)
True
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from ..fresnel import classical_A, entry_transmittance
from . import dipole_geometry, standard_dipole
from .base import RadialModel

__all__ = ["Multipole", "SlabPoles", "SeriesSum", "slab_poles", "image_sum", "mode_sum", "slab_flux",
           "lattice_total", "slab_totals", "TOLERANCE", "MODEL"]

#: relative bound on everything the truncated series leaves out, at every point
TOLERANCE = 1e-6
#: ... or this fraction of the summed magnitudes of its terms (its round-off), where the sum is near 0
ROUNDOFF = 1e-15
_FIRST_BLOCK = 8  # shells (or modes) of the first block; each further block doubles
_MAX_TERMS = 1 << 20  # a safeguard only: no valid input comes near it (tests)
_INV_4PI = 1.0 / (4.0 * math.pi)


class SlabPoles(NamedTuple):
    """The multipole's configuration for one medium and slab (lengths in the medium's unit)."""

    alpha_p: float  # α'
    sigma_tr: float  # σtr = sqrt(3 σa σt')
    ell: float  # l = 1/σt', the source depth
    z_b_top: float  # 2 A D at the top face
    z_b_bottom: float  # 2 A D at the bottom face
    thickness: float  # T
    period: float  # P = T + z_b_top + z_b_bottom (the lattice period is 2P)

    def offsets(self, side: str) -> tuple[float, float]:
        """(b_r, b_v): the signed depths below ``side``'s face of the real and virtual pole of pair 0;
        pair i's are 2iP + b_r and 2iP + b_v (on the bottom face i runs the other way)."""
        l, zb0, t = self.ell, self.z_b_top, self.thickness
        return (l, -(l + 2.0 * zb0)) if side == "reflect" else (t - l, t + l + 2.0 * zb0)

    def mode_decay(self) -> float:
        """κ_1 - σtr: how much faster than the poles' envelope e^{-σtr r} the slab's first mode
        decays along the face (π/P at σtr = 0), written without cancellation."""
        w = math.pi / self.period
        return w * w / (math.sqrt(self.sigma_tr * self.sigma_tr + w * w) + self.sigma_tr)

    def pole_depths(self, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(i, z_r,i, z_v,i) for i = -n ... n: Donner & Jensen's pole depths below the top face."""
        i = np.arange(-int(n), int(n) + 1)
        shift = 2.0 * i * self.period
        return i, shift + self.ell, shift - self.ell - 2.0 * self.z_b_top


def slab_poles(medium, slab) -> SlabPoles:
    """The :class:`SlabPoles` of ``medium`` in ``slab`` (a :class:`bssrdf_ref.geometry.Slab`)."""
    st = medium.sigma_t_reduced
    D = 1.0 / (3.0 * st)
    # Groenhuis' fit turns A negative below η ≈ 0.73: a zero-fluence face there (warned, "Domain")
    z_top = 2.0 * max(float(classical_A(medium.eta)), 0.0) * D
    z_bottom = 2.0 * max(float(classical_A(slab.eta_of_side(medium.eta, "transmit"))), 0.0) * D
    t = float(slab.thickness)
    return SlabPoles(medium.albedo_reduced, math.sqrt(3.0 * medium.sigma_a * st), 1.0 / st, z_top, z_bottom, t,
                     t + z_top + z_bottom)


def _pair_flux(r, zeta_r, zeta_v, sigma_tr):
    """h(ζ_r) - h(ζ_v) of poles at signed depths ζ below the face: the dipole's flux term with the
    virtual pole's height -ζ_v. A pole on the face itself (ζ = 0: a slab exactly l thick) adds
    nothing for r > 0, and is given that limit at r = 0 instead of 0/0."""
    with np.errstate(invalid="ignore", divide="ignore"):
        out = dipole_geometry.dipole_flux(r, zeta_r, -zeta_v, sigma_tr)
    bad = ~np.isfinite(out)
    if np.any(bad):  # only (r, ζ_r) = (0, 0); the virtual pole alone: its pair formula at (ζ_v, ζ_v), halved
        alone = -0.5 * dipole_geometry.dipole_flux(r, zeta_v, zeta_v, sigma_tr)
        out = np.where(bad, np.broadcast_to(alone, np.shape(out)), out)
    return out


def image_sum(r, offsets, period, sigma_tr, n):
    """Σ_{i=-n}^{n} [h(2iP + b_r) - h(2iP + b_v)] at distances ``r``: the pairs summed directly."""
    r = np.asarray(r, dtype=np.float64)
    b_r, b_v = offsets
    shift = 2.0 * period * np.arange(-int(n), int(n) + 1).reshape((-1,) + (1,) * r.ndim)
    return np.sum(_pair_flux(r, shift + b_r, shift + b_v, sigma_tr), axis=0)


def _mode_terms(r, k, offsets, period, sigma_tr):
    """The terms k of the mode sum and their bounds (4/P) ω_k K0(r κ_k)/(4π), shape (k, r)."""
    from scipy.special import k0e  # here: the model loads without scipy

    omega = (math.pi / period) * np.asarray(k, dtype=np.float64)[:, None]
    x = r[None, :] * np.sqrt(sigma_tr * sigma_tr + omega * omega)
    bessel = k0e(x) * np.exp(-x)
    b_r, b_v = offsets
    scale = 2.0 * _INV_4PI / period
    return scale * omega * bessel * (np.sin(omega * b_r) - np.sin(omega * b_v)), 2.0 * scale * omega * bessel


def mode_sum(r, offsets, period, sigma_tr, k_max):
    """The same lattice sum by its modes k = 1 ... k_max (Poisson summation), for r > 0."""
    r = np.atleast_1d(np.asarray(r, dtype=np.float64))
    return np.sum(_mode_terms(r, np.arange(1, int(k_max) + 1), offsets, period, sigma_tr)[0], axis=0)


def _image_tail(r, n, p: SlabPoles, offsets):
    """Bound on |Σ_{|i|>n} pair_i| at ``r`` (module docstring), for arrays n >= 1."""
    c = max(abs(offsets[0]), abs(offsets[1]))
    delta = 2.0 * (p.ell + p.z_b_top)
    w = (r + 2.0 * n * p.period - c) / math.sqrt(2.0)
    s = p.sigma_tr
    with np.errstate(divide="ignore", invalid="ignore"):
        bound = (3.0 * delta / (math.sqrt(2.0) * p.period)) * _INV_4PI * np.exp(-s * w) * (1.0 + s * w) / (w * w)
    return np.where(w > 0.0, bound, np.inf)


def _mode_tail(r, k, p: SlabPoles):
    """Bound on |Σ_{j>k} term_j| at ``r`` > 0 (module docstring), for arrays k >= 1."""
    s, scale = p.sigma_tr, 4.0 * _INV_4PI / p.period
    w1, w2 = math.pi * (k + 1) / p.period, math.pi * (k + 2) / p.period
    k1, k2 = np.sqrt(s * s + w1 * w1), np.sqrt(s * s + w2 * w2)
    first = scale * w1 * np.sqrt(math.pi / (2.0 * r * k1)) * np.exp(-r * k1)
    ratio = (k + 2) / (k + 1) * np.exp(-r * (k2 - k1))
    with np.errstate(divide="ignore"):
        return np.where(ratio < 1.0, first / (1.0 - ratio), np.inf)


class SeriesSum(NamedTuple):
    """The multipole's lattice sum at each point, and the terms it took there."""

    value: np.ndarray  # Σ_i [h(2iP + b_r) - h(2iP + b_v)] (without α' and T12)
    pairs: np.ndarray  # n: pairs -n ... n were summed (-1 where the modes were)
    modes: np.ndarray  # modes 1 ... K were summed (0 where the pairs were)


def _converge(r, first, terms, tail):
    """Sum ``terms(j0, j1, idx)`` (a block of terms j0 < j <= j1 at the points ``idx``, shape
    (j1 - j0, len(idx))) after ``first`` until ``tail(r, j)`` is within TOLERANCE of the sum, or
    ROUNDOFF of the summed magnitudes. Fixed blocks, so a point's value does not depend on the
    others. Returns (sums, terms taken)."""
    total, mag = first.copy(), np.abs(first)
    count = np.zeros(r.shape, dtype=np.int64)
    todo = np.arange(r.size)
    j0, block = 0, _FIRST_BLOCK
    while todo.size:
        if j0 >= _MAX_TERMS:
            raise RuntimeError("the multipole series did not converge")  # unreachable for valid input (tests)
        blk = terms(j0, j0 + block, todo)
        sums = total[todo] + np.cumsum(blk, axis=0)
        mags = mag[todo] + np.cumsum(np.abs(blk), axis=0)
        j = np.arange(j0 + 1, j0 + block + 1)[:, None]
        bound = tail(r[todo][None, :], j)
        ok = (bound <= TOLERANCE * np.abs(sums)) | (bound <= ROUNDOFF * mags)
        done = ok.any(axis=0)
        at = np.argmax(ok, axis=0)
        idx = todo[done]
        total[idx] = sums[at[done], np.flatnonzero(done)]
        count[idx] = j0 + 1 + at[done]
        total[todo[~done]], mag[todo[~done]] = sums[-1, ~done], mags[-1, ~done]
        todo = todo[~done]
        j0, block = j0 + block, 2 * block
    return total, count


def slab_flux(r, p: SlabPoles, side: str) -> SeriesSum:
    """The lattice sum of ``side``'s face at distances ``r`` (any shape), converged as the module
    docstring says: the pairs where r (κ_1 - σtr) < π, the modes beyond."""
    r = np.asarray(r, dtype=np.float64)
    flat = r.ravel()
    offsets = p.offsets(side)
    value = np.zeros(flat.shape)
    pairs = np.full(flat.shape, -1, dtype=np.int64)
    modes = np.zeros(flat.shape, dtype=np.int64)
    near = flat * p.mode_decay() < math.pi
    if np.any(near):
        rn = flat[near]
        b_r, b_v = offsets

        def shells(j0, j1, idx):
            i = np.arange(j0 + 1, j1 + 1)[:, None] * (2.0 * p.period)
            ri = rn[idx][None, :]
            return _pair_flux(ri, i + b_r, i + b_v, p.sigma_tr) + _pair_flux(ri, b_r - i, b_v - i, p.sigma_tr)

        first = _pair_flux(rn, b_r, b_v, p.sigma_tr)
        value[near], pairs[near] = _converge(rn, first, shells, lambda rr, j: _image_tail(rr, j, p, offsets))
    if np.any(~near):
        rf = flat[~near]

        def terms(j0, j1, idx):
            return _mode_terms(rf[idx], np.arange(j0 + 1, j1 + 1), offsets, p.period, p.sigma_tr)[0]

        value[~near], modes[~near] = _converge(rf, np.zeros(rf.shape), terms, lambda rr, j: _mode_tail(rr, j, p))
    return SeriesSum(value.reshape(r.shape), pairs.reshape(r.shape), modes.reshape(r.shape))


def lattice_total(b: float, period: float, sigma_tr: float) -> float:
    """Σ_i sign(2iP + b) e^{-σtr |2iP + b|} / 2, the plane integral of one lattice of poles: with b
    taken into [-P, P] (the same lattice), sign(b) sinh(σtr (P - |b|)) / (2 sinh(σtr P)), written
    without overflow; 0 for a pole on the face (b = 0, whose limit is a point of weight ±1/2)."""
    if not period > 0.0:
        raise ValueError(f"period must be > 0; got {period}")
    b = b - 2.0 * period * round(b / (2.0 * period))
    a = abs(b)
    if a == 0.0:
        return 0.0
    if sigma_tr == 0.0:
        ratio = (period - a) / period
    else:  # sinh(s (P - a)) / sinh(s P) = e^{-s a} (1 - e^{-2 s (P - a)}) / (1 - e^{-2 s P})
        ratio = (math.exp(-sigma_tr * a) * math.expm1(-2.0 * sigma_tr * (period - a))
                 / math.expm1(-2.0 * sigma_tr * period))
    return (0.5 if b > 0.0 else -0.5) * ratio


def slab_totals(p: SlabPoles, side: str) -> float:
    """∫ of the lattice sum of ``side`` over its face (without α' and T12): L(b_r) - L(b_v). A pole
    on the face (T = l) adds nothing, as in the profile (its limit from inside would be a point
    of weight 1/2 at the axis)."""
    b_r, b_v = p.offsets(side)
    return lattice_total(b_r, p.period, p.sigma_tr) - lattice_total(b_v, p.period, p.sigma_tr)


class Multipole(RadialModel):
    """Donner & Jensen 2005 multipole in a slab, classical A per face, times T12; on the
    half-space, the standard dipole."""

    name = "multipole"
    label = "multipole (Donner & Jensen 2005)"
    reference = "Donner & Jensen 2005 (multipole of a slab), Jensen et al. 2001 eq. 4-5; closed-form R and T totals"
    orders = "multiple"
    directional = False
    geometries = ("halfspace", "slab")

    def _rd_radial(self, medium, r, theta_i):
        return standard_dipole.MODEL._rd_radial(medium, r, theta_i)

    def _total(self, medium, theta_i):
        return standard_dipole.MODEL._total(medium, theta_i)

    def _radial_on(self, medium, r, theta_i, geometry, side):
        p = slab_poles(medium, geometry)
        scale = p.alpha_p * entry_transmittance(theta_i, medium.eta)
        if scale == 0.0:
            return np.zeros(r.shape)
        return scale * slab_flux(r, p, side).value

    def _total_on(self, medium, theta_i, geometry, side):
        p = slab_poles(medium, geometry)
        return entry_transmittance(theta_i, medium.eta) * p.alpha_p * slab_totals(p, side)

    def geometry_issues(self, geometry=None, medium=None) -> list[str]:
        """The standard dipole's (none) and, in a slab, the thin cases where the exitance turns
        negative (module docstring, "Domain")."""
        issues = super().geometry_issues(geometry, medium)
        if medium is None or getattr(geometry, "kind", None) != "slab":
            return issues
        p = slab_poles(medium, geometry)
        t = p.thickness
        for face, eta in (("top", medium.eta), ("bottom", geometry.eta_of_side(medium.eta, "transmit"))):
            if float(classical_A(eta)) <= 0.0:
                issues.append(f"Groenhuis' F_dr fit gives A <= 0 at the {face} face's eta = {eta:g} (below about 0.73): "
                              "its extrapolation distance is taken as 0")
        if t <= p.ell:
            issues.append(f"slab thickness {t:g} is not above one mean free path 1/sigma_t' = {p.ell:g}: the source "
                          "lies below (or on) the bottom face and the transmittance is negative (or misses a point) "
                          "near the axis")
        for face, mine, other in (("bottom", p.z_b_bottom, p.z_b_top), ("top", p.z_b_top, p.z_b_bottom)):
            if mine > t + other:
                what = "transmittance" if face == "bottom" else "reflectance"
                issues.append(f"the {face} face's extrapolation distance {mine:g} exceeds the thickness plus the "
                              f"other face's ({t + other:g}): the {what} is negative far from the axis")
        return issues


MODEL = Multipole()
