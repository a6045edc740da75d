"""Reward (4) of the paper (Sec. II-B), and the terms this study adds, each labelled.

Per policy step, from the ground truth ``m`` of :meth:`vpush_lib.sim.world.ValkyrieSim.measure`
(world frame, SI units):

    r = r_pose + r_CoM pos + r_CoM vel + r_GRF + r_contact + r_power        (4)

with ``r_i = w_i exp(-alpha_i e_i^2)`` for the torso roll and pitch (rad), the CoM's offset from
the mid-sole point and from the nominal height (m), the CoM velocity (m/s) and the left-right
normal force difference over the body weight; ``r_contact = -c_foot (feet off the ground) - c_body
(an upper-body contact)``; ``r_power = -k_power P`` (P the mean power sum |tau qdot|, W).
:data:`PAPER_TERMS` are these. :data:`ADDED_TERMS` are the study's own, each named in the protocol
table of the book; all but ``feet`` are off at weight 0 (:class:`RewardConfig` says why each exists).

The terms are summed in the order of :data:`TERMS`, so a run's rewards repeat bit for bit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from ..errors import ParameterError
from ..origins import origins

__all__ = ["RewardConfig", "Nominal", "PAPER_TERMS", "ADDED_TERMS", "TERMS", "speed_gate", "heading",
           "stance_kept", "reward"]

#: The terms of reward (4), in the paper's order.
PAPER_TERMS = ("pose", "com_pos", "com_vel", "grf", "contact", "power")
#: The terms this study adds (not in the paper).
ADDED_TERMS = ("feet", "dcm", "smooth", "rate", "rise", "stance", "flight")
#: Every term, in the order they are summed.
TERMS = ("pose", "com_pos", "com_vel", "grf", "feet", "contact", "power", "dcm", "smooth", "rate", "rise",
         "stance", "flight")


@origins(  # eq. (4) names its terms (pose, CoM position and velocity, GRF, contact, power), not their weights
    study=("w_pose", "alpha_pose", "w_com_pos", "alpha_com_pos", "w_com_vel", "alpha_com_vel", "w_grf", "alpha_grf",
           "c_foot", "c_body", "k_power"),
    addition=("w_feet", "alpha_feet", "feet_gate_mps", "w_dcm", "alpha_dcm", "c_flight", "w_smooth", "alpha_smooth",
              "k_rate", "k_rise", "w_stance", "alpha_stance"),
)
@dataclass
class RewardConfig:
    """Weights ``w_*`` and RBF widths ``alpha_*`` of reward (4), ``r_i = w_i exp(-alpha_i e_i^2)``.

    Errors: torso roll/pitch (rad); CoM horizontal offset from the mid-sole point and CoM height
    offset from nominal (m); CoM velocity (m/s); left-right normal force difference over body weight.
    ``r_contact`` subtracts ``c_foot`` per foot off the ground and ``c_body`` for an upper-body
    contact; ``r_power = -k_power sum |tau qdot|`` (W). ``r_feet`` (not in the paper) rewards still
    feet, ``w_feet exp(-alpha_feet sum |v_foot|^2)``: without it policies learn to shuffle.

    ``feet_gate_mps`` (not in the paper; ``None`` keeps the plain term) asks for still feet only
    while the CoM is slow: with ``s = exp(-(|v_com,xy| / feet_gate_mps)^2)`` the term becomes
    ``w_feet (s exp(-alpha_feet sum |v_foot|^2) + 1 - s)``, so a pushed robot that steps loses
    nothing for it while an unpushed one is still asked to stand still.

    ``w_dcm`` (not in the paper; 0 leaves it out) rewards a divergent component of motion (capture
    point) ``xi = c_xy + v_xy / omega``, ``omega = sqrt(g / z_nominal)``, over the mid-sole point:
    ``w_dcm exp(-alpha_dcm |xi - p_mid|^2)``. A push that throws ``xi`` out of the feet can only be
    undone by moving the support under it, and the swing foot earns reward on its way there.

    ``c_flight`` (not in the paper; 0 leaves it out) is subtracted while both feet are off the
    ground (normal force < 1 N on each): a hop. The policies of this study hop between steps
    (chapter III-B counts them).

    ``w_smooth`` (not in the paper; 0 leaves it out) rewards a slowly changing joint target,
    ``w_smooth exp(-alpha_smooth sum |q_target - q_target_prev|^2)`` (rad^2, per policy step),
    against a policy that dithers its targets at 25 Hz (chapter III-B measures the dither).

    ``k_rate`` (not in the paper; 0 leaves it out) penalises the same change quadratically,
    ``r_rate = -k_rate sum |q_target - q_target_prev|^2`` (per rad^2, per policy step). Unlike the
    exp-shaped ``w_smooth``, whose slope vanishes once the change exceeds ``1 / sqrt(alpha_smooth)``,
    its gradient grows with the change.

    ``w_stance`` (not in the paper; 0 leaves it out) rewards the start's stance while the CoM is
    slow, gated like the still feet: with ``d`` the right sole less the left in the pelvis' heading
    frame and ``d0`` the same at the start, ``w_stance (s exp(-alpha_stance |d - d0|^2) + 1 - s)``
    (``s = 1`` without ``feet_gate_mps``). Unpushed, the 500 Hz policies widen and stagger their feet
    by about 10 cm in the first half second (a quiet stance that travels); a pushed robot may step
    freely and is asked back to its stance once slow.

    ``k_rise`` (not in the paper; 0 leaves it out) penalises a rising CoM,
    ``r_rise = -k_rise max(v_z, 0)^2`` (per (m/s)^2, per policy step): the policies of this study
    jump after large pushes (chapter III-B), and a jump starts with the CoM pushed upwards. A
    lowering CoM (a step, a landing) costs nothing, and a slow return to the nominal height little.
    """

    w_pose: float = 0.2
    alpha_pose: float = 20.0
    w_com_pos: float = 0.2
    alpha_com_pos: float = 50.0
    w_com_vel: float = 0.2
    alpha_com_vel: float = 5.0
    w_grf: float = 0.1
    alpha_grf: float = 5.0
    w_feet: float = field(default=0.15, metadata={"help": "weight of the still-feet reward term (0: off, as in the paper)"})
    alpha_feet: float = 50.0
    c_foot: float = 0.1
    c_body: float = 1.0
    k_power: float = 1e-5
    feet_gate_mps: float | None = field(default=None, metadata={
        "help": "ask for still feet only while the CoM is slower than about this (m/s; unset: always)", "flag": "feet-gate"})
    w_dcm: float = field(default=0.0, metadata={"help": "weight of the capture-point-over-the-feet reward term (0: off)"})
    alpha_dcm: float = 10.0
    c_flight: float = field(default=0.0, metadata={
        "help": "penalty per policy step with both feet off the ground (0: off, as in the paper)"})
    w_smooth: float = field(default=0.0, metadata={
        "help": "weight of the slowly-changing-joint-target reward term (0: off, as in the paper)"})
    alpha_smooth: float = 200.0
    k_rate: float = field(default=0.0, metadata={
        "help": "quadratic penalty per rad^2 of joint-target change per policy step (0: off, as in the paper)"})
    k_rise: float = field(default=0.0, metadata={
        "help": "quadratic penalty per (m/s)^2 of upward CoM velocity per policy step (0: off, as in the paper)"})
    w_stance: float = field(default=0.0, metadata={
        "help": "weight of the start's-stance reward term while the CoM is slow (0: off, as in the paper)"})
    alpha_stance: float = 50.0

    def validate(self) -> None:
        """Raise :class:`~vpush_lib.errors.ParameterError` naming a weight out of range."""
        for name in ("w_dcm", "w_feet", "c_flight", "w_smooth", "alpha_smooth", "k_rate", "k_rise",
                     "w_stance", "alpha_stance"):
            w = getattr(self, name)
            if not (math.isfinite(w) and w >= 0.0):
                raise ParameterError(f"RewardConfig.{name}={w!r} is out of range: allowed >= 0")
        gate = self.feet_gate_mps
        if gate is not None and not (math.isfinite(gate) and gate > 0.0):
            raise ParameterError(f"RewardConfig.feet_gate_mps={gate!r} is out of range: allowed None or > 0 m/s")



@dataclass(frozen=True)
class Nominal:
    """What the reward compares the robot with, fixed when the environment is built: the nominal
    pose's CoM height ``com_height`` (m), the body weight ``weight_n`` (N), the linear inverted
    pendulum's ``omega = sqrt(g / com_height)`` (1/s) and the start's stance ``stance0``: the right
    sole less the left (m) in the pelvis' heading frame."""

    com_height: float
    weight_n: float
    omega: float
    stance0: tuple[float, float]


