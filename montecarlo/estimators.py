"""The estimator a scene needs: the plane-of-incidence tally and the variance reduction, by rule.

:func:`choose` is what ``bssrdf-ref trace`` and a scene made for a medium use when no estimator
is asked for. The rule comes from the figures of merit measured on catalogue scenes by
``benchmarks/bench_estimators.py`` (the plane tally) and ``benchmarks/bench_adjoint.py`` (the
variance technique); the tables and their reading are in ``benchmarks/estimators.md``, whose
technique table records this rule's choice per scene (tests/montecarlo/test_estimators_rule.py
holds the rule against the measured figures).
"""

from __future__ import annotations

from bssrdf_ref.medium import Medium

__all__ = ["choose", "choose_variance", "PER_BIN_BEYOND_MFP", "PILOT_BELOW_ALBEDO", "PILOT_FROM_THETA",
           "PILOT_FROM_G", "DWIVEDI_FROM_ALBEDO", "DWIVEDI_BELOW_ALBEDO", "DWIVEDI_FROM_THETA"]


#: beyond this many transport mean free paths of counted range, the per-bin next-event tally
#: reaches the far bins sooner than the mixture (measured: paper panel σa = σs = 1 at 45°, |x| to
#: 32 mfp: 1665 s against 14721 s to 1% extrapolated; the σa = 0.1 panel, 18 mfp: 86 s against 83 s)
PER_BIN_BEYOND_MFP = 24.0

#: below this reduced albedo, from this incidence angle (degrees) or from this asymmetry g, the
#: windows learnt from pilot rounds (the dipole adjoint is poor at low albedo, at grazing light
#: and for forward scattering; benchmarks/estimators.md), except where the Dwivedi walk is the pick
PILOT_BELOW_ALBEDO = 0.5
PILOT_FROM_THETA = 75.0
PILOT_FROM_G = 0.5

#: the Dwivedi walk inside the dipole adjoint windows (isotropic media, g < PILOT_FROM_G) where
#: DWIVEDI_FROM_ALBEDO <= α' < DWIVEDI_BELOW_ALBEDO and DWIVEDI_FROM_THETA <= θi < PILOT_FROM_THETA.
#: Measured (benchmarks/estimators.md, "Dwivedi walk in target runs", and the 52 references traced
#: with it): at oblique incidence the walk reached the target sooner in 22 of 36 catalogue scenes
#: (geometric mean 1.5x; 27 met against 21) and in 9 of 10 target runs at α' 0.3-0.91; at normal
#: incidence it gained nothing (8 of 16 catalogue scenes sooner, geometric mean 0.86x, 9 met
#: against 11; 5 of 6 target runs sooner; 1.0x over the 22) and flagged more bins; at α' >= 0.96
#: the windows alone were 1.4-2.1x sooner, at α' <= 0.1 the pilot windows 1.3-13x sooner in 5 of 6
#: runs. No scene was measured between 0° and 30° or between α' 0.1 and 0.3.
DWIVEDI_FROM_ALBEDO = 0.3
DWIVEDI_BELOW_ALBEDO = 0.95
DWIVEDI_FROM_THETA = 15.0


