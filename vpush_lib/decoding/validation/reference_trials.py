"""Rung (a) from an independent generator: minimum-jerk recoveries with a known ``t_f`` law, made
without the decoder's code (no :mod:`.mjmpc`, no :mod:`.step_optimizer`, no :mod:`.model`).

Each trial is a point mass standing on two still feet, pushed on the pelvis for ``push_duration_s``
along a drawn horizontal direction: during the push it gains ``J / m`` of velocity at a constant
rate, coasts to the first 25 Hz sample a full period after the push (the decoder's start sample),
and from there recovers to the pre-push pose:

* ``reading="arrival_time"``: the closed-form quintic from the start state ``(c, cdot, cddot)``
  to rest at the pre-push pose exactly ``t_f`` later (six boundary conditions, solved here);
* ``reading="fixed_horizon"``: the continuous receding-horizon loop
  ``dddot c = -(60 (c - c_f) / t_f^3 + 36 cdot / t_f^2 + 9 cddot / t_f)`` (the first jerk of a quintic
  of length ``t_f``, re-planned continuously), integrated by ``scipy.integrate.solve_ivp``.

The height dips during the push by ``dz`` with a downward velocity, and recovers to its pre-push
value the same way with ``t_f,z``. The known laws are linear in the capture offset at the start
sample, ``d = |y_0 - y_ref| + |ydot_0| / omega`` with ``omega = sqrt(g / z_0)`` (m):
``t_f,x = a_x + b_x d_x`` and ``t_f,z = a_z + b_z d_z`` (s). The pushes are small enough that the
divergent component of motion stays inside the feet, so that no step is due: stepping is rung (a)'s
round trip (:mod:`.synthetic`), whose steps come from the decoder's own step optimiser.

Measurement: positions with Gaussian noise (``noise_m``), velocities and accelerations exact, as
the simulator records them, all stored as float32 like the environment's rows.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
from scipy.integrate import solve_ivp

from ...errors import ParameterError
from ...sim.constants import GRAVITY, VALKYRIE_MASS

__all__ = ["READINGS", "quintic_coefficients", "quintic_states", "receding_ode", "reference_trials", "push_phase",
           "trial_frame", "FOOT_HALF_M"]

#: The two readings of eq. (5)'s ``t_f`` the generator can make trials of.
READINGS = ("fixed_horizon", "arrival_time")
#: Half length and half width of Valkyrie's sole box (m; 0.27 x 0.16 m): where a centre of pressure can be.
FOOT_HALF_M = (0.135, 0.08)


def quintic_coefficients(s0, s_f, T: float) -> np.ndarray:
    """Coefficients ``c_0..c_5`` of ``y(t) = sum c_i t^i`` from ``s0 = (y, ydot, yddot)`` at 0 to
    ``s_f`` at ``T`` (s): the minimum-jerk motion, from its six boundary conditions."""
    c = np.zeros(6)
    c[0], c[1], c[2] = s0[0], s0[1], s0[2] / 2.0
    M = np.array([[T ** 3, T ** 4, T ** 5], [3 * T ** 2, 4 * T ** 3, 5 * T ** 4], [6 * T, 12 * T ** 2, 20 * T ** 3]])
    known = np.array([c[0] + c[1] * T + c[2] * T ** 2, c[1] + 2 * c[2] * T, 2 * c[2]])
    c[3:] = np.linalg.solve(M, np.asarray(s_f, dtype=float) - known)
    return c


def quintic_states(s0, y_f: float, T: float, t: np.ndarray) -> np.ndarray:
    """``(y, ydot, yddot)`` (len(t) x 3) of the quintic to rest at ``y_f`` in ``T``, at rest after it."""
    c = quintic_coefficients(s0, (y_f, 0.0, 0.0), T)
    tt = np.minimum(t, T)
    p = np.polynomial.polynomial
    return np.column_stack([p.polyval(tt, c), p.polyval(tt, p.polyder(c)), p.polyval(tt, p.polyder(c, 2))])


def receding_ode(s0, y_f: float, T: float, t: np.ndarray) -> np.ndarray:
    """``(y, ydot, yddot)`` (len(t) x 3) of the continuous receding loop of horizon ``T`` from ``s0``
    to ``y_f``, integrated by scipy (RK45, rtol 1e-10)."""
    def f(_, s):
        return [s[1], s[2], -(60.0 * (s[0] - y_f) / T ** 3 + 36.0 * s[1] / T ** 2 + 9.0 * s[2] / T)]

    sol = solve_ivp(f, (0.0, float(t[-1]) + 1e-9), np.asarray(s0, dtype=float), t_eval=t, rtol=1e-10, atol=1e-13)
    return sol.y.T


def reference_trials(n_trials: int = 60, reading: str = "arrival_time", seed: int = 0, noise_m: float = 1e-4,
                     law_x: tuple[float, float] = (0.4, 8.0), law_z: tuple[float, float] = (0.3, 25.0),
                     impulse_range_ns: tuple[float, float] = (6.0, 24.0), dt: float = 0.04,
                     duration_s: float = 3.5, push_time_s: float = 1.0, push_duration_s: float = 0.1,
                     com_height_m: float = 1.05, com_offset_m: float = 0.02, half_stance_m: float = 0.14,
                     ) -> tuple[pd.DataFrame, pd.DataFrame]:
    """``(trials, truth)``: a trial table (:data:`vpush_lib.trials.rollouts.SCHEMA`) of ``n_trials``
    recoveries of ``reading`` (module docstring) and per trial the true ``t_f_x``, ``t_f_z`` (s) with
    the capture offsets ``d_x``, ``d_z`` (m). The first ``n_trials // 10`` trials are pushed with at
    most 1 N s (the noise floor's quiet trials); the others draw ``impulse_range_ns`` (N s) uniformly
    over a direction in [0, 360) deg. ``law_x``, ``law_z``: ``(a, b)`` of ``t_f = a + b d``."""

    if reading not in READINGS:
        raise ParameterError(f"reading={reading!r}: allowed {READINGS}")
    if not 1 <= n_trials <= 100_000:
        raise ParameterError(f"n_trials={n_trials} out of range: allowed 1 to 100000")
    if not (0.0 <= impulse_range_ns[0] <= impulse_range_ns[1] <= 60.0):
        raise ParameterError(f"impulse_range_ns={impulse_range_ns}: allowed 0 <= lo <= hi <= 60 N s (no step due)")
    rng = np.random.default_rng(seed)
    n = int(round(duration_s / dt))
    t = np.arange(n) * dt
    omega = math.sqrt(GRAVITY / com_height_m)
    k_start = int(round((push_time_s + push_duration_s) / dt)) + 1  # a full period after the push
    t_s = t[k_start]
    feet = {"left": np.array([0.0, half_stance_m]), "right": np.array([0.0, -half_stance_m])}
    origin = np.array([com_offset_m, 0.0])
    frames, truth = [], []
    for tid in range(n_trials):
        ph = push_phase(rng, tid < n_trials // 10, t, impulse_range_ns, push_time_s, push_duration_s, com_height_m)
        pos, vel, acc, zpos, zvel = ph["pos"], ph["vel"], ph["acc"], ph["zpos"], ph["zvel"]
        c0 = (pos[k_start], vel[k_start], 0.0)  # along u, from the pre-push pose
        z0 = (zpos[k_start], zvel[k_start], 0.0)
        d_x = abs(c0[0]) + abs(c0[1]) / omega
        d_z = abs(z0[0] - com_height_m) + abs(z0[1]) / omega
        t_fx, t_fz = law_x[0] + law_x[1] * d_x, law_z[0] + law_z[1] * d_z
        after = t[k_start:] - t_s
        run = quintic_states if reading == "arrival_time" else receding_ode
        xs = run(c0, 0.0, t_fx, after)
        zs = run(z0, com_height_m, t_fz, after)
        x, v, a = pos.copy(), vel.copy(), acc.copy()
        x[k_start:], v[k_start:], a[k_start:] = xs.T
        z, vzs, azs = zpos.copy(), zvel.copy(), np.zeros(n)
        z[k_start:], vzs[k_start:], azs[k_start:] = zs.T
        u = ph["u"]
        frames.append(trial_frame(tid, ph, t, origin + np.outer(x, u), np.outer(v, u), np.outer(a, u), z, vzs, azs,
                                  origin, feet, rng, noise_m, push_time_s))
        truth.append(dict(trial_id=tid, impulse_ns=ph["J"], t_f_x=t_fx, t_f_z=t_fz, d_x=d_x, d_z=d_z))
    return pd.concat(frames, ignore_index=True), pd.DataFrame(truth)


def push_phase(rng: np.random.Generator, quiet: bool, t: np.ndarray, impulse_range_ns: tuple[float, float],
               push_time_s: float, push_duration_s: float, com_height_m: float) -> dict:
    """One trial's push, drawn from ``rng`` (module docstring): the impulse ``J`` (N s; at most 1
    when ``quiet``) and direction ``ang`` (deg; unit vector ``u``), and at the times ``t`` (s) the
    CoM along ``u`` from the pre-push pose ``pos`` (m), ``vel`` (m/s), ``acc`` (m/s^2), and the
    height ``zpos`` (m), ``zvel`` (m/s): a constant acceleration ``J / (m T)`` over the push, then
    coasting; the height dips with the push and is still going down after it."""
    J = float(rng.uniform(0.0, 1.0) if quiet else rng.uniform(*impulse_range_ns))
    ang = float(rng.uniform(0.0, 360.0))
    u = np.array([math.cos(math.radians(ang)), math.sin(math.radians(ang))])
    dv = J / VALKYRIE_MASS
    dz = -0.004 * J / 10.0 * float(rng.uniform(0.5, 1.5))  # the height dips with the push (m) ...
    vz_c = 0.3 * dz / push_duration_s  # ... and is still going down after it (m/s)
    # the push: constant acceleration over [t_p, t_p + T], then coasting to the start sample
    tp, T = push_time_s, push_duration_s
    s_in = np.clip((t - tp) / T, 0.0, 1.0)
    vel = dv * s_in
    pos = np.where(t < tp + T, 0.5 * dv * T * s_in ** 2, 0.5 * dv * T + dv * (t - tp - T))
    acc = np.where((t >= tp) & (t < tp + T), dv / T, 0.0)
    zpos = com_height_m + np.where(t < tp + T, dz * s_in, dz + vz_c * (t - tp - T))
    zvel = np.where((t >= tp) & (t < tp + T), dz / T, np.where(t >= tp + T, vz_c, 0.0))
    return {"J": J, "ang": ang, "u": u, "pos": pos, "vel": vel, "acc": acc, "zpos": zpos, "zvel": zvel}


def trial_frame(tid: int, ph: dict, t: np.ndarray, xy: np.ndarray, vxy: np.ndarray, axy: np.ndarray, z: np.ndarray,
                vz: np.ndarray, az: np.ndarray, origin: np.ndarray, feet: dict, rng: np.random.Generator,
                noise_m: float, push_time_s: float, status: str = "reference") -> pd.DataFrame:
    """One trial's rows (:data:`vpush_lib.trials.rollouts.SCHEMA`): the horizontal CoM ``xy``
    (n x 2, m, world), ``vxy`` (m/s), ``axy`` (m/s^2), the height ``z`` (m), ``vz``, ``az``, with
    Gaussian noise of ``noise_m`` (m) on the positions (drawn from ``rng``: x, y, then z), two
    still ``feet`` (m), the push of ``ph`` (:func:`push_phase`), stored as float32."""
    from ...trials.rollouts import SCHEMA

    n = len(t)
    df = pd.DataFrame({c: np.zeros(n) for c in SCHEMA})
    df = df.assign(trial_id=tid, impulse_ns=ph["J"], direction_deg=ph["ang"], link="pelvis", push_time_s=push_time_s,
                   survived=True, fell_at_s=np.nan, status=status, t=t,
                   com_x=xy[:, 0] + rng.normal(0.0, noise_m, n), com_y=xy[:, 1] + rng.normal(0.0, noise_m, n),
                   com_z=z + rng.normal(0.0, noise_m, n), com_vx=vxy[:, 0], com_vy=vxy[:, 1], com_vz=vz,
                   com_ax=axy[:, 0], com_ay=axy[:, 1], com_az=az, cop_x=origin[0], cop_y=0.0,
                   left_foot_x=feet["left"][0], left_foot_y=feet["left"][1],
                   right_foot_x=feet["right"][0], right_foot_y=feet["right"][1],
                   contact_left=1.0, contact_right=1.0, force_left=0.5 * VALKYRIE_MASS * GRAVITY, force_right=0.5 * VALKYRIE_MASS * GRAVITY)
    num = df.select_dtypes("number").columns.drop(["trial_id"])
    df[num] = df[num].astype(np.float32).astype(float)  # the environment's float32 rows
    return df[SCHEMA]
