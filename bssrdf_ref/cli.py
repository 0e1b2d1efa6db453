"""The ``bssrdf-ref`` command line (DESIGN §2-3, "CLI"): the pieces every package's subcommands
share, the model subcommands, and the entry point that assembles them all.

Assembly: :func:`build_parser` adds this package's subcommands (``models``, ``profile``,
``total``), then calls every entry point of the group :data:`COMMANDS_GROUP`
(``bssrdf_ref.commands``), sorted by name, with the subparsers action; each adds its own
package's subcommands (``bssrdf_ref``: ``render``, :mod:`bssrdf_ref.render.cli`; ``montecarlo``:
``trace``, ``profile mc`` and ``render mc``; ``profiles``: ``scenes``, ``compare``; ``reports``:
``report``, ``advise``). This module imports none of them, so imports run one way, from the
models up to the command line. A provider imports only what registering its options needs; its
handlers import the rest (numba, scipy.stats, colour, matplotlib, dask) when they run. A new
subcommand is one entry point in ``pyproject.toml``::

    [project.entry-points."bssrdf_ref.commands"]
    montecarlo = "montecarlo.cli:add_commands"     # a function add_commands(subparsers)

A provider that fails to load or to add its subcommands is left out with one warning line.

Bad input prints one line on stderr naming the parameter and its allowed range and exits with
code 2; Ctrl-C exits with code 130.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import sys
import tempfile
import warnings
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from .geometry import HalfSpace, Slab, Sphere
from .medium import Medium
from .plugins import group_entry_points, package_of
from .validation import require_finite

__all__ = ["main", "build_parser", "Parser", "parse_range", "parse_names", "add_medium_arguments",
           "medium_from_args", "add_geometry_arguments", "geometry_from_args", "side_from_args", "check_model_side",
           "models_with_side", "geometry_words", "warnings_once",
           "format_profile", "write_output", "write_csv_output", "check_csv_output",
           "profile_comment", "add_model_commands", "add_profile_source",
           "allow_negative_ranges", "parse_count", "check_writable", "plural", "COMMANDS_GROUP", "EXIT_BAD_INPUT",
           "EXIT_INTERRUPTED"]

COMMANDS_GROUP = "bssrdf_ref.commands"
EXIT_BAD_INPUT = 2
EXIT_INTERRUPTED = 130

#: an argument that starts like a negative number (-16:16:321, -0.5, -.5, -1e-3) is a value, not an option
_NEGATIVE_VALUE = re.compile(r"^-\.?\d")
#: the model-side options of ``profile``, which a profile source (``profile mc``) takes from its own input
_MODEL_ONLY = ("sigma_s", "sigma_a", "g", "eta", "material", "channel", "theta_i", "y", "thickness", "eta_below")


class BadInput(Exception):
    """A command-line error; ``main`` prints it as one line and exits with code 2."""


def allow_negative_ranges(parser: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """Make ``parser`` take option values such as ``-16:16:321`` or ``-0.5`` as typed."""
    parser._negative_number_matcher = _NEGATIVE_VALUE  # argparse's own hook for negative-number-like values
    return parser


class Parser(argparse.ArgumentParser):
    """An ArgumentParser whose errors are one line and exit code 2, and whose option values may
    start with ``-`` followed by a digit (``--x -16:16:321``)."""

    def __init__(self, *args, **kwargs):
        kwargs.setdefault("formatter_class", argparse.RawDescriptionHelpFormatter)
        super().__init__(*args, **kwargs)
        allow_negative_ranges(self)

    def error(self, message):
        raise BadInput(f"{self.prog}: {message}")


# ---- shared option parsing -------------------------------------------------------------------
def parse_range(text: str, name: str = "x") -> np.ndarray:
    """Parse ``START:STOP:N`` into N points from START to STOP, both ends included."""
    parts = str(text).split(":")
    if len(parts) != 3:
        raise ValueError(f"{name} must be START:STOP:N (N >= 1 points, both ends included); got {text!r}")
    try:
        start, stop = float(parts[0]), float(parts[1])
        n = int(parts[2])
    except ValueError:
        raise ValueError(f"{name} must be START:STOP:N with numbers START, STOP and an integer N; got {text!r}") from None
    if not (np.isfinite(start) and np.isfinite(stop)):
        raise ValueError(f"{name} START and STOP must be finite; got {text!r}")
    if not 1 <= n <= 10_000_000:
        raise ValueError(f"{name} N must be in [1, 10000000]; got {n}")
    if n == 1 and start != stop:
        raise ValueError(f"{name} with N = 1 needs START == STOP; got {text!r}")
    return np.linspace(start, stop, n)


def parse_count(text: str) -> int:
    """An argparse ``type`` for a count: an integer as typed, also in the forms ``1e6``,
    ``1_000_000`` or ``2.5e5`` (any whole number); a fraction or a non-number is refused."""
    s = str(text).strip().replace("_", "")
    try:
        return int(s)
    except ValueError:
        pass
    try:
        v = float(s)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a whole number such as 1000000 or 1e6; got {text!r}") from None
    if not (np.isfinite(v) and v == int(v)):
        raise argparse.ArgumentTypeError(f"must be a whole number such as 1000000 or 1e6; got {text!r}")
    return int(v)


def plural(n: int, word: str, many: str | None = None) -> str:
    """``1 thread``, ``2 threads``."""
    return f"{n} {word if n == 1 else (many or word + 's')}"


def check_writable(path, option: str = "--output") -> Path:
    """``path`` as a Path once a file can be written there (its folder is made if missing):
    ``ValueError`` naming ``option`` otherwise, so that a run is refused before it starts rather
    than lost when it ends."""
    p = Path(path)
    if not str(path).strip():
        raise ValueError(f"{option} must name a file")
    if p.is_dir():
        raise ValueError(f"{option} {path}: is a directory; give a file name")
    try:
        p.parent.mkdir(parents=True, exist_ok=True)
        fd, probe = tempfile.mkstemp(prefix=f".{p.name}.", suffix=".probe", dir=p.parent)
        os.close(fd)
        os.unlink(probe)
        if p.exists() and not os.access(p, os.W_OK):
            raise PermissionError(f"[Errno 13] Permission denied: '{p}'")
    except OSError as exc:
        why = exc.strerror or str(exc)
        raise ValueError(f"{option} {path}: cannot be written there ({why}); nothing was run") from None
    return p


def _parse_values(text: str, name: str) -> np.ndarray:
    """One number, or START:STOP:N (:func:`parse_range`)."""
    if ":" in str(text):
        return parse_range(text, name)
    return np.array([require_finite(name, text, "a number or START:STOP:N")])


def parse_names(items, name: str) -> list[str] | None:
    """Comma-separated or repeated names (``--models a,b --models c``) as one list, or None when
    none are given; ``ValueError`` naming ``name`` for an empty entry."""
    if not items:
        return None
    out = [n.strip() for item in items for n in str(item).split(",")]
    if any(not n for n in out):
        raise ValueError(f"{name} must be names separated by commas, e.g. {name} a,b; got {','.join(items)!r}")
    return list(dict.fromkeys(out))


def add_medium_arguments(p) -> None:
    """The medium options shared by every subcommand that takes a medium."""
    g = p.add_argument_group("medium (either coefficients or a tabulated material)")
    g.add_argument("--sigma-s", type=float, metavar="S", help="scattering coefficient, >= 0 (1/length)")
    g.add_argument("--sigma-a", type=float, metavar="A", help="absorption coefficient, >= 0 (1/length)")
    g.add_argument("--g", type=float, metavar="G", help="Henyey-Greenstein g, -1 < g < 1 (default 0)")
    g.add_argument("--eta", type=float, metavar="E", help="relative index n_medium/n_outside, > 0 (default 1)")
    g.add_argument("--material", metavar="NAME", help="a tabulated material (Jensen 2001, Narasimhan 2006)")
    g.add_argument("--channel", choices=("r", "g", "b"), help="RGB channel of --material")


def medium_from_args(args) -> Medium:
    """Build the Medium from parsed medium options; ValueError on a bad or mixed combination."""
    coeffs = [args.sigma_s, args.sigma_a]
    if args.material is not None:
        if any(v is not None for v in (args.sigma_s, args.sigma_a, args.g, args.eta)):
            raise ValueError("--material cannot be combined with --sigma-s/--sigma-a/--g/--eta")
        if args.channel is None:
            raise ValueError("--channel must be given with --material (one of r, g, b)")
        return Medium.from_material(args.material, args.channel)
    if args.channel is not None:
        raise ValueError("--channel needs --material")
    if any(v is None for v in coeffs):
        raise ValueError("the medium needs --sigma-s and --sigma-a (>= 0, not both 0), or --material NAME --channel r|g|b")
    return Medium(sigma_s=args.sigma_s, sigma_a=args.sigma_a,
                  g=0.0 if args.g is None else args.g, eta=1.0 if args.eta is None else args.eta)


def _finite_positive(what: str):
    """An argparse ``type``: a finite number > 0 (``what`` says what it is), refused at parse time."""

    def parse(text: str) -> float:
        try:
            v = float(text)
        except ValueError:
            v = float("nan")
        if not (np.isfinite(v) and v > 0):
            raise argparse.ArgumentTypeError(f"must be {what}, finite and > 0; got {text!r}")
        return v

    return parse


def add_geometry_arguments(p, sides=("reflect", "transmit"), default_side: str = "reflect",
                           side_help: str = "", thickness_help: str = "", sphere: bool = False,
                           sphere_help: str = "") -> None:
    """The geometry options (:mod:`bssrdf_ref.geometry`): ``--thickness T`` makes the body a slab
    -T < z < 0 (default the half-space), ``--eta-below E`` the index across its bottom face, with
    ``sphere`` ``--sphere R`` a sphere of radius R centred at (0, 0, -R), and (when ``sides``)
    ``--side``, the face a quantity is on, among ``sides`` (default None, read by
    :func:`side_from_args` as ``default_side``; ``sphere_help`` replaces the help of ``--sphere``). A
    thickness, radius or index that is not finite and > 0 is refused as the options are parsed."""
    g = p.add_argument_group("geometry (default the half-space z < 0)")
    if sphere:
        g.add_argument("--sphere", type=_finite_positive("a radius in the medium's length unit (the reciprocal unit "
                                                         "of σ)"), metavar="R",
                       help=sphere_help or "a sphere of radius R > 0 in the medium's length unit, centred at (0, 0, "
                                           "-R) so that the beam enters at the origin, instead of the half-space "
                                           "(tallies in its surface chart: the great-circle strip against the arc "
                                           "length, annuli in arc length, the map)")
    g.add_argument("--thickness", type=_finite_positive("a length in the medium's unit (the reciprocal unit of σ)"),
                   metavar="T", help=thickness_help or "a slab -T < z < 0 of thickness T > 0 in the medium's length "
                                                       "unit (the reciprocal unit of σ: τ = T σt' mean free paths) "
                                                       "instead of the half-space")
    g.add_argument("--eta-below", type=_finite_positive("a relative index n_medium/n_below"), metavar="E",
                   help="with --thickness: relative index n_medium/n_below across the slab's bottom face, > 0 "
                        "(default the --eta of the top face)")
    if sides:
        g.add_argument("--side", choices=sides, default=None,
                       help=side_help or f"the face: reflect (the top, Rd) or transmit (a slab's bottom face under "
                                         f"the entry point, Tt) (default {default_side})")


def geometry_from_args(args):
    """The :class:`~bssrdf_ref.geometry.HalfSpace`, :class:`~bssrdf_ref.geometry.Slab` or
    :class:`~bssrdf_ref.geometry.Sphere` of ``--thickness``, ``--eta-below`` and ``--sphere``;
    ``ValueError`` for ``--eta-below`` without a slab, or a sphere with a slab's options."""
    thickness, below = getattr(args, "thickness", None), getattr(args, "eta_below", None)
    radius = getattr(args, "sphere", None)
    if radius is not None:
        if thickness is not None or below is not None:
            raise ValueError(f"--sphere {radius:g} goes without --thickness and --eta-below (a sphere is not a slab)")
        return Sphere(radius)
    if thickness is None:
        if below is not None:
            raise ValueError("--eta-below needs --thickness T (it is the index below a slab's bottom face)")
        return HalfSpace()
    return Slab(thickness, eta_below=below)


