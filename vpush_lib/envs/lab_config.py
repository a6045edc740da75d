"""The lab preset's settings (``shared/paper/lab_protocol.md``): its gains, limits and joint bounds,
its reward table, its Kalman filters and :class:`LabConfig`, the configuration of
:class:`~vpush_lib.envs.lab.LabPushEnv`. Every number here is a row of the lab's protocol; where the
study departs from it, the protocol table of the book says so and why. SI units."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..errors import ParameterError
from ..origins import origins
from ..sim.pushes import Push
from ..sim.robot import ACTUATED_JOINTS
from .stepping import SteppingConfig

__all__ = ["LAB_GAINS", "LAB_TORQUE_LIMITS", "LAB_VELOCITY_LIMITS", "LAB_JOINT_BOUNDS", "LAB_REWARD",
           "LabRewardConfig", "KalmanConfig", "LabConfig"]


def _per_joint(torso: float, leg: tuple[float, float, float, float, float]) -> np.ndarray:
    """11 values in ACTUATED_JOINTS order from the torso's and one leg's (hip roll, hip pitch, knee,
    ankle pitch, ankle roll), the same on both legs."""
    return np.array([torso, *leg, *leg], dtype=float)


#: The lab's training gains ``(K_p (N m/rad), K_d (N m s/rad))`` per joint (lab_protocol.md).
LAB_GAINS: tuple[np.ndarray, np.ndarray] = (
    _per_joint(3000.0, (1500.0, 2000.0, 2000.0, 2000.0, 1000.0)),
    _per_joint(300.0, (150.0, 180.0, 120.0, 120.0, 100.0)),
)
#: Torque limits (N m): hip and knee 350, ankle 205, torso pitch 150.
LAB_TORQUE_LIMITS = _per_joint(150.0, (350.0, 350.0, 350.0, 205.0, 205.0))
#: Velocity limits (rad/s): hip pitch and knee 6.11, hip roll 7, ankle 11, torso 9.
LAB_VELOCITY_LIMITS = _per_joint(9.0, (7.0, 6.11, 6.11, 11.0, 11.0))
#: The joint bounds the actor's [-1, 1] is rescaled to (rad), ``(lower, upper)``: torso pitch
#: [-0.13, 0.67]; hip roll [-0.55, 0.47] on the right, mirrored on the left; hip pitch [-2.42, 1.62];
#: knee [-0.08, 2.06]; ankle pitch [-0.93, 0.65]; ankle roll [-0.4, 0.4].
LAB_JOINT_BOUNDS: tuple[np.ndarray, np.ndarray] = (
    np.array([-0.13, -0.47, -2.42, -0.08, -0.93, -0.4, -0.55, -2.42, -0.08, -0.93, -0.4]),
    np.array([0.67, 0.55, 1.62, 2.06, 0.65, 0.4, 0.47, 1.62, 2.06, 0.65, 0.4]),
)
assert len(ACTUATED_JOINTS) == 11 and ACTUATED_JOINTS[1] == "leftHipRoll" and ACTUATED_JOINTS[6] == "rightHipRoll"

#: The lab's reward table: term -> (alpha, weight). Errors from the CoM relative to the support centre.
LAB_REWARD: dict[str, tuple[float, float]] = {
    "com_xy": (19.51, 2.0),        # m, CoM - support centre
    "com_z": (113.84, 3.0),        # m, CoM height over the centre - 1.02 x nominal
    "com_vel_xy": (0.57, 2.0),     # m/s, CoM velocity - capture-point target -(c - centre) sqrt(g/h)
    "com_vel_z": (3.69, 1.0),      # m/s
    "torso_pitch": (4.68, 1.0),    # quaternion y component of the torso
    "torso_roll": (4.68, 1.0),     # quaternion x component of the torso
    "pelvis_pitch": (4.68, 1.0),
    "pelvis_roll": (4.68, 1.0),
    "force_left": (2e-5, 1.0),     # N, normal force - m g / 2
    "force_right": (2e-5, 1.0),
}


@dataclass
class LabRewardConfig:
    """The lab's reward (:func:`lab_reward`): the table :data:`LAB_REWARD`, ``r = scale (sum_i w_i
    exp(-alpha_i e_i^2)) / sum_i w_i`` with ``scale`` 10 and ``sum_i w_i`` 14, plus ``no_contact``
    (-1) at a tick where neither foot touches and ``fall`` (-10) on the step that ends in a fall.
    ``height_factor`` 1.02: the CoM height target over the nominal height."""

    table: dict[str, tuple[float, float]] = field(default_factory=lambda: dict(LAB_REWARD))
    scale: float = 10.0
    no_contact: float = -1.0
    fall: float = -10.0
    height_factor: float = 1.02
    contact_n: float = 1.0  # N: a foot "touches" above this normal force

    def validate(self) -> None:
        if set(self.table) != set(LAB_REWARD):
            raise ParameterError(f"LabRewardConfig.table must have the terms {sorted(LAB_REWARD)}, got {sorted(self.table)}")
        for k, (a, w) in self.table.items():
            if not (a >= 0 and w >= 0 and math.isfinite(a) and math.isfinite(w)):
                raise ParameterError(f"LabRewardConfig.table[{k!r}]=({a}, {w}): allowed alpha >= 0, weight >= 0")
        if not 0.5 <= self.height_factor <= 1.5:
            raise ParameterError(f"LabRewardConfig.height_factor={self.height_factor}: allowed [0.5, 1.5]")


@dataclass
class KalmanConfig:
    """The lab's scalar Kalman filters on the joint angles and velocities (random-walk model):
    process noise ``Q`` and measurement noise ``R`` of each."""

    q_process: float = 1e-6
    q_measure: float = 1e-4
    qd_process: float = 1e-5
    qd_measure: float = 1e-3
    enabled: bool = True


@origins(
    lab=("sim_hz", "pd_hz", "policy_hz", "kp", "kd", "tau_max", "v_max", "joint_lower", "joint_upper", "kalman",
         "torque_mode", "filter_hz", "force_scale_n", "reward", "settle_s", "episode_s", "push_times_s",
         "push_duration_s", "push_force_std_n", "fall_height_m", "friction"),
    study=("solver_iterations",),  # Bullet's default; the lab states none
    addition=("action_mode", "offset_scale_rad",  # the study's action path, an ablation switch (absolute: the lab's)
              "stepping", "push_sampler", "push_small_ns", "push_large_ns",  # issue 46's stepping fine-tune (off: the lab's)
              "push_large_aim_share", "push_large_aim_deg"),
    run=("pushes", "ground_truth", "valkyrie_dir", "obs_noise_std"),  # obs_noise_std: the evaluation's sweep
)
@dataclass
class LabConfig:
    """The lab preset's parameters (SI units); the module docstring states the model.

    ``push_force_std_n``: the std of the training pushes' force (N) before its absolute value is
    taken: the lab's DDPG script draws N(0, 300 N), about 12 N s over 40 ms. ``pushes`` (a list of
    :class:`~vpush_lib.sim.pushes.Push`, times from the first action) replaces the random pushes
    when given. ``obs_noise_std`` (0 in training; the evaluation's noise sweep): Gaussian noise of that
    std added to every channel of every 500 Hz row, in the channel's own units, before the lab's
    scaling and the filter. ``torque_mode``: ``"velocity_motor"`` (the lab's) or ``"torque"`` (raw torque control).
    ``action_mode``: ``"absolute"`` (the lab's: [-1, 1] onto the joint bounds) or ``"offset"`` (an
    ablation: the study's action path, ``q* = q_nominal + offset_scale_rad a`` within the bounds, so
    that ``a = 0`` holds the pose). ``stepping``: the capture-point-gated lift and touch-down terms
    (:mod:`vpush_lib.envs.stepping`; off by default, as in the lab). ``push_sampler``: ``"lab"``
    (the force ``|N(0, push_force_std_n)|``) or ``"mixture"`` (each push's impulse, with equal
    odds, uniform in ``push_small_ns`` or in ``push_large_ns``, N s, over ``push_duration_s``).
    ``push_large_aim_share`` (0: off, every direction uniform over 360 deg): the share of the
    mixture's large pushes whose direction is drawn uniform in ``push_large_aim_deg`` (deg, the
    force's heading; (-45, 45) aims the force forward, a push from behind) instead.
    """

    sim_hz: float = 1000.0
    pd_hz: float = 500.0
    policy_hz: float = 25.0
    kp: np.ndarray = field(default_factory=lambda: LAB_GAINS[0].copy())
    kd: np.ndarray = field(default_factory=lambda: LAB_GAINS[1].copy())
    tau_max: np.ndarray = field(default_factory=lambda: LAB_TORQUE_LIMITS.copy())
    v_max: np.ndarray = field(default_factory=lambda: LAB_VELOCITY_LIMITS.copy())
    joint_lower: np.ndarray = field(default_factory=lambda: LAB_JOINT_BOUNDS[0].copy())
    joint_upper: np.ndarray = field(default_factory=lambda: LAB_JOINT_BOUNDS[1].copy())
    kalman: KalmanConfig = field(default_factory=KalmanConfig)
    torque_mode: str = "velocity_motor"
    action_mode: str = "absolute"
    offset_scale_rad: float = 0.5
    filter_hz: float = 10.0
    force_scale_n: float = 800.0
    reward: LabRewardConfig = field(default_factory=LabRewardConfig)
    settle_s: float = 1.0
    episode_s: float = 16.0
    push_times_s: tuple[float, ...] = (1.0, 6.0, 11.0)
    push_duration_s: float = 0.04
    push_force_std_n: float = 300.0
    push_sampler: str = "lab"
    push_small_ns: tuple[float, float] = (10.0, 50.0)
    push_large_ns: tuple[float, float] = (60.0, 150.0)
    push_large_aim_share: float = 0.0
    push_large_aim_deg: tuple[float, float] = (-45.0, 45.0)
    stepping: SteppingConfig = field(default_factory=SteppingConfig)
    pushes: list[Push] | None = None
    fall_height_m: float = 0.3
    solver_iterations: int = 50
    friction: float = 1.0
    ground_truth: bool = True
    valkyrie_dir: str | None = None
    obs_noise_std: float = 0.0

    def __post_init__(self) -> None:
        # from a run's JSON (run.json's env_config, --lab-env): nested configs as dicts, pairs as lists
        if isinstance(self.stepping, dict):
            self.stepping = SteppingConfig(**self.stepping)
        if isinstance(self.reward, dict):
            self.reward = LabRewardConfig(**self.reward)
        if isinstance(self.kalman, dict):
            self.kalman = KalmanConfig(**self.kalman)
        for name in ("push_small_ns", "push_large_ns", "push_large_aim_deg", "push_times_s"):
            if isinstance(getattr(self, name), list):
                setattr(self, name, tuple(getattr(self, name)))

    def validate(self) -> None:
        """Raise :class:`~vpush_lib.errors.ParameterError` naming the first bad parameter and its range."""
        ratio = self.sim_hz / self.pd_hz
        ticks = self.pd_hz / self.policy_hz
        checks = [
            ("sim_hz", 100.0 <= self.sim_hz <= 5000.0, "[100, 5000] Hz"),
            ("pd_hz", 1.0 <= self.pd_hz <= self.sim_hz and abs(ratio - round(ratio)) < 1e-9,
             "a divisor of sim_hz"),
            ("policy_hz", 1.0 <= self.policy_hz <= self.pd_hz and abs(ticks - round(ticks)) < 1e-9,
             "a divisor of pd_hz"),
            ("filter_hz", 0.0 < self.filter_hz < self.pd_hz / 2, "(0, pd_hz/2) Hz"),
            ("torque_mode", self.torque_mode in ("velocity_motor", "torque"), "'velocity_motor' or 'torque'"),
            ("action_mode", self.action_mode in ("absolute", "offset"), "'absolute' or 'offset'"),
            ("offset_scale_rad", 0.0 < self.offset_scale_rad <= 2.0, "(0, 2] rad"),
            ("force_scale_n", self.force_scale_n > 0, "> 0 N"),
            ("settle_s", 0.0 <= self.settle_s <= 10.0, "[0, 10] s"),
            ("episode_s", 0.0 < self.episode_s <= 600.0, "(0, 600] s"),
            ("push_duration_s", 0.0 < self.push_duration_s <= 1.0, "(0, 1] s"),
            ("push_force_std_n", 0.0 <= self.push_force_std_n <= 1e5, "[0, 1e5] N"),
            ("push_sampler", self.push_sampler in ("lab", "mixture"), "'lab' or 'mixture'"),
            ("push_small_ns", _interval_ok(self.push_small_ns), "(lo, hi) with 0 <= lo <= hi <= 1000 N s"),
            ("push_large_ns", _interval_ok(self.push_large_ns), "(lo, hi) with 0 <= lo <= hi <= 1000 N s"),
            ("push_large_aim_share", 0.0 <= self.push_large_aim_share <= 1.0, "[0, 1]"),
            ("push_large_aim_deg", len(self.push_large_aim_deg) == 2
             and -360.0 <= self.push_large_aim_deg[0] <= self.push_large_aim_deg[1] <= 360.0,
             "(lo, hi) deg with -360 <= lo <= hi <= 360"),
            ("push_times_s", self.pushes is not None or all(0.0 <= t < self.episode_s for t in self.push_times_s),
             "each in [0, episode_s) (unless pushes are given)"),
            ("fall_height_m", 0.0 <= self.fall_height_m < 1.0, "[0, 1) m"),
            ("solver_iterations", isinstance(self.solver_iterations, int) and 1 <= self.solver_iterations <= 500,
             "an integer in [1, 500]"),
            ("friction", 0.0 < self.friction <= 5.0, "(0, 5]"),
            ("obs_noise_std", 0.0 <= self.obs_noise_std <= 10.0, "[0, 10] (each channel's own units)"),
        ]
        for name, ok, allowed in checks:
            if not ok:
                raise ParameterError(f"LabConfig.{name}={getattr(self, name)!r} is out of range: allowed {allowed}")
        for name in ("kp", "kd", "tau_max", "v_max", "joint_lower", "joint_upper"):
            arr = np.asarray(getattr(self, name), dtype=float)
            if arr.shape != (11,) or not np.all(np.isfinite(arr)):
                raise ParameterError(f"LabConfig.{name} must be 11 finite values, got {arr}")
            if name != "joint_lower" and name != "joint_upper" and np.any(arr < 0):
                raise ParameterError(f"LabConfig.{name} must be >= 0, got {arr}")
        if np.any(np.asarray(self.joint_upper) <= np.asarray(self.joint_lower)):
            raise ParameterError("LabConfig.joint_upper must exceed joint_lower on every joint")
        k = self.kalman
        for name in ("q_process", "q_measure", "qd_process", "qd_measure"):
            if not getattr(k, name) > 0:
                raise ParameterError(f"KalmanConfig.{name}={getattr(k, name)!r}: allowed > 0")
        self.reward.validate()
        self.stepping.validate()
        if self.pushes is not None:
            for push in self.pushes:
                if not isinstance(push, Push):
                    raise ParameterError(f"LabConfig.pushes must hold Push objects, got {push!r}")

    @property
    def ticks(self) -> int:
        """PD ticks per action (20)."""
        return int(round(self.pd_hz / self.policy_hz))

    @property
    def hold(self) -> int:
        """Physics steps a PD torque is held (2)."""
        return int(round(self.sim_hz / self.pd_hz))


def _interval_ok(pair) -> bool:
    try:
        lo, hi = (float(v) for v in pair)
    except (TypeError, ValueError):
        return False
    return 0.0 <= lo <= hi <= 1000.0
