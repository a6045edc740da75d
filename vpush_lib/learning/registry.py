"""The run registry: one ``run.json`` per run folder, read into one table.

``vpush train`` writes ``run.json`` in its output folder (:func:`vpush_lib.learning.trpo.write_run_record`):
``id`` (a descriptive name), ``purpose``, ``verdict`` (one sentence with the measured numbers and
the file they come from), ``parent`` (the id of the run it started from, or ``None``; an older record's
own spelling of it is kept in ``parent_recorded_as``), ``commands``
(one ``{"at_timesteps", "argv"}`` per training segment; the first segment of a resumed run) and
``revisions`` (``{"at_timesteps", "revision"}``: the git revision of each segment). The study's
runs live in ``data/runs/<folder>/`` (the folder's name is the run's short alias); the shipped
policy's record is ``data/policy/run.json``. :func:`write_index` writes the generated index
``data/runs/index.json`` (:func:`run_index`).
"""

from __future__ import annotations

import json
import os
import shlex
from pathlib import Path

from ..errors import InputError, MissingInputError, OutputExistsError
from ..paths import ROOT, TRAIN_FILES
from ..provenance import write_json
from ..sim.pushes import TRAINING_LINKS

__all__ = ["REQUIRED", "COLUMNS", "SHIP_FILES", "INDEX", "read_run", "load_runs", "folder_of", "parent_id", "run_index",
           "write_index", "protocol_summary", "ship", "shipped_id"]

#: The generated run index (:func:`write_index`), relative to the repository.
INDEX = "data/runs/index.json"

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
        raise InputError(f"{path}: not valid JSON ({err})") from None
    if not isinstance(rec, dict):
        raise InputError(f"{path}: a run record must be a JSON object")
    missing = [k for k in REQUIRED if k not in rec]
    if missing:
        raise InputError(f"{path}: run record lacks {missing}")
    if not isinstance(rec["commands"], list):
        raise InputError(f"{path}: 'commands' must be a list of {{at_timesteps, argv}}")
    return rec


def _rel(p: Path, root: Path) -> str:
    try:
        return p.resolve().relative_to(root.resolve()).as_posix()
    except ValueError:
        return str(p)


