"""Burley's normalized diffusion with the Christensen & Burley 2015 scaling fits.

Formula (Christensen & Burley 2015, Pixar technical memo 15-04)
---------------------------------------------------------------
The reflectance profile (memo eq. 2-3), with d = l / s:

    R(r) = A (e^{-r/d} + e^{-r/(3d)}) / (8 pi d r),      2 pi ∫_0^∞ R(r) r dr = A,

whose radial cdf is 1 - e^{-r/d}/4 - 3 e^{-r/(3d)}/4 (memo eq. 11). A is the surface albedo (the
total diffuse reflectance, single scattering included: ``orders = "all"``) and s(A) one of the
memo's hand-made fits to Monte Carlo profiles of a half-space with isotropic scattering::

    searchlight, mean free path  l = 1/sigma_t'   s = 1.85 - A + 7 |A - 0.8|^3     (eq. 5)
    diffuse surface transmission, l = 1/sigma_t'  s = 1.9 - A + 3.5 (A - 0.8)^2    (eq. 6)
    searchlight, diffuse mfp l_d = 1/sigma_tr     s = 3.5 + 100 (A - 0.33)^4       (eq. 8)

with, for eq. 8, sigma_tr = sqrt(sigma_a / D), D = (sigma_a + sigma_t')/(3 sigma_t'^2) (memo §5;
Grosjean's D, as appleseed reads it; a secondary summary of the memo prints sigma_t + sigma_s,
UNCERTAIN). The memo fits s over A = 0.01 ... 0.99 (memo §3.2).

Choices
-------
* **Default fit: searchlight + mean free path (eq. 5).** Our scene is a collimated pencil beam
  (the memo's searchlight, fitted for perpendicular incidence), and the medium gives l = 1/sigma_t'
  directly. Eq. 6 is for cosine-distributed (diffuse) entry, not a beam. Eq. 8 needs the diffuse
  mean free path 1/sigma_tr, which is infinite at sigma_a = 0. The other two are available as
  ``BurleyNormalizedDiffusion("diffuse-mfp")`` / ``("searchlight-dmfp")``; only the default is
  registered.
* **A from the physical parameters.** The memo takes A as an input and publishes no formula for A
  in terms of sigma_s, sigma_a: its A is the total reflectance that its Monte Carlo searchlight
  run produced for the given single-scattering albedo. The exact value of that quantity for an
  index-matched half-space with isotropic scattering and normal incidence is Chandrasekhar's
  plane albedo, which is what we use (with the similarity albedo alpha' for g != 0):

      A = 1 - sqrt(1 - alpha') H(alpha', 1)   (:func:`exact_halfspace.plane_albedo` at mu0 = 1).

  Consequences, by construction: at eta = 1, g = 0, theta_i = 0 the total equals the exact plane
  albedo; what this model is tested on is the *shape* s(A). For eta != 1 A stays the
  index-matched albedo (internal reflection is not in it; the memo's S = C F_t R F_t applies
  Fresnel outside R), and for oblique incidence A stays the normal-incidence albedo.
  Whether the memo's Monte Carlo used a refractive boundary is UNCERTAIN (the memo could not be
  read in full here).
* **r = 0.** R has an integrable 1/r singularity. For r < eps d, eps = ``R_PLATEAU`` = 1e-6,
  Rd returns the average of R over the disc of radius eps d, A cdf(eps d) / (pi (eps d)^2):
  finite, and the plane integral is unchanged (the disc holds exactly the power the true R puts
  there). For r >= eps d the formula is evaluated as it stands.

Conversion to DESIGN §1
-----------------------
The memo's BSSRDF is S = C F_t(omega_i) R(r) F_t(omega_o) with C normalising the exit lobe, so the
exitance per unit incident power is Rd(x, y) = T12(theta_i) R(sqrt(x^2 + y^2)) and the closed-form
total is T12(theta_i) A.

References
----------
Christensen, Burley 2015, "Approximate reflectance profiles for efficient subsurface
scattering", Pixar technical memo 15-04, eq. 2-3 (profile), 5, 6, 8 (scaling fits), 11 (cdf).
Chandrasekhar 1960, Radiative Transfer (H-function, plane albedo 1 - sqrt(1 - alpha) H(mu0)).

Examples
--------
>>> round(scaling_factor(0.8), 3)              # eq. 5 at its minimum of |A - 0.8|
1.05
>>> round(surface_albedo(0.99), 4)             # exact index-matched plane albedo, alpha = 0.99
0.7527
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np

from ..fresnel import entry_transmittance
from .base import RadialModel
from .exact_halfspace import plane_albedo

__all__ = [
    "BurleyNormalizedDiffusion",
    "SCALING_FITS",
    "scaling_factor",
    "surface_albedo",
    "R_PLATEAU",
    "MODEL",
]

#: below r = R_PLATEAU * d the profile is replaced by its disc average (see module docstring)
R_PLATEAU = 1e-6

#: the fitted range of A in the memo (§3.2)
A_FIT_RANGE = (0.01, 0.99)


def _s_searchlight_mfp(A):
    """Memo eq. 5: searchlight configuration, mean free path parameterization."""
    x = np.abs(A - 0.8)
    return 1.85 - A + 7.0 * x * x * x


def _s_diffuse_mfp(A):
    """Memo eq. 6: diffuse surface transmission, mean free path parameterization."""
    x = A - 0.8
    return 1.9 - A + 3.5 * x * x


def _s_searchlight_dmfp(A):
    """Memo eq. 8: searchlight configuration, diffuse mean free path parameterization."""
    x = (A - 0.33) ** 2
    return 3.5 + 100.0 * x * x


#: configuration name -> (s(A), which length it scales: "mfp" or "dmfp")
SCALING_FITS = {
    "searchlight-mfp": (_s_searchlight_mfp, "mfp"),
    "diffuse-mfp": (_s_diffuse_mfp, "mfp"),
    "searchlight-dmfp": (_s_searchlight_dmfp, "dmfp"),
}


def scaling_factor(A, config: str = "searchlight-mfp"):
    """The memo's scaling factor s(A) for ``config`` (a key of :data:`SCALING_FITS`)."""
    if config not in SCALING_FITS:
        raise ValueError(f"config must be one of {', '.join(SCALING_FITS)}; got {config!r}")
    out = SCALING_FITS[config][0](np.asarray(A, dtype=np.float64))
    return float(out) if out.ndim == 0 else out