def side_from_args(args, geometry, default: str = "reflect") -> str:
    """``--side`` (``default`` when not given), checked against ``geometry``: ``ValueError`` for a
    side the half-space lacks."""
    side = getattr(args, "side", None) or default
    if side not in geometry.sides:
        raise ValueError(f"--side {side} needs a slab (--thickness T): the half-space has one face, reflect")
    return side


@contextmanager
def warnings_once(said=frozenset()):
    """Show each distinct warning of the block once, after it, except those whose text (after the
    model's name, ``name: text``) is in ``said``: the output says them in a line of its own."""
    with warnings.catch_warnings(record=True) as seen:
        warnings.simplefilter("default")  # once per place ("always" would cost a timed loop milliseconds)
        yield
    shown = set()
    for w in seen:
        text = str(w.message)
        if text in shown or text.split(": ", 1)[-1] in said:
            continue
        shown.add(text)
        warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)


def models_with_side(geometry, side: str) -> list[str]:
    """The registered models that give the exitance on ``side`` of ``geometry`` (from their cards:
    no model module is imported)."""
    from .models import model_names
    from .models.cards import model_card

    return [n for n in model_names() if side == "reflect" or geometry.kind in model_card(n).geometries]


def check_model_side(model, geometry, side: str, option: str = "--side") -> None:
    """``ValueError`` naming the models that have ``side`` when ``model`` lacks it on ``geometry``."""
    if model.supports(geometry, side):
        return
    have = models_with_side(geometry, side)
    raise ValueError(f"{option} {side}: model {model.name} has no transmittance (it is derived for the "
                     f"{' and the '.join(model.geometries)}; on a {geometry.describe()} it gives its half-space "
                     f"reflectance only); the models with a transmittance: {', '.join(have) or 'none'}")


