"""The stored references' subcommands of ``bssrdf-ref`` (DESIGN §2: each package offers its own):
``scenes`` (the catalogue; ``--geometry slab`` its slabs) and ``compare`` (a model's or a CSV curve's
errors against a scene's stored reference, or against a run the user traced, ``--run RUN.npz``; on
a slab on the face of ``--side``, the slab itself said by the scene or run and checked against
``--thickness`` and ``--eta-below``; on a sphere its great-circle profile per unit area of the sphere,
on the arc lengths |s| in [0.5, min(8, πR)] mean free paths (``profiles.compared_range``, the sphere
atlas's), the radius checked against ``--sphere``, the total only where a model has one there).

:func:`add_commands` is this package's entry point in the group ``bssrdf_ref.commands``. A package
above this one adds outputs to ``compare`` through :func:`add_compare_output` (``reports`` adds
``--plot``). The heavy modules are imported inside the command functions.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from bssrdf_ref.cli import EXIT_BAD_INPUT, add_geometry_arguments, warnings_once
from bssrdf_ref.numtext import signed

__all__ = ["add_commands", "run_scenes", "run_compare", "add_compare_output", "CompareOutcome", "reference_of_run",
           "check_geometry_options", "geometry_text", "scene_line"]

_EXAMPLES = {
    "scenes": "examples:\n  bssrdf-ref scenes\n"
              "  bssrdf-ref scenes --geometry slab    # the slabs, with T and τ = T σt'",
    "compare": "examples:\n  bssrdf-ref compare directional-dipole --scene paper-sa0p01-t45-eta1\n"
               "  bssrdf-ref profile burley --sigma-s 1 --sigma-a 0.01 --x -16:16:641 --output burley.csv\n"
               "  bssrdf-ref compare --csv burley.csv --scene paper-sa0p01-t0-eta1\n"
               "  bssrdf-ref profile directional-dipole --sigma-s 1 --sigma-a 0.01 --theta-i 45 \\\n"
               "      --x -16.5:16.5:661 --y 0:0.25:9 > dd.csv      # lines across the 0.5-wide strip\n"
               "  bssrdf-ref compare --csv dd.csv --scene paper-sa0p01-t45-eta1\n"
               "  bssrdf-ref trace --sigma-s 2 --sigma-a 0.05 --g 0.8 --eta 1.4 --photons 1e6 --output run.npz\n"
               "  bssrdf-ref compare photon-beam-diffusion --run run.npz --plot pbd.png   # your own medium\n"
               "  bssrdf-ref compare multipole --scene slab-ap0p9-tau2-t0-eta1p3 --side transmit\n"
               "  bssrdf-ref trace --sigma-s 0.9 --sigma-a 0.1 --thickness 2 --photons 1e6 --output slab.npz\n"
               "  bssrdf-ref profile mc --run slab.npz --side transmit --output t.csv\n"
               "  bssrdf-ref compare --csv t.csv --run slab.npz --side transmit\n"
               "  bssrdf-ref compare directional-dipole --scene sphere-ap0p9-r4-t45-eta1p3   # great-circle profile\n"
               "  bssrdf-ref profile burley --sigma-s 0.9 --sigma-a 0.1 --eta 1.3 --sphere 4 --output b4.csv\n"
               "  bssrdf-ref compare --csv b4.csv --scene sphere-ap0p9-r4-t0-eta1p3",
}


@dataclass(frozen=True)
class CompareOutcome:
    """What ``compare`` measured, for the outputs added by :func:`add_compare_output`:
    the reference, the curve's name and label, its bin values, the metrics, the per-bin z-scores
    (or None), and the curve point by point along y = 0 (``x_line``, ``rd_line``)."""

    reference: object
    name: str
    label: str
    is_model: bool
    values: np.ndarray
    comparison: object
    z: np.ndarray | None
    x_line: np.ndarray
    rd_line: np.ndarray
    binned: bool = False  # the curve's values are bin averages (a dump of the reference's bins)
    side: str = "reflect"  # the face compared: reflect (Rd), or transmit (a slab's Tt)


def geometry_text(sc) -> str:
    """The scene's body: ``half-space``, ``slab T=2 (τ=2)`` with T in the medium's length unit
    and τ = T σt' in mean free paths (and the index below where it differs), or ``sphere R=4
    (Rσt'=4)``."""
    g = sc.geometry
    if g.kind == "halfspace":
        return "half-space"
    if g.kind == "sphere":
        return f"sphere R={g.radius:g} (Rσt'={g.radius / sc.medium.mean_free_path:.3g})"
    below = "" if g.eta_below is None else f", η below {g.eta_below:g}"
    return f"slab T={g.thickness:g} (τ={g.thickness / sc.medium.mean_free_path:.3g}{below})"


def scene_line(sc, stored: bool) -> str:
    """One line of ``bssrdf-ref scenes``: name, regime, θi, medium, body, target or budget, and
    whether the reference is stored; columns aligned."""
    what = f"{sc.material}/{sc.channel}" if sc.material else \
        f"σs={sc.medium.sigma_s:g} σa={sc.medium.sigma_a:g} g={sc.medium.g:g} η={sc.medium.eta:g}"
    t = sc.target()
    if t is None:
        budget = f"{sc.photons:,d} photons"
    else:
        share = "every bin" if t.fraction == 1.0 else f"{t.fraction:.0%} of bins"
        budget = f"{t.error:.0%} in {share}" + ("" if t.total_error is None else f", total {t.total_error:.1%}") \
            + ("" if t.max_flagged is None else f", flagged <= {t.max_flagged:.0%}")
    return (f"{sc.name:38s} {sc.regime:12s} θi={sc.theta_i:4.0f}°  {what:32s} {geometry_text(sc):24s} {budget:30s} "
            f"{'stored' if stored else 'missing'}")


def run_scenes(args) -> int:
    """``bssrdf-ref scenes``: one line per catalogue scene (of ``--geometry``), and whether its
    reference is stored."""
    from .catalogue import scenes
    from .store import stored

    kind = getattr(args, "geometry", None) or "all"
    have = set(stored(geometry=kind))
    for sc in scenes(geometry=kind).values():
        print(scene_line(sc, sc.name in have))
    return 0


def _print_metrics(c, ref) -> None:
    lo, hi = c.x_range
    where = "the arc length |s|" if ref.scene.geometry.kind == "sphere" else "|x|"
    print(f"  bins used         {c.bins} ({where} in [{lo:g}, {hi:.3g}] mean free paths, reference rel. error < 5%)")
    if c.bins_left_out:
        where = ", ".join(f"[{a:g}, {b:g}]" for a, b in c.left_out_ranges)
        print(f"  left out          {c.bins_left_out} bin{'s' if c.bins_left_out > 1 else ''} that the curve does "
              f"not reach across whole: x in {where}")
    print(f"  max rel. error    {100 * c.max_rel_error:.2f}%")
    print(f"  RMS rel. error    {100 * c.rms_rel_error:.2f}%")


def _describe(ref) -> str:
    return ref.scene.describe().split(None, 1)[1].strip()


def _face(ref, side: str) -> str:
    """``''`` on the half-space; on a slab which face is compared; on a sphere that the bins are the
    great-circle profile's."""
    if ref.scene.geometry.kind == "halfspace":
        return ""
    if ref.scene.geometry.kind == "sphere":
        return (f", the great-circle profile (exitance per unit area of the sphere in the strip |v| < "
                f"{0.5 * ref.strip_width:g} about the plane of incidence, against the signed arc length s)")
    return ", the reflect side (top face, Rd)" if side == "reflect" else \
        ", the transmit side (bottom face, Tt, under the entry point)"


def _against(ref, run, side: str = "reflect") -> str:
    if run is None:
        return f"on scene {ref.scene.name} ({_describe(ref)}){_face(ref, side)}"
    res = ref.result
    m = res.medium
    body = "" if res.geometry.kind == "halfspace" else f", {res.geometry.describe()}"
    return (f"on run {run} (σs={m.sigma_s:g} σa={m.sigma_a:g} g={m.g:g} η={m.eta:g}, θi={res.theta_i:g}°{body}, "
            f"{res.photons:,d} photons{', partial' if res.partial else ''}, {ref.plane_tally} bins "
            f"{ref.x_edges[0]:g}:{ref.x_edges[-1]:g}:{ref.x_edges.size - 1} x strip {ref.strip_width:g})"
            f"{_face(ref, side)}")


def _require_bins(c, ref, run, side: str = "reflect") -> None:
    if c.bins == 0:
        what = f"run {run}" if run is not None else f"scene {ref.scene.name}"
        face = "" if side == "reflect" else f"'s {side} side"
        lo, hi = c.x_range
        where = "the arc length |s|" if ref.scene.geometry.kind == "sphere" else "|x|"
        raise ValueError(f"{'--run' if run is not None else '--scene'} {run or ref.scene.name}: no bin of {what}{face} "
                         f"is precise enough to compare (relative standard error < 5% with {where} in [{lo:g}, "
                         f"{hi:.3g}] mean free paths, not flagged heavy-tailed)")


def _compare_model(name: str, ref, run=None, side: str = "reflect") -> CompareOutcome:
    from bssrdf_ref.models import get_model

    from .compare import compare_model, has_scene_total, model_curve, reference_order

    model = get_model(name)
    sc = ref.scene
    ignores = sc.geometry.kind == "slab" and not model.derived_for(sc.geometry)
    curved = sc.geometry.kind == "sphere" and not model.derived_for(sc.geometry)
    with warnings_once(set(model.geometry_issues(sc.geometry, sc.medium)) if ignores or curved else set()):
        curve = model_curve(model, ref, side=side)
        c = compare_model(model, ref, curve=curve, side=side)
    _require_bins(c, ref, run, side)
    print(f"model {model.name} {_against(ref, run, side)}")
    _print_metrics(c, ref)
    ref_total, ref_err = ref.result.total(reference_order(model), side)
    if has_scene_total(model, ref):
        total = "n/a" if c.total_rel_error is None else f"{signed(100 * c.total_rel_error, 2)}%"
        model_total = ref_total * (1.0 + c.total_rel_error)
        print(f"  total             {model_total:.5f} vs reference {ref_total:.5f} ± {ref_err:.5f} ({total})")
    else:
        print(f"  total             none: {model.name} has no total on a {sc.geometry.describe()} (no closed form "
              f"there, and its half-space total is not the sphere's); reference {ref_total:.5f} ± {ref_err:.5f}")
    print(f"  profile time      {1e3 * c.seconds:.3f} ms for {ref.x.size} points")
    if ignores:
        print(f"  note              {model.name} is a half-space model: its reflectance ignores the slab's thickness")
    if curved:
        print(f"  note              {model.name} is a half-space model, evaluated between the entry and exit points "
              f"({model.curved_rule or 'its evaluation between two surface points'})")
    e = ref.x_edges
    x_line = np.linspace(e[0], e[-1], 40 * (e.size - 1) + 1)
    if sc.geometry.kind == "halfspace":
        line = model.rd(sc.medium, x_line, 0.0, sc.theta_i)
    else:
        with warnings.catch_warnings():  # said above, once
            warnings.simplefilter("ignore")
            line = model.exitance(sc.medium, x_line, 0.0, sc.theta_i, sc.geometry, side)
    return CompareOutcome(ref, model.name, model.label, True, curve, c, None, x_line,
                          np.asarray(line, dtype=float), side=side)


def _compare_csv(path: str, ref, run=None, side: str = "reflect") -> CompareOutcome:
    from .curves import bin_values, compare_curve, read_curve_csv

    curve = read_curve_csv(path)
    c, z = compare_curve(curve, ref, side=side)
    _require_bins(c, ref, run, side)
    own = bin_values(curve, ref)
    lines = len(curve.ys)
    print(f"curve {path} ({curve.points} points on {lines} line{'s' if lines > 1 else ''} of y) "
          f"{_against(ref, run, side)}")
    _print_metrics(c, ref)
    if z is not None:
        zu = z[np.isfinite(z)]
        rms = float(np.sqrt(np.mean(zu**2))) if zu.size else float("nan")
        print(f"  RMS z-score       {rms:.2f} ((curve - reference) / both standard errors; about 1 when they agree)")
    what = "the run's" if run is not None else "the scene's"
    if curve.stated or curve.geometry:
        words = [f"{k}={v:g}" for k, v in curve.stated.items()]
        words += [f"{k}={v:g}" if isinstance(v, float) else f"{k}={v}" for k, v in (curve.geometry or {}).items()]
        print("  stated in file    " + " ".join(words) + f" (in {curve.stated_in}; {what})")
    else:
        print(f"  stated in file    nothing (no sidecar {Path(path).name}.json: 'profile --output' writes one, and its "
              f"medium and angle are checked against {what})")
    if own is not None:
        how = (f"{curve.stated_in} says so" if curve.binned
               else "rd_stderr at the bin centres, as 'profile mc' writes it")
        print(f"  bin averages      the file's own values, bin to bin: it is a dump of these very bins ({how})")
    else:
        print("  bin averages      Akima interpolation in log Rd along each line (PCHIP in Rd where a value <= 0), "
              "averaged by the adaptive cubature of the models (to 1e-3 or 0.2 of the reference's standard error) "
              + (f"(u bin x strip |v| <= {0.5 * ref.strip_width:g} of the chart, per unit area of the sphere)"
                 if ref.scene.geometry.kind == "sphere" else f"(x bin x strip |y| <= {0.5 * ref.strip_width:g})")
              + ", as for the models")
    if own is None and curve.rd_stderr is not None and not curve.stated_in:
        print("  note              taken as point values: nothing says these values with rd_stderr are bin averages "
              "(a 'profile mc' dump says so in its sidecar: dump it with --output FILE)")
    if ref.scene.geometry.kind == "sphere" and "radius" not in (curve.geometry or {}):
        print(f"  note              the file states no sphere: its (x, y) taken as the chart points (u, v) of the "
              f"{ref.scene.geometry.describe()} (u the signed arc length), as 'profile MODEL --sphere R' writes them")
    if ref.scene.geometry.kind == "slab" and "thickness" not in (curve.geometry or {}):
        print(f"  note              the file states no slab: taken as the {side} side of the "
              f"{ref.scene.geometry.describe()}")
    if own is None and lines == 1 and ref.scene.theta_i > 0:
        print(f"  note              one line at y = 0: across the strip the curve is taken as radially symmetric, "
              f"exact for a radial model; a directional curve needs lines up to |y| = {0.5 * ref.strip_width:g} "
              f"(--y 0:{0.5 * ref.strip_width:g}:9)")
    if own is not None:
        values = own[0]
    else:
        from .curves import curve_bin_averages

        values = curve_bin_averages(curve, ref)[0]
    return CompareOutcome(ref, str(path), Path(path).name, False, values, c, z, curve.x[0], curve.rd[0],
                          binned=own is not None, side=side)


def reference_of_run(path, option: str = "--run"):
    """A :class:`profiles.Reference` of a run the user traced (``bssrdf-ref trace --output``): the
    run's medium, angle, plane-of-incidence bins, errors and heavy-tail flags. ``ValueError``
    naming ``option`` for a bad file or a run without plane-of-incidence bins."""
    from montecarlo.cli import load_run

    from .catalogue import Scene, regime_of
    from .store import Reference

    res = load_run(path, option)
    if res.tallies.plane_nee is None and res.tallies.plane_strip is None:
        raise ValueError(f"{option} {path}: the run has no plane-of-incidence bins (plane_nee or plane_strip) to "
                         "compare on; trace it with --estimator nee, strip or both")
    sc = Scene(name=f"run {Path(path).name}", regime=regime_of(res.medium, res.theta_i, geometry=res.geometry),
               medium=res.medium, theta_i=res.theta_i, photons=res.photons, seed=res.seed, geometry=res.geometry,
               note=f"the run {path}")
    return Reference(sc, res)


def check_geometry_options(args, geometry, what: str, option: str, side: str | None = None) -> str:
    """The side ``--side`` asks for (default reflect; ``side`` instead where given) on ``geometry``,
    the body of ``what`` (a scene or run named by ``option``): a ``--thickness``, ``--eta-below`` or
    ``--sphere`` that contradicts it, and a side it lacks, are ``ValueError``."""
    import math

    t, below = getattr(args, "thickness", None), getattr(args, "eta_below", None)
    radius = getattr(args, "sphere", None)
    if radius is not None:
        if t is not None or below is not None:
            raise ValueError(f"--sphere {radius:g} goes without --thickness and --eta-below (a sphere is not a slab)")
        if geometry.kind != "sphere":
            raise ValueError(f"--sphere {radius:g}: {what} is a {geometry.describe()}; leave --sphere out with "
                             f"{option} (it says its geometry)")
        if not math.isclose(radius, geometry.radius, rel_tol=1e-9):
            raise ValueError(f"--sphere {radius:g} contradicts {what}, a {geometry.describe()} (in the medium's length "
                             f"unit); leave it out with {option}")
    if below is not None and t is None:
        raise ValueError("--eta-below needs --thickness T (it is the index below a slab's bottom face)")
    if t is not None:
        if geometry.kind != "slab":
            raise ValueError(f"--thickness {t:g}: {what} is a {geometry.describe()}; leave --thickness out with "
                             f"{option} (it says its geometry)")
        if not math.isclose(t, geometry.thickness, rel_tol=1e-9):
            raise ValueError(f"--thickness {t:g} contradicts {what}, a {geometry.describe()} (in the medium's length "
                             f"unit); leave it out with {option}")
        if below is not None and not (geometry.eta_below is not None and math.isclose(below, geometry.eta_below,
                                                                                     rel_tol=1e-9)):
            raise ValueError(f"--eta-below {below:g} contradicts {what}, a {geometry.describe()}; leave it out with "
                             f"{option}")
    side = side or getattr(args, "side", None) or "reflect"
    if side not in geometry.sides:
        raise ValueError(f"--side {side}: {what} is a {geometry.describe()}, whose one face is reflect")
    return side


def run_compare(args) -> int:
    """``bssrdf-ref compare``: a model's (or a CSV curve's) errors against a scene's stored
    reference or a run's bins; then the outputs of :func:`add_compare_output`."""
    if (args.model is None) == (args.csv is None):
        raise ValueError("compare needs either MODEL or --csv FILE (not both)")
    if (args.scene is None) == (args.run is None):
        raise ValueError("compare needs either --scene NAME or --run RUN.npz (not both)")
    outputs = getattr(args, "compare_outputs", None) or {}
    for check, _ in outputs.values():
        check(args)
    model = None
    if args.model is not None:
        from bssrdf_ref.models import get_model

        model = get_model(args.model)  # an unknown model is bad input, before any file is read
    if args.run is not None:
        ref = reference_of_run(args.run)
        side = check_geometry_options(args, ref.scene.geometry, f"run {args.run}", "--run")
    else:
        from .catalogue import scene
        from .store import load

        sc = scene(args.scene)
        side = check_geometry_options(args, sc.geometry, f"scene {sc.name}", "--scene")
        if model is not None:
            from bssrdf_ref.cli import check_model_side

            check_model_side(model, sc.geometry, side)  # before the reference is read
        ref = load(sc.name)
    if model is not None:
        from bssrdf_ref.cli import check_model_side

        check_model_side(model, ref.scene.geometry, side)
    if args.csv is not None:
        outcome = _compare_csv(args.csv, ref, args.run, side)
    else:
        outcome = _compare_model(args.model, ref, args.run, side)
    for _, write in outputs.values():
        write(args, outcome)
    return 0


def add_compare_output(subparsers, name: str, add_options, check, write) -> None:
    """Give ``bssrdf-ref compare`` one more output: ``add_options(parser)`` adds its options,
    ``check(args)`` refuses bad ones before any work, ``write(args, outcome)`` writes it from the
    :class:`CompareOutcome` once the comparison is printed."""
    p = subparsers.choices["compare"]
    add_options(p)
    outputs = dict(p.get_default("compare_outputs") or {})
    outputs[name] = (check, write)
    p.set_defaults(compare_outputs=outputs)


def add_commands(subparsers) -> None:
    """Add ``scenes`` and ``compare`` to the ``bssrdf-ref`` subparsers."""
    sp = subparsers.add_parser("scenes", help="list the scene catalogue and which references are stored",
                               description="One line per catalogue scene: name, regime, θi, medium, body (half-space, "
                                           "or slab T in the medium's length unit and τ = T σt' in mean free paths), "
                                           "target and whether its reference is stored.",
                               epilog=_EXAMPLES["scenes"])
    sp.add_argument("--geometry", choices=("all", "halfspace", "slab", "sphere"), default="all",
                    help="list only the scenes of this body (default all)")
    sp.set_defaults(func=run_scenes)

    sp = subparsers.add_parser(
        "compare", help="a model's or a CSV curve's errors against a scene's stored reference or your own run",
        description="Max and RMS relative error of a registered model, or of a profile curve from a CSV file,\n"
                    "on the bins of a scene's stored reference (--scene) or of a run traced with 'bssrdf-ref\n"
                    "trace' (--run): its bins, its standard errors, its heavy-tail flags. The file: header\n"
                    "x,y,rd[,rd_stderr] on line 1, as 'bssrdf-ref profile' writes it (point values); x strictly\n"
                    "increasing along each line of y. Its sidecar FILE.json ('profile --output FILE' writes\n"
                    "it), or a comment '# sigma_s=.. sigma_a=.. g=.. eta=.. theta_i=..', states the medium and\n"
                    "angle, checked against the scene or run. The curve is compared on the bins it reaches\n"
                    "across whole; the output lists those it leaves out. A 'profile mc' dump (bin averages,\n"
                    "its sidecar says over which bins) is compared bin to bin when its bins are the\n"
                    "reference's, and refused otherwise. On a sphere the bins are the great-circle strip's in\n"
                    "the signed arc length s (per unit area of the sphere), compared on |s| in [0.5, min(8, πR)]\n"
                    "mean free paths; a model's total only where it has one on a sphere. A bad file, a curve\n"
                    f"that reaches no compared bin or a mismatched run is one line and exit code {EXIT_BAD_INPUT}.",
        epilog=_EXAMPLES["compare"])
    sp.add_argument("model", metavar="MODEL", nargs="?", help="a registered model (see 'bssrdf-ref models')")
    sp.add_argument("--csv", metavar="FILE", help="a profile curve to compare instead of a model")
    sp.add_argument("--scene", metavar="NAME", help="a catalogue scene (see 'bssrdf-ref scenes')")
    sp.add_argument("--run", metavar="RUN.npz", help="a run of your own medium, stored by 'bssrdf-ref trace'")
    add_geometry_arguments(sp, side_help="the face compared: reflect (the top face, Rd) or transmit (a slab's bottom "
                                         "face, Tt; a model needs a transmittance) (default reflect)",
                           thickness_help="the slab's thickness T as a check: the scene or run says its geometry, and "
                                          "a T (or --eta-below) that contradicts it is refused",
                           sphere_help="the sphere's radius R as a check: the scene or run says its geometry, and an "
                                       "R that contradicts it (or a sphere beside a slab's options) is refused",
                           sphere=True)
    sp.set_defaults(func=run_compare)
