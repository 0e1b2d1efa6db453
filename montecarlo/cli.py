"""The tracer's subcommands of ``bssrdf-ref`` (DESIGN §2: each package offers its own).

:func:`add_commands` is this package's entry point in the group ``bssrdf_ref.commands``: it adds
``trace`` (:func:`add_trace_parser`; every option in :func:`add_trace_arguments`, the run in
:func:`run_trace`) and the ``mc`` source of ``profile`` (``bssrdf-ref profile mc --run run.npz``:
:func:`add_profile_mc_options`, :func:`run_profile_mc`). The handlers take the parsed
``argparse.Namespace``, print to stdout (or write ``--output``) and return the exit code: 0, or
130 for a ``trace`` that Ctrl-C stopped (the partial run is saved). Bad input raises
``ValueError`` naming the parameter and its range. ``trace --thickness T`` traces a slab (both
faces tallied, :func:`check_serves` refusing a technique that cannot serve it), and ``profile mc
--side transmit`` dumps a slab run's bottom face.
"""

from __future__ import annotations

import argparse
import csv
import io
import json
import math
import sys

import numpy as np

from bssrdf_ref.cli import (EXIT_INTERRUPTED, add_geometry_arguments, add_medium_arguments, add_profile_source,
                            allow_negative_ranges, check_csv_output, check_writable, geometry_from_args,
                            geometry_words, medium_from_args, parse_count, plural, side_from_args, write_csv_output,
                            write_output)
from bssrdf_ref.cli import parse_range as parse_points
from bssrdf_ref.render.cli import RenderSource, add_render_source

__all__ = ["add_commands", "render_mc", "render_mc_sphere", "add_trace_parser", "add_trace_arguments", "run_trace", "check_serves",
           "add_profile_mc_options", "run_profile_mc", "load_run", "bins_provenance", "bins_comment",
           "check_run_options", "check_floor", "parse_range", "allow_negative_ranges", "technique_line",
           "angles_from_args", "angles_provenance"]

TRACE_EXAMPLE = """example:
  bssrdf-ref trace --sigma-s 1 --sigma-a 0.01 --theta-i 45 --photons 1000000 --seed 1 --output run.npz
  bssrdf-ref trace --material marble --channel r --photons 200000 --grid=-8.25:8.25:33 --output marble.npz
  bssrdf-ref trace --sigma-s 1 --sigma-a 0.1 --theta-i 45 --target-error 0.02 --time-limit 60 --output run.npz
  bssrdf-ref trace --sigma-s 3 --sigma-a 0.7 --g 0.9 --theta-i 80 --photons 4e6 --optimize total --output t.npz
  bssrdf-ref trace --sigma-s 0.9 --sigma-a 0.1 --eta 1.3 --thickness 2 --photons 1e6 --output slab.npz
"""


def add_commands(subparsers) -> None:
    """Add ``trace``, ``profile mc`` and ``render mc`` to the ``bssrdf-ref`` subparsers (after
    ``profile`` and ``render``)."""
    add_trace_parser(subparsers)
    add_profile_source(subparsers, "mc", "a stored photon-tracer run's plane-of-incidence profile with rd_stderr "
                       "(--x: the stored bin of each point; default the bin centres), or with --angles its exit directions by "
                       "position", add_profile_mc_options,
                       run_profile_mc)
    add_render_source(subparsers, "mc", RenderSource(render_mc, method="tracer", samples=200_000, frames=1,
                                                     min_samples=32, lights=("disk",), sphere_run=render_mc_sphere))


def render_mc(medium, light, frame, samples: int, frames: int, seed: int) -> dict:
    """``bssrdf-ref render mc``: the tracer's image of the lit disk (:func:`montecarlo.disk_source.trace_disk_image`,
    ``samples`` photons per frame)."""
    from .disk_source import trace_disk_image

    d = trace_disk_image(medium, light, frame, samples, seed=seed, frames=frames, progress=True)
    return {"image": d.image, "seconds": d.seconds, "expected_power": d.total * light.power,
            "extra": {"tracer_total": [d.total, d.total_stderr], "photons_per_frame": d.photons,
                      "oversample": d.oversample, "frame_seeds": d.seeds}}


#: annuli of the lit sphere's tally, over the whole sphere (4° each, as profiles.lit_spheres)
LIT_SPHERE_BINS = 45


def render_mc_sphere(medium, radius: float, gamma, photons: int, seed: int) -> dict:
    """``bssrdf-ref render mc --sphere R``: the lit sphere traced (:class:`bssrdf_ref.geometry.Sphere`
    with the distant light, ``photons`` photons, annuli over the whole sphere), its bin averages of
    M per unit irradiance (the tally x πR²) read at the polar angles ``gamma``, and their standard
    errors read the same way."""
    import math
    import time

    from bssrdf_ref.geometry import Sphere
    from bssrdf_ref.render.sphere import binned_curve_at

    from . import Radial, TallySpec, simulate

    sphere = Sphere(radius, light="distant")
    t0 = time.perf_counter()
    res = simulate(medium, 0.0, photons, seed, tallies=TallySpec(radial=Radial((0.0, sphere.arc_max, LIT_SPHERE_BINS))),
                   geometry=sphere, progress=True)
    v, se = (np.asarray(a) * math.pi * radius ** 2 for a in res.value("radial"))
    edges = res.tallies.radial.r.edges
    rel = np.where(v > 0, se / np.where(v > 0, v, 1.0), 0.0)  # the relative error, linear between bin centres
    profile = binned_curve_at(edges, v, radius, gamma)
    rel_at = np.interp(np.nan_to_num(np.asarray(gamma, dtype=np.float64)), 0.5 * (edges[1:] + edges[:-1]) / radius, rel)
    return {"profile": profile, "stderr": profile * rel_at,
            "seconds": time.perf_counter() - t0,
            "extra": {"photons": res.photons, "bins": LIT_SPHERE_BINS, "energy": {k: list(x) for k, x in
                                                                                   res.energy().items()}}}


