"""Push trials from a policy, written as one Parquet table (one row per 25 Hz time step).

A trial starts at rest, is pushed once (impulse, direction, link), and runs until
``duration_s`` or a fall. Trials are grouped in fixed chunks of ``chunk_size`` consecutive ids, each
run in a fresh environment and seeded by its trial id, so the data are identical whichever backend
(joblib processes or a Dask cluster) and however many workers run them.

Schema (:data:`SCHEMA`): trial parameters and outcome, then per step ``t`` (s); CoM position,
velocity and acceleration ``com_*``, ``com_v*``, ``com_a*`` (m, m/s, m/s^2, world frame); CoP
``cop_x``, ``cop_y`` (m); sole centres and velocities ``{left,right}_foot_{x,y,z,vx,vy,vz}``;
centroidal angular momentum ``L_{x,y,z}`` (kg m^2/s); contact flags and normal forces
``contact_{left,right}``, ``force_{left,right}`` (N); the action ``a_0..a_10`` and, for network
policies, the actor's activations ``n_0..n_{K-1}`` (float16, on every ``activations_every``-th trial,
NaN elsewhere).
"""

from __future__ import annotations

import json
import os
import shutil
import sys
import time
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from ..errors import MissingInputError, ParameterError
from ..learning import policies
from ..learning.presets import get_preset
from ..origins import origins
from ..provenance import TRIAL_CODE, atomic_path, code_digest, params_hash, provenance
from ..settings import FULL
from ..sim.pushes import PUSH_LINKS, Push
from . import store

__all__ = ["TRIAL_COLUMNS", "STEP_COLUMNS", "SCHEMA", "CollectConfig", "trial_pushes", "run_trial", "step_row",
           "trial_env", "run_chunk", "trial_frame", "cache_key", "collect", "run_chunks", "partial_dir", "joblib_frames", "write_parquet", "read_trials",
           "read_provenance", "key_parts", "key_settings", "direction_max_ns"]

TRIAL_COLUMNS = ["trial_id", "impulse_ns", "direction_deg", "link", "push_time_s", "survived", "fell_at_s",
                 "status"]
STEP_COLUMNS = (["t", "com_x", "com_y", "com_z", "com_vx", "com_vy", "com_vz", "com_ax", "com_ay", "com_az",
                 "cop_x", "cop_y"]
                + [f"{s}_foot_{c}" for s in ("left", "right") for c in ("x", "y", "z", "vx", "vy", "vz")]
                + ["L_x", "L_y", "L_z", "contact_left", "contact_right", "force_left", "force_right"]
                + [f"a_{i}" for i in range(11)])
SCHEMA = TRIAL_COLUMNS + STEP_COLUMNS


