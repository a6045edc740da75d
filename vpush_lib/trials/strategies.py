"""Push-recovery strategy labels, as in the caption of Fig. 7.

A time step is labelled, in this order of precedence,

* ``step``  if a foot moves faster than ``foot_speed`` (m/s) and has left its pre-push place by more
  than ``step_displacement`` (m) - a foot that taps or rocks in place is not a step,
* ``hip``   if the horizontal centroidal angular momentum exceeds ``angular_momentum`` (kg m^2/s),
* ``toe``   if the vertical CoM speed exceeds ``com_vz`` (m/s),
* ``ankle`` otherwise.

A trial takes the label of highest precedence held for at least ``min_steps`` time steps.
:func:`calibrate` raises the thresholds (hip, toe, and the step's displacement) above a policy's own
unpushed motion.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from ..errors import ParameterError

__all__ = ["STRATEGIES", "PRECEDENCE", "COLORS", "Thresholds", "calibrate", "label_steps", "label_trials"]

STRATEGIES: tuple[str, ...] = ("ankle", "hip", "toe", "step")
PRECEDENCE: tuple[str, ...] = ("step", "hip", "toe", "ankle")
COLORS = {"ankle": "#1f77b4", "hip": "#2ca02c", "toe": "#ff7f0e", "step": "#d62728"}


@dataclass(frozen=True)
class Thresholds:
    """Label thresholds (SI units)."""

    foot_speed: float = 0.25
    step_displacement: float = 0.08
    angular_momentum: float = 8.0
    com_vz: float = 0.04
    min_steps: int = 2

    def __post_init__(self) -> None:
        for name in ("foot_speed", "angular_momentum", "com_vz"):
            if not getattr(self, name) > 0:
                raise ParameterError(f"Thresholds.{name} must be > 0, got {getattr(self, name)!r}")
        if self.min_steps < 1:
            raise ParameterError(f"Thresholds.min_steps must be >= 1, got {self.min_steps!r}")


def _signals(df: pd.DataFrame) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per row: the faster foot's speed (m/s), |horizontal L| (kg m^2/s), |vertical CoM speed| (m/s)."""
    foot = np.maximum(np.linalg.norm(df[["left_foot_vx", "left_foot_vy", "left_foot_vz"]].to_numpy(), axis=1),
                      np.linalg.norm(df[["right_foot_vx", "right_foot_vy", "right_foot_vz"]].to_numpy(), axis=1))
    return foot, np.linalg.norm(df[["L_x", "L_y"]].to_numpy(), axis=1), np.abs(df["com_vz"].to_numpy())


def _foot_displacement(df: pd.DataFrame) -> np.ndarray:
    """Per row: how far (m, horizontal) the farther-moved foot is from where it stood at the push."""
    out = np.zeros(len(df))
    pos = {side: df[[f"{side}_foot_x", f"{side}_foot_y"]].to_numpy() for side in ("left", "right")}
    t = df["t"].to_numpy()
    push = df["push_time_s"].to_numpy()
    for _, idx in df.groupby("trial_id", sort=False).indices.items():
        before = idx[t[idx] <= push[idx] + 1e-9]
        ref = before[-1] if len(before) else idx[0]
        out[idx] = np.maximum(*(np.linalg.norm(pos[s][idx] - pos[s][ref], axis=1) for s in ("left", "right")))
    return out


def calibrate(df: pd.DataFrame, quiet_ns: float = 5.0, quantile: float = 0.99, margin: float = 1.5,
              base: Thresholds = Thresholds()) -> Thresholds:
    """Thresholds above the policy's own unpushed behaviour: ``margin`` times the ``quantile`` of
    each signal over surviving trials with impulse <= ``quiet_ns`` (after the push time), never below
    ``base``. A policy that sways when nobody pushes it would otherwise be labelled as toe-lifting
    all the time, and one whose feet wander when nobody pushes it (a shuffle of several cm) as
    stepping in every trial: the hip and toe thresholds, and the step's foot displacement, rise
    above what the policy does unpushed (a step is still told apart by the foot's displacement)."""
    quiet_rows = (df["impulse_ns"] <= quiet_ns) & df["survived"].astype(bool) & (df["t"] >= df["push_time_s"])
    quiet = df[quiet_rows]
    if len(quiet) < 10:
        return base
    _, hip, toe = (np.quantile(x, quantile) for x in _signals(quiet))
    drift = np.quantile(_foot_displacement(df)[quiet_rows.to_numpy()], quantile)
    return Thresholds(foot_speed=base.foot_speed,
                      step_displacement=max(base.step_displacement, margin * float(drift)),
                      angular_momentum=max(base.angular_momentum, margin * float(hip)),
                      com_vz=max(base.com_vz, margin * float(toe)), min_steps=base.min_steps)


def label_steps(df: pd.DataFrame, th: Thresholds = Thresholds()) -> pd.Series:
    """Per-row strategy label from the columns of the trial schema (see ``rollouts.SCHEMA``)."""
    foot, hip, toe = _signals(df)
    moved = _foot_displacement(df) > th.step_displacement
    label = np.full(len(df), "ankle", dtype=object)
    label[toe > th.com_vz] = "toe"
    label[hip > th.angular_momentum] = "hip"
    label[(foot > th.foot_speed) & moved] = "step"
    return pd.Series(label, index=df.index, name="strategy", dtype="category").cat.set_categories(list(STRATEGIES))


def label_trials(df: pd.DataFrame, th: Thresholds = Thresholds()) -> pd.Series:
    """Per-trial label (indexed by ``trial_id``): the strategy of highest precedence that holds for at
    least ``min_steps`` steps after the push starts."""
    steps = df.get("strategy")
    if steps is None:
        steps = label_steps(df, th)
    after = df["t"].to_numpy() >= df["push_time_s"].to_numpy()
    counts = pd.crosstab(df["trial_id"][after], steps[after]).reindex(columns=list(STRATEGIES), fill_value=0)
    out = {}
    for tid, row in counts.iterrows():
        out[tid] = next((s for s in PRECEDENCE if row.get(s, 0) >= th.min_steps), "ankle")
    return pd.Series(out, name="trial_strategy").rename_axis("trial_id")
