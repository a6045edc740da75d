"""Synthetic trials in the trial schema, made by the MJMPC itself with a known ``t_f``.

They test the fitting end to end (the fit must recover ``t_f`` and reach R^2 ~ 1) and let the
analysis run before a trained policy exists. Not a model of the robot: every column that the
MJMPC does not produce is a plain placeholder (feet still, no angular momentum).
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from . import mjmpc
from .rollouts import SCHEMA


def synthetic_trials(n_trials: int = 40, seed: int = 0, dt: float = 0.04, duration_s: float = 3.5,
                     push_time_s: float = 0.3, push_duration_s: float = 0.1, t_f_of_velocity=None,
                     noise_m: float = 0.0, com_height: float = 1.08) -> tuple[pd.DataFrame, pd.DataFrame]:
    """``(trials, truth)``: a trial table and, per trial, the true ``t_f`` of each axis.

    After the push the CoM moves along the push direction with velocity ``v0`` (drawn) and comes to
    rest at ``x_f`` by the MJMPC with ``t_f = t_f_of_velocity(v0)`` (default ``0.5 + 0.8 v0`` s);
    the height dips by up to 3 cm and returns to ``com_height`` with ``t_f_z = 0.8 t_f``.
    """
    if n_trials < 1:
        raise ValueError(f"n_trials must be >= 1, got {n_trials}")
    rng = np.random.default_rng(seed)
    f = t_f_of_velocity or (lambda v: 0.5 + 0.8 * v)
    rows, truth = [], []
    n = int(round(duration_s / dt))
    t = np.arange(n) * dt
    for tid in range(n_trials):
        v0 = float(rng.uniform(0.05, 1.2))
        direction = float(rng.choice([0.0, 180.0]))
        t_f = float(np.round(f(v0) / dt) * dt)
        t_fz = float(np.round(0.8 * t_f / dt) * dt)
        x_f = v0 * t_f * 0.35
        t_end = push_time_s + push_duration_s
        k0 = int(round(t_end / dt))
        x = np.zeros(n)
        v = np.zeros(n)
        a = np.zeros(n)
        traj = mjmpc.trajectory([0.0, v0, 0.0], x_f, t_f, dt, n - k0)
        x[k0:], v[k0:], a[k0:] = traj.T
        x[:k0] = 0.0
        dz = -0.03 * min(v0, 1.0)
        zt = mjmpc.trajectory([dz, 0.0, 0.0], 0.0, t_fz, dt, n - k0)
        z = np.zeros(n)
        vz = np.zeros(n)
        az = np.zeros(n)
        z[k0:], vz[k0:], az[k0:] = zt.T
        z += com_height
        x = x + rng.normal(0.0, noise_m, n)
        z = z + rng.normal(0.0, noise_m, n)
        sgn = 1.0 if direction == 0.0 else -1.0
        strategy_speed = 0.6 if v0 > 0.8 else 0.0  # pretend large pushes step (12 cm)
        foot_x = 0.04
        for k in range(n):
            step_v = strategy_speed if k0 <= k < k0 + 5 else 0.0
            foot_x += step_v * dt
            row = dict(trial_id=tid, impulse_ns=135.9 * v0, direction_deg=direction, link="pelvis",
                       push_time_s=push_time_s, survived=True, fell_at_s=np.nan, status="ok", t=t[k],
                       com_x=sgn * x[k], com_y=0.0, com_z=z[k], com_vx=sgn * v[k], com_vy=0.0, com_vz=vz[k],
                       com_ax=sgn * a[k], com_ay=0.0, com_az=az[k], cop_x=sgn * x[k], cop_y=0.0,
                       left_foot_x=sgn * foot_x, left_foot_y=0.138, left_foot_z=0.0, left_foot_vx=step_v,
                       left_foot_vy=0.0, left_foot_vz=0.0, right_foot_x=0.04, right_foot_y=-0.138,
                       right_foot_z=0.0, right_foot_vx=0.0, right_foot_vy=0.0, right_foot_vz=0.0,
                       L_x=0.0, L_y=0.0, L_z=0.0, contact_left=1.0, contact_right=1.0,
                       force_left=667.0, force_right=667.0, **{f"a_{i}": 0.0 for i in range(11)})
            rows.append(row)
        truth.append(dict(trial_id=tid, t_f_x=t_f, t_f_z=t_fz, v0=v0))
    df = pd.DataFrame(rows)[SCHEMA]
    return df, pd.DataFrame(truth)
