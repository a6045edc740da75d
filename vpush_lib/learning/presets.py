"""Training presets as objects: each holds its environment factory, its PD hold, its TRPO settings,
its evaluation environment and its protocol values. Code asks the preset (:func:`get_preset`); no
module outside this one compares a preset's name (``tests/learning/test_presets.py`` checks).

* :class:`StudyPreset` (``study``): this study's environment
  (:class:`~vpush_lib.envs.push_env.ValkyriePushEnv`, reward (4) and the study's terms) and TRPO
  settings (the :class:`~vpush_lib.learning.train_config.TrainConfig` defaults), with a push
  curriculum and observation and reward normalisation.
* :class:`LabPreset` (``lab``): the Edinburgh lab's own environment (:mod:`vpush_lib.envs.lab`) and
  its framework's TRPO configuration (``lab_protocol.md``, "TRPO settings"): KL limit 0.003,
  gamma = GAE lambda = 0.95, 4096 steps per update, [100, 50, 25] ReLU actor and critic, the critic
  by Adam 3e-4 in batches of 128 for 40 epochs, conjugate gradient with 30 iterations (damping 0.1,
  10 line-search backtracks: SB3's defaults), the log std started at log 2 and bounded to
  [log 0.01, log 2] (:class:`~vpush_lib.learning.bounded_policy.BoundedLogStdPolicy`), no
  curriculum, no observation or reward normalisation.

A preset reads a run's :class:`~vpush_lib.learning.train_config.TrainConfig` by its fields only
(``cfg.env``, ``cfg.pushes``, ...): it does not import it, so that the configuration can ask it.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from pathlib import Path
from typing import Any

from ..errors import ParameterError
from . import policies

__all__ = ["Preset", "StudyPreset", "LabPreset", "PRESETS", "get_preset", "LAB_TRPO", "LAB_FREE"]

#: The lab framework's TRPO settings as TrainConfig fields.
LAB_TRPO: dict[str, Any] = dict(
    preset="lab", gamma=0.95, gae_lambda=0.95, target_kl=0.003, n_steps=4096, batch_size=128, critic_lr=3e-4,
    n_critic_updates=40, cg_max_steps=30, net_arch=(100, 50, 25), log_std_init=math.log(2.0),
    log_std_bounds=(math.log(0.01), math.log(2.0)), start_impulse_ns=0.0, max_impulse_ns=0.0, env={},
)

#: The TrainConfig fields a lab run may still choose (the run's length, seed, processes, checkpoints;
#: ``log_std_init`` for an ablation of the lab's exploration, recorded in the run's provenance).
LAB_FREE = ("timesteps", "seed", "n_envs", "checkpoint_every", "max_hours", "init_from", "log_std_init")


class Preset(ABC):
    """A training preset. ``name`` is its id in a run's provenance (``params.preset``); ``pd_spec`` the
    :func:`~vpush_lib.learning.policies.load` spec of its PD hold (the baseline of every evaluation);
    ``normalise``: observations and rewards normalised by ``VecNormalize``; ``curriculum``: the
    largest training push follows the survival rate; ``study_environment``: it trains in the study's
    own :class:`~vpush_lib.envs.push_env.ValkyriePushEnv`; ``pd_env_of_its_own``: the PD hold is
    watched in its own evaluation environment, not the policy's (a policy's ``action_mode`` changes
    what an action means, not what holding the pose does); ``free_fields``: the TrainConfig fields a
    run may still choose (``None``: all)."""

    name: str = ""
    pd_spec: str = "pd"
    normalise: bool = True
    curriculum: bool = True
    study_environment: bool = True
    pd_env_of_its_own: bool = False
    free_fields: tuple[str, ...] | None = None
    label: str = ""  #: how a table names a policy's environment

    def train_fields(self, **free: Any) -> dict[str, Any]:
        """The TrainConfig fields of a run on this preset with the run's own choices ``free``."""
        return dict(free)

    def check_train(self, cfg) -> None:
        """Raise :class:`~vpush_lib.errors.ParameterError` where ``cfg`` (a TrainConfig) does not fit the preset."""
        self.training_env_config(cfg).validate()

    @abstractmethod
    def training_env_config(self, cfg):
        """The configuration of the environment ``cfg`` trains in."""

    @abstractmethod
    def training_env(self, cfg, level_ns: float):
        """One training environment of ``cfg``, its training pushes at curriculum level ``level_ns`` (N s)."""

    @abstractmethod
    def episode_env(self, **kw: Any):
        """The evaluation environment (60 s episodes, no training pushes); ``kw``: its configuration's fields."""

    @abstractmethod
    def eval_env(self, policy: policies.Policy):
        """The environment ``policy`` is evaluated in: the settings it trained with, ground truth on."""

    @abstractmethod
    def noise_env(self, policy: policies.Policy, sigma: float, episode_s: float):
        """The evaluation environment of ``policy`` with observation noise of std ``sigma`` per raw channel."""

    @abstractmethod
    def sensing(self, policy: policies.Policy) -> dict[str, float]:
        """``{"sense_hz", "filter_hz"}``: the rate ``policy`` senses at and its observation filter's cut-off (Hz)."""

    @abstractmethod
    def sense_hz(self, env_config: dict[str, Any]) -> float:
        """The sensing rate (Hz) of a run from its recorded environment configuration (``provenance.json``)."""

    @abstractmethod
    def drop(self, policy: policies.Policy, env, height_m: float, duration_s: float, run_episode) -> dict[str, Any]:
        """The drop test: ``policy`` from ``height_m`` above its stance, ``duration_s`` long, by ``run_episode``."""

    @abstractmethod
    def trial_env_kwargs(self, policy: policies.Policy, episode_s: float) -> dict[str, Any]:
        """The settings of ``policy``'s trial environment (:func:`trial_env`; part of the trials' cache key)."""

    @abstractmethod
    def trial_env(self, **kw: Any):
        """The environment of a policy's trials, from the settings of :meth:`trial_env_kwargs` (less ``preset``)."""

    @abstractmethod
    def recipe(self, prov: dict[str, Any]) -> str:
        """How a policy of this preset was trained, from its ``provenance.json`` (a sentence of chapter V)."""


