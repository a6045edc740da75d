"""SURROGATE human push-recovery trials from published human balance models (not from the MJMPC).

The study's 60 human recordings are not public. These trials stand in for them, clearly labelled
as a surrogate wherever they appear. The body is a sagittal inverted pendulum of a 75 kg adult with
its CoM 1.0 m above the ankle (Winter 2009, Table 4.1 proportions), pivoting at the CoP:

* **Ankle strategy** - the independent-channel model of Peterka (2002, *J. Neurophysiol.* 88:1097):
  corrective ankle torque ``tau = -K_p theta(t - d) - K_d thetadot(t - d)`` with stiffness
  ``K_p = 1.3 m g h`` per rad (Peterka's normalised stiffness, about 1.3 times the gravitational
  toppling stiffness), damping ``K_d = 0.3 K_p`` s and a loop delay ``d = 0.1 s`` (Peterka reports
  0.1-0.2 s). The CoP, hence the torque, is bounded by the foot: 0.05 m behind and 0.15 m ahead of
  the ankle.
* **Stepping** - the extrapolated-CoM rule of Hof (2008, *Hum. Mov. Sci.* 27:112): when
  ``XcoM = x + v / omega_0`` leaves the base of support, a step is taken after a reaction delay of
  0.25 s (Hof: about 0.2-0.3 s), lasting 0.35 s, placing the mid-foot at ``XcoM + b_min`` with
  ``b_min = 0.03`` m (Hof's margin), the XcoM being the one predicted for touch-down.
* **Height** - the stance leg is rigid, so the CoM height follows the pendulum,
  ``z = sqrt(l^2 - (x - p)^2)``; a CoP near the toes lifts the heel (toe strategy) by up to 3 cm.
* **Noise** - motor noise on the ankle torque (low-pass, 3 N m std; van der Kooij & Peterka 2011
  report noise torques of this order), and marker noise of 1 mm on the recorded CoM (VICON class).

The output is in the trial schema with ``status = 'surrogate'`` and provenance saying so.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np
import pandas as pd

from ..errors import ParameterError
from ..sim.constants import GRAVITY
from ..trials.rollouts import SCHEMA

__all__ = ["SURROGATE_LABEL", "HumanParams", "simulate_trial", "surrogate_trials"]

SURROGATE_LABEL = "SURROGATE human data (published models, not recordings)"


@dataclass(frozen=True)
class HumanParams:
    """Parameters of the surrogate; sources in the module docstring."""

    mass: float = 75.0
    height: float = 1.0
    stiffness_ratio: float = 1.3
    damping_ratio: float = 0.3
    delay_s: float = 0.1
    heel_m: float = 0.05
    toe_m: float = 0.15
    step_delay_s: float = 0.25
    step_duration_s: float = 0.35
    b_min_m: float = 0.03
    max_step_m: float = 0.8
    heel_rise_m: float = 0.03
    motor_noise_nm: float = 3.0
    marker_noise_m: float = 0.001
    dt: float = 0.01
    sample_hz: float = 25.0
    duration_s: float = 3.5
    push_time_s: float = 0.3
    push_duration_s: float = 0.1


def simulate_trial(impulse_ns: float, rng: np.random.Generator, p: HumanParams = HumanParams()) -> dict:
    """One push from behind (along +x); returns time, CoM x/z, the foot position and the strategy seen."""
    if impulse_ns < 0:
        raise ParameterError(f"impulse_ns must be >= 0, got {impulse_ns}")
    m, h, dt = p.mass, p.height, p.dt
    omega0 = np.sqrt(GRAVITY / h)
    kp = p.stiffness_ratio * m * GRAVITY * h
    kd = p.damping_ratio * kp
    n = int(round(p.duration_s / dt))
    lag = int(round(p.delay_s / dt))
    x, v = 0.0, 0.0       # CoM horizontal position, velocity (the ankle at 0)
    ankle = 0.0           # current support (ankle) position
    foot_trace = np.zeros(n)
    xs, zs = np.zeros(n), np.zeros(n)
    hist = [(0.0, 0.0)] * (lag + 1)
    noise = 0.0
    step_at, step_from, step_to = None, 0.0, 0.0
    heel = 0.0
    strategy = "ankle"
    for k in range(n):
        t = k * dt
        theta, theta_d = hist[-lag - 1]
        noise = 0.9 * noise + rng.normal(0.0, p.motor_noise_nm * np.sqrt(1 - 0.9 ** 2))
        tau = -kp * theta - kd * theta_d + noise
        cop = ankle + np.clip(-tau / (m * GRAVITY), -p.heel_m, p.toe_m)
        if cop - ankle > 0.9 * p.toe_m:
            heel = min(p.heel_rise_m, heel + 0.2 * dt)  # rising on the toes
            strategy = "toe" if strategy == "ankle" else strategy
        else:
            heel = max(0.0, heel - 0.1 * dt)
        push = impulse_ns / p.push_duration_s if p.push_time_s <= t < p.push_time_s + p.push_duration_s else 0.0
        a = omega0 ** 2 * (x - cop) + push / m
        xcom = x + v / omega0
        if step_at is None and xcom > ankle + p.toe_m and t > p.push_time_s:
            step_at, step_from = t + p.step_delay_s, ankle
        if step_at is not None and t >= step_at:
            frac = min(1.0, (t - step_at) / p.step_duration_s)
            if frac < 1.0 and step_to == 0.0:
                # Hof's rule at touch-down: the XcoM there, predicted with the CoP held at ``cop``
                xcom_td = cop + (xcom - cop) * np.exp(omega0 * p.step_duration_s)
                step_to = min(xcom_td + p.b_min_m - (p.toe_m - p.heel_m) / 2, step_from + p.max_step_m)
            if frac >= 1.0 and ankle != step_to:
                ankle = step_to
                hist = [(x - ankle, v)] * (lag + 1)
                strategy = "step"
            foot_trace[k] = step_from + (step_to - step_from) * frac
        else:
            foot_trace[k] = ankle
        v += a * dt
        x += v * dt
        hist.append(((x - ankle) / h, v / h))
        hist = hist[-(lag + 1):]
        r = min(abs(x - ankle), 0.95 * h)
        xs[k], zs[k] = x, np.sqrt(h ** 2 - r ** 2) + heel
    every = int(round(1.0 / (p.sample_hz * dt)))
    idx = np.arange(0, n, every)
    t = idx * dt
    return dict(t=t, x=xs[idx] + rng.normal(0, p.marker_noise_m, len(idx)),
                z=zs[idx] + rng.normal(0, p.marker_noise_m, len(idx)), foot=foot_trace[idx], strategy=strategy,
                fell=bool(abs(xs[-1] - ankle) > 0.5 * h))


def surrogate_trials(n_trials: int = 60, impulse_range_ns: tuple[float, float] = (5.0, 50.0), seed: int = 0,
                     params: HumanParams = HumanParams()) -> tuple[pd.DataFrame, dict]:
    """``(trials, provenance)``: ``n_trials`` surrogate pushes in the trial schema."""
    if not 1 <= n_trials <= 100_000:
        raise ParameterError(f"n_trials must be in [1, 100000], got {n_trials}")
    lo, hi = impulse_range_ns
    if not 0 <= lo <= hi:
        raise ParameterError(f"impulse_range_ns must satisfy 0 <= min <= max, got {impulse_range_ns}")
    rng = np.random.default_rng(seed)
    frames = []
    for tid in range(n_trials):
        j = float(rng.uniform(lo, hi))
        tr = simulate_trial(j, rng, params)
        n = len(tr["t"])
        df = pd.DataFrame({c: np.zeros(n) for c in SCHEMA})
        dtv = 1.0 / params.sample_hz
        vx, vz = np.gradient(tr["x"], dtv), np.gradient(tr["z"], dtv)
        # the sagittal model's one foot stands for both: each sole's centre, halfway from heel to toe
        centre = tr["foot"] + (params.toe_m - params.heel_m) / 2
        df = df.assign(trial_id=tid, impulse_ns=j, direction_deg=0.0, link="pelvis", push_time_s=params.push_time_s,
                       survived=not tr["fell"], fell_at_s=np.nan, status="surrogate", t=tr["t"],
                       com_x=tr["x"], com_z=tr["z"], com_vx=vx, com_vz=vz, com_ax=np.gradient(vx, dtv),
                       com_az=np.gradient(vz, dtv), cop_x=tr["x"], left_foot_x=centre, right_foot_x=centre,
                       left_foot_vx=np.gradient(centre, dtv), right_foot_vx=np.gradient(centre, dtv),
                       contact_left=1.0, contact_right=1.0)
        frames.append(df[SCHEMA])
    prov = {"label": SURROGATE_LABEL, "params": asdict(params), "seed": seed, "n_trials": n_trials,
            "impulse_range_ns": list(impulse_range_ns)}
    return pd.concat(frames, ignore_index=True), prov
