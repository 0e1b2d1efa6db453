"""A CSV file that standard readers read, and the JSON sidecar that says what its numbers are.

Every CSV the command line writes has its header on line 1 (``csv.DictReader``,
``numpy.genfromtxt(names=True)``, pandas' ``read_csv`` and spreadsheets take line 1 for the
header). What the numbers are (point values or bin averages, over which bins, of which medium
and angle, from which run) goes into a sidecar beside the file, named after the whole file name:
``c.csv`` -> ``c.csv.json``. Appending the suffix, rather than replacing it, keeps the sidecar
from overwriting a file of its own stem: the JSON dump of the same curve (``--format json
--output c.json``) or the manifest of a run (``run.csv`` beside ``run.npz`` and its
``run.json``).

The sidecar holds the SHA-256 of the CSV's bytes, so a CSV written again by other means (a
shell redirection over it, an edit) is never read with the provenance of its former contents.

Examples
--------
>>> import tempfile, pathlib
>>> d = pathlib.Path(tempfile.mkdtemp())
>>> write_csv(d / "c.csv", "x,y,rd\\n0.0,0.0,1.0\\n", {"values": "point values"})
>>> sidecar_path(d / "c.csv").name
'c.csv.json'
>>> read_sidecar(d / "c.csv")["values"], read_sidecar(d / "c.csv")["columns"]
('point values', ['x', 'y', 'rd'])
>>> _ = (d / "c.csv").write_text("x,y,rd\\n0.0,0.0,2.0\\n")
>>> read_sidecar(d / "c.csv")  # doctest: +ELLIPSIS
Traceback (most recent call last):
...
ValueError: c.csv.json: written for other contents of c.csv (its SHA-256 differs); ...
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

from .storage import atomic_write

__all__ = ["SIDECAR_FORMAT", "sidecar_path", "write_csv", "read_sidecar"]

#: the ``format`` of a sidecar this code writes and reads
SIDECAR_FORMAT = "bssrdf-ref csv sidecar 1"


def sidecar_path(csv_path) -> Path:
    """The sidecar of ``csv_path``: the whole file name with ``.json`` appended."""
    p = Path(csv_path)
    return p.with_name(p.name + ".json")


def _sha256(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def write_csv(path, text: str, provenance: dict) -> None:
    """Write the CSV ``text`` to ``path`` and its sidecar beside it: the ``provenance`` keys, plus
    the format, the CSV's file name, its columns and rows (a ``#`` line aside) and its SHA-256.
    Each file is written atomically, the CSV first."""
    from . import __version__

    path = Path(path)
    data = text.encode("utf-8")
    lines = [ln for ln in text.splitlines() if ln.strip() and not ln.startswith("#")]  # a --comments line aside
    doc = {"format": SIDECAR_FORMAT, "csv": path.name, "sha256": _sha256(data),
           "columns": lines[0].split(",") if lines else [], "rows": max(len(lines) - 1, 0),
           "written_by": f"bssrdf-ref {__version__}", **provenance}
    atomic_write(path, lambda f: f.write(data))
    atomic_write(sidecar_path(path), lambda f: f.write((json.dumps(doc, indent=1) + "\n").encode("utf-8")))


def read_sidecar(csv_path) -> dict | None:
    """The sidecar of ``csv_path`` as a dict, or None when there is none. ``ValueError`` naming
    the sidecar when it is not JSON, not a sidecar of this format, or written for other contents
    of the CSV (its SHA-256 differs)."""
    csv_path = Path(csv_path)
    side = sidecar_path(csv_path)
    if not side.exists():
        return None
    try:
        doc = json.loads(side.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ValueError(f"{side.name}: the sidecar of {csv_path.name} cannot be read ({type(exc).__name__}: "
                         f"{exc})") from None
    if not isinstance(doc, dict) or doc.get("format") != SIDECAR_FORMAT:
        got = doc.get("format") if isinstance(doc, dict) else type(doc).__name__
        raise ValueError(f"{side.name}: not a sidecar of {csv_path.name} ('format' must be {SIDECAR_FORMAT!r}; "
                         f"got {got!r})")
    try:
        data = csv_path.read_bytes()
    except OSError as exc:
        raise ValueError(f"{csv_path}: cannot be read ({exc.strerror or exc})") from None
    if doc.get("sha256") != _sha256(data):
        raise ValueError(f"{side.name}: written for other contents of {csv_path.name} (its SHA-256 differs); "
                         f"write both again, or delete {side.name}")
    return doc
