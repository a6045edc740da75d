"""First-order rival: an exponential return to the target, the time constant ``tau`` (s) its open
parameter.

    e(t) = e_0 exp(-t / tau),   e'(t) = -e(t) / tau      (e = y - y_f, m),

from the measured position after the push (its velocity there does not enter: a first-order
system has none of its own), stepped exactly between the control instants at which the step
optimiser may move ``y_f`` (:mod:`.loop`; its DCM takes the model's velocity ``-e / tau``). The law
across trials is linear in ``tau``.
"""

from __future__ import annotations

import numpy as np

from .loop import ClosedLoopRival

__all__ = ["FirstOrder"]


class FirstOrder(ClosedLoopRival):
    """The exponential return (module docstring), ``tau`` in [0.02, 5] s."""

    name = "first_order"
    parameter = "tau"
    unit = "s"

    @property
    def bounds(self) -> tuple[float, float]:
        return 0.02, 5.0

    def advance(self, e, v, p, h, omega, lo=None, hi=None):
        tau = np.asarray(p, dtype=float)[:, None]
        e = e * np.exp(-h / tau)
        return e, -e / tau
