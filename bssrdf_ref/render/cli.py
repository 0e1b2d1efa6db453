"""``bssrdf-ref render``: the exitance image of the half-space under a lit disk (issue 9).

A model is rendered by the slides' estimator or by quadrature (:mod:`bssrdf_ref.render`); another
package adds its own image source through :func:`add_render_source`, as the tracer adds ``mc``
(:mod:`montecarlo.disk_source`, the pencil beam's 2D map convolved with the disk), the way
``profile mc`` is added. :func:`add_render_parser` is this package's entry point in the group
``bssrdf_ref.commands`` (named ``bssrdf_ref``, so that it runs before the other packages'
providers, which may add sources). The handler :func:`run_render` takes the parsed namespace and
returns the exit code (bad input raises ``ValueError``, which the entry point prints on one line
with exit code 2). Registering the command imports nothing heavy: the estimator (numba), the
quadrature and the image writer (colour, matplotlib) load when a render runs.

Outputs, beside each other: the tone-mapped PNG (``--output``), the raw array ``<stem>.npy``
(P x P, or P x P x 3 for a material's RGB channels; indexed [iy, ix(, channel)]) and the JSON
sidecar ``<stem>.json`` saying what was run, the image's power against the expected one, the
acceptance rate and the timings.
"""

from __future__ import annotations

import argparse
import copy
import json
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .. import __version__
from ..cli import add_medium_arguments, medium_from_args
from ..materials import CHANNELS

__all__ = ["add_render_parser", "add_render_source", "RenderSource", "run_render", "RENDER_EXAMPLE"]

RENDER_EXAMPLE = """examples:
  bssrdf-ref render directional-dipole --material marble --light disk:1 --theta-i 45 --extent 3 \\
      --pixels 64 --samples 256 --frames 32 --output marble.png      # RGB: marble.png, .npy, .json
  bssrdf-ref render standard-dipole --sigma-s 1 --sigma-a 0.01 --light sky:4 --method quadrature --output sky.png
  bssrdf-ref render mc --material skin1 --channel r --light disk:1 --theta-i 45 --samples 200000 --output mc.png
  bssrdf-ref render directional-dipole --material white-grapefruit-juice --channel r --sphere 12 \
      --method quadrature --pixels 64 --output sphere.png          # the lit sphere, M(gamma) in sphere.json
  bssrdf-ref render mc --material white-grapefruit-juice --sphere 12 --samples 2000000 --output mc-sphere.png

MODEL is a registered model ('bssrdf-ref models'); 'mc' is the photon tracer's image (the pencil
beam's 2D map convolved with the disk; the collimated disk light only, not the sky). --samples is N
samples of transmitted light per frame for the estimator (default 256) and photons per frame for mc
(default 200000). --extent defaults to 2R.

--sphere R renders the sphere of radius R (centred at (0, 0, -R)) lit by a distant collimated
light travelling along -z (irradiance 1; no --light, --theta-i or --extent): the image is the side
view from +x, P x P pixels over y in [-R, R], z in [-2R, 0], light from the top; row iz shows the
exitance M at the polar angle gamma = arccos((z + R)/R) from the top pole, which the JSON sidecar
lists as the profile M(gamma) (with its standard error for the estimator and mc). 'mc --sphere R'
traces the lit sphere itself (--samples x --frames photons, annuli of 4 degrees, read at each row's
gamma linearly in log M).
"""

_DEFAULTS = {"samples": 256, "frames": 16}
#: the kinds of --light, as the messages name them
_LIGHTS = {"disk": "the collimated disk light", "sky": "the uniform sky"}


@dataclass(frozen=True)
class RenderSource:
    """An image source other than a model (``render NAME``): ``run(medium, light, frame, samples,
    frames, seed)`` returns {"image", "seconds", "expected_power", "extra"}; ``method`` is what
    the sidecar records; ``samples``, ``frames`` its defaults, ``min_samples`` the least
    ``--samples`` it takes and ``lights`` the kinds of ``--light`` it renders. ``sphere_run(medium,
    radius, gamma, photons, seed)``, when given, renders the lit sphere (``--sphere R``): it returns
    {"profile": M at the polar angles ``gamma``, "stderr", "seconds", "extra"}."""

    run: object
    method: str
    samples: int
    frames: int
    min_samples: int = 1
    lights: tuple = ("disk", "sky")
    sphere_run: object = None


