"""Files that are either whole or absent, and digests that say whether their contents changed:
the one home of the stored runs' (:mod:`montecarlo.result`), the disk images'
(:mod:`profiles.disk_images`) and the report caches' file handling (DESIGN §3, "Stored results").

Examples
--------
>>> import numpy as np
>>> a = np.arange(3.0)
>>> array_digest(a) == array_digest(a.copy()), array_digest(a) == array_digest(a.astype(np.float32))
(True, False)
>>> array_manifest({"x": a})["x"]["shape"]
[3]
>>> mismatched_arrays({"x": a}, array_manifest({"x": a + 1}))
['x']
"""

from __future__ import annotations

import hashlib
import json
import os
import tempfile
from pathlib import Path

import numpy as np

__all__ = ["atomic_write", "array_digest", "array_manifest", "mismatched_arrays", "files_digest", "save_defined_run",
           "read_defined_run"]


def _file_mode() -> int:
    """The mode ``open()`` gives a new file: 0o666 less the umask (0o644 under the usual 022)."""
    umask = os.umask(0)
    os.umask(umask)
    return 0o666 & ~umask


def atomic_write(path, write) -> None:
    """Write ``path`` through ``write(binary_file)`` into a temporary file beside it, then rename:
    a reader sees the old file or the whole new one, never a part (an interrupted write leaves
    nothing behind)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        os.fchmod(fd, _file_mode())  # mkstemp makes 0600
        with os.fdopen(fd, "wb") as f:
            write(f)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise


def array_digest(a: np.ndarray) -> str:
    """SHA-256 of an array's dtype, shape and bytes (C order)."""
    a = np.ascontiguousarray(a)
    h = hashlib.sha256()
    h.update(str(a.dtype.str).encode())
    h.update(json.dumps(list(a.shape)).encode())
    h.update(a.tobytes())
    return h.hexdigest()


#: hex digits of an array's SHA-256 that a manifest keeps: 64 bits, which no corruption of a file
#: matches by chance (a run file lists about 85 arrays; the full 64 digits were a fifth of its size)
MANIFEST_DIGITS = 16


def array_manifest(arrays: dict) -> dict:
    """{name: {"shape", "dtype", "sha256"}} of ``arrays``, in name order: what a manifest lists
    (``sha256``: the first :data:`MANIFEST_DIGITS` hex digits of :func:`array_digest`)."""
    return {k: {"shape": list(v.shape), "dtype": v.dtype.str, "sha256": array_digest(v)[:MANIFEST_DIGITS]}
            for k, v in sorted(arrays.items())}


def mismatched_arrays(arrays: dict, listed: dict) -> list[str]:
    """Names of ``listed`` (an :func:`array_manifest`, or {name: digest}) whose array is missing
    from ``arrays`` or differs from its digest."""
    def digest(entry):
        return entry["sha256"] if isinstance(entry, dict) else entry

    def matches(a, d) -> bool:  # a listed digest is the whole SHA-256 or its first MANIFEST_DIGITS
        return isinstance(d, str) and len(d) >= MANIFEST_DIGITS and array_digest(a).startswith(d)

    return [k for k, v in listed.items() if k not in arrays or not matches(arrays[k], digest(v))]


def files_digest(paths, salt: str = "") -> str:
    """SHA-256 (16 hex digits) of the names and bytes of ``paths`` in the order given, after
    ``salt``: a cache key that changes whenever one of the files does."""
    h = hashlib.sha256(salt.encode())
    for p in paths:
        p = Path(p)
        h.update(p.name.encode())
        h.update(p.read_bytes())
    return h.hexdigest()[:16]


def save_defined_run(path, definition: dict, arrays: dict, record: dict) -> Path:
    """Write ``arrays`` and a manifest (the run's ``definition``, each array's digest, the run's
    ``record``) as JSON bytes under ``__manifest__`` into one compressed .npz, atomically."""
    man = {"definition": definition, "arrays": array_manifest(arrays), "record": record}
    payload = dict(arrays, __manifest__=np.frombuffer(json.dumps(man, sort_keys=True).encode(), dtype=np.uint8))
    atomic_write(path, lambda f: np.savez_compressed(f, **payload))
    return Path(path)


def read_defined_run(path, definition: dict, what: str, remedy: str) -> tuple[dict, dict]:
    """(arrays, manifest) of a file :func:`save_defined_run` wrote, with ``ValueError`` in one line
    (naming ``what`` and the ``remedy``) when it is missing, unreadable, made from another
    definition than ``definition``, or its arrays do not match their digests."""
    path = Path(path)
    if not path.exists():
        raise ValueError(f"no stored {what} ({path}); {remedy}")
    try:
        with np.load(path, allow_pickle=False) as z:
            arrays = {k: z[k] for k in z.files}
        man = json.loads(arrays.pop("__manifest__").tobytes().decode())
    except (OSError, ValueError, KeyError, UnicodeDecodeError) as exc:
        raise ValueError(f"{path}: unreadable {what} ({type(exc).__name__}: {exc})") from None
    if man.get("definition") != definition:
        have = man.get("definition") or {}
        diff = sorted(k for k in set(definition) | set(have) if definition.get(k) != have.get(k))
        raise ValueError(f"{path}: stored run does not match its definition ({', '.join(diff)} differ); {remedy}")
    bad = mismatched_arrays(arrays, man.get("arrays", {}))
    if bad or set(arrays) != set(man.get("arrays", {})):
        raise ValueError(f"{path}: arrays do not match their checksums ({', '.join(bad) or 'other arrays'})")
    return arrays, man
