"""The paper's decoder behind the one interface (:class:`~.interface.Decoder`): the closed-loop MJMPC
of eq. (5) with the step optimiser's ``x_f`` (:mod:`.model`), ``t_f`` (s) its open parameter.

* :class:`MJMPC`: ``t_f`` read as ``params.reading`` says (the fixed horizon by default);
* :class:`MJMPCArrivalTime`: ``t_f`` read as the time after the start sample at which the robot
  should come to rest (``reading="arrival_time"``);
* :class:`OracleXf`: ``x_f`` the trial's own recorded rest (``x_f_source="oracle"``): it reads the
  held-out trial's future, so its held-out column is never called cross-validated.

The in-sample fit searches ``t_f`` on ``params.t_f_grid`` and refines it to ``control_dt``; held
out, a predicted ``t_f`` is rounded to ``control_dt`` (:meth:`MJMPC.snap`).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from . import mjmpc
from .interface import Decoder
from .model import plan, plan_many, plan_x_many, plan_z, recorded_rest
from .params import DecoderParams
from .scores import r2
from .tf_law import TfModel
from .trial import Trial

__all__ = ["MJMPC", "MJMPCArrivalTime", "OracleXf"]


class MJMPC(Decoder):
    """The MJMPC of eq. (5) run in closed loop on the point mass (:func:`~.model.plan`), ``t_f`` (s)."""

    name = "mjmpc"
    parameter = "t_f"
    unit = "s"

    @property
    def bounds(self) -> tuple[float, float]:
        return self.params.t_f_grid[0], self.params.t_f_grid[1]

    def fit(self, trial: Trial, axis: str) -> tuple[float, float]:
        """In-sample least-squares ``t_f`` (s) of one axis: ``(t_f, R^2)``: the grid ``t_f_grid``, then
        every ``control_dt`` within one grid step of its best point, never outside ``[lo, hi]`` (the
        range the cross-validated law is clipped to)."""
        params = self.params
        y = trial.y(axis)
        rest = recorded_rest(trial, axis, params)
        lo, hi, st = params.t_f_grid
        h = params.control_dt

        plans: dict[float, tuple[float, np.ndarray | None]] = {}  # t_f: (SSE, plan); each t_f planned once

        def sse(t_fs) -> np.ndarray:
            todo = [float(t) for t in t_fs if float(t) not in plans]
            if axis == "x" and params.x_f_source == "step_optimiser":
                rows = plan_x_many(trial.start, todo, params) if todo else ()
                plans.update((t_f, (float(np.sum((row - y) ** 2)), row)) for t_f, row in zip(todo, rows))
            else:
                bounded = axis == "z" and params.x_f_source == "step_optimiser"
                for t_f in todo:
                    try:
                        if bounded:  # a plan whose error passes the best so far is dropped early, as if infeasible
                            row = plan_z(trial.start, t_f, params, within=(y, min(v[0] for v in plans.values())
                                                                               if plans else math.inf))
                        else:
                            row = plan(trial.start, axis, t_f, params, rest)
                        plans[t_f] = (math.inf, None) if row is None else (float(np.sum((row - y) ** 2)), row)
                    except mjmpc.MJMPCInfeasible:
                        plans[t_f] = (math.inf, None)
            return np.array([plans[float(t)][0] for t in t_fs])

        grid = np.round(np.arange(lo, hi + 1e-9, st) / h) * h
        best = float(grid[int(np.argmin(sse(grid)))])
        fine = np.round(np.arange(max(lo, best - st + h), min(hi, best + st - h) + h / 2, h) / h) * h  # within [lo, hi]
        best = float(fine[int(np.argmin(sse(fine)))]) if len(fine) else best
        row = plans[best][1]
        return best, r2(y, plan(trial.start, axis, best, params, rest) if row is None else row)

    def plan_many(self, trial: Trial, axis: str, values) -> np.ndarray:
        """:func:`~.model.plan_many` from the trial's start (with the oracle, to its recorded rest)."""
        return plan_many(trial.start, axis, values, self.params, recorded_rest(trial, axis, self.params))

    def full_law(self, law: TfModel) -> TfModel:
        """The law on all kept trials keeps :class:`~.tf_law.TfModel`'s own range (Fig. 9's, as
        written in ``tf_models.json``); a use on other trials clips it to ``t_f_grid``."""
        return law

    def snap(self, value: float) -> float:
        """``t_f`` rounded to ``control_dt`` (the plan's horizon is a whole number of periods)."""
        h = self.params.control_dt
        return round(float(value) / h) * h

    def at_upper_bound(self, values) -> np.ndarray:
        """In-sample ``t_f`` at the search's end ``t_f_grid[1]`` (to half a control period)."""
        return np.asarray(values, dtype=float) >= self.params.t_f_grid[1] - self.params.control_dt / 2

    def held_out_name(self) -> str:
        """``cross_validated``, or with the oracle ``x_f`` ``held_out_t_f_oracle_x_f`` (its x_f is
        the held-out trial's own rest)."""
        return "cross_validated" if self.params.x_f_source == "step_optimiser" else "held_out_t_f_oracle_x_f"


class MJMPCArrivalTime(MJMPC):
    """:class:`MJMPC` with ``t_f`` the time of arrival at rest after the start sample."""

    name = "mjmpc_arrival_time"

    def __init__(self, params: DecoderParams = DecoderParams()):
        super().__init__(dataclasses.replace(params, reading="arrival_time"))


class OracleXf(MJMPC):
    """:class:`MJMPC` with ``x_f`` (and ``z_f``) the trial's recorded rest, the mean of its last 0.2 s."""

    name = "mjmpc_oracle_x_f"

    def __init__(self, params: DecoderParams = DecoderParams()):
        super().__init__(dataclasses.replace(params, x_f_source="oracle"))
