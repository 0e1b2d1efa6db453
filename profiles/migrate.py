"""``python -m profiles.migrate [--dry-run]``: bring every stored reference to today's format,
once, without tracing, and say what changed in each file.

The format changes it carries out (docs/changes.md, "The store"):

- a ``plane_nee`` tally recorded before its ``method`` field existed gains ``"method":
  "per-bin"``, the estimator every such run used (the reader no longer supplies it);
- the manifest lists each array's digest by its first 16 hex digits (``bssrdf_ref.storage``);
- weight windows are kept compactly (:meth:`montecarlo.Result.with_compact_windows`): a window
  its technique computes again from the run's inputs is kept as the technique's configuration
  and a fingerprint, a learnt one as float32 bounds.

The inputs hash and the checksums of the arrays are written again for the changed manifest; the
tallies, the totals and the error bars are the run's, bit for bit. A file in another old form
(``options.splitting`` for the technique, a target recorded before totals were part of it) is
not migrated: the script names it and exits 2, and ``make references`` traces it again.
A file that is already in today's format is left as it is.
"""

from __future__ import annotations

import argparse
import sys

from bssrdf_ref.storage import MANIFEST_DIGITS
from montecarlo.result import Result, read_run_files

from .catalogue import scene, scene_names
from .store import DATA_DIR, reference_path

__all__ = ["migrate_file", "main"]


def _legacy_fields(man: dict) -> list[str]:
    """Patch the old fields of a manifest in place that a rule reads exactly; the change of each."""
    changes = []
    nee = man.get("tallies", {}).get("plane_nee")
    if nee is not None and "method" not in nee:
        nee["method"] = "per-bin"
        changes.append("plane_nee.method = 'per-bin' written out")
    return changes


def _refuse_unknown_forms(man: dict, path) -> None:
    opts = man.get("options", {})
    if "splitting" in opts and "variance" not in opts:
        raise ValueError(f"{path}: the technique is recorded as options.splitting (an older form); trace it again")
    if opts.get("target") is not None and "total_error" not in opts["target"]:
        raise ValueError(f"{path}: the target was recorded before totals were part of it; trace it again")


def migrate_file(name: str, data_dir=DATA_DIR, write: bool = True) -> list[str]:
    """Migrate the stored reference of scene ``name``; the changes made (``[]``: already current)."""
    path = reference_path(name, data_dir)
    man, arrays = read_run_files(path)
    _refuse_unknown_forms(man, path)
    changes = _legacy_fields(man)
    # a patched manifest's inputs hash was taken without the field; save() writes it again
    res = Result.from_manifest(man, arrays, path, check_inputs_hash=not changes)
    compact = res.with_compact_windows(scene(name).variance)
    kept, learnt = _window_changes(res, compact)
    if any(len(v["sha256"]) > MANIFEST_DIGITS for v in man["arrays"].values()):
        changes.append(f"array digests listed to {MANIFEST_DIGITS} hex digits")
    if kept:
        changes.append(f"{kept} window(s) kept as their configuration")
    if learnt:
        changes.append(f"{learnt} learnt window(s) kept as float32")
    if changes and write:
        before = path.stat().st_size + path.with_suffix(".json").stat().st_size
        compact.save(path)
        after = path.stat().st_size + path.with_suffix(".json").stat().st_size
        changes.append(f"{before / 1e3:.0f} kB -> {after / 1e3:.0f} kB")
    return changes


def _window_changes(old: Result, new: Result) -> tuple[int, int]:
    """(windows now kept as their configuration, windows now kept as float32) between two runs."""
    def count(res, key):
        return sum(1 for rec in res.stats.get("windows") or [] if key in rec)

    return (count(new, "configuration") - count(old, "configuration"), count(new, "stored_digest") - count(old, "stored_digest"))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m profiles.migrate", description=__doc__.split("\n\n")[0])
    ap.add_argument("--dry-run", action="store_true", help="say what would change, write nothing")
    args = ap.parse_args(argv)
    changed = 0
    try:
        for name in (n for n in scene_names() if reference_path(n, DATA_DIR).exists()):
            changes = migrate_file(name, DATA_DIR, write=not args.dry_run)
            if changes:
                changed += 1
                print(f"{name}: " + "; ".join(changes))
    except ValueError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(f"{changed} file(s) {'to migrate' if args.dry_run else 'migrated'}; the rest already current")
    return 0


if __name__ == "__main__":
    sys.exit(main())
