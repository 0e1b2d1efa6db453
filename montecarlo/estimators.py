"""The estimator a scene needs: the plane-of-incidence tally and the variance reduction, by rule.

:func:`choose` is what ``bssrdf-ref trace`` and a scene made for a medium use when no estimator
is asked for. The rule comes from the figures of merit measured on catalogue scenes by
``benchmarks/bench_estimators.py`` (the plane tally) and ``benchmarks/bench_adjoint.py`` (the
variance technique); the tables and their reading are in ``benchmarks/estimators.md``, whose
technique table records this rule's choice per scene (tests/montecarlo/test_estimators_rule.py
holds the rule against the measured figures).

A run's technique is chosen for one quantity (``optimize``, ``bssrdf-ref trace --optimize``):
``"bins"``, the worst counted bin's figure of merit (the default, the rule above), or
``"total"``, the total diffuse reflectance's figure of merit alone (:func:`choose_for_total`,
measured by ``benchmarks/bench_total_fom.py``).
"""

from __future__ import annotations

from bssrdf_ref.geometry import as_geometry
from bssrdf_ref.medium import Medium

__all__ = ["choose", "choose_variance", "choose_slab_variance", "choose_sphere_variance", "SPHERE_SPLIT_FROM_RADIUS", "SPHERE_LOW_ALBEDO", "SPHERE_LOW_ALBEDO_SPLIT_FROM_RADIUS",
           "SPHERE_LOW_ALBEDO_KAPPA_BELOW_RADIUS", "SPHERE_LOW_ALBEDO_KAPPA",
           "SPHERE_NO_HEAVY_ROULETTE_ALBEDO", "SPHERE_NO_HEAVY_ROULETTE_RADIUS", "SLAB_PILOT_BELOW_ALBEDO", "SLAB_PILOT_THIN_ALBEDO",
           "SLAB_PILOT_THIN", "SLAB_ADJOINT", "choose_for_total", "OPTIMIZE", "PER_BIN_BEYOND_MFP", "PILOT_BELOW_ALBEDO",
           "PILOT_FROM_THETA", "PILOT_FROM_G"]

#: what a run's technique can be chosen for: the quantity whose figure of merit it maximises
OPTIMIZE = {"bins": "the worst counted bin", "total": "the total"}


#: beyond this many transport mean free paths of counted range, the per-bin next-event tally
#: reaches the far bins sooner than the mixture (measured: paper panel σa = σs = 1 at 45°, |x| to
#: 32 mfp: 1665 s against 14721 s to 1% extrapolated; the σa = 0.1 panel, 18 mfp: 86 s against 83 s)
PER_BIN_BEYOND_MFP = 24.0

#: below this reduced albedo, from this incidence angle (degrees) or from this asymmetry g, the
#: windows learnt from pilot rounds; the dipole adjoint's windows elsewhere (benchmarks/estimators.md,
#: "The rule in target runs, with checkpoints"). Measured in target runs with every window's flight
#: checkpoints, 40 scenes at α' 0.3-0.91: pilot windows sooner than the adjoint's at α' <= 0.5 in 16
#: of 20 (the σa = 1 panels at 45-60°: 13.9-17.0 s against 23.2-43.8 s), the adjoint's sooner at
#: α' >= 0.7 in 16 of 19 (the σa = 0.1 panels: 10.6-20.9 s against 20.7-28.0 s); between 0.5 and
#: 0.7 only jensen-skin1-b at 45° (0.68) was measured, where the pilot windows were sooner (1.9 s
#: against 3.7 s). The Dwivedi walk was the fastest in none of the 40 (and in 1 of 22 scenes
#: measured before, by 1.05x), so no scene picks it
PILOT_BELOW_ALBEDO = 0.6
PILOT_FROM_THETA = 75.0
PILOT_FROM_G = 0.5


