"""PD rival: a critically damped second-order return to the target, ``omega_n`` (rad/s) its open
parameter (where the MJMPC has ``t_f``).

    e'' = -omega_n^2 e - 2 omega_n e'      (e = y - y_f, m; damping ratio 1),

whose exact solution from ``(e_0, v_0)`` over ``t`` (s) is

    e(t) = (e_0 + (v_0 + omega_n e_0) t) exp(-omega_n t),
    v(t) = (v_0 - omega_n (v_0 + omega_n e_0) t) exp(-omega_n t),

stepped exactly between the control instants at which the step optimiser may move ``y_f``
(:mod:`.loop`). The law across trials is linear in ``omega_n``.
"""

from __future__ import annotations

import numpy as np

from .loop import ClosedLoopRival

__all__ = ["PD"]


class PD(ClosedLoopRival):
    """The critically damped PD return (module docstring), ``omega_n`` in [0.5, 40] rad/s."""

    name = "pd"
    parameter = "omega_n"
    unit = "rad/s"

    @property
    def bounds(self) -> tuple[float, float]:
        return 0.5, 40.0

    def advance(self, e, v, p, h, omega, lo=None, hi=None):
        wn = np.asarray(p, dtype=float)[:, None]
        decay = np.exp(-wn * h)
        b = v + wn * e
        return (e + b * h) * decay, (v - wn * b * h) * decay