def geometry_words(geometry, side: str) -> str:
    """The ``key=value`` words of a slab and a side on a CSV's ``#`` line (``compare --csv`` reads
    them back); none for the half-space, whose lines are as they were before slabs."""
    if geometry.kind == "halfspace":
        return ""
    if geometry.kind == "sphere":
        return f" side={side} radius={float(geometry.radius)!r}"
    below = "" if geometry.eta_below is None else f" eta_below={float(geometry.eta_below)!r}"
    return f" side={side} thickness={float(geometry.thickness)!r}{below}"


def write_output(text: str, output: str | None, out=None) -> None:
    """Write ``text`` to the file ``output``, or to ``out`` (default stdout) when it is None."""
    if output is None:
        (sys.stdout if out is None else out).write(text)
        return
    try:
        with open(output, "w", encoding="utf-8") as fh:
            fh.write(text)
    except OSError as exc:
        raise ValueError(f"--output {output}: cannot be written ({exc.strerror or exc})") from None


def check_csv_output(args) -> None:
    """Refuse, before any work, a ``--comments`` that is not for CSV and an ``--output`` (with its
    CSV's sidecar, :func:`bssrdf_ref.sidecar.sidecar_path`) that cannot be written there."""
    from .sidecar import sidecar_path

    fmt = getattr(args, "format", None) or "csv"
    if getattr(args, "comments", False) and fmt != "csv":
        raise ValueError(f"--comments is for --format csv (a --format {fmt} dump holds what its numbers are)")
    output = getattr(args, "output", None)
    if output is not None:
        check_writable(output)
        if fmt == "csv":
            check_writable(sidecar_path(output), "--output")


