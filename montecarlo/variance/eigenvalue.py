"""The discrete eigenvalue ν of the transport equation in a half-space: the decay length of the
far-field importance (Dwivedi 1982; Křivánek & d'Eon 2014), shared by the Dwivedi walk's guide
(:mod:`montecarlo.variance.dwivedi`) and the window checkpoints' step (:mod:`~montecarlo.variance.windows`).

For isotropic scattering with single-scattering albedo α, ν > 1 solves α ν atanh(1/ν) = 1, i.e.
(α ν / 2) ln((ν + 1)/(ν - 1)) = 1 (ν ≈ 1.0444 at α = 0.5); far from the surface and the source
the importance falls off as e^(-σt d / ν), so ν/σt is the length over which it changes by e.
For anisotropic scattering the similarity relation gives ν = ν0(α') σt / σt' (:func:`medium_nu`),
which keeps the diffusion decay rate σt'/ν0(α').
"""

from __future__ import annotations

import math

__all__ = ["dwivedi_nu", "medium_nu", "NU_MIN_EXCESS", "NU_MAX"]

#: ν is kept in [1 + NU_MIN_EXCESS, NU_MAX]: below, the density p_D is not representable near
#: μ = 1 (at α -> 0, ν - 1 ~ 2 e^(-2/α)); above, the guide is uniform and unstretched to 1e-6
NU_MIN_EXCESS = 1e-6
NU_MAX = 1e6


def dwivedi_nu(albedo: float) -> float:
    """The discrete eigenvalue ν of isotropic scattering: α ν atanh(1/ν) = 1 (module docstring),
    clamped to [1 + NU_MIN_EXCESS, NU_MAX].

    >>> round(dwivedi_nu(0.5), 4)
    1.0444
    """
    a = float(albedo)
    if not (math.isfinite(a) and 0.0 <= a <= 1.0):
        raise ValueError(f"albedo must be in [0, 1]; got {albedo!r}")
    if a == 0.0:
        return 1.0 + NU_MIN_EXCESS
    if a >= 1.0:
        return NU_MAX

    def f(t):  # in t = ln(ν - 1): (α ν / 2) ln(1 + 2/(ν - 1)) - 1
        d = math.exp(t)
        return 0.5 * a * (1.0 + d) * (math.log(2.0 + d) - t) - 1.0

    lo, hi = -800.0, math.log(NU_MAX)
    if f(hi) > 0.0:  # α so close to 1 that ν > NU_MAX
        return NU_MAX
    if f(lo) < 0.0:  # cannot happen for α > 0 in double precision; kept as a guard
        return 1.0 + NU_MIN_EXCESS
    from scipy.optimize import brentq  # here, not at import: scipy.optimize is a second on every trace's start-up

    nu = 1.0 + math.exp(brentq(f, lo, hi, xtol=1e-14, rtol=1e-14))
    return min(max(nu, 1.0 + NU_MIN_EXCESS), NU_MAX)


def medium_nu(medium) -> float:
    """ν of ``medium`` in units of its mean free path 1/σt: ν0(α') σt / σt' (module docstring),
    clamped to NU_MAX."""
    return min(dwivedi_nu(medium.albedo_reduced) * medium.sigma_t / medium.sigma_t_reduced, NU_MAX)
