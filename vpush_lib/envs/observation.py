"""The observation of the study (paper Sec. II-A): the 47 channels of :data:`OBS_LAYOUT` and their
filter, a first-order Butterworth low-pass per channel (:class:`ButterworthFilter`, 10 Hz at 500 Hz).

"Local" means the yaw-aligned frame at the pelvis: rotated by the pelvis yaw, origin at the pelvis.
SI units, contact forces as a share of the robot's weight.
"""

from __future__ import annotations

import numpy as np
from scipy.signal import butter

__all__ = ["OBS_BOUND", "OBS_LAYOUT", "OBS_DIM", "obs_slices", "ButterworthFilter"]

OBS_BOUND = 1000.0  # |observation| cap; reached only by a numerical blow-up

#: The 47 observation entries (name, size), in order.
OBS_LAYOUT: tuple[tuple[str, int], ...] = (
    ("joint_pos", 11),          # rad, ACTUATED_JOINTS order
    ("joint_vel", 11),          # rad/s
    ("pelvis_lin_vel", 3),      # m/s, local frame
    ("pelvis_ang_vel", 3),      # rad/s, local frame
    ("pelvis_roll_pitch", 2),   # rad
    ("com_vel", 3),             # m/s, local frame
    ("com_pos", 3),             # m, local frame (relative to the pelvis)
    ("contact_force", 2),       # normal ground force on left, right foot (N / (m g))
    ("torso_pos", 3),           # m, local frame
    ("left_foot_pos", 3),       # m, sole centre, local frame
    ("right_foot_pos", 3),      # m, sole centre, local frame
)
OBS_DIM = sum(n for _, n in OBS_LAYOUT)
assert OBS_DIM == 47


def obs_slices() -> dict[str, slice]:
    """``{name: slice}`` into the 47-vector."""
    out, i = {}, 0
    for name, n in OBS_LAYOUT:
        out[name] = slice(i, i + n)
        i += n
    return out


class ButterworthFilter:
    """Stateful first-order IIR low-pass per channel, ``y_n = b0 x_n + b1 x_{n-1} - a1 y_{n-1}``."""

    def __init__(self, cutoff_hz: float, fs_hz: float, n: int):
        b, a = butter(1, cutoff_hz, fs=fs_hz)
        self.b0, self.b1, self.a1 = float(b[0]), float(b[1]), float(a[1])
        self.x = np.zeros(n)
        self.y = np.zeros(n)
        self._weights = {}  # n -> the weights of :meth:`run`

    def reset(self, x0: np.ndarray) -> None:
        """Start at steady state on ``x0``."""
        self.x[:] = x0
        self.y[:] = x0

    def __call__(self, x: np.ndarray) -> np.ndarray:
        y = self.b0 * x + self.b1 * self.x - self.a1 * self.y
        self.x[:] = x
        self.y = y
        return y

    def run(self, xs: np.ndarray) -> np.ndarray:
        """Filter the rows of ``xs`` (n x channels) in order and return the last output, as n calls
        would (to rounding, 1e-16 relative): the recursion unrolled, ``y_n = sum_k w_k x_k +
        w_0 x_0 + (-a1)^n y_0`` with ``x_0``, ``y_0`` the last input and output, one product per call."""
        n = len(xs)
        w = self._weights.get(n)
        if w is None:
            g = (-self.a1) ** np.arange(n)[::-1]  # (-a1)^(n-k), k = 1..n
            wk = self.b0 * g
            wk[:-1] += self.b1 * g[1:]
            w = self._weights[n] = (wk, self.b1 * g[0], -self.a1 * g[0])
        wk, w0, d = w
        y = wk @ xs
        y += w0 * self.x
        y += d * self.y
        self.x[:] = xs[-1]
        self.y = y
        return y

