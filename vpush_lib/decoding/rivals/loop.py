"""The closed loop the rival decoders share: a point mass returned to the target by a linear law
with one open parameter ``p``, beside the same step optimiser and from the same start as the MJMPC.

Per axis the state is the error ``e = y - y_f`` (m) and its rate ``v`` (m/s). A rival gives
:meth:`ClosedLoopRival.advance`, the exact step of its law over ``h`` seconds with the target held
(a vectorised map of ``(e, v)``, one row per candidate ``p``).

* ``x`` (m along the push from the pre-push pose): the horizontal CoM (world x and y) from the
  MJMPC's start (:class:`~..model.StepTargets`: the measured state after the push with the step the
  optimiser began during it, or ``x_start="push"``/``"end"``), every ``control_dt`` the step
  optimiser's ``x_f`` (it may begin a step when the model's DCM leaves the support, and ``x_f``
  holds until its touch-down), then one step of the law to it. The support the centre of pressure
  may use (the LQR's bound) is per world axis the interval of the supporting soles' rectangles
  (``StepParams.foot_half_length``, ``foot_half_width`` about each sole centre; both soles in
  double support, the stance sole during a swing).
* ``z`` (m): the height from its measured state after the push to ``z_f`` (``params.z_nominal_m``,
  or the trial's pre-push height), unbounded, the law's exact solution at the samples.

The oracle ``x_f`` is the MJMPC's diagnostic alone: a rival with ``x_f_source="oracle"`` raises.
"""

from __future__ import annotations

import abc
import math

import numpy as np

from ...errors import ParameterError
from ..interface import Decoder, log_grid_fit
from ..model import StepTargets
from ..params import DecoderParams
from ..scores import AXES
from ..step_optimizer import GRAVITY
from ..trial import Trial, TrialStart, sample_ratio

__all__ = ["ClosedLoopRival", "lip_omega"]


def lip_omega(start: TrialStart) -> float:
    """``omega = sqrt(g / z_c)`` (rad/s) of the linear inverted pendulum at the trial's pre-push
    CoM height ``z_c = start.z_f`` (m)."""
    return math.sqrt(GRAVITY / start.z_f) if start.z_f > 0 else math.sqrt(GRAVITY / 1.03)


class ClosedLoopRival(Decoder):
    """A rival of the MJMPC behind :class:`~..interface.Decoder`: the closed loop of the module
    docstring with the law of :meth:`advance`; the in-sample fit searches ``log p``
    (:func:`~..interface.log_grid_fit`)."""

    def __init__(self, params: DecoderParams = DecoderParams()):
        if params.x_f_source != "step_optimiser":
            raise ParameterError(f"{type(self).__name__}: x_f_source={params.x_f_source!r}: a rival takes x_f from "
                                 "the step optimiser ('step_optimiser'); the oracle is the MJMPC's diagnostic")
        super().__init__(params)

    @abc.abstractmethod
    def advance(self, e: np.ndarray, v: np.ndarray, p: np.ndarray, h: float, omega: float,
                lo: np.ndarray | None = None, hi: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """``(e, v)`` after ``h`` s (arrays m x d; m, m/s) under the law with parameters ``p`` (m,);
        ``omega`` (rad/s): the pendulum's; ``lo``, ``hi`` (m x d, m): the support interval about
        the target (``x`` only; ``None`` on ``z``)."""

    def fit(self, trial: Trial, axis: str) -> tuple[float, float]:
        """``(p, R^2)``: the least-squares ``p`` of the trial on ``axis`` (:func:`~..interface.log_grid_fit`)."""
        return log_grid_fit(self, trial, axis)

    def plan_many(self, trial: Trial, axis: str, values) -> np.ndarray:
        """The law's path on ``axis`` for each ``p`` in ``values`` (rows; m, n samples)."""
        if axis not in AXES:
            raise ParameterError(f"axis must be one of {AXES}, got {axis!r}")
        p = np.atleast_1d(np.asarray(values, dtype=float))
        lo, hi = self.bounds
        if not np.all(np.isfinite(p)) or np.any(p <= 0):
            raise ParameterError(f"{self.name}: {self.parameter} must be finite and > 0, got {p.tolist()}")
        p = np.clip(p, lo, hi)
        return self._plan_x(trial.start, p) if axis == "x" else self._plan_z(trial.start, p)

    def _plan_z(self, start: TrialStart, p: np.ndarray) -> np.ndarray:
        z_f = start.z_f if self.params.z_nominal_m is None else self.params.z_nominal_m
        e = np.full((len(p), 1), float(start.s0_z[0]) - z_f)
        v = np.full((len(p), 1), float(start.s0_z[1]))
        out = np.empty((len(p), start.n))
        out[:, 0] = e[:, 0] + z_f
        w = lip_omega(start)
        for k in range(1, start.n):
            e, v = self.advance(e, v, p, start.dt, w)
            out[:, k] = e[:, 0] + z_f
        return out

    def _plan_x(self, start: TrialStart, p: np.ndarray) -> np.ndarray:
        params, m = self.params, len(p)
        h = params.control_dt
        ratio = sample_ratio(start, params)
        tg = StepTargets(start, m, params)
        c = np.repeat(tg.s0[None, :, 0], m, axis=0)  # (m, x/y), m
        v = np.repeat(tg.s0[None, :, 1], m, axis=0)  # m/s
        sp = params.step
        half = np.array([sp.foot_half_length, sp.foot_half_width])
        w = lip_omega(start)
        push_on, push_off = start.push_time_s - 1e-9, start.push_time_s + start.push_duration_s - 1e-9
        out = np.empty((m, start.n))
        last = tg.lead + (start.n - 1) * ratio
        for i in range(last + 1):
            if i >= tg.lead and (i - tg.lead) % ratio == 0:
                out[:, (i - tg.lead) // ratio] = (c - start.origin) @ start.u
            if i == last:
                break
            t = tg.t0 + i * h
            tg.update(t, c, v)
            double = np.isinf(tg.landing)[:, None, None]
            stance = tg.feet[tg.rows, 1 - tg.swing_foot][:, None]  # (m, 1, xy)
            soles = np.where(double, tg.feet, stance)  # the supporting soles (both, or the stance one twice)
            lo, hi = soles.min(axis=1) - half - tg.x_f, soles.max(axis=1) + half - tg.x_f
            e, v = self.advance(c - tg.x_f, v, p, h, w, lo, hi)
            c = e + tg.x_f
            if push_on <= t < push_off:
                c = c + tg.f_acc * h * h / 2
                v = v + tg.f_acc * h
        return out
