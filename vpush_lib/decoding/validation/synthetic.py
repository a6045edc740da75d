"""Synthetic trials in the trial schema, made by the MJMPC itself with a known ``t_f``.

They test the fitting end to end (the fit must recover ``t_f`` and reach R^2 ~ 1) and let the
analysis run before a trained policy exists. Not a model of the robot: every column that the
MJMPC does not produce is a plain placeholder (feet still, no angular momentum).
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from ...errors import ParameterError
from ...sim.constants import GRAVITY, VALKYRIE_MASS
from ...trials.rollouts import SCHEMA
from .. import mjmpc
from ..step_optimizer import StepParams, plan_step

__all__ = ["synthetic_trials", "closed_loop_trials"]


def synthetic_trials(n_trials: int = 40, seed: int = 0, dt: float = 0.04, duration_s: float = 3.5,
                     push_time_s: float = 0.3, push_duration_s: float = 0.1, t_f_of_velocity=None,
                     noise_m: float = 0.0, com_height: float = 1.08) -> tuple[pd.DataFrame, pd.DataFrame]:
    """``(trials, truth)``: a trial table and, per trial, the true ``t_f`` of each axis.

    After the push the CoM moves along the push direction with velocity ``v0`` (drawn) and comes to
    rest at ``x_f`` by the MJMPC with ``t_f = t_f_of_velocity(v0)`` (default ``0.5 + 0.8 v0`` s);
    the height dips by up to 3 cm and returns to ``com_height`` with ``t_f_z = 0.8 t_f``.
    """
    if n_trials < 1:
        raise ParameterError(f"n_trials must be >= 1, got {n_trials}")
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


def closed_loop_trials(n_trials: int = 40, seed: int = 0, law_x=None, law_z=None, noise_m: float = 1e-4,
                       dt: float = 0.04, control_dt: float = 0.02, duration_s: float = 3.0, push_time_s: float = 0.5,
                       push_duration_s: float = 0.1, com_height: float = 1.05, v_max: float = 0.9,
                       step_params=None, mass_kg: float = VALKYRIE_MASS) -> tuple[pd.DataFrame, pd.DataFrame]:
    """``(trials, truth)`` made by the paper's closed loop, with a known ``t_f`` law per axis: the
    ground truth of :mod:`vpush_lib.decoding.decoder` (rung (a) of its validation).

    A point mass of ``mass_kg`` stands at rest until a push (forward or backward) of impulse
    ``J = mass_kg v0``, ``v0 ~ U(0.1, v_max)`` m/s, acting for ``push_duration_s``. Throughout,
    the horizontal CoM follows the receding-horizon MJMPC, re-solved as a QP (:func:`mjmpc.solve`)
    every ``control_dt``, to the step optimiser's ``x_f`` (steps planned and landed as the engineered
    controller does). After the push the height starts ``dz0 ~ -U(0.01, 0.04)`` m off nominal and
    returns by the receding MJMPC. ``t_f`` is ``law_x(d_x)``, ``d_x = J / (m omega)``, and
    ``law_z(d_z)``, ``d_z = |dz0|`` (defaults ``0.4 + 1.5 d_x`` and ``0.3 + 10 d_z`` s), rounded to
    ``control_dt``. Positions get Gaussian noise of ``noise_m`` (m). Columns not modelled are
    placeholders, as in :func:`synthetic_trials`.
    """
    import math


    if n_trials < 1:
        raise ParameterError(f"n_trials must be >= 1, got {n_trials}")
    sp_params = step_params or StepParams()
    law_x = law_x or (lambda d: 0.4 + 1.5 * d)
    law_z = law_z or (lambda d: 0.3 + 10.0 * d)
    omega = math.sqrt(GRAVITY / com_height)
    rng = np.random.default_rng(seed)
    ratio = int(round(dt / control_dt))
    n = int(round(duration_s / dt))
    k_pre = int(np.floor(push_time_s / dt + 1e-9))  # the last sample at or before the push
    k_end = int(round((push_time_s + push_duration_s) / dt)) + 1  # the decoder's start sample (z starts here)
    A, B = mjmpc.dynamics(control_dt)
    rows, truth = [], []
    for tid in range(n_trials):
        sgn = float(rng.choice([1.0, -1.0]))
        v0 = float(rng.uniform(0.1, v_max))
        dz0 = -float(rng.uniform(0.01, 0.04))
        t_fx = max(3, round(law_x(v0 / omega) / control_dt)) * control_dt
        t_fz = max(3, round(law_z(abs(dz0)) / control_dt)) * control_dt
        f_acc = np.array([sgn * v0 / push_duration_s, 0.0])
        feet = {"left": np.array([0.0, 0.138]), "right": np.array([0.0, -0.138])}
        S = np.zeros((2, 3))  # x, y states: rest at the origin
        sz = np.array([com_height + dz0, 0.0, 0.0])
        swing, x_f, n_steps = None, np.zeros(2), 0
        states, feet_hist, z_hist = {}, {}, {}
        t0 = k_pre * dt
        for i in range((n - 1 - k_pre) * ratio + 1):
            t = t0 + i * control_dt
            if i % ratio == 0:
                k = k_pre + i // ratio
                states[k] = (S[:, 0].copy(), S[:, 1].copy(), S[:, 2].copy())
                feet_hist[k] = (feet["left"].copy(), feet["right"].copy())
                if k >= k_end:
                    z_hist[k] = sz.copy()
            if swing is not None and t >= swing[1] - 1e-9:
                feet[swing[0]] = swing[2]
                swing = None
            if swing is None:
                plan = plan_step(S[:, 0], S[:, 1], feet["left"], feet["right"], sp_params)
                if plan.step:
                    T = float(np.clip(plan.time_s, sp_params.t_min, sp_params.t_max))
                    swing = (plan.swing_foot, t + T, np.asarray(plan.location, dtype=float))
                    x_f = np.asarray(plan.x_f, dtype=float)
                    n_steps += 1
                else:
                    x_f = 0.5 * (feet["left"] + feet["right"])
            jerk = [mjmpc.solve(S[j], float(x_f[j]), t_fx, control_dt, warm=False).u[0] for j in range(2)]
            S = S @ A.T + np.outer(jerk, B)
            if push_time_s - 1e-9 <= t < push_time_s + push_duration_s - 1e-9:
                S[:, 0] += f_acc * control_dt ** 2 / 2
                S[:, 1] += f_acc * control_dt
            if t >= k_end * dt - 1e-9:
                sz = A @ sz + B * mjmpc.solve(sz, com_height, t_fz, control_dt, warm=False).u[0]
        for k in range(n):
            if k < k_pre:
                (cx, cy), (vx, vy), (ax, ay) = (0.0, 0.0), (0.0, 0.0), (0.0, 0.0)
                lf, rf = np.array([0.0, 0.138]), np.array([0.0, -0.138])
            else:
                (cx, cy), (vx, vy), (ax, ay) = states[k]
                lf, rf = feet_hist[k]
            zs = z_hist.get(k, (com_height, 0.0, 0.0))
            rows.append(dict(trial_id=tid, impulse_ns=mass_kg * v0, direction_deg=0.0 if sgn > 0 else 180.0,
                             link="pelvis", push_time_s=push_time_s, survived=True, fell_at_s=np.nan, status="ok",
                             t=k * dt, com_x=cx + rng.normal(0.0, noise_m), com_y=cy + rng.normal(0.0, noise_m),
                             com_z=zs[0] + rng.normal(0.0, noise_m), com_vx=vx, com_vy=vy, com_vz=zs[1],
                             com_ax=ax, com_ay=ay, com_az=zs[2], cop_x=cx, cop_y=cy,
                             left_foot_x=lf[0], left_foot_y=lf[1], left_foot_z=0.0, left_foot_vx=0.0,
                             left_foot_vy=0.0, left_foot_vz=0.0, right_foot_x=rf[0], right_foot_y=rf[1],
                             right_foot_z=0.0, right_foot_vx=0.0, right_foot_vy=0.0, right_foot_vz=0.0,
                             L_x=0.0, L_y=0.0, L_z=0.0, contact_left=1.0, contact_right=1.0,
                             force_left=667.0, force_right=667.0, **{f"a_{i}": 0.0 for i in range(11)}))
        truth.append(dict(trial_id=tid, t_f_x=t_fx, t_f_z=t_fz, v0=v0, dz0=dz0, d_x=v0 / omega, d_z=abs(dz0),
                          n_steps=n_steps))
    return pd.DataFrame(rows)[SCHEMA], pd.DataFrame(truth)