def profile_comment(source: str, what: str, medium: Medium, theta_i: float, geometry=None,
                    side: str = "reflect") -> str:
    """The ``#`` line that ``--comments`` puts before a profile CSV's header: ``source`` (``profile
    MODEL``), what the values are, and the medium and angle as ``key=value`` words, on a slab also
    the side and the thickness (:func:`geometry_words`), which ``compare --csv`` reads back."""
    m = medium
    return (f"# {source}: {what}; sigma_s={float(m.sigma_s)!r} sigma_a={float(m.sigma_a)!r} g={float(m.g)!r} "
            f"eta={float(m.eta)!r} theta_i={float(theta_i)!r}" + geometry_words(geometry or HalfSpace(), side))


def write_csv_output(text: str, output: str | None, provenance: dict, comment: str | None = None, out=None) -> None:
    """Write the CSV ``text`` (header on line 1) to ``output`` with its JSON sidecar
    (``output + ".json"``, holding ``provenance``: :func:`bssrdf_ref.sidecar.write_csv`), or to
    ``out`` (default stdout) without one when ``output`` is None. ``comment`` (``--comments``)
    goes on a line of its own before the header, in the file and on stdout alike."""
    from .sidecar import write_csv

    if comment is not None:
        text = comment + "\n" + text
    if output is None:
        (sys.stdout if out is None else out).write(text)
        return
    try:
        write_csv(output, text, provenance)
    except OSError as exc:
        raise ValueError(f"--output {output}: cannot be written ({exc.strerror or exc})") from None


