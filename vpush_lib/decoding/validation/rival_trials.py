"""Trials whose truth is a rival controller, made without the decoders' code (no :mod:`.rivals`, no
:mod:`.model`, no :mod:`.mjmpc`): the discrimination rung's ground truth (:mod:`.discrimination`).

The push, the stance and the recording are :func:`~.reference_trials.reference_trials`'s (a point
mass on two still feet, pushed on the pelvis, recorded at 25 Hz with position noise, as float32;
:func:`~.reference_trials.push_phase`, :func:`~.reference_trials.trial_frame`). From the start
sample (a full period after the push) the CoM returns to the pre-push pose, and the height to its
pre-push value, by ``kind``:

* ``"pd"``: ``e'' = -omega_n^2 e - 2 omega_n e'`` (critically damped), integrated by
  ``scipy.integrate.solve_ivp`` along the push;
* ``"first_order"``: ``e(t) = e_0 exp(-t / tau)`` along the push (velocity ``-e / tau``);
* ``"lqr"``: per world axis the linear inverted pendulum ``x'' = omega^2 (x - p)``
  (``omega = sqrt(g / z_0)``) with ``p - x_f = -K (e, e')`` from ``solve_continuous_are`` for the
  cost ``int rho (e^2 + e'^2 / omega^2) + (p - x_f)^2 dt``, the centre of pressure clipped to the
  soles' box on that axis (:data:`~.reference_trials.FOOT_HALF_M` about each sole centre),
  integrated by ``solve_ivp``; the height is the point mass ``z'' = u`` under the LQR of
  ``int rho (e^2 + e'^2 / omega^2) + (u / omega^2)^2 dt`` (gains from ``solve_continuous_are``).

Each trial's parameter follows a known law of its capture offset at the start sample ``d`` (m; as
in :mod:`.reference_trials`): ``p = a + b d`` (``omega_n`` in rad/s, ``tau`` in s), or
``log10 rho = a + b d``.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
from scipy.integrate import solve_ivp
from scipy.linalg import solve_continuous_are

from ...errors import ParameterError
from ...sim.constants import GRAVITY
from .reference_trials import FOOT_HALF_M, push_phase, trial_frame

__all__ = ["KINDS", "PARAMETERS", "DEFAULT_LAWS", "rival_trials", "pd_return", "first_order_return", "lip_lqr_return",
           "vertical_lqr_return"]

#: The kinds of trials and the parameter each one's truth carries.
KINDS = ("pd", "first_order", "lqr")
PARAMETERS = {"pd": "omega_n", "first_order": "tau", "lqr": "rho"}
#: ``(a, b)`` of each kind's law on ``x`` and ``z`` (``p = a + b d``; for ``lqr`` ``log10 rho = a + b d``).
DEFAULT_LAWS = {"pd": {"x": (8.0, -50.0), "z": (12.0, -150.0)},
                "first_order": {"x": (0.2, 3.0), "z": (0.1, 5.0)},
                "lqr": {"x": (2.0, -20.0), "z": (2.0, -30.0)}}


def pd_return(s0, w_n: float, t: np.ndarray) -> np.ndarray:
    """``(e, e', e'')`` (len(t) x 3) of the critically damped return from ``s0 = (e, e')`` (RK45, rtol 1e-10)."""
    def f(_, s):
        return [s[1], -w_n * w_n * s[0] - 2.0 * w_n * s[1]]

    sol = solve_ivp(f, (0.0, float(t[-1]) + 1e-9), np.asarray(s0[:2], dtype=float), t_eval=t, rtol=1e-10, atol=1e-13)
    e, v = sol.y
    return np.column_stack([e, v, -w_n * w_n * e - 2.0 * w_n * v])


def first_order_return(s0, tau: float, t: np.ndarray) -> np.ndarray:
    """``(e, e', e'')`` of the exponential return from ``e_0 = s0[0]`` with time constant ``tau`` (s)."""
    e = float(s0[0]) * np.exp(-t / tau)
    return np.column_stack([e, -e / tau, e / tau ** 2])


def lip_lqr_return(s0, rho: float, omega: float, lo: float, hi: float, t: np.ndarray) -> np.ndarray:
    """``(e, e', e'')`` of the linear inverted pendulum under its bounded LQR (module docstring) from
    ``s0 = (e, e')`` about the target, the CoP offset ``p - x_f`` kept in ``[lo, hi]`` (m)."""
    w2 = omega * omega
    P = solve_continuous_are(np.array([[0.0, 1.0], [w2, 0.0]]), np.array([[0.0], [-w2]]),
                             rho * np.diag([1.0, 1.0 / w2]), np.eye(1))
    k = np.array([0.0, -w2]) @ P  # K = B^T P (R = 1)

    def cop(s):
        return min(max(-(k[0] * s[0] + k[1] * s[1]), lo), hi)

    def f(_, s):
        return [s[1], w2 * (s[0] - cop(s))]

    sol = solve_ivp(f, (0.0, float(t[-1]) + 1e-9), np.asarray(s0[:2], dtype=float), t_eval=t, method="DOP853",
                    rtol=1e-10, atol=1e-12)
    e, v = sol.y
    return np.column_stack([e, v, w2 * (e - np.array([cop(s) for s in sol.y.T]))])


def vertical_lqr_return(s0, rho: float, omega: float, t: np.ndarray) -> np.ndarray:
    """``(e, e', e'')`` of the vertical point mass under its LQR (module docstring; the gains from
    ``solve_continuous_are``)."""
    w2 = omega * omega
    R = np.array([[1.0 / (w2 * w2)]])
    P = solve_continuous_are(np.array([[0.0, 1.0], [0.0, 0.0]]), np.array([[0.0], [1.0]]),
                             rho * np.diag([1.0, 1.0 / w2]), R)
    ke, kv = (np.array([0.0, 1.0]) @ P) / R[0, 0]  # K = R^-1 B^T P

    def f(_, s):
        return [s[1], -(ke * s[0] + kv * s[1])]

    sol = solve_ivp(f, (0.0, float(t[-1]) + 1e-9), np.asarray(s0[:2], dtype=float), t_eval=t, rtol=1e-10, atol=1e-13)
    e, v = sol.y
    return np.column_stack([e, v, -(ke * e + kv * v)])


def rival_trials(n_trials: int = 60, kind: str = "pd", seed: int = 0, noise_m: float = 1e-4, law_x=None, law_z=None,
                 impulse_range_ns: tuple[float, float] = (6.0, 24.0), dt: float = 0.04, duration_s: float = 3.5,
                 push_time_s: float = 1.0, push_duration_s: float = 0.1, com_height_m: float = 1.05,
                 com_offset_m: float = 0.02, half_stance_m: float = 0.14) -> tuple[pd.DataFrame, pd.DataFrame]:
    """``(trials, truth)``: ``n_trials`` recoveries of ``kind`` (:data:`KINDS`; module docstring) in
    the trial schema, and per trial the true parameter on each axis (``<parameter>_x``,
    ``<parameter>_z``: :data:`PARAMETERS`) with the capture offsets ``d_x``, ``d_z`` (m). The first
    ``n_trials // 10`` trials are pushed with at most 1 N s (the noise floor's quiet trials).
    ``law_x``, ``law_z``: ``(a, b)`` of the laws (:data:`DEFAULT_LAWS`)."""
    if kind not in KINDS:
        raise ParameterError(f"kind={kind!r}: allowed {KINDS}")
    if not 1 <= n_trials <= 100_000:
        raise ParameterError(f"n_trials={n_trials} out of range: allowed 1 to 100000")
    if not (0.0 <= impulse_range_ns[0] <= impulse_range_ns[1] <= 60.0):
        raise ParameterError(f"impulse_range_ns={impulse_range_ns}: allowed 0 <= lo <= hi <= 60 N s (no step due)")
    law_x = DEFAULT_LAWS[kind]["x"] if law_x is None else law_x
    law_z = DEFAULT_LAWS[kind]["z"] if law_z is None else law_z
    rng = np.random.default_rng(seed)
    n = int(round(duration_s / dt))
    t = np.arange(n) * dt
    omega = math.sqrt(GRAVITY / com_height_m)
    k_start = int(round((push_time_s + push_duration_s) / dt)) + 1  # a full period after the push
    after = t[k_start:] - t[k_start]
    feet = {"left": np.array([0.0, half_stance_m]), "right": np.array([0.0, -half_stance_m])}
    origin = np.array([com_offset_m, 0.0])
    # the soles' box per world axis, about the target (the pre-push pose)
    box = [(-FOOT_HALF_M[0] - origin[0], FOOT_HALF_M[0] - origin[0]),
           (-half_stance_m - FOOT_HALF_M[1], half_stance_m + FOOT_HALF_M[1])]

    def law(ab, d):
        v = ab[0] + ab[1] * d
        return 10.0 ** v if kind == "lqr" else v

    name = PARAMETERS[kind]
    frames, truth = [], []
    for tid in range(n_trials):
        ph = push_phase(rng, tid < n_trials // 10, t, impulse_range_ns, push_time_s, push_duration_s, com_height_m)
        u = ph["u"]
        c0 = (ph["pos"][k_start], ph["vel"][k_start])  # along u, from the pre-push pose
        z0 = (ph["zpos"][k_start] - com_height_m, ph["zvel"][k_start])
        d_x = abs(c0[0]) + abs(c0[1]) / omega
        d_z = abs(z0[0]) + abs(z0[1]) / omega
        p_x, p_z = law(law_x, d_x), law(law_z, d_z)
        xy, vxy, axy = (np.outer(ph[k], u) for k in ("pos", "vel", "acc"))
        if kind == "lqr":
            for j in range(2):
                xy[k_start:, j], vxy[k_start:, j], axy[k_start:, j] = lip_lqr_return(
                    (c0[0] * u[j], c0[1] * u[j]), p_x, omega, *box[j], after).T
            zs = vertical_lqr_return(z0, p_z, omega, after)
        else:
            run = pd_return if kind == "pd" else first_order_return
            xs = run(c0, p_x, after)
            xy[k_start:], vxy[k_start:], axy[k_start:] = (np.outer(xs[:, i], u) for i in range(3))
            zs = run(z0, p_z, after)
        z, vz, az = ph["zpos"].copy(), ph["zvel"].copy(), np.zeros(n)
        z[k_start:], vz[k_start:], az[k_start:] = zs[:, 0] + com_height_m, zs[:, 1], zs[:, 2]
        frames.append(trial_frame(tid, ph, t, origin + xy, vxy, axy, z, vz, az, origin, feet, rng, noise_m,
                                  push_time_s, status=f"synthetic_{kind}"))
        truth.append({"trial_id": tid, "impulse_ns": ph["J"], f"{name}_x": p_x, f"{name}_z": p_z, "d_x": d_x,
                      "d_z": d_z})
    return pd.concat(frames, ignore_index=True), pd.DataFrame(truth)