def choose_variance(medium: Medium, theta_i: float, geometry=None) -> tuple[str, str]:
    """(technique of :mod:`montecarlo.variance`, why) for a scene in the half-space
    (benchmarks/estimators.md); on a slab :func:`choose_slab_variance`:

    * α' < :data:`PILOT_BELOW_ALBEDO`, θi >= :data:`PILOT_FROM_THETA` or g >= :data:`PILOT_FROM_G`:
      ``"pilot"`` (windows learnt from pilot rounds of the run), where the diffusion dipole is a
      poor adjoint;
    * else (albedo at least 0.6, not grazing, g < 0.5): ``"adjoint"`` (FW-CADIS windows from the
      dipole adjoint), which needs no pilot rounds and whose windows are known before the run
      (their digest is in the run's inputs).

    Both with their flight checkpoints. Measured against lateral splitting (the rule before
    issue 15), worst counted bin's figure of merit at fixed time on 21 scenes: the pick is 2.4-2259x
    and within 4x of the best technique; in target runs on 40 scenes (the 36 the Dwivedi walk was
    picked for and α' = 0.5 at 0°): the pick's seconds to the whole target within 1.2x of the
    fastest technique's in 36 and at most 2.1x (:data:`PILOT_BELOW_ALBEDO`'s comment).
    """
    g = as_geometry(geometry)
    if g.kind == "slab":
        return choose_slab_variance(medium, theta_i, g)
    if g.kind == "sphere":
        return choose_sphere_variance(medium, theta_i, g)
    a = medium.albedo_reduced
    if a < PILOT_BELOW_ALBEDO or theta_i >= PILOT_FROM_THETA or medium.g >= PILOT_FROM_G:
        return "pilot", (f"pilot windows: α' < {PILOT_BELOW_ALBEDO:g}, θi >= {PILOT_FROM_THETA:g}° or "
                         f"g >= {PILOT_FROM_G:g}, where the dipole adjoint is poor")
    return "adjoint", (f"dipole adjoint windows: α' >= {PILOT_BELOW_ALBEDO:g}, θi < {PILOT_FROM_THETA:g}°, "
                       f"g < {PILOT_FROM_G:g}")


#: on a slab without index mismatch (η = 1), the windows learnt from pilot rounds below this reduced
#: albedo, and below :data:`SLAB_PILOT_THIN_ALBEDO` where the slab is at most
#: :data:`SLAB_PILOT_THIN` transport mean free paths thick; the slab's adjoint windows elsewhere
#: (:func:`choose_slab_variance`)
SLAB_PILOT_BELOW_ALBEDO = 0.6
SLAB_PILOT_THIN_ALBEDO = 0.95
SLAB_PILOT_THIN = 1.0


#: the slab's adjoint windows as the rule picks them: a flight checkpoint every mean free path where
#: the tally reaches beyond an importance length, and a photon's family split into up to 65536
#: tracks. Measured on the thin index-matched slabs at α' = 0.99 (two seeds each, 30 s): t* 28-37 s
#: against 120-143 s (τ = 0.25) and 22-23 s against 49-57 s (τ = 0.5) with the defaults (2 mfp, 4096
#: tracks); on the thick slab α' = 0.9, τ = 16 at 0° within the seeds' spread (84-134 s against
#: 74-98 s, the total binding)
SLAB_ADJOINT = {"method": "adjoint", "max_tracks": 65536, "far_step": 1.0}


def choose_slab_variance(medium: Medium, theta_i: float, slab) -> tuple[str | dict, str]:
    """(technique, why) on ``slab``: ``"pilot"`` where η = 1 and α' < :data:`SLAB_PILOT_BELOW_ALBEDO`,
    or α' < :data:`SLAB_PILOT_THIN_ALBEDO` and the thickness is at most :data:`SLAB_PILOT_THIN`
    transport mean free paths; else the adjoint windows of :data:`SLAB_ADJOINT` (the slab's FW-CADIS
    windows from Donner & Jensen's image series), a table for :func:`montecarlo.variance.parse`.
    Both meet reflections at the faces.

    Measured in target runs of the catalogue's slab scenes (benchmarks/bench_target_runs.py
    --family slab-, 30 s limit; the seconds to the whole target t*, 2% in 95% of each face's bins
    out to 8 mean free paths, totals 0.2%): at 45° and η = 1 the pilot windows were sooner at
    α' = 0.5 in 6 of 7 thicknesses (τ = 0.25: 9.2 s against 233 s; the seventh, τ = 16, 1.24x
    slower) and at α' = 0.9 in the three of τ <= 1 (τ = 0.25 and 0.5 by 4.9x and 5.7x), the
    adjoint's 1.14-1.44x sooner at α' = 0.9, τ >= 2; at α' = 0.99 the adjoint's sooner in all 6
    measured, by 1.6-22x (the pilot's importance, learnt from few visits of the cells far from the
    beam, fell below its prior's); at 0° and η = 1.3 the adjoint's sooner in 16 of 20, the pilot's
    by at most 1.15x in the other 4."""
    a = medium.albedo_reduced
    thin = slab.thickness <= SLAB_PILOT_THIN * medium.mean_free_path
    if medium.eta == 1.0 and (a < SLAB_PILOT_BELOW_ALBEDO or (thin and a < SLAB_PILOT_THIN_ALBEDO)):
        return "pilot", ("pilot windows: a slab without index mismatch at low albedo, or thin below "
                         f"α' {SLAB_PILOT_THIN_ALBEDO:g}, where the diffusion adjoint is poor")
    return dict(SLAB_ADJOINT), ("the slab's adjoint windows (the image series of both faces), checkpoints every "
                                f"{SLAB_ADJOINT['far_step']:g} mean free path, {SLAB_ADJOINT['max_tracks']} tracks "
                                "a photon")


