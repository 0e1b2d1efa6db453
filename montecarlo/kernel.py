"""The photon transport, one function per physical step, in the order of MCML (Wang et al. 1995):
launch, hop (free flight, boundary), drop (absorption), spin (scattering), roulette; scoring lives
in :mod:`montecarlo.tallies`.

Scene (DESIGN §1): the medium fills z < 0; the beam hits the origin travelling
(sin θi, 0, -cos θi) and refracts into ω12 = (sin θt, 0, -cos θt).

Weights
-------
* **Launch.** The specular reflection R12 = F(cos θi, η) is booked deterministically
  (``specular``); every photon starts inside with weight T12 = 1 - R12. On a sphere under the
  distant light each photon enters at its own point of the lit hemisphere
  (:func:`~montecarlo.geometry.sphere_distant_entry`, two uniforms per photon), so its T12 and
  its specular part 1 - T12 are its own.
* **Absorption.** ``analog`` (the default): the photon is absorbed with probability 1 - α,
  else it scatters with its weight unchanged. ``implicit`` (implicit capture): at each
  collision the weight w(1 - α) is absorbed and the photon scatters on with weight αw.
* **Boundary.** With cosine μ = uz at the surface, R = F(μ, 1/η) (exact unpolarized Fresnel,
  total internal reflection included). ``stochastic`` (the default): the photon reflects with
  probability R, else escapes with all of w. ``split``: weight (1 - R)w escapes and is scored,
  Rw is reflected.
* **Russian roulette** when w < ``w_min``: the photon survives with probability 1/m, weight mw;
  else it ends. Unbiased. The killed weight counts as absorbed and a survivor's extra weight
  (m - 1)w is subtracted from the absorbed tally (a mean-zero correction, also kept alone as
  ``roulette``), so that per photon escaped + absorbed + cut off = T12 exactly.
* **Weight windows** (optional, :mod:`montecarlo.variance`; see :func:`_trace`): copies of a
  photon that moves to where it matters more, roulette for one that moves the other way; weight
  is conserved in expectation and booked like roulette.
* **Guided walk** (optional, :mod:`montecarlo.variance.dwivedi`; hooks ``flight`` and
  ``scatter`` of :mod:`montecarlo.variance.hooks`): free paths and scattering directions drawn
  from a biased mixture, the weight multiplied by true density / mixture density. The change
  (f - 1)w of each factor f is booked like roulette's balance (mean zero), so the balance still
  closes exactly.
* **Event cap.** A photon that has scattered ``max_events`` times is stopped at its next
  collision and its weight is booked as ``cut_off``.

The scattering order of a photon is the number of scattering events before it escapes; order
class ``min(order, K + 1) - 1`` indexes the tallies (K = ``tallies.orders``).
"""

from __future__ import annotations

import hashlib
import math
from pathlib import Path

import numpy as np
from numba import literally, njit, prange


from .geometry import G_DISTANT, G_ETA_BELOW, G_IMAGES, G_KIND, G_RADIUS, G_THICKNESS, SLAB, SPHERE, TOP, \
    face_normal_cos, flight_face, geometry_scalars, move_to_face, sphere_chart, sphere_crossing, sphere_distant_entry, \
    sphere_reflect
from .rng import uniform, uniform_open
from .phase import spin
from .tallies import NEE_METHOD, NEE_MIXTURE, TE_OFFSET, TE_P, TG_BUFFER, TG_NCLS, TG_NEE_BOTTOM, TG_NEE_TOP, \
    fresnel_unpolarized, nee_geometry, nee_per_bin, nee_point, score_exit
from .variance.hooks import collision_window, guided_direction, guided_flight, guided_survival
from .variance.pilot import VISITS, close_visits, exit_importance, importance_on
from .variance.windows import V_CELLS, V_CHECKPOINT, V_GUIDE, V_HEADER, V_KIND, V_MAX_SPLIT, V_MAX_TRACKS, \
    V_REFLECTIONS, V_STACK, V_SURVIVAL, apply_window

__all__ = ["trace_batch", "trace_chunk", "launch_parameters", "kernel_modules", "P_SIZE", "D_NAMES"]

# parameter vector indices
P_SIGMA_T, P_ALBEDO, P_G, P_ETA, P_UX0, P_UZ0, P_W0, P_WMIN, P_RR_M, P_MAX_EVENTS, P_IMPLICIT, P_SPLIT = range(12)
P_SIZE = 12

