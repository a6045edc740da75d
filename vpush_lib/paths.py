"""Where things are: the repository root, paths resolved against it, loud loaders, the lock file.

A chapter runs with any working directory (papermill from the root, Jupyter from ``notebooks/``, a
reader from elsewhere): every relative path parameter is resolved against :data:`ROOT`, never
against the current directory. A chapter whose input file is missing stops with
:class:`MissingInputError`, naming the file and the command that makes it.
"""

from __future__ import annotations

import json
import os
import re
from pathlib import Path
from typing import Any

from .errors import MissingInputError

#: The folder, under a results folder, of the second policy decoded as Table II decodes the shipped one
#: (vpush_lib.report.results.second_policy_tables).
SECOND_DIR = "second_policy"
#: The folder, under a results folder, of the previously shipped policy decoded alike
#: (vpush_lib.report.results.previous_policy_tables).
PREVIOUS_DIR = "previous_policy"
#: Each policy decoded beside Table II: its results folder and the step of build_all that writes it.
BESIDE_STEPS = {SECOND_DIR: "second_policy_tables", PREVIOUS_DIR: "previous_policy_tables"}
__all__ = ["ROOT", "LOCK", "CACHE", "RESULT_CHAPTERS", "SECOND_DIR", "PREVIOUS_DIR", "BESIDE_STEPS", "RESULT_STEPS", "TRAIN_FILES", "MissingInputError", "resolve",
           "resolve_policy", "relative", "command_for", "require", "load_result", "read_lock", "lock_mismatches",
           "installed_from_lock"]

ROOT = Path(__file__).resolve().parents[1]
"""The repository root: the folder holding ``vpush_lib/`` (an editable install, as ``make`` does)."""

LOCK = ROOT / "requirements.lock"
"""Exact versions (Linux x86-64, Python 3.11) that ``make`` installs; ranges stay in pyproject.toml."""

CACHE = ROOT / "data" / "cache"
"""Where the chapters cache decodings (``vpush_lib.report.results.decoded``) and small-setting trials."""

# Which chapter shows each result file; `vpush results` (vpush_lib.report.results) writes them all, and
# book/build.py runs it before it executes the chapters, which only read them.
RESULT_CHAPTERS = {
    "capturability.json": "01_train",
    "fig1.json": "01_train",
    "tsne.json": "03_tsne",
    "table_ii.json": "05_fit_tables",
    "tf_models.json": "05_fit_tables",
    "controller_decoding.json": "05_fit_tables",
    "table_ii_a0_fitted.json": "05_fit_tables",
    "z_gait.json": "05_fit_tables",
    "sensitivity.json": "05_fit_tables",
    "controller_law.json": "05_fit_tables",
    "feasibility.json": "06_feasibility",
    "fig10.json": "06_feasibility",
    "wbc_eval.json": "07_wbc",
    "table_iii.json": "08_human",
    "noise_robustness.json": "08_human",
    # the second and the previous policy, each decoded as Table II decodes the shipped one (a folder of the
    # results folder)
    **{f"{d}/{f}": "05_fit_tables" for d in BESIDE_STEPS
       for f in ("table_ii.json", "tf_models.json", "feasibility.json", "fig10.json")},
}
# The step of `vpush results --only STEP` that writes each result file (vpush_lib.report.results.RESULTS):
# the decoder's four files come from one step.
RESULT_STEPS = {name: BESIDE_STEPS[name.split("/")[0]] if "/" in name else "decoder_tables"
                if name in ("table_ii.json", "tf_models.json", "feasibility.json", "fig10.json")
                else name[:-5] for name in RESULT_CHAPTERS}
TRAIN_FILES = ("model.zip", "vecnormalize.pkl", "provenance.json", "train_state.json", "training_log.csv")


# MissingInputError is defined in vpush_lib.errors (VpushError its base, FileNotFoundError kept) and
# imported above, so that ``vpush_lib.paths.MissingInputError`` still names it.


def resolve(path: str | os.PathLike) -> Path:
    """``path`` as an absolute path: ``~`` expanded, a relative path taken from :data:`ROOT`
    (not from the current directory); an absolute path is returned unchanged."""
    p = Path(path).expanduser()
    return p if p.is_absolute() else ROOT / p