def parse_range(text: str, name: str = "--x") -> tuple[float, float, int]:
    """``START:STOP:N`` -> (start, stop, n) as a tally grid: :func:`bssrdf_ref.cli.parse_range`'s
    checks plus START < STOP (or START == STOP with N = 1)."""
    pts = parse_points(text, name)
    if pts.size > 1 and not pts[0] < pts[-1]:
        raise ValueError(f"{name} must be START:STOP:N with START < STOP; got {text!r}")
    return float(pts[0]), float(pts[-1]), int(pts.size)


# ---- trace ---------------------------------------------------------------------------------------
def add_trace_parser(subparsers) -> argparse.ArgumentParser:
    """Add the ``trace`` subcommand to ``subparsers``; returns its parser."""
    p = subparsers.add_parser(
        "trace", help="trace photons into a half-space or a slab and store the run (Rd, Tt with standard errors)",
        description="Trace a pencil beam into a homogeneous half-space (or a slab, --thickness) with the numba "
                    "photon tracer and store the tallies (docs/design.md §1: exitance per unit area per unit "
                    "incident power; on a slab on both faces) with batch-means standard errors as an .npz + .json "
                    "run.",
        epilog=TRACE_EXAMPLE, formatter_class=argparse.RawDescriptionHelpFormatter)
    add_trace_arguments(p)
    return p


def add_trace_arguments(p: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """Add the ``trace`` options to ``p`` and set ``func=run_trace``."""
    allow_negative_ranges(p)
    add_medium_arguments(p)
    p.add_argument("--theta-i", type=float, default=0.0, help="incidence angle in degrees, [0, 90) (default 0)")
    p.add_argument("--photons", type=parse_count, default=None,
                   help="number of photons (>= batches); with --target-error the first round (default 1024 per batch)")
    p.add_argument("--seed", type=int, default=0, help="non-negative seed (default 0)")
    add_geometry_arguments(p, sides=(), sphere=True)
    t = p.add_argument_group("tallies (on a slab each on both faces: the bottom face's centred under the entry point; "
                             "on a sphere in its surface chart, within the arc length πR of the entry point)")
    t.add_argument("--grid", default=None,
                   help="plane-of-incidence bin edges START:STOP:N (default -16.25:16.25:65, bins of 0.5; on a "
                        "--sphere the great-circle strip's, the bins of 0.5 within πR)")
    t.add_argument("--strip-width", type=float, default=0.5, help="width in y of the plane-of-incidence bins (0.5)")
    t.add_argument("--estimator", choices=("nee", "strip", "both"), default=None,
                   help="plane-of-incidence estimator: next-event (nee), analog strip, or both (default: the "
                        "scene's choice by montecarlo.estimators.choose)")
    t.add_argument("--radial", default=None,
                   help="radial annuli RSTART:RSTOP:N (default 0:16.5:33 at theta_i = 0, none otherwise; on a "
                        "--sphere in arc length, cut to πR)")
    t.add_argument("--map", default=None, help="2D map X0:X1:NX,Y0:Y1:NY (default none)")
    t.add_argument("--orders", type=int, default=1, help="keep scattering orders 1..K apart (default 1: single/multiple)")
    t.add_argument("--angles", default=None, metavar="NMU,NPHI",
                   help="also tally the exit direction by position: NMU bins of cos(theta_o) in [0, 1] and NPHI of "
                        "phi_o in [-pi, pi) outside the medium, in each bin of --angles-at (default none)")
    t.add_argument("--angles-at", choices=("plane", "radial"), default=None,
                   help="the positions of --angles: the plane-of-incidence bins (plane: --grid, --strip-width; the "
                        "default) or the annuli (radial: --radial, default 0:16.5:33; for normal incidence)")
    g = p.add_argument_group("precision target (instead of a fixed photon count)")
    g.add_argument("--target-error", type=float, default=None,
                   help="trace until every plane bin with Rd >= --floor has this relative standard error, e.g. 0.01")
    g.add_argument("--floor", type=float, default=None, help="Rd floor of the bins the target counts (default 1e-8)")
    g.add_argument("--target-total", type=float, default=None, metavar="ERROR",
                   help="the total diffuse reflectance must reach this relative standard error too, e.g. 0.002 "
                        "(default: the total is not part of the target)")
    g.add_argument("--target-flagged", type=float, default=None, metavar="SHARE",
                   help="at most this share of the counted bins may be flagged heavy-tailed, e.g. 0.02 (rounded "
                        "down; the run traces on while more are; default: flags are not part of the target)")
    g.add_argument("--time-limit", type=float, default=None,
                   help="stop after this many seconds even if the target is not met (the run is still saved)")
    e = p.add_argument_group("estimators and run")
    e.add_argument("--optimize", choices=("bins", "total"), default="bins",
                   help="what the default technique is chosen for: the worst counted bin (bins, the default) or "
                        "the total diffuse reflectance alone (total: the analog strip tally, no variance reduction; "
                        "montecarlo.estimators.choose)")
    e.add_argument("--variance", default=None, metavar="NAME",
                   help="variance reduction: none or a technique of montecarlo.variance (splitting, adjoint, pilot, dwivedi) "
                        "(default: the scene's choice by montecarlo.estimators.choose)")
    e.add_argument("--split", action=argparse.BooleanOptionalAction, default=None,
                   help="short for --variance splitting (--no-split: --variance none)")
    e.add_argument("--absorption", choices=("implicit", "analog"), default=None, help="default analog (measured fastest, bench_tracer.py --estimators)")
    e.add_argument("--boundary", choices=("split", "stochastic"), default=None, help="default stochastic (measured fastest)")
    e.add_argument("--max-events", type=int, default=None, help="scatterings per photon before cut-off (1e6)")
    e.add_argument("--batches", type=int, default=None, help="batches, >= 32 (default 64)")
    e.add_argument("--threads", type=int, default=None,
                   help="numba threads (default all; results do not depend on it; not with --scheduler)")
    e.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="run the batches on dask.distributed: 'local' (a LocalCluster, one worker per core) or "
                        "tcp://host:port of a running scheduler (needs the [dask] extra; results do not depend on it)")
    e.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--output", required=True, help="run file to write (.npz; a .json manifest is written beside it)")
    p.set_defaults(func=run_trace)
    return p


