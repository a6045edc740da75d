"""What a build of the result files is computed from, and whether the last one can be reused.

:func:`inputs_digest` hashes every input of :func:`vpush_lib.report.results.build_all` for one
:class:`~vpush_lib.report.results.Settings`; after a complete build, :func:`record` keeps it with the
files written in a stamp under ``data/cache`` (ignored by git: a fresh clone always computes), and
:func:`reusable` gives those files back while the digest is unchanged and every file is there.
"""

from __future__ import annotations

import dataclasses
import json
import os
from pathlib import Path

from ..paths import CACHE, relative, resolve

__all__ = ["inputs_digest", "stamp_path", "reusable", "record"]


def inputs_digest(s) -> str:
    """Digest of everything the result files of the settings ``s`` are computed from: the settings,
    every source of the library (:func:`~vpush_lib.provenance.code_digest` of the package: ``.py``,
    ``.c``, ``.csv``), every file of the policies pushed (``s.policy``, ``s.second_policy``, ``s.previous_policy``), the lock
    file, the installed versions and the ``VPUSH_*`` environment (the robot's folder)."""
    from ..provenance import code_digest, file_sha256, params_hash, versions

    policies = {}
    for spec in (s.policy, s.second_policy, s.previous_policy):
        folder = resolve(spec)
        files = sorted(f for f in folder.rglob("*") if f.is_file()) if folder.is_dir() else []
        policies[spec] = {f.relative_to(folder).as_posix(): file_sha256(f) for f in files}
    lock = resolve("requirements.lock")
    return params_hash({"settings": dataclasses.asdict(s), "code": code_digest((".",)), "policies": policies,
                        "lock": file_sha256(lock) if lock.is_file() else None, "versions": versions(),
                        "env": {k: v for k, v in sorted(os.environ.items()) if k.startswith("VPUSH_")}})


def stamp_path(s) -> Path:
    """The stamp of the last complete build with the settings ``s`` (named by their hash)."""
    from ..provenance import params_hash

    return CACHE / "results_stamps" / f"{params_hash(dataclasses.asdict(s))}.json"


def reusable(s, digest: str) -> dict[str, Path | None] | None:
    """``{step: written path or None}`` of the last complete build with ``s`` if its inputs digest
    was ``digest`` and every file it wrote is there; else ``None``."""
    stamp = stamp_path(s)
    if not stamp.is_file():
        return None
    last = json.loads(stamp.read_text())
    paths = {name: (resolve(p) if p else None) for name, p in last.get("done", {}).items()}
    if last.get("inputs") != digest or not paths or not all(p is None or p.is_file() for p in paths.values()):
        return None
    return paths


def record(s, digest: str, done: dict[str, Path | None]) -> Path:
    """Write the stamp of a complete build with ``s``: its inputs ``digest`` and the files ``done``."""
    from ..provenance import write_json

    stamp = stamp_path(s)
    stamp.parent.mkdir(parents=True, exist_ok=True)
    return write_json(stamp, {"inputs": digest, "done": {n: (relative(p) if p is not None else None)
                                                         for n, p in done.items()}})