#: on a sphere, lateral splitting from this radius in transport mean free paths, analog transport
#: below it (:func:`choose_sphere_variance`), at reduced albedo >= :data:`SPHERE_LOW_ALBEDO`
SPHERE_SPLIT_FROM_RADIUS = 8.0

#: below this reduced albedo a sphere is split from :data:`SPHERE_LOW_ALBEDO_SPLIT_FROM_RADIUS`, and
#: below :data:`SPHERE_LOW_ALBEDO_KAPPA_BELOW_RADIUS` with the chord importance's rate
#: κ = :data:`SPHERE_LOW_ALBEDO_KAPPA` σtr (:func:`choose_sphere_variance`)
SPHERE_LOW_ALBEDO = 0.7
SPHERE_LOW_ALBEDO_SPLIT_FROM_RADIUS = 4.0
SPHERE_LOW_ALBEDO_KAPPA_BELOW_RADIUS = 32.0
SPHERE_LOW_ALBEDO_KAPPA = 0.75

#: from this reduced albedo and this radius (mean free paths) a sphere's splitting keeps its windows
#: from rouletting a photon above its launch weight (``min_level`` = 0, :class:`~montecarlo.variance.Splitting`)
SPHERE_NO_HEAVY_ROULETTE_ALBEDO = 0.95
SPHERE_NO_HEAVY_ROULETTE_RADIUS = 32.0