def tallies_from_args(args, choice: dict):
    """The run's tallies; ``choice`` is :func:`montecarlo.estimators.choose` for the scene."""
    from .tallies import Map2D, PlaneNEE, PlaneStrip, Radial, TallySpec

    grid = parse_range(grid_text(args), "--grid")
    estimator = choice["plane_estimator"] if args.estimator is None else args.estimator
    kw = {}
    if estimator in ("strip", "both"):
        kw["plane_strip"] = PlaneStrip(grid, args.strip_width)
    if estimator in ("nee", "both"):
        kw["plane_nee"] = PlaneNEE(grid, args.strip_width, method=choice["nee_method"])
    if args.radial is not None:
        kw["radial"] = Radial(parse_range(args.radial, "--radial"))
    elif args.theta_i == 0.0:
        kw["radial"] = default_radial(args)
    if args.map is not None:
        parts = str(args.map).split(",")
        if len(parts) != 2:
            raise ValueError(f"--map must be X0:X1:NX,Y0:Y1:NY; got {args.map!r}")
        kw["map2d"] = Map2D(parse_range(parts[0], "--map x"), parse_range(parts[1], "--map y"))
    angles = angles_from_args(args, grid)
    if angles is not None:
        kw["direction_by_position"] = angles
    return TallySpec(orders=args.orders, **kw)


def _sphere_default(args):
    """The default tallies on ``--sphere`` (:meth:`montecarlo.tallies.TallySpec.default`: bins of 0.5
    within πR), or None off a sphere."""
    from .tallies import TallySpec

    return None if getattr(args, "sphere", None) is None else TallySpec.default(geometry_from_args(args))


def grid_text(args) -> str:
    """``--grid``, or its default: -16.25:16.25:65, on a sphere the bins of 0.5 within πR."""
    if args.grid is not None:
        return args.grid
    d = _sphere_default(args)
    if d is None:
        return "-16.25:16.25:65"
    x = d.plane_strip.x
    return f"{x.start!r}:{x.stop!r}:{x.n}"


def default_radial(args):
    """The annuli of normal incidence without ``--radial``: 0:16.5:33, on a sphere cut to πR."""
    from .tallies import Radial

    d = _sphere_default(args)
    return Radial((0.0, 16.5, 33)) if d is None else d.radial


def angles_from_args(args, grid):
    """The :class:`montecarlo.tallies.DirectionByPosition` of ``--angles NMU,NPHI`` at the positions
    of ``--angles-at`` (``grid``: the ``--grid`` bins), or None; ``ValueError`` naming the option."""
    from .tallies import DirectionByPosition

    text, at = getattr(args, "angles", None), getattr(args, "angles_at", None)
    if text is None:
        if at is not None:
            raise ValueError("--angles-at goes with --angles NMU,NPHI")
        return None
    parts = str(text).split(",")
    try:
        n_mu, n_phi = (int(v) for v in parts)
    except ValueError:
        raise ValueError(f"--angles must be NMU,NPHI, two whole numbers >= 1 (bins of cos theta_o and of phi_o), "
                         f"e.g. 10,8; got {text!r}") from None
    for name, n in (("NMU", n_mu), ("NPHI", n_phi)):
        if not 1 <= n <= 100_000:
            raise ValueError(f"--angles {name} must be a whole number in [1, 100000]; got {n} (from {text!r})")
    if at == "radial":
        r = parse_range(args.radial, "--radial") if args.radial is not None else (0.0, 16.5, 33)
        return DirectionByPosition(r=r, n_mu=n_mu, n_phi=n_phi)
    return DirectionByPosition(x=grid, width=args.strip_width, n_mu=n_mu, n_phi=n_phi)