@lru_cache(maxsize=4096)
def surface_albedo(alpha_prime: float) -> float:
    """A = 1 - sqrt(1 - alpha') H(alpha', 1): exact index-matched plane albedo at normal incidence.

    Evaluated with :func:`bssrdf_ref.models.exact_halfspace.plane_albedo`; A(0) = 0, A(1) = 1.
    """
    a = min(max(float(alpha_prime), 0.0), 1.0)
    if a <= 0.0:
        return 0.0
    return float(plane_albedo(a, 1.0))


class BurleyNormalizedDiffusion(RadialModel):
    """Burley normalized diffusion, Christensen & Burley 2015 s(A) fit, times T12 (see module doc)."""

    label = "Burley normalized diffusion (Christensen & Burley 2015)"
    reference = "Christensen & Burley 2015, Pixar memo 15-04, eq. 2-3, 5, 6, 8, 11"
    orders = "all"
    directional = False

    def __init__(self, config: str = "searchlight-mfp"):
        if config not in SCALING_FITS:
            raise ValueError(f"config must be one of {', '.join(SCALING_FITS)}; got {config!r}")
        self.config = config
        self.name = "burley" if config == "searchlight-mfp" else f"burley-{config}"
        if config != "searchlight-mfp":
            self.label = f"{type(self).label} [{config}]"

    def parameters(self, medium):
        """(A, s, d) for ``medium``: surface albedo, scaling factor and profile length d = l/s."""
        A = surface_albedo(medium.albedo_reduced)
        s_fun, length = SCALING_FITS[self.config]
        s = float(s_fun(A))
        if length == "mfp":
            ell = medium.mean_free_path
        else:
            st = medium.sigma_t_reduced
            D = (medium.sigma_a + st) / (3.0 * st * st)
            sigma_tr = math.sqrt(medium.sigma_a / D)
            ell = 1.0 / sigma_tr if sigma_tr > 0.0 else math.inf
        return A, s, ell / s

    def domain_issues(self, medium, theta_i=0.0):
        issues = []
        A = surface_albedo(medium.albedo_reduced)
        lo, hi = A_FIT_RANGE
        if not lo <= A <= hi:
            issues.append(f"surface albedo A = {A:.4g} is outside the range {lo}..{hi} the memo fitted s(A) over")
        if SCALING_FITS[self.config][1] == "dmfp" and medium.sigma_a == 0.0:
            issues.append("sigma_a = 0: the diffuse mean free path is infinite and the profile vanishes")
        return issues

    def _rd_radial(self, medium, r, theta_i):
        A, s, d = self.parameters(medium)
        scale = A * entry_transmittance(theta_i, medium.eta)
        if not math.isfinite(d):
            return np.zeros_like(r)
        r_min = R_PLATEAU * d
        rr = np.maximum(r, r_min)
        e3 = np.exp(rr * (-1.0 / (3.0 * d)))
        out = e3 * e3
        out *= e3
        out += e3
        out /= rr
        out *= scale / (8.0 * math.pi * d)
        # disc average of R over radius r_min: A cdf(r_min) / (pi r_min^2)
        x = R_PLATEAU
        cdf = -0.25 * math.expm1(-x) - 0.75 * math.expm1(-x / 3.0)
        plateau = scale * cdf / (math.pi * r_min * r_min)
        return np.where(r < r_min, plateau, out)

    def _total(self, medium, theta_i):
        return entry_transmittance(theta_i, medium.eta) * surface_albedo(medium.albedo_reduced)


MODEL = BurleyNormalizedDiffusion()
