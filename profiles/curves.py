"""Profile curves from outside (a renderer's dump, another program's model) held against a stored
reference: ``bssrdf-ref compare --csv FILE --scene NAME``.

The file
--------
CSV with the header ``x,y,rd`` (what ``bssrdf-ref profile`` writes) or ``x,y,rd,rd_stderr`` (what
``bssrdf-ref profile mc`` writes): point values Rd(x, y) of DESIGN §1, x and y in the medium's
length unit, every value finite. The rows of one y form a line, x strictly increasing along it.
One line at y = 0 (the plane of incidence) is enough for a radially symmetric curve and for any
curve at normal incidence; a directional curve at oblique incidence adds lines across the
reference's strip, |y| from 0 to at least half the strip width (``bssrdf-ref profile --y
0:0.25:9``; Rd is symmetric in y, so the sign of y does not matter).

What the numbers are comes from the file's sidecar ``FILE.json`` (:mod:`bssrdf_ref.sidecar`,
written with ``--output FILE``): the medium and angle, which must match the scene's, for a
``profile mc`` dump that its values are bin averages and over which bins, and for a slab's curve
the slab (``geometry``: its thickness, and ``eta_below`` where given) and the face (``side``,
``reflect`` or ``transmit``), which must match the reference's slab and the side compared; for a
sphere's curve (``profile MODEL --sphere R``: x, y the chart's u, v, u the signed arc length) the
radius (``geometry``: ``{"kind": "sphere", "radius": R}``), which must be the reference's; a
file that states no geometry is compared on the side asked. Lines starting with
``#`` are comments and may say the same as ``key=value`` words (``# sigma_s=1 sigma_a=0.01 g=0
eta=1 theta_i=45``; ``--comments`` writes them, and files written before the sidecar have them);
a slab's comment adds ``side=transmit thickness=2.0`` (and ``eta_below=``), a sphere's
``side=reflect radius=4.0``; where the sidecar
and a comment both state a key, they must agree.

Bin averages, as for the built-in models
----------------------------------------
The reference's bins are rectangles (x bin × strip |y| <= w/2). Along each line the curve is
interpolated by Akima's piecewise cubic in log Rd (in Rd, monotone PCHIP, for a line with a value
<= 0). Across the strip, the y = 0 line is extended as a function of the signed distance
s = sign(x) sqrt(x² + y²) from the entry point, Rd(x, y) ≈ Rd0(s), which is exact for a radial
curve; further lines correct it by their ratio Rd(x, y_j) / Rd0(s_j), interpolated linearly in
y² (in log, where positive). The bin average is then :func:`profiles.model_curve`'s adaptive
cubature (:mod:`profiles.bin_average`), the same one the built-in models get.

A bin average needs the whole bin: the curve is compared on the bins that every line reaches
across, edge to edge, with at least one point per bin width; a compared bin it reaches only in
part, or not at all, is left out and listed (:attr:`profiles.Comparison.left_out`). A curve that
reaches no compared bin is refused.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.interpolate import Akima1DInterpolator, PchipInterpolator

from bssrdf_ref.sidecar import read_sidecar, sidecar_path

from .compare import Comparison, compare, model_curve
from .store import Reference

__all__ = ["Curve", "read_curve_csv", "TabulatedCurve", "curve_bin_averages", "bin_values", "compare_curve",
           "required_range", "covered_bins", "COMMENT_KEYS", "BIN_KEYS", "GEOMETRY_KEYS", "HEADERS"]

HEADERS = (("x", "y", "rd"), ("x", "y", "rd", "rd_stderr"))
COMMENT_KEYS = ("sigma_s", "sigma_a", "g", "eta", "theta_i")
#: what a slab's or a sphere's sidecar or comment states besides: the face, and the slab (its ``thickness``
#: and ``eta_below``) or the sphere (its ``radius``)
GEOMETRY_KEYS = ("side", "thickness", "eta_below", "radius")
#: what a binned dump's sidecar or comment states (``bssrdf-ref profile mc`` writes them): the tally, its bins
#: (``grid=START:STOP:N``, N bins, as ``trace --grid`` takes them),
#: the bins' extent across the plane, and whether the points are the bin centres
BIN_KEYS = ("bins", "grid", "r_grid", "strip_width", "half_angle_deg", "points")
MIN_POINTS = 2


@dataclass(frozen=True)
class Curve:
    """A profile read from a file: lines of constant |y| (``ys`` ascending, ``ys[0] == 0``), each
    with its points ``x[j]``, values ``rd[j]`` and standard errors ``rd_stderr[j]`` (or None),
    and the medium and angle its sidecar or a comment states."""

    ys: np.ndarray
    x: tuple
    rd: tuple
    rd_stderr: tuple | None
    stated: dict
    source: str
    bins: dict = None  # the binning the sidecar or a comment states (BIN_KEYS), or None: point values
    stated_in: str = ""  # where the medium, angle and binning were read: the sidecar's name, "a comment", both
    #: the side and slab the sidecar or a comment states (GEOMETRY_KEYS: side, thickness, eta_below); empty: none
    geometry: dict = None

    @property
    def binned(self) -> bool:
        """The file states that its values are bin averages (a ``profile mc`` dump)."""
        return bool(self.bins)

    @property
    def points(self) -> int:
        return sum(len(v) for v in self.x)


def _float(text: str, where: str, column: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise ValueError(f"{where}: {column} must be a number; got {text.strip()!r}") from None
    if not math.isfinite(v):
        raise ValueError(f"{where}: {column} must be finite; got {text.strip()!r}")
    return v


def _geometry_value(key: str, value, where: str):
    """A stated side (``reflect`` or ``transmit``) or slab length or index (a finite number > 0)."""
    if key == "side":
        v = str(value).strip()
        if v not in ("reflect", "transmit"):
            raise ValueError(f"{where}: side must be reflect or transmit; got {v!r}")
        return v
    v = _float(str(value), where, key)
    if not v > 0:
        raise ValueError(f"{where}: {key} must be > 0; got {v:g}")
    return v


def _comment_pairs(line: str, where: str) -> tuple[dict, dict, dict]:
    """(medium and angle stated, binning stated, side and slab stated) of a comment line's
    ``key=value`` words."""
    out, bins, geometry = {}, {}, {}
    for word in line.lstrip("#").replace(",", " ").replace(";", " ").split():
        key, sep, value = word.partition("=")
        key = key.strip().lower()
        if sep and key in COMMENT_KEYS:
            out[key] = _float(value, where, key)
        elif sep and key in BIN_KEYS:
            bins[key] = value.strip()
        elif sep and key in GEOMETRY_KEYS:
            geometry[key] = _geometry_value(key, value, where)
    return out, bins, geometry


def _sidecar_geometry(doc: dict, side: str) -> dict:
    """The side and slab or sphere a sidecar states (:data:`GEOMETRY_KEYS`); ``{"side": "reflect"}``
    alone for a sidecar that states a half-space; empty when it states neither."""
    out = {}
    g = doc.get("geometry")
    if g is not None:
        if not isinstance(g, dict) or g.get("kind") not in ("halfspace", "slab", "sphere"):
            raise ValueError(f"{side}: 'geometry' must be {{'kind': 'slab', 'thickness': T}}, "
                             f"{{'kind': 'sphere', 'radius': R}} or {{'kind': 'halfspace'}}; got {g!r}")
        if g["kind"] == "sphere":
            if "radius" not in g:
                raise ValueError(f"{side}: says the curve is of a sphere but not its 'radius' (in 'geometry')")
            out["radius"] = _geometry_value("radius", g["radius"], side)
        if g["kind"] == "slab":
            if "thickness" not in g:
                raise ValueError(f"{side}: says the curve is of a slab but not its 'thickness' (in 'geometry')")
            out["thickness"] = _geometry_value("thickness", g["thickness"], side)
            if g.get("eta_below") is not None:
                out["eta_below"] = _geometry_value("eta_below", g["eta_below"], side)
    if doc.get("side") is not None:
        out["side"] = _geometry_value("side", doc["side"], side)
    return out


def _sidecar_pairs(path: Path) -> tuple[dict, dict, str, dict]:
    """(medium and angle stated, binning stated, the sidecar's name, side and slab stated) of
    ``path``'s sidecar, in the form of a comment's ``key=value`` words; empty when there is no
    sidecar. ``ValueError`` naming the sidecar and what it lacks."""
    doc = read_sidecar(path)
    if doc is None:
        return {}, {}, "", {}
    side = sidecar_path(path).name
    stated = {}
    medium = doc.get("medium") or {}
    for key in COMMENT_KEYS:
        v = doc.get(key) if key == "theta_i" else medium.get(key)
        if v is not None:
            stated[key] = _float(str(v), side, key)
    geometry = _sidecar_geometry(doc, side)
    values = doc.get("values")
    if values == "point values":
        return stated, {}, side, geometry
    if values != "bin averages":
        raise ValueError(f"{side}: 'values' must be 'point values' or 'bin averages'; got {values!r}")
    b = doc.get("bins")
    if not isinstance(b, dict) or not b.get("tally"):
        raise ValueError(f"{side}: says the values are bin averages but not over which bins ('bins' with its 'tally')")
    need = ("r_grid",) if b["tally"] == "radial" else ("grid", "points")
    missing = [k for k in need if k not in b]
    if b["tally"] != "radial" and "strip_width" not in b and "half_angle_deg" not in b:
        missing.append("strip_width")
    if missing:
        raise ValueError(f"{side}: says the values are bin averages over the {b['tally']} tally but not its "
                         f"{', '.join(repr(k) for k in missing)} (in 'bins')")
    bins = {"bins": str(b["tally"]), **{k: str(b[k]) for k in BIN_KEYS if k != "bins" and k in b}}
    return stated, bins, side, geometry


def _merge(side: dict, comment: dict, name: str, path: Path) -> dict:
    """The keys of the sidecar ``name`` and of the comments together; ``ValueError`` where both
    state a key and differ."""
    for key in side.keys() & comment.keys():
        a, b = side[key], comment[key]
        same = math.isclose(a, b, rel_tol=1e-9) if isinstance(a, float) and isinstance(b, float) else str(a) == str(b)
        if not same:
            raise ValueError(f"{path}: its sidecar {name} states {key}={a}, its comment {key}={b}")
    return {**comment, **side}


def _read_rows(path: Path):
    """(header, rows as [line number, values], stated, bins, where stated, side and slab stated) of
    a profile CSV."""
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise ValueError(f"--csv {path}: cannot be read ({type(exc).__name__}: {exc})") from None
    stated, bins, geometry, header, rows = {}, {}, {}, None, []
    for lineno, row in enumerate(csv.reader(text.splitlines()), 1):
        where = f"{path}, line {lineno}"
        if not row or not "".join(row).strip():
            continue
        if row[0].lstrip().startswith("#"):
            pairs, b, g = _comment_pairs(",".join(row), where)
            stated.update(pairs)
            bins.update(b)
            geometry.update(g)
            continue
        cells = [c.strip() for c in row]
        if header is None:
            if tuple(cells) not in HEADERS:
                raise ValueError(f"{where}: the header must be x,y,rd or x,y,rd,rd_stderr; got {','.join(cells)!r}")
            header = tuple(cells)
            continue
        if len(cells) != len(header):
            raise ValueError(f"{where}: {len(cells)} values, the header {','.join(header)} has {len(header)}")
        rows.append((lineno, [_float(c, where, col) for c, col in zip(cells, header)]))
    if header is None:
        raise ValueError(f"{path}: no header line (x,y,rd or x,y,rd,rd_stderr)")
    s_stated, s_bins, side, s_geometry = _sidecar_pairs(path)
    where = " and ".join(w for w, have in ((side, side), ("a comment", stated or bins or geometry)) if have)
    return (header, rows, _merge(s_stated, stated, side, path), _merge(s_bins, bins, side, path), where,
            _merge(s_geometry, geometry, side, path))


def read_curve_csv(path) -> Curve:
    """Read a profile CSV (see the module docstring); ``ValueError`` naming the file, the line
    and what is wrong for a bad one."""
    path = Path(path)
    header, rows, stated, bins, where, geometry = _read_rows(path)
    lines: dict[float, list] = {}
    for lineno, v in rows:
        lines.setdefault(abs(v[1]), []).append((lineno, v))
    signs = {ay: {math.copysign(1.0, v[1]) for _, v in ln if v[1] != 0} for ay, ln in lines.items()}
    for ay, sg in signs.items():
        if len(sg) > 1:
            raise ValueError(f"{path}: lines at y = {ay:g} and y = {-ay:g}; Rd is symmetric in y, give one of them")
    if 0.0 not in lines:
        raise ValueError(f"{path}: no line at y = 0 (the plane of incidence); every curve needs one")
    xs, rds, ses = [], [], []
    for ay in sorted(lines):
        ln = lines[ay]
        if len(ln) < MIN_POINTS:
            raise ValueError(f"{path}: too few points ({len(ln)}) on the line y = {ay:g}; a line needs at least "
                             f"{MIN_POINTS}")
        a = np.array([v for _, v in ln], dtype=float)
        bad = np.nonzero(np.diff(a[:, 0]) <= 0)[0]
        if bad.size:
            i = int(bad[0])
            what = "duplicate" if a[i + 1, 0] == a[i, 0] else "unsorted"
            raise ValueError(f"{path}, line {ln[i + 1][0]}: x must be strictly increasing along each line; "
                             f"{what} x = {a[i + 1, 0]:g} after {a[i, 0]:g} (y = {ay:g})")
        if np.any(a[:, 2] < 0):
            i = int(np.nonzero(a[:, 2] < 0)[0][0])
            raise ValueError(f"{path}, line {ln[i][0]}: rd must be >= 0 (an exitance); got {a[i, 2]:g}")
        if header[-1] == "rd_stderr" and np.any(a[:, 3] < 0):
            i = int(np.nonzero(a[:, 3] < 0)[0][0])
            raise ValueError(f"{path}, line {ln[i][0]}: rd_stderr must be >= 0; got {a[i, 3]:g}")
        xs.append(a[:, 0])
        rds.append(a[:, 2])
        ses.append(a[:, 3] if header[-1] == "rd_stderr" else None)
    return Curve(ys=np.array(sorted(lines)), x=tuple(xs), rd=tuple(rds),
                 rd_stderr=tuple(ses) if header[-1] == "rd_stderr" else None, stated=stated, source=str(path),
                 bins=bins or None, stated_in=where, geometry=geometry or None)


def _line(x: np.ndarray, v: np.ndarray):
    """v between the points x: Akima in log v when every v > 0, else monotone PCHIP in v;
    constant beyond the ends."""
    if np.all(v > 0):
        f = Akima1DInterpolator(x, np.log(v))
        return lambda s: np.exp(f(np.clip(s, x[0], x[-1])))
    f = PchipInterpolator(x, v)
    return lambda s: f(np.clip(s, x[0], x[-1]))


def _lerp_y2(ys: np.ndarray, vals: np.ndarray, ay: np.ndarray) -> np.ndarray:
    """Interpolate ``vals`` (one row per line) linearly in y² at |y| = ``ay``; constant beyond the last line."""
    y2 = ys**2
    j = np.clip(np.searchsorted(y2, ay**2, side="right") - 1, 0, len(y2) - 2)
    t = np.clip((ay**2 - y2[j]) / (y2[j + 1] - y2[j]), 0.0, 1.0)
    a = np.take_along_axis(vals, j[None], 0)[0]
    b = np.take_along_axis(vals, (j + 1)[None], 0)[0]
    return a + t * (b - a)


class TabulatedCurve:
    """Lines of a curve as a model-like object for :func:`profiles.model_curve`:
    ``rd(medium, x, y, θi)`` interpolates as the module docstring says."""

    def __init__(self, ys, xs, values):
        self.ys = np.asarray(ys, dtype=float)
        self.lines = [_line(np.asarray(x, float), np.asarray(v, float)) for x, v in zip(xs, values)]

    def exitance(self, medium, x, y=0.0, theta_i=0.0, geometry=None, side="reflect"):
        """The curve on any side: its lines are of the face they were measured or evaluated on."""
        return self.rd(medium, x, y, theta_i)

    def rd(self, medium, x, y=0.0, theta_i=0.0):
        x, y = np.broadcast_arrays(np.asarray(x, dtype=float), np.asarray(y, dtype=float))
        ay, sign = np.abs(y), np.where(x < 0, -1.0, 1.0)
        base = self.lines[0]
        radial = base(sign * np.hypot(x, ay))
        if len(self.lines) == 1:
            return radial
        on_line = np.stack([f(x) for f in self.lines])
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = on_line / np.stack([base(sign * np.hypot(x, yj)) for yj in self.ys])
        ok = np.all(np.isfinite(ratio) & (ratio > 0), axis=0) & (radial > 0)
        log_ratio = _lerp_y2(self.ys, np.log(np.where(ok, ratio, 1.0)), ay)
        return np.where(ok, radial * np.exp(log_ratio), _lerp_y2(self.ys, on_line, ay))


def _compared_bins(reference: Reference, x_range, max_rel_stderr: float, side: str = "reflect") -> np.ndarray:
    """The bins :func:`profiles.compare` uses on this reference's ``side`` (the reference against itself)."""
    own = reference.profile("all", side)[1]
    return np.isfinite(compare(own, reference, x_range=x_range, max_rel_stderr=max_rel_stderr, side=side).rel_error)


def required_range(reference: Reference, x_range=None, max_rel_stderr: float = 0.05, side: str = "reflect"):
    """(lo, hi): the x edges of the compared bins (on ``side``; ``x_range`` None: the reference's
    :func:`profiles.compared_range`), which a curve covers to be compared on all of them; None if no
    bin is compared."""
    idx = np.nonzero(_compared_bins(reference, x_range, max_rel_stderr, side))[0]
    if not idx.size:
        return None
    e = reference.x_edges
    return float(e[idx.min()]), float(e[idx.max() + 1])


def covered_bins(curve: Curve, reference: Reference) -> np.ndarray:
    """Per reference bin: every line of the curve reaches across the whole bin, from its lower x
    edge to its upper one (a bin average needs the whole bin)."""
    e = reference.x_edges
    tol = 1e-9 * float(np.max(np.diff(e)))
    lo = max(float(x[0]) for x in curve.x)
    hi = min(float(x[-1]) for x in curve.x)
    return (e[:-1] >= lo - tol) & (e[1:] <= hi + tol)


def _reach(curve: Curve) -> str:
    """The x range that every line reaches, as text."""
    lo = max(float(x[0]) for x in curve.x)
    hi = min(float(x[-1]) for x in curve.x)
    what = "the line y = 0 covers" if len(curve.ys) == 1 else f"its {len(curve.ys)} lines all cover"
    return f"{what} x in [{lo:g}, {hi:g}]"


def _check_lines(curve: Curve, reference: Reference) -> None:
    """One line at y = 0, or lines that reach across the reference's strip."""
    half = 0.5 * reference.strip_width
    if len(curve.ys) > 1 and curve.ys[-1] < half * (1 - 1e-9):
        raise ValueError(f"{curve.source}: the lines reach |y| = {curve.ys[-1]:g}; scene {reference.scene.name}'s "
                         f"strip needs lines up to |y| = {half:g} (or one line at y = 0 only)")


def _check_sampling(curve: Curve, reference: Reference, used: np.ndarray) -> None:
    """At least one point per bin width along each line, over the compared bins it reaches."""
    idx = np.nonzero(used)[0]
    e = reference.x_edges
    lo, hi = float(e[idx.min()]), float(e[idx.max() + 1])
    width = float(np.max(np.diff(e)))
    for ay, x in zip(curve.ys, curve.x):
        xs = np.concatenate([x[x < lo][-1:], x[(x >= lo) & (x <= hi)], x[x > hi][:1]])
        gap = float(np.max(np.diff(xs)))
        if gap > width * (1 + 1e-9):
            raise ValueError(f"{curve.source}: too few points: a gap of {gap:g} in x on the line y = {ay:g} within "
                             f"the compared bins of scene {reference.scene.name}, wider than their bin width "
                             f"{width:g}; give at least one point per bin")


def _check_stated(curve: Curve, reference: Reference, side: str = "reflect") -> None:
    sc = reference.scene
    want = {**sc.medium.as_dict(), "theta_i": sc.theta_i}
    for key, v in curve.stated.items():
        if not math.isclose(v, want[key], rel_tol=1e-6, abs_tol=1e-12):
            raise ValueError(f"{curve.source}: {curve.stated_in or 'the file'} states {key}={v:g}, scene {sc.name} "
                             f"has {key}={want[key]:g}")
    _check_stated_geometry(curve, reference, side)


def _check_stated_geometry(curve: Curve, reference: Reference, side: str) -> None:
    """The side and slab or sphere the file states (where it states them) are the side compared and
    the reference's geometry."""
    g, sc = curve.geometry or {}, reference.scene
    where = f"{curve.source}: {curve.stated_in or 'the file'}"
    if "side" in g and g["side"] != side:
        raise ValueError(f"{where} states side={g['side']}, compared on the {side} side (give --side {g['side']})")
    if "radius" in g:
        if "thickness" in g or "eta_below" in g:
            raise ValueError(f"{where} states both a sphere radius={g['radius']:g} and a slab")
        if sc.geometry.kind != "sphere":
            raise ValueError(f"{where} states a sphere radius={g['radius']:g}; scene {sc.name} is a "
                             f"{sc.geometry.describe()}")
        if not math.isclose(g["radius"], sc.geometry.radius, rel_tol=1e-6):
            raise ValueError(f"{where} states radius={g['radius']:g}, scene {sc.name} is a {sc.geometry.describe()}")
        return
    if "thickness" not in g:
        return
    if sc.geometry.kind != "slab":
        raise ValueError(f"{where} states a slab thickness={g['thickness']:g}; scene {sc.name} is a "
                         f"{sc.geometry.describe()}")
    if not math.isclose(g["thickness"], sc.geometry.thickness, rel_tol=1e-6):
        raise ValueError(f"{where} states thickness={g['thickness']:g}, scene {sc.name} is a {sc.geometry.describe()}")
    have = sc.medium.eta if sc.geometry.eta_below is None else sc.geometry.eta_below
    stated = g.get("eta_below", sc.medium.eta if "eta" not in curve.stated else curve.stated["eta"])
    if not math.isclose(stated, have, rel_tol=1e-6):
        raise ValueError(f"{where} states eta_below={stated:g} below the slab, scene {sc.name} has {have:g}")


def _grid_text(edges) -> str:
    """Bin edges as ``trace --grid`` takes them: START:STOP:N with N bins."""
    return f"{edges[0]:g}:{edges[-1]:g}:{len(edges) - 1}"


def _at_centres(curve: Curve, reference: Reference) -> bool:
    """One line at y = 0 whose points are the reference's bin centres."""
    c = reference.x
    tol = 1e-9 * float(np.max(np.diff(reference.x_edges)))
    return len(curve.ys) == 1 and curve.x[0].size == c.size and bool(np.all(np.abs(curve.x[0] - c) <= tol))


def _binning_mismatch(curve: Curve, reference: Reference) -> str | None:
    """Why a binned dump's bins are not the reference's, or None when they are."""
    b = curve.bins
    tally = b.get("bins", "?")
    if tally not in ("plane_nee", "plane_strip"):
        return (f"its bins are the {tally} tally's, not plane-of-incidence rectangles (x bin x strip) like the "
                "scene's")
    grid = b.get("grid", "")
    try:
        lo, hi, n = grid.split(":")
        mine = np.linspace(float(lo), float(hi), int(n) + 1)
    except ValueError:
        return f"it states grid={grid!r}, not START:STOP:N"
    e = reference.x_edges
    width = float(np.max(np.diff(e)))
    if mine.size != e.size or np.max(np.abs(mine - e)) > 1e-9 * width:
        return f"its bins are {_grid_text(mine)}, the scene's {_grid_text(e)}"
    try:
        strip = float(b.get("strip_width", "nan"))
    except ValueError:
        strip = float("nan")
    if not math.isclose(strip, reference.strip_width, rel_tol=1e-9):
        return f"its strip width is {b.get('strip_width', 'not stated')}, the scene's {reference.strip_width:g}"
    if b.get("points", "centres") != "centres" or not _at_centres(curve, reference):
        return ("its points are not the bin centres, one per bin (it was dumped with --x; dump it without --x, or "
                "give point values)")
    return None


def bin_values(curve: Curve, reference: Reference) -> tuple[np.ndarray, np.ndarray | None] | None:
    """The curve's own values on the reference's bins when it is a dump of those very bins (a
    ``profile mc`` dump of a run on the scene's grid: its sidecar or comment says so, or, without
    either, ``rd_stderr`` at the bin centres): (values, standard errors). None for point values.
    ``ValueError`` for a binned dump of other bins: averaging bin averages over the bins a second
    time biases them (by 10 standard errors next to the entry point, 200,000 photons), and there
    is nothing else to hold them against."""
    if not curve.binned:
        if curve.rd_stderr is not None and _at_centres(curve, reference):
            return curve.rd[0], curve.rd_stderr[0]
        return None
    why = _binning_mismatch(curve, reference)
    if why:
        raise ValueError(f"{curve.source}: a binned dump (bin averages, as 'profile mc' writes them) is compared "
                         f"only bin to bin with the scene's own bins, and {why}; trace the medium on the scene's "
                         f"grid (trace --grid {_grid_text(reference.x_edges)} --strip-width {reference.strip_width:g})")
    return curve.rd[0], None if curve.rd_stderr is None else curve.rd_stderr[0]


def curve_bin_averages(curve: Curve, reference: Reference,
                       side: str = "reflect") -> tuple[np.ndarray, np.ndarray | None]:
    """Bin averages of the curve (and of its standard errors, where given) on the reference's bins
    (their tolerance from the reference's ``side``), by :func:`profiles.model_curve`'s quadrature
    of the interpolated curve."""
    avg = model_curve(TabulatedCurve(curve.ys, curve.x, curve.rd), reference, side=side)
    if curve.rd_stderr is None:
        return avg, None
    return avg, model_curve(TabulatedCurve(curve.ys, curve.x, curve.rd_stderr), reference, side=side)


def compare_curve(curve: Curve, reference: Reference, x_range=None,
                  max_rel_stderr: float = 0.05, side: str = "reflect") -> tuple[Comparison, np.ndarray | None]:
    """:func:`profiles.compare` of the curve's bin averages against the reference's all-orders
    profile on ``side`` (``"transmit"``: a slab's bottom face), on the compared bins the curve
    reaches across whole (the others are listed in :attr:`Comparison.left_out`), and the per-bin
    z-scores (curve - reference) / combined standard error where the curve has standard errors
    (NaN on the bins not compared). ``ValueError`` when the curve reaches no compared bin whole,
    is too sparse there, or states another medium, angle, slab or side.

    With standard errors the curve's bins follow the reference's rule too: a bin whose curve
    average has a relative standard error of ``max_rel_stderr`` or more is not compared.
    """
    if side not in reference.sides:
        raise ValueError(f"side must be one of {', '.join(reference.sides)} for scene {reference.scene.name}; "
                         f"got {side!r}")
    _check_stated(curve, reference, side)
    need = required_range(reference, x_range, max_rel_stderr, side)
    if need is None:
        face = "" if side == "reflect" else f" of the {side} side"
        raise ValueError(f"scene {reference.scene.name}: no reference bin{face} "
                         f"is precise enough to compare (relative standard error < {max_rel_stderr:g} within the "
                         "compared range)")
    own = bin_values(curve, reference)
    covered = None
    if own is None:
        _check_lines(curve, reference)
        covered = covered_bins(curve, reference)
        wanted = _compared_bins(reference, x_range, max_rel_stderr, side)
        if not np.any(covered & wanted):
            width = float(np.max(np.diff(reference.x_edges)))
            raise ValueError(f"{curve.source}: {_reach(curve)}, across no whole compared bin of scene "
                             f"{reference.scene.name} (they lie in [{need[0]:g}, {need[1]:g}], {width:g} wide)")
        _check_sampling(curve, reference, covered & wanted)
        avg, se = curve_bin_averages(curve, reference, side)
    else:
        avg, se = own
    keep = None
    if se is not None:
        with np.errstate(divide="ignore", invalid="ignore"):
            keep = np.abs(se) < max_rel_stderr * np.abs(avg)
    c = compare(avg, reference, x_range=x_range, max_rel_stderr=max_rel_stderr, curve_bins=keep, covered=covered,
                side=side)
    if se is None:
        return c, None
    _, rd, err = reference.profile("all", side)
    used = np.isfinite(c.rel_error)
    z = np.full(avg.shape, np.nan)
    z[used] = (avg[used] - rd[used]) / np.sqrt(se[used] ** 2 + err[used] ** 2)
    return c, z
