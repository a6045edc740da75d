"""Feasibility of an MJMPC CoM reference on the inverted pendulum of Fig. 8 (right), Sec. III-C.

The pendulum pivots at the ground point ``p`` (the CoP), its length can be extended by a kick force
``F`` along the leg, and a torque ``tau`` acts at the pivot. For a CoM at ``r = (x - p_x, z)`` with
acceleration ``a`` the ground must supply ``f = m (a + g e_z)``, so

    F   = f . r / |r|                  (kick force along the leg, N)
    tau = (r x f)_y = z f_x - x f_z     (pivot torque, N m; positive pitches the CoM forward)

With the torque limits of Valkyrie's actuators the paper takes ``f_max = 2500 N`` and
``tau_max = 1000 N m``; a reference is feasible if ``0 <= F <= f_max`` and ``|tau| <= tau_max`` all
along: a negative kick force would pull on the ground, which a foot cannot do.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import ParameterError
from ..sim.constants import GRAVITY, VALKYRIE_MASS

__all__ = ["F_MAX", "TAU_MAX", "Wrench", "required_wrench"]

F_MAX = 2500.0
TAU_MAX = 1000.0


@dataclass
class Wrench:
    """Required kick force ``force`` (N) and pivot torque ``torque`` (N m) over time."""

    force: np.ndarray
    torque: np.ndarray

    def feasible(self, f_max: float = F_MAX, tau_max: float = TAU_MAX) -> bool:
        """``0 <= F <= f_max`` (a foot pushes, never pulls) and ``|tau| <= tau_max`` at every sample."""
        return bool(np.all(self.force >= 0.0) and np.all(self.force <= f_max)
                    and np.all(np.abs(self.torque) <= tau_max))

    def margins(self, f_max: float = F_MAX, tau_max: float = TAU_MAX) -> dict[str, float]:
        """Peak usage as a fraction of each limit."""
        return {"force": float(np.max(np.abs(self.force)) / f_max),
                "torque": float(np.max(np.abs(self.torque)) / tau_max)}


def required_wrench(x, z, ax, az, pivot_x=0.0, mass: float = VALKYRIE_MASS) -> Wrench:
    """Kick force and pivot torque that make the pendulum's CoM follow ``(x, z)`` with accelerations
    ``(ax, az)`` (arrays of equal length, m and m/s^2); ``pivot_x`` may change over time (a step)."""
    x, z, ax, az = (np.asarray(v, dtype=float) for v in (x, z, ax, az))
    if not (x.shape == z.shape == ax.shape == az.shape):
        raise ParameterError(f"x, z, ax, az must have one shape, got {x.shape}, {z.shape}, {ax.shape}, {az.shape}")
    if mass <= 0:
        raise ParameterError(f"mass must be > 0 kg, got {mass}")
    rx = x - np.asarray(pivot_x, dtype=float)
    rz = z
    if np.any(rz <= 0):
        raise ParameterError("the CoM must stay above the pivot (z > 0)")
    fx = mass * ax
    fz = mass * (az + GRAVITY)
    length = np.hypot(rx, rz)
    force = (fx * rx + fz * rz) / length
    torque = rz * fx - rx * fz
    return Wrench(force=force, torque=torque)
