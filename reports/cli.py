"""The reports' subcommands of ``bssrdf-ref`` (DESIGN §2: each package offers its own): ``report``
(the figures and tables of ``make reports``) and ``advise`` (the cheapest model within a
tolerance). Both take ``--models a,b,...``: any registered models, plug-ins included (default
the paper's six, :data:`reports.common.PAPER_MODELS`).

:func:`add_commands` is this package's entry point in the group ``bssrdf_ref.commands``.
"""

from __future__ import annotations

import math
import sys

import profiles
from bssrdf_ref.cli import add_geometry_arguments, add_medium_arguments, medium_from_args, parse_count, parse_names
from bssrdf_ref.validation import check_theta_i

from . import OUT_DIR, build_reports, family_of
from .common import PAPER_MODELS, Evaluator, ReferenceSet, check_models
from .summary import (SLAB_MODELS, advise, advise_medium, advise_slab, advise_slab_medium, advise_sphere_medium,
                      slab_sides)

__all__ = ["add_commands", "run_report", "run_advise"]

_EXAMPLES = {
    "report": "examples:\n  bssrdf-ref report                       # all figures and tables into reports/out/\n"
              "  bssrdf-ref report --only paper          # one family (paper, accuracy-speed, stability, appearance, "
              "summary, render, ground-truth)\n"
              "  bssrdf-ref report --models standard-dipole,my-dipole --out /tmp/mine   # a plug-in beside a built-in\n"
              "  bssrdf-ref report --fresh --photons 20000 --out /tmp/quick",
    "advise": "examples:\n  bssrdf-ref advise --scene jensen-marble-r-t0\n"
              "  bssrdf-ref advise --sigma-s 1 --sigma-a 0.02 --theta-i 40 --tolerance 0.1\n"
              "  bssrdf-ref advise --material skin1 --channel g --models burley,standard-dipole\n"
              "  bssrdf-ref advise --scene slab-ap0p9-tau2-t0-eta1p3 --side reflect\n"
              "  bssrdf-ref advise --sigma-s 0.9 --sigma-a 0.1 --eta 1.3 --thickness 2   # both sides of a slab\n"
              "  bssrdf-ref advise --scene sphere-ap0p9-r4-t45-eta1p3\n"
              "  bssrdf-ref advise --sigma-s 0.9 --sigma-a 0.1 --eta 1.3 --theta-i 45 --sphere 4   # a sphere R = 4",
}


def _models(args) -> tuple[str, ...]:
    names = parse_names(args.models, "--models")
    return PAPER_MODELS if names is None else check_models(names)


def run_report(args) -> int:
    """``bssrdf-ref report``: build the figure families into ``--out`` (default reports/out)."""
    only = parse_names(args.only, "--only")
    for n in only or ():
        family_of(n)  # ValueError naming the choices
    if args.photons is not None and not args.fresh:
        raise ValueError("--photons is only for --fresh (the budget of each fresh trace)")
    if args.photons is not None and args.photons < 32:
        raise ValueError(f"--photons must be >= 32 (one per batch at least); got {args.photons}")
    out = OUT_DIR if args.out is None else args.out
    res = build_reports(data_dir=args.data, out_dir=out, only=only, fresh=args.fresh, fresh_photons=args.photons,
                        progress=args.fresh, log=print, models=_models(args))
    n_files = sum(len(f.files) for f in res["figures"])
    print(f"wrote {len(res['figures'])} figure(s) ({n_files} files)"
          + (", the summary table" if res["summary"] else "") + f" and {res['index']} in {res['seconds']:.0f} s")
    if res["notes"]:
        print(f"note: {len(res['notes'])} scene(s) had no usable reference and were left out (listed in the index)")
    if res["failed"]:
        print(f"bssrdf-ref: error: figure famil{'ies' if len(res['failed']) > 1 else 'y'} "
              f"{', '.join(res['failed'])} failed (the traceback is in {res['index']})", file=sys.stderr)
        return 1
    return 0


