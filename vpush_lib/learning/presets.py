"""Training presets: one function per preset returns the whole :class:`~vpush_lib.learning.trpo.TrainConfig`.

* ``study``: this study's environment and TRPO settings (the :class:`TrainConfig` defaults).
* ``lab``: the Edinburgh lab's own environment (:mod:`vpush_lib.envs.lab`) and its framework's TRPO
  configuration (``lab_protocol.md``, "TRPO settings"): KL limit 0.003, gamma = GAE lambda = 0.95,
  4096 steps per update, [100, 50, 25] ReLU actor and critic, the critic by Adam 3e-4 in batches of
  128 for 40 epochs, conjugate gradient with 30 iterations (damping 0.1, 10 line-search
  backtracks: SB3's defaults), the log std started at log 2 and bounded to [log 0.01, log 2]
  (:class:`~vpush_lib.learning.bounded_policy.BoundedLogStdPolicy`), no curriculum, no
  observation or reward normalisation.
"""

from __future__ import annotations

import math
from typing import Any

from .trpo import TrainConfig

__all__ = ["LAB_TRPO", "lab_train_config", "preset_config"]

#: The lab framework's TRPO settings as TrainConfig fields.
LAB_TRPO: dict[str, Any] = dict(
    preset="lab", gamma=0.95, gae_lambda=0.95, target_kl=0.003, n_steps=4096, batch_size=128, critic_lr=3e-4,
    n_critic_updates=40, cg_max_steps=30, net_arch=(100, 50, 25), log_std_init=math.log(2.0),
    log_std_bounds=(math.log(0.01), math.log(2.0)), start_impulse_ns=0.0, max_impulse_ns=0.0, env={},
)

#: The TrainConfig fields a lab run may still choose (the run's length, seed, processes, checkpoints;
#: ``log_std_init`` for an ablation of the lab's exploration, recorded in the run's provenance).
LAB_FREE = ("timesteps", "seed", "n_envs", "checkpoint_every", "max_hours", "init_from", "log_std_init")


def lab_train_config(env: dict[str, Any] | None = None, **free: Any) -> TrainConfig:
    """The lab preset's TrainConfig; ``env`` holds :class:`~vpush_lib.envs.lab.LabConfig` fields that
    differ from the lab's (for example ``push_force_std_n``), ``free`` the fields of :data:`LAB_FREE`."""
    from ..errors import ParameterError

    bad = set(free) - set(LAB_FREE)
    if bad:
        raise ParameterError(f"lab_train_config: {sorted(bad)} are fixed by the lab preset; allowed {LAB_FREE}")
    return TrainConfig(**{**LAB_TRPO, "env": dict(env or {}), **free})


def preset_config(name: str, **free: Any) -> TrainConfig:
    """The TrainConfig of preset ``name`` (``study`` or ``lab``) with the free fields ``free``."""
    from ..errors import ParameterError

    if name == "lab":
        return lab_train_config(**free)
    if name == "study":
        return TrainConfig(**free)
    raise ParameterError(f"preset={name!r}: allowed 'study' or 'lab'")
