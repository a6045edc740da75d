"""The lab preset: the Edinburgh lab's own Valkyrie push-recovery environment (``lab_protocol.md``).

Every number here is a row of ``shared/paper/lab_protocol.md`` (the lab's public framework, the one
behind ref. [5] of the paper); where this module departs from it, the protocol table of the book
says so and why. It differs from the study's :class:`~vpush_lib.envs.push_env.ValkyriePushEnv` in
its low level, its action path, its reward and its episodes:

* **Low level.** Physics at ``sim_hz`` = 1000 Hz; a PD at ``pd_hz`` = 500 Hz whose torque is held for
  2 physics steps,

      tau = clip(K_p (q* - q_hat) - K_d qdot_hat, -tau_max, tau_max)                    (N m)

  on scalar Kalman estimates ``q_hat``, ``qdot_hat`` (:class:`ScalarKalman`), applied as the lab
  applies it: a velocity motor with target velocity ``sign(tau) v_max`` and maximum force ``|tau|``.
* **Action.** Absolute targets: ``a`` in [-1, 1]^11 rescaled linearly to :data:`LAB_JOINT_BOUNDS`;
  the PD reference goes from the last target to the new one along the cubic of
  :func:`cubic_targets` (zero end velocities) over the 40 ms policy period, at 500 Hz.
* **Observation.** The paper's 47 channels (:data:`~vpush_lib.envs.observation.OBS_LAYOUT`), sampled at
  500 Hz and filtered by the first-order Butterworth at 10 Hz, ``y = 0.0592 (x_k + x_{k-1}) +
  0.8816 y_{k-1}``; scaled as the lab scales them (joint velocities / v_max, foot forces / 800 N),
  no running normalisation.
* **Reward** (:func:`lab_reward`), at every PD tick and averaged over the 20 ticks of an action.
* **Episodes.** 1 s of settling under the PD hold, then 16 s (400 actions) with 40 ms pelvis pushes
  at 1, 6 and 11 s in a uniform horizontal direction, force ``|N(0, push_force_std_n)|``. A fall:
  pelvis or CoM below 0.3 m, or any link but the feet on the ground.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from operator import mul
from typing import Any

import numpy as np
import pybullet as p

from ..errors import ParameterError
from ..origins import origins
from ..sim.pushes import Push
from ..sim.robot import ACTUATED_JOINTS
from ..sim.constants import GRAVITY
from ..sim.world import compiled_module
from .config import EnvConfig
from .observation import OBS_DIM, obs_slices
from .push_env import ValkyriePushEnv
from .stepping import SteppingConfig, StepTracker

__all__ = ["LAB_GAINS", "LAB_TORQUE_LIMITS", "LAB_VELOCITY_LIMITS", "LAB_JOINT_BOUNDS", "LAB_REWARD",
           "LabRewardConfig", "KalmanConfig", "LabConfig", "ScalarKalman", "cubic_targets", "support_centre",
           "lab_reward", "LabPushEnv", "make_lab_env"]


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
              "stepping", "push_sampler", "push_small_ns", "push_large_ns"),  # issue 46's stepping fine-tune (off: the lab's)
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
        for name in ("push_small_ns", "push_large_ns", "push_times_s"):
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


class ScalarKalman:
    """Independent scalar Kalman filters on a random walk, one per channel:

        predict:  P <- P + Q
        update:   K = P / (P + R);  x <- x + K (z - x);  P <- (1 - K) P

    ``Q`` the process and ``R`` the measurement noise variance (the lab: angles 1e-6 / 1e-4 rad^2,
    velocities 1e-5 / 1e-3 (rad/s)^2). Started at the first measurement with ``P = R``."""

    def __init__(self, q_process: float, r_measure: float, n: int):
        self.Q, self.R = float(q_process), float(r_measure)
        self.x = np.zeros(n)
        self.P = np.full(n, self.R)

    def reset(self, z: np.ndarray) -> None:
        self.x = np.array(z, dtype=float)
        self.P = np.full(len(self.x), self.R)

    def __call__(self, z) -> np.ndarray:
        P = self.P + self.Q
        K = P / (P + self.R)
        self.x = self.x + K * (np.asarray(z, dtype=float) - self.x)
        self.P = (1.0 - K) * P
        return self.x


def cubic_targets(q0: np.ndarray, q1: np.ndarray, n: int) -> np.ndarray:
    """The PD references of one action (n x 11): the cubic from ``q0`` to ``q1`` with zero end
    velocities, ``q(s) = q0 + (q1 - q0)(3 s^2 - 2 s^3)``, sampled at ``s = k / n``, k = 1..n."""
    s = np.arange(1, n + 1, dtype=float) / n
    h = (3.0 * s * s - 2.0 * s * s * s)[:, None]
    return q0 + h * (np.asarray(q1) - q0)


def support_centre(soles: np.ndarray, forces, contact_n: float) -> tuple[np.ndarray, bool]:
    """The support-polygon centre the lab measures errors from: the soles' midpoint when both touch
    (normal force > ``contact_n``), the one sole in contact, else the midpoint; and whether any touches."""
    left, right = forces[0] > contact_n, forces[1] > contact_n
    if left and not right:
        return soles[0], True
    if right and not left:
        return soles[1], True
    return 0.5 * (soles[0] + soles[1]), bool(left or right)


def lab_reward(com: np.ndarray, com_vel: np.ndarray, soles: np.ndarray, forces, torso_quat, pelvis_quat,
               nominal_height: float, weight_n: float, cfg: LabRewardConfig) -> tuple[float, dict[str, float]]:
    """The lab's reward at one PD tick, and each term ``exp(-alpha e^2)`` (unweighted).

    With ``c`` the CoM, ``p`` the support centre (:func:`support_centre`), ``h`` the nominal CoM
    height over the soles and ``omega = sqrt(g / h)``:

        e_xy   = |c_xy - p_xy|                         e_z  = (c_z - p_z) - 1.02 h
        e_vxy  = |v_xy - v*|, v* = -(c_xy - p_xy) omega   e_vz = v_z
        e_torso pitch / roll = y / x of the torso's quaternion, the same for the pelvis
        e_f,left / right = f_n - m g / 2

        r = 10 sum_i w_i exp(-alpha_i e_i^2) / sum_i w_i  (-1 where neither foot touches)
    """
    centre, touching = support_centre(soles, forces, cfg.contact_n)
    dx, dy = com[0] - centre[0], com[1] - centre[1]
    omega = math.sqrt(GRAVITY / nominal_height)
    vx_t, vy_t = -dx * omega, -dy * omega
    half = 0.5 * weight_n
    errors = {
        "com_xy": dx * dx + dy * dy,
        "com_z": ((com[2] - centre[2]) - cfg.height_factor * nominal_height) ** 2,
        "com_vel_xy": (com_vel[0] - vx_t) ** 2 + (com_vel[1] - vy_t) ** 2,
        "com_vel_z": com_vel[2] ** 2,
        "torso_pitch": torso_quat[1] ** 2,
        "torso_roll": torso_quat[0] ** 2,
        "pelvis_pitch": pelvis_quat[1] ** 2,
        "pelvis_roll": pelvis_quat[0] ** 2,
        "force_left": (forces[0] - half) ** 2,
        "force_right": (forces[1] - half) ** 2,
    }
    terms, total, wsum = {}, 0.0, 0.0
    for name, e2 in errors.items():
        alpha, w = cfg.table[name]
        terms[name] = math.exp(-alpha * e2)
        total += w * terms[name]
        wsum += w
    r = cfg.scale * total / wsum
    if not touching:
        r += cfg.no_contact
    return r, terms


class LabPushEnv(ValkyriePushEnv):
    """The lab's environment on the study's simulator (module docstring); a gymnasium ``Env`` with
    the study's 47-channel observation layout and ``info``.

    :attr:`hold_action` is the action that holds the nominal pose (the PD hold of this preset)."""

    #: what an episode changes beyond the base environment's (see ``get_state``)
    EPISODE_ATTRS = ValkyriePushEnv.EPISODE_ATTRS + ("_kf_q_state", "_kf_qd_state", "_js", "_steps", "_step_tracker")

    def __init__(self, config: LabConfig | None = None, render_mode: str | None = None, **overrides: Any):
        lab = replace(config or LabConfig(), **overrides)
        lab.validate()
        self.lab = lab
        base = EnvConfig(sim_hz=lab.sim_hz, policy_hz=lab.policy_hz, sense_hz=lab.pd_hz, filter_hz=lab.filter_hz,
                         kp=np.asarray(lab.kp, float), kd=np.asarray(lab.kd, float), episode_s=lab.episode_s,
                         solver_iterations=lab.solver_iterations, friction=lab.friction,
                         fall_height_m=lab.fall_height_m, valkyrie_dir=lab.valkyrie_dir, ground_truth=lab.ground_truth, kd_ankle_stance=(0.0, 0.0),
                         target_ramp=1.0, obs_noise_std=lab.obs_noise_std)
        self._kf_q = ScalarKalman(lab.kalman.q_process, lab.kalman.q_measure, 11)
        self._kf_qd = ScalarKalman(lab.kalman.qd_process, lab.kalman.qd_measure, 11)
        super().__init__(base, render_mode=render_mode)
        self.kd = np.asarray(lab.kd, dtype=float)  # the base's stance-damping switch is not the lab's
        self.tau_max = np.asarray(lab.tau_max, dtype=float)
        self.v_max = np.asarray(lab.v_max, dtype=float)
        self.lower_a = np.asarray(lab.joint_lower, dtype=float)
        self.upper_a = np.asarray(lab.joint_upper, dtype=float)
        self.hold_action = (np.zeros(11) if lab.action_mode == "offset" else
                            np.clip(2.0 * (self.q_nominal - self.lower_a) / (self.upper_a - self.lower_a) - 1.0,
                                    -1.0, 1.0))
        sl = obs_slices()
        scale = np.ones(OBS_DIM)
        scale[sl["joint_vel"]] = 1.0 / self.v_max
        scale[sl["contact_force"]] = self.mass * GRAVITY / lab.force_scale_n  # the base row is f / (m g)
        self.obs_scale = scale
        # the compiled loop's arguments (sim/pdloop.c run_lab)
        self._lists = [np.asarray(x, dtype=float).tolist() for x in (lab.kp, lab.kd, lab.tau_max, lab.v_max)]
        k = lab.kalman
        self._kalman_args = [k.q_process, k.q_measure, k.qd_process, k.qd_measure, 1.0 if k.enabled else 0.0]
        self._kf_buf = np.zeros((4, 11))
        self._extras = np.zeros((lab.ticks, 22))
        self._settle()
        self._step_tracker = StepTracker(lab.stepping, self.nominal.com_height, lab.pd_hz)

    # ------------------------------------------------------------------ low level
    def targets(self, action: np.ndarray) -> np.ndarray:
        """Joint targets (rad) of an action in [-1, 1]^11: the linear map onto the lab's bounds (or,
        with ``action_mode='offset'``, ``q_nominal + offset_scale_rad a`` clipped to them)."""
        a = np.clip(np.asarray(action, dtype=float), -1.0, 1.0)
        if self.lab.action_mode == "offset":
            return np.clip(self.q_nominal + self.lab.offset_scale_rad * a, self.lower_a, self.upper_a)
        return self.lower_a + 0.5 * (a + 1.0) * (self.upper_a - self.lower_a)

    def pd_torque(self, q_ref: np.ndarray, q_hat: np.ndarray, qd_hat: np.ndarray) -> np.ndarray:
        """``clip(K_p (q* - q_hat) - K_d qdot_hat, -tau_max, tau_max)`` (N m)."""
        return np.clip(self.kp * (q_ref - q_hat) - self.kd * qd_hat, -self.tau_max, self.tau_max)

    def apply_torque(self, tau: np.ndarray) -> None:
        """Apply ``tau``: the lab's velocity motor (target ``sign(tau) v_max``, maximum force ``|tau|``),
        which holds until the next command, or raw torque control (``torque_mode='torque'``), which
        PyBullet applies for the next physics step only (:meth:`_tick` applies it before each)."""
        sim = self.sim
        if self.lab.torque_mode == "velocity_motor":
            p.setJointMotorControlArray(sim.robot, sim.joint_ids, p.VELOCITY_CONTROL,
                                        targetVelocities=(np.sign(tau) * self.v_max).tolist(),
                                        forces=np.abs(tau).tolist(), physicsClientId=sim.client)
        else:
            sim.apply_torques(tau.tolist())

    def _estimate(self, js) -> tuple[np.ndarray, np.ndarray]:
        q = np.fromiter((s[0] for s in js), float, 11)
        qd = np.fromiter((s[1] for s in js), float, 11)
        if not self.lab.kalman.enabled:
            return q, qd
        return self._kf_q(q), self._kf_qd(qd)

    def _tick(self, q_ref: np.ndarray, pushes, t: float) -> tuple[tuple, float]:
        """One PD tick: estimate, torque, ``hold`` physics steps (pushes applied), then the readings
        of :meth:`~vpush_lib.sim.world.ValkyrieSim.grab`. Returns ``(grab, sum_j |tau_j qdot_j|)``."""
        q_hat, qd_hat = self._estimate(self._js)
        tau = self.pd_torque(q_ref, q_hat, qd_hat)
        self.apply_torque(tau)
        sim = self.sim
        power = 0.0
        torque = self.lab.torque_mode == "torque"
        for h in range(self.lab.hold):
            if torque and h:  # PyBullet applies a TORQUE_CONTROL torque for one physics step only
                self.apply_torque(tau)
            for push in pushes:
                if push.active(t):
                    sim.push_link(push)
            sim.step()
            t += self.dt
        g = sim.grab()
        self._js = g[0]
        power = sum(map(abs, map(mul, tau.tolist(), [s[1] for s in g[0]])))  # run_lab's order of sums
        return g, power

    def _settle(self) -> None:
        """``settle_s`` of PD hold from the standing pose; the settled world is every reset's start."""
        sim = self.sim
        sim.restore(self._initial_state)
        self._js = sim.joint_states()
        self._kf_q.reset([s[0] for s in self._js])
        self._kf_qd.reset([s[1] for s in self._js])
        g = None
        for _ in range(int(round(self.lab.settle_s * self.lab.pd_hz))):
            g, _ = self._tick(self.q_nominal, (), 0.0)
        if g is None:
            g = sim.grab()
        self._initial_state = sim.save()
        self._settled = (g, self._kf_q.x.copy(), self._kf_q.P.copy(), self._kf_qd.x.copy(), self._kf_qd.P.copy())
        st = sim.readings(g)
        self._reset_st = st
        self._st = st
        self._reset_raw = np.array(self._row_of(g)) * self.obs_scale

    def _row_of(self, g: tuple) -> list[float]:
        self._qqd_list = g[0]
        return self._row(g)

    # ------------------------------------------------------------------ gym API
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        """Start an episode from the settled stance (:meth:`_settle`). ``options``: ``pushes`` (a list
        of :class:`~vpush_lib.sim.pushes.Push`; default the configured or sampled training pushes) and
        ``drop_height_m`` (in [0, 2] m; > 0 lifts the settled robot that high, at rest, for a drop start)."""
        super(ValkyriePushEnv, self).reset(seed=seed)
        options = options or {}
        self.sim.restore(self._initial_state)
        self.t = 0.0
        self._steps = 0
        self._step_tracker.reset()
        self.q_target = self.q_nominal.copy()
        g, xq, pq, xqd, pqd = self._settled
        self._js = g[0]
        self._kf_q.x, self._kf_q.P, self._kf_qd.x, self._kf_qd.P = xq.copy(), pq.copy(), xqd.copy(), pqd.copy()
        pushes = options.get("pushes", self.lab.pushes)
        if pushes is None:
            pushes = self.sample_pushes(self.np_random)
        self._pushes = list(pushes)
        for push in self._pushes:
            if not isinstance(push, Push):
                raise ParameterError(f"pushes must be Push objects, got {push!r}")
        drop = options.get("drop_height_m", 0.0)
        if not isinstance(drop, (int, float)) or not 0.0 <= float(drop) <= 2.0:
            raise ParameterError(f"drop_height_m={drop!r}: the height of a drop start, a number in [0, 2] m")
        self.reference_start = False
        self.drop_start = float(drop) > 0.0
        if self.drop_start:  # the settled robot lifted, at rest: it falls onto its soles (the paper's drop test)
            self.sim.lift(float(drop))
            g = self.sim.grab()
            self._js = g[0]
            self._st = self.sim.readings(g)
            return self._start(np.array(self._row_of(g)) * self.obs_scale)
        self._st = self._reset_st
        self._qqd_list = self._js
        return self._start(self._reset_raw.copy())

    def sample_pushes(self, rng: np.random.Generator) -> list[Push]:
        """The training pushes of one episode: at each of ``push_times_s``, 40 ms on the pelvis in a
        uniform horizontal direction, the force ``|N(0, push_force_std_n)|`` N (``push_sampler='lab'``)
        or the impulse uniform in ``push_small_ns`` or ``push_large_ns`` with equal odds (``'mixture'``)."""
        lab = self.lab
        out = []
        for t in lab.push_times_s:
            if lab.push_sampler == "mixture":
                lo, hi = lab.push_small_ns if rng.random() < 0.5 else lab.push_large_ns
                impulse = float(rng.uniform(lo, hi))
            else:
                impulse = abs(float(rng.normal(0.0, lab.push_force_std_n))) * lab.push_duration_s
            out.append(Push(impulse_ns=min(impulse, 5000.0),
                            direction_deg=float(rng.uniform(0.0, 360.0)), link="pelvis", time_s=float(t),
                            duration_s=lab.push_duration_s))
        return out

    def step(self, action):
        a = np.array(action, dtype=float).reshape(-1)
        if a.shape != (11,):
            raise ParameterError(f"action must have 11 entries, got shape {np.shape(action)}")
        if not np.all(np.isfinite(a)):
            raise ParameterError("action contains NaN or inf")
        lab, sim = self.lab, self.sim
        q_prev = self.q_target
        self.q_target = self.targets(a)
        refs = cubic_targets(q_prev, self.q_target, lab.ticks)
        rows = self._rows
        pushes = [pu for pu in self._pushes if pu.time_s < self.t + 1.0 / lab.policy_hz + 1e-9
                  and pu.time_s + pu.duration_s > self.t - 1e-9]
        reward_sum, energy, terms_sum = 0.0, 0.0, None
        nominal, rc = self.nominal, lab.reward
        torso_id, t = sim.torso_id, self.t
        flight = 0.0
        if sim.compiled and not pushes:  # the same ticks in compiled code (sim/pdloop.c run_lab), to the bit
            kf = self._kf_buf
            kf[0], kf[1], kf[2], kf[3] = self._kf_q.x, self._kf_q.P, self._kf_qd.x, self._kf_qd.P
            energy, g = compiled_module().run_lab(sim.slot, refs, self._lists[0], self._lists[1], self._lists[2],
                                                  self._lists[3], lab.hold, lab.torque_mode == "velocity_motor",
                                                  self._kalman_args, kf, self._js, rows, self._extras)
            self._kf_q.x, self._kf_q.P, self._kf_qd.x, self._kf_qd.P = kf[0].copy(), kf[1].copy(), kf[2].copy(), kf[3].copy()
            self._js = self._qqd_list = g[0]
            self._st = sim.readings(g)
            ticks = [(e[0:3], e[3:6], np.array([e[6:9], e[9:12]]), e[20:22], e[12:16], e[16:20])
                     for e in self._extras.tolist()]
            t += lab.ticks * lab.hold * self.dt
        else:
            ticks = []
            for k in range(lab.ticks):
                g, power = self._tick(refs[k], pushes, t)
                t += lab.hold * self.dt
                energy += power
                rows[k] = self._row(g)  # also keeps the readings in self._st
                st = self._st
                com = st[1]
                ticks.append((com[:3], com[3:], np.array([st[10], st[11]]), st[13], st[2][torso_id][5], st[8]))
        tracker = self._step_tracker if lab.stepping.active else None
        lift_sum, touchdown = 0.0, 0.0
        for com, com_vel, soles, fn, torso_q, pelvis_q in ticks:
            r, terms = lab_reward(com, com_vel, soles, fn, torso_q, pelvis_q, nominal.com_height, nominal.weight_n, rc)
            reward_sum += r
            if tracker is not None:
                lift, bonus = tracker.tick(com, com_vel, soles, fn)
                lift_sum += lift
                touchdown += bonus
            if terms_sum is None:
                terms_sum = dict(terms)
            else:
                for kk, v in terms.items():
                    terms_sum[kk] += v
            f = self._advance_flight_clock(fn)
            flight = max(flight, f)
        self.t = t
        self._steps += 1
        if self._noise_std > 0:  # sensor noise in each channel's own units, before the scaling and the filter
            rows += self.np_random.normal(0.0, self._noise_std, rows.shape)
        rows *= self.obs_scale
        self._raw = rows[-1].copy()
        self._obs = self.filter.run(rows)
        obs = self._obs
        m = self.measure()
        com_acc = (m["com_vel"] - self._last["com_vel"]) * lab.policy_hz
        self._last = m
        reward = (reward_sum - lift_sum) / lab.ticks + touchdown
        terms = {k: v / lab.ticks for k, v in terms_sum.items()}
        vx, vy, vz = self._st.com[3:]
        blown = not np.isfinite(obs).all() or max(abs(vx), abs(vy), abs(vz)) > 50.0
        fell = bool(m["pelvis_pos"][2] < lab.fall_height_m or m["com"][2] < lab.fall_height_m or m["body_contact"])
        terminated = bool(blown or fell)
        if fell:
            reward += rc.fall
        truncated = bool(self._steps >= int(round(lab.episode_s * lab.policy_hz))) and not terminated
        power = energy / lab.ticks
        info = self.info(m, com_acc, power)
        info.update(reward_terms=terms, ground_impulse=np.zeros(3), fell=fell, blown_up=bool(blown), hopped=False,
                    flight_s=flight, stepping=dict(lift=lift_sum / lab.ticks, touchdown=touchdown))
        if blown:
            obs = np.nan_to_num(obs, nan=0.0, posinf=0.0, neginf=0.0)
            reward = rc.fall
        return np.clip(obs, -1000.0, 1000.0).astype(np.float32), float(reward), terminated, truncated, info

    def _advance_flight_clock(self, normal_force) -> float:
        if normal_force[0] >= 1.0 or normal_force[1] >= 1.0:
            self._touched_down, self._flight_s = True, 0.0
        elif self._touched_down:
            self._flight_s += 1.0 / self.lab.pd_hz
        return self._flight_s

    # ------------------------------------------------------------------ snapshots
    @property
    def _kf_q_state(self):
        return (self._kf_q.x.copy(), self._kf_q.P.copy())

    @_kf_q_state.setter
    def _kf_q_state(self, v):
        self._kf_q.x, self._kf_q.P = v[0].copy(), v[1].copy()

    @property
    def _kf_qd_state(self):
        return (self._kf_qd.x.copy(), self._kf_qd.P.copy())

    @_kf_qd_state.setter
    def _kf_qd_state(self, v):
        self._kf_qd.x, self._kf_qd.P = v[0].copy(), v[1].copy()

    def set_max_impulse(self, impulse_ns: float) -> None:
        """The lab trains without a curriculum: refused, so that no curriculum changes this task."""
        raise ParameterError("LabPushEnv has no push curriculum (the lab's pushes are N(0, push_force_std_n))")


def make_lab_env(**kwargs: Any) -> LabPushEnv:
    """Entry point of ``vpush/ValkyriePushLab-v0``."""
    return LabPushEnv(**kwargs)
