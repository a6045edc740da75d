"""The decoded controller (Sec. III-B): the paper's closed-loop MJMPC (eq. (5)) on a point mass,
``x_f`` from the step optimiser, run on a :class:`~.trial.TrialStart` with ``t_f`` given.

* The horizontal point mass starts at the measured CoM state after the push (``x_start="measured"``);
  the step optimiser has already watched the push on the recorded CoM (:func:`push_step`), so a step
  the controller begins during the push is begun by the model too. ``"push"`` starts it at rest on
  the pre-push pose and gives it the push as the acceleration ``J / (T m)``; ``"end"`` starts at the
  measured state and decides no step during the push.
* Every ``control_dt`` (50 Hz, the engineered controller's ``plan_dt``) the step optimiser
  (:func:`~.step_optimizer.plan_step`) looks at the DCM ``xi = c + cdot / omega``; in double support
  it may start a step, whose ``x_f`` (the middle of the new double support) holds until the planned
  touch-down, when the swing sole lands at the planned location; otherwise ``x_f`` is the support's
  centre plus the nominal CoM offset.
* The CoM (x and y alike) follows the MJMPC to ``x_f``, in closed form as the state feedback
  ``u = k_f x_f - k . s`` on the triple integrator (:func:`~.mjmpc.receding_feedback`) for the
  plan's horizon: ``t_f`` at every re-plan (``reading="fixed_horizon"``), or the time left to
  ``t_start + t_f``, never under ``arrival_floor_steps`` periods (``reading="arrival_time"``); with ``cop_half_m`` its ground reaction stays in the support
  (:func:`saturated_step`, the linear inverted pendulum ``cddot = omega^2 (c - p)``).
* The height starts at its measured state and follows the MJMPC to ``z_f`` with ``t_f,z`` read the
  same way, inside ``z_bounds`` (a bounded QP only when the unbounded plan leaves them).
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from ..errors import ParameterError
from . import mjmpc, support
from .mpc_loop import SquaredErrorBudget, closed_loop, receding_trajectory
from .params import DecoderParams
from .scores import AXES
from .step_optimizer import plan_step
from .trial import Trial, TrialStart, push_window, sample_ratio

__all__ = ["push_step", "QP_DT", "saturated_step", "remaining_steps", "StepTargets", "plan_x_many", "plan_x", "plan_z", "plan", "plan_many",
           "recorded_rest"]


def push_step(start: TrialStart, params: DecoderParams = DecoderParams()):
    """``x_start="measured"``: what the step optimiser decides during the push, run every
    ``control_dt`` on the recorded CoM of :func:`push_window` (the trial's past, as the controller
    sees its measured state) with the pre-push soles. At 25 Hz alone a step begun mid-push would be
    decided up to 20 ms late, when the pushed CoM is much faster (0.51 against 0.34 m/s in a
    synthetic trial: the step lands twice as far). Returns ``(swing, x_f)``: ``swing`` ``(foot,
    touch-down time (s), location (2,))`` of the first step it starts, or ``None``, and the
    horizontal target then (m)."""
    feet = {"left": start.feet_pre[0].astype(float), "right": start.feet_pre[1].astype(float)}
    x_f = 0.5 * (feet["left"] + feet["right"]) + start.offset
    for t, c, v in zip(*push_window(start, params)):
        sp = plan_step(c, v, feet["left"], feet["right"], params.step)
        if sp.step:
            T = float(np.clip(sp.time_s, params.step.t_min, params.step.t_max))
            return (sp.swing_foot, float(t) + T, np.asarray(sp.location, dtype=float)), np.asarray(sp.x_f, dtype=float)
    return None, x_f


#: s; the rate at which :func:`saturated_step` applies the support's limit: the whole-body QP's (500 Hz)
QP_DT = 0.002


def saturated_step(S: np.ndarray, jerk: np.ndarray, h: float, w2: float, ca: np.ndarray,
                    cb: np.ndarray, half: np.ndarray) -> np.ndarray:
    """One control period ``h`` of the point mass whose ground reaction stays in the support, as the
    engineered controller runs it: the plan's acceleration ``a`` follows the MJMPC's ``jerk``, and
    every :data:`QP_DT` the CoM gets the acceleration ``omega^2 (x - p)`` of the centre of pressure
    ``p`` nearest to the one the plan asks, ``x - a / omega^2``, within the support
    (``w2 = omega^2``, 1/s^2; the linear inverted pendulum). The support is where the QP keeps the
    CoP (``WBCParams.half_length``, ``half_width``): the convex hull of the two soles' boxes about
    ``ca``, ``cb`` (:func:`vpush_lib.decoding.support.in_support`; ``ca = cb`` for one sole). ``S[..., axis (x, y),
    (position, velocity, acceleration)]`` holds the CoM's position and velocity and the plan's
    acceleration, which the next re-plan starts from (the controller's ``a_prev``: the plan's, not the
    clipped one). Inside the support it is the exact step of the triple integrator; outside, the
    ground's acceleration is held over the substep. Compiled: :func:`vpush_lib.decoding.support.saturated_step`."""
    n = max(1, int(round(h / QP_DT)))
    out = np.array(S, dtype=float, copy=True)
    rows = out.reshape(-1, 2, 3)
    m = rows.shape[0]
    support.saturated_step(rows, np.ascontiguousarray(np.broadcast_to(jerk, (*out.shape[:-2], 2)).reshape(m, 2), dtype=float),
                           np.ascontiguousarray(np.broadcast_to(ca, (m, 2)), dtype=float),
                           np.ascontiguousarray(np.broadcast_to(cb, (m, 2)), dtype=float),
                           np.asarray(half, dtype=float), n, h / n, float(w2), support.GOLDEN_ITERS)
    return rows.reshape(out.shape)


