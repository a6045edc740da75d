"""TRPO push-recovery training (paper Sec. II-A, eqs. 1-3), a thin layer over ``sb3_contrib.TRPO``.

Read top to bottom: the environment the policy trains in, the network, the curriculum, the
checkpoints, then :func:`train`.

* Actor and critic: MLPs 100-50-25 with ReLU (the authors' lab), i.e. the 175 actor neurons of
  the t-SNE of Fig. 7; a Gaussian policy head on top.
* TRPO (eq. 3): KL trust region ``target_kl``; critic regression (eq. 2); GAE(gamma, lambda).
* Observations and rewards normalised by ``VecNormalize``; its statistics are saved with the model.
* Push curriculum: the largest random impulse grows by ``level_step_ns`` whenever the last
  ``window`` episodes survived at a rate >= ``promote_rate`` and shrinks by the same step when
  they survived at < ``demote_rate``. The window must be long: with 16 episodes, a policy that
  survives half its pushes passes a 75 % rule by chance every few hundred episodes, and a first
  run climbed to 250 N s that way while withstanding 50 N s.
* Resumable: each checkpoint holds the model (with optimiser state), the normaliser, the
  curriculum state, the CSV log and a provenance JSON.
"""

from __future__ import annotations

import csv
import json
import os
import sys
import time
from collections import deque
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import MissingInputError, ParameterError, ResumeMismatchError
from ..provenance import atomic_path, file_sha256, git_revision, load_pickle, provenance, to_jsonable, write_json
from .presets import get_preset
from .train_config import TrainConfig, env_config_for_training, lab_train_config, preset_config

__all__ = ["MODEL_FILE", "NORM_FILE", "STATE_FILE", "LOG_FILE", "PROV_FILE", "RESUME_FILE", "RUN_FILE",
           "TrainConfig", "env_config_for_training", "preset_config", "lab_train_config", "env_seed", "make_vec_env", "save_resume_state",
           "load_resume_state", "save_checkpoint", "RESUME_FIXED", "check_resume_config", "load_for_resume",
           "joint_log_std", "init_from_policy", "write_run_record", "train", "load_policy"]

MODEL_FILE = "model.zip"
NORM_FILE = "vecnormalize.pkl"
STATE_FILE = "train_state.json"
LOG_FILE = "training_log.csv"
PROV_FILE = "provenance.json"
RESUME_FILE = "resume_state.pkl"
RUN_FILE = "run.json"


def _monitor_class():
    from stable_baselines3.common.monitor import Monitor

    class SnapshotMonitor(Monitor):
        """SB3's ``Monitor`` with the snapshots that make a resume continue the run: the wrapped
        environment's :meth:`~vpush_lib.envs.push_env.ValkyriePushEnv.get_state` and the episode's rewards."""

        def get_state(self) -> dict[str, Any]:
            return {"env": self.env.unwrapped.get_state(), "rewards": list(self.rewards),
                    "needs_reset": self.needs_reset}

        def set_state(self, state: dict[str, Any]) -> None:
            self.env.unwrapped.set_state(state["env"])
            self.rewards, self.needs_reset = list(state["rewards"]), state["needs_reset"]

    return SnapshotMonitor


def env_seed(cfg: TrainConfig, rank: int, timesteps: int = 0) -> int:
    """The reset seed of environment ``rank`` for a run that starts at ``timesteps``: ``cfg.seed + rank``
    for a new run (as before); a resume without saved environment states (an old checkpoint) draws a
    seed from ``(cfg.seed, rank, timesteps)``, so that it does not replay the pushes of step 0."""
    if timesteps == 0:
        return cfg.seed + rank
    return int(np.random.SeedSequence([cfg.seed, rank, timesteps]).generate_state(1)[0])


def make_vec_env(cfg: TrainConfig, level_ns: float, timesteps: int = 0):
    """``n_envs`` environments, one per process when ``n_envs > 1`` (``SubprocVecEnv``), reset with
    :func:`env_seed`."""
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    monitor = _monitor_class()

    def factory(rank: int):
        def _make():
            inner = get_preset(cfg.preset).training_env(cfg, level_ns)
            env = monitor(inner, info_keywords=("fell", "reference_start", "drop_start"))
            env.reset(seed=env_seed(cfg, rank, timesteps))
            return env
        return _make

    fns = [factory(i) for i in range(cfg.n_envs)]
    return SubprocVecEnv(fns) if cfg.n_envs > 1 else DummyVecEnv(fns)