class StudyPreset(Preset):
    """This study's environment and TRPO settings (the TrainConfig defaults)."""

    name = "study"
    label = "study environment"

    def check_train(self, cfg) -> None:
        from ..envs.rewards import RewardConfig
        from ..sim.pushes import RandomPushSchedule

        allowed = set(RandomPushSchedule.__dataclass_fields__) - {"max_impulse_ns"}
        bad = set(cfg.pushes) - allowed
        if bad:
            raise ParameterError(f"TrainConfig.pushes has unknown fields {sorted(bad)}: allowed {sorted(allowed)}")
        unknown = set(cfg.reward) - set(RewardConfig.__dataclass_fields__)
        if unknown:
            raise ParameterError(f"TrainConfig.reward has unknown fields {sorted(unknown)}: allowed "
                                 f"{sorted(RewardConfig.__dataclass_fields__)}")
        if cfg.init_from is not None and not (Path(cfg.init_from) / "model.zip").is_file():
            raise ParameterError(f"TrainConfig.init_from={cfg.init_from!r}: no model.zip there")
        super().check_train(cfg)

    def training_env_config(self, cfg):
        from ..envs.config import EnvConfig
        from ..envs.rewards import RewardConfig
        from ..sim.pushes import RandomPushSchedule

        return EnvConfig(pushes=RandomPushSchedule(max_impulse_ns=cfg.start_impulse_ns, **cfg.pushes),
                         reward=RewardConfig(**cfg.reward), **cfg.env)

    def training_env(self, cfg, level_ns: float):
        from ..envs.push_env import ValkyriePushEnv

        env_cfg = self.training_env_config(cfg)
        env_cfg.pushes.max_impulse_ns = level_ns
        return ValkyriePushEnv(env_cfg)

    def episode_env(self, **kw: Any):
        from ..envs.push_env import ValkyriePushEnv

        return ValkyriePushEnv(episode_s=60.0, **kw)

    def eval_env(self, policy):
        from ..envs.push_env import ValkyriePushEnv

        return ValkyriePushEnv(episode_s=30.0, **policies.eval_env_kwargs(policy))

    def noise_env(self, policy, sigma: float, episode_s: float):
        from ..envs.push_env import ValkyriePushEnv

        return ValkyriePushEnv(episode_s=episode_s, obs_noise_std=sigma, **policies.eval_env_kwargs(policy))

    def sensing(self, policy) -> dict[str, float]:
        kw = policies.eval_env_kwargs(policy)
        return {"sense_hz": float(kw["sense_hz"]), "filter_hz": float(kw.get("filter_hz", 10.0))}

    def sense_hz(self, env_config: dict[str, Any]) -> float:
        return float(env_config.get("sense_hz", 100.0))

    def drop(self, policy, env, height_m: float, duration_s: float, run_episode) -> dict[str, Any]:
        from ..envs.push_env import ValkyriePushEnv

        drop_env = ValkyriePushEnv(episode_s=30.0, drop_height_m=height_m, **policies.eval_env_kwargs(policy))
        try:  # its standing pose that much higher, in an environment of its own
            return run_episode(policy, drop_env, [], duration_s)
        finally:
            drop_env.close()

    def trial_env_kwargs(self, policy, episode_s: float) -> dict[str, Any]:
        return {**policies.eval_env_kwargs(policy), "episode_s": episode_s}

    def trial_env(self, **kw: Any):
        from ..envs.push_env import ValkyriePushEnv

        return ValkyriePushEnv(**kw)

    def recipe(self, prov: dict[str, Any]) -> str:
        return ("What made it step: exploration noise of about 0.07 rad from the start (`--log-std-init -2`; earlier "
                "runs used 0.025 rad, because 0.07 rad fells a policy that never met it, "
                "`bench/results/exploration_noise.json`), a still-feet term that applies only while the CoM is slow "
                "(`--feet-gate 0.3`), a reward for the capture point over the feet (`--w-dcm 0.3`) and a curriculum "
                "promoted at 60 % survival (the training chapter and `run.json` name the runs and their starts). ")