@origins(
    paper=("n_trials", "impulse_range_ns"),  # Sec. III-A: 2000 trials over 0-210 N s (vpush_lib.settings)
    study=("sagittal_fraction", "pelvis_fraction", "push_time_s", "push_duration_s", "duration_s", "grid"),
    run=("seed", "chunk_size", "n_jobs", "activations_every"),
    addition=("impulse_max_by_direction_ns",),  # trials matched to what the decoded policy survives (issue 47)
)
@dataclass
class CollectConfig:
    """What to collect.

    Attributes:
        n_trials: number of pushes (>= 1). impulse_range_ns: uniform impulse draw (N s, within [0, 1000]).
        sagittal_fraction: share of pushes straight forward or backward (the rest: any direction).
        pelvis_fraction: share of pushes on the pelvis (the rest: torso, thighs, shins). 1 by default:
            the study's test pushes act close to the CoM (Sec. IV-A: the human pushes were
            "analogous to those applied to robots during DRL testing"), where the decoded point
            mass is struck; 0 gives the off-CoM set decoded beside them (``report.results``).
        push_time_s: push start; push_duration_s: its length; duration_s: trial length (s).
        grid: the first trials sweep a regular grid of impulses (forward/backward) before random draws.
        activations_every: keep actor activations on every k-th trial (0: none) to bound the file size.
    """

    n_trials: int = field(default=FULL.n_trials, metadata={"help": "number of pushes"})
    impulse_range_ns: tuple[float, float] = field(default=FULL.impulse_range_ns, metadata={
        "help": ("smallest impulse (N s)", "largest impulse (N s)"), "flag": ("impulse-min", "impulse-max")})
    seed: int = field(default=FULL.seed, metadata={"help": "random seed of the push draws"})
    sagittal_fraction: float = FULL.sagittal_fraction
    pelvis_fraction: float = FULL.pelvis_fraction
    push_time_s: float = 0.3
    push_duration_s: float = 0.1
    duration_s: float = FULL.duration_s
    grid: int = 44
    chunk_size: int = 25
    n_jobs: int = field(default=-1, metadata={"help": "local worker processes (-1: all cores)"})
    activations_every: int = 8
    impulse_max_by_direction_ns: tuple[float, float, float, float] | None = None

    @property
    def role(self) -> str:
        """What the table is for, beside its policy (:func:`vpush_lib.trials.store.supersede` replaces a
        table only by one of the same role): ``"unpushed"`` (every impulse 0: the noise floor's
        stance), ``"pelvis"`` (the decoded pushes) or ``"off_com"`` (pushes on the torso and legs)."""
        if self.impulse_max_by_direction_ns is None and self.impulse_range_ns[1] == 0.0:
            return "unpushed"
        return "pelvis" if self.pelvis_fraction >= 1.0 else "off_com"

    def pushed_after(self, settle_s: float) -> "CollectConfig":
        """This configuration with its pushes at ``settle_s`` (s after the reset) at the earliest and
        each trial lengthened by the same shift, so that the window after the push is unchanged: a
        push before the robot has settled from its reset lands in that transient, which the decoder
        would read as the response."""
        if not 0.0 <= settle_s <= 30.0:
            raise ParameterError(f"settle_s={settle_s!r} out of range: allowed [0, 30] s")
        shift = max(0.0, float(settle_s) - self.push_time_s)
        return replace(self, push_time_s=self.push_time_s + shift, duration_s=self.duration_s + shift)

    def off_com(self, n_trials: int) -> "CollectConfig":
        """The set pushed off the CoM that is decoded beside these trials: ``n_trials`` pushes, each
        on the torso, a thigh or a shin (``pelvis_fraction`` 0, no pelvis grid), over the same
        impulses, drawn with the next seed."""
        return replace(self, n_trials=n_trials, pelvis_fraction=0.0, grid=0, seed=self.seed + 1)

    def validate(self) -> None:
        lo, hi = self.impulse_range_ns
        checks = [
            ("n_trials", 1 <= self.n_trials <= 1_000_000, "[1, 1000000]"),
            ("impulse_range_ns", 0.0 <= lo <= hi <= 1000.0, "0 <= min <= max <= 1000 N s"),
            ("sagittal_fraction", 0.0 <= self.sagittal_fraction <= 1.0, "[0, 1]"),
            ("pelvis_fraction", 0.0 <= self.pelvis_fraction <= 1.0, "[0, 1]"),
            ("duration_s", self.push_time_s + self.push_duration_s < self.duration_s <= 60.0,
             "(push end, 60] s"),
            ("chunk_size", self.chunk_size >= 1, ">= 1"),
            ("grid", self.grid >= 0, ">= 0"),
            ("activations_every", self.activations_every >= 0, ">= 0"),
            ("impulse_max_by_direction_ns", self.impulse_max_by_direction_ns is None
             or (len(self.impulse_max_by_direction_ns) == 4
                 and all(lo < float(j) <= 1000.0 for j in self.impulse_max_by_direction_ns)),
             "None or 4 values (force forward, left, backward, right) in (min impulse, 1000] N s"),
        ]
        for name, ok, allowed in checks:
            if not ok:
                raise ParameterError(f"CollectConfig.{name}={getattr(self, name)!r} out of range: allowed {allowed}")