@lru_cache(maxsize=4096)
def _gain(n: int, h: float) -> tuple[np.ndarray, float]:
    """:func:`~.mjmpc.receding_feedback` for a plan of ``n`` control periods ``h`` (s)."""
    return mjmpc.receding_feedback(n * h, h)


def remaining_steps(start: TrialStart, t_f, t: float, params: DecoderParams) -> np.ndarray:
    """``reading="arrival_time"``: the control periods left at time ``t`` (s) to ``t_start + t_f``,
    never fewer than ``params.arrival_floor_steps``."""
    left = np.rint((start.t_start + np.asarray(t_f, dtype=float) - t) / params.control_dt).astype(int)
    return np.maximum(int(params.arrival_floor_steps), left)


class StepTargets:
    """The step optimiser's ``x_f`` along a closed loop of ``m`` candidate plans of one trial (the
    horizontal model's, :func:`plan_x_many`; the rivals' loop shares it, :mod:`.rivals.loop`).

    From ``params.x_start``: the loop's start time ``t0`` (s), the horizontal start ``s0`` (2 x 2:
    x/y by position, velocity; m, m/s), the push's acceleration ``f_acc`` (m/s^2, with ``"push"``)
    and the control periods ``lead`` from ``t0`` to the start sample; the soles ``feet`` (m x 2 x 2:
    candidate, left/right, xy) and the target ``x_f`` (m x 2), with the step the optimiser began
    during the push (``"measured"``, :func:`push_step`). Each control period :meth:`update` lands a
    swing sole whose touch-down time has come and, for each candidate in double support, sets
    ``x_f`` to the support's centre plus the nominal offset while the DCM ``xi = c + cdot / omega``
    stays inside the support shrunk by the margin, else begins the step the optimiser plans
    (:func:`~.step_optimizer.plan_step`), whose ``x_f`` holds until its touch-down."""

    def __init__(self, start: TrialStart, m: int, params: DecoderParams):
        if params.x_start == "push":
            self.s0 = np.column_stack([start.origin, np.zeros(2)])
            left, right = start.feet_pre
            self.t0 = start.t_pre
            self.f_acc = start.impulse_ns / start.push_duration_s / params.mass_kg * start.u
        else:
            self.s0 = np.column_stack([start.c0, start.v0])
            left, right = start.feet_pre if params.x_start == "measured" else (start.left, start.right)
            self.t0 = start.t_start
            self.f_acc = np.zeros(2)
        self.start, self.sp = start, params.step
        self.feet = np.repeat(np.array([left, right], dtype=float)[None], m, axis=0)  # (m, left/right, xy)
        self.landing = np.full(m, np.inf)
        self.swing_foot = np.zeros(m, dtype=int)
        self.swing_loc = np.zeros((m, 2))
        self.half = np.array([self.sp.foot_half_length - self.sp.margin, self.sp.foot_half_width - self.sp.margin])
        self.x_f = self.feet.mean(axis=1) + start.offset
        if params.x_start == "measured":
            sw, xf0 = push_step(start, params)
            self.x_f[:] = xf0
            if sw is not None:
                self.landing[:], self.swing_foot[:], self.swing_loc[:] = sw[1], 0 if sw[0] == "left" else 1, sw[2]
        self.lead = int(round((start.t_start - self.t0) / params.control_dt))
        self.rows = np.arange(m)

    def update(self, t: float, c: np.ndarray, v: np.ndarray) -> None:
        """The soles and ``x_f`` at time ``t`` (s) for the candidates' CoM ``c`` and velocity ``v``
        (m x 2 each; m, m/s)."""
        feet, landing, x_f, sp_ = self.feet, self.landing, self.x_f, self.sp
        land = landing <= t + 1e-9
        if land.any():
            idx = np.flatnonzero(land)
            feet[idx, self.swing_foot[idx]] = self.swing_loc[idx]
            landing[idx] = np.inf
        free = np.isinf(landing)
        xi = c + v / sp_.omega
        inside = np.all((xi >= feet.min(axis=1) - self.half) & (xi <= feet.max(axis=1) + self.half), axis=1)
        calm = free & inside
        x_f[calm] = feet[calm].mean(axis=1) + self.start.offset
        for j in np.flatnonzero(free & ~inside):
            sp = plan_step(c[j], v[j], feet[j, 0], feet[j, 1], sp_)
            if sp.step:
                T = float(np.clip(sp.time_s, sp_.t_min, sp_.t_max))
                landing[j], self.swing_foot[j] = t + T, 0 if sp.swing_foot == "left" else 1
                self.swing_loc[j] = sp.location
                x_f[j] = sp.x_f
            else:
                x_f[j] = feet[j].mean(axis=0) + self.start.offset

    def pivot(self) -> np.ndarray:
        """The support's centre (m x 2, m): the stance sole's during a swing, else both soles' middle."""
        return np.where(np.isinf(self.landing)[:, None], self.feet.mean(axis=1), self.feet[self.rows, 1 - self.swing_foot])