def variance_from_args(args, choice: dict):
    """The ``variance=`` of ``--variance`` / ``--split``; ``choice`` is the scene's default."""
    from . import variance

    if args.variance is not None and args.split is not None:
        raise ValueError("--split goes without --variance (it is short for --variance splitting)")
    if args.split is not None:
        return variance.parse("splitting" if args.split else "none")
    if args.variance is None:
        return variance.parse(choice["variance"])
    allowed = ["none"] + [n for n in variance.names() if n != "stored"]  # stored windows come from a run file
    if args.variance not in allowed:
        raise ValueError(f"--variance must be one of {', '.join(allowed)}; got {args.variance!r}")
    return variance.parse(args.variance)


def check_serves(args, var, geometry) -> None:
    """Refuse, in one line naming the option, a variance technique that cannot serve ``geometry``
    (:func:`montecarlo.variance.serves`), listing those that can."""
    from . import variance

    cfg = variance.configuration(var)
    if cfg is None:
        return
    try:
        variance.serves(cfg, geometry)
    except ValueError:
        can = ["none"] + [n for n in variance.names() if n != "stored"
                          and geometry.kind in variance.TECHNIQUES[n].TECHNIQUE.geometries]
        option = "--variance" if args.variance is not None else ("--split" if args.split else "the rule's pick")
        raise ValueError(f"{option} {cfg.name}: cannot serve a {geometry.describe()} ({cfg.geometry_note}); on a "
                         f"{geometry.kind} use --variance {', '.join(can[:-1])} or {can[-1]}") from None


def target_from_args(args):
    """The :class:`montecarlo.Target` of ``--target-error/--floor/--target-total/--target-flagged/--time-limit``, or
    None; ``ValueError`` naming the option as typed."""
    from .precision import Target

    if args.target_error is None:
        for name in ("floor", "target_total", "target_flagged", "time_limit"):
            if getattr(args, name) is not None:
                raise ValueError(f"--{name.replace('_', '-')} goes with --target-error")
        if args.photons is None:
            raise ValueError("trace needs --photons N or --target-error E")
        return None
    e, f, t = args.target_error, args.floor, args.time_limit
    if not (math.isfinite(e) and 0.0 < e < 1.0):
        raise ValueError(f"--target-error must be a relative standard error in (0, 1), e.g. 0.01; got {e:g}")
    if f is not None and not (math.isfinite(f) and f > 0.0):
        raise ValueError(f"--floor must be a finite Rd > 0, e.g. 1e-8; got {f:g}")
    if t is not None and not (math.isfinite(t) and t > 0.0):
        raise ValueError(f"--time-limit must be a finite number of seconds > 0 (leave it out for no limit); got {t:g}")
    te = args.target_total
    if te is not None and not (math.isfinite(te) and 0.0 < te < 1.0):
        raise ValueError(f"--target-total must be a relative standard error of the total in (0, 1), e.g. 0.002; "
                         f"got {te:g}")
    mf = args.target_flagged
    if mf is not None and not (math.isfinite(mf) and 0.0 <= mf < 1.0):
        raise ValueError(f"--target-flagged must be a share of the counted bins in [0, 1), e.g. 0.02; got {mf:g}")
    return Target(e, floor=1e-8 if f is None else f, time_limit=t, total_error=te, max_flagged=mf)


def check_floor(target, spec) -> None:
    """Refuse a ``--floor`` above anything a counted bin can hold (:func:`montecarlo.precision.floor_bound`)."""
    from .precision import floor_bound

    if target is None:
        return
    top = floor_bound(target, spec)
    if target.floor > top:
        raise ValueError(f"--floor {target.floor:g}: no bin can reach it (Rd integrates to at most 1, so a bin of "
                         f"this grid holds at most {top:.3g}); the target would count no bin")


def check_run_options(args) -> None:
    """The options of ``trace`` that need no medium, checked before any work."""
    if args.seed < 0:
        raise ValueError(f"--seed must be an integer >= 0; got {args.seed}")
    if args.photons is not None and args.photons < 1:
        raise ValueError(f"--photons must be a whole number >= 1; got {args.photons}")
    if args.threads is not None:
        if args.scheduler is not None:
            raise ValueError("--threads is for local threads; with --scheduler the cluster's workers set their own "
                             "threads (dask worker --nthreads)")
        if args.threads < 1:
            raise ValueError(f"--threads must be an integer >= 1; got {args.threads}")