def run_advise(args) -> int:
    """``bssrdf-ref advise``: the cheapest model within ``--tolerance`` for a scene or a medium."""
    if not 0 < args.tolerance < 1:
        raise ValueError(f"--tolerance must be a fraction in (0, 1), e.g. 0.05 for 5%; got {args.tolerance:g}")
    if args.seed < 0:
        raise ValueError(f"--seed must be an integer >= 0; got {args.seed}")
    if not (math.isfinite(args.time_limit) and args.time_limit > 0):
        raise ValueError(f"--time-limit must be a finite number of seconds > 0; got {args.time_limit:g}")
    geometry = _advise_geometry(args)
    if geometry is not None and geometry.kind == "slab":
        return _run_advise_slab(args, geometry)
    models = _models(args)
    refs = ReferenceSet(profiles.DATA_DIR if args.data is None else args.data, progress=False)
    # reads the report's cached model totals, never writes them
    ev = Evaluator(refs, cache_dir=OUT_DIR / ".cache", models=models)
    if args.scene is not None:
        if any(v is not None for v in (args.sigma_s, args.sigma_a, args.g, args.eta, args.material, args.channel)):
            raise ValueError("--scene cannot be combined with medium options (the scene defines its medium)")
        sc = profiles.scene(args.scene)
        if args.theta_i is not None and float(args.theta_i) != sc.theta_i:
            raise ValueError(f"--theta-i {args.theta_i:g} differs from scene {args.scene}'s θi = {sc.theta_i:g}; "
                             "leave it out with --scene")
        a = advise(ev, args.scene, args.tolerance)
    else:
        medium = medium_from_args(args)
        theta = check_theta_i(0.0 if args.theta_i is None else args.theta_i)
        how = dict(trace=not args.no_trace, time_limit=args.time_limit, seed=args.seed, progress=True,
                   log=lambda m: print(m, file=sys.stderr))
        if geometry is not None:  # a sphere: the nearest sphere scene, or a run traced in it
            a = advise_sphere_medium(ev, medium, theta, geometry, args.tolerance, **how)
        else:
            a = advise_medium(ev, medium, theta, args.tolerance, **how)
    sys.stdout.write(a.text())
    return 0


def _advise_geometry(args):
    """The slab or sphere ``advise`` answers for a medium (that of ``--thickness`` or ``--sphere``),
    or the slab of a slab scene; None for the half-space and for a scene that is not a slab (a
    sphere scene is advised as the half-space's are, on its own bins). ``ValueError`` for geometry
    options that contradict a scene, need a slab, or a side a sphere lacks."""
    from bssrdf_ref.cli import geometry_from_args

    side = getattr(args, "side", None)
    if args.scene is not None:
        sc = profiles.scene(args.scene)
        from profiles.cli import check_geometry_options

        if side == "both" and sc.geometry.kind != "slab":
            raise ValueError(f"--side both: scene {sc.name} is a {sc.geometry.describe()}, whose one face is reflect")
        check_geometry_options(args, sc.geometry, f"scene {sc.name}", "--scene",
                               side="reflect" if side == "both" else side)
        return sc.geometry if sc.geometry.kind == "slab" else None
    g = geometry_from_args(args)
    if g.kind != "slab":
        if side not in (None, "reflect"):
            raise ValueError(f"--side {side} needs a slab (--thickness T): the {g.describe()} has one face, reflect")
        return None if g.kind == "halfspace" else g
    return g


def _slab_models(args, geometry, sides) -> tuple[str, ...]:
    """The models of ``--models`` (default :data:`reports.summary.SLAB_MODELS`); ``ValueError``
    when none of them has a side asked."""
    from bssrdf_ref.cli import models_with_side
    from bssrdf_ref.models import get_model

    names = parse_names(args.models, "--models")
    models = SLAB_MODELS if names is None else check_models(names)
    for sd in sides:
        if not any(get_model(m).supports(geometry, sd) for m in models):
            raise ValueError(f"--side {'both' if len(sides) > 1 else sd}: none of the models {', '.join(models)} has "
                             f"a transmittance; the models with one: {', '.join(models_with_side(geometry, sd))}")
    return models


def _run_advise_slab(args, geometry) -> int:
    """``bssrdf-ref advise`` on a slab: :func:`reports.summary.advise_slab` for a slab scene,
    :func:`reports.summary.advise_slab_medium` for a medium and ``--thickness``."""
    sides = slab_sides(args.side)
    models = _slab_models(args, geometry, sides)
    refs = ReferenceSet(profiles.DATA_DIR if args.data is None else args.data, progress=False)
    if args.scene is not None:
        if any(v is not None for v in (args.sigma_s, args.sigma_a, args.g, args.eta, args.material, args.channel)):
            raise ValueError("--scene cannot be combined with medium options (the scene defines its medium)")
        sc = profiles.scene(args.scene)
        if args.theta_i is not None and float(args.theta_i) != sc.theta_i:
            raise ValueError(f"--theta-i {args.theta_i:g} differs from scene {args.scene}'s θi = {sc.theta_i:g}; "
                             "leave it out with --scene")
        a = advise_slab(refs, args.scene, args.tolerance, sides, models)
    else:
        medium = medium_from_args(args)
        theta = check_theta_i(0.0 if args.theta_i is None else args.theta_i)
        a = advise_slab_medium(refs, medium, theta, geometry, args.tolerance, sides, models, trace=not args.no_trace,
                               time_limit=args.time_limit, seed=args.seed, progress=True,
                               log=lambda m: print(m, file=sys.stderr))
    sys.stdout.write(a.text())
    return 0