def plan_x_many(start: TrialStart, t_fs, params: DecoderParams = DecoderParams(),
                support: bool = False, targets: bool = False) -> np.ndarray | tuple[np.ndarray, ...]:
    """:func:`plan_x` for several ``t_f`` at once (rows of the result, m x n): the same closed loop,
    vectorised over the candidates; the step optimiser's QP runs only for a candidate whose DCM
    leaves its support (the test of :func:`vpush_lib.decoding.step_optimizer.inside_support`, vectorised).
    ``support=True`` also returns the model's support centre along the push (m x n: the stance
    sole during a swing, else the middle of both), the inverted pendulum's pivot; ``targets=True``
    also (last) the step optimiser's ``x_f`` along the push at each sample (m x n, m from the pre-push
    pose)."""
    t_fs = np.atleast_1d(np.asarray(t_fs, dtype=float))
    m, h = len(t_fs), params.control_dt
    ratio = sample_ratio(start, params)
    A, B = mjmpc.dynamics(h)
    arrival = params.reading == "arrival_time"
    gains = [mjmpc.receding_feedback(float(t), h) for t in t_fs]
    K = np.stack([g[0] for g in gains])
    KF = np.array([g[1] for g in gains])
    tg = StepTargets(start, m, params)
    t0, f_acc = tg.t0, tg.f_acc
    a0 = np.zeros(2) if params.x_start == "push" else start.a0
    S = np.repeat(np.column_stack([tg.s0, a0])[None].astype(float), m, axis=0)  # (m, axis x/y, state)
    feet, x_f = tg.feet, tg.x_f
    sp_ = params.step
    lead = tg.lead
    push_on, push_off = start.push_time_s - 1e-9, start.push_time_s + start.push_duration_s - 1e-9
    out = np.empty((m, start.n))
    piv = np.empty((m, start.n))
    tgt = np.empty((m, start.n))
    cop_half = None if params.cop_half_m is None else np.asarray(params.cop_half_m, dtype=float)
    w2 = sp_.omega ** 2
    last = lead + (start.n - 1) * ratio
    for i in range(last + 1):
        if i >= lead and (i - lead) % ratio == 0:
            out[:, (i - lead) // ratio] = (S[:, :, 0] - start.origin) @ start.u
            if targets:
                tgt[:, (i - lead) // ratio] = (x_f - start.origin) @ start.u
            if support:
                piv[:, (i - lead) // ratio] = (tg.pivot() - start.origin) @ start.u
        if i == last:
            break
        t = t0 + i * h
        tg.update(t, S[:, :, 0], S[:, :, 1])
        if arrival:  # the horizon shrinks to the arrival time t_start + t_f
            if i == 0:  # the gain of every horizon length the run can meet, looked up per step
                n_max = int(remaining_steps(start, t_fs, t0, params).max())
                K_n = np.zeros((n_max + 1, 3))  # row n: the gain of n periods left (n >= the floor >= 1)
                KF_n = np.zeros(n_max + 1)
                for n in range(1, n_max + 1):
                    K_n[n], KF_n[n] = _gain(n, h)
            n_left = remaining_steps(start, t_fs, t, params)
            K, KF = K_n[n_left], KF_n[n_left]
        jerk = KF[:, None] * x_f - np.einsum("mas,ms->ma", S, K)
        nxt = S @ A.T + jerk[:, :, None] * B
        if cop_half is not None:  # as plan_x: bounded by both soles' hull in double support, free in a swing
            free = np.isinf(tg.landing)
            if free.any():
                nxt[free] = saturated_step(S[free], jerk[free], h, w2, feet[free, 0], feet[free, 1], cop_half)
        S = nxt
        if push_on <= t < push_off:
            S[:, :, 0] += f_acc * h * h / 2
            S[:, :, 1] += f_acc * h
    extra = ((piv,) if support else ()) + ((tgt,) if targets else ())
    return (out, *extra) if extra else out


def plan_x(start: TrialStart, t_f: float, params: DecoderParams = DecoderParams()) -> np.ndarray:
    """The decoded horizontal CoM at the trial's samples, as displacement along the push (m):
    :func:`plan_x_many` for one ``t_f``."""
    return plan_x_many(start, [t_f], params)[0]


def plan_z(start: TrialStart, t_f: float, params: DecoderParams = DecoderParams(),
           within: tuple[np.ndarray, float] | None = None) -> np.ndarray | None:
    """The decoded CoM height at the trial's samples (m): the MJMPC to ``z_f`` in the bounds, ``t_f``
    read as ``params.reading`` says (unperturbed, the arrival-time loop is its open-loop plan).
    ``within=(y, budget)``: ``None`` instead where the bounded loop's squared error to the recording
    ``y`` (m, at the trial's samples) passes ``budget`` (m^2) before its end
    (:class:`~.mpc_loop.SquaredErrorBudget`: a least-squares search skips a plan that cannot be its best)."""
    h = params.control_dt
    ratio = sample_ratio(start, params)
    m = (start.n - 1) * ratio + 1
    s0 = np.array(start.s0_z, dtype=float)
    s0[0] = float(np.clip(s0[0], *params.z_bounds))
    z_f = start.z_f if params.z_nominal_m is None else params.z_nominal_m
    traj = _free_plan(s0, z_f, t_f, h, m, params)
    lo, hi = params.z_bounds
    if traj[:, 0].min() < lo - 1e-9 or traj[:, 0].max() > hi + 1e-9:
        give_up = None if within is None else SquaredErrorBudget(within[0], ratio, within[1])
        traj = closed_loop(s0, z_f, t_f, h, (m - 1) * h, mjmpc.Bounds(x=params.z_bounds),
                           horizon="receding" if params.reading == "fixed_horizon" else "shrinking", give_up=give_up)
        if traj is None:
            return None
    return traj[::ratio, 0][:start.n]


def _free_plan(s0: np.ndarray, y_f: float, t_f: float, h: float, m: int, params: DecoderParams) -> np.ndarray:
    """The unbounded closed loop from ``s0`` to rest at ``y_f``, ``m`` states every ``h``: with a fixed
    horizon the receding loop (:func:`~.mpc_loop.receding_trajectory`), with the arrival time the plan
    that ends at ``t_f`` (re-planning it changes nothing without a disturbance; :func:`~.mjmpc.trajectory`)."""
    if params.reading == "fixed_horizon":
        return receding_trajectory(s0, y_f, t_f, h, m)
    return mjmpc.trajectory(s0, y_f, t_f, h, m)


def plan(start: TrialStart, axis: str, t_f: float, params: DecoderParams = DecoderParams(),
         rest: float | None = None) -> np.ndarray:
    """:func:`plan_x` or :func:`plan_z`; with ``params.x_f_source == "oracle"``, the MJMPC from the
    measured state after the push to ``rest`` (the recorded rest, required), ``t_f`` read as
    ``params.reading`` says."""
    if axis not in AXES:
        raise ParameterError(f"axis must be one of {AXES}, got {axis!r}")
    if params.x_f_source == "oracle":
        if rest is None:
            raise ParameterError("x_f_source='oracle' needs rest= the trial's recorded rest position (m)")
        ratio = sample_ratio(start, params)
        if axis == "x":
            s0 = np.array([float((start.c0 - start.origin) @ start.u), float(start.v0 @ start.u),
                           float(start.a0 @ start.u)])
        else:
            s0 = np.array(start.s0_z, dtype=float)
        traj = _free_plan(s0, rest, t_f, params.control_dt, (start.n - 1) * ratio + 1, params)
        return traj[::ratio, 0][:start.n]
    return plan_x(start, t_f, params) if axis == "x" else plan_z(start, t_f, params)


def plan_many(start: TrialStart, axis: str, t_fs, params: DecoderParams = DecoderParams(),
              rest: float | None = None) -> np.ndarray:
    """:func:`plan` for several ``t_f`` (rows of the result, len(t_fs) x n): the horizontal plans from the
    step optimiser at once (:func:`plan_x_many`), the others one by one."""
    t_fs = [float(t) for t in np.atleast_1d(np.asarray(t_fs, dtype=float))]
    if axis == "x" and params.x_f_source == "step_optimiser":
        return plan_x_many(start, t_fs, params)
    return np.stack([plan(start, axis, t_f, params, rest) for t_f in t_fs])


def recorded_rest(trial: Trial, axis: str, params: DecoderParams) -> float | None:
    """The recorded rest (mean of the last 0.2 s) in oracle mode, else ``None``."""
    if params.x_f_source != "oracle":
        return None
    y = trial.y(axis)
    return float(np.mean(y[-max(1, int(round(0.2 / trial.start.dt))):]))


