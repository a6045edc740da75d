"""The environment's parameters (:class:`EnvConfig`): rates, PD gains, filter, noise, pushes, resets.

The paper's values (Sec. II-A, Table I: 500 Hz PD, 25 Hz policy, 10 Hz filter) are the defaults; the
fields marked "(not in the paper)" are the study's additions, off by default. The lab's own
environment has its own configuration (:class:`vpush_lib.envs.lab.LabConfig`). SI units.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..errors import ParameterError
from ..origins import origins
from ..sim.pushes import Push, RandomPushSchedule
from .rewards import RewardConfig

__all__ = ["EnvConfig"]


def _default_kp() -> np.ndarray:
    # torso, then per leg: hip roll, hip pitch, knee, ankle pitch, ankle roll (Nm/rad)
    leg = [3000.0, 3000.0, 3000.0, 2000.0, 1000.0]
    return np.array([3000.0] + leg + leg)


def _default_kd() -> np.ndarray:
    # Explicit damping at 500 Hz: higher values (e.g. 150 on hips and knees) make the stance
    # bounce and rock under small target changes; these survive 0.05 rad target noise.
    leg = [45.0, 45.0, 45.0, 3.0, 1.5]
    return np.array([90.0] + leg + leg)


@origins(
    paper=("sim_hz", "policy_hz", "sense_hz", "filter_hz", "drop_max_m", "reward"),
    study=("target_ramp", "kp", "kd", "action_scale", "episode_s", "friction", "solver_iterations", "fall_height_m"),
    addition=("kd_ankle_stance", "stance_force_n", "obs_noise_std", "obs_noise_max", "reference_states", "reference_prob",
              "action_filter_hz", "max_flight_s", "drop_prob"),
    run=("ground_truth", "pushes", "drop_height_m", "valkyrie_dir"),
)
@dataclass
class EnvConfig:
    """Parameters of the environment; SI units.

    Attributes:
        sim_hz: physics and PD rate (500 Hz). policy_hz: action rate (25 Hz). sense_hz: rate at
        which the 47 observation channels are sampled and filtered (the paper's 500 Hz; a divisor
        such as 100 Hz makes the environment about twice as fast).
        action_scale: rad per unit action (per joint or scalar).
        filter_hz: Butterworth cut-off (Hz); ``None`` disables the filter.
        obs_noise_std: std of Gaussian noise on each raw observation channel.
        obs_noise_max: (not in the paper; ``None``: off) each episode draws its noise std uniformly
            from ``[obs_noise_std, obs_noise_max]`` (domain randomisation of the sensor noise).
        episode_s: truncation time (s). pushes: scripted pushes (a list of :class:`Push`) or a
        :class:`RandomPushSchedule`; ``None`` means no push. drop_height_m: start this far above
        the ground (the 0.55 m drop landing of Sec. II-C). friction: lateral friction of feet and ground.
        fall_height_m: terminate when the pelvis is lower than this.
        target_ramp: the PD reference ramps from the previous target to the new one over this
        fraction of the policy period (0: a step every 40 ms, which makes the feet bounce).
        kd_ankle_stance: ankle pitch and roll damping (N m s/rad) while that sole carries more than
        ``stance_force_n`` (N), updated at ``sense_hz``; otherwise ``kd`` applies.
        ground_truth: compute the centroidal angular momentum for ``info`` (training can skip it).
        solver_iterations: Bullet's contact-solver iterations per physics step (its default, 50,
        costs 120 us a step on this model; 20 gives the same stance and push responses, see
        ``tests/envs/test_env.py``, at 80 us).
        reference_states: a ``.npz`` of :mod:`vpush_lib.envs.reference_states`; with probability
        ``reference_prob`` a reset without explicit ``pushes`` starts from one of its states (drawn
        uniformly, PD targets at its joint angles, no push: the state is already pushed) instead of
        standing. ``info["reference_start"]`` tells which episodes did.
        action_filter_hz: (not in the paper; ``None``: off) a first-order low-pass of the joint
        targets at the policy rate, ``q_target <- q_target + beta (q_cmd - q_target)`` with
        ``beta = 1 - exp(-2 pi action_filter_hz / policy_hz)``: it damps step-to-step dither of the
        targets at the cost of a lag of about ``1 / (2 pi action_filter_hz)`` s.
        max_flight_s: (not in the paper; ``None``: off) terminate the episode, like a fall, once
        both feet have been off the ground (normal force < 1 N each, sampled at ``sense_hz``) for
        longer than this since the robot first touched down: 0 ends it at the first sampled hop.
        A training device against hopping; ``info["hopped"]`` flags such an end (and
        ``info["flight_s"]`` holds the longest flight within the policy step, s, whether or not
        the limit is set); a drop start is not cut short while it falls.
        drop_prob, drop_max_m: (not in the paper; 0: off) with probability ``drop_prob`` a reset
        without explicit ``pushes`` (and not from a reference state) starts the standing pose
        ``h ~ U(0, drop_max_m]`` m above the ground, at rest and without a push: the drop landing of
        Sec. II-C as a training episode, so that training on pushes does not unlearn landing.
        ``info["drop_start"]`` tells which episodes did.
    """

    sim_hz: float = 500.0
    policy_hz: float = 25.0
    sense_hz: float = field(default=500.0, metadata={"help": "observation sampling rate (Hz)"})
    kd_ankle_stance: tuple[float, float] = (75.0, 30.0)
    target_ramp: float = 1.0
    stance_force_n: float = 50.0
    ground_truth: bool = True
    kp: np.ndarray = field(default_factory=_default_kp)
    kd: np.ndarray = field(default_factory=_default_kd)
    action_scale: float | np.ndarray = 0.5
    filter_hz: float | None = 10.0
    obs_noise_std: float = field(default=0.0, metadata={
        "help": "std of Gaussian noise on each raw observation channel in training (its units)", "flag": "obs-noise"})
    obs_noise_max: float | None = field(default=None, metadata={
        "help": "draw each training episode's noise std from [--obs-noise, this] (unset: fixed)"})
    episode_s: float = field(default=6.0, metadata={"help": "episode length (s)"})
    pushes: list[Push] | RandomPushSchedule | None = None
    drop_height_m: float = 0.0
    friction: float = 1.0
    solver_iterations: int = 50
    fall_height_m: float = 0.65
    reward: RewardConfig = field(default_factory=RewardConfig)
    valkyrie_dir: str | None = None
    reference_states: str | None = field(default=None, metadata={
        "help": "a .npz of `vpush reference-states`: start some episodes mid-recovery (RSI)"})
    reference_prob: float = field(default=0.0, metadata={"help": "share of episodes started from --reference-states"})
    action_filter_hz: float | None = field(default=None, metadata={
        "help": "low-pass the joint targets at the policy rate with this cut-off (Hz; unset: off, as in the paper)"})
    max_flight_s: float | None = field(default=None, metadata={
        "help": "end an episode as failed once both feet are off the ground longer than this (s; unset: off)"})
    drop_prob: float = field(default=0.0, metadata={
        "help": "share of episodes started in the air, at rest, without a push (0: none, as in the paper)"})
    drop_max_m: float = field(default=0.55, metadata={
        "help": "drop starts fall from U(0, this] m above the ground (0.55: the drop of Sec. II-C)"})

    def validate(self) -> None:
        """Raise ``ValueError`` naming the first bad parameter and its allowed range."""
        checks = [
            ("sim_hz", 100.0 <= self.sim_hz <= 5000.0, "[100, 5000] Hz"),
            ("policy_hz", 1.0 <= self.policy_hz <= self.sim_hz, f"[1, sim_hz={self.sim_hz}] Hz"),
            ("policy_hz", abs(self.sim_hz / self.policy_hz - round(self.sim_hz / self.policy_hz)) < 1e-9,
             "a divisor of sim_hz"),
            ("sense_hz", self.policy_hz <= self.sense_hz <= self.sim_hz, "[policy_hz, sim_hz] Hz"),
            ("sense_hz", abs(self.sim_hz / self.sense_hz - round(self.sim_hz / self.sense_hz)) < 1e-9
             and abs(self.sense_hz / self.policy_hz - round(self.sense_hz / self.policy_hz)) < 1e-9,
             "a divisor of sim_hz and a multiple of policy_hz"),
            ("episode_s", 0.0 < self.episode_s <= 600.0, "(0, 600] s"),
            ("drop_height_m", 0.0 <= self.drop_height_m <= 2.0, "[0, 2] m"),
            ("friction", 0.0 < self.friction <= 5.0, "(0, 5]"),
            ("solver_iterations", isinstance(self.solver_iterations, int) and 1 <= self.solver_iterations <= 500,
             "an integer in [1, 500]"),
            ("obs_noise_std", self.obs_noise_std >= 0.0, ">= 0"),
            ("obs_noise_max", self.obs_noise_max is None
             or (math.isfinite(self.obs_noise_max) and self.obs_noise_max >= self.obs_noise_std), "None or >= obs_noise_std"),
            ("filter_hz", self.filter_hz is None or 0.0 < self.filter_hz < self.sense_hz / 2, "(0, sense_hz/2) Hz"),
            ("reference_prob", 0.0 <= self.reference_prob <= 1.0, "[0, 1]"),
            ("action_filter_hz", self.action_filter_hz is None
             or (math.isfinite(self.action_filter_hz) and 0.0 < self.action_filter_hz <= self.policy_hz / 2),
             "None or (0, policy_hz/2] Hz"),
            ("max_flight_s", self.max_flight_s is None
             or (math.isfinite(self.max_flight_s) and 0.0 <= self.max_flight_s <= self.episode_s),
             "None or [0, episode_s] s"),
            ("drop_prob", 0.0 <= self.drop_prob <= 1.0, "[0, 1]"),
            ("drop_max_m", 0.0 < self.drop_max_m <= 2.0, "(0, 2] m"),
            ("reference_prob", self.reference_prob == 0.0 or self.reference_states is not None,
             "0 unless reference_states names a file"),
        ]
        for name, ok, allowed in checks:
            if not ok:
                raise ParameterError(f"EnvConfig.{name}={getattr(self, name)!r} is out of range: allowed {allowed}")
        self.reward.validate()
        for name in ("kp", "kd"):
            arr = np.asarray(getattr(self, name), dtype=float)
            if arr.shape != (11,) or not np.all(np.isfinite(arr)) or np.any(arr < 0):
                raise ParameterError(f"EnvConfig.{name} must be 11 finite gains >= 0, got {arr}")
        if isinstance(self.pushes, list):
            for push in self.pushes:
                if not isinstance(push, Push):
                    raise ParameterError(f"EnvConfig.pushes must hold Push objects, got {push!r}")

