"""A recorded trial as the decoder may know it (:class:`TrialStart`) and its recording (:class:`Trial`).

From a trial table (:data:`vpush_lib.trials.rollouts.SCHEMA`, 25 Hz rows): the pre-push pose (the
mean over the 0.2 s before the push of the CoM and the soles), the push itself (impulse, direction,
duration: a known input), the recorded CoM during the push, and the CoM state at the first sample
a full period after the push (the *start sample*); then ``x``, the CoM displacement along the push
from the pre-push pose (m), and ``z``, the CoM height (m), over :data:`~.scores.WINDOW_S`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pandas as pd

from ..errors import ParameterError
from ..sim.constants import GRAVITY
from .params import DecoderParams
from .scores import AXES, MIN_DISPLACEMENT_M, WINDOW_S

__all__ = ["TrialStart", "Trial", "trials_from_frame", "start_displacement", "sample_ratio", "push_window",
           "decision_margin", "noise_floor", "FLOOR_MARGIN", "FLOOR_QUANTILE"]


@dataclass
class TrialStart:
    """A trial as the decoder may know it, at the first sample after the push (world frame, m, s).

    ``c0, v0, a0``: horizontal CoM position, velocity, acceleration; ``s0_z``: height state;
    ``u``: unit push direction; ``origin``: pre-push horizontal CoM; ``z_f``: pre-push CoM height;
    ``left, right``: horizontal sole centres; ``offset``: pre-push CoM minus the feet's midpoint;
    ``dt``: sample period; ``n``: samples to predict. The push (known input): ``impulse_ns`` (N s)
    from ``push_time_s`` for ``push_duration_s``; ``t_pre``: the last pre-push sample's time,
    ``feet_pre`` the soles then; ``t_start``: the start sample's time.
    """

    trial_id: int
    c0: np.ndarray
    v0: np.ndarray
    a0: np.ndarray
    s0_z: np.ndarray
    u: np.ndarray
    origin: np.ndarray
    z_f: float
    left: np.ndarray
    right: np.ndarray
    offset: np.ndarray
    dt: float
    n: int
    t_pre: float = 0.0
    push_time_s: float = 0.0
    push_duration_s: float = 0.1
    impulse_ns: float = 0.0
    t_start: float = 0.0
    feet_pre: tuple[np.ndarray, np.ndarray] | None = None
    push_t: np.ndarray | None = None  # the recorded samples from t_pre to before t_start (s)
    push_c: np.ndarray | None = None  # their horizontal CoM (k x 2, m)
    push_v: np.ndarray | None = None  # and velocity (k x 2, m/s)


@dataclass
class Trial:
    """A :class:`TrialStart` and its recording (``x``, ``z``: n samples from the start sample on)."""

    start: TrialStart
    x: np.ndarray
    z: np.ndarray
    cop: np.ndarray | None = None  # the recorded CoP along the push (m from the pre-push CoM): the pivot

    def y(self, axis: str) -> np.ndarray:
        return self.x if axis == "x" else self.z


_FRAME_COLUMNS = ("t", "com_x", "com_y", "com_z", "com_vx", "com_vy", "com_vz", "com_ax", "com_ay", "com_az",
                  "left_foot_x", "left_foot_y", "right_foot_x", "right_foot_y", "cop_x", "cop_y")


def trials_from_frame(df: pd.DataFrame, push_duration_s: float = 0.1, window_s: float = WINDOW_S) -> list[Trial]:
    """The surviving trials of a trial table (:data:`vpush_lib.trials.rollouts.SCHEMA`), from the first
    sample a full period after the push on, ``window_s`` long .
    The table is sorted by trial and time once, and each trial is a slice of its columns."""
    if df.empty:
        return []
    d = df.sort_values(["trial_id", "t"], kind="stable")
    tid = d["trial_id"].to_numpy()
    cuts = np.flatnonzero(tid[1:] != tid[:-1]) + 1
    starts, ends = np.concatenate([[0], cuts]), np.concatenate([cuts, [len(d)]])
    col = {c: d[c].to_numpy(dtype=float) for c in _FRAME_COLUMNS}
    survived = d["survived"].to_numpy()
    push_time, direction, impulse = (d[c].to_numpy(dtype=float) for c in ("push_time_s", "direction_deg", "impulse_ns"))
    out = []
    for a, b in zip(starts, ends):
        if not bool(survived[a]) or b - a < 10:
            continue
        t = col["t"][a:b]
        dt = float(np.median(np.diff(t)))
        t_push = float(push_time[a])
        pre = np.flatnonzero(t <= t_push + 1e-9)
        post = np.flatnonzero((t >= t_push + push_duration_s + dt - 1e-9)
                              & (t <= t_push + push_duration_s + dt + window_s + 1e-9))
        if len(post) < 8 or len(pre) < 1:
            continue
        c = {k: v[a:b] for k, v in col.items()}
        ang = math.radians(float(direction[a]))
        u = np.array([math.cos(ang), math.sin(ang)])
        p0, s = pre[-1], post[0]
        quiet = pre[t[pre] >= t[p0] - 0.2 - 1e-9]  # the last 0.2 s before the push: its mean is the pre-push pose
        origin = np.column_stack([c["com_x"][quiet], c["com_y"][quiet]]).mean(axis=0)
        feet0 = np.column_stack([c[k][quiet] for k in ("left_foot_x", "left_foot_y", "right_foot_x",
                                                        "right_foot_y")]).mean(axis=0)
        mid0 = 0.5 * (feet0[:2] + feet0[2:])
        start = TrialStart(
            trial_id=int(tid[a]), c0=np.array([c["com_x"][s], c["com_y"][s]]),
            v0=np.array([c["com_vx"][s], c["com_vy"][s]]), a0=np.array([c["com_ax"][s], c["com_ay"][s]]),
            s0_z=np.array([c["com_z"][s], c["com_vz"][s], c["com_az"][s]]), u=u, origin=origin,
            z_f=float(c["com_z"][quiet].mean()), left=np.array([c["left_foot_x"][s], c["left_foot_y"][s]]),
            right=np.array([c["right_foot_x"][s], c["right_foot_y"][s]]), offset=origin - mid0, dt=dt, n=len(post),
            t_pre=float(t[p0]), push_time_s=t_push, push_duration_s=push_duration_s, impulse_ns=float(impulse[a]),
            t_start=float(t[s]), feet_pre=(feet0[:2], feet0[2:]))
        during = np.flatnonzero((t >= t[p0] - 1e-9) & (t < t[s] - 1e-9))  # the last pre-push sample on
        start.push_t = t[during].copy()
        start.push_c = np.column_stack([c["com_x"][during], c["com_y"][during]])
        start.push_v = np.column_stack([c["com_vx"][during], c["com_vy"][during]])
        xy = np.column_stack([c["com_x"][post], c["com_y"][post]])
        cop = (np.column_stack([c["cop_x"][post], c["cop_y"][post]]) - origin) @ u
        out.append(Trial(start, (xy - origin) @ u, c["com_z"][post].copy(), cop))
    return out


def start_displacement(start: TrialStart, axis: str, params: DecoderParams = DecoderParams()) -> float:
    """The abscissa of the cross-validated ``t_f`` law (m), from what the model starts from alone:
    the distance the linear inverted pendulum's capture point lies from the pre-push pose along the
    axis, ``|y_0 - y_ref| + |ydot_0| / omega`` (``omega = sqrt(g / z_f)``) at the start sample; for
    ``x`` with ``x_start="push"``, ``J / (m omega)``, from the push alone."""
    omega = math.sqrt(GRAVITY / start.z_f) if start.z_f > 0 else params.step.omega
    if axis == "x" and params.x_start == "push":
        return start.impulse_ns / params.mass_kg / omega  # the push's velocity J / m, as a capture offset
    if axis == "x":
        return abs(float((start.c0 - start.origin) @ start.u)) + abs(float(start.v0 @ start.u)) / omega
    z_ref = start.z_f if params.z_nominal_m is None else params.z_nominal_m
    return abs(float(start.s0_z[0] - z_ref)) + abs(float(start.s0_z[1])) / omega



def sample_ratio(start: TrialStart, params: DecoderParams) -> int:
    """The control periods per sample of the trial (an integer, else ``ParameterError``)."""
    r = start.dt / params.control_dt
    if abs(r - round(r)) > 1e-3 or round(r) < 1:  # float32 time stamps: 1e-6 relative
        raise ParameterError(f"sample period {start.dt} s must be a multiple of DecoderParams.control_dt="
                         f"{params.control_dt} s")
    return int(round(r))



def push_window(start: TrialStart, params: DecoderParams = DecoderParams()) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(t, c, v)``: the recorded horizontal CoM (m) and velocity (m/s) every ``control_dt`` from
    the last pre-push sample to before the start sample. Between two samples the acceleration is
    the known push's, ``J / (m T)`` along ``u`` while it acts (``push_time_s`` for ``push_duration_s``:
    the trial's known input), plus the constant that joins the samples' velocities: the velocity
    piecewise linear, the position its integral. Without the push term, a push that begins between
    two 25 Hz samples would be spread over both, and the DCM ``c + v / omega`` at its onset would be
    off by up to 3 cm on the synthetic closed loop (:func:`dcm_reconstruction_error` measures it). Empty
    when the trial carries no push window (``TrialStart.push_t``)."""
    if start.push_t is None or len(start.push_t) == 0:
        return np.zeros(0), np.zeros((0, 2)), np.zeros((0, 2))
    ts = np.append(start.push_t, start.t_start)
    cs, vs = np.vstack([start.push_c, start.c0]), np.vstack([start.push_v, start.v0])
    h = params.control_dt
    grid = ts[0] + h * np.arange(int(round((ts[-1] - ts[0]) / h)))
    k = np.clip(np.searchsorted(ts, grid + 1e-9) - 1, 0, len(ts) - 2)
    t_on, t_off = start.push_time_s, start.push_time_s + start.push_duration_s
    f = (start.impulse_ns / start.push_duration_s / params.mass_kg if start.push_duration_s > 0 else 0.0) * start.u

    def dv(a, b):  # the push's velocity gain over [a, b] (m/s per unit of f)
        return np.clip(np.minimum(b, t_off) - np.maximum(a, t_on), 0.0, None)

    def dx(a, b):  # its position gain over [a, b] from rest at a: int_a^b (push time in [a, s]) ds
        lo, hi = np.clip(a, t_on, t_off), np.clip(b, t_on, t_off)  # the push's part of [a, b]
        return (hi - lo) * (b - hi) + (hi - lo) ** 2 / 2

    t0, t1 = ts[k], ts[k + 1]
    tau, span = (grid - t0)[:, None], (t1 - t0)[:, None]
    acc = (vs[k + 1] - vs[k] - np.outer(dv(t0, t1), f)) / span  # the rest of the acceleration, constant
    c = cs[k] + vs[k] * tau + acc * tau * tau / 2 + np.outer(dx(t0, grid), f)
    v = vs[k] + acc * tau + np.outer(dv(t0, grid), f)
    return grid, c, v