def save_resume_state(model, path: Path) -> None:
    """Everything a resume needs besides the model and the normaliser, pickled atomically: each
    environment's snapshot, the normaliser's running returns, and the learner's random generators
    (torch, numpy, Python). Saved at a rollout boundary, it makes the resumed run continue the
    uninterrupted one: the same pushes, and the same weights where torch is deterministic. A snapshot
    drops Bullet's contact manifolds (:meth:`~vpush_lib.envs.push_env.ValkyriePushEnv.set_state`), so the
    uninterrupted run restores its own snapshot too: both runs go on from the same state."""
    import pickle
    import random

    import torch

    venv = model.get_vec_normalize_env()
    envs = model.get_env()
    states = envs.env_method("get_state")
    for i, st in enumerate(states):  # the run itself goes on from the snapshot a resume would restore
        envs.env_method("set_state", st, indices=[i])
    blob = {"envs": states,
            "vecnormalize_returns": None if venv is None else venv.returns.copy(),
            "torch": torch.get_rng_state(), "numpy": np.random.get_state(), "python": random.getstate()}
    with atomic_path(path) as tmp:
        with open(tmp, "wb") as fh:
            pickle.dump(blob, fh)


def load_resume_state(model, path: Path) -> bool:
    """Restore :func:`save_resume_state` into ``model`` (after ``TRPO.load``, which re-seeds the
    generators); ``False`` when the checkpoint has none (made before these files existed)."""
    import random

    import torch

    if not path.is_file():
        return False
    with open(path, "rb") as fh:
        blob = load_pickle(fh)
    env = model.get_env()
    if len(blob["envs"]) != env.num_envs:
        raise ResumeMismatchError(f"--resume: the checkpoint has {len(blob['envs'])} environments, n_envs is {env.num_envs}")
    for i, st in enumerate(blob["envs"]):
        env.env_method("set_state", st, indices=[i])
    venv = model.get_vec_normalize_env()
    if venv is not None and blob["vecnormalize_returns"] is not None:
        venv.returns = blob["vecnormalize_returns"].copy()
    torch.set_rng_state(blob["torch"])
    np.random.set_state(blob["numpy"])
    random.setstate(blob["python"])
    return True


def _callback_class():
    from stable_baselines3.common.callbacks import BaseCallback

    class Curriculum(BaseCallback):
        """Curriculum and CSV log, one object over all the one-rollout ``learn`` calls of :func:`train`.
        Its windows (curriculum outcomes, recent returns and lengths) live in ``state``, so that a
        checkpoint carries them into the resumed run."""

        def __init__(self, cfg: TrainConfig, out: Path, state: dict[str, Any], t_start: float, bar):
            super().__init__()
            self.cfg, self.out, self.state, self.t_start, self.bar = cfg, out, state, t_start, bar
            self.outcomes: deque[bool] = deque(state.get("window_outcomes", []), maxlen=cfg.window)
            self.returns: deque[float] = deque(state.get("recent_returns", []), maxlen=20)
            self.lengths: deque[int] = deque(state.get("recent_lengths", []), maxlen=20)

        def _on_step(self) -> bool:
            for info in self.locals["infos"]:
                ep = info.get("episode")
                if ep is None:
                    continue
                self.returns.append(float(ep["r"]))
                self.lengths.append(int(ep["l"]))
                self.state["episodes"] += 1
                if info.get("reference_start", False) or info.get("drop_start", False):
                    continue  # a start from a reference state or a drop: not a push of the curriculum's level
                # a hop that ended the episode (EnvConfig.max_flight_s) fails the level like a fall
                self.outcomes.append(not (info.get("fell", False) or info.get("hopped", False)))
                if len(self.outcomes) == self.cfg.window and get_preset(self.cfg.preset).curriculum:  # the lab has none
                    rate = float(np.mean(self.outcomes))
                    step = self.cfg.level_step_ns
                    level = self.state["level_ns"]
                    if rate >= self.cfg.promote_rate:
                        level = min(level + step, self.cfg.max_impulse_ns)
                    elif rate < self.cfg.demote_rate:
                        level = max(level - step, self.cfg.start_impulse_ns)
                    else:
                        continue
                    if level != self.state["level_ns"]:
                        self.state["level_ns"] = level
                        self.training_env.env_method("set_max_impulse", level)
                    self.outcomes.clear()
            self.state["timesteps"] = int(self.num_timesteps)
            self.bar.update(self.num_timesteps - self.bar.n)
            return True

        def wall(self) -> float:
            return self.state["wall_s_before"] + time.time() - self.t_start

        def out_of_time(self) -> bool:
            return self.cfg.max_hours is not None and self.wall() > self.cfg.max_hours * 3600

        def log_row(self) -> None:
            path = self.out / LOG_FILE
            new = not path.exists()
            with open(path, "a", newline="") as fh:
                w = csv.writer(fh)
                if new:
                    w.writerow(["timesteps", "mean_return", "mean_episode_length", "level_ns", "episodes",
                                "survival_rate", "wall_s"])
                w.writerow([self.num_timesteps, f"{np.mean(self.returns) if self.returns else float('nan'):.4f}",
                            f"{np.mean(self.lengths) if self.lengths else float('nan'):.1f}",
                            self.state["level_ns"], self.state["episodes"],
                            f"{np.mean(self.outcomes) if self.outcomes else float('nan'):.3f}",
                            f"{self.wall():.1f}"])

        def _on_rollout_end(self) -> None:
            self.log_row()
            self.bar.set_postfix(level=self.state["level_ns"],
                                 ret=f"{np.mean(self.returns) if self.returns else 0:.1f}")

        def save(self) -> None:
            self.state.update(window_outcomes=list(self.outcomes), recent_returns=list(self.returns),
                              recent_lengths=list(self.lengths))
            save_checkpoint(self.model, self.out, self.cfg, dict(self.state, wall_s=self.wall()))

    return Curriculum


