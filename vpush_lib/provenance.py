"""Provenance and atomic files: every result carries seed, git revision, versions and parameters."""

from __future__ import annotations

import contextlib
import hashlib
import json
import math
import os
import platform
import subprocess
import tempfile
from datetime import datetime, timezone
from importlib import metadata
from pathlib import Path
from typing import Any, Iterator

import numpy as np

from .paths import installed_from_lock

_PACKAGES = ("numpy", "pybullet", "gymnasium", "stable-baselines3", "sb3-contrib", "torch", "cvxpy",
             "osqp", "daqp", "pin", "scikit-learn", "pandas", "pyarrow")


def git_revision(root: str | os.PathLike | None = None) -> str:
    """``git describe``-style revision of the checkout (``-dirty`` when modified), or ``'unknown'``."""
    root = Path(root) if root else Path(__file__).resolve().parent.parent
    try:
        rev = subprocess.run(["git", "rev-parse", "HEAD"], cwd=root, capture_output=True, text=True,
                             timeout=10, check=True).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=root,
                               capture_output=True, text=True, timeout=10).stdout.strip()
        return rev + ("-dirty" if dirty else "")
    except Exception:  # noqa: BLE001 - no git, no repository
        return "unknown"


def versions() -> dict[str, str]:
    """Installed versions of the libraries the results depend on."""
    out = {"python": platform.python_version()}
    for name in _PACKAGES:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            pass
    return out


def provenance(params: dict[str, Any], seed: int | None = None, revision: str | None = None,
               **extra: Any) -> dict[str, Any]:
    """A provenance record: parameters, seed, git revision (``revision``, default the tree now),
    versions, whether they are the lock file's (``requirements.lock``), machine, UTC time."""
    return {
        "created_utc": datetime.now(timezone.utc).isoformat(timespec="seconds"),
        "seed": seed,
        "git_revision": revision or git_revision(),
        "versions": versions(),
        "installed_from_lock": installed_from_lock(),
        "machine": {"cores": os.cpu_count(), "platform": platform.platform()},
        "params": to_jsonable(params),
        **to_jsonable(extra),
    }


def to_jsonable(obj: Any) -> Any:
    """Convert numpy values, dataclasses, paths and tuples into JSON-friendly values; NaN and
    infinities become ``null`` (strict JSON, which other tools' parsers accept)."""
    if hasattr(obj, "__dataclass_fields__"):
        return {k: to_jsonable(getattr(obj, k)) for k in obj.__dataclass_fields__}
    if isinstance(obj, dict):
        return {str(k): to_jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [to_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, (np.floating, np.integer, np.bool_)):
        obj = obj.item()
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    if isinstance(obj, Path):
        return str(obj)
    return obj


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; rename it onto ``path`` only if the block succeeds."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    os.chmod(tmp, 0o644)
    tmp_path = Path(tmp)
    try:
        yield tmp_path
        os.replace(tmp_path, path)
    finally:
        if tmp_path.exists():
            tmp_path.unlink()


def write_json(path: str | os.PathLike, obj: Any) -> Path:
    """Write ``obj`` as indented JSON, atomically."""
    with atomic_path(path) as tmp:
        tmp.write_text(json.dumps(to_jsonable(obj), indent=2, sort_keys=False) + "\n")
    return Path(path)


def file_sha256(path: str | os.PathLike) -> str:
    """SHA-256 of a file's bytes."""
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def params_hash(obj: Any) -> str:
    """Short stable hash of JSON-serialisable parameters (cache keys)."""
    return hashlib.sha256(json.dumps(to_jsonable(obj), sort_keys=True).encode()).hexdigest()[:16]