def choose_sphere_variance(medium: Medium, theta_i: float, sphere) -> tuple[str | dict, str]:
    """(technique, why) on ``sphere``: lateral splitting, its importance at the chord to the
    photon's radial projection (:mod:`montecarlo.variance.splitting`; the one window technique that
    serves a sphere: the adjoint's and the pilot's meshes are cells in depth below a plane face):

    * α' >= :data:`SPHERE_LOW_ALBEDO`: the splitting defaults where R >= :data:`SPHERE_SPLIT_FROM_RADIUS`
      mean free paths, analog transport below; from α' :data:`SPHERE_NO_HEAVY_ROULETTE_ALBEDO` and R
      :data:`SPHERE_NO_HEAVY_ROULETTE_RADIUS` with ``min_level`` = 0 (no window roulette to more than
      the launch weight);
    * α' < :data:`SPHERE_LOW_ALBEDO`: splitting where R >= :data:`SPHERE_LOW_ALBEDO_SPLIT_FROM_RADIUS`,
      with κ = :data:`SPHERE_LOW_ALBEDO_KAPPA` σtr (a table for :func:`montecarlo.variance.parse`)
      where R < :data:`SPHERE_LOW_ALBEDO_KAPPA_BELOW_RADIUS`, the defaults at larger R; analog below.

    The splitting default κ = σtr + ln(ρmax/ρ0)/ρmax (1.46 at α' = 0.5) suits the half-space, whose
    lateral position never exceeds the distance from the entry point. A sphere's radial projection
    stretches a photon's lateral offset at depth d by R / (R - d): on R = 8 at α' = 0.5 the default
    made 41-146 tracks a photon, and the far arc came out no sooner than by analog transport.
    Measured (fixed photons, 4-30 s each, the machine's 2 cores shared; figure of merit
    1 / (seconds x e²), e the target's quantile, 95%, of the counted great-circle bins' relative
    errors; the limiting bins the far arc at 6-8 mfp, the backward one at 45°), α' = 0.5, η = 1.3:

    analog, the default, κ = 0.9 (0.73 σtr) and other κ (tracks a photon at κ = 0.9):

    * R = 4, 45°: 14.6, 0.71x analog, 56.7, 34.8 at κ = 0.6 and 35.7 at 1.05 (2.2 tracks);
    * R = 4, 0°: 22.3, --, 49.8 at κ = 0.92 (5.2 tracks);
    * R = 8, 0°: 6.3, 8.1, 93.8, 68 at κ = 0.7 and 66 at 1.0 (1.9 tracks);
    * R = 8, 45°: 2.6, 2.1, 22.2, 18 at κ = 0.7 and 20 at 1.1 (2.9 tracks);
    * R = 16, 45°: 3.1, 17.4, 66.9, 66.0 at κ = 1.1 (1.6 tracks);
    * R = 64, 45°: --, 43.5, 33.3 at κ = 0.92 (1.2 tracks).

    Projected seconds to the whole target (2% in 95% of the bins out to 8 mfp, total 0.2%) at the
    low-albedo κ: 44 s (R = 4, 45°), 50 s (R = 4, 0°), 27 s (R = 8, 0°), 113 s (R = 8, 45°), 37 s
    (R = 16, 45°); in target runs (profiles.trace_scene, 120 s limit, 2026-12-22), every one met by the
    target: R = 4 45° 56 s (analog: 2.9% at 120 s), R = 4 0° 50 s (analog 113 s), R = 8 0° 46 s (2.6% at
    120 s), R = 8 45° 102 s (6.3%; the default again: 5.9% at 120 s), R = 16 45° 68 s (3.0%), R = 16 0°
    45 s (59 s). At R = 64 the default was ahead (0.77x for the low κ), so it keeps it. Chi-square
    of the strip bins against analog runs (R = 4 and 8 at 45°, R = 8 at 0°): within the 0.001-0.999
    quantiles. At α' >= 0.7 the earlier measurements stand (10 s target runs, the same figure of
    merit, splitting over analog): R = 64, α' = 0.5, 0°: 90x; R = 16, α' = 0.9, 45°: 6.0x; R = 2,
    α' = 0.99, 0°: 0.71x (arc importance); α' = 0.99, R = 64, 45°: the default κ 1.4x analog, 0.75σtr
    0.48x.

    ``min_level`` = 0 at α' = 0.99, R = 64: the stored 45° reference had reached its bins (0.98%) but
    its total only at the time limit (0.17%), one batch 4.5% above the median: a roulette survivor of
    a level far below 0 (the plane term's fall-off away from the plane of incidence) carrying 2^-j
    launch weights. 3e6 photons, 20 s, with and without it: the total's figure of merit 6.3x (45°)
    and 6.0x (0°), the roulette's standard error 2.4e-3 -> 2.1e-4 (both), the worst bins' figure of
    merit 57 against 56 and 67 against 68, the tracks a photon 3.1-3.2 in each (projected seconds to
    the whole target 44 s and 37 s, the bins binding); target runs: 45° 45 s (the default again: the
    total 0.29% at 120 s), 0° 41 s (the default's stored run 35 s). At α' = 0.5, R = 8, 45° (κ = 0.75 σtr) it
    changed neither figure of merit (bins 25 against 23.5); at α' = 0.9 it is not measured."""
    r = sphere.radius / medium.mean_free_path
    if medium.albedo_reduced < SPHERE_LOW_ALBEDO:
        if r < SPHERE_LOW_ALBEDO_SPLIT_FROM_RADIUS:
            return "none", (f"analog transport: a sphere of R < {SPHERE_LOW_ALBEDO_SPLIT_FROM_RADIUS:g} mean free "
                            f"paths at α' < {SPHERE_LOW_ALBEDO:g}")
        if r < SPHERE_LOW_ALBEDO_KAPPA_BELOW_RADIUS:
            kappa = SPHERE_LOW_ALBEDO_KAPPA * medium.sigma_tr
            return {"method": "splitting", "kappa": kappa}, (
                f"lateral splitting at the chord, κ = {SPHERE_LOW_ALBEDO_KAPPA:g} σtr: a sphere of "
                f"{SPHERE_LOW_ALBEDO_SPLIT_FROM_RADIUS:g} <= R < {SPHERE_LOW_ALBEDO_KAPPA_BELOW_RADIUS:g} mean free "
                f"paths at α' < {SPHERE_LOW_ALBEDO:g}")
        return "splitting", (f"lateral splitting at the chord: a sphere of R >= "
                             f"{SPHERE_LOW_ALBEDO_KAPPA_BELOW_RADIUS:g} mean free paths")
    if medium.albedo_reduced >= SPHERE_NO_HEAVY_ROULETTE_ALBEDO and r >= SPHERE_NO_HEAVY_ROULETTE_RADIUS:
        return {"method": "splitting", "min_level": 0}, (
            f"lateral splitting at the chord, no window roulette above the launch weight: a sphere of R >= "
            f"{SPHERE_NO_HEAVY_ROULETTE_RADIUS:g} mean free paths at α' >= {SPHERE_NO_HEAVY_ROULETTE_ALBEDO:g}")
    if r >= SPHERE_SPLIT_FROM_RADIUS:
        return "splitting", (f"lateral splitting at the chord: a sphere of R >= {SPHERE_SPLIT_FROM_RADIUS:g} mean "
                             "free paths")
    return "none", f"analog transport: a sphere of R < {SPHERE_SPLIT_FROM_RADIUS:g} mean free paths"