def save_checkpoint(model, out: Path, cfg: TrainConfig, state: dict[str, Any]) -> None:
    """Atomically write model (with optimiser), normaliser, the environments' and generators' state
    (:func:`save_resume_state`), curriculum state and provenance. Called at rollout boundaries."""
    tmp = out / f".{MODEL_FILE}.{os.getpid()}.zip"  # SB3 wants a .zip name
    try:
        model.save(tmp)
        os.replace(tmp, out / MODEL_FILE)
    finally:
        tmp.unlink(missing_ok=True)
    with atomic_path(out / NORM_FILE) as tmp:
        model.get_vec_normalize_env().save(str(tmp))
    save_resume_state(model, out / RESUME_FILE)
    write_json(out / STATE_FILE, state)
    # the code that ran is the tree when this (part of the) run started, not the tree at save time
    revs = state.get("git_revisions") or [{"at_timesteps": 0, "revision": None}]
    write_json(out / PROV_FILE, provenance(asdict(cfg), seed=cfg.seed, revision=revs[-1]["revision"],
                                           git_revisions=revs, total_timesteps=state["timesteps"],
                                           wall_time_s=state.get("wall_s"), curriculum_level_ns=state["level_ns"],
                                           env_config=cfg.env))


def _truncate_log(path: Path, timesteps: int) -> None:
    """Drop the log rows written after the checkpoint (by a run stopped between checkpoints)."""
    if not path.is_file():
        return
    lines = path.read_text().splitlines(keepends=True)
    keep = lines[:1] + [ln for ln in lines[1:] if int(ln.split(",", 1)[0]) <= timesteps]
    if len(keep) != len(lines):
        with atomic_path(path) as tmp:
            tmp.write_text("".join(keep))


#: Settings a resumed run must keep: they define the task and the return it optimises.
RESUME_FIXED = ("gamma", "gae_lambda", "target_kl", "net_arch", "reward", "pushes", "env", "window",
                "promote_rate", "demote_rate", "level_step_ns", "max_impulse_ns", "preset", "log_std_bounds")


def check_resume_config(cfg: TrainConfig, out: Path) -> None:
    """Raise :class:`~vpush_lib.errors.ResumeMismatchError` (a ``ValueError``) naming each :data:`RESUME_FIXED` setting that differs from the
    checkpoint's provenance (a resumed run silently training on another reward is not the same run)."""

    prov_file = out / PROV_FILE
    if not prov_file.is_file():
        return
    before = json.loads(prov_file.read_text()).get("params", {})
    now = to_jsonable(asdict(cfg))
    diff = {k: (before[k], now[k]) for k in RESUME_FIXED if k in before and before[k] != now[k]}
    if diff:
        listed = "; ".join(f"{k}: checkpoint {a!r}, now {b!r}" for k, (a, b) in diff.items())
        raise ResumeMismatchError(f"--resume with other settings than the checkpoint in {out}: {listed}")