def run_trace(args, out=None) -> int:
    """Run ``bssrdf-ref trace``: simulate, save, print total Rd ± stderr, photons/s and events/s.
    Returns 0, or 130 when Ctrl-C stopped the run (the batches finished so far are saved)."""
    from .estimators import choose
    from .simulate import DEFAULTS, simulate

    from .precision import NoBinsCounted
    from .result import run_paths

    out = sys.stdout if out is None else out
    check_run_options(args)
    geometry = geometry_from_args(args)
    medium = medium_from_args(args)
    target = target_from_args(args)
    grid = parse_range(grid_text(args), "--grid")
    choice = choose(medium, args.theta_i, r_max=max(abs(grid[0]), abs(grid[1])), optimize=args.optimize,
                    geometry=geometry)
    spec = tallies_from_args(args, choice)
    try:
        spec.check_geometry(geometry)
    except ValueError as exc:
        hint = {"plane_nee": " (--estimator nee; use --estimator strip)",
                "direction_by_position": " (--angles)"}
        raise ValueError(f"{exc}{next((h for n, h in hint.items() if n in str(exc)), '')}") from None
    check_floor(target, spec)
    var = variance_from_args(args, choice)
    check_serves(args, var, geometry)
    opt = {k: getattr(args, k) for k in ("absorption", "boundary", "max_events", "batches") if getattr(args, k) is not None}
    opt = {k: opt.get(k, DEFAULTS[k]) for k in ("absorption", "boundary", "max_events", "batches")}
    for p in run_paths(check_writable(args.output)):  # the .npz and the .json manifest beside it
        check_writable(p)
    from .distributed import WorkersLost, scheduler

    try:
        with scheduler(args.scheduler) as client:
            res = simulate(medium, args.theta_i, args.photons, args.seed, tallies=spec, threads=args.threads,
                           progress=not args.quiet, variance=var, target=target, client=client, geometry=geometry,
                           **opt)
    except NoBinsCounted as exc:
        raise ValueError(f"--floor {exc.floor:g}: {exc}; nothing was saved") from None
    except KeyboardInterrupt:
        print(f"bssrdf-ref: interrupted before a batch finished: nothing was saved ({args.output} not written)",
              file=sys.stderr)
        return EXIT_INTERRUPTED
    except WorkersLost as exc:  # the cluster lost its workers before a batch finished
        print(f"bssrdf-ref: error: {exc}; nothing was saved ({args.output} not written)", file=sys.stderr)
        return 1
    path = res.save(args.output)
    out.write(res.target_line())
    t, te = res.total()
    s = res.stats
    ran = s.get("ran_on", {})
    where = (f"{plural(ran['workers'], 'dask worker')} ({ran['scheduler']})" if "workers" in ran
             else plural(s["threads"], "thread"))
    print(f"Rd total = {t:.6g} ± {te:.2g}  (single {res.total('single')[0]:.6g}, multiple "
          f"{res.total('multiple')[0]:.6g}; specular {res.energy()['specular'][0]:.6g} not included)", file=out)
    if res.geometry.kind == "sphere":
        print(f"on the {res.geometry.describe()}: unscattered {res.energy()['unscattered'][0]:.6g} (the beam crossing "
              f"it) not included", file=out)
    if "transmit" in res.sides:
        tt, tte = res.total(side="transmit")
        print(f"Tt total = {tt:.6g} ± {tte:.2g}  (single {res.total('single', 'transmit')[0]:.6g}, multiple "
              f"{res.total('multiple', 'transmit')[0]:.6g}; unscattered "
              f"{res.energy()['unscattered_transmitted'][0]:.6g} not included) through the bottom face of the "
              f"{res.geometry.describe()}", file=out)
    why = " (the cluster lost its workers: partial run)" if ran.get("lost") else " (interrupted: partial run)"
    print(f"{res.photons} photons{why if res.partial else ''} in {s['runtime_s']:.2f} s "
          f"on {where}: {s['photons_per_s']:.3g} photons/s, {s['events_per_s']:.3g} events/s", file=out)
    print(technique_line(args, choice, spec, var), file=out)
    print(f"wrote {path} and {path.with_suffix('.json')}", file=out)
    if ran.get("lost"):
        print(f"bssrdf-ref: error: {ran['lost']}; the {res.photons:,d} photons of the finished batches are saved in "
              f"{path} as a partial run", file=sys.stderr)
        return 1
    if res.partial:
        print(f"bssrdf-ref: interrupted: the {res.photons:,d} photons of the finished batches are saved in {path} "
              "as a partial run", file=sys.stderr)
        return EXIT_INTERRUPTED
    return 0


#: the run line's words for each variance technique (``none``: analog transport)
_TECHNIQUE_TEXT = {"none": "no variance reduction", "splitting": "lateral splitting",
                   "adjoint": "the dipole adjoint's weight windows", "pilot": "weight windows learnt in pilot rounds",
                   "dwivedi": "the Dwivedi walk in the adjoint's windows", "stored": "stored weight windows"}