def direction_max_ns(by_direction: tuple[float, float, float, float], direction_deg: float) -> float:
    """The largest impulse (N s) of a push in force direction ``direction_deg``, interpolated linearly
    in the angle between the four named directions' values ``by_direction`` (force forward 0 deg,
    left 90, backward 180, right 270)."""
    a = float(direction_deg) % 360.0
    i = int(a // 90.0) % 4
    w = (a - 90.0 * (a // 90.0)) / 90.0
    return float(by_direction[i] + w * (by_direction[(i + 1) % 4] - by_direction[i]))


def trial_pushes(cfg: CollectConfig) -> list[Push]:
    """The pushes of all trials, a pure function of the configuration (seeded). With
    ``impulse_max_by_direction_ns`` each impulse is drawn uniform between the smallest impulse and
    its direction's largest (:func:`direction_max_ns`) instead of over ``impulse_range_ns``, from the
    same random numbers."""
    cfg.validate()
    rng = np.random.default_rng(cfg.seed)
    lo, hi = cfg.impulse_range_ns
    by_dir = cfg.impulse_max_by_direction_ns
    others = [link for link in PUSH_LINKS if link != "pelvis"]
    pushes = []
    n_grid = min(cfg.grid, cfg.n_trials)
    for i in range(n_grid):
        frac = (i // 2) / max(n_grid // 2 - 1, 1)
        direction = 0.0 if i % 2 == 0 else 180.0
        top = hi if by_dir is None else direction_max_ns(by_dir, direction)
        pushes.append(Push(lo + (top - lo) * frac, direction, "pelvis", cfg.push_time_s, cfg.push_duration_s))
    for _ in range(cfg.n_trials - n_grid):
        u = float(rng.random()) if by_dir is not None else None
        impulse = float(rng.uniform(lo, hi)) if by_dir is None else 0.0
        if rng.random() < cfg.sagittal_fraction:
            direction = 0.0 if rng.random() < 0.5 else 180.0
        else:
            direction = float(rng.uniform(0.0, 360.0))
        if by_dir is not None:
            impulse = lo + u * (direction_max_ns(by_dir, direction) - lo)
        link = "pelvis" if rng.random() < cfg.pelvis_fraction else others[int(rng.integers(len(others)))]
        pushes.append(Push(impulse, direction, link, cfg.push_time_s, cfg.push_duration_s))
    return pushes


def run_trial(env, policy, push: Push, trial_id: int, duration_s: float, keep_activations: bool) -> dict[str, Any]:
    """One trial; returns ``{"rows": [...], "acts": array or None, "trial": {...}}``."""
    obs, info = env.reset(seed=trial_id, options={"pushes": [push]})
    rows, acts = [], []
    status, fell_at = "ok", float("nan")
    n_steps = int(round(duration_s * env.config.policy_hz))
    for _ in range(n_steps):
        try:
            action = policy(obs)
        except Exception as exc:  # a failing policy is recorded, not dropped
            status = f"policy_error: {type(exc).__name__}: {exc}"[:200]
            break
        obs, _, terminated, _, info = env.step(np.clip(np.nan_to_num(action), -1, 1))
        if keep_activations and policy.last_activations is not None:
            acts.append(policy.last_activations.astype(np.float32))
        rows.append(step_row(info, action))
        if terminated:
            status = "diverged" if info.get("blown_up") else "fell"
            fell_at = float(info["t"])
            break
    trial = dict(trial_id=trial_id, impulse_ns=push.impulse_ns, direction_deg=push.direction_deg, link=push.link,
                 push_time_s=push.time_s, survived=(status == "ok"), fell_at_s=fell_at, status=status)
    return {"rows": rows, "acts": np.array(acts) if acts else None, "trial": trial}


def step_row(info: dict[str, Any], action) -> list[float]:
    lf, rf, lv, rv = info["left_foot"], info["right_foot"], info["left_foot_vel"], info["right_foot_vel"]
    cop = info["cop"]
    return ([info["t"], *info["com"], *info["com_vel"], *info["com_acc"], cop[0], cop[1], *lf, *lv, *rf, *rv,
             *info["angular_momentum"], float(info["contact"][0]), float(info["contact"][1]),
             *info["contact_force"]] + list(np.asarray(action, dtype=float)))


def trial_env(env_kwargs: dict[str, Any]):
    """The environment of a policy's trials: the study's :class:`ValkyriePushEnv` with ``env_kwargs``,
    or, where ``env_kwargs["preset"]`` is ``"lab"``, the lab preset's
    (:class:`~vpush_lib.envs.lab.LabPushEnv`, its episode ``episode_s`` long, no training pushes)."""
    kw = dict(env_kwargs)
    return get_preset(kw.pop("preset", None)).trial_env(**kw)


def run_chunk(policy_spec: str | None, env_kwargs: dict[str, Any], pushes: list[Push], first_id: int,
              duration_s: float, activations_every: int) -> pd.DataFrame:
    """Run consecutive trials ``first_id, first_id + 1, ...`` in a fresh environment."""

    policy = policies.load(policy_spec)
    env = trial_env(env_kwargs)
    frames = []
    try:
        for k, push in enumerate(pushes):
            tid = first_id + k
            keep = activations_every > 0 and tid % activations_every == 0
            res = run_trial(env, policy, push, tid, duration_s, keep)
            frames.append(trial_frame(res, policy.n_activations))
    finally:
        env.close()
    return pd.concat(frames, ignore_index=True)


def trial_frame(res: dict[str, Any], n_acts: int) -> pd.DataFrame:
    rows = res["rows"]
    df = pd.DataFrame(rows, columns=STEP_COLUMNS) if rows else pd.DataFrame(
        [[np.nan] * len(STEP_COLUMNS)], columns=STEP_COLUMNS)
    trial = pd.DataFrame([res["trial"]] * len(df))
    df = pd.concat([trial.reset_index(drop=True), df.reset_index(drop=True)], axis=1)
    df[STEP_COLUMNS] = df[STEP_COLUMNS].astype(np.float32)
    df["t"] = df["t"].astype(np.float64)
    if n_acts:
        acts = res["acts"]
        block = np.full((len(df), n_acts), np.nan, dtype=np.float16)  # enough for t-SNE, half the bytes
        if acts is not None and len(acts) == len(df):
            block[:] = acts
        df = pd.concat([df, pd.DataFrame(block, columns=[f"n_{i}" for i in range(n_acts)])], axis=1)
    return df


def key_settings(cfg: CollectConfig) -> dict[str, Any]:
    """The collection settings a key hashes: all but ``n_jobs``, and the per-direction range only
    where it is set (so that the keys of tables collected before it existed stand)."""
    c = asdict(cfg)
    c.pop("n_jobs")
    if c.get("impulse_max_by_direction_ns") is None:
        c.pop("impulse_max_by_direction_ns", None)
    return c


def cache_key(policy_digest: str, cfg: CollectConfig, env_kwargs: dict[str, Any]) -> str:
    """Hash of everything the data depend on: the policy, the settings and the code that shapes a
    trial (:func:`~vpush_lib.provenance.code_digest` of :data:`~vpush_lib.provenance.TRIAL_CODE`)."""
    c = key_settings(cfg)
    return params_hash({"policy": policy_digest, "cfg": c, "env": env_kwargs, "schema": 1,
                        "code": code_digest(TRIAL_CODE)})


def key_parts(policy_digest: str, cfg: CollectConfig, env_kwargs: dict[str, Any]) -> dict[str, Any]:
    """The parts of :func:`cache_key`, recorded in a table's provenance so that a mismatch can be
    explained (:func:`vpush_lib.trials.store.why_collect`): ``policy_digest``, ``code_digest`` and
    ``settings`` (the collection settings but ``n_jobs``, and the environment's)."""
    c = key_settings(cfg)
    return {"policy_digest": policy_digest, "code_digest": code_digest(TRIAL_CODE),
            "settings": params_hash({"cfg": c, "env": env_kwargs})}


def collect(policy_spec: str | os.PathLike | None, cfg: CollectConfig = CollectConfig(),
            out_dir: str | os.PathLike = "data/trials", scheduler: str | Any | None = None,
            progress: bool = True, use_cache: bool = True) -> Path:
    """Collect ``cfg.n_trials`` trials into ``out_dir/trials_<hash>.parquet`` and return the path.

    ``scheduler``: a Dask scheduler address (or ``distributed.Client``) to run the chunks there;
    otherwise joblib with ``cfg.n_jobs`` local processes. A cached file with the same hash is reused.
    Each chunk of ``cfg.chunk_size`` trials is kept as it lands in ``out_dir/.partial/<hash>/``
    (:func:`partial_dir`), so that an interrupted collection resumes where it stopped; the folder
    goes once the table is written. Trials are deterministic per id, so a resumed table equals an
    uninterrupted one.
    """
    from tqdm.auto import tqdm


    cfg.validate()
    spec = None if policy_spec is None else str(policy_spec)
    policy = policies.load(spec)
    env_kwargs = get_preset(policy.preset).trial_env_kwargs(policy, cfg.duration_s + 1.0)  # each in its own (trial_env)
    key = cache_key(policy.digest, cfg, env_kwargs)
    out = Path(out_dir) / f"trials_{key}.parquet"
    found = store.reusable(out_dir, "trials", key) if use_cache else None  # checked: never a stale or damaged table
    if found is not None:
        return found
    parts = key_parts(policy.digest, cfg, env_kwargs)
    print(store.why_collect(out_dir, "trials", parts, str(spec or "pd"), cfg.n_trials), file=sys.stderr)
    t_start = time.time()
    pushes = trial_pushes(cfg)
    chunks = [(i, pushes[i:i + cfg.chunk_size]) for i in range(0, len(pushes), cfg.chunk_size)]
    args = [(spec, env_kwargs, ch, first, cfg.duration_s, cfg.activations_every) for first, ch in chunks]
    bar = tqdm(total=len(pushes), desc="trials", unit="trial", disable=not progress)
    partial = partial_dir(out_dir, key)
    frames = run_chunks(run_chunk, args, [(first, len(ch)) for first, ch in chunks], partial, cfg.n_jobs, bar,
                        scheduler)
    bar.close()
    data = pd.concat(frames, ignore_index=True)
    data["link"] = data["link"].astype("category")
    meta = provenance(asdict(cfg), seed=cfg.seed, policy=policy.name,
                      env_kwargs=env_kwargs, cache_key=key, n_rows=len(data), wall_time_s=time.time() - t_start,
                      role=cfg.role, **parts,
                      workers=(cfg.n_jobs if scheduler is None else "dask"))
    write_parquet(data, out, meta)
    shutil.rmtree(partial, ignore_errors=True)  # the table is whole: its chunks go
    store.supersede(out_dir, "trials", out)  # the table it replaces leaves the tree
    return out


def run_chunks(fn, args: list[tuple], chunks: list[tuple[int, int]], partial: Path, n_jobs: int, bar,
               scheduler=None) -> list[pd.DataFrame]:
    """``fn(*a)`` for each ``a`` of ``args``, one per chunk ``(first trial id, trials)`` of ``chunks``,
    resumable: a chunk already kept in ``partial`` is read back, each new one is kept there as it
    lands (atomically) before the next; ``bar`` (tqdm) advances by its trials. On ``scheduler`` (a
    Dask address or ``distributed.Client``), else on ``n_jobs`` local processes
    (:func:`joblib_frames`). Returns the chunks' frames in order."""
    frames: list[pd.DataFrame | None] = [_read_chunk(partial, first) for first, _ in chunks]
    todo = [i for i, f in enumerate(frames) if f is None]
    if len(todo) < len(chunks):
        print(f"resuming: {len(chunks) - len(todo)} of {len(chunks)} chunks already collected in {partial}",
              file=sys.stderr)
        bar.update(sum(n for (_, n), f in zip(chunks, frames) if f is not None))

    def keep(i: int, df: pd.DataFrame) -> None:  # chunk i landed: kept on disk, then in memory
        partial.mkdir(parents=True, exist_ok=True)
        with atomic_path(partial / f"chunk_{chunks[i][0]:07d}.parquet") as tmp:
            df.to_parquet(tmp, index=False)
        frames[i] = df
        bar.update(chunks[i][1])

    if scheduler is not None:
        from distributed import Client, as_completed

        client = scheduler if isinstance(scheduler, Client) else Client(scheduler)
        futures = {client.submit(fn, *args[i], pure=False): i for i in todo}
        for fut in as_completed(futures):
            keep(futures[fut], fut.result())
        if not isinstance(scheduler, Client):
            client.close()
    else:
        joblib_frames(fn, [args[i] for i in todo], n_jobs, lambda j, df: keep(todo[j], df))
    return frames  # type: ignore[return-value]


def partial_dir(out_dir: str | os.PathLike, key: str) -> Path:
    """Where the chunks of the table ``key`` are kept while it is collected: ``out_dir/.partial/<key>``."""
    return Path(out_dir) / ".partial" / key


def _read_chunk(partial: Path, first: int) -> pd.DataFrame | None:
    """The kept chunk starting at trial ``first``, or ``None`` (absent, or unreadable: collected again)."""
    path = partial / f"chunk_{first:07d}.parquet"
    if not path.is_file():
        return None
    try:
        return pd.read_parquet(path)
    except Exception:  # a torn file (the write is atomic, but a disk can fail): run the chunk again
        return None


def joblib_frames(fn, args: list[tuple], n_jobs: int, on_done) -> list:
    """``fn(*a)`` for each ``a`` of ``args`` on ``n_jobs`` local processes (joblib, loky), in order;
    ``on_done(i, result)`` as chunk ``i`` lands. Returns the results."""
    from joblib import Parallel, delayed

    out = []
    if len(args) <= 1 or n_jobs == 1:  # one chunk (or one process): in the calling process, no worker to start
        results = (fn(*a) for a in args)
    else:
        results = Parallel(n_jobs=n_jobs, return_as="generator", backend="loky")(delayed(fn)(*a) for a in args)
    for i, res in enumerate(results):
        on_done(i, res)
        out.append(res)
    return out


def write_parquet(df: pd.DataFrame, path: Path, meta: dict[str, Any]) -> Path:
    """Atomic Parquet write with the provenance JSON in the schema metadata (key ``vpush``)."""
    table = pa.Table.from_pandas(df, preserve_index=False)
    table = table.replace_schema_metadata({**(table.schema.metadata or {}), b"vpush": json.dumps(meta).encode()})
    with atomic_path(path) as tmp:
        pq.write_table(table, tmp, compression="zstd", compression_level=9)
    return path


def read_trials(path: str | os.PathLike, columns: list[str] | None = None) -> pd.DataFrame:
    """Read a trial file (or the newest ``trials_*.parquet`` in a folder)."""
    path = Path(path)
    if path.is_dir():
        files = sorted(path.glob("trials_*.parquet"), key=lambda f: f.stat().st_mtime)
        if not files:
            raise MissingInputError(f"no trials_*.parquet in {path}")
        path = files[-1]
    return pd.read_parquet(path, columns=columns)


def read_provenance(path: str | os.PathLike) -> dict[str, Any]:
    """The provenance stored in a trial file's metadata."""
    meta = pq.read_schema(path).metadata or {}
    return json.loads(meta.get(b"vpush", b"{}"))