def load_for_resume(cfg: TrainConfig, out: Path, venv, state: dict[str, Any]):
    """The checkpointed model on ``venv``; when ``cfg`` asks for other batch sizes (``n_steps``,
    ``batch_size``) the rollout buffer is rebuilt, the weights and optimiser kept, and the change
    is recorded in ``state["changes"]``."""
    from sb3_contrib import TRPO

    model = TRPO.load(out / MODEL_FILE, env=venv, device="cpu", force_reset=False)
    if (model.n_steps, model.batch_size) != (cfg.n_steps, cfg.batch_size):
        change = {"at_timesteps": state["timesteps"], "n_steps": cfg.n_steps, "batch_size": cfg.batch_size,
                  "was": {"n_steps": model.n_steps, "batch_size": model.batch_size}}
        model = TRPO.load(out / MODEL_FILE, env=venv, device="cpu", force_reset=False, n_steps=cfg.n_steps,
                          batch_size=cfg.batch_size)
        state.setdefault("changes", []).append(change)
    return model


def joint_log_std(values) -> np.ndarray:
    """11 log stds from 11 values, or from 6 (torso, then one leg) mirrored onto both legs."""
    v = np.asarray(values, dtype=np.float32)
    return v if len(v) == 11 else np.concatenate([v[:1], v[1:], v[1:]])


def init_from_policy(model, venv, folder: Path, log_std_init: float) -> dict[str, Any]:
    """Start ``model`` from the actor and critic weights and, where both normalise observations, the
    observation statistics of the policy in ``folder`` (same network sizes); the exploration std
    restarts at ``exp(log_std_init)`` and the reward statistics start afresh (the reward may differ).
    Returns what was taken."""
    import pickle

    import torch
    from sb3_contrib import TRPO


    source = TRPO.load(folder / MODEL_FILE, device="cpu")
    params = source.policy.state_dict()
    mine = model.policy.state_dict()
    if {k: v.shape for k, v in params.items()} != {k: v.shape for k, v in mine.items()}:
        raise ParameterError(f"init_from={str(folder)!r}: its network differs from net_arch of this run")
    model.policy.load_state_dict(params)
    with torch.no_grad():
        model.policy.log_std.fill_(log_std_init)
    with open(folder / NORM_FILE, "rb") as fh:
        norm = pickle.load(fh)
    # a saved VecNormalize has no obs_rms where it normalised nothing (the lab preset): its attribute
    # lookup would then recurse into the absent wrapped environment
    source_normalises = vars(norm).get("norm_obs", False)
    if source_normalises != getattr(venv, "norm_obs", False):
        raise ParameterError(f"init_from={str(folder)!r}: it {'normalises' if source_normalises else 'does not normalise'} "
                             "its observations and this run does not do the same (one preset for both)")
    if source_normalises:
        venv.obs_rms = vars(norm)["obs_rms"]
    return {"folder": str(folder), "model_sha256": file_sha256(folder / MODEL_FILE),
            "timesteps": int(source.num_timesteps), "log_std_reset_to": log_std_init}


def write_run_record(out: Path, cfg: TrainConfig, state: dict[str, Any], purpose: str | None,
                     command: list[str] | None) -> None:
    """The run's row of the run registry, ``run.json``: id, command (one per segment), parent run,
    revisions, purpose and verdict. A resume appends its command and keeps purpose and verdict."""
    from .registry import parent_id

    path = out / RUN_FILE
    rec = json.loads(path.read_text()) if path.is_file() else {
        "id": out.name, "purpose": purpose, "verdict": None,
        "parent": parent_id(cfg.init_from), "commands": []}
    if purpose is not None and rec.get("purpose") is None:
        rec["purpose"] = purpose
    rec["commands"].append({"at_timesteps": state["timesteps"], "argv": command})
    rec["revisions"] = state.get("git_revisions", [])
    write_json(path, rec)