# per-batch diagnostics (escaped: every weight that left, through any face; the slab's transmitted
# weight and the unscattered beam also apart)
D_ESCAPED, D_ABSORBED, D_CUT_OFF, D_SPECULAR, D_ROULETTE, D_SCATTERINGS, D_BOUNDARY, D_PHOTONS, D_N_CUT, \
    D_MAX_EVENTS, D_TRACKS, D_TRANSMITTED, D_UNSCATTERED_T, D_UNSCATTERED_R = range(14)
D_NAMES = ("escaped", "absorbed", "cut_off", "specular", "roulette", "scatterings", "boundary_hits", "photons",
           "photons_cut", "max_scatterings", "tracks", "transmitted", "unscattered_transmitted",
           "unscattered_reflected")
D_SIZE = 14


def launch_parameters(medium, theta_i: float, *, absorption: str, boundary: str, w_min: float,
                      roulette_survival: float, max_events: int) -> np.ndarray:
    """Pack the medium, the refracted beam and the estimator choices into the kernel's float vector."""
    theta = math.radians(theta_i)
    ci = math.cos(theta)
    st = math.sin(theta) / medium.eta
    if st >= 1.0:  # impossible for theta_i < 90 and eta >= 1; eta < 1 can refract at grazing angles
        raise ValueError(f"theta_i = {theta_i} deg is beyond the critical angle for eta = {medium.eta}")
    ct = math.sqrt(1.0 - st * st)
    r12 = fresnel_unpolarized.py_func(ci, medium.eta)  # the same IEEE operations, without loading numba's cache
    p = np.zeros(P_SIZE)
    p[P_SIGMA_T] = medium.sigma_t
    p[P_ALBEDO] = medium.albedo
    p[P_G] = medium.g
    p[P_ETA] = medium.eta
    p[P_UX0] = st
    p[P_UZ0] = -ct
    p[P_W0] = 1.0 - r12
    p[P_WMIN] = w_min
    p[P_RR_M] = 1.0 / roulette_survival
    p[P_MAX_EVENTS] = max_events
    p[P_IMPLICIT] = 1.0 if absorption == "implicit" else 0.0
    p[P_SPLIT] = 1.0 if boundary == "split" else 0.0
    return p


# ---- the physical steps, on one photon's state --------------------------------------------------
@njit(cache=True, inline="always")
def launch(ux0, uz0, w0):
    """The photon entering at the origin along the refracted beam (ux0, 0, uz0), with weight T12 =
    ``w0`` (the specular reflection is booked apart): (x, y, z, ux, uy, uz, w)."""
    return 0.0, 0.0, 0.0, ux0, 0.0, uz0, w0


@njit(cache=True, inline="always")
def hop_length(sigma_t, rng):
    """Free path: exponential with mean 1/sigma_t."""
    return -math.log(uniform_open(rng)) / sigma_t


@njit(cache=True, inline="always")
def stops_at_checkpoint(curved, gs, s, step, x, y, z, ux, uy, uz):
    """True when a flight of length ``s`` is stopped at the window checkpoint ``step``: it is longer,
    and no face comes first."""
    return s > step and flight_face(curved, gs, x, y, z, ux, uy, uz, step) < 0


@njit(cache=True, inline="always")
def cross_or_reflect(split, w, r, rng):
    """(weight that leaves, weight reflected) at a face of Fresnel reflectance ``r``: all or nothing
    with probability 1 - r (``stochastic``), or the weight split (``split``)."""
    if split:
        return w * (1.0 - r), w * r
    if r > 0.0 and uniform(rng) < r:
        return 0.0, w
    return w, 0.0


@njit(cache=True, inline="always")
def drop(implicit, albedo, w, rng):
    """(weight absorbed, weight that scatters on, alive) at a collision: implicit capture, or analog
    absorption with probability 1 - albedo."""
    if implicit:
        return w * (1.0 - albedo), w * albedo, True
    if uniform(rng) >= albedo:
        return w, w, False
    return 0.0, w, True


@njit(cache=True, inline="always")
def roulette_step(w, inv_m, m, rng):
    """(booked as absorbed, weight, alive) of Russian roulette: survival with probability 1/m at
    weight m w (booked -(m - 1) w), else the weight is booked and the photon ends."""
    if uniform(rng) < inv_m:
        return -((m - 1.0) * w), w * m, True
    return w, w, False


