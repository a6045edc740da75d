"""Keyed trial tables: a collected table is reused only when its key matches what the current code
and settings would produce, and never when it is stale or damaged.

A table is a Parquet file ``<kind>_<key>.parquet`` (``trials`` for a policy's, ``controller_trials``
for the engineered controller's) whose key hashes everything the rows depend on: the collection
settings, the policy's digest and the digest of the code that shapes a trial
(:func:`vpush_lib.trials.rollouts.cache_key`). Its provenance (the schema metadata ``vpush``) repeats
the key, the row count and the parts of the key, so that a table can be checked and a mismatch
explained:

* :func:`reusable`: the table of a key, checked (:func:`check_table`), or ``None`` when there is
  none or ``VPUSH_FRESH=1`` (``make book FRESH=1``) asks to collect everything anew (once per
  build: a table the build has collected is reused, :func:`fresh_since`);
* :func:`check_table`: raises :class:`TrialTableError` naming the file when it cannot be read (a
  truncated or corrupt file) or when its recorded key or row count is not the file's;
* :func:`why_collect`: one line saying why a table is collected (no table for this policy; the code
  digest, the settings or the policy changed; a fresh build), with the expected time;
* :func:`supersede`: when a table is written, the tables it replaces (the same policy and role under
  another key) removed, so that a rebuild on new trials takes the old table out of the tree in the
  same commit; :func:`prune`: the tables of a folder that a given list does not name, removed;
* :func:`catalogue`: what each table of a folder is (what produced it, its rows and its size), the
  list ``data/README.md`` shows (:func:`vpush_lib.report.readme.trials_block`).
"""

from __future__ import annotations

import json
import os
import time
from datetime import datetime
from pathlib import Path
from typing import Any, Iterable

import pyarrow.parquet as pq

from ..errors import InputError

__all__ = ["FRESH_ENV", "TrialTableError", "fresh", "fresh_since", "table_meta", "check_table", "reusable", "why_collect", "supersede", "prune", "catalogue"]

#: The environment variable that makes every collection start anew (``make book FRESH=1``): each
#: table is collected once in the build, then reused like any table whose key matches.
FRESH_ENV = "VPUSH_FRESH"


class TrialTableError(InputError):
    """A trial table that cannot be used: unreadable (truncated, corrupt) or not what its name says."""


def fresh() -> bool:
    """Whether ``VPUSH_FRESH`` asks for every table to be collected anew."""
    return fresh_since() is not None


def fresh_since() -> float | None:
    """With ``VPUSH_FRESH`` set, the time (s since the epoch) the fresh build began: a table created
    since then was collected by this build and is reused; ``None`` without it. A flag (``1``) is
    replaced by the time of the first call in this process's environment, so that the processes the
    build starts (the chapters' kernels) share its beginning and collect nothing twice."""
    value = os.environ.get(FRESH_ENV, "").strip()
    if value in ("", "0"):
        return None
    try:
        since = float(value)
    except ValueError:
        since = 0.0
    if since < 1e9:  # a flag, not yet a time
        since = time.time()
        os.environ[FRESH_ENV] = repr(since)
    return since


def table_meta(path: str | os.PathLike) -> dict[str, Any]:
    """The provenance recorded in a table's schema metadata (``{}`` where it has none); raises
    :class:`TrialTableError` naming the file where its footer cannot be read."""
    try:
        meta = pq.read_schema(path).metadata or {}
    except Exception as exc:  # pyarrow raises ArrowInvalid / OSError on a truncated or foreign file
        raise TrialTableError(f"{path}: not a readable Parquet trial table ({exc}); delete it to collect anew") from exc
    return json.loads(meta.get(b"vpush", b"{}"))


def check_table(path: str | os.PathLike, key: str) -> Path:
    """``path`` when it is a complete table of ``key``: its footer reads, its provenance records
    ``key`` and as many rows as it holds, and every row group reads. Otherwise
    :class:`TrialTableError` naming the file and what is wrong."""
    path = Path(path)
    meta = table_meta(path)
    if meta.get("cache_key") != key:
        raise TrialTableError(f"{path}: records key {meta.get('cache_key')!r}, its name says {key!r}; delete it to "
                              "collect anew")
    try:
        f = pq.ParquetFile(path)
        rows = f.metadata.num_rows
        for i in range(f.num_row_groups):  # every page decodes (a damaged page fails here, not in a decoder)
            f.read_row_group(i)
    except Exception as exc:
        raise TrialTableError(f"{path}: a row group cannot be read ({exc}); delete it to collect anew") from exc
    if "n_rows" in meta and int(meta["n_rows"]) != rows:
        raise TrialTableError(f"{path}: holds {rows} rows, its provenance records {meta['n_rows']}; delete it to "
                              "collect anew")
    return path


def reusable(folder: str | os.PathLike, kind: str, key: str) -> Path | None:
    """The checked table ``folder/<kind>_<key>.parquet`` (:func:`check_table`), or ``None`` where there
    is none or, in a fresh build (:func:`fresh_since`), where it was created before the build began."""
    path = Path(folder) / f"{kind}_{key}.parquet"
    if not path.is_file():
        return None
    since = fresh_since()
    if since is not None and _created_s(table_meta(path)) < int(since):  # created_utc is whole seconds
        return None
    return check_table(path, key)


def _created_s(meta: dict[str, Any]) -> float:
    """A table's ``created_utc`` (s since the epoch); ``-inf`` where it records none."""
    try:
        return datetime.fromisoformat(meta["created_utc"]).timestamp()
    except (KeyError, TypeError, ValueError):
        return float("-inf")


