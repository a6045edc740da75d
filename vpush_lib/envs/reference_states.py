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
joints' ``q`` (rad) and ``qd`` (rad/s). Data flows one way: controller episodes
(:func:`vpush_lib.control.controller_trials.record_reference_states`) -> ``.npz`` file -> environment resets
(this module: :func:`load`, :func:`pick`, :func:`restore`).
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InputError, MissingInputError

__all__ = ["KEYS", "WIDTHS", "capture", "restore", "load", "pick"]

KEYS = ("base_pos", "base_orn", "base_lin", "base_ang", "q", "qd")
WIDTHS = {"base_pos": 3, "base_orn": 4, "base_lin": 3, "base_ang": 3, "q": 11, "qd": 11}


def capture(env) -> dict[str, np.ndarray]:
    """The current simulator state of ``env``'s robot (see the module docstring)."""
    return env.sim.robot_state()


def restore(env, state: dict[str, np.ndarray]) -> None:
    """Put ``env``'s robot into ``state`` (the inverse of :func:`capture`)."""
    env.sim.set_robot_state(state)


def load(path: str | os.PathLike) -> dict[str, np.ndarray]:
    """The reference states of ``path`` (arrays of shape (n, width) by :data:`KEYS`), validated."""
    path = Path(path)
    if not path.is_file():
        raise MissingInputError(f"reference_states={str(path)!r}: no such file (write one with "
                                f"`vpush reference-states --out {path}`)")
    with np.load(path) as z:
        missing = [k for k in KEYS if k not in z]
        if missing:
            raise InputError(f"reference_states={str(path)!r} lacks the arrays {missing}: allowed a .npz with {list(KEYS)}")
        arrays = {k: np.asarray(z[k], dtype=float) for k in KEYS}
    n = len(arrays["q"])
    for k, w in WIDTHS.items():
        if arrays[k].shape != (n, w) or not np.all(np.isfinite(arrays[k])):
            raise InputError(f"reference_states={str(path)!r}: {k} must be {n} finite rows of {w}, "
                             f"got shape {arrays[k].shape}")
    if n < 1:
        raise InputError(f"reference_states={str(path)!r} holds no state: allowed a .npz with at least one row")
    return arrays


def pick(arrays: dict[str, np.ndarray], rng: np.random.Generator) -> dict[str, Any]:
    """One state drawn uniformly from ``arrays``."""
    i = int(rng.integers(len(arrays["q"])))
    return {k: v[i] for k, v in arrays.items()}