def technique_line(args, choice: dict, spec, var) -> str:
    """The run line that names the run's technique (its plane tally and variance technique) and
    the quantity it was chosen for (``choice["optimize"]`` of :func:`montecarlo.estimators.choose`),
    or that the options asked for it."""
    from .estimators import OPTIMIZE

    planes = []
    if spec.plane_nee is not None:
        planes.append(f"next-event plane tally ({spec.plane_nee.method})")
    if spec.plane_strip is not None:
        planes.append("analog strip plane tally")
    name = "none" if var is None else var.name
    what = f"{' and '.join(planes) or 'no plane tally'} with {_TECHNIQUE_TEXT.get(name, name)}"
    split = None if args.split is None else ("--split" if args.split else "--no-split")
    asked = [o for o in ("--estimator" if args.estimator is not None else None,
                         "--variance" if args.variance is not None else split) if o]
    opt = choice["optimize"]
    rule = f"the rule's pick for {OPTIMIZE[opt]} (--optimize {opt}; montecarlo.estimators.choose)"
    if len(asked) == 2:
        return f"technique: {what}, as asked ({', '.join(asked)})"
    if asked:
        return f"technique: {what}: {asked[0]} as asked, the rest {rule}"
    return f"technique: {what}, {rule}"


# ---- profile mc ------------------------------------------------------------------------------------
def add_profile_mc_options(group) -> None:
    """The options of ``profile mc`` beside the shared ``--x``, ``--format``, ``--output`` (all default None)."""
    group.add_argument("--run", metavar="RUN.npz", help="stored run (.npz from `bssrdf-ref trace`)")
    group.add_argument("--order", default=None, help="all (default), single, multiple (or order_K with --orders K)")
    group.add_argument("--tally", default=None, metavar="NAME",
                       help="which of the run's tallies: plane_nee, plane_strip (as --estimator made them) or radial "
                            "(normal incidence); default plane_nee, else plane_strip, else radial")
    group.add_argument("--angles", action="store_const", const=True, default=None,
                       help="dump the run's exit directions by position (trace --angles) instead of a profile: "
                            "one row per (position, cos theta_o, phi_o) bin, header x (or r),mu_o,phi_o,value,"
                            "value_stderr,heavy_tail; value is Rd per unit cos theta_o per unit phi_o (radiance "
                            "= value / mu_o)")


def profile_from_run(res, x_range=None, order="all", tally=None, side="reflect"):
    """(x, rd, rd_stderr, tally name) of a Result on ``side``, at the bin centres or at the points
    of ``x_range``."""
    from .tallies import tally_name

    choices = ("plane_nee", "plane_strip", "plane_sector", "radial")
    have = [t for t in choices if f"{tally_name(t, side)}/all" in res.arrays]
    if tally is None:
        tally = next((t for t in have if t != "radial" or res.theta_i == 0.0), None)
        if tally is None:
            raise ValueError("--run has no plane-of-incidence tally (plane_nee, plane_strip, or radial at "
                             "theta_i = 0)")
    elif tally not in have:
        raise ValueError(f"--tally {tally}: the run has no such tally; it has {', '.join(have) or 'none'}")
    if tally == "radial" and res.theta_i != 0.0:
        raise ValueError(f"--tally radial gives Rd(x, 0) only at theta_i = 0; this run has theta_i = {res.theta_i:g}")
    xc, rd, se = res.plane_profile(order=order, tally=tally, side=side)
    if x_range is None:
        return xc, rd, se, tally
    if tally == "radial":
        edges = res.arrays[f"{tally_name('radial', side)}/r_edges"]
        lo, hi = -edges[-1], edges[-1]
    else:
        edges = res.arrays[f"{tally_name(tally, side)}/x_edges"]
        lo, hi = edges[0], edges[-1]
    start, stop, n = x_range
    if start < lo or stop > hi:
        raise ValueError(f"--x must lie inside the stored bins [{lo:g}, {hi:g}]; got {start:g}:{stop:g}")
    xs = np.linspace(start, stop, n)
    if tally == "radial":
        i = np.clip(np.searchsorted(edges, np.abs(xs), side="right") - 1, 0, len(edges) - 2)
        half = len(xc) // 2
        rd_r, se_r = rd[half:], se[half:]
        return xs, rd_r[i], se_r[i], tally
    i = np.clip(np.searchsorted(edges, xs, side="right") - 1, 0, len(edges) - 2)
    return xs, rd[i], se[i], tally


def bins_provenance(res, tally: str, binned: bool = True) -> dict:
    """Over which bins a ``profile mc`` dump's values are averages: the tally (``tally``), its
    bins (``grid`` START:STOP:N bins, as ``trace --grid`` takes it; ``r_grid`` for the radial
    tally), their extent across the plane (``strip_width`` or ``half_angle_deg``), and whether
    the points are the bin centres (``points``: ``centres``; ``resampled``, the points of ``--x``
    taking the value of the bin they fall in, when ``binned`` is False). What ``compare --csv``
    reads back from the sidecar."""
    if tally == "radial":
        e = res.arrays["radial/r_edges"]
        out = {"tally": "radial", "r_grid": f"{float(e[0])!r}:{float(e[-1])!r}:{e.size - 1}"}
    else:
        e = res.arrays[f"{tally}/x_edges"]
        t = getattr(res.tallies, tally)
        out = {"tally": tally, "grid": f"{float(e[0])!r}:{float(e[-1])!r}:{e.size - 1}"}
        if hasattr(t, "width"):
            out["strip_width"] = float(t.width)
        else:
            out["half_angle_deg"] = float(t.half_angle_deg)
    out["points"] = "centres" if binned else "resampled"
    return out