def why_collect(folder: str | os.PathLike, kind: str, parts: dict[str, Any], label: str, n_trials: int,
                s_per_trial: float | None = None) -> str:
    """One line: why ``n_trials`` trials of ``label`` are collected, and about how long it takes.

    ``parts``: what the key hashes (``policy_digest``, ``code_digest``, ``settings``), compared with the
    tables of ``kind`` in ``folder``: the one with the same policy and settings (the table a new code
    replaces), else the newest with the same policy, says which of code and settings changed;
    otherwise the policy did (or there was none); with ``VPUSH_FRESH=1``, a fresh build. ``s_per_trial``:
    seconds per trial (default: that table's own rate, else 1.3 s, this machine's per-core rate for a
    3.5 s trial)."""
    metas = []
    for f in sorted(Path(folder).glob(f"{kind}_*.parquet"), key=lambda p: p.stat().st_mtime, reverse=True):
        try:
            metas.append(table_meta(f))
        except TrialTableError:
            continue
    same = [m for m in metas if m.get("policy_digest") == parts.get("policy_digest")]
    # the table this one replaces: the policy's with the same settings, else its newest
    ref = next((m for m in same if m.get("settings") == parts.get("settings")), same[0]) if same else (metas[0] if metas else {})
    if fresh():
        reason = "a fresh build (VPUSH_FRESH=1)"
    elif same:
        changed = [name for name, k in (("code digest", "code_digest"), ("settings", "settings"))
                   if ref.get(k) != parts.get(k)]
        reason = (" and ".join(changed) or "key") + " changed"
    else:
        reason = "no table for this policy" if not metas else "the policy changed"
    n_old = (ref.get("params") or {}).get("n_trials")
    if s_per_trial is None and n_old and ref.get("wall_time_s"):
        s_per_trial = float(ref["wall_time_s"]) / float(n_old)  # that table's own rate
    rate = 1.3 if s_per_trial is None else s_per_trial
    minutes = max(1, round(n_trials * rate / 60.0))
    return f"trials for {label}: {reason}, collecting {n_trials} trials, about {minutes} min"


def supersede(folder: str | os.PathLike, kind: str, new: str | os.PathLike) -> list[Path]:
    """Remove the tables of ``kind`` in ``folder`` that the table ``new`` replaces: those of the same
    policy (provenance ``policy``, and for the engineered controller its ``controller`` settings) and
    the same ``role`` (the policy's path compared from its ``data/`` on, so a table collected in another
    checkout is the same source; ``pelvis``, ``off_com`` or ``unpushed``: :attr:`~vpush_lib.trials.rollouts.CollectConfig.role`) under another key, so that a rebuild on new trials takes the old table out of the tree in the same commit.
    Unreadable tables are left for :func:`check_table` to report. Returns the removed paths."""
    new = Path(new)
    meta = table_meta(new)
    gone = []
    for f in sorted(Path(folder).glob(f"{kind}_*.parquet")):
        if f.resolve() == new.resolve():
            continue
        try:
            old = table_meta(f)
        except TrialTableError:
            continue
        same_policy = _repo_relative(str(old.get("policy"))) == _repo_relative(str(meta.get("policy")))  # any checkout
        if same_policy and all(old.get(k) == meta.get(k) for k in ("role", "controller")):  # the same source and role
            f.unlink()
            gone.append(f)
    return gone


def prune(folder: str | os.PathLike, used: Iterable[str | os.PathLike], kinds=("trials", "controller_trials")) -> list[Path]:
    """Remove the tables of ``kinds`` in ``folder`` that are not among ``used``; returns the removed paths."""
    keep = {Path(p).resolve() for p in used}
    gone = []
    for kind in kinds:
        for f in sorted(Path(folder).glob(f"{kind}_*.parquet")):
            if f.resolve() not in keep:
                f.unlink()
                gone.append(f)
    return gone


def _repo_relative(name: str) -> str:
    """A policy recorded by its absolute path (``<checkout>/data/policy/model.zip``) from its ``data/``
    on (``data/policy/model.zip``): the checkout it was collected in is not the reader's."""
    return "data/" + name.split("/data/", 1)[1] if os.path.isabs(name) and "/data/" in name else name


def catalogue(folder: str | os.PathLike, kinds=("trials", "controller_trials")) -> list[dict[str, Any]]:
    """One record per table of ``kinds`` in ``folder``, sorted by file name: ``file``, ``kind``, what
    produced it (``source``: the policy's name, or the engineered controller), its ``role``
    (:attr:`~vpush_lib.trials.rollouts.CollectConfig.role`), ``n_trials`` and ``impulse_max_ns`` (the
    collection settings: the largest impulse drawn, per force direction where the draw was matched to
    the policy), ``rows``, ``bytes``, ``wall_time_s`` (the collection's) and
    ``git_revision``. Each table is checked first (:func:`check_table`): a damaged one raises
    :class:`TrialTableError` naming it."""
    out = []
    for kind in kinds:
        for f in Path(folder).glob(f"{kind}_*.parquet"):
            key = f.stem.removeprefix(f"{kind}_")
            check_table(f, key)
            meta = table_meta(f)
            params = meta.get("params") or {}
            by_dir, rng = params.get("impulse_max_by_direction_ns"), params.get("impulse_range_ns")
            out.append({
                "file": f.name, "kind": kind,
                "source": _repo_relative(meta.get("policy") or ("engineered controller" if kind == "controller_trials" else "?")),
                "role": meta.get("role", "pelvis"), "n_trials": params.get("n_trials"),
                "impulse_max_ns": list(by_dir) if by_dir else (rng[1] if rng else None),
                "rows": int(meta.get("n_rows", pq.ParquetFile(f).metadata.num_rows)), "bytes": f.stat().st_size,
                "wall_time_s": meta.get("wall_time_s"), "git_revision": meta.get("git_revision"),
            })
    return sorted(out, key=lambda r: r["file"])
