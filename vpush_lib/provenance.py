"""Provenance and atomic files: every result carries seed, git revision, versions and parameters."""

from __future__ import annotations

import contextlib
import hashlib
import json
import math
import os
import pickle
import platform
import subprocess
import tempfile
from datetime import datetime, timezone
from importlib import metadata
from pathlib import Path
from typing import Any, Iterator

import numpy as np

from .errors import MissingInputError
from .paths import installed_from_lock

__all__ = ["TRIAL_CODE", "CONTROLLER_CODE", "FIT_CODE", "code_digest", "git_revision", "cpu_model", "versions", "provenance", "to_jsonable", "atomic_path", "write_json", "file_sha256",
           "params_hash", "MOVED_MODULES", "load_pickle"]

_PACKAGES = ("numpy", "pybullet", "gymnasium", "stable-baselines3", "sb3-contrib", "torch", "cvxpy",
             "osqp", "daqp", "pin", "scikit-learn", "pandas", "pyarrow")

#: Where each module of the flat layout (before the subpackages by paper stage) lives now: pickles
#: made before the move (``data/cache/fit_*.pkl``, a run's ``resume_state.pkl``) name their classes
#: by the old module, and :func:`load_pickle` reads them through this table.
MOVED_MODULES = {
    "vpush_lib.robot": "vpush_lib.sim.robot",
    "vpush_lib.limits": "vpush_lib.sim.limits",
    "vpush_lib.pushes": "vpush_lib.sim.pushes",
    "vpush_lib.env": "vpush_lib.envs.push_env",
    "vpush_lib.reference_states": "vpush_lib.envs.reference_states",
    "vpush_lib.trpo": "vpush_lib.learning.trpo",
    "vpush_lib.policies": "vpush_lib.learning.policies",
    "vpush_lib.evaluate": "vpush_lib.learning.evaluate",
    "vpush_lib.registry": "vpush_lib.learning.registry",
    "vpush_lib.rollouts": "vpush_lib.trials.rollouts",
    "vpush_lib.strategies": "vpush_lib.trials.strategies",
    "vpush_lib.mjmpc": "vpush_lib.decoding.mjmpc",
    "vpush_lib.step_optimizer": "vpush_lib.decoding.step_optimizer",
    "vpush_lib.fitting": "vpush_lib.experiments.a0_fitted",
    "vpush_lib.decoding.fitting": "vpush_lib.experiments.a0_fitted",
    "vpush_lib.decoding.a0_fitted": "vpush_lib.experiments.a0_fitted",
    "vpush_lib.decoding.sensitivity": "vpush_lib.experiments.sensitivity",
    "vpush_lib.decoding.synthetic": "vpush_lib.decoding.validation.synthetic",
    "vpush_lib.decoding.reference_trials": "vpush_lib.decoding.validation.reference_trials",
    "vpush_lib.decoding.validation": "vpush_lib.decoding.validation.ladder",
    "vpush_lib.tsne": "vpush_lib.decoding.tsne",
    "vpush_lib.gait": "vpush_lib.decoding.gait",
    "vpush_lib.decoder": "vpush_lib.decoding.decoder",
    "vpush_lib.synthetic": "vpush_lib.decoding.validation.synthetic",
    "vpush_lib.feasibility": "vpush_lib.decoding.feasibility",
    "vpush_lib.wbc": "vpush_lib.control.wbc",
    "vpush_lib.controller": "vpush_lib.control.controller",
    "vpush_lib.controller_trials": "vpush_lib.control.controller_trials",
    "vpush_lib.capturability": "vpush_lib.control.capturability",
    "vpush_lib.human": "vpush_lib.human.loaders",
    "vpush_lib.human_surrogate": "vpush_lib.human.surrogate",
    "vpush_lib.plots": "vpush_lib.report.plots",
    "vpush_lib.snapshots": "vpush_lib.report.snapshots",
    "vpush_lib.notebook": "vpush_lib.report.notebook",
    "vpush_lib.report": "vpush_lib.report.readme",
}