def choose_variance(medium: Medium, theta_i: float) -> tuple[str, str]:
    """(technique of :mod:`montecarlo.variance`, why) for a scene (benchmarks/estimators.md):

    * θi >= :data:`PILOT_FROM_THETA` or g >= :data:`PILOT_FROM_G`: ``"pilot"`` (windows learnt from
      pilot rounds of the run), where the diffusion dipole is a poor adjoint;
    * :data:`DWIVEDI_FROM_ALBEDO` <= α' < :data:`DWIVEDI_BELOW_ALBEDO` at θi >= :data:`DWIVEDI_FROM_THETA`:
      ``"dwivedi"`` (the Dwivedi walk, free paths and directions biased along the adjoint's
      importance gradient, inside the dipole adjoint's windows), where the far field of an
      isotropic medium of moderate albedo lit obliquely needs the directional importance that
      spatial windows cannot give;
    * else α' < :data:`PILOT_BELOW_ALBEDO`: ``"pilot"``;
    * else (albedo at least 0.5, or at least 0.95 lit obliquely): ``"adjoint"`` (FW-CADIS windows
      from the dipole adjoint), which needs no pilot rounds and whose windows are known before the
      run (their digest is in the run's inputs).

    Measured on 21 scenes, worst counted bin's figure of merit against lateral splitting (today's
    rule before issue 15): the pick among splitting, adjoint and pilot windows is never below 0.8x
    and within 4x of the best technique measured (1.3-87x over splitting, median 4.3x); the Dwivedi
    walk against those windows in 25 target runs, each scene to its own target, and on the 52
    catalogue scenes traced with it (:data:`DWIVEDI_FROM_THETA`'s comment).
    """
    a = medium.albedo_reduced
    if theta_i >= PILOT_FROM_THETA or medium.g >= PILOT_FROM_G:
        return "pilot", (f"pilot windows: θi >= {PILOT_FROM_THETA:g}° or g >= {PILOT_FROM_G:g}, where the "
                         "dipole adjoint is poor")
    if DWIVEDI_FROM_ALBEDO <= a < DWIVEDI_BELOW_ALBEDO and theta_i >= DWIVEDI_FROM_THETA:
        return "dwivedi", (f"Dwivedi walk in the dipole adjoint windows: {DWIVEDI_FROM_ALBEDO:g} <= α' < "
                           f"{DWIVEDI_BELOW_ALBEDO:g}, {DWIVEDI_FROM_THETA:g}° <= θi < {PILOT_FROM_THETA:g}°, "
                           f"g < {PILOT_FROM_G:g}")
    if a < PILOT_BELOW_ALBEDO:
        return "pilot", f"pilot windows: α' < {PILOT_BELOW_ALBEDO:g}, where the dipole adjoint is poor"
    return "adjoint", (f"dipole adjoint windows: α' >= {PILOT_BELOW_ALBEDO:g}, θi < {PILOT_FROM_THETA:g}°, "
                       f"g < {PILOT_FROM_G:g}")


def choose(medium: Medium, theta_i: float, r_max: float | None = None) -> dict:
    """``{"plane_estimator", "nee_method", "variance", "reason"}`` for a scene whose counted bins
    reach ``r_max`` (the medium's length unit; None: not known) from the entry point.

    Next-event estimation on the plane bins for every scene: the far bins, where the targets
    bind, get tracks from the windows and a score from every vertex near them. The per-vertex
    mixture (``PlaneNEE``'s default method) is measured on 14 catalogue scenes
    (benchmarks/estimators.md): the fastest to the scene's target in 8, within 2x of the fastest
    in 12, at most 4.6x slower, anisotropic, grazing and index-mismatched scenes included. Past
    :data:`PER_BIN_BEYOND_MFP` mean free paths the mixture's one point per vertex lands in the
    far bins too rarely, and the per-bin method, which evaluates every bin in reach, is ahead
    (benchmarks/bench_time_to_accuracy.py). ``variance`` is the technique of
    :mod:`montecarlo.variance` that :func:`choose_variance` picks (``simulate(..., variance=...)``).
    """
    far = r_max is not None and r_max / medium.mean_free_path > PER_BIN_BEYOND_MFP
    method = "per-bin" if far else "mixture"
    var, why_var = choose_variance(medium, theta_i)
    why = (f"per-bin next-event: bins beyond {PER_BIN_BEYOND_MFP:g} mean free paths" if far
           else "next-event mixture: fastest to the target in 8 of 14 measured scenes, within 2x in 12 "
                "(benchmarks/estimators.md)")
    return {"plane_estimator": "nee", "nee_method": method, "variance": var, "reason": f"{why}; {why_var}"}