def decision_margin(start: TrialStart, params: DecoderParams = DecoderParams()) -> float:
    """How near the step optimiser's threshold :func:`push_step` decides (m): the least distance of
    the DCM ``c + v / omega`` from the edge of the shrunk support of the pre-push soles over the
    push window, up to the first sample where it leaves it (``inf`` without a window). Below the
    reconstruction's error (:func:`dcm_reconstruction_error`; :attr:`DecoderParams.decision_resolution_m`)
    the 25 Hz recording does not say at which 50 Hz instant the step began, and a step begun 20 ms
    later lands elsewhere."""
    sp = params.step
    left, right = start.feet_pre
    half = np.array([sp.foot_half_length - sp.margin, sp.foot_half_width - sp.margin])
    lo, hi = np.minimum(left, right) - half, np.maximum(left, right) + half
    best = math.inf
    for _, c, v in zip(*push_window(start, params)):
        xi = c + v / sp.omega
        inside = bool(np.all(xi >= lo) and np.all(xi <= hi))
        d = float(np.min(np.minimum(xi - lo, hi - xi))) if inside else float(np.max(np.maximum(lo - xi, xi - hi)))
        best = min(best, d)
        if not inside:
            break
    return best


#: The noise floor's rule (:func:`noise_floor`): this margin times this quantile of the quiet trials' peak displacement.
FLOOR_MARGIN, FLOOR_QUANTILE = 1.5, 0.95


def noise_floor(df: pd.DataFrame, quiet_ns: float = 5.0, quantile: float = FLOOR_QUANTILE, margin: float = FLOOR_MARGIN,
                base: dict[str, float] | None = None) -> dict[str, float]:
    """Per axis, the peak displacement ``max |y - y_0|`` (m) below which a trial is indistinguishable
    from standing: ``margin`` times the ``quantile`` of it over the surviving trials pushed with at
    most ``quiet_ns`` (N s; same window), never below ``base`` (default :data:`~.scores.MIN_DISPLACEMENT_M`)."""
    base = dict(MIN_DISPLACEMENT_M if base is None else base)
    quiet = trials_from_frame(df[df["trial_id"].isin(df.loc[df["impulse_ns"] <= quiet_ns, "trial_id"].unique())])
    for axis in AXES:
        d = [float(np.max(np.abs(tr.y(axis) - tr.y(axis)[0]))) for tr in quiet]
        if len(d) >= 3:
            base[axis] = max(base[axis], margin * float(np.quantile(d, quantile)))
    return base