class _MovedModulesUnpickler(pickle.Unpickler):
    def find_class(self, module, name):
        return super().find_class(MOVED_MODULES.get(module, module), name)


def load_pickle(fh) -> Any:
    """``pickle.load(fh)`` that also reads pickles written before the subpackage layout
    (:data:`MOVED_MODULES`)."""
    return _MovedModulesUnpickler(fh).load()


#: Folders of outputs: a result file being rewritten does not make the code that writes it "modified";
#: nor does a trial table a build collects anew and the old one it supersedes (``data/trials``, each
#: table keyed by the code that shaped it).
OUTPUT_DIRS = ("data/results", "data/trials", "bench/results")


def git_revision(root: str | os.PathLike | None = None) -> str:
    """``git describe``-style revision of the checkout (``-dirty`` when a tracked file outside
    :data:`OUTPUT_DIRS` is modified), or ``'unknown'``. A build that rewrites ``data/results`` file
    by file, or recollects a trial table, stays at its clean revision to the last file."""
    root = Path(root) if root else Path(__file__).resolve().parent.parent
    try:
        rev = subprocess.run(["git", "rev-parse", "HEAD"], cwd=root, capture_output=True, text=True,
                             timeout=10, check=True).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no", "--", ".",
                                *(f":(exclude){d}" for d in OUTPUT_DIRS)], cwd=root,
                               capture_output=True, text=True, timeout=10).stdout.strip()
        return rev + ("-dirty" if dirty else "")
    except Exception:  # noqa: BLE001 - no git, no repository
        return "unknown"


def cpu_model() -> str:
    """The CPU's model name (``/proc/cpuinfo``; else ``platform.processor()``): floating-point results
    of chaotic rollouts may differ between CPUs (numba and BLAS pick kernels for the host)."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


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
        "machine": {"cores": os.cpu_count(), "platform": platform.platform(), "cpu": cpu_model()},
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


#: The sources that shape a trial: the simulator (and its compiled PD), the environments, the policy
#: wrapper and the trial loop. A cache of trials is keyed by their digest (:func:`code_digest`).
TRIAL_CODE: tuple[str, ...] = ("sim", "envs", "learning/policies.py", "learning/presets.py", "trials/rollouts.py",
                               "data/table1.csv")
#: The engineered controller's trials also depend on the controller and its QP, and on the MJMPC and
#: the step optimiser it plans with (tests/test_layering.py checks that the key names every module
#: the trial loop imports).
CONTROLLER_CODE: tuple[str, ...] = TRIAL_CODE + ("control", "decoding/mjmpc.py", "decoding/step_optimizer.py")
#: A fit also depends on the decoding code.
FIT_CODE: tuple[str, ...] = ("decoding", "experiments")


def code_digest(parts: tuple[str, ...], root: str | os.PathLike | None = None) -> str:
    """Short SHA-256 of the source files under ``parts`` (paths relative to the ``vpush_lib`` package,
    folders taken whole: their ``.py``, ``.c`` and ``.csv`` files), names and bytes, in sorted order: a
    cache keyed by it is rebuilt whenever the code that made it changes, not only its parameters."""
    base = Path(root) if root is not None else Path(__file__).resolve().parent
    files = []
    for part in parts:
        path = base / part
        if path.is_dir():
            files += [f for f in path.rglob("*") if f.suffix in (".py", ".c", ".csv") and f.is_file()]
        elif path.is_file():
            files.append(path)
        else:
            raise MissingInputError(f"code_digest: {part!r} is not under {base}")
    h = hashlib.sha256()
    for f in sorted(set(files)):
        h.update(f.relative_to(base).as_posix().encode() + b"\0" + f.read_bytes() + b"\0")
    return h.hexdigest()[:16]


def params_hash(obj: Any) -> str:
    """Short stable hash of JSON-serialisable parameters (cache keys)."""
    return hashlib.sha256(json.dumps(to_jsonable(obj), sort_keys=True).encode()).hexdigest()[:16]
