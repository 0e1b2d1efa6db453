"""The stored references' subcommands of ``bssrdf-ref`` (DESIGN §2: each package offers its own):
``scenes`` (the catalogue) and ``compare`` (a model's or a CSV curve's errors against a scene's
stored reference, or against a run the user traced, ``--run RUN.npz``).

:func:`add_commands` is this package's entry point in the group ``bssrdf_ref.commands``. A package
above this one adds outputs to ``compare`` through :func:`add_compare_output` (``reports`` adds
``--plot``). The heavy modules are imported inside the command functions.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from bssrdf_ref.cli import EXIT_BAD_INPUT
from bssrdf_ref.numtext import signed

__all__ = ["add_commands", "run_scenes", "run_compare", "add_compare_output", "CompareOutcome", "reference_of_run"]

_EXAMPLES = {
    "scenes": "example:\n  bssrdf-ref scenes",
    "compare": "examples:\n  bssrdf-ref compare directional-dipole --scene paper-sa0p01-t45-eta1\n"
               "  bssrdf-ref profile burley --sigma-s 1 --sigma-a 0.01 --x -16:16:641 --output burley.csv\n"
               "  bssrdf-ref compare --csv burley.csv --scene paper-sa0p01-t0-eta1\n"
               "  bssrdf-ref profile directional-dipole --sigma-s 1 --sigma-a 0.01 --theta-i 45 \\\n"
               "      --x -16.5:16.5:661 --y 0:0.25:9 > dd.csv      # lines across the 0.5-wide strip\n"
               "  bssrdf-ref compare --csv dd.csv --scene paper-sa0p01-t45-eta1\n"
               "  bssrdf-ref trace --sigma-s 2 --sigma-a 0.05 --g 0.8 --eta 1.4 --photons 1e6 --output run.npz\n"
               "  bssrdf-ref compare photon-beam-diffusion --run run.npz --plot pbd.png   # your own medium",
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


def run_scenes(args) -> int:
    """``bssrdf-ref scenes``: one line per catalogue scene, and whether its reference is stored."""
    from .catalogue import scenes
    from .store import stored

    have = set(stored())
    for sc in scenes().values():
        print(f"{sc.describe()}  {'stored' if sc.name in have else 'missing'}")
    return 0


def _print_metrics(c) -> None:
    lo, hi = c.x_range
    print(f"  bins used         {c.bins} (|x| in [{lo:g}, {hi:g}] mean free paths, reference rel. error < 5%)")
    if c.bins_left_out:
        where = ", ".join(f"[{a:g}, {b:g}]" for a, b in c.left_out_ranges)
        print(f"  left out          {c.bins_left_out} bin{'s' if c.bins_left_out > 1 else ''} that the curve does "
              f"not reach across whole: x in {where}")
    print(f"  max rel. error    {100 * c.max_rel_error:.2f}%")
    print(f"  RMS rel. error    {100 * c.rms_rel_error:.2f}%")


def _describe(ref) -> str:
    return ref.scene.describe().split(None, 1)[1].strip()


def _against(ref, run) -> str:
    if run is None:
        return f"on scene {ref.scene.name} ({_describe(ref)})"
    res = ref.result
    m = res.medium
    return (f"on run {run} (σs={m.sigma_s:g} σa={m.sigma_a:g} g={m.g:g} η={m.eta:g}, θi={res.theta_i:g}°, "
            f"{res.photons:,d} photons{', partial' if res.partial else ''}, {ref.plane_tally} bins "
            f"{ref.x_edges[0]:g}:{ref.x_edges[-1]:g}:{ref.x_edges.size - 1} x strip {ref.strip_width:g})")


def _require_bins(c, ref, run) -> None:
    if c.bins == 0:
        what = f"run {run}" if run is not None else f"scene {ref.scene.name}"
        raise ValueError(f"{'--run' if run is not None else '--scene'} {run or ref.scene.name}: no bin of {what} is "
                         "precise enough to compare (relative standard error < 5% with |x| in [0.5, 16] mean free "
                         "paths, not flagged heavy-tailed)")


def _compare_model(name: str, ref, run=None) -> CompareOutcome:
    from bssrdf_ref.models import get_model

    from .compare import compare_model, model_curve, reference_order

    model = get_model(name)
    curve = model_curve(model, ref)
    c = compare_model(model, ref, curve=curve)
    _require_bins(c, ref, run)
    total = "n/a" if c.total_rel_error is None else f"{signed(100 * c.total_rel_error, 2)}%"
    print(f"model {model.name} {_against(ref, run)}")
    _print_metrics(c)
    ref_total, ref_err = ref.result.total(reference_order(model))
    model_total = ref_total * (1.0 + c.total_rel_error)
    print(f"  total             {model_total:.5f} vs reference {ref_total:.5f} ± {ref_err:.5f} ({total})")
    print(f"  profile time      {1e3 * c.seconds:.3f} ms for {ref.x.size} points")
    e = ref.x_edges
    x_line = np.linspace(e[0], e[-1], 40 * (e.size - 1) + 1)
    sc = ref.scene
    return CompareOutcome(ref, model.name, model.label, True, curve, c, None, x_line,
                          np.asarray(model.rd(sc.medium, x_line, 0.0, sc.theta_i), dtype=float))


def _compare_csv(path: str, ref, run=None) -> CompareOutcome:
    from .curves import bin_values, compare_curve, read_curve_csv

    curve = read_curve_csv(path)
    c, z = compare_curve(curve, ref)
    _require_bins(c, ref, run)
    own = bin_values(curve, ref)
    lines = len(curve.ys)
    print(f"curve {path} ({curve.points} points on {lines} line{'s' if lines > 1 else ''} of y) {_against(ref, run)}")
    _print_metrics(c)
    if z is not None:
        zu = z[np.isfinite(z)]
        rms = float(np.sqrt(np.mean(zu**2))) if zu.size else float("nan")
        print(f"  RMS z-score       {rms:.2f} ((curve - reference) / both standard errors; about 1 when they agree)")
    what = "the run's" if run is not None else "the scene's"
    if curve.stated:
        print("  stated in file    " + " ".join(f"{k}={v:g}" for k, v in curve.stated.items())
              + f" (in {curve.stated_in}; {what})")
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
              f"(x bin x strip |y| <= {0.5 * ref.strip_width:g}), as for the models")
    if own is None and curve.rd_stderr is not None and not curve.stated_in:
        print("  note              taken as point values: nothing says these values with rd_stderr are bin averages "
              "(a 'profile mc' dump says so in its sidecar: dump it with --output FILE)")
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
                          binned=own is not None)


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
    sc = Scene(name=f"run {Path(path).name}", regime=regime_of(res.medium, res.theta_i), medium=res.medium,
               theta_i=res.theta_i, photons=res.photons, seed=res.seed, note=f"the run {path}")
    return Reference(sc, res)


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
    if args.model is not None:
        from bssrdf_ref.models import get_model

        get_model(args.model)  # an unknown model is bad input, before any file is read
    if args.run is not None:
        ref = reference_of_run(args.run)
    else:
        from .catalogue import scene
        from .store import load

        ref = load(scene(args.scene).name)
    if args.csv is not None:
        outcome = _compare_csv(args.csv, ref, args.run)
    else:
        outcome = _compare_model(args.model, ref, args.run)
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
                               epilog=_EXAMPLES["scenes"])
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
                    "reference's, and refused otherwise. A bad file, a curve that reaches no compared bin or\n"
                    f"a mismatched run is one line and exit code {EXIT_BAD_INPUT}.",
        epilog=_EXAMPLES["compare"])
    sp.add_argument("model", metavar="MODEL", nargs="?", help="a registered model (see 'bssrdf-ref models')")
    sp.add_argument("--csv", metavar="FILE", help="a profile curve to compare instead of a model")
    sp.add_argument("--scene", metavar="NAME", help="a catalogue scene (see 'bssrdf-ref scenes')")
    sp.add_argument("--run", metavar="RUN.npz", help="a run of your own medium, stored by 'bssrdf-ref trace'")
    sp.set_defaults(func=run_compare)
