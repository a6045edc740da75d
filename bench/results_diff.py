"""Which numbers moved between two builds of ``data/results``: every JSON file compared leaf by leaf,
its provenance aside (``created_utc``, ``git_revision``, ``versions``, ``installed_from_lock``,
``machine``). Issue 48 asks a fresh clone's ``make book`` for byte-identical numbers; issue 49 asks
a refactor to change no result, or to say which number moved and why.

    python bench/results_diff.py OLD_DIR NEW_DIR [--out bench/results/results_diff.json]

The file written lists, per result file, ``identical`` or the moved leaves (path, old, new; at
most ``--max-leaves`` per file, with the count of the rest) and the leaves only one side has.
Exits 0 whatever moved: this measures, it does not judge.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
from pathlib import Path
from typing import Any, Iterator

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from vpush_lib.provenance import provenance, write_json  # noqa: E402

#: Top-level keys that say when, where and from what revision a file was made, not what it holds.
PROVENANCE_KEYS = ("created_utc", "git_revision", "versions", "installed_from_lock", "machine")


def leaves(obj: Any, path: str = "") -> Iterator[tuple[str, Any]]:
    """Every scalar of a JSON document with its path (``a.b[3].c``)."""
    if isinstance(obj, dict):
        for k in sorted(obj):
            yield from leaves(obj[k], f"{path}.{k}" if path else str(k))
    elif isinstance(obj, list):
        for i, v in enumerate(obj):
            yield from leaves(v, f"{path}[{i}]")
    else:
        yield path, obj


def same(a: Any, b: Any) -> bool:
    """Equal as JSON scalars; two NaNs are the same number."""
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    return a == b


def diff_file(old: Path, new: Path, max_leaves: int) -> dict[str, Any]:
    """The moved, removed and added leaves of one result file, provenance aside."""
    a, b = (json.loads(p.read_text()) for p in (old, new))
    for d in (a, b):
        for k in PROVENANCE_KEYS:
            d.pop(k, None)
    la, lb = dict(leaves(a)), dict(leaves(b))
    moved = [(p, la[p], lb[p]) for p in la if p in lb and not same(la[p], lb[p])]
    only_old = sorted(set(la) - set(lb))
    only_new = sorted(set(lb) - set(la))
    out: dict[str, Any] = {"identical": not (moved or only_old or only_new), "n_leaves": len(lb),
                           "n_moved": len(moved), "n_only_old": len(only_old), "n_only_new": len(only_new)}
    if moved:
        out["moved"] = [{"path": p, "old": o, "new": n} for p, o, n in moved[:max_leaves]]
    if only_old:
        out["only_old"] = only_old[:max_leaves]
    if only_new:
        out["only_new"] = only_new[:max_leaves]
    return out


def diff_dirs(old: Path, new: Path, max_leaves: int = 40) -> dict[str, Any]:
    """:func:`diff_file` for every ``*.json`` under either folder (relative paths)."""
    names = sorted({p.relative_to(old).as_posix() for p in old.rglob("*.json")}
                   | {p.relative_to(new).as_posix() for p in new.rglob("*.json")})
    files: dict[str, Any] = {}
    for name in names:
        po, pn = old / name, new / name
        if not po.exists() or not pn.exists():
            files[name] = {"identical": False, "missing_in": "old" if not po.exists() else "new"}
        else:
            files[name] = diff_file(po, pn, max_leaves)
    return {"n_files": len(files), "n_identical": sum(f["identical"] for f in files.values()),
            "identical": [n for n, f in files.items() if f["identical"]],
            "differ": [n for n, f in files.items() if not f["identical"]], "files": files}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("old", type=Path)
    ap.add_argument("new", type=Path)
    ap.add_argument("--out", type=Path, default=Path("bench/results/results_diff.json"))
    ap.add_argument("--max-leaves", type=int, default=40)
    ap.add_argument("--note", default="", help="what the two builds are (kept in the file)")
    a = ap.parse_args(argv)
    for name in ("old", "new"):
        if not getattr(a, name).is_dir():
            ap.error(f"{name}: {getattr(a, name)} is not a folder of result files")
    if a.max_leaves < 1:
        ap.error(f"--max-leaves must be >= 1, got {a.max_leaves}")
    d = diff_dirs(a.old, a.new, a.max_leaves)
    where = {name: os.path.relpath(getattr(a, name).resolve(), ROOT) for name in ("old", "new")}  # no machine path
    write_json(a.out, {**provenance(params={**where, "note": a.note}), **d})
    print(f"{d['n_identical']} of {d['n_files']} result files identical apart from provenance; "
          f"differ: {', '.join(d['differ']) or 'none'} -> {a.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
