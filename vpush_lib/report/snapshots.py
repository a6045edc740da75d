"""Robot snapshots with PyBullet's offline TinyRenderer (Fig. 1, Fig. 5)."""

from __future__ import annotations

import numpy as np
import pandas as pd

from ..envs.push_env import ValkyriePushEnv, render_rgb
from ..learning import policies
from ..sim.pushes import Push
from ..trials.strategies import STRATEGIES, calibrate, label_trials

__all__ = ["episode_snapshots", "strategy_trials", "fig1_trials"]


def episode_snapshots(policy_spec, push: dict | None, n_frames: int = 6, every_s: float = 0.4, size: int = 240,
                      push_time_s: float = 0.3, drop_height_m: float = 0.0, seed: int = 0) -> np.ndarray:
    """A horizontal strip (H x n*W x 3, uint8) of frames every ``every_s`` seconds after a push
    (``push`` = keyword arguments of :class:`Push`, or ``None``), optionally from a drop start.
    The episode is reset with ``seed``: a trial of :func:`vpush_lib.trials.rollouts.collect` is
    replayed with ``seed=trial_id`` and its own push (:func:`strategy_trials`)."""
    policy = policies.load(None if policy_spec is None else str(policy_spec))
    env = ValkyriePushEnv(episode_s=60.0, drop_height_m=drop_height_m, **policies.eval_env_kwargs(policy))
    try:
        pushes = [] if push is None else [Push(time_s=push_time_s, **push)]
        obs, info = env.reset(seed=seed, options={"pushes": pushes})
        frames = [render_rgb(env.client, info["com"], size, size)]
        per = max(1, int(round(every_s * env.config.policy_hz)))
        k = 0
        while len(frames) < n_frames:
            obs, _, terminated, _, info = env.step(np.clip(policy(obs), -1, 1))
            k += 1
            if k % per == 0 or terminated:
                frames.append(render_rgb(env.client, [info["com"][0], info["com"][1], 0.9], size, size))
            if terminated:
                break
    finally:
        env.close()
    while len(frames) < n_frames:
        frames.append(frames[-1])
    return np.concatenate(frames, axis=1)


def strategy_trials(trials: pd.DataFrame, labels: pd.Series) -> dict[str, dict]:
    """Fig. 1's trials: per strategy label, the survived trial with the median impulse among those
    of that label (the lower median), as ``{"trial_id", "impulse_ns", "direction_deg", "link",
    "push_time_s"}``. ``trials``: one row per trial (or the trial table; the first row of each
    trial is used), ``labels``: strategy per ``trial_id`` (:func:`vpush_lib.trials.strategies.label_trials`)."""
    first = trials.groupby("trial_id", sort=True).first()
    first = first[first["survived"].astype(bool)]
    lab = labels.reindex(first.index)
    out = {}
    for s in STRATEGIES:
        g = first[lab == s].sort_values(["impulse_ns"], kind="stable")
        if len(g):
            r = g.iloc[(len(g) - 1) // 2]
            out[s] = {"trial_id": int(r.name), "impulse_ns": float(r["impulse_ns"]),
                      "direction_deg": float(r["direction_deg"]), "link": str(r["link"]),
                      "push_time_s": float(r["push_time_s"])}
    return out


def fig1_trials(df: pd.DataFrame) -> dict[str, dict]:
    """:func:`strategy_trials` of a trial table with its own labels (thresholds calibrated on it by
    :func:`vpush_lib.trials.strategies.calibrate`, as Table II labels them): Fig. 1's one trial per strategy, replayable with
    ``episode_snapshots(policy, {impulse_ns, direction_deg, link}, push_time_s=..., seed=trial_id)``."""
    return strategy_trials(df, label_trials(df, calibrate(df)))