def speed_gate(still: float, v_xy2: float, gate_mps: float | None) -> float:
    """A still-feet factor ``still`` in [0, 1] asked for only while the CoM is slow:
    ``s still + 1 - s`` with ``s = exp(-|v_com,xy|^2 / gate^2)`` (``v_xy2`` in m^2/s^2); ``still``
    itself without a gate."""
    if gate_mps is None:
        return still
    s = math.exp(-v_xy2 / (gate_mps * gate_mps))
    return s * still + 1.0 - s


def heading(pelvis_quat) -> float:
    """The pelvis yaw (rad) of its world quaternion ``(x, y, z, w)``."""
    x, y, z, w = pelvis_quat
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def stance_kept(dx: float, dy: float, yaw: float, v_xy2: float, stance0: tuple[float, float], alpha: float,
                gate_mps: float | None) -> float:
    """The start's-stance factor in [0, 1]: ``exp(-alpha |d - d0|^2)``, ``d = (dx, dy)`` the right
    sole less the left (world frame, m) turned into the heading ``yaw`` (rad), ``d0 = stance0``;
    gated by the CoM speed like the still feet (:func:`speed_gate`)."""
    c, s_ = math.cos(yaw), math.sin(yaw)
    ex, ey = c * dx + s_ * dy - stance0[0], -s_ * dx + c * dy - stance0[1]
    return speed_gate(math.exp(-alpha * (ex * ex + ey * ey)), v_xy2, gate_mps)