def load_runs(root: str | os.PathLike = ROOT, include_shipped: bool = True):
    """The registry as a ``pandas.DataFrame``, one row per ``<root>/data/runs/*/run.json`` (sorted by
    folder), plus ``<root>/data/policy/run.json`` first when it exists and ``include_shipped``, unless
    it is a run's record shipped whole (:func:`ship` of a run at its end; the run's folder stands for it).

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
    if include_shipped and shipped.is_file() and not _shipped_whole(shipped, files):
        files.insert(0, shipped)
    rows, seen = [], {}
    for f in files:
        rec = read_run(f)
        if rec["id"] in seen:
            raise InputError(f"run id {rec['id']!r} appears in both {seen[rec['id']]} and {f}")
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


def _shipped_whole(shipped: Path, files: list[Path]) -> bool:
    """Whether ``data/policy/run.json`` is a run's own record copied whole (:func:`ship` of a run at
    its end): then the run's folder stands for it in the registry. A different record under the same
    id is an error (two runs, one id)."""
    rec = json.loads(shipped.read_text())
    for f in files:
        other = json.loads(f.read_text())
        if other.get("id") == rec.get("id"):
            if other != rec:
                raise InputError(f"run id {rec.get('id')!r} appears in both {shipped} and {f} with different records")
            return True
    return False


def shipped_id(root: str | os.PathLike = ROOT) -> str | None:
    """The registry id of the shipped policy (``data/policy/run.json``'s), ``None`` if none is shipped."""
    f = Path(root) / "data" / "policy" / "run.json"
    return read_run(f)["id"] if f.is_file() else None


def folder_of(run_id: str, root: str | os.PathLike = ROOT) -> Path | None:
    """The folder whose ``run.json`` has id ``run_id`` (``data/runs/<alias>`` or ``data/policy``), or a
    folder named ``run_id`` under ``data/runs`` (an alias); ``None`` if there is none."""
    root = Path(root)
    for f in [root / "data" / "policy" / "run.json", *sorted((root / "data" / "runs").glob("*/run.json"))]:
        if f.is_file() and json.loads(f.read_text()).get("id") == run_id:
            return f.parent
    alias = root / "data" / "runs" / run_id
    return alias if (alias / "run.json").is_file() else None


def parent_id(init_from: str | None) -> str | None:
    """The registry id of the run a training starts from: ``init_from``'s ``run.json`` id (a run folder),
    the id of a ``run:<id>[@<steps>]`` spec, else ``init_from`` as given (``None`` from scratch)."""
    if not init_from:
        return None
    if init_from.startswith(RUN_PREFIX):
        return init_from[len(RUN_PREFIX):].split("@")[0]
    for cand in (Path(init_from), ROOT / init_from):
        if (cand / "run.json").is_file():
            return json.loads((cand / "run.json").read_text()).get("id", init_from)
    return init_from


def run_index(root: str | os.PathLike = ROOT) -> list[dict]:
    """One row per registered run (:func:`load_runs`, the shipped policy first): ``id``, ``alias`` (its
    folder's name), ``folder``, ``parent`` (an id, or ``None``), ``revision`` (its last segment's),
    ``purpose``, ``verdict`` and ``shipped``: ``"shipped"`` for the record of :func:`shipped_id` (in
    ``data/policy``, or the run folder shipped whole), ``"parent of the shipped checkpoint"`` for the run
    a shipped checkpoint comes from, else ``"no"``. ``ValueError`` when a
    parent names no registered id."""
    runs = load_runs(root)
    ids = set(runs["id"])
    ship_id = shipped_id(root)
    shipped = runs.loc[runs["id"] == ship_id, "parent"]
    ship_parent = shipped.iloc[0] if len(shipped) and runs.loc[runs["id"] == ship_id, "folder"].iloc[0] == "data/policy" else None
    rows = []
    for r in runs.itertuples():
        parent = None if r.parent is None or (isinstance(r.parent, float) and r.parent != r.parent) else r.parent
        if parent is not None and parent not in ids:
            raise InputError(f"{r.folder}/run.json: parent {parent!r} is no registered run id")
        rows.append({"id": r.id, "alias": Path(r.folder).name, "folder": r.folder, "parent": parent,
                     "revision": r.revision, "purpose": r.purpose, "verdict": r.verdict,
                     "shipped": "shipped" if r.id == ship_id else
                     "parent of the shipped checkpoint" if r.id == ship_parent else "no"})
    return rows


def write_index(root: str | os.PathLike = ROOT) -> Path:
    """Write :func:`run_index` to :data:`INDEX` under ``root`` (atomically); returns its path."""
    path = Path(root) / INDEX
    write_json(path, {"runs": run_index(root)})
    return path


#: The commit from which training pushes hit the pelvis and torso only by default (before it, 5 % of
#: pushes went to each shin and thigh): a run whose provenance names no ``link_weights`` used the
#: default of its revision.
PROTOCOL_LINKS_REVISION = "e6a86ba877eed7c57a24d52e73f50440bb4cce70"


def _default_links(prov: dict) -> dict | None:
    """The link weights a run without explicit ``link_weights`` trained with: :data:`TRAINING_LINKS`
    when every revision it ran at descends from :data:`PROTOCOL_LINKS_REVISION` (``git
    merge-base --is-ancestor``), ``None`` (unknown: an older default) otherwise."""
    import subprocess

    revs = [r.get("revision") for r in prov.get("git_revisions") or [{"revision": prov.get("git_revision")}]]
    for rev in revs:
        rev = (rev or "").removesuffix("-dirty")
        if not rev:
            return None
        try:
            ok = subprocess.run(["git", "-C", str(ROOT), "merge-base", "--is-ancestor", PROTOCOL_LINKS_REVISION, rev],
                                capture_output=True, timeout=10).returncode == 0
        except (OSError, subprocess.SubprocessError):
            return None
        if not ok:
            return None
    return dict(TRAINING_LINKS)


#: How records name a run trained outside the repository: ``run:<id>`` (``run:<id>@<steps>``: a checkpoint).
RUN_PREFIX = "run:"


def run_folder(spec: str | None, near: str | os.PathLike) -> Path | None:
    """A run's parent folder as recorded (``init_from``), else the registry's copy of it:
    ``data/runs/<id>`` for a parent recorded by run id (``run:<id>``, or ``run:<id>@<steps>`` for a
    checkpoint of it, a run trained outside the repository), else the ``parent`` of the run's own
    ``run.json`` (a copy of the parent taken under another name). A recorded folder whose ``run.json``
    names another run than that ``parent`` is passed over: ``data/policy`` holds whichever run is
    shipped now, not the one the child started from."""
    if not spec:
        return None
    near = Path(near)
    if spec.startswith(RUN_PREFIX):
        cands = [ROOT / "data" / "runs" / spec[len(RUN_PREFIX):].split("@")[0].split("/")[0]]
    else:
        cands = [Path(spec), near / spec, ROOT / spec, ROOT / "data" / "runs" / Path(spec).name]
    parent = json.loads((near / "run.json").read_text()).get("parent") if (near / "run.json").is_file() else None
    if parent:
        cands = [c for c in cands if not (c / "run.json").is_file()
                 or json.loads((c / "run.json").read_text()).get("id") == parent]
        by_id = folder_of(parent, ROOT)
        cands += [by_id] if by_id is not None else [ROOT / parent]
    for cand in cands:
        if (cand / "provenance.json").is_file():
            return cand
    raise MissingInputError(f"init_from={spec!r}: no provenance.json there nor in data/runs/{Path(spec).name}")


def _repo_relative(folder: Path) -> str:
    """``folder`` relative to the repository when inside it (records carry no machine path)."""
    try:
        return Path(folder).resolve().relative_to(ROOT.resolve()).as_posix()
    except ValueError:
        return RUN_PREFIX + Path(folder).name


def protocol_summary(folder: str | os.PathLike) -> dict:
    """What the policy in ``folder`` was trained under, over its whole chain of runs (``init_from``
    parents, followed through their ``provenance.json``): the push links and their weights (the
    schedule's ``link_weights``, else :data:`vpush_lib.sim.pushes.TRAINING_LINKS`), whether any run
    started episodes from the engineered controller's states (``reference_prob > 0``), drop starts,
    observation noise, and per run and in total the policy steps and training hours. Issue 20's
    protocol check: no controller-derived start, no push below the torso, the training time."""
    chain, folder = [], Path(folder)
    seen = set()
    while folder is not None and folder.resolve() not in seen:
        seen.add(folder.resolve())
        prov = json.loads((folder / "provenance.json").read_text())
        params = prov.get("params", {})
        env = params.get("env", {}) or {}
        links = (params.get("pushes") or {}).get("link_weights") or _default_links(prov)
        chain.append({"folder": _repo_relative(folder), "timesteps": int(prov.get("total_timesteps") or 0),
                      "wall_h": float(prov.get("wall_time_s") or 0.0) / 3600.0,
                      "push_links": None if links is None else dict(links),
                      "reference_prob": float(env.get("reference_prob", 0.0) or 0.0),
                      "reference_states": env.get("reference_states"),
                      "drop_prob": float(env.get("drop_prob", 0.0) or 0.0),
                      "obs_noise_std": float(env.get("obs_noise_std", 0.0) or 0.0),
                      "init_from": params.get("init_from")})
        folder = run_folder(params.get("init_from"), folder)
    return {"chain": chain,
            "push_links": None if any(c["push_links"] is None for c in chain)
            else sorted({k for c in chain for k in c["push_links"]}),
            "controller_derived_starts": any(c["reference_prob"] > 0 for c in chain),
            "drop_starts": any(c["drop_prob"] > 0 for c in chain),
            "total_timesteps": sum(c["timesteps"] for c in chain),
            "total_training_h": sum(c["wall_h"] for c in chain)}


#: What a shipped policy folder holds: the training files, its run record and its evaluation.
SHIP_FILES = (*TRAIN_FILES, "run.json", "evaluation.json")


def ship(run: str | os.PathLike, policy_dir: str | os.PathLike, archive: str | os.PathLike) -> dict:
    """Make the run in folder ``run`` the shipped policy in ``policy_dir``: the policy now there is
    first copied whole into ``archive`` (a ``data/runs/<id>`` folder, which must not exist), then
    :data:`SHIP_FILES` are copied from ``run`` (all must exist: evaluate the run first), and the
    copied ``provenance.json`` gains a ``protocol`` key, :func:`protocol_summary` of ``run`` (its
    chain of parents), the training record itself unchanged. Returns that summary."""
    import shutil

    run, policy_dir, archive = Path(run), Path(policy_dir), Path(archive)
    missing = [f for f in SHIP_FILES if not (run / f).is_file()]
    if missing:
        raise MissingInputError(f"ship: {run} lacks {missing} (vpush evaluate writes evaluation.json)")
    if archive.exists():
        raise OutputExistsError(f"ship: archive={archive} exists; name a new data/runs/<id> folder")
    summary = protocol_summary(run)
    if policy_dir.exists():
        shutil.copytree(policy_dir, archive)
    policy_dir.mkdir(parents=True, exist_ok=True)
    for f in SHIP_FILES:
        shutil.copy2(run / f, policy_dir / f)
    prov = json.loads((policy_dir / "provenance.json").read_text())
    prov["protocol"] = summary
    write_json(policy_dir / "provenance.json", prov)
    return summary