@njit(cache=True, inline="always")
def push_copy(stack, sp, x, y, z, ux, uy, uz, w, n, legs):
    """Put a copy on the stack of waiting tracks; returns the new depth."""
    stack[sp, 0] = x
    stack[sp, 1] = y
    stack[sp, 2] = z
    stack[sp, 3] = ux
    stack[sp, 4] = uy
    stack[sp, 5] = uz
    stack[sp, 6] = w
    stack[sp, 7] = n
    stack[sp, 8] = legs
    return sp + 1


@njit(cache=True, inline="always")
def pop_copy(stack, sp):
    """The copy at depth ``sp`` of the stack: (x, y, z, ux, uy, uz, w, n, legs)."""
    return (stack[sp, 0], stack[sp, 1], stack[sp, 2], stack[sp, 3], stack[sp, 4], stack[sp, 5], stack[sp, 6],
            np.int64(stack[sp, 7]), np.int64(stack[sp, 8]))


@njit(cache=True, inline="always")
def nee_image(vx, vy, vz, ux, uy, uz, m, thickness, sigma_t, g, eta, geo, rng, ratio_far, ratio_near):
    """The next-event estimate of the flight from a vertex that reflects ``m`` times between the two
    faces of a slab before it leaves through the scored face z = 0 (the vertex at depth -vz in the
    frame of that face): from the vertex's image (depth m T + d for even m, (m + 1) T - d for odd,
    the direction mirrored for odd m), times the Fresnel reflectances at the far face
    (``ratio_far``, (m + 1) // 2 of them) and at the scored one (``ratio_near``, m // 2).
    :func:`~montecarlo.tallies.nee_point`'s (bin, score)."""
    if m % 2 == 0:
        return nee_point(vx, vy, vz - m * thickness, ux, uy, uz, sigma_t, g, eta, geo, rng,
                         ratio_far, (m + 1) // 2, ratio_near, m // 2)
    return nee_point(vx, vy, -(m + 1) * thickness - vz, ux, uy, -uz, sigma_t, g, eta, geo, rng,
                     ratio_far, (m + 1) // 2, ratio_near, m // 2)


@njit(cache=True, inline="always")
def window_bounds(wp, w0):
    """Per cell of the window vector: (lower bound, upper bound, survival weight), absolute."""
    n_cells = int(wp[V_CELLS])
    ww = np.empty((n_cells, 3))
    for c in range(n_cells):
        ww[c, 0] = w0 * wp[V_HEADER + c]
        ww[c, 1] = w0 * wp[V_HEADER + n_cells + c]
        ww[c, 2] = ww[c, 0] * wp[V_SURVIVAL]
    return ww


# ---- the walk ----------------------------------------------------------------------------------
@njit(cache=True, nogil=True, error_model="numpy")
def trace_batch(p, gv, tg, wp, rng, rng_t, n_photons, diag, buf, ctl, slot):
    """Trace ``n_photons`` photons with transport stream ``rng`` and tally stream ``rng_t``.

    Adds raw weight sums into the batch's flat tally buffer ``buf`` (the tallies' entries of
    ``tg``, then the importance tally of a pilot round, :mod:`montecarlo.variance.pilot`) and
    ``diag`` (see ``D_NAMES``), and advances both streams in place; ``ctl`` and ``slot`` are the
    run control of :func:`_trace`.

    The walk runs on private copies, written back once at the end: both streams in one buffer
    with a cache line (64 bytes) of padding on either side, the tallies in a buffer of this call,
    and the parameter vectors copied too. The batches of a chunk run side by side and their rows
    of the callers' arrays are neighbours in memory; worse, every call of a scoring function
    increments and decrements (atomically) the reference count of the array it is given, and a
    row is counted on its parent array, shared by all threads. With the copies no two threads
    write the same cache line while they trace (benchmarks/bench_tracer.py --tally).
    """
    p = p.copy()
    gv = gv.copy()
    tg = tg.copy()
    wp = wp.copy()
    streams = np.empty(24, dtype=np.uint64)
    for i in range(4):
        streams[8 + i] = rng[i]
        streams[12 + i] = rng_t[i]
    buf_b = np.zeros_like(buf)
    if gv[G_KIND] == SPHERE:
        _trace(p, gv, tg, wp, streams[8:12], streams[12:16], n_photons, diag, buf_b, ctl, slot, True)
    else:
        _trace(p, gv, tg, wp, streams[8:12], streams[12:16], n_photons, diag, buf_b, ctl, slot, False)
    for i in range(4):
        rng[i] = streams[8 + i]
        rng_t[i] = streams[12 + i]
    _add_into(buf, buf_b)


@njit(cache=True)
def _add_into(dst, src):
    """``dst += src`` for C-contiguous arrays of one shape, as a loop (numba's array expression would
    also compile the message of a shape mismatch that cannot happen here)."""
    d = dst.reshape(dst.size)
    s = src.reshape(src.size)
    for i in range(d.size):
        d[i] += s[i]


@njit(cache=True, nogil=True, error_model="numpy")
def _trace(p, gv, tg, wp, rng, rng_t, n_photons, diag, buf, ctl, slot, curved):
    """The walk of :func:`trace_batch`, on the arrays it is given: per photon launch, then hop,
    boundary (cross or reflect), drop, score, window, spin and roulette until it ends, then each
    copy it left waiting.

    ``curved``: the walk for plane faces (False: the half-space and the slab) or for a curved body
    (True: the sphere), compiled once for each as a literal (``numba.literally``), so that neither
    walk carries the other's branches (:mod:`montecarlo.geometry`).

    Run control (int64 ``ctl``, shared with the caller while the kernel runs): the batch stops
    before its next photon once ``ctl[0]`` is non-zero (Ctrl-C, a time limit), and it writes the
    photons it has finished to ``ctl[1 + slot]`` every 64 photons (progress). ``diag`` counts the
    photons actually traced, so a stopped batch is a smaller batch, not a biased one.

    Geometry (``gv``, :mod:`montecarlo.geometry`): the faces a flight reaches, where it meets them
    and with which cosine and index. A photon that has not scattered yet and leaves is the
    unscattered beam (``unscattered_transmitted`` through the bottom face of a slab,
    ``unscattered_reflected`` through the top after a reflection at the bottom), never a bin of a
    tally. A next-event tally estimates the exits of each vertex's flight at its first crossing
    of a face (on every face it is kept on) and, on a slab with the mixture estimator, the exits
    of the flight that reflects 1 to m times between the faces first (m from the geometry vector,
    :func:`~montecarlo.geometry.reflection_images`: enough to reach the tally's lateral extent;
    from the vertex's images in the faces, times the Fresnel reflectances there;
    :func:`~montecarlo.tallies.nee_point`'s reflections). An exit that no estimate covers is
    scored into it as it happens: one after more reflections since the last vertex (a track's
    ``legs``). Without the images, the single order of a thin slab at η = 1.3 read 10% low two mean
    free paths from the beam with error bars of 2%, unflagged, in one run of two: its part that
    reflects at the bottom came as rare analog exits of high weight; with one image, the bins
    beyond the reach of one reflection read 10% low in the same way, and with two, 25% low seven
    mean free paths out.

    Weight windows (on when the window vector ``wp`` has a mesh kind,
    :mod:`montecarlo.variance.windows`): at each collision (after absorption and next-event
    scoring), the hook :func:`montecarlo.variance.hooks.collision_window` finds the photon's
    cell, and :func:`~montecarlo.variance.windows.apply_window` splits a photon above the cell's
    upper bound into copies that scatter independently, or plays Russian roulette with one below
    the lower bound (this replaces the w_min roulette). Bounds are relative to the launch weight
    T12. Copies wait on a stack of the window's ``max_stack`` rows; a split that would overflow
    it, or give the photon's family more than the window's ``max_tracks`` tracks, is not made
    (still unbiased: the family is rouletted as before, never dropped). With the window's
    checkpoint step ℓ (slot ``V_CHECKPOINT``) a flight longer than ℓ mean free paths that does not
    reach a face first stops after ℓ and meets the window's upper bound there without a
    collision (a heavy photon is split; none is rouletted); its copies fly on along its direction
    with free paths of their own, and the photon itself with the rest of its classical free path
    (:mod:`montecarlo.variance.windows`, "Checkpoints along a flight").

    Importance tally (on when the window vector carries a pilot block,
    :func:`montecarlo.variance.pilot.importance_on`): each collision's cell, weight, the family's
    score so far and the stack depth are kept on a visit list; an escape adds its weighted score
    (:func:`~montecarlo.variance.pilot.exit_importance`) to the family's score, and a visit is
    closed into the importance region of ``buf`` (:func:`~montecarlo.variance.pilot.close_visits`)
    once no more of its descendants are waiting. It draws no random numbers, so it changes no tally.
    """
    literally(curved)
    sigma_t = p[P_SIGMA_T]
    albedo = p[P_ALBEDO]
    g = p[P_G]
    eta = p[P_ETA]
    eta_out = 1.0 / eta
    w0 = p[P_W0]
    w_min = p[P_WMIN]
    m = p[P_RR_M]
    inv_m = 1.0 / m
    max_events = np.int64(p[P_MAX_EVENTS])
    implicit = p[P_IMPLICIT] != 0.0
    split = p[P_SPLIT] != 0.0
    gs = geometry_scalars(gv)
    radius = gs[G_RADIUS]
    distant = curved and gs[G_DISTANT] != 0.0  # the lit sphere: each photon enters at its own point
    eta_below = gs[G_ETA_BELOW] if gs[G_KIND] == SLAB else eta
    eta_out_below = 1.0 / eta_below
    ux0 = p[P_UX0]
    uz0 = p[P_UZ0]
    k_cls = int(tg[TG_NCLS]) - 1
    thickness = gs[G_THICKNESS]
    nee_top = int(tg[TG_NEE_TOP])  # the next-event entries of the top and the bottom face (-1: none)
    nee_bottom = int(tg[TG_NEE_BOTTOM])
    geo_top = nee_geometry(tg, nee_top)
    geo_bottom = nee_geometry(tg, nee_bottom)
    off_top = int(tg[nee_top + TE_OFFSET]) if nee_top >= 0 else 0
    off_bottom = int(tg[nee_bottom + TE_OFFSET]) if nee_bottom >= 0 else 0
    mix_top = nee_top >= 0 and tg[nee_top + TE_P + NEE_METHOD] == NEE_MIXTURE
    mix_bottom = nee_bottom >= 0 and tg[nee_bottom + TE_P + NEE_METHOD] == NEE_MIXTURE
    images = int(gv[G_IMAGES])  # estimates through reflections between a slab's faces
    images_top = images if mix_top and gs[G_KIND] == SLAB else 0
    images_bottom = images if mix_bottom else 0
    windows = wp[V_KIND] != 0.0
    guided = wp[V_GUIDE] != 0.0
    n_cells = int(wp[V_CELLS])
    ww_max_split = int(wp[V_MAX_SPLIT])
    stack_size = max(int(wp[V_STACK]), 1)
    max_tracks = int(wp[V_MAX_TRACKS])  # per photon and its copies; 0: only the stack bounds them
    step = wp[V_CHECKPOINT] / sigma_t if wp[V_CHECKPOINT] > 0.0 else math.inf  # window checkpoints along flights
    at_reflections = windows and wp[V_REFLECTIONS] != 0.0  # a reflection at a face meets the window too
    stack = np.empty((stack_size, 9))
    ww = window_bounds(wp, w0)
    imp_on = importance_on(wp)
    imp = buf[int(tg[TG_BUFFER]):].reshape((3, -1)) if imp_on else buf[:0].reshape((3, 0))
    visits = np.empty((VISITS if imp_on else 1, 4))  # per open visit: cell, weight, family score, stack depth

    escaped = 0.0
    absorbed = 0.0
    specular = 0.0  # the distant light's, photon by photon
    cut_off = 0.0
    roulette = 0.0
    transmitted = 0.0
    unscattered_t = 0.0
    unscattered_r = 0.0
    scatterings = np.int64(0)
    boundary = np.int64(0)
    n_cut = np.int64(0)
    max_seen = np.int64(0)
    tracks = np.int64(0)

    n_traced = np.int64(0)
    for i_photon in range(n_photons):
        if ctl[0] != 0:
            break
        if i_photon & 63 == 0:
            ctl[1 + slot] = i_photon
        n_traced += 1
        # ---- launch: refracted beam at the origin (or across the lit sphere), specular part booked apart
        if distant:
            x, y, z, ux, uy, uz, cos_i = sphere_distant_entry(radius, eta, uniform(rng), uniform(rng))
            w = 1.0 - fresnel_unpolarized(cos_i, eta)
            specular += 1.0 - w
        else:
            x, y, z, ux, uy, uz, w = launch(ux0, uz0, w0)
        n = np.int64(0)
        sp = 0
        family = 0
        n_vis = 0
        fam_score = 0.0
        checkpoint = False
        rest = 0.0
        legs = np.int64(0)  # the reflections at a face since the last vertex
        while True:  # one track (the photon, then each waiting copy)
            tracks += 1
            family += 1
            while True:
                # ---- hop (hook "flight": a guided free path and its weight factor)
                if guided:
                    s, f = guided_flight(x, y, z, ux, uy, uz, sigma_t, wp, rng)
                elif checkpoint:  # the rest of the flight the last checkpoint stopped
                    s = rest
                    f = 1.0
                else:
                    s = hop_length(sigma_t, rng)
                    f = 1.0
                # ---- window checkpoint: a flight past the step stops there, unless a face comes first
                checkpoint = stops_at_checkpoint(curved, gs, s, step, x, y, z, ux, uy, uz)
                if checkpoint:
                    if guided:
                        f = guided_survival(x, y, z, ux, uy, uz, step, sigma_t, wp)
                    else:  # the classical flight flies on with its remainder, again exponential
                        rest = s - step
                    s = step
                if guided:
                    absorbed -= (f - 1.0) * w
                    roulette -= (f - 1.0) * w
                    w *= f
                face = flight_face(curved, gs, x, y, z, ux, uy, uz, s)
                if face >= 0:
                    # ---- boundary: move to the face, Fresnel from inside; cross or reflect
                    if curved:
                        x, y, z, cos_n = sphere_crossing(radius, x, y, z, ux, uy, uz)
                    else:
                        x, y, z = move_to_face(gs, face, x, y, z, ux, uy, uz)
                        cos_n = face_normal_cos(face, ux, uy, uz)
                    boundary += 1
                    eta_face = eta if face == TOP else eta_below
                    r = fresnel_unpolarized(cos_n, eta_out if face == TOP else eta_out_below)
                    e, w = cross_or_reflect(split, w, r, rng)
                    if e > 0.0:
                        # ---- score the exit
                        escaped += e
                        if n == 0:  # the unscattered beam: a total of its own
                            if face == TOP:
                                unscattered_r += e
                            else:
                                unscattered_t += e
                        else:
                            if face != TOP:
                                transmitted += e
                            u, v = sphere_chart(radius, x, y, z) if curved else (x, y)
                            covered = legs <= (images_top if face == TOP else images_bottom)
                            score_exit(face, u, v, ux, uy, uz, e, min(n, k_cls + 1) - 1, eta_face, covered, tg, buf)
                        if imp_on:
                            fam_score += e * exit_importance(face, x, y, wp)
                    if w == 0.0:
                        break
                    if curved:
                        ux, uy, uz = sphere_reflect(radius, x, y, z, ux, uy, uz)
                    else:
                        uz = -uz  # a plane face reflects the normal component
                    legs += 1
                    if at_reflections:  # split a heavy photon, as at a checkpoint; the copies leave reflected
                        cell = collision_window(x, y, z, ux, uy, uz, wp)
                        room = stack_size - sp + 1
                        if max_tracks > 0:
                            room = min(room, max_tracks - family - sp + 1)
                        ncopy, w, _ = apply_window(w, 0.0, ww[cell, 1], ww[cell, 2], ww_max_split, room, rng)
                        for _c in range(ncopy - 1):
                            sp = push_copy(stack, sp, x, y, z, ux, uy, uz, w, n, legs)
                else:
                    x += s * ux
                    y += s * uy
                    z += s * uz
                    if not checkpoint:  # a collision
                        # ---- event cap
                        if n >= max_events:
                            cut_off += w
                            n_cut += 1
                            break
                        # ---- drop
                        a, w, alive = drop(implicit, albedo, w, rng)
                        absorbed += a
                        if not alive:
                            break
                        n += 1
                        scatterings += 1
                        legs = np.int64(0)
                        # ---- score the vertex: next-event estimates on the faces that keep them
                        if nee_top >= 0:
                            cls = min(n, k_cls + 1) - 1
                            if mix_top:
                                k, val = nee_point(x, y, z, ux, uy, uz, sigma_t, g, eta, geo_top, rng_t, 0.0, 0, 0.0, 0)
                                if k >= 0:
                                    buf[off_top + cls * geo_top[2] + k] += w * val
                                for m in range(1, images_top + 1):  # the vertex's images in the faces
                                    k, val = nee_image(x, y, z, ux, uy, uz, m, thickness, sigma_t, g, eta, geo_top,
                                                       rng_t, eta_out_below, eta_out)
                                    if k >= 0:
                                        buf[off_top + cls * geo_top[2] + k] += w * val
                            else:
                                nee_per_bin(x, y, z, ux, uy, uz, w, cls, sigma_t, g, eta, tg, nee_top, buf, rng_t)
                        if nee_bottom >= 0:  # the vertex mirrored so that the bottom face is z = 0
                            cls = min(n, k_cls + 1) - 1
                            if mix_bottom:
                                k, val = nee_point(x, y, -(z + thickness), ux, uy, -uz, sigma_t, g, eta_below,
                                                   geo_bottom, rng_t, 0.0, 0, 0.0, 0)
                                if k >= 0:
                                    buf[off_bottom + cls * geo_bottom[2] + k] += w * val
                                for m in range(1, images_bottom + 1):
                                    k, val = nee_image(x, y, -(z + thickness), ux, uy, -uz, m, thickness, sigma_t, g,
                                                       eta_below, geo_bottom, rng_t, eta_out, eta_out_below)
                                    if k >= 0:
                                        buf[off_bottom + cls * geo_bottom[2] + k] += w * val
                            else:
                                nee_per_bin(x, y, -(z + thickness), ux, uy, -uz, w, cls, sigma_t, g, eta_below, tg,
                                            nee_bottom, buf, rng_t)

                    # ---- weight window (hook "collision", or a checkpoint): split a heavy photon, roulette a light one
                    if windows:
                        cell = collision_window(x, y, z, ux, uy, uz, wp)
                        if imp_on and n_vis < VISITS and not checkpoint:
                            visits[n_vis, 0] = cell
                            visits[n_vis, 1] = w
                            visits[n_vis, 2] = fam_score
                            visits[n_vis, 3] = sp
                            n_vis += 1
                        room = stack_size - sp + 1
                        if max_tracks > 0:
                            room = min(room, max_tracks - family - sp + 1)
                        lower = 0.0 if checkpoint else ww[cell, 0]  # a checkpoint splits, it never roulettes
                        ncopy, w, balance = apply_window(w, lower, ww[cell, 1], ww[cell, 2], ww_max_split, room, rng)
                        if ncopy == 0:
                            absorbed += balance
                            roulette += balance
                            break
                        if balance != 0.0:
                            absorbed += balance
                            roulette += balance
                        for _c in range(ncopy - 1):
                            if checkpoint:  # the copies of a checkpoint fly on along the photon's direction
                                cx, cy, cz = ux, uy, uz
                                f = 1.0
                            elif guided:
                                cx, cy, cz, f = guided_direction(x, y, z, ux, uy, uz, g, wp, rng)
                                absorbed -= (f - 1.0) * w
                                roulette -= (f - 1.0) * w
                            else:
                                cx, cy, cz = spin(ux, uy, uz, g, rng)
                                f = 1.0
                            sp = push_copy(stack, sp, x, y, z, cx, cy, cz, w * f, n, legs)
                    # ---- spin (hook "scatter": a guided direction and its weight factor)
                    if checkpoint:
                        pass
                    elif guided:
                        ux, uy, uz, f = guided_direction(x, y, z, ux, uy, uz, g, wp, rng)
                        absorbed -= (f - 1.0) * w
                        roulette -= (f - 1.0) * w
                        w *= f
                    else:
                        ux, uy, uz = spin(ux, uy, uz, g, rng)
                # ---- roulette (the weight window does it when on)
                if w < w_min and not windows:
                    booked, w, alive = roulette_step(w, inv_m, m, rng)
                    absorbed += booked
                    roulette += booked
                    if not alive:
                        break
            if n > max_seen:
                max_seen = n
            if sp == 0:
                if imp_on:
                    close_visits(visits, n_vis, -1, fam_score, imp)
                    imp[0, n_cells] += fam_score
                    imp[1, n_cells] += w0
                    imp[2, n_cells] += 1.0
                break
            sp -= 1
            if imp_on:
                n_vis = close_visits(visits, n_vis, sp, fam_score, imp)
            x, y, z, ux, uy, uz, w, n, legs = pop_copy(stack, sp)
            checkpoint = False  # a copy draws its own free path

    diag[D_ESCAPED] += escaped
    diag[D_ABSORBED] += absorbed
    diag[D_CUT_OFF] += cut_off
    ctl[1 + slot] = n_traced
    if distant:
        diag[D_SPECULAR] += specular
    else:
        diag[D_SPECULAR] += n_traced * (1.0 - w0)
    diag[D_ROULETTE] += roulette
    diag[D_SCATTERINGS] += scatterings
    diag[D_BOUNDARY] += boundary
    diag[D_PHOTONS] += n_traced
    diag[D_N_CUT] += n_cut
    diag[D_MAX_EVENTS] = max(diag[D_MAX_EVENTS], max_seen)
    diag[D_TRACKS] += tracks
    diag[D_TRANSMITTED] += transmitted
    diag[D_UNSCATTERED_T] += unscattered_t
    diag[D_UNSCATTERED_R] += unscattered_r


@njit(cache=True, parallel=True, nogil=True)
def trace_chunk(p, gv, tg, wp, states, n_photons, diag, buf, ctl):
    """Run the batches of one chunk in parallel; batch ``b`` writes only row ``b`` of ``diag`` and ``buf``.

    ``p`` the launch parameters (:func:`launch_parameters`), ``gv`` the geometry
    (:func:`montecarlo.geometry.geometry_vector`), ``tg`` the tallies
    (:class:`montecarlo.tallies.TallyLayout`), ``wp`` the window vector of
    :mod:`montecarlo.variance.windows`. ``states[b, :4]`` / ``states[b, 4:]`` are the transport and
    tally streams (advanced in place); ``buf[b]`` the batch's flat tally buffer (the tallies, then
    the pilot importance tally when the window vector asks for it); ``ctl`` is the run control of
    :func:`trace_batch` (length 1 + number of batches). Every run, whatever its tallies, geometry
    and techniques, goes through this one signature.

    The batch index reaches :func:`trace_batch` as ``uint64``, the type the parallel loop gives
    ``b``, so that the batch and the walk are compiled once: typed with ``int64`` first, they were
    compiled a second time for the loop body, and only that second one ran, with the loop body's
    ``error_model="numpy"`` (which numba hands down to the functions a parallel loop calls). Hence
    :func:`trace_batch` and :func:`_trace` say ``error_model="numpy"`` themselves: no
    ZeroDivisionError check at each division (a division by zero gives inf or nan), as before.
    """
    for b in prange(states.shape[0]):
        trace_batch(p, gv, tg, wp, states[b, 0:4], states[b, 4:8], n_photons[b], diag[b], buf[b], ctl, np.uint64(b))


# ---- the sources compiled into the kernel --------------------------------------------------------
def kernel_modules() -> list:
    """Every module whose numba code the kernel compiles in, sorted by name: this module, the
    variance techniques of the registry (:func:`montecarlo.variance.kernel_modules`), and, found
    by following their njit functions' globals, every module those call into (rng, phase,
    tallies, ...). The kernel hash and the numba cache check are taken over these files."""
    import sys

    from . import variance

    seen: dict = {}
    todo = [sys.modules[__name__], *variance.kernel_modules()]
    while todo:
        mod = todo.pop()
        if mod.__name__ in seen:
            continue
        seen[mod.__name__] = mod
        for v in list(vars(mod).values()):
            f = getattr(v, "py_func", None)  # a numba dispatcher
            owner = sys.modules.get(getattr(f, "__module__", None) or "")
            if owner is not None and owner.__name__ not in seen:
                todo.append(owner)
    return [seen[k] for k in sorted(seen)]


def sources_digest() -> str:
    """SHA-256 (hex) of the sources of :func:`kernel_modules`, in name order."""
    h = hashlib.sha256()
    for mod in kernel_modules():
        h.update(mod.__name__.encode() + b"\0")
        h.update(Path(mod.__file__).read_bytes())
    return h.hexdigest()


def _drop_stale_numba_cache() -> None:
    """numba's on-disk cache checks only the file of the cached function, but ``trace_chunk`` inlines
    code from every module of :func:`kernel_modules`: when any of them changes, drop the cached
    kernels of all their directories so nothing stale is loaded. Runs at import, before anything
    is compiled (numba reads its cache at the first call, not at decoration)."""
    digest = sources_digest()
    dirs = sorted({Path(m.__file__).resolve().parent / "__pycache__" for m in kernel_modules()})
    stamp = Path(__file__).resolve().parent / "__pycache__" / "montecarlo-kernel.deps"
    try:
        if stamp.read_text() == digest:
            return
    except OSError:
        pass
    try:
        for cache in dirs:
            for f in list(cache.glob("*.nbi")) + list(cache.glob("*.nbc")):
                f.unlink(missing_ok=True)
        stamp.parent.mkdir(exist_ok=True)
        stamp.write_text(digest)
    except OSError:  # read-only install: numba then caches elsewhere or not at all
        pass


_drop_stale_numba_cache()