def add_render_source(subparsers, name: str, source: RenderSource) -> None:
    """Make ``bssrdf-ref render NAME`` call ``source.run`` instead of rendering a model. Nothing
    happens when ``render`` is not registered (its provider failed to load)."""
    p = subparsers.choices.get("render")
    if p is None:
        return
    sources = dict(p.get_default("render_sources") or {})
    sources[name] = source
    p.set_defaults(render_sources=sources)


def add_render_parser(subparsers) -> argparse.ArgumentParser:
    """Add the ``render`` subcommand to ``subparsers``; returns its parser."""
    p = subparsers.add_parser(
        "render", help="exitance image of the half-space under a lit disk (model estimator, quadrature, or mc)",
        description="Render the exitance M(x, y) of the half-space under a disk of light of radius R (incident "
                    "power 1 per unit area inside it): a model by the slides' Monte Carlo estimator (rejection "
                    "control, progressive frames) or by quadrature, or the photon tracer ('mc').",
        epilog=RENDER_EXAMPLE, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("model", metavar="MODEL|mc", help="a registered model name, or 'mc' for the photon tracer "
                   "(an image source another package adds)")
    add_medium_arguments(p)
    p.add_argument("--light", default=None, metavar="disk:R|sky[:R]",
                   help="collimated disk of radius R > 0, or a uniform sky over a disk (sky alone: R = extent); "
                        "required on the half-space, refused with --sphere")
    p.add_argument("--sphere", type=float, default=None, metavar="R",
                   help="the sphere of radius R > 0 lit by a distant light along -z instead of the half-space "
                        "(a MODEL, by the estimator or --method quadrature)")
    p.add_argument("--theta-i", type=float, default=None, metavar="DEG",
                   help="incidence angle of the disk light in [0, 90) degrees (default 0)")
    p.add_argument("--extent", type=float, default=None, metavar="W", help="the frame is [-W, W]² (default 2R)")
    p.add_argument("--pixels", type=int, default=64, metavar="P", help="P x P pixels (default 64)")
    p.add_argument("--samples", type=int, default=None, metavar="N",
                   help="samples per frame (estimator, default 256) or photons per frame (mc, default 200000)")
    p.add_argument("--frames", type=int, default=None, metavar="K", help="frames, accumulated progressively "
                   "(default 16 for the estimator, 1 for mc)")
    p.add_argument("--rejection-control", choices=("on", "off"), default=None,
                   help="estimator: keep pairs with probability exp(-sigma_tr |xo - xi|) (default on)")
    p.add_argument("--method", choices=("estimator", "quadrature"), default=None,
                   help="for a MODEL: the slides' estimator (default) or the quadrature reference")
    p.add_argument("--seed", type=int, default=0, metavar="S", help="seed (>= 0, default 0)")
    p.add_argument("--output", required=True, metavar="IMAGE.png", help="PNG to write (.npy and .json beside it)")
    p.set_defaults(func=run_render)
    return p


def _media(args) -> list[tuple[str | None, object]]:
    """(channel, medium) pairs: the three channels of a material given without --channel."""
    if args.material is not None and args.channel is None:
        out = []
        for ch in CHANNELS:
            a = copy.copy(args)
            a.channel = ch
            out.append((ch, medium_from_args(a)))
        return out
    return [(args.channel, medium_from_args(args))]


def _check_count(name: str, value, lo: int) -> int:
    if value < lo:
        raise ValueError(f"{name} must be an integer >= {lo}; got {value}")
    return int(value)


def _plan(args) -> dict:
    """Validate the options and fill in the defaults."""
    from .scene import Frame, parse_light

    source = (getattr(args, "render_sources", None) or {}).get(args.model.strip().lower())
    mc = source is not None
    if args.sphere is not None:
        return _sphere_plan(args, source)
    if args.light is None:
        raise ValueError("--light is required on the half-space (disk:R or sky[:R]); --sphere R renders the lit sphere")
    if args.extent is not None and not args.extent > 0:
        raise ValueError(f"--extent W must be > 0 (the frame's half-width); got {args.extent:g}")
    light = parse_light(args.light, 0.0 if args.theta_i is None else args.theta_i, default_radius=args.extent)
    if mc and light.kind not in source.lights:
        raise ValueError(f"--light {args.light}: {args.model!r} renders {' or '.join(_LIGHTS[k] for k in source.lights)} "
                         f"only; {_LIGHTS[light.kind]} is for a MODEL, by the estimator or --method quadrature")
    frame = Frame(args.extent if args.extent is not None else 2.0 * light.radius,
                  _check_count("--pixels P", args.pixels, 1))
    method = args.method or ("estimator" if not mc else None)
    if mc and args.method is not None:
        raise ValueError(f"--method applies to a MODEL; {args.model!r} is its own image source")
    if mc and args.rejection_control is not None:
        raise ValueError(f"--rejection-control applies to the estimator, not to {args.model!r}")
    if method == "quadrature" and any(v is not None for v in (args.samples, args.frames, args.rejection_control)):
        raise ValueError("--samples, --frames and --rejection-control apply to --method estimator, not quadrature")
    samples = args.samples if args.samples is not None else (source.samples if mc else _DEFAULTS["samples"])
    frames = args.frames if args.frames is not None else (source.frames if mc else _DEFAULTS["frames"])
    if args.seed < 0:
        raise ValueError(f"--seed must be an integer >= 0; got {args.seed}")
    return {"mc": mc, "source": source, "light": light, "frame": frame, "method": source.method if mc else method,
            "samples": _check_count("--samples N", samples, source.min_samples if mc else 1),
            "frames": _check_count("--frames K", frames, 1), "rejection_control": args.rejection_control != "off"}


def _sphere_plan(args, source) -> dict:
    """The options of the lit sphere (``--sphere R``), checked (``source``: the render source of
    ``render NAME``, None for a model)."""
    from ..geometry import Sphere

    r = args.sphere
    if not (np.isfinite(r) and r > 0):
        raise ValueError(f"--sphere R must be finite and > 0 (the radius in the medium's length unit); got {r:g}")
    if source is not None:
        if source.sphere_run is None:
            raise ValueError(f"--sphere {r:g}: {args.model!r} renders the half-space only (a MODEL renders the lit "
                             f"sphere)")
        if args.method is not None or args.rejection_control is not None:
            raise ValueError(f"--method and --rejection-control apply to a MODEL; {args.model!r} traces photons")
    given = [o for o, v in (("--light", args.light), ("--theta-i", args.theta_i), ("--extent", args.extent))
             if v is not None]
    if given:
        raise ValueError(f"{', '.join(given)} applies to the half-space's lit disk; the lit sphere (--sphere {r:g}) "
                         f"is lit by a distant light along -z covering its whole disk")
    method = args.method or "estimator"
    if method == "quadrature" and any(v is not None for v in (args.samples, args.frames, args.rejection_control)):
        raise ValueError("--samples, --frames and --rejection-control apply to --method estimator, not quadrature")
    if args.seed < 0:
        raise ValueError(f"--seed must be an integer >= 0; got {args.seed}")
    defaults = _DEFAULTS if source is None else {"samples": source.samples, "frames": source.frames}
    return {"mc": source is not None, "source": source, "sphere": Sphere(float(r), light="distant"),
            "method": source.method if source is not None else method,
            "pixels": _check_count("--pixels P", args.pixels, 1),
            "samples": _check_count("--samples N", args.samples if args.samples is not None else
                                    defaults["samples"], 1 if source is None else source.min_samples),
            "frames": _check_count("--frames K", args.frames if args.frames is not None else defaults["frames"], 1),
            "rejection_control": args.rejection_control != "off"}


def _side_view(radius: float, pixels: int):
    """The side view from +x: pixel centres' (y, z) over [-R, R] x [-2R, 0], the disk of the
    sphere, and each row's polar angle γ = arccos((z + R)/R) from the top pole."""
    c = -radius + (np.arange(pixels) + 0.5) * (2.0 * radius / pixels)
    y, zc = np.meshgrid(c, c, indexing="xy")  # zc = z + R
    return y * y + zc * zc <= radius * radius, np.arccos(np.clip(c / radius, -1.0, 1.0))


def _sphere_one(model, medium, plan, seed) -> dict:
    from .sphere import lit_sphere_estimate, lit_sphere_exitance

    R = plan["sphere"].radius
    inside, gamma = _side_view(R, plan["pixels"])
    t0 = time.perf_counter()
    if plan["mc"]:
        r = plan["source"].sphere_run(medium, R, gamma, plan["samples"] * plan["frames"], seed)
        return {"image": np.where(inside, r["profile"][:, None], 0.0), "profile": r["profile"], "stderr": r["stderr"],
                "gamma": gamma, "seconds": r["seconds"], "extra": r["extra"]}
    if plan["method"] == "quadrature":
        m, se, extra = lit_sphere_exitance(model, medium, R, gamma), None, {}
    else:
        r = lit_sphere_estimate(model, medium, R, gamma, plan["samples"], seed, plan["rejection_control"],
                                plan["frames"])
        m, se = r.image, r.stderr
        extra = {"acceptance": r.acceptance, "pairs_per_frame": r.pairs, "model_calls": int(r.extra["calls"].sum())}
    return {"image": np.where(inside, m[:, None], 0.0), "profile": m, "stderr": se, "gamma": gamma,
            "seconds": time.perf_counter() - t0, "extra": extra}


def _run_sphere(args, plan, png, npy, js) -> int:
    """``render MODEL --sphere R``: the side view's PNG and .npy, and the profile M(γ) in the JSON."""
    from ..models import get_model
    from .image import auto_exposure, write_png

    media = _media(args)
    model = None if plan["mc"] else get_model(args.model)
    runs = [_sphere_one(model, md, plan, args.seed) for _, md in media]
    image = runs[0]["image"] if len(runs) == 1 else np.stack([r["image"] for r in runs], axis=-1)
    exposure = auto_exposure(image)
    png.parent.mkdir(parents=True, exist_ok=True)
    np.save(npy, image)
    write_png(png, image, exposure)
    R, gamma = plan["sphere"].radius, runs[0]["gamma"]
    est = plan["method"] == "estimator"
    doc = {
        "command": "render", "model": args.model.strip().lower() if plan["mc"] else model.name,
        "method": plan["method"], "geometry": plan["sphere"].to_dict(),
        "light": {"kind": "distant", "direction": [0.0, 0.0, -1.0], "irradiance": 1.0},
        "media": [md.as_dict() for _, md in media], "channels": [ch for ch, _ in media], "material": args.material,
        "samples": plan["samples"] if est else None, "frames": plan["frames"] if est else None,
        "rejection_control": plan["rejection_control"] if est else None, "seed": args.seed,
        "photons": plan["samples"] * plan["frames"] if plan["mc"] else None,
        "image": {"file": npy.name, "shape": list(image.shape),
                  "axes": "M[iz, iy] (, channel): the side view from +x, y = -R + (iy + 1/2) 2R/P, z likewise "
                          "over [-2R, 0]; 0 off the sphere; the PNG shows +z up",
                  "units": "exitance per unit area of the sphere per unit irradiance of the light"},
        "profile": {"gamma_deg": np.degrees(gamma).tolist(), "arc_length": (R * gamma).tolist(),
                    "M": [r["profile"].tolist() for r in runs],
                    "stderr": [r["stderr"].tolist() for r in runs] if (est and plan["frames"] > 1) or plan["mc"]
                    else None,
                    "note": "M at the polar angle gamma from the top pole (one value per image row)"},
        "seconds": [r["seconds"] for r in runs], "runs": [r["extra"] for r in runs],
        "png": {"file": png.name, "exposure": exposure, "tone_map": "Reinhard c/(1+c), sRGB; max luminance -> 4"},
        "version": __version__,
    }
    js.write_text(json.dumps(doc, indent=1) + "\n", encoding="utf-8")
    top = ", ".join(f"{r['profile'][-1]:.5g}" for r in runs)
    print(f"wrote {png}, {npy.name}, {js.name}: {'x'.join(map(str, image.shape))} side view of the lit sphere "
          f"R = {R:g}, {sum(doc['seconds']):.2f} s; M next to the top pole {top}", file=sys.stdout)
    return 0


def _render_one(model, medium, plan, seed) -> dict:
    from . import exitance_image, expected_power, render

    light, frame = plan["light"], plan["frame"]
    t0 = time.perf_counter()
    if plan["mc"]:
        return plan["source"].run(medium, light, frame, plan["samples"], plan["frames"], seed)
    if plan["method"] == "quadrature":
        img = exitance_image(model, medium, light, frame)
        return {"image": img, "seconds": time.perf_counter() - t0,
                "expected_power": expected_power(model, medium, light), "extra": {}}
    r = render(model, medium, light, frame, plan["samples"], plan["frames"], plan["rejection_control"], seed,
               progress=True)
    return {"image": r.image, "seconds": float(r.seconds.sum()), "expected_power": expected_power(model, medium, light),
            "extra": {"acceptance": r.acceptance, "pairs_per_second": r.pairs_per_second, "pairs_per_frame": r.pairs}}


def _outputs(png: str) -> tuple[Path, Path, Path]:
    """The PNG, .npy and .json paths, each checked to be writable before any work."""
    from ..cli import check_writable

    p = Path(png)
    if p.suffix.lower() != ".png":
        raise ValueError(f"--output must name a .png file; got {png!r}")
    out = (p, p.with_suffix(".npy"), p.with_suffix(".json"))
    for f in out:
        check_writable(f, f"--output {png}:" if f != p else "--output")
    return out


def run_render(args) -> int:
    """Handler of ``bssrdf-ref render``."""
    from ..models import get_model
    from .image import auto_exposure, write_png

    png, npy, js = _outputs(args.output)
    plan = _plan(args)
    if "sphere" in plan:
        return _run_sphere(args, plan, png, npy, js)
    media = _media(args)
    model = None if plan["mc"] else get_model(args.model)
    runs = [_render_one(model, md, plan, args.seed) for _, md in media]
    image = runs[0]["image"] if len(runs) == 1 else np.stack([r["image"] for r in runs], axis=-1)
    frame, light = plan["frame"], plan["light"]
    power = [float(r["image"].sum() * frame.pixel_area) for r in runs]
    expected = [float(r["expected_power"]) for r in runs]
    exposure = auto_exposure(image)
    png.parent.mkdir(parents=True, exist_ok=True)
    np.save(npy, image)
    write_png(png, image, exposure)
    doc = {
        "command": "render", "model": args.model.strip().lower() if plan["mc"] else model.name,
        "method": plan["method"],
        "media": [md.as_dict() for _, md in media], "channels": [ch for ch, _ in media],
        "material": args.material, "light": light.as_dict(), "frame": frame.as_dict(),
        "samples": None if plan["method"] == "quadrature" else plan["samples"],
        "frames": None if plan["method"] == "quadrature" else plan["frames"],
        "rejection_control": plan["rejection_control"] if plan["method"] == "estimator" else None,
        "seed": args.seed,
        "image": {"file": npy.name, "shape": list(image.shape),
                  "axes": "M[iy, ix] (, channel): x = -W + (ix + 1/2) 2W/P, y likewise; the PNG shows +y up",
                  "units": "exitance per unit area for incident power 1 per unit area on the lit disk "
                           "(docs/design.md §1)"},
        "power": {"image": power, "expected": expected,
                  "left_the_frame": [1.0 - p / e if e > 0 else None for p, e in zip(power, expected)],
                  "note": "image = sum of M times the pixel area; expected = total diffuse reflectance x pi R^2"},
        "seconds": [r["seconds"] for r in runs], "runs": [r["extra"] for r in runs],
        "png": {"file": png.name, "exposure": exposure, "tone_map": "Reinhard c/(1+c), sRGB; max luminance -> 4"},
        "version": __version__,
    }
    js.write_text(json.dumps(doc, indent=1) + "\n", encoding="utf-8")
    leak = ", ".join(f"{100 * v:.2f}%" for v in doc["power"]["left_the_frame"] if v is not None)
    print(f"wrote {png}, {npy.name}, {js.name}: {'x'.join(map(str, image.shape))} image, "
          f"{sum(doc['seconds']):.2f} s; power {', '.join(f'{v:.5g}' for v in power)} of "
          f"{', '.join(f'{v:.5g}' for v in expected)} expected ({leak} outside the frame)", file=sys.stdout)
    return 0