def train(cfg: TrainConfig, out: str | os.PathLike, resume: bool = False, purpose: str | None = None,
          command: list[str] | None = None):
    """Train (or resume) TRPO in ``out``; returns the model. Checkpoints land in ``out``, and the run's
    registry row in ``out/run.json`` (:func:`write_run_record`)."""
    import torch
    from sb3_contrib import TRPO
    from stable_baselines3.common.vec_env import VecNormalize
    from tqdm.std import tqdm  # a text bar in a terminal; none in a notebook (no widget, no stderr stream)

    cfg.validate()
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    torch.set_num_threads(1)
    if resume and (out / MODEL_FILE).exists():
        check_resume_config(cfg, out)
        state = json.loads((out / STATE_FILE).read_text())
        venv = make_vec_env(cfg, state["level_ns"], timesteps=state["timesteps"])
        venv = VecNormalize.load(str(out / NORM_FILE), venv)
        model = load_for_resume(cfg, out, venv, state)
        if not load_resume_state(model, out / RESUME_FILE):
            # an old checkpoint: environments reseeded by env_seed, the episode in flight restarts
            state.setdefault("changes", []).append({"at_timesteps": state["timesteps"],
                                                    "resumed_without": RESUME_FILE})
            model._last_obs = None
        _truncate_log(out / LOG_FILE, state["timesteps"])
        state.setdefault("git_revisions", []).append({"at_timesteps": state["timesteps"], "revision": git_revision()})
        state["wall_s_before"] = state.get("wall_s", 0.0)
    else:
        if resume:
            raise MissingInputError(f"--resume: no checkpoint {out / MODEL_FILE}")
        (out / LOG_FILE).unlink(missing_ok=True)
        state = {"timesteps": 0, "level_ns": cfg.start_impulse_ns, "episodes": 0, "wall_s_before": 0.0,
                 "git_revisions": [{"at_timesteps": 0, "revision": git_revision()}]}
        # the lab scales its observation channels itself and normalises nothing (lab_protocol.md); the
        # normaliser is kept, switched off, so that every policy folder has the same files
        normalise = get_preset(cfg.preset).normalise
        venv = VecNormalize(make_vec_env(cfg, cfg.start_impulse_ns), norm_obs=normalise, norm_reward=normalise,
                            gamma=cfg.gamma)
        policy, policy_kwargs = "MlpPolicy", dict(net_arch=dict(pi=list(cfg.net_arch), vf=list(cfg.net_arch)),
                                                  activation_fn=torch.nn.ReLU, log_std_init=cfg.log_std_init)
        if cfg.log_std_bounds is not None:
            from .bounded_policy import BoundedLogStdPolicy
            policy, policy_kwargs["log_std_bounds"] = BoundedLogStdPolicy, tuple(cfg.log_std_bounds)
        model = TRPO(
            policy, venv, gamma=cfg.gamma, gae_lambda=cfg.gae_lambda, target_kl=cfg.target_kl,
            n_steps=cfg.n_steps, batch_size=cfg.batch_size, learning_rate=cfg.critic_lr, seed=cfg.seed,
            use_sde=cfg.use_sde, sde_sample_freq=cfg.sde_sample_freq, n_critic_updates=cfg.n_critic_updates,
            cg_max_steps=cfg.cg_max_steps, policy_kwargs=policy_kwargs, device="cpu", verbose=0,
        )
        if cfg.init_from is not None:
            state["init_from"] = init_from_policy(model, venv, Path(cfg.init_from), cfg.log_std_init)
        if cfg.log_std_joints is not None:
            with torch.no_grad():
                model.policy.log_std.copy_(torch.as_tensor(joint_log_std(cfg.log_std_joints)))
    write_run_record(out, cfg, state, purpose, command)
    # One rollout and one update per ``learn`` call: checkpoints, the time limit and a resume all
    # fall on rollout boundaries, where the state is model + normaliser + environments + generators.
    in_kernel = "ipykernel" in sys.modules
    bar = tqdm(total=cfg.timesteps, initial=state["timesteps"], unit="step", desc="TRPO", mininterval=5.0,
               disable=in_kernel)
    callback = _callback_class()(cfg, out, state, time.time(), bar)
    rollout = model.n_steps * model.n_envs
    next_ckpt = state["timesteps"] + cfg.checkpoint_every
    trained = False
    try:
        while state["timesteps"] < cfg.timesteps and not callback.out_of_time():
            model.learn(total_timesteps=rollout, callback=callback, reset_num_timesteps=False)
            state["timesteps"], trained = int(model.num_timesteps), True
            if state["timesteps"] >= next_ckpt:
                callback.save()
                next_ckpt = state["timesteps"] + cfg.checkpoint_every
        if trained:
            callback.save()
    finally:
        bar.close()
        model.get_env().close()
    return model


def load_policy(folder: str | os.PathLike):
    """``(model, obs_rms, env_config_kwargs)`` of a saved policy, for deterministic evaluation."""
    import pickle

    from sb3_contrib import TRPO

    folder = Path(folder)
    if not (folder / MODEL_FILE).is_file():
        raise MissingInputError(f"no policy model at {folder / MODEL_FILE}")
    model = TRPO.load(folder / MODEL_FILE, device="cpu")
    with open(folder / NORM_FILE, "rb") as fh:
        norm = pickle.load(fh)
    prov = json.loads((folder / PROV_FILE).read_text()) if (folder / PROV_FILE).exists() else {}
    env_kwargs = prov.get("env_config", {})
    return model, norm, env_kwargs