def bins_comment(res, tally: str, binned: bool = True, side: str = "reflect") -> str:
    """The ``#`` line that ``profile mc --comments`` puts before the header: its values are bin
    averages, over which bins (:func:`bins_provenance`), of which medium and angle, on a slab also
    which side and thickness (``key=value`` words, read back by ``compare --csv``)."""
    m = res.medium
    b = bins_provenance(res, tally, binned)
    words = " ".join(f"{'bins' if k == 'tally' else k}={v!r}" if isinstance(v, float)
                     else f"{'bins' if k == 'tally' else k}={v}" for k, v in b.items() if k != "points")
    return (f"# profile mc: bin averages, not point values; {words} points={b['points']}; sigma_s={float(m.sigma_s)!r} "
            f"sigma_a={float(m.sigma_a)!r} g={float(m.g)!r} eta={float(m.eta)!r} theta_i={float(res.theta_i)!r}"
            + geometry_words(res.geometry, side))


def _bins_text(b: dict) -> str:
    """The bins of :func:`bins_provenance` as a phrase: ``plane_nee bins -16.25:16.25:65, strip 0.5``."""
    if b["tally"] == "radial":
        return f"radial bins r = {b['r_grid']}"
    across = (f"strip {b['strip_width']:g}" if "strip_width" in b else f"half-angle {b['half_angle_deg']:g} deg")
    return f"{b['tally']} bins {b['grid']}, {across}"


def load_run(path, option: str = "--run"):
    """The :class:`montecarlo.Result` stored at ``path`` (``RUN.npz``, or its ``RUN.json``
    manifest); ``ValueError`` naming ``option`` as typed for a missing or foreign file."""
    from pathlib import Path

    from .result import Result

    p = Path(path)
    if p.suffix.lower() not in (".npz", ".json"):
        raise ValueError(f"{option} {path}: a run is the .npz file that `bssrdf-ref trace --output` writes; "
                         f"got a {p.suffix or 'suffix-less'} file")
    if not p.exists():
        raise ValueError(f"{option} {path}: not found")
    try:
        return Result.load(p)
    except ValueError as exc:
        raise ValueError(f"{option} {path}: {exc}") from None


def run_profile_mc(args, out=None) -> int:
    """Run ``bssrdf-ref profile mc``: CSV with the header ``x,y,rd,rd_stderr`` on line 1 (with
    ``--output FILE``, a sidecar ``FILE.json`` says that the values are bin averages, over which
    bins, of which medium and run; ``--comments`` says it on a ``#`` line before the header too;
    to stdout without either, one note on stderr says it), or JSON ``{model: "mc", medium,
    theta_i, x, y, rd, rd_stderr, bins, ...}``."""
    run = getattr(args, "run", None)
    if not run:
        raise ValueError("profile mc needs --run RUN.npz (a run stored by `bssrdf-ref trace`)")
    check_csv_output(args)
    res = load_run(run)
    side = getattr(args, "side", None) or "reflect"
    if side not in res.sides:
        raise ValueError(f"--side {side}: run {run} is of a {res.geometry.describe()}, whose faces are "
                         f"{', '.join(res.sides)}")
    x_arg = getattr(args, "x", None)
    x_range = None if x_arg is None else parse_range(x_arg, "--x")
    order = getattr(args, "order", None) or "all"
    tally = getattr(args, "tally", None)
    fmt = getattr(args, "format", None) or "csv"
    views = res.tallies.views()
    if order not in views:
        raise ValueError(f"--order must be one of {', '.join(views)}; got {order!r}")
    if getattr(args, "angles", None):
        return _run_profile_angles(args, res, order, side, out)
    x, rd, se, tally = profile_from_run(res, x_range, order, tally, side)
    y = np.zeros_like(x)
    bins = bins_provenance(res, tally, binned=x_range is None)
    slab = {} if res.geometry.kind == "halfspace" else {"geometry": res.geometry.to_dict(), "side": side}
    if fmt == "csv":
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(["x", "y", "rd", "rd_stderr"])
        for row in zip(x, y, rd, se):
            w.writerow([repr(float(v)) for v in row])
        output = getattr(args, "output", None)
        comments = bool(getattr(args, "comments", False))
        provenance = {"command": "profile mc", "model": "mc", "values": "bin averages", "bins": bins,
                      "medium": res.medium.as_dict(), "theta_i": float(res.theta_i), **slab, "order": order,
                      "run": {"file": str(run), "photons": res.photons, "seed": res.seed, "partial": res.partial}}
        if output is None and not comments and out is None:
            face = "" if not slab else f" on the {side} side of the {res.geometry.describe()}"
            print(f"bssrdf-ref: note: the values are bin averages ({_bins_text(bins)}){face}, not point values; "
                  "the CSV does not say so: --output FILE says it in FILE.json, --comments on a '#' line",
                  file=sys.stderr)
        write_csv_output(buf.getvalue(), output, provenance,
                         bins_comment(res, tally, binned=x_range is None, side=side) if comments else None, out)
        return 0
    else:
        def js(a):  # JSON has no NaN: a missing standard error (a 1-batch partial run) becomes null
            return [float(v) if math.isfinite(v) else None for v in a]

        doc = {"model": "mc", "medium": res.medium.as_dict(), "theta_i": res.theta_i, **slab,
               "x": js(x), "y": js(y), "rd": js(rd), "rd_stderr": js(se), "values": "bin averages", "bins": bins,
               "order": order, "tally": tally, "photons": res.photons, "seed": res.seed,
               "partial": res.partial, "run": str(run)}
        text = json.dumps(doc, indent=1) + "\n"
    write_output(text, getattr(args, "output", None), out)
    return 0


