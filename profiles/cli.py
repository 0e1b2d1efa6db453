"""The stored references' subcommands of ``bssrdf-ref`` (DESIGN §2: each package offers its own):
``scenes`` (the catalogue) and ``compare`` (a model's or a CSV curve's errors against a scene).

:func:`add_commands` is this package's entry point in the group ``bssrdf_ref.commands``.
"""

from __future__ import annotations

import numpy as np

from bssrdf_ref.cli import EXIT_BAD_INPUT
from bssrdf_ref.numtext import signed

# the catalogue, the store and the comparisons (the tracer's tallies, scipy) are imported by the
# handlers, so that registering these subcommands costs nothing

__all__ = ["add_commands", "run_scenes", "run_compare"]

_EXAMPLES = {
    "scenes": "example:\n  bssrdf-ref scenes",
    "compare": "examples:\n  bssrdf-ref compare directional-dipole --scene paper-sa0p01-t45-eta1\n"
               "  bssrdf-ref profile burley --sigma-s 1 --sigma-a 0.01 --x -16.5:16.5:331 > burley.csv\n"
               "  bssrdf-ref compare --csv burley.csv --scene paper-sa0p01-t0-eta1\n"
               "  bssrdf-ref profile directional-dipole --sigma-s 1 --sigma-a 0.01 --theta-i 45 \\\n"
               "      --x -16.5:16.5:661 --y 0:0.25:9 > dd.csv      # lines across the 0.5-wide strip\n"
               "  bssrdf-ref compare --csv dd.csv --scene paper-sa0p01-t45-eta1",
}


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
    print(f"  max rel. error    {100 * c.max_rel_error:.2f}%")
    print(f"  RMS rel. error    {100 * c.rms_rel_error:.2f}%")


def _describe(ref) -> str:
    return ref.scene.describe().split(None, 1)[1].strip()


def _compare_model(name: str, ref) -> int:
    from bssrdf_ref.models import get_model

    from .compare import compare_model, reference_order

    model = get_model(name)
    c = compare_model(model, ref)
    total = "n/a" if c.total_rel_error is None else f"{signed(100 * c.total_rel_error, 2)}%"
    print(f"model {model.name} on scene {ref.scene.name} ({_describe(ref)})")
    _print_metrics(c)
    ref_total, ref_err = ref.result.total(reference_order(model))
    model_total = ref_total * (1.0 + c.total_rel_error)
    print(f"  total             {model_total:.5f} vs reference {ref_total:.5f} ± {ref_err:.5f} ({total})")
    print(f"  profile time      {1e3 * c.seconds:.3f} ms for {ref.x.size} points")
    return 0


def _compare_csv(path: str, ref) -> int:
    from .curves import compare_curve, read_curve_csv

    curve = read_curve_csv(path)
    c, z = compare_curve(curve, ref)
    lines = len(curve.ys)
    print(f"curve {path} ({curve.points} points on {lines} line{'s' if lines > 1 else ''} of y) on scene "
          f"{ref.scene.name} ({_describe(ref)})")
    _print_metrics(c)
    if z is not None:
        zu = z[np.isfinite(z)]
        rms = float(np.sqrt(np.mean(zu**2))) if zu.size else float("nan")
        print(f"  RMS z-score       {rms:.2f} ((curve - reference) / both standard errors; about 1 when they agree)")
    if curve.stated:
        print("  stated in file    " + " ".join(f"{k}={v:g}" for k, v in curve.stated.items()) + " (the scene's)")
    else:
        print("  stated in file    nothing (a '# sigma_s=.. sigma_a=.. g=.. eta=.. theta_i=..' comment line would be "
              "checked against the scene)")
    print("  bin averages      Akima interpolation in log Rd along each line (PCHIP in Rd where a value <= 0), "
          "averaged by the adaptive cubature of the models (to 1e-3 or 0.2 of the reference's standard error) "
          f"(x bin x strip |y| <= {0.5 * ref.strip_width:g}), as for the models")
    if lines == 1 and ref.scene.theta_i > 0:
        print(f"  note              one line at y = 0: across the strip the curve is taken as radially symmetric, "
              f"exact for a radial model; a directional curve needs lines up to |y| = {0.5 * ref.strip_width:g} "
              f"(--y 0:{0.5 * ref.strip_width:g}:9)")
    return 0


def run_compare(args) -> int:
    """``bssrdf-ref compare``: a model's (or a CSV curve's) errors against a scene's stored reference."""
    if (args.model is None) == (args.csv is None):
        raise ValueError("compare needs either MODEL or --csv FILE (not both)")
    from .catalogue import scene
    from .store import load

    sc = scene(args.scene)
    ref = load(sc.name)
    if args.csv is not None:
        return _compare_csv(args.csv, ref)
    return _compare_model(args.model, ref)


def add_commands(subparsers) -> None:
    """Add ``scenes`` and ``compare`` to the ``bssrdf-ref`` subparsers."""
    sp = subparsers.add_parser("scenes", help="list the scene catalogue and which references are stored",
                               epilog=_EXAMPLES["scenes"])
    sp.set_defaults(func=run_scenes)

    sp = subparsers.add_parser(
        "compare", help="a model's or a CSV curve's errors against a scene's stored reference",
        description="Max and RMS relative error of a registered model, or of a profile curve from a CSV file,\n"
                    "on the bins of the scene's stored reference. The file: header x,y,rd[,rd_stderr], as\n"
                    "'bssrdf-ref profile' writes it; x strictly increasing along each line of y; a comment\n"
                    "'# sigma_s=.. sigma_a=.. g=.. eta=.. theta_i=..' is checked against the scene. A bad\n"
                    f"file is one line and exit code {EXIT_BAD_INPUT}.",
        epilog=_EXAMPLES["compare"])
    sp.add_argument("model", metavar="MODEL", nargs="?", help="a registered model (see 'bssrdf-ref models')")
    sp.add_argument("--csv", metavar="FILE", help="a profile curve to compare instead of a model")
    sp.add_argument("--scene", required=True, metavar="NAME", help="a catalogue scene (see 'bssrdf-ref scenes')")
    sp.set_defaults(func=run_compare)
