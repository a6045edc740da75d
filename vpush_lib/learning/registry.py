"""The run registry: one ``run.json`` per run folder, read into one table.

``vpush train`` writes ``run.json`` in its output folder (:func:`vpush_lib.learning.trpo.write_run_record`):
``id`` (a descriptive name), ``purpose``, ``verdict`` (one sentence with the measured numbers and
the file they come from), ``parent`` (the folder the run started from, or ``None``), ``commands``
(one ``{"at_timesteps", "argv"}`` per training segment; the first segment of a resumed run) and
``revisions`` (``{"at_timesteps", "revision"}``: the git revision of each segment). The study's
runs live in ``data/runs/<folder>/``; the shipped policy's record is ``data/policy/run.json``.
"""

from __future__ import annotations

import json
import os
import shlex
from pathlib import Path

from ..paths import ROOT

__all__ = ["REQUIRED", "COLUMNS", "read_run", "load_runs"]

REQUIRED = ("id", "purpose", "verdict", "parent", "commands", "revisions")
"""Keys every ``run.json`` must hold."""

COLUMNS = ("id", "folder", "parent", "purpose", "verdict", "command", "segments", "revision",
           "timesteps", "wall_h", "training_log")
"""Columns of :func:`load_runs`, in order."""


def read_run(path: str | os.PathLike) -> dict:
    """The record of one ``run.json`` file; ``ValueError`` naming the file if it is not a JSON
    object or lacks one of :data:`REQUIRED`, or if ``commands`` is not a list."""
    path = Path(path)
    try:
        rec = json.loads(path.read_text())
    except json.JSONDecodeError as err:
        raise ValueError(f"{path}: not valid JSON ({err})") from None
    if not isinstance(rec, dict):
        raise ValueError(f"{path}: a run record must be a JSON object")
    missing = [k for k in REQUIRED if k not in rec]
    if missing:
        raise ValueError(f"{path}: run record lacks {missing}")
    if not isinstance(rec["commands"], list):
        raise ValueError(f"{path}: 'commands' must be a list of {{at_timesteps, argv}}")
    return rec


def _rel(p: Path, root: Path) -> str:
    try:
        return p.resolve().relative_to(root.resolve()).as_posix()
    except ValueError:
        return str(p)


def load_runs(root: str | os.PathLike = ROOT, include_shipped: bool = True):
    """The registry as a ``pandas.DataFrame``, one row per ``<root>/data/runs/*/run.json`` (sorted by
    folder), plus ``<root>/data/policy/run.json`` first when it exists and ``include_shipped``.

    Columns (:data:`COLUMNS`): ``id``; ``folder`` (relative to ``root``); ``parent``, ``purpose``,
    ``verdict`` as recorded; ``command`` (the first segment's command line, a string); ``segments``
    (the number of commands); ``revision`` (the last segment's git revision); ``timesteps`` and
    ``wall_h`` (steps trained and wall-clock hours, from the folder's ``train_state.json`` or else
    ``provenance.json``); ``training_log`` (the folder's ``training_log.csv`` relative to ``root``).
    What a folder lacks (no parent, no log, no training state as in a decode-only folder) is a
    missing value (``pandas.isna``). A malformed record raises ``ValueError`` naming its file
    (:func:`read_run`); ids must be unique (``ValueError`` naming both files)."""
    import pandas as pd

    root = Path(root)
    files = sorted((root / "data" / "runs").glob("*/run.json"))
    shipped = root / "data" / "policy" / "run.json"
    if include_shipped and shipped.is_file():
        files.insert(0, shipped)
    rows, seen = [], {}
    for f in files:
        rec = read_run(f)
        if rec["id"] in seen:
            raise ValueError(f"run id {rec['id']!r} appears in both {seen[rec['id']]} and {f}")
        seen[rec["id"]] = f
        folder = f.parent
        state = next((json.loads(p.read_text()) for p in (folder / "train_state.json", folder / "provenance.json")
                      if p.is_file()), {})
        steps = state.get("timesteps", state.get("total_timesteps"))
        wall = state.get("wall_s", state.get("wall_time_s"))
        cmds, revs = rec["commands"], rec["revisions"] or []
        log = folder / "training_log.csv"
        rows.append({
            "id": rec["id"], "folder": _rel(folder, root), "parent": rec["parent"], "purpose": rec["purpose"],
            "verdict": rec["verdict"],
            "command": shlex.join(cmds[0]["argv"]) if cmds and cmds[0].get("argv") else None,
            "segments": len(cmds), "revision": revs[-1].get("revision") if revs else None,
            "timesteps": float(steps) if steps is not None else float("nan"),
            "wall_h": float(wall) / 3600.0 if wall is not None else float("nan"),
            "training_log": _rel(log, root) if log.is_file() else None,
        })
    return pd.DataFrame(rows, columns=list(COLUMNS))