def format_profile(fmt: str, model: str, medium: Medium, theta_i: float, x, y, rd, rd_stderr=None, geometry=None,
                   side: str = "reflect") -> str:
    """CSV (header ``x,y,rd[,rd_stderr]`` on line 1) or JSON text of one profile; ``rd`` is the
    exitance on ``side`` of ``geometry`` (on a slab the JSON says which: ``geometry``, ``side``)."""
    x, y, rd = (np.asarray(a, dtype=float) for a in np.broadcast_arrays(x, y, rd))
    cols = {"x": x, "y": y, "rd": rd}
    if rd_stderr is not None:
        cols["rd_stderr"] = np.broadcast_to(np.asarray(rd_stderr, dtype=float), x.shape)
    if fmt == "json":
        doc = {"model": model, "medium": medium.as_dict(), "theta_i": theta_i}
        if geometry is not None and geometry.kind != "halfspace":
            doc.update({"geometry": geometry.to_dict(), "side": side})
        doc.update({k: [float(v) for v in a] for k, a in cols.items()})
        return json.dumps(doc, indent=1) + "\n"
    lines = [",".join(cols)]
    lines += [",".join(repr(float(a[i])) for a in cols.values()) for i in range(x.size)]
    return "\n".join(lines) + "\n"


# ---- the model subcommands -------------------------------------------------------------------
def _cmd_models(args) -> int:
    from .models import is_plugin, model_names
    from .models.cards import model_card

    for name in model_names():
        m = model_card(name)
        kind = "directional" if m.directional else "radial"
        total = "closed-form total" if m.has_total else "no closed-form total"
        where = "+".join(m.geometries)
        print(f"{name:24s} {kind:11s} orders={m.orders:8s} {where:14s} {total:22s} {m.reference}"
              + ("  [plug-in]" if is_plugin(name) else ""))
    return 0


def _cmd_profile(args) -> int:
    sources = getattr(args, "profile_sources", None) or {}
    if args.model in sources:
        run, _ = sources[args.model]
        given = [d for d in _MODEL_ONLY if getattr(args, d, None) is not None]
        if given:
            raise ValueError(f"--{given[0].replace('_', '-')} is not for 'profile {args.model}' (it reads the medium, "
                             "angle and geometry from its input)")
        return run(args)
    for name, (_, dests) in sources.items():
        given = [d for d in dests if getattr(args, d, None) is not None]
        if given:
            raise ValueError(f"--{given[0].replace('_', '-')} is only for 'profile {name}'")
    from .models import get_model

    geometry = geometry_from_args(args)
    side = side_from_args(args, geometry)
    model = get_model(args.model)
    check_model_side(model, geometry, side)
    medium = medium_from_args(args)
    check_csv_output(args)
    theta_i = 0.0 if args.theta_i is None else args.theta_i
    if args.x is not None:
        x = parse_range(args.x, "x")
    elif geometry.kind == "sphere" and geometry.arc_max < 16.0:  # the chart ends at the antipode
        x = np.linspace(-geometry.arc_max, geometry.arc_max, 2 * int(geometry.arc_max / 0.1) + 1)
    else:
        x = np.linspace(-16.0, 16.0, 321)
    y = _parse_values("0" if args.y is None else args.y, "y")
    x, y = (a.ravel() for a in np.meshgrid(x, y))  # one line of x per y
    if geometry.kind == "halfspace":
        rd = model.rd(medium, x, y, theta_i)
    else:
        rd = model.exitance(medium, x, y, theta_i, geometry, side)
    text = format_profile(args.format, model.name, medium, theta_i, x, y, rd, geometry=geometry, side=side)
    if args.format != "csv":
        write_output(text, args.output)
        return 0
    provenance = {"command": f"profile {model.name}", "model": model.name, "values": "point values",
                  "medium": medium.as_dict(), "theta_i": float(theta_i)}
    if geometry.kind != "halfspace":
        provenance.update({"geometry": geometry.to_dict(), "side": side})
    comment = (profile_comment(f"profile {model.name}", "point values", medium, theta_i, geometry, side)
               if args.comments else None)
    write_csv_output(text, args.output, provenance, comment)
    return 0


