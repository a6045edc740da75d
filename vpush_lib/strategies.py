"""Push-recovery strategy labels, as in the caption of Fig. 7.

A time step is labelled, in this order of precedence,

* ``step``  if a foot moves faster than ``foot_speed`` (m/s),
* ``hip``   if the horizontal centroidal angular momentum exceeds ``angular_momentum`` (kg m^2/s),
* ``toe``   if the vertical CoM speed exceeds ``com_vz`` (m/s),
* ``ankle`` otherwise.

A trial takes the label of highest precedence held for at least ``min_steps`` time steps.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

STRATEGIES: tuple[str, ...] = ("ankle", "hip", "toe", "step")
PRECEDENCE: tuple[str, ...] = ("step", "hip", "toe", "ankle")
COLORS = {"ankle": "#1f77b4", "hip": "#2ca02c", "toe": "#ff7f0e", "step": "#d62728"}


@dataclass(frozen=True)
class Thresholds:
    """Label thresholds (SI units)."""

    foot_speed: float = 0.25
    angular_momentum: float = 8.0
    com_vz: float = 0.04
    min_steps: int = 2

    def __post_init__(self) -> None:
        for name in ("foot_speed", "angular_momentum", "com_vz"):
            if not getattr(self, name) > 0:
                raise ValueError(f"Thresholds.{name} must be > 0, got {getattr(self, name)!r}")
        if self.min_steps < 1:
            raise ValueError(f"Thresholds.min_steps must be >= 1, got {self.min_steps!r}")


def label_steps(df: pd.DataFrame, th: Thresholds = Thresholds()) -> pd.Series:
    """Per-row strategy label from the columns of the trial schema (see ``rollouts.SCHEMA``)."""
    foot = np.maximum(np.linalg.norm(df[["left_foot_vx", "left_foot_vy", "left_foot_vz"]].to_numpy(), axis=1),
                      np.linalg.norm(df[["right_foot_vx", "right_foot_vy", "right_foot_vz"]].to_numpy(), axis=1))
    hip = np.linalg.norm(df[["L_x", "L_y"]].to_numpy(), axis=1)
    toe = np.abs(df["com_vz"].to_numpy())
    label = np.full(len(df), "ankle", dtype=object)
    label[toe > th.com_vz] = "toe"
    label[hip > th.angular_momentum] = "hip"
    label[foot > th.foot_speed] = "step"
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
