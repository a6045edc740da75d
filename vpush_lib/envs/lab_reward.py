"""The lab's reward (``shared/paper/lab_protocol.md``), at one PD tick: Gaussian kernels of the
CoM's, the torso's, the pelvis' and the feet's errors, measured from the support-polygon centre
(:func:`support_centre`), weighted by the table :data:`~vpush_lib.envs.lab_config.LAB_REWARD`
(:func:`lab_reward`). SI units, world frame."""

from __future__ import annotations

import math

import numpy as np

from ..sim.constants import GRAVITY
from .lab_config import LabRewardConfig

__all__ = ["support_centre", "lab_reward"]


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