def _cmd_total(args) -> int:
    from .integrate import plane_integral
    from .models import get_model

    geometry = geometry_from_args(args)
    side = side_from_args(args, geometry)
    model = get_model(args.model)
    check_model_side(model, geometry, side)
    medium = medium_from_args(args)
    if geometry.kind == "halfspace":
        if model.has_total:
            value, how = model.total(medium, args.theta_i), "model-total"
        else:
            value, how = plane_integral(model, medium, args.theta_i), "plane-integral"
        print(f"{value:.10g} {how}")
        return 0
    said = set() if model.derived_for(geometry) else set(model.geometry_issues(geometry, medium))
    with warnings_once(said):  # the line below says that a half-space model ignores the thickness
        if model.has_total_on(geometry):
            value, how = model.total_on(medium, args.theta_i, geometry, side), "model-total"
        else:
            value, how = plane_integral(model, medium, args.theta_i, geometry=geometry, side=side), "plane-integral"
    quantity = "total diffuse reflectance R" if side == "reflect" else "total diffuse transmittance T"
    if model.derived_for(geometry):
        what = f"{quantity} of the {geometry.describe()}"
    else:
        what = (f"its half-space {quantity}: model {model.name} is derived for the half-space and ignores the "
                "slab's thickness")
    print(f"{value:.10g} {how} ({side}: {what})")
    return 0


_EXAMPLES = {
    "models": "example:\n  bssrdf-ref models",
    "profile": "examples:\n  bssrdf-ref profile standard-dipole --sigma-s 1 --sigma-a 0.01 --x -16:16:321\n"
               "  bssrdf-ref profile directional-dipole --material marble --channel r --theta-i 45 --format json\n"
               "  bssrdf-ref profile better-dipole --sigma-s 1 --sigma-a 0.01 --output c.csv  # + c.csv.json\n"
               "  bssrdf-ref profile multipole --sigma-s 0.9 --sigma-a 0.1 --thickness 2 --side transmit --x -8:8:161\n"
               "  bssrdf-ref profile mc --run run.npz --x -16:16:65 --order single\n"
               "  bssrdf-ref profile mc --run slab.npz --side transmit --output t.csv   # a slab run's bottom face",
    "total": "examples:\n  bssrdf-ref total better-dipole --sigma-s 1 --sigma-a 0.01 --eta 1.3\n"
             "  bssrdf-ref total multipole --sigma-s 0.9 --sigma-a 0.1 --eta 1.3 --thickness 2 --side transmit",
}


class _RecordingGroup:
    """An argument group that remembers the ``dest`` of every option added to it."""

    def __init__(self, group):
        self._group = group
        self.dests: list[str] = []

    def add_argument(self, *args, **kwargs):
        action = self._group.add_argument(*args, **kwargs)
        self.dests.append(action.dest)
        return action


def add_profile_source(subparsers, name: str, help: str, add_options, run) -> None:
    """Make ``bssrdf-ref profile NAME`` call ``run(args)`` instead of evaluating a model.

    ``add_options(group)`` adds the source's own options (defaults None) to a group of the
    ``profile`` parser; they are an error with any other MODEL. The source shares ``--x``,
    ``--format`` and ``--output`` with the models and reads the medium and θi from its input, so
    the medium options, ``--theta-i`` and ``--y`` are an error with it.
    """
    p = subparsers.choices["profile"]
    group = _RecordingGroup(p.add_argument_group(f"profile {name}: {help}"))
    add_options(group)
    sources = dict(p.get_default("profile_sources") or {})
    sources[name] = (run, group.dests)
    p.set_defaults(profile_sources=sources)