# ---- profile mc --angles -----------------------------------------------------------------------------
#: what a value of ``profile mc --angles`` is (the sidecar's and the JSON's ``values``)
ANGLES_VALUES = ("bin averages of the exitance per unit area per unit cos(theta_o) per unit phi_o, the direction "
                 "outside the medium (radiance = value / mu_o; the sum of value x d_mu x d_phi over a position's "
                 "direction bins is its Rd)")


def angles_provenance(res) -> dict:
    """The bins of a run's exit directions by position: the tally, its positions (``grid``
    START:STOP:N and ``strip_width``, or ``r_grid``), ``n_mu`` and ``n_phi``."""
    t = res.tallies.direction_by_position
    g = t.positions
    out = {"tally": "direction_by_position"}
    if t.position == "x":
        out.update(grid=f"{g.start!r}:{g.stop!r}:{g.n}", strip_width=float(t.width))
    else:
        out["r_grid"] = f"{g.start!r}:{g.stop!r}:{g.n}"
    return {**out, "n_mu": t.n_mu, "n_phi": t.n_phi}


def _run_profile_angles(args, res, order: str, side: str, out) -> int:
    """``profile mc --angles``: the run's :meth:`montecarlo.Result.angles` as CSV (one row per bin,
    header on line 1, the sidecar saying what the values are) or JSON."""
    from bssrdf_ref.cli import profile_comment

    run = args.run
    for opt, dest in (("--x", "x"), ("--tally", "tally")):
        if getattr(args, dest, None) is not None:
            raise ValueError(f"{opt} is for a profile; --angles dumps the stored bins of the direction_by_position "
                             "tally")
    if res.tallies.direction_by_position is None:
        raise ValueError(f"--angles: run {run} has no direction_by_position tally (trace it with --angles NMU,NPHI); "
                         f"it has {', '.join(res.tallies.active()) or 'only the total'}")
    a = res.angles(order, side)
    fmt = getattr(args, "format", None) or "csv"
    slab = {} if res.geometry.kind == "halfspace" else {"geometry": res.geometry.to_dict(), "side": side}
    bins = angles_provenance(res)
    mu_c = 0.5 * (a.mu_edges[1:] + a.mu_edges[:-1])
    phi_c = 0.5 * (a.phi_edges[1:] + a.phi_edges[:-1])
    output = getattr(args, "output", None)
    if fmt == "csv":
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow([a.position, "mu_o", "phi_o", "value", "value_stderr", "heavy_tail"])
        for k, p in enumerate(a.position_centres):
            for i, mu in enumerate(mu_c):
                for j, phi in enumerate(phi_c):
                    w.writerow([repr(float(p)), repr(float(mu)), repr(float(phi)), repr(float(a.value[k, i, j])),
                                repr(float(a.stderr[k, i, j])), int(a.heavy_tail[k, i, j])])
        provenance = {"command": "profile mc --angles", "model": "mc", "values": ANGLES_VALUES, "bins": bins,
                      "points": "bin centres", "medium": res.medium.as_dict(), "theta_i": float(res.theta_i), **slab,
                      "order": order,
                      "run": {"file": str(run), "photons": res.photons, "seed": res.seed, "partial": res.partial}}
        comment = None
        if getattr(args, "comments", False):
            words = " ".join(f"{'bins' if k == 'tally' else k}={v}" for k, v in bins.items())
            comment = profile_comment("profile mc --angles", f"bin averages per unit mu_o per unit phi_o; {words}",
                                      res.medium, res.theta_i, res.geometry, side)
        elif output is None and out is None:
            print("bssrdf-ref: note: the values are bin averages of Rd per unit cos(theta_o) per unit phi_o at the "
                  "bin centres given; the CSV does not say so: --output FILE says it in FILE.json, --comments on a "
                  "'#' line", file=sys.stderr)
        write_csv_output(buf.getvalue(), output, provenance, comment, out)
        return 0

    def js(v):  # JSON has no NaN: a missing standard error (a 1-batch partial run) becomes null
        return np.where(np.isfinite(v), v, None).tolist()

    doc = {"model": "mc", "medium": res.medium.as_dict(), "theta_i": res.theta_i, **slab, "values": ANGLES_VALUES,
           "bins": bins, "position": a.position, "position_edges": a.position_edges.tolist(),
           "mu_edges": a.mu_edges.tolist(), "phi_edges": a.phi_edges.tolist(), "value": js(a.value),
           "value_stderr": js(a.stderr), "heavy_tail": a.heavy_tail.tolist(), "order": order,
           "photons": res.photons, "seed": res.seed, "partial": res.partial, "run": str(run)}
    write_output(json.dumps(doc, indent=1) + "\n", output, out)
    return 0