class LabPreset(Preset):
    """The lab's own environment (:class:`~vpush_lib.envs.lab.LabPushEnv`) and TRPO settings (:data:`LAB_TRPO`)."""

    name = "lab"
    label = "lab preset"
    pd_spec = "lab-pd"
    normalise = False
    curriculum = False
    study_environment = False
    pd_env_of_its_own = True
    free_fields = LAB_FREE

    def train_fields(self, env: dict[str, Any] | None = None, **free: Any) -> dict[str, Any]:
        """:data:`LAB_TRPO` with ``env`` (:class:`~vpush_lib.envs.lab.LabConfig` fields that differ from the
        lab's) and ``free`` (fields of :data:`LAB_FREE`)."""
        bad = set(free) - set(self.free_fields)
        if bad:
            raise ParameterError(f"lab_train_config: {sorted(bad)} are fixed by the lab preset; allowed {self.free_fields}")
        return {**LAB_TRPO, "env": dict(env or {}), **free}

    def check_train(self, cfg) -> None:
        if cfg.pushes or cfg.reward or cfg.use_sde or cfg.log_std_joints is not None:
            raise ParameterError("TrainConfig.preset='lab' takes no pushes, reward, use_sde or log_std_joints: "
                                 "the lab's pushes and reward are fields of LabConfig (TrainConfig.env)")
        super().check_train(cfg)

    def training_env_config(self, cfg):
        from ..envs.lab import LabConfig

        unknown = set(cfg.env) - set(LabConfig.__dataclass_fields__)
        if unknown:
            raise ParameterError(f"TrainConfig.env has {sorted(unknown)}, not fields of LabConfig: allowed "
                                 f"{sorted(LabConfig.__dataclass_fields__)}")
        return LabConfig(**{"ground_truth": False, **cfg.env})

    def training_env(self, cfg, level_ns: float):
        from ..envs.lab import LabPushEnv

        return LabPushEnv(self.training_env_config(cfg))  # no curriculum: the lab's own pushes

    def episode_env(self, **kw: Any):
        from ..envs.lab import LabConfig, LabPushEnv

        return LabPushEnv(LabConfig(**{**kw, "pushes": [], "episode_s": 60.0}))

    def eval_env(self, policy):
        return self.episode_env(**policies.lab_overrides(policy))

    def noise_env(self, policy, sigma: float, episode_s: float):
        return self.episode_env(obs_noise_std=sigma, **policies.lab_overrides(policy))

    def sensing(self, policy) -> dict[str, float]:
        from ..envs.lab import LabConfig

        cfg = LabConfig(**policies.lab_overrides(policy))  # the lab samples at its PD's rate, its own cut-off
        return {"sense_hz": float(cfg.pd_hz), "filter_hz": float(cfg.filter_hz)}

    def sense_hz(self, env_config: dict[str, Any]) -> float:
        from ..envs.lab import LabConfig

        return float(env_config.get("pd_hz", LabConfig().pd_hz))

    def drop(self, policy, env, height_m: float, duration_s: float, run_episode) -> dict[str, Any]:
        # the settled robot of its evaluation environment, lifted that much
        return run_episode(policy, env, [], duration_s, options={"drop_height_m": height_m})

    def trial_env_kwargs(self, policy, episode_s: float) -> dict[str, Any]:
        return {"preset": self.name, "episode_s": episode_s, "ground_truth": True, **policies.lab_overrides(policy)}

    def trial_env(self, **kw: Any):
        from ..envs.lab import LabConfig, LabPushEnv  # the rest of kw: LabConfig fields the policy trained with

        return LabPushEnv(LabConfig(**{**kw, "pushes": [], "episode_s": float(kw.get("episode_s", 16.0)),
                                       "ground_truth": bool(kw.get("ground_truth", True))}))

    def recipe(self, prov: dict[str, Any]) -> str:
        env = prov.get("env_config") or {}
        over = ", ".join(f"`{k}={v:g}`" if isinstance(v, (int, float)) else f"`{k}={v}`" for k, v in env.items())
        log_std = (prov.get("params") or {}).get("log_std_init")
        return ("It was trained on the lab preset (`vpush train --preset lab`: the lab's reward, low level, 16 s "
                "episodes and TRPO settings, chapter Protocol)" + (f" with {over}" if over else "")
                + (f", its exploration restarted at log std {log_std:g}" if log_std is not None else "")
                + " (`provenance.json`; the chapter Training experiments shows the ablations that led there). ")

    def protocol_values(self) -> dict[str, str]:
        """The lab preset's value of each protocol row (the book's protocol table, column "lab preset"),
        read from :class:`~vpush_lib.envs.lab.LabConfig`, :data:`~vpush_lib.envs.lab.LAB_REWARD` and
        :data:`LAB_TRPO`; the training-push row ends where :func:`vpush_lib.report.protocol` adds the runs."""
        from ..envs.lab import LAB_REWARD, LabConfig

        c, t, k = LabConfig(), LAB_TRPO, LabConfig().kalman
        r = LAB_REWARD
        lo, hi = c.joint_lower, c.joint_upper

        def leg(values) -> str:  # the torso's and one leg's values (the legs are the same)
            v = [format(float(x), "g") for x in values]
            return (f"torso {v[0]}; hip roll {v[1]}, hip pitch {v[2]}, knee {v[3]}, ankle pitch {v[4]}, "
                    f"ankle roll {v[5]}")

        return {
            "physics rate": f"{c.sim_hz:g} Hz",
            "PD rate": f"{c.pd_hz:g} Hz, each torque held {c.hold} physics steps",
            "policy rate": f"{c.policy_hz:g} Hz",
            "target between actions": f"cubic with zero end velocities over the 40 ms, {c.ticks} PD ticks",
            "PD gains Kp (N m/rad)": leg(c.kp),
            "PD gains Kd (N m s/rad)": leg(c.kd),
            "torque application": "velocity motor, target sign(tau) v_max, force |tau|"
            if c.torque_mode == "velocity_motor" else "explicit torque",
            "joint-state estimate": f"scalar Kalman filters (q: Q {k.q_process:g}, R {k.q_measure:g}; qdot: Q "
                                    f"{k.qd_process:g}, R {k.qd_measure:g})",
            "default pose": "the study's nominal pose",
            "settling before the first action": f"{c.settle_s:g} s under the PD hold",
            "action": f"absolute targets, [-1, 1] rescaled to the joint bounds (knee [{lo[3]:g}, {hi[3]:g}] rad, ...)",
            "observation entries": "47",
            "sensing rate": f"{c.pd_hz:g} Hz",
            "observation filter": f"first-order Butterworth, {c.filter_hz:g} Hz",
            "observation normalisation": "none (channels scaled as the lab's)",
            "observation noise in training": "none",
            "reward: torso pose (w, alpha)": f"1 each (torso, pelvis pitch and roll), alpha {r['torso_pitch'][0]:g}",
            "reward: CoM position (w, alpha)": f"xy {r['com_xy'][1]:g}, alpha {r['com_xy'][0]:g}; z {r['com_z'][1]:g}, "
                                               f"alpha {r['com_z'][0]:g}",
            "reward: CoM velocity (w, alpha)": f"xy {r['com_vel_xy'][1]:g}, alpha {r['com_vel_xy'][0]:g} (capture-point "
                                               f"target); z {r['com_vel_z'][1]:g}, alpha {r['com_vel_z'][0]:g}",
            "reward: GRF (w, alpha)": f"each foot to m g / 2: 1 each, alpha {r['force_left'][0]:g}",
            "reward: contact (c_foot, c_body)": f"{c.reward.no_contact:g} with no foot down, {c.reward.fall:g} on a fall",
            "reward: power (k_power)": "not added",
            "reward: still feet (w_feet, feet_gate_mps)": "-", "reward: capture point (w_dcm)": "(the CoM-velocity target)",
            "reward: flight (c_flight)": "-", "reward: start's stance (w_stance)": "-",
            "reward: stepping (lift_penalty, touchdown_bonus)": "none (the lab's)",
            "algorithm": "TRPO (sb3-contrib)",
            "network": f"{list(t['net_arch'])} ReLU",
            "gamma, GAE lambda": f"{t['gamma']:g}, {t['gae_lambda']:g}",
            "KL limit": f"{t['target_kl']:g}",
            "steps per update": f"{t['n_steps']}",
            "critic (learning rate, batch)": f"Adam {t['critic_lr']:g}, batch {t['batch_size']}, {t['n_critic_updates']} epochs",
            "initial exploration log std": f"log {math.exp(t['log_std_init']):g}, bounded to [log "
                                           f"{math.exp(t['log_std_bounds'][0]):g}, log {math.exp(t['log_std_bounds'][1]):g}]",
            "training push links": "pelvis",
            "training push curriculum": f"none: |N(0, {c.push_force_std_n:g} N)| for {1000 * c.push_duration_s:g} ms at "
                                        + ", ".join(f"{x:g}" for x in c.push_times_s) + " s",
            "controller-derived starts": "none", "drop starts in training": "none",
            "episode length": f"{c.episode_s:g} s",
            "fall height (pelvis)": f"{c.fall_height_m:g} m (pelvis or CoM), or a link but the feet on the ground",
        }


#: The presets by name (a run's ``params.preset``).
PRESETS: dict[str, Preset] = {p.name: p for p in (StudyPreset(), LabPreset())}


def get_preset(name: str | None) -> Preset:
    """The preset called ``name`` (``None``: the study's, as runs before presets record it)."""
    try:
        return PRESETS["study" if name is None else name]
    except KeyError:
        raise ParameterError(f"preset={name!r}: allowed {sorted(PRESETS)}") from None