def reward(m: dict[str, Any], power: float, dq2: float, rc: RewardConfig, nominal: Nominal,
           pelvis_quat) -> tuple[float, dict[str, float]]:
    """Reward (4) and its terms (:data:`TERMS` that are on) for the ground truth ``m``, the mean
    power ``power`` (W) and the squared change of the joint targets ``dq2`` (rad^2) this policy
    step; ``pelvis_quat``: the pelvis' world quaternion (the heading of the stance term)."""
    (lx, ly, _), (rx, ry, _) = m["soles"].tolist()
    cx, cy, cz = m["com"].tolist()
    e_pos2 = (cx - 0.5 * (lx + rx)) ** 2 + (cy - 0.5 * (ly + ry)) ** 2 + (cz - nominal.com_height) ** 2
    vx, vy, vz = m["com_vel"].tolist()
    f_l, f_r = m["normal_force"].tolist()
    t_roll, t_pitch = m["torso_rp"]
    feet_v2 = sum(v * v for v in m["sole_vel"].ravel().tolist())
    exp = math.exp
    terms = {
        "pose": rc.w_pose * exp(-rc.alpha_pose * (t_roll ** 2 + t_pitch ** 2)),
        "com_pos": rc.w_com_pos * exp(-rc.alpha_com_pos * e_pos2),
        "com_vel": rc.w_com_vel * exp(-rc.alpha_com_vel * (vx * vx + vy * vy + vz * vz)),
        "grf": rc.w_grf * exp(-rc.alpha_grf * ((f_l - f_r) / nominal.weight_n) ** 2),
        "feet": rc.w_feet * speed_gate(exp(-rc.alpha_feet * feet_v2), vx * vx + vy * vy, rc.feet_gate_mps),
        "contact": -rc.c_foot * ((f_l < 1.0) + (f_r < 1.0)) - rc.c_body * float(m["body_contact"]),
        "power": -rc.k_power * power,
    }
    if rc.w_dcm:
        w = nominal.omega
        e_dcm2 = (cx + vx / w - 0.5 * (lx + rx)) ** 2 + (cy + vy / w - 0.5 * (ly + ry)) ** 2
        terms["dcm"] = rc.w_dcm * exp(-rc.alpha_dcm * e_dcm2)
    if rc.w_smooth:
        terms["smooth"] = rc.w_smooth * exp(-rc.alpha_smooth * dq2)
    if rc.k_rate:
        terms["rate"] = -rc.k_rate * dq2
    if rc.k_rise:
        terms["rise"] = -rc.k_rise * max(vz, 0.0) ** 2
    if rc.w_stance:
        terms["stance"] = rc.w_stance * stance_kept(rx - lx, ry - ly, heading(pelvis_quat), vx * vx + vy * vy,
                                                    nominal.stance0, rc.alpha_stance, rc.feet_gate_mps)
    if rc.c_flight:
        terms["flight"] = -rc.c_flight * float(f_l < 1.0 and f_r < 1.0)
    return float(sum(terms.values())), terms
