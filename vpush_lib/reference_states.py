"""Reference-state initialisation (RSI) for training: start some episodes mid-recovery.

A policy trained only from standing starts must discover a step from a standing start, by its own
noise; with a small exploration noise it never does (chapter I). RSI (Peng et al., *DeepMimic*,
SIGGRAPH 2018) starts a share of the training episodes from states on a known recovery instead:
here the engineered controller's (step optimiser + MJMPC + whole-body QP) pushed and stepping
episodes. No imitation reward is added: from such a state (CoM moving at up to ~1 m/s, a foot in
the air) the policy only earns reward (4) by landing the step and coming to rest, so it learns
what to do mid-step, and the value of those states reaches back to the push.

A state is the simulator's full configuration, SI units, world frame: base (the pelvis inertial
frame, as PyBullet holds it) position ``base_pos`` (m), orientation quaternion ``base_orn`` (x, y,
z, w), linear ``base_lin`` (m/s) and angular ``base_ang`` (rad/s) velocity, and the 11 actuated
joints' ``q`` (rad) and ``qd`` (rad/s). Data flows one way: controller episodes -> ``.npz`` file ->
environment resets.
"""

from __future__ import annotations

import json
import os
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pybullet as p

from .pushes import Push

KEYS = ("base_pos", "base_orn", "base_lin", "base_ang", "q", "qd")
WIDTHS = {"base_pos": 3, "base_orn": 4, "base_lin": 3, "base_ang": 3, "q": 11, "qd": 11}


def capture(env) -> dict[str, np.ndarray]:
    """The current simulator state of ``env``'s robot (see the module docstring)."""
    c, rob = env.client, env.robot
    pos, orn = p.getBasePositionAndOrientation(rob, physicsClientId=c)
    lin, ang = p.getBaseVelocity(rob, physicsClientId=c)
    js = p.getJointStates(rob, env.joint_ids, physicsClientId=c)
    return {"base_pos": np.array(pos), "base_orn": np.array(orn), "base_lin": np.array(lin),
            "base_ang": np.array(ang), "q": np.array([s[0] for s in js]), "qd": np.array([s[1] for s in js])}


def restore(env, state: dict[str, np.ndarray]) -> None:
    """Put ``env``'s robot into ``state`` (the inverse of :func:`capture`)."""
    c, rob = env.client, env.robot
    p.resetBasePositionAndOrientation(rob, state["base_pos"].tolist(), state["base_orn"].tolist(), physicsClientId=c)
    p.resetBaseVelocity(rob, state["base_lin"].tolist(), state["base_ang"].tolist(), physicsClientId=c)
    for j, q, qd in zip(env.joint_ids, state["q"].tolist(), state["qd"].tolist()):
        p.resetJointState(rob, j, q, qd, physicsClientId=c)


@dataclass
class RecordConfig:
    """Which engineered-controller episodes give reference states.

    ``n_pushes`` pelvis pushes with impulses uniform in ``impulse_range_ns`` (N s) and directions
    uniform all around; from each episode that survives and steps, one state every policy period
    from the end of the push for ``window_s`` (s).
    """

    n_pushes: int = 40
    impulse_range_ns: tuple[float, float] = (50.0, 90.0)
    window_s: float = 0.8
    push_time_s: float = 0.3
    after_s: float = 2.5
    seed: int = 0

    def validate(self) -> None:
        lo, hi = self.impulse_range_ns
        checks = [("n_pushes", self.n_pushes >= 1, ">= 1"),
                  ("impulse_range_ns", 0.0 <= lo <= hi <= 250.0, "0 <= low <= high <= 250 N s"),
                  ("window_s", 0.0 < self.window_s <= self.after_s, "(0, after_s] s"),
                  ("push_time_s", 0.0 <= self.push_time_s <= 5.0, "[0, 5] s"),
                  ("after_s", 0.0 < self.after_s <= 30.0, "(0, 30] s")]
        for name, ok, allowed in checks:
            if not ok:
                raise ValueError(f"RecordConfig.{name}={getattr(self, name)!r} is out of range: allowed {allowed}")


def record(cfg: RecordConfig, out: str | os.PathLike, progress: bool = True) -> Path:
    """Run the engineered controller's pushed episodes and write their reference states to ``out``
    (``.npz``, atomically; the provenance as a JSON string under ``provenance``). Returns the path."""
    from tqdm.auto import tqdm

    from .controller import EngineeredController
    from .env import ValkyriePushEnv
    from .provenance import atomic_path, provenance

    cfg.validate()
    rng = np.random.default_rng(cfg.seed)
    env = ValkyriePushEnv(sense_hz=100.0, episode_s=60.0)
    states: list[dict[str, np.ndarray]] = []
    kept = 0
    try:
        ctl = EngineeredController(env)
        for i in tqdm(range(cfg.n_pushes), desc="reference states", disable=not progress):
            push = Push(float(rng.uniform(*cfg.impulse_range_ns)), float(rng.uniform(0.0, 360.0)), "pelvis",
                        cfg.push_time_s)
            t_end = push.time_s + push.duration_s
            episode, fell = [], False
            for t, _, fell in ctl.episode([push], t_end + cfg.after_s, seed=i):
                if t_end - 1e-9 <= t <= t_end + cfg.window_s + 1e-9:
                    episode.append(capture(env))
            if not fell and ctl.steps > 0:
                states += episode
                kept += 1
    finally:
        env.close()
    if not states:
        raise RuntimeError(f"no pushed episode of the engineered controller survived with a step "
                           f"(impulse_range_ns={cfg.impulse_range_ns}); nothing written to {out}")
    arrays = {k: np.stack([s[k] for s in states]) for k in KEYS}
    meta = provenance(asdict(cfg), seed=cfg.seed, episodes_kept=kept, states=len(states))
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(out) as tmp:
        with open(tmp, "wb") as fh:
            np.savez_compressed(fh, provenance=json.dumps(meta, default=str), **arrays)
    return out


def load(path: str | os.PathLike) -> dict[str, np.ndarray]:
    """The reference states of ``path`` (arrays of shape (n, width) by :data:`KEYS`), validated."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"reference_states={str(path)!r}: no such file (write one with "
                                f"`vpush reference-states --out {path}`)")
    with np.load(path) as z:
        missing = [k for k in KEYS if k not in z]
        if missing:
            raise ValueError(f"reference_states={str(path)!r} lacks {missing}")
        arrays = {k: np.asarray(z[k], dtype=float) for k in KEYS}
    n = len(arrays["q"])
    for k, w in WIDTHS.items():
        if arrays[k].shape != (n, w) or not np.all(np.isfinite(arrays[k])):
            raise ValueError(f"reference_states={str(path)!r}: {k} must be {n} finite rows of {w}, "
                             f"got shape {arrays[k].shape}")
    if n < 1:
        raise ValueError(f"reference_states={str(path)!r} holds no state")
    return arrays


def pick(arrays: dict[str, np.ndarray], rng: np.random.Generator) -> dict[str, Any]:
    """One state drawn uniformly from ``arrays``."""
    i = int(rng.integers(len(arrays["q"])))
    return {k: v[i] for k, v in arrays.items()}
