"""One training run's configuration (:class:`TrainConfig`, every field with its origin), built for a
preset (:func:`preset_config`, :func:`lab_train_config`) and checked against it
(:meth:`~vpush_lib.learning.presets.Preset.check_train`); :func:`env_config_for_training` gives the
configuration of the environment it trains in. SI units; impulses in N s."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from ..errors import ParameterError
from ..origins import origins
from .presets import PRESETS, get_preset

__all__ = ["TrainConfig", "env_config_for_training", "preset_config", "lab_train_config", "PRESETS"]


@origins(
    paper=("net_arch",),  # Fig. 4: the actor's 100 + 50 + 25 = 175 activations of Fig. 7
    lab=("gae_lambda",),
    study=("timesteps", "gamma", "target_kl", "n_steps", "batch_size", "critic_lr", "log_std_init", "n_critic_updates",
           "cg_max_steps", "env", "reward", "pushes", "preset"),
    addition=("log_std_joints", "start_impulse_ns", "level_step_ns", "max_impulse_ns", "window", "promote_rate",
              "demote_rate", "use_sde", "sde_sample_freq", "log_std_bounds"),
    run=("seed", "n_envs", "checkpoint_every", "max_hours", "init_from"),
)
@dataclass
class TrainConfig:
    """Parameters of one training run (SI units; impulses in N s)."""

    timesteps: int = field(default=1_500_000, metadata={"help": "total policy steps (25 Hz)"})
    seed: int = field(default=0, metadata={"help": "random seed (environments, pushes, network initialisation)"})
    n_envs: int = field(default=1, metadata={"help": "environments (processes when > 1)"})
    gamma: float = field(default=0.99, metadata={"help": "discount per policy step (the authors' lab: 0.95)"})
    gae_lambda: float = field(default=0.95, metadata={"help": "GAE lambda"})
    target_kl: float = 0.01
    n_steps: int = field(default=2048, metadata={"help": "policy steps per env per TRPO update"})
    batch_size: int = 256
    critic_lr: float = 1e-3
    net_arch: tuple[int, ...] = (100, 50, 25)
    log_std_init: float = field(default=-3.0, metadata={
        "help": "initial log std of the Gaussian policy (action units; 1 unit = 0.5 rad)"})  # std 0.05 -> 0.025 rad of white target noise; 0.07 rad topples it
    # per-joint overrides of log_std_init (torso, then hip roll, hip pitch, knee, ankle pitch, ankle
    # roll of each leg): hip-pitch and knee noise explores steps, ankle noise only tips the feet
    log_std_joints: tuple[float, ...] | None = field(default=None, metadata={
        "help": "comma list of log stds: torso then one leg (hip roll, hip pitch, knee, ankle pitch, ankle roll), or 11"})
    start_impulse_ns: float = field(default=20.0, metadata={"help": "first curriculum level (N s)",
                                                            "flag": "start-impulse"})
    level_step_ns: float = 10.0
    max_impulse_ns: float = 250.0
    window: int = 64
    promote_rate: float = field(default=0.8, metadata={
        "help": "survival rate over the curriculum window that raises the level"})
    demote_rate: float = 0.4
    checkpoint_every: int = field(default=50_000, metadata={"help": "policy steps between checkpoints"})
    max_hours: float | None = field(default=None, metadata={
        "help": "stop (and checkpoint) after this wall time (h; unset: no limit)"})
    env: dict[str, Any] = field(default_factory=lambda: {"sense_hz": 100.0, "episode_s": 5.0,
                                                         "ground_truth": False})
    reward: dict[str, Any] = field(default_factory=dict)  # RewardConfig fields that differ from its defaults
    pushes: dict[str, Any] = field(default_factory=dict)  # RandomPushSchedule fields besides max_impulse_ns
    init_from: str | None = field(default=None, metadata={
        "help": "policy folder whose weights and normaliser start a new run"})
    use_sde: bool = field(default=False, metadata={
        "help": "state-dependent exploration (gSDE): noise that is a function of the state, not white"})
    sde_sample_freq: int = field(default=-1, metadata={
        "help": "with --use-sde: redraw the exploration matrix every this many steps (-1: once per rollout)"})
    preset: str = field(default="study", metadata={
        "help": "the environment: 'study' (ValkyriePushEnv, reward (4) and the study's terms) or 'lab' (the lab's "
                "own environment and TRPO settings, lab_protocol.md: see vpush_lib.learning.presets)", "choices": ("study", "lab")})
    n_critic_updates: int = 10
    cg_max_steps: int = 15
    log_std_bounds: tuple[float, float] | None = None

    def validate(self) -> None:
        """Raise :class:`~vpush_lib.errors.ParameterError` (a ``ValueError``) naming the first bad parameter and its range."""
        checks = [
            ("timesteps", self.timesteps >= 1, ">= 1"),
            ("n_envs", 1 <= self.n_envs <= 64, "[1, 64]"),
            ("gamma", 0.0 < self.gamma <= 1.0, "(0, 1]"),
            ("gae_lambda", 0.0 <= self.gae_lambda <= 1.0, "[0, 1]"),
            ("target_kl", self.target_kl > 0, "> 0"),
            ("n_steps", self.n_steps >= 2, ">= 2"),
            ("batch_size", 1 <= self.batch_size <= self.n_steps * self.n_envs, "[1, n_steps * n_envs]"),
            ("start_impulse_ns", 0 <= self.start_impulse_ns <= self.max_impulse_ns, "[0, max_impulse_ns]"),
            ("promote_rate", 0 < self.promote_rate <= 1, "(0, 1]"),
            ("demote_rate", 0 <= self.demote_rate < self.promote_rate, "[0, promote_rate)"),
            ("window", self.window >= 1, ">= 1"),
            ("checkpoint_every", self.checkpoint_every >= 1, ">= 1"),
        ]
        for name, ok, allowed in checks:
            if not ok:
                raise ParameterError(f"TrainConfig.{name}={getattr(self, name)!r} out of range: allowed {allowed}")
        if self.use_sde and self.log_std_joints is not None:
            raise ParameterError("TrainConfig.log_std_joints: allowed only with use_sde=False (gSDE's log std is a matrix)")
        if self.log_std_joints is not None and len(self.log_std_joints) not in (6, 11):
            raise ParameterError(f"TrainConfig.log_std_joints has {len(self.log_std_joints)} values: allowed 6 "
                             "(torso + one leg, mirrored) or 11")
        get_preset(self.preset).check_train(self)  # ParameterError naming the allowed presets


def env_config_for_training(cfg: TrainConfig):
    """The configuration of the environment the policy trains in (:meth:`~.presets.Preset.training_env_config`):
    for the study, random pushes on the curriculum's first level (an :class:`~vpush_lib.envs.config.EnvConfig`);
    for the lab preset, a :class:`~vpush_lib.envs.lab.LabConfig` with ``cfg.env``'s fields."""
    return get_preset(cfg.preset).training_env_config(cfg)


def preset_config(name: str, **free: Any) -> TrainConfig:
    """The TrainConfig of preset ``name`` with the run's own choices ``free``
    (:meth:`~.presets.Preset.train_fields`)."""
    return TrainConfig(**get_preset(name).train_fields(**free))


def lab_train_config(env: dict[str, Any] | None = None, **free: Any) -> TrainConfig:
    """The lab preset's TrainConfig; ``env`` holds :class:`~vpush_lib.envs.lab.LabConfig` fields that
    differ from the lab's (for example ``push_force_std_n``), ``free`` the fields of
    :data:`~.presets.LAB_FREE`."""
    return preset_config("lab", env=env, **free)