def _add_models_option(p) -> None:
    p.add_argument("--models", action="append", metavar="A,B,...",
                   help="the models to compare: registered names, plug-ins included, comma-separated or repeated "
                        f"(default the paper's six: {','.join(PAPER_MODELS)})")


def _add_plot_option(p) -> None:
    p.add_argument("--plot", metavar="FILE.png",
                   help="draw the comparison in the style of the paper's panels: the reference with its ±2σ band "
                        "(heavy-tailed bins hollow), the curve, and the per-bin relative error below")


def _check_plot(args) -> None:
    if args.plot is None:
        return
    from bssrdf_ref.cli import check_writable

    if not str(args.plot).lower().endswith(".png"):
        raise ValueError(f"--plot must name a .png file; got {args.plot!r}")
    check_writable(args.plot, "--plot")


def _write_plot(args, outcome) -> None:
    if args.plot is None:
        return
    from .compare_plot import plot_comparison

    print(f"  plot              {plot_comparison(outcome, args.plot)}")


def add_commands(subparsers) -> None:
    """Add ``report`` and ``advise`` to the ``bssrdf-ref`` subparsers, and ``--plot`` to ``compare``."""
    if "compare" in subparsers.choices:
        from profiles.cli import add_compare_output

        add_compare_output(subparsers, "plot", _add_plot_option, _check_plot, _write_plot)
    sp = subparsers.add_parser("report", help="the figures and tables of 'make reports' into reports/out/",
                               epilog=_EXAMPLES["report"])
    sp.add_argument("--only", action="append", metavar="NAME",
                    help="build only this figure family or figure (repeatable, or comma-separated)")
    _add_models_option(sp)
    sp.add_argument("--fresh", action="store_true",
                    help="trace small fresh references (progress shown) instead of reading the stored ones")
    sp.add_argument("--photons", type=parse_count, metavar="N",
                    help="with --fresh: photons per scene (default a tenth of the scene's budget)")
    sp.add_argument("--data", metavar="DIR", help="directory of the stored references (default profiles/data)")
    sp.add_argument("--out", metavar="DIR", help="output directory (default reports/out)")
    sp.set_defaults(func=run_report)

    sp = subparsers.add_parser("advise", help="the cheapest model within a tolerance RMS error for a scene or medium",
                               epilog=_EXAMPLES["advise"])
    sp.add_argument("--scene", metavar="NAME", help="a catalogue scene with a stored reference")
    add_medium_arguments(sp)
    sp.add_argument("--theta-i", type=float, default=None, metavar="DEG",
                    help="incidence angle in [0, 90) degrees for a medium (default 0)")
    add_geometry_arguments(sp, sides=("reflect", "transmit", "both"),
                           side_help="on a slab, the side(s) the model must hold on: reflect (Rd), transmit (Tt) or "
                                     "both (default; a model without a transmittance cannot answer both); the "
                                     "half-space has reflect only",
                           thickness_help="advise for a slab of thickness T > 0 in the medium's length unit "
                                          "(τ = T σt'), from the nearest slab scene in (α', θi, η, g, τ) or a "
                                          "run traced for it; with --scene a check (the scene says its geometry)",
                           sphere_help="advise for a sphere of radius R > 0 in the medium's length unit (R σt' mean "
                                       "free paths) on its great-circle profile, from the nearest sphere scene in "
                                       "(α', θi, η, g, R σt'; R σt' within a quarter octave) or a run traced in it; "
                                       "with --scene a check (the scene says its geometry)",
                           sphere=True)
    sp.add_argument("--tolerance", type=float, default=0.05, metavar="T",
                    help="RMS relative error allowed, a fraction (default 0.05 = 5%%)")
    sp.add_argument("--models", action="append", metavar="A,B,...",
                    help="the models to compare: registered names, plug-ins included, comma-separated or repeated "
                         f"(default the paper's six: {','.join(PAPER_MODELS)}; on a slab also multipole)")
    sp.add_argument("--data", metavar="DIR", help="directory of the stored references (default profiles/data)")
    sp.add_argument("--time-limit", type=float, default=60.0, metavar="S",
                    help="when no catalogue scene is near the medium, it is traced to 3%% in 95%% of the bins out "
                         "to 8 mean free paths, for at most S seconds (default 60)")
    sp.add_argument("--seed", type=int, default=0, help="seed of that trace (default 0)")
    sp.add_argument("--no-trace", action="store_true", help="never trace: fail when no catalogue scene is near")
    sp.set_defaults(func=run_advise)