def resolve_policy(spec: str | os.PathLike | None) -> str | None:
    """A policy specification with its path resolved by :func:`resolve`; ``None``, ``"pd"`` and
    ``module:callable`` (no such file under the root) are returned unchanged."""
    if spec is None or str(spec) == "pd":
        return spec if spec is None else str(spec)
    p = resolve(spec)
    if ":" in str(spec) and not p.exists():
        return str(spec)
    return str(p)


def relative(path: str | os.PathLike) -> str:
    """``path`` relative to :data:`ROOT` in POSIX form when it lies inside it (what result files
    record, so they read the same on every machine), else the absolute path."""
    p = resolve(path).resolve()
    try:
        return p.relative_to(ROOT).as_posix()
    except ValueError:
        return str(p)


def command_for(path: str | os.PathLike) -> str:
    """The command that makes the file ``path`` (a result, an evaluation, a training output)."""
    p = resolve(path)
    folder = relative(p.parent)
    key = f"{p.parent.name}/{p.name}" if f"{p.parent.name}/{p.name}" in RESULT_CHAPTERS else p.name
    if key in RESULT_CHAPTERS:
        return (f"`make book` (or `vpush results --only {RESULT_STEPS[key]}`; chapter {RESULT_CHAPTERS[key]} "
                "shows it)")
    if p.name == "evaluation.json":
        return f"`vpush evaluate {folder} --out {relative(p)}`"
    if "decode_" in p.name or p.name == "gait.json":
        return f"`vpush decode POLICY --out {folder}` (the folder's run.json gives its command)"
    if p.name in TRAIN_FILES:
        return f"`vpush train --out {folder}`"
    return "`make book`"


def require(path: str | os.PathLike, command: str | None = None) -> Path:
    """The resolved ``path`` if it is a file, else raise :class:`MissingInputError` naming the
    file and ``command`` (default :func:`command_for`) that makes it."""
    p = resolve(path)
    if not p.is_file():
        raise MissingInputError(f"input file {relative(p)} is missing ({p}); make it with {command or command_for(p)}")
    return p


def load_result(path: str | os.PathLike, command: str | None = None) -> Any:
    """The JSON content of the file ``path`` (relative paths from :data:`ROOT`); a missing file
    raises :class:`MissingInputError` naming it and the command that makes it (see :func:`require`)."""
    return json.loads(require(path, command).read_text())


def read_lock(lock: str | os.PathLike = LOCK) -> dict[str, str]:
    """``{normalised name: exact version}`` of the ``name==version`` lines of a lock file
    (comments and blank lines skipped; names normalised as in PEP 503)."""
    pins = {}
    for line in Path(lock).read_text().splitlines():
        line = line.split("#", 1)[0].split(";", 1)[0].strip()
        if "==" in line:
            name, version = (s.strip() for s in line.split("==", 1))
            pins[re.sub(r"[-_.]+", "-", name).lower()] = version
    return pins


#: :func:`lock_mismatches` per lock file and its state (path, mtime, size): the installed packages do
#: not change within a process, and reading 150 package versions costs 0.5 s (every provenance record).
_MISMATCHES: dict[tuple, dict[str, tuple[str, str | None]]] = {}


def lock_mismatches(lock: str | os.PathLike = LOCK) -> dict[str, tuple[str, str | None]]:
    """``{name: (locked version, installed version or None)}`` for every pin of ``lock`` that the
    running interpreter does not satisfy (a local label such as ``+cpu`` matches its pin, as in pip).
    Computed once per process and state of the lock file (:data:`_MISMATCHES`)."""
    from importlib.metadata import PackageNotFoundError, version

    st = Path(lock).stat()
    key = (str(Path(lock).resolve()), st.st_mtime_ns, st.st_size)
    if key in _MISMATCHES:
        return dict(_MISMATCHES[key])
    bad = {}
    for name, pinned in read_lock(lock).items():
        try:
            have = version(name)
        except PackageNotFoundError:
            bad[name] = (pinned, None)
            continue
        if have != pinned and have.split("+", 1)[0] != pinned:
            bad[name] = (pinned, have)
    _MISMATCHES[key] = bad
    return dict(bad)


def installed_from_lock(lock: str | os.PathLike = LOCK) -> bool:
    """Whether every package pinned in ``lock`` is installed at its exact version (False when
    the lock file is absent, as in a wheel install without the repository)."""
    return Path(lock).is_file() and not lock_mismatches(lock)