def choose_for_total(medium: Medium, theta_i: float) -> dict:
    """The technique for the total diffuse reflectance alone: the analog strip tally without
    variance reduction, for every scene.

    Measured by ``benchmarks/bench_total_fom.py`` (benchmarks/estimators.md, "The total's figure
    of merit"): at one photon budget per scene, FOM = 1 / (seconds x relative variance of the
    total), every plane tally with every technique; on the 5 scenes (α' 0.3-0.99, θi 0-80°,
    η 1 and 1.3, g 0 and 0.9) the analog strip was the best in each, at 5.4-13x the figure of
    merit of :func:`choose`'s pick for the bins. Weight windows and splitting aim the tracks at
    the far bins; the total is made near the entry point, where analog transport already
    places them, so they add time and no precision; the next-event tally adds time only.
    Same keys as :func:`choose`.
    """
    return {"plane_estimator": "strip", "nee_method": "mixture", "variance": "none", "optimize": "total",
            "reason": "analog strip, no variance reduction: the best figure of merit of the total in each of 5 "
                      "measured scenes (benchmarks/estimators.md)"}


def choose(medium: Medium, theta_i: float, r_max: float | None = None, optimize: str = "bins",
           geometry=None) -> dict:
    """``{"plane_estimator", "nee_method", "variance", "optimize", "reason"}`` for a scene whose
    counted bins reach ``r_max`` (the medium's length unit; None: not known) from the entry point,
    chosen for ``optimize`` (:data:`OPTIMIZE`): ``"bins"``, the rule below; ``"total"``,
    :func:`choose_for_total`.

    On a sphere the analog great-circle strip (a sphere keeps no next-event tally) with
    :func:`choose_sphere_variance`'s technique. Elsewhere next-event estimation on the plane bins: the far bins, where the targets
    bind, get tracks from the windows and a score from every vertex near them. The per-vertex
    mixture (``PlaneNEE``'s default method) is measured on 14 catalogue scenes
    (benchmarks/estimators.md): the fastest to the scene's target in 8, within 2x of the fastest
    in 12, at most 4.6x slower, anisotropic, grazing and index-mismatched scenes included. Past
    :data:`PER_BIN_BEYOND_MFP` mean free paths the mixture's one point per vertex lands in the
    far bins too rarely, and the per-bin method, which evaluates every bin in reach, is ahead
    (benchmarks/bench_time_to_accuracy.py). ``variance`` is the technique of
    :mod:`montecarlo.variance` that :func:`choose_variance` picks (``simulate(..., variance=...)``).
    """
    if optimize not in OPTIMIZE:
        raise ValueError(f"optimize must be one of {', '.join(OPTIMIZE)}; got {optimize!r}")
    if optimize == "total":
        return choose_for_total(medium, theta_i)
    var, why_var = choose_variance(medium, theta_i, geometry)
    if as_geometry(geometry).kind == "sphere":  # a sphere keeps no next-event tally (montecarlo.tallies)
        return {"plane_estimator": "strip", "nee_method": "mixture", "variance": var, "optimize": "bins",
                "reason": f"analog great-circle strip: a sphere keeps no next-event tally; {why_var}"}
    far = r_max is not None and r_max / medium.mean_free_path > PER_BIN_BEYOND_MFP
    method = "per-bin" if far else "mixture"
    why = (f"per-bin next-event: bins beyond {PER_BIN_BEYOND_MFP:g} mean free paths" if far
           else "next-event mixture: fastest to the target in 8 of 14 measured scenes, within 2x in 12 "
                "(benchmarks/estimators.md)")
    return {"plane_estimator": "nee", "nee_method": method, "variance": var, "optimize": "bins",
            "reason": f"{why}; {why_var}"}
