"""Table I of the paper: Valkyrie's joint limits (rad), velocities (rad/s) and torques (Nm).

The table lists one value per joint *type*; leg and arm joints hold for both sides. The paper's
values are rounded to 0.1 rad, so they agree with the URDF to within 0.06 rad (tested).
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from importlib import resources

import numpy as np

from .robot import ACTUATED_JOINTS

__all__ = ["JointLimit", "table1", "joint_type", "actuated_limits"]


@dataclass(frozen=True)
class JointLimit:
    """One row of Table I."""

    group: str
    joint: str
    lower: float  # rad
    upper: float  # rad
    velocity: float  # rad/s
    torque: float  # Nm


def table1() -> dict[str, JointLimit]:
    """Table I as ``{joint type: JointLimit}``, e.g. ``table1()["KneePitch"].torque == 350``."""
    with resources.files("vpush_lib").joinpath("data/table1.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    return {
        r["joint"]: JointLimit(r["group"], r["joint"], float(r["lower_rad"]), float(r["upper_rad"]),
                               float(r["velocity_rad_s"]), float(r["torque_nm"]))
        for r in rows
    }


def joint_type(name: str) -> str:
    """``'leftHipPitch'`` -> ``'HipPitch'``; torso joints keep their name."""
    for side in ("left", "right"):
        if name.startswith(side):
            return name[len(side):]
    return name


def actuated_limits() -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``(lower, upper, velocity, torque)`` arrays for :data:`ACTUATED_JOINTS` from Table I."""
    t = table1()
    rows = [t[joint_type(j)] for j in ACTUATED_JOINTS]
    return (np.array([r.lower for r in rows]), np.array([r.upper for r in rows]),
            np.array([r.velocity for r in rows]), np.array([r.torque for r in rows]))
