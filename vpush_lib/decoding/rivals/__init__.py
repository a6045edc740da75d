"""Rival decoders of the MJMPC (the paper's footnote 1: PD control, LQR on the inverted pendulum,
and a first-order return), each one class behind :class:`~..interface.Decoder` with one open
parameter per trial and axis, fitted, folded and scored as the MJMPC is (:mod:`..fit`).

* :class:`~.pd.PD`: critically damped return, natural frequency ``omega_n`` (rad/s);
* :class:`~.lqr.LQR`: LQR of the linear inverted pendulum, CoP bounded by the feet, weight ratio
  ``rho`` (-);
* :class:`~.first_order.FirstOrder`: exponential return, time constant ``tau`` (s);

all in the closed loop of :mod:`.loop` (the MJMPC's start and step optimiser).
"""

from .first_order import FirstOrder
from .loop import ClosedLoopRival, lip_omega
from .lqr import LQR, lip_gain, lip_gain_closed_form, vertical_gain, vertical_gain_closed_form
from .pd import PD

__all__ = ["ClosedLoopRival", "lip_omega", "PD", "LQR", "FirstOrder", "lip_gain", "vertical_gain", "lip_gain_closed_form",
           "vertical_gain_closed_form"]