def add_model_commands(subparsers) -> None:
    """Add ``models``, ``profile`` and ``total`` to ``subparsers``."""
    sp = subparsers.add_parser("models", help="list the registered models (built-in and plug-in)",
                               epilog=_EXAMPLES["models"])
    sp.set_defaults(func=_cmd_models)

    sp = subparsers.add_parser("profile", help="dump one model's Rd(x, y) along x (or a slab's Tt(x, y))",
                               epilog=_EXAMPLES["profile"])
    sp.add_argument("model", metavar="MODEL", help="a registered model name (see 'bssrdf-ref models'), or 'mc'")
    add_medium_arguments(sp)
    sp.add_argument("--theta-i", type=float, default=None, metavar="DEG",
                    help="incidence angle in [0, 90) degrees (default 0)")
    add_geometry_arguments(sp, side_help="the face: reflect (the top face, Rd; every model) or transmit (a slab's "
                                         "bottom face, Tt(x, y) under the entry point; 'profile mc' dumps a slab "
                                         "run's bottom face) (default reflect)", sphere=True)
    sp.add_argument("--x", metavar="START:STOP:N", help="points along x, both ends included (default -16:16:321)")
    sp.add_argument("--y", default=None, metavar="Y",
                    help="the y of every point (default 0), or START:STOP:N for one line of --x per y")
    sp.add_argument("--format", choices=("csv", "json"), default="csv",
                    help="csv (the header on line 1) or json (default csv)")
    sp.add_argument("--output", metavar="FILE",
                    help="write here instead of stdout; a CSV gets a sidecar FILE.json saying what its numbers are "
                         "(the medium, the angle; for 'mc' the bins they average over and the run)")
    sp.add_argument("--comments", action="store_true",
                    help="put that provenance on a '#' line before the CSV's header as well (for readers told to "
                         "skip comments, such as pandas' read_csv(comment='#'))")
    sp.set_defaults(func=_cmd_profile)

    sp = subparsers.add_parser("total", help="total diffuse reflectance of a model (or a slab's transmittance)",
                               epilog=_EXAMPLES["total"])
    sp.add_argument("model", metavar="MODEL", help="a registered model name (see 'bssrdf-ref models')")
    add_medium_arguments(sp)
    sp.add_argument("--theta-i", type=float, default=0.0, metavar="DEG", help="incidence angle in [0, 90) degrees")
    add_geometry_arguments(sp, side_help="the face: reflect (the total diffuse reflectance R) or transmit (a slab's "
                                         "total diffuse transmittance T, the unscattered beam not included) "
                                         "(default reflect)")
    sp.set_defaults(func=_cmd_total)


# ---- assembly and entry point ------------------------------------------------------------------
def build_parser() -> argparse.ArgumentParser:
    """The full ``bssrdf-ref`` parser: the model subcommands, then those of every entry point of
    :data:`COMMANDS_GROUP`, sorted by name."""
    p = Parser(prog="bssrdf-ref", description="Analytic BSSRDF models and a photon-traced half-space reference.",
               epilog=_EXAMPLES["profile"])
    sub = p.add_subparsers(dest="command", required=True, parser_class=Parser, metavar="COMMAND")
    add_model_commands(sub)
    for ep in group_entry_points(COMMANDS_GROUP):
        try:
            ep.load()(sub)
        except Exception as exc:  # a broken provider must not take the other subcommands down
            warnings.warn(f"subcommands {ep.name!r} of package {package_of(ep)} could not be added "
                          f"({type(exc).__name__}: {exc}); left out", stacklevel=2)
    return p


def _one_line_warning(message, category, filename, lineno, file=None, line=None):
    text = str(message).strip().splitlines()
    print(f"bssrdf-ref: warning: {text[0] if text else category.__name__}", file=sys.stderr)


def main(argv: list[str] | None = None) -> int:
    """Entry point of the console script; returns the exit code."""
    argv = list(sys.argv[1:] if argv is None else argv)
    with warnings.catch_warnings():
        warnings.showwarning = _one_line_warning
        try:
            args = build_parser().parse_args(argv)
            return int(args.func(args) or 0)
        except (BadInput, ValueError) as exc:
            msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
            print(f"bssrdf-ref: error: {msg}", file=sys.stderr)
            return EXIT_BAD_INPUT
        except KeyboardInterrupt:
            print("bssrdf-ref: interrupted", file=sys.stderr)
            return EXIT_INTERRUPTED
        except BrokenPipeError:  # the reader went away (`bssrdf-ref scenes | head -2`): stop quietly
            _quiet_stdout()
            return 0


def _quiet_stdout() -> None:
    """Point stdout at /dev/null so that the interpreter's final flush finds no closed pipe."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        os.close(devnull)
    except (OSError, ValueError, AttributeError):  # stdout is not a file (a test's capture)
        pass


if __name__ == "__main__":  # python -m bssrdf_ref.cli: run the importable module's main, the one the
    from bssrdf_ref.cli import main as _main  # subcommand providers import their pieces from

    sys.exit(_main())
