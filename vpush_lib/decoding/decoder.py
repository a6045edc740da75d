"""The decoded controller: the paper's closed-loop MJMPC (eq. 5) on a point mass, with ``x_f`` from
the step optimiser, fitted to recorded trials with ``t_f`` as its only open parameter (Sec. III-B).

What the decoder knows of a trial is its :class:`TrialStart`: the pre-push pose (the mean over the
0.2 s before the push of the CoM and the soles), the push itself (impulse, direction, duration),
the recorded CoM during the push, and the CoM state at the first sample a full period after the
push. From it the model runs as the engineered controller runs (:mod:`vpush_lib.control.controller`),
without the QP:

* the horizontal point mass starts at the measured CoM state after the push (eq. (5)'s initial
  condition; ``x_start="measured"``, the default); the step optimiser has already watched the
  push on the recorded CoM (:func:`push_step`), so a step the controller begins during the push is
  begun by the model too. ``"push"`` starts the point mass at rest on the pre-push pose and gives
  it the push as the acceleration ``J / (duration m)``: exact for a point mass (rung (a)), wrong
  where the ground takes part of the push (a shin or thigh push, or a whole-body QP that resists
  it: the engineered controller's CoM gets about 80 % of ``J / m`` from a pelvis push and little
  from a shin push). ``"end"`` starts at the measured state without the push window, and misses a
  step begun during the push;
* every ``control_dt`` (50 Hz, the controller's ``plan_dt``) the step optimiser
  (:func:`vpush_lib.decoding.step_optimizer.plan_step`) looks at the DCM; in double support it may start a
  step, whose ``x_f`` (the middle of the new double support) holds until the planned touch-down,
  when the swing sole lands at the planned location; otherwise ``x_f`` is the support's centre
  plus the nominal CoM offset;
* the horizontal CoM follows the receding-horizon MJMPC to ``x_f`` within ``t_f`` (x and y alike),
  in closed form as a state feedback ``u = k_f x_f - k . s`` (:func:`vpush_lib.decoding.mjmpc.receding_feedback`);
* the height starts at its measured state after the push and follows the receding MJMPC to ``z_f``
  (``DecoderParams.z_nominal_m``, the nominal CoM height) within ``t_f,z``, inside the controller's
  height bounds (a bounded QP only when the unbounded plan leaves them).

``x`` is the CoM displacement along the push direction from the pre-push position, ``z`` the
height; both are scored from the start sample on, over ``fitting.WINDOW_S``. **In-sample** fits
``t_f`` per trial and axis (a grid, then every ``control_dt`` near the best). **Cross-validated**
predicts ``t_f`` of a held-out trial from Fig. 9's piecewise law fitted on the other folds over
:func:`start_displacement` (the capture offset at the start sample; with ``x_start="push"`` that of
the push alone, ``J / (m omega)``),
and runs the model: nothing is fitted to the held-out trial, and its recording after the start
sample enters only the score (``tests/decoding/test_decoder.py`` scrambles it). The **null** model gives
every held-out trial one constant ``t_f`` per axis (the training folds' median), and each R^2 is
reported beside it. ``x_f_source="oracle"`` plans to the trial's own recorded rest instead; its
held-out column is named for what it is (:func:`table_ii`). Validation: :func:`write_validation`.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np
import pandas as pd
from sklearn.model_selection import KFold

from ..errors import ParameterError
from ..provenance import provenance, write_json
from ..trials.strategies import STRATEGIES, calibrate, label_trials
from . import feasibility as ip
from . import mjmpc, support
from .fitting import AXES, WINDOW_S, TfModel, fit_tf_model, noise_floor, r2
from .step_optimizer import GRAVITY, StepParams, plan_step
from .synthetic import closed_loop_trials

__all__ = ["loss_split", "touchdown_split", "sole_travel", "slip_split", "link_split", "X_STARTS", "X_F_SOURCES", "VALKYRIE_MASS", "DecoderParams", "TrialStart", "Trial", "trials_from_frame", "push_window", "push_step", "decision_margin",
           "dcm_reconstruction_error", "saturated_step",
           "start_displacement", "plan_x", "plan_x_many", "plan_z", "plan", "plan_many", "fit_t_f", "per_trial_fits",
           "cross_validate", "table_ii", "decode_frame", "decode_other_set", "OTHER_SET_LAW", "write_decoding", "feasibility", "tf_models",
           "PAPER_TABLE_II", "RESULT_FILES", "fig10_curves", "write_results", "write_validation", "law_recovery"]


#: Where the horizontal model starts (:class:`DecoderParams`).
X_STARTS = ("push", "end", "measured")
#: Where ``x_f`` comes from: the step optimiser (the paper's model; cross-validated), or the trial's
#: own recorded rest position (``"oracle"``: it reads the held-out trial's future, so its scores are
#: never cross-validated, whatever the t_f law; the old fit of :mod:`vpush_lib.decoding.fitting` did this).
X_F_SOURCES = ("step_optimiser", "oracle")
VALKYRIE_MASS = 135.8995945  # kg, the sum of the URDF's <mass> elements (tests/sim/test_robot.py reads it)


@dataclass(frozen=True)
class DecoderParams:
    """The decoded controller's fixed settings (SI units); ``t_f`` per axis is all that is fitted.

    ``control_dt`` and ``z_bounds`` are the engineered controller's ``ControllerParams.plan_dt``
    and ``z_bounds`` (a test keeps them equal); ``step`` its step optimiser. ``t_f`` is searched on
    a grid ``t_f_grid = (lo, hi, step)`` and refined to ``control_dt`` around the best point.

    ``x_start`` (see :data:`X_STARTS`): ``"measured"`` starts the horizontal model at the measured
    state after the push, the step optimiser having watched the recorded push (:func:`push_step`);
    ``"push"`` runs it from the pre-push rest with the push as a known force ``J / duration`` on
    the point mass of ``mass_kg``; ``"end"`` starts at the measured state after the push with no
    step decided during it (the module docstring says when each is right). ``x_f_source`` (see :data:`X_F_SOURCES`): with ``"oracle"`` both axes plan from the
    measured state after the push to the trial's recorded rest (mean of its last 0.2 s). The height always starts from the measured state after the push, towards
    ``z_nominal_m``: the nominal pose's CoM height (``ValkyriePushEnv.nominal_com_height``; the
    engineered controller's target), or with ``None`` the trial's mean height over the 0.2 s
    before the push (the policy has no height target of its own).

    ``decision_resolution_m``: with ``x_start="measured"``, a trial whose DCM passes the step
    threshold closer than this during the push (:func:`decision_margin`) is *undecidable* in x: the
    25 Hz record cannot say whether, or at which 50 Hz instant, the step optimiser began a step. It
    is left out of the fit and the t_f law like a trial under the noise floor, and counted
    (``below_decision_resolution``). 2 mm is above the largest error of the DCM that
    :func:`push_window` rebuilds between samples of the synthetic closed loop
    (:func:`dcm_reconstruction_error`, in ``controller_decoding.json``; a test keeps it below).
    0 keeps every trial.

    ``cop_half_m`` (m; ``None``: unbounded, the paper's point mass): half length and half width of
    the rectangle around each sole centre that the centre of pressure must stay in. The point mass
    is then an inverted pendulum on its support in double support: at the QP's rate (:data:`QP_DT`)
    its horizontal acceleration is ``omega^2 (x - p)`` with ``p`` the CoP nearest to the plan's
    within the support, the convex hull of both soles' rectangles (what the ground can push; their
    bounding box, used before, holds corners of a diagonal stance that no CoP reaches, where the
    robot rested off its target and the model did not), while the plan's own acceleration carries
    on into the next re-plan (:func:`saturated_step`). During a swing it is left free: the swinging leg and the torso
    change the angular momentum, which a point mass does not have, and bounded by the stance sole
    two of the engineered controller's recoveries from a step ran away in the model (R^2 of -4e4
    and -7e4 on CoM paths the robot held within 0.3 m). The engineered controller's QP
    bounds its CoP so (``WBCParams.half_length``, ``half_width``), and its decoding uses them.
    """

    control_dt: float = 0.02
    z_bounds: tuple[float, float] = (0.85, 1.2)
    step: StepParams = field(default_factory=StepParams)
    t_f_grid: tuple[float, float, float] = (0.12, 2.4, 0.08)
    x_start: str = "measured"
    mass_kg: float = VALKYRIE_MASS
    z_nominal_m: float | None = None
    x_f_source: str = "step_optimiser"
    decision_resolution_m: float = 2e-3
    cop_half_m: tuple[float, float] | None = None

    def __post_init__(self) -> None:
        if self.x_f_source not in X_F_SOURCES:
            raise ParameterError(f"DecoderParams.x_f_source={self.x_f_source!r}: allowed {X_F_SOURCES}")
        if self.x_start not in X_STARTS:
            raise ParameterError(f"DecoderParams.x_start={self.x_start!r}: allowed {X_STARTS}")
        lo, hi, st = self.t_f_grid
        if not (0 < self.control_dt <= 0.1):
            raise ParameterError(f"DecoderParams.control_dt={self.control_dt} s out of range: allowed (0, 0.1] s")
        if not (self.control_dt * 3 <= lo < hi and st > 0):
            raise ParameterError(f"DecoderParams.t_f_grid={self.t_f_grid}: allowed 3 control_dt <= lo < hi, step > 0")
        if not self.z_bounds[0] < self.z_bounds[1]:
            raise ParameterError(f"DecoderParams.z_bounds={self.z_bounds}: lower must be < upper (m)")
        if self.cop_half_m is not None and not all(0.0 < float(c) <= 5.0 for c in self.cop_half_m):
            raise ParameterError(f"DecoderParams.cop_half_m={self.cop_half_m} m: allowed None or two values in (0, 5] m")
        if not (0.0 <= self.decision_resolution_m <= 0.05):
            raise ParameterError(f"DecoderParams.decision_resolution_m={self.decision_resolution_m} m out of range: "
                                 "allowed [0, 0.05] m")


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
    sample a full period after the push on, ``window_s`` long (the window of :func:`fitting.segments`).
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


def _ratio(start: TrialStart, params: DecoderParams) -> int:
    r = start.dt / params.control_dt
    if abs(r - round(r)) > 1e-3 or round(r) < 1:  # float32 time stamps: 1e-6 relative
        raise ValueError(f"sample period {start.dt} s must be a multiple of DecoderParams.control_dt="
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


def dcm_reconstruction_error(n_trials: int = 60, seed: int = 1, noise_m: float = 1e-4,
                             params: DecoderParams = DecoderParams()) -> dict:
    """How well :func:`push_window` rebuilds the DCM between 25 Hz samples: the closed loop of
    :func:`vpush_lib.decoding.synthetic.closed_loop_trials` recorded at ``control_dt`` without
    noise is the truth; every other sample of it, with ``noise_m`` (m) on the positions, is the
    record. Returns ``{"max": , "p99": , "median": , "n": }``: the error (m, largest over x and y)
    of ``c + v / omega`` at the control instants of the push windows, the basis of
    :attr:`DecoderParams.decision_resolution_m`."""
    fine, _ = closed_loop_trials(n_trials, seed=seed, dt=params.control_dt, noise_m=0.0)
    ratio = int(round(0.04 / params.control_dt))
    k = np.rint(fine["t"].to_numpy() / params.control_dt).astype(int)
    coarse = fine[k % ratio == 0].copy()
    rng = np.random.default_rng(seed)
    for col in ("com_x", "com_y", "com_z"):
        coarse[col] = coarse[col] + rng.normal(0.0, noise_m, len(coarse))
    omega = params.step.omega
    errs = []
    by_id = {tid: g.set_index(np.rint(g["t"].to_numpy() / params.control_dt).astype(int))
             for tid, g in fine.groupby("trial_id")}
    for tr in trials_from_frame(coarse):
        g = by_id[tr.start.trial_id]
        for t, c, v in zip(*push_window(tr.start, params)):
            row = g.loc[int(round(t / params.control_dt))]
            true = np.array([row["com_x"], row["com_y"]]) + np.array([row["com_vx"], row["com_vy"]]) / omega
            errs.append(float(np.max(np.abs(c + v / omega - true))))
    e = np.asarray(errs)
    return {"max": float(e.max()), "p99": float(np.percentile(e, 99)), "median": float(np.median(e)), "n": int(e.size)}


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


def plan_x(start: TrialStart, t_f: float, params: DecoderParams = DecoderParams()) -> np.ndarray:
    """The decoded horizontal CoM at the trial's samples, as displacement along the push (m)."""
    h = params.control_dt
    ratio = _ratio(start, params)
    A, B = mjmpc.dynamics(h)
    k, k_f = mjmpc.receding_feedback(t_f, h)
    if params.x_start == "push":
        # from the pre-push rest, the push a known force on the point mass: x'' = a_cmd + F / m
        S = np.column_stack([start.origin, np.zeros(2), np.zeros(2)])
        feet = {"left": start.feet_pre[0].astype(float).copy(), "right": start.feet_pre[1].astype(float).copy()}
        t0 = start.t_pre
        f_acc = start.impulse_ns / start.push_duration_s / params.mass_kg * start.u
    else:
        S = np.column_stack([start.c0, start.v0, start.a0])  # rows x, y; columns position, velocity, acceleration
        pre = start.feet_pre if params.x_start == "measured" else (start.left, start.right)
        feet = {"left": pre[0].astype(float).copy(), "right": pre[1].astype(float).copy()}
        t0 = start.t_start
        f_acc = np.zeros(2)
    lead = int(round((start.t_start - t0) / h))
    push_on, push_off = start.push_time_s - 1e-9, start.push_time_s + start.push_duration_s - 1e-9
    cop_half = None if params.cop_half_m is None else np.asarray(params.cop_half_m, dtype=float)
    w2 = params.step.omega ** 2
    swing = None  # (foot, touch-down time, location)
    x_f = 0.5 * (feet["left"] + feet["right"]) + start.offset
    if params.x_start == "measured":
        swing, x_f = push_step(start, params)
    out = np.empty(start.n)
    last = lead + (start.n - 1) * ratio
    for i in range(last + 1):
        if i >= lead and (i - lead) % ratio == 0:
            out[(i - lead) // ratio] = float((S[:, 0] - start.origin) @ start.u)
        if i == last:
            break
        t = t0 + i * h
        if swing is not None and t >= swing[1] - 1e-9:
            feet[swing[0]] = swing[2]
            swing = None
        if swing is None:
            sp = plan_step(S[:, 0], S[:, 1], feet["left"], feet["right"], params.step)
            if sp.step:
                T = float(np.clip(sp.time_s, params.step.t_min, params.step.t_max))
                swing = (sp.swing_foot, t + T, np.asarray(sp.location, dtype=float))
                x_f = np.asarray(sp.x_f, dtype=float)
            else:
                x_f = 0.5 * (feet["left"] + feet["right"]) + start.offset
        jerk = k_f * x_f - S @ k
        if cop_half is None or swing is not None:
            S = S @ A.T + np.outer(jerk, B)
        else:  # in double support the ground pushes only within the hull of both soles
            S = saturated_step(S, jerk, h, w2, feet["left"], feet["right"], cop_half)
        if push_on <= t < push_off:  # the push's acceleration over this control step
            S[:, 0] += f_acc * h * h / 2
            S[:, 1] += f_acc * h
    return out


def plan_x_many(start: TrialStart, t_fs, params: DecoderParams = DecoderParams(),
                support: bool = False) -> np.ndarray | tuple[np.ndarray, np.ndarray]:
    """:func:`plan_x` for several ``t_f`` at once (rows of the result, m x n): the same closed loop,
    vectorised over the candidates; the step optimiser's QP runs only for a candidate whose DCM
    leaves its support (the test of :func:`vpush_lib.decoding.step_optimizer.inside_support`, vectorised).
    ``support=True`` also returns the model's support centre along the push (m x n: the stance
    sole during a swing, else the middle of both), the inverted pendulum's pivot."""
    t_fs = np.atleast_1d(np.asarray(t_fs, dtype=float))
    m, h = len(t_fs), params.control_dt
    ratio = _ratio(start, params)
    A, B = mjmpc.dynamics(h)
    gains = [mjmpc.receding_feedback(float(t), h) for t in t_fs]
    K = np.stack([g[0] for g in gains])
    KF = np.array([g[1] for g in gains])
    if params.x_start == "push":
        s0 = np.column_stack([start.origin, np.zeros(2), np.zeros(2)])
        left, right = start.feet_pre
        t0 = start.t_pre
        f_acc = start.impulse_ns / start.push_duration_s / params.mass_kg * start.u
    else:
        s0 = np.column_stack([start.c0, start.v0, start.a0])
        left, right = start.feet_pre if params.x_start == "measured" else (start.left, start.right)
        t0 = start.t_start
        f_acc = np.zeros(2)
    S = np.repeat(s0[None].astype(float), m, axis=0)  # (m, axis x/y, state)
    feet = np.repeat(np.array([left, right], dtype=float)[None], m, axis=0)  # (m, left/right, xy)
    landing = np.full(m, np.inf)
    swing_foot = np.zeros(m, dtype=int)
    swing_loc = np.zeros((m, 2))
    sp_ = params.step
    half = np.array([sp_.foot_half_length - sp_.margin, sp_.foot_half_width - sp_.margin])
    x_f = feet.mean(axis=1) + start.offset
    if params.x_start == "measured":
        sw, xf0 = push_step(start, params)
        x_f[:] = xf0
        if sw is not None:
            landing[:], swing_foot[:], swing_loc[:] = sw[1], 0 if sw[0] == "left" else 1, sw[2]
    lead = int(round((start.t_start - t0) / h))
    push_on, push_off = start.push_time_s - 1e-9, start.push_time_s + start.push_duration_s - 1e-9
    out = np.empty((m, start.n))
    piv = np.empty((m, start.n))
    rows = np.arange(m)
    cop_half = None if params.cop_half_m is None else np.asarray(params.cop_half_m, dtype=float)
    w2 = sp_.omega ** 2
    last = lead + (start.n - 1) * ratio
    for i in range(last + 1):
        if i >= lead and (i - lead) % ratio == 0:
            out[:, (i - lead) // ratio] = (S[:, :, 0] - start.origin) @ start.u
            if support:
                centre = np.where(np.isinf(landing)[:, None], feet.mean(axis=1), feet[rows, 1 - swing_foot])
                piv[:, (i - lead) // ratio] = (centre - start.origin) @ start.u
        if i == last:
            break
        t = t0 + i * h
        land = landing <= t + 1e-9
        if land.any():
            idx = np.flatnonzero(land)
            feet[idx, swing_foot[idx]] = swing_loc[idx]
            landing[idx] = np.inf
        free = np.isinf(landing)
        xi = S[:, :, 0] + S[:, :, 1] / sp_.omega
        inside = np.all((xi >= feet.min(axis=1) - half) & (xi <= feet.max(axis=1) + half), axis=1)
        calm = free & inside
        x_f[calm] = feet[calm].mean(axis=1) + start.offset
        for j in np.flatnonzero(free & ~inside):
            sp = plan_step(S[j, :, 0], S[j, :, 1], feet[j, 0], feet[j, 1], sp_)
            if sp.step:
                T = float(np.clip(sp.time_s, sp_.t_min, sp_.t_max))
                landing[j], swing_foot[j] = t + T, 0 if sp.swing_foot == "left" else 1
                swing_loc[j] = sp.location
                x_f[j] = sp.x_f
            else:
                x_f[j] = feet[j].mean(axis=0) + start.offset
        jerk = KF[:, None] * x_f - np.einsum("mas,ms->ma", S, K)
        nxt = S @ A.T + jerk[:, :, None] * B
        if cop_half is not None:  # as plan_x: bounded by both soles' hull in double support, free in a swing
            free = np.isinf(landing)
            if free.any():
                nxt[free] = saturated_step(S[free], jerk[free], h, w2, feet[free, 0], feet[free, 1], cop_half)
        S = nxt
        if push_on <= t < push_off:
            S[:, :, 0] += f_acc * h * h / 2
            S[:, :, 1] += f_acc * h
    return (out, piv) if support else out


def plan_z(start: TrialStart, t_f: float, params: DecoderParams = DecoderParams()) -> np.ndarray:
    """The decoded CoM height at the trial's samples (m): receding MJMPC to ``z_f`` in the bounds."""
    h = params.control_dt
    ratio = _ratio(start, params)
    m = (start.n - 1) * ratio + 1
    s0 = np.array(start.s0_z, dtype=float)
    s0[0] = float(np.clip(s0[0], *params.z_bounds))
    z_f = start.z_f if params.z_nominal_m is None else params.z_nominal_m
    traj = mjmpc.receding_trajectory(s0, z_f, t_f, h, m)
    lo, hi = params.z_bounds
    if traj[:, 0].min() < lo - 1e-9 or traj[:, 0].max() > hi + 1e-9:
        traj = mjmpc.closed_loop(s0, z_f, t_f, h, (m - 1) * h, mjmpc.Bounds(x=params.z_bounds),
                                 horizon="receding")
    return traj[::ratio, 0][:start.n]


def plan(start: TrialStart, axis: str, t_f: float, params: DecoderParams = DecoderParams(),
         rest: float | None = None) -> np.ndarray:
    """:func:`plan_x` or :func:`plan_z`; with ``params.x_f_source == "oracle"``, the receding
    MJMPC from the measured state after the push to ``rest`` (the recorded rest, required)."""
    if axis not in AXES:
        raise ParameterError(f"axis must be one of {AXES}, got {axis!r}")
    if params.x_f_source == "oracle":
        if rest is None:
            raise ParameterError("x_f_source='oracle' needs rest= the trial's recorded rest position (m)")
        ratio = _ratio(start, params)
        if axis == "x":
            s0 = np.array([float((start.c0 - start.origin) @ start.u), float(start.v0 @ start.u),
                           float(start.a0 @ start.u)])
        else:
            s0 = np.array(start.s0_z, dtype=float)
        traj = mjmpc.receding_trajectory(s0, rest, t_f, params.control_dt, (start.n - 1) * ratio + 1)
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


def _rest(trial: "Trial", axis: str, params: DecoderParams) -> float | None:
    """The recorded rest (mean of the last 0.2 s) in oracle mode, else ``None``."""
    if params.x_f_source != "oracle":
        return None
    y = trial.y(axis)
    return float(np.mean(y[-max(1, int(round(0.2 / trial.start.dt))):]))


def fit_t_f(trial: Trial, axis: str, params: DecoderParams = DecoderParams()) -> tuple[float, float]:
    """In-sample least-squares ``t_f`` (s) of one axis: ``(t_f, R^2)``: the grid ``t_f_grid``, then
    every ``control_dt`` within one grid step of its best point, never outside ``[lo, hi]`` (the range
    the cross-validated law is clipped to)."""
    y = trial.y(axis)
    rest = _rest(trial, axis, params)
    lo, hi, st = params.t_f_grid
    h = params.control_dt

    plans: dict[float, tuple[float, np.ndarray | None]] = {}  # t_f: (SSE, plan); each t_f planned once

    def sse(t_fs) -> np.ndarray:
        todo = [float(t) for t in t_fs if float(t) not in plans]
        if axis == "x" and params.x_f_source == "step_optimiser":
            rows = plan_x_many(trial.start, todo, params) if todo else ()
            plans.update((t_f, (float(np.sum((row - y) ** 2)), row)) for t_f, row in zip(todo, rows))
        else:
            for t_f in todo:
                try:
                    row = plan(trial.start, axis, t_f, params, rest)
                    plans[t_f] = (float(np.sum((row - y) ** 2)), row)
                except mjmpc.MJMPCInfeasible:
                    plans[t_f] = (math.inf, None)
        return np.array([plans[float(t)][0] for t in t_fs])

    grid = np.round(np.arange(lo, hi + 1e-9, st) / h) * h
    best = float(grid[int(np.argmin(sse(grid)))])
    fine = np.round(np.arange(max(lo, best - st + h), min(hi, best + st - h) + h / 2, h) / h) * h  # within [lo, hi]
    best = float(fine[int(np.argmin(sse(fine)))]) if len(fine) else best
    row = plans[best][1]
    return best, r2(y, plan(trial.start, axis, best, params, rest) if row is None else row)


def _fit_rows(trials: list[Trial], params: DecoderParams) -> list[dict]:
    """``(trial_id, axis, t_f, r2_in_sample, start_displacement, peak_displacement)`` rows of a chunk."""
    rows = []
    for tr in trials:
        for axis in AXES:
            y = tr.y(axis)
            t_f, score = fit_t_f(tr, axis, params)
            decidable = True
            if axis == "x" and params.x_start == "measured" and params.x_f_source == "step_optimiser":
                decidable = decision_margin(tr.start, params) >= params.decision_resolution_m
            rows.append(dict(trial_id=tr.start.trial_id, axis=axis, t_f=t_f, r2_in_sample=score,
                             start_displacement=start_displacement(tr.start, axis, params),
                             peak_displacement=float(np.max(np.abs(y - y[0]))), decidable=bool(decidable)))
    return rows


def per_trial_fits(trials: list[Trial], df: pd.DataFrame, params: DecoderParams = DecoderParams(),
                   progress: bool = False, n_jobs: int = 1, chunk: int = 50, thresholds=None,
                   floor: dict[str, float] | None = None) -> pd.DataFrame:
    """One row per (trial, axis): in-sample ``t_f`` and R^2, the start displacement (the law's
    abscissa), the peak recorded displacement (Fig. 9's, descriptive), strategy, the noise floor
    flag ``above_floor``, ``decidable`` (:attr:`DecoderParams.decision_resolution_m`) and ``kept``
    (both: the rows that are fitted, cross-validated and enter the t_f law).
    The strategy thresholds and the noise floor are calibrated on ``df``'s unpushed trials unless
    given (``thresholds``: :class:`vpush_lib.trials.strategies.Thresholds`; ``floor``: m per axis);
    both are in the result's ``attrs``.
    ``n_jobs > 1`` fits chunks of ``chunk`` trials on local processes (joblib); -1: all cores."""
    from tqdm.auto import tqdm

    th = calibrate(df) if thresholds is None else thresholds
    labels = label_trials(df, th)
    floor = noise_floor(df) if floor is None else dict(floor)
    chunks = [trials[i:i + chunk] for i in range(0, len(trials), chunk)]
    bar = tqdm(total=len(trials), desc="decode t_f", unit="trial", disable=not progress)
    rows = []
    for ch, part in zip(chunks, _map_chunks(_fit_rows, chunks, params, n_jobs)):
        rows += part
        bar.update(len(ch))
    bar.close()
    out = pd.DataFrame(rows)
    out["strategy"] = [labels.get(int(t), "ankle") for t in out["trial_id"]]
    out["above_floor"] = out["peak_displacement"] >= out["axis"].map(floor)
    out["kept"] = out["above_floor"] & out["decidable"]
    out.attrs["noise_floor_m"] = floor
    out.attrs["thresholds"] = th
    return out


def cross_validate(trials: list[Trial], fits: pd.DataFrame, k: int = 5, seed: int = 0,
                   params: DecoderParams = DecoderParams(),
                   n_jobs: int = 1) -> tuple[pd.DataFrame, dict[str, list[TfModel]]]:
    """k-fold CV over trials above the noise floor. Per held-out (trial, axis): ``t_f_cv`` from the
    piecewise law fitted on the other folds' kept rows (``fits["kept"]``) over
    :func:`start_displacement` and its ``r2_cv``; ``t_f_null`` (the other folds' median ``t_f``) and
    ``r2_null``; ``decidable``: undecidable held-out rows are scored too, for the total that
    includes them, but never train a law. Returns the rows and each fold's law. ``n_jobs``: processes
    that score the held-out trials (:func:`per_trial_fits`'s)."""
    if k < 2:
        raise ParameterError(f"k must be >= 2 folds, got {k}")
    scored = fits[fits["above_floor"]]  # held out and scored; only kept rows train
    by_id = {tr.start.trial_id: tr for tr in trials}
    ids = np.array(sorted(scored["trial_id"].unique()))
    if len(ids) < k:
        raise ValueError(f"k={k} folds need at least {k} trials above the noise floor, got {len(ids)}")
    tasks, laws = [], {a: [] for a in AXES}
    for fold, (tr_idx, te_idx) in enumerate(KFold(k, shuffle=True, random_state=seed).split(ids)):
        train_ids, test_ids = set(ids[tr_idx]), set(ids[te_idx])
        for axis in AXES:
            f_ax = scored[scored["axis"] == axis]
            train = f_ax[f_ax["trial_id"].isin(train_ids) & f_ax["kept"]]
            if len(train) < 3:
                continue
            law = fit_tf_model(train["start_displacement"].to_numpy(), train["t_f"].to_numpy(), "piecewise")
            law.t_range = (params.t_f_grid[0], params.t_f_grid[1])
            laws[axis].append(law)
            t_null = float(np.median(train["t_f"]))
            tasks += [({"fold": fold}, by_id[int(row["trial_id"])], axis, row, law, t_null)
                      for row in f_ax[f_ax["trial_id"].isin(test_ids)].to_dict("records")]
    return pd.DataFrame(_held_out_rows(tasks, params, n_jobs)), laws


_HELD_OUT_COLUMNS = ("trial_id", "axis", "strategy", "decidable", "t_f_cv", "r2_cv", "t_f_null", "r2_null", "r2_in_sample")


def _held_out_row(tr: Trial, axis: str, row, law: TfModel, t_null: float, params: DecoderParams) -> dict:
    """A held-out trial's scores: ``t_f_cv`` from ``law`` at its start displacement (rounded to
    ``control_dt``) and its ``r2_cv``, the constant ``t_null`` and its ``r2_null``, beside its
    in-sample R^2 (``row``: its :func:`per_trial_fits` row). Neither ``law`` nor ``t_null`` may come
    from this trial."""
    t_cv = round(float(law.predict(start_displacement(tr.start, axis, params))) / params.control_dt) * params.control_dt
    y = tr.y(axis)
    y_cv, y_null = plan_many(tr.start, axis, [t_cv, t_null], params, _rest(tr, axis, params))
    return dict(trial_id=tr.start.trial_id, axis=axis, strategy=row["strategy"], decidable=bool(row["decidable"]),
                t_f_cv=t_cv, r2_cv=r2(y, y_cv), t_f_null=t_null, r2_null=r2(y, y_null),
                r2_in_sample=float(row["r2_in_sample"]))


def _held_out_rows(tasks: list[tuple], params: DecoderParams, n_jobs: int = 1) -> list[dict]:
    """:func:`_held_out_row` of each ``(extra, trial, axis, row, law, t_null)`` task, ``extra`` (a dict)
    prepended to its row, in order; ``n_jobs > 1`` (-1: all cores) scores them in about four chunks per
    local process (joblib)."""
    if n_jobs == 1 or len(tasks) < 40:
        return _score_held_out(tasks, params)
    from joblib import effective_n_jobs

    size = max(20, math.ceil(len(tasks) / (4 * effective_n_jobs(n_jobs))))
    parts = [tasks[i:i + size] for i in range(0, len(tasks), size)]
    return [r for rows in _map_chunks(_score_held_out, parts, params, n_jobs) for r in rows]


def _map_chunks(fn, chunks: list, params: DecoderParams, n_jobs: int):
    """``fn(chunk, params)`` of each chunk, in order, as they finish: here (``n_jobs == 1``) or on local
    processes (joblib, loky; -1: all cores)."""
    if n_jobs == 1:
        return (fn(ch, params) for ch in chunks)
    from joblib import Parallel, delayed

    return Parallel(n_jobs=n_jobs, return_as="generator", backend="loky")(delayed(fn)(ch, params) for ch in chunks)


def _score_held_out(tasks: list[tuple], params: DecoderParams) -> list[dict]:
    return [dict(**extra, **_held_out_row(tr, axis, row, law, t_null, params))
            for extra, tr, axis, row, law, t_null in tasks]


#: The held-out column of a decoding of another set's trials (:func:`decode_other_set`): ``t_f`` from
#: the law fitted on all of the other set, nothing fitted to these trials, and no k-fold.
OTHER_SET_LAW = "other_set_law"


def table_ii(cv: pd.DataFrame, fits: pd.DataFrame, params: DecoderParams = DecoderParams(),
             held_out: str | None = None) -> dict:
    """Table II: per axis and strategy (and total), mean, std, median and n of the in-sample, the
    cross-validated and the null R^2 over the decidable rows of ``cv``; per axis the trials the
    noise floor left out, those above it left out as undecidable (``below_decision_resolution``),
    the kept fits whose in-sample ``t_f`` is the search's upper end ``t_f_grid[1]``
    (``in_sample_at_t_f_max``: censored, their least squares lie there or beyond), and
    ``total_with_undecidable``: the total with them scored too. With
    ``x_f_source="oracle"`` the held-out column is named ``held_out_t_f_oracle_x_f``: its t_f is
    predicted, its x_f is the held-out trial's own rest, so it is not cross-validated. ``held_out``
    names that column otherwise (:data:`OTHER_SET_LAW`)."""
    out = {}
    if held_out is None:
        held_out = "cross_validated" if params.x_f_source == "step_optimiser" else "held_out_t_f_oracle_x_f"
    for axis in AXES:
        c_all = cv[cv["axis"] == axis]
        c = c_all[c_all["decidable"]] if "decidable" in c_all else c_all
        row = {}
        for s in (*STRATEGIES, "total", "total_with_undecidable"):
            sel = c_all if s == "total_with_undecidable" else c if s == "total" else c[c["strategy"] == s]
            row[s] = {"n": int(len(sel))}
            for col, name in (("r2_in_sample", "in_sample"), ("r2_cv", held_out), ("r2_null", "null_constant_t_f")):
                v = sel[col]
                row[s][name] = {"mean": float(v.mean()) if len(v) else None,
                                "std": float(v.std(ddof=0)) if len(v) else None,
                                "median": float(v.median()) if len(v) else None}  # R^2 has no floor: a few
                # trials far below zero move the mean, not the median
        f_ax = fits[fits["axis"] == axis]
        row["below_noise_floor"] = int((~f_ax["above_floor"]).sum())
        row["below_decision_resolution"] = int((f_ax["above_floor"] & ~f_ax["decidable"]).sum())
        # kept fits whose least squares lie at or beyond the search's end: their t_f is censored
        at_max = f_ax["t_f"] >= params.t_f_grid[1] - params.control_dt / 2
        row["in_sample_at_t_f_max"] = int((f_ax["kept"] & at_max).sum())
        out[axis] = row
    return out


def decode_frame(df: pd.DataFrame, k: int = 5, seed: int = 0, params: DecoderParams = DecoderParams(),
                 progress: bool = False, n_jobs: int = 1) -> dict:
    """The whole decoding of a trial table: fits, CV rows, the per-fold laws, Table II and the law
    fitted on all trials (Fig. 9)."""
    trials = trials_from_frame(df)
    if not trials:
        raise ValueError("no surviving trial long enough to decode")
    fits = per_trial_fits(trials, df, params, progress, n_jobs=n_jobs)
    cv_all, laws = cross_validate(trials, fits, k, seed, params, n_jobs)
    cv = cv_all[cv_all["decidable"]].reset_index(drop=True) if len(cv_all) else cv_all
    kept = fits[fits["kept"]]
    law = {a: fit_tf_model(kept.loc[kept.axis == a, "start_displacement"].to_numpy(),
                           kept.loc[kept.axis == a, "t_f"].to_numpy()) if (kept.axis == a).sum() >= 3 else None
           for a in AXES}
    return {"trials": trials, "fits": fits, "cv": cv, "fold_laws": laws, "law": law, "params": params,
            "table": table_ii(cv_all, fits, params), "held_out": "cross_validated",
            "noise_floor_m": fits.attrs.get("noise_floor_m", {}), "thresholds": fits.attrs.get("thresholds")}


def decode_other_set(res: dict, df: pd.DataFrame, n_jobs: int = 1) -> dict:
    """The trials of ``df``, a set apart from the one :func:`decode_frame` decoded into ``res``,
    decoded with what ``res`` learnt and nothing else: its parameters, strategy thresholds and
    noise floor, ``t_f`` from its law fitted on all its kept trials (``res["law"]``, Fig. 9), and
    for the null its median in-sample ``t_f`` per axis. Nothing is fitted to ``df``'s trials; their
    in-sample fits are reported beside, as in Table II. For a set of pushes the law was not fitted
    on (e.g. off the CoM, :func:`vpush_lib.trials.rollouts.trial_pushes` with ``pelvis_fraction`` 0):
    whether the decoded controller holds there. The held-out column is :data:`OTHER_SET_LAW` (a
    law from another set, not a k-fold). Returns ``{"trials", "fits", "cv", "table", "held_out"}``."""
    params = res["params"]
    trials = trials_from_frame(df)
    if not trials:
        raise ValueError("no surviving trial long enough to decode")
    fits = per_trial_fits(trials, df, params, n_jobs=n_jobs, thresholds=res.get("thresholds"),
                          floor=res["noise_floor_m"] or None)
    by_id = {tr.start.trial_id: tr for tr in trials}
    kept = res["fits"][res["fits"]["kept"]]
    tasks = []
    for axis in AXES:
        if res["law"][axis] is None:
            continue
        law = dataclasses.replace(res["law"][axis], t_range=(params.t_f_grid[0], params.t_f_grid[1]))  # as each fold's
        t_null = float(np.median(kept.loc[kept["axis"] == axis, "t_f"]))
        f_ax = fits[(fits["axis"] == axis) & fits["above_floor"]]
        tasks += [({}, by_id[int(row["trial_id"])], axis, row, law, t_null) for row in f_ax.to_dict("records")]
    rows = _held_out_rows(tasks, params, n_jobs)
    # no row: no axis had a law or a trial to score; the dtype keeps an empty mask a mask
    cv_all = pd.DataFrame(rows, columns=list(_HELD_OUT_COLUMNS)).astype({"decidable": bool})
    cv = cv_all[cv_all["decidable"]].reset_index(drop=True)
    return {"trials": trials, "fits": fits, "cv": cv, "held_out": OTHER_SET_LAW,
            "table": table_ii(cv_all, fits, params, held_out=OTHER_SET_LAW)}


def write_decoding(res: dict, path, source: str, k: int = 5, seed: int = 0,
                   params: DecoderParams = DecoderParams(), **extra) -> dict:
    """Write a :func:`decode_frame` result as JSON with provenance: Table II (in-sample,
    cross-validated and null R^2 per strategy), the ``t_f`` law on all trials per axis, the noise
    floor and ``source`` (what was decoded). Returns the written record."""
    from dataclasses import asdict


    laws = {a: None if m is None else {"kind": m.kind, "coef": [float(c) for c in m.coef], "knot": float(m.knot),
                                       "abscissa": "start_displacement_m"} for a, m in res["law"].items()}
    rec = provenance({"k": k, "decoder": asdict(params)}, seed=seed, source=source, table=res["table"],
                     t_f_law=laws, noise_floor_m=res["noise_floor_m"], n_trials_decoded=len(res["trials"]),
                     **extra)
    write_json(path, rec)
    return rec


def feasibility(res: dict, params: DecoderParams = DecoderParams(), f_max: float | None = None,
                tau_max: float | None = None) -> dict:
    """Inverted-pendulum feasibility (Fig. 10, :mod:`vpush_lib.decoding.feasibility`) of every held-out
    trial of a :func:`decode_frame` result: the decoded plan with its cross-validated ``t_f``
    (``"mjmpc"``; pivot: the model's support centre) and the recording (``"policy"``; pivot: the
    recorded CoP; accelerations by second differences of the 25 Hz positions). Per strategy and in
    total: peak kick force (N), lowest kick force (N; below 0 the leg would pull), peak |pivot
    torque| (N m), and the share of trials with ``0 <= F <= f_max`` and ``|tau| <= tau_max``."""

    f_max = ip.F_MAX if f_max is None else f_max
    tau_max = ip.TAU_MAX if tau_max is None else tau_max
    cv = res["cv"]
    if cv.empty:  # no trial held out (too few above the noise floor)
        return {"limits": {"f_max_n": f_max, "tau_max_nm": tau_max}, "n_trials": 0, "mjmpc": {}, "policy": {}}
    t_cv = {(int(r.trial_id), r.axis): float(r.t_f_cv) for r in cv.itertuples()}
    strat = {int(r.trial_id): r.strategy for r in cv.itertuples()}
    rows = []
    for tr in res["trials"]:
        tid = tr.start.trial_id
        if (tid, "x") not in t_cv or (tid, "z") not in t_cv:
            continue
        dt = tr.start.dt
        if params.x_f_source == "step_optimiser":
            (x,), (piv,) = plan_x_many(tr.start, [t_cv[(tid, "x")]], params, support=True)
        else:
            x, piv = plan(tr.start, "x", t_cv[(tid, "x")], params, _rest(tr, "x", params)), np.zeros(tr.start.n)
        z = plan(tr.start, "z", t_cv[(tid, "z")], params, _rest(tr, "z", params))
        for source, (xs, zs, pv) in (("mjmpc", (x, z, piv)),
                                     ("policy", (tr.x, tr.z, tr.cop if tr.cop is not None else np.zeros_like(tr.x)))):
            ax = np.gradient(np.gradient(xs, dt), dt)
            az = np.gradient(np.gradient(zs, dt), dt)
            w = ip.required_wrench(xs, zs, ax, az, pivot_x=np.nan_to_num(pv), mass=params.mass_kg)
            rows.append(dict(trial_id=tid, source=source, strategy=strat[tid], peak_force=float(w.force.max()),
                             min_force=float(w.force.min()), peak_torque=float(np.abs(w.torque).max()),
                             feasible=w.feasible(f_max, tau_max)))
    df = pd.DataFrame(rows, columns=["trial_id", "source", "strategy", "peak_force", "min_force", "peak_torque",
                                     "feasible"])
    out = {"limits": {"f_max_n": f_max, "tau_max_nm": tau_max}, "n_trials": int(df["trial_id"].nunique())}
    for source in ("mjmpc", "policy"):
        d = df[df["source"] == source]
        out[source] = {}
        for s in (*STRATEGIES, "total"):
            sel = d if s == "total" else d[d["strategy"] == s]
            out[source][s] = {"n": int(len(sel))} if len(sel) == 0 else {
                "n": int(len(sel)), "peak_force_n": float(sel["peak_force"].max()),
                "min_force_n": float(sel["min_force"].min()), "peak_torque_nm": float(sel["peak_torque"].max()),
                "share_feasible": float(sel["feasible"].mean())}
    return out


def fig10_curves(res: dict, params: DecoderParams = DecoderParams()) -> dict:
    """Fig. 10's curves: per strategy, the held-out trial whose cross-validated x R^2 is the
    strategy's median, as the policy recorded it and as the decoded MJMPC runs it with its
    cross-validated ``t_f`` (nothing fitted to the trial): x (m, along the push, from the pre-push
    pose) and z (m) with their velocities (m/s, central differences at the sample rate), and the
    inverted pendulum's required kick force (N) and pivot torque (N m) (:func:`feasibility`'s
    pivots). Returns ``{"strategies": {s: {"trial_id", "impulse_ns", "direction_deg", "t_f_cv_s":
    {"x", "z"}, "r2_cv": {"x", "z"}, "t": [...], "policy": {...}, "mjmpc": {...}}}}`` with the
    series ``x, xdot, force, z, zdot, torque`` (lists) under each source; ``t`` is s after the
    start sample."""
    cv = res["cv"]
    out: dict = {"strategies": {}}
    if cv.empty:
        return out
    by_id = {t.start.trial_id: t for t in res["trials"]}
    wide = cv.pivot_table(index="trial_id", columns="axis", values=["t_f_cv", "r2_cv"], aggfunc="first")
    if not all((c, a) in wide.columns for c in ("t_f_cv", "r2_cv") for a in AXES):
        return out  # no trial held out on both axes (one axis below the noise floor throughout)
    wide = wide.dropna()
    strat = cv.drop_duplicates("trial_id").set_index("trial_id")["strategy"]
    for s in STRATEGIES:
        ids = [i for i in wide.index if strat.get(i) == s]
        if not ids:
            continue
        r2x = wide.loc[ids, ("r2_cv", "x")].sort_values()
        tid = int(r2x.index[(len(r2x) - 1) // 2])
        tr = by_id[tid]
        dt = tr.start.dt
        t_x, t_z = float(wide.loc[tid, ("t_f_cv", "x")]), float(wide.loc[tid, ("t_f_cv", "z")])
        if params.x_f_source == "step_optimiser":
            (x,), (piv,) = plan_x_many(tr.start, [t_x], params, support=True)
        else:
            x, piv = plan(tr.start, "x", t_x, params, _rest(tr, "x", params)), np.zeros(tr.start.n)
        z = plan(tr.start, "z", t_z, params, _rest(tr, "z", params))
        series = {}
        for source, (xs, zs, pv) in (("mjmpc", (x, z, piv)),
                                     ("policy", (tr.x, tr.z, tr.cop if tr.cop is not None else np.zeros_like(tr.x)))):
            vx, vz = np.gradient(xs, dt), np.gradient(zs, dt)
            w = ip.required_wrench(xs, zs, np.gradient(vx, dt), np.gradient(vz, dt), pivot_x=np.nan_to_num(pv),
                                   mass=params.mass_kg)
            series[source] = {"x": list(map(float, xs)), "xdot": list(map(float, vx)), "force": list(map(float, w.force)),
                              "z": list(map(float, zs)), "zdot": list(map(float, vz)),
                              "torque": list(map(float, w.torque))}
        g = res["fits"]
        trial_row = g[g["trial_id"] == tid].iloc[0]
        out["strategies"][s] = {"trial_id": tid, "impulse_ns": float(tr.start.impulse_ns),
                                "direction_deg": float(np.degrees(np.arctan2(tr.start.u[1], tr.start.u[0]))) % 360.0,
                                "t_f_cv_s": {"x": t_x, "z": t_z},
                                "r2_cv": {"x": float(wide.loc[tid, ("r2_cv", "x")]),
                                          "z": float(wide.loc[tid, ("r2_cv", "z")])},
                                "strategy": str(trial_row["strategy"]),
                                "t": [float(i * dt) for i in range(tr.start.n)], **series}
    return out


def tf_models(res: dict, k: int = 5, seed: int = 0) -> dict:
    """Fig. 9's two laws of ``t_f``, piecewise-linear and quadratic, per axis: fitted on all trials
    above the noise floor over the start displacement (the abscissa the cross-validation uses) and
    over the peak recorded displacement (the paper's Fig. 9, descriptive: it reads each trial's
    future), with coefficients and the k-fold cross-validated RMSE of ``t_f`` (s); ``points``: per
    axis the per-trial ``t_f`` (s) with both abscissae (m), strategy and ``above_floor`` (Fig. 9's
    scatter)."""
    allfits = res["fits"]
    fits = allfits[allfits["kept"]]
    out: dict = {"points": {a: {c: [v.item() if hasattr(v, "item") else v for v in allfits.loc[allfits["axis"] == a, c]]
                                for c in ("trial_id", "t_f", "start_displacement", "peak_displacement", "strategy",
                                          "above_floor")} for a in AXES}}
    for axis in AXES:
        f = fits[fits["axis"] == axis]
        out[axis] = {}
        for abscissa in ("start_displacement", "peak_displacement"):
            d, t = f[abscissa].to_numpy(), f["t_f"].to_numpy()
            out[axis][abscissa] = {}
            for kind in ("piecewise", "quadratic"):
                if len(d) < max(3, k) or len(d) - int(np.ceil(len(d) / k)) < 3:  # every training fold >= 3
                    out[axis][abscissa][kind] = None
                    continue
                m = fit_tf_model(d, t, kind)
                err = []
                for tr_idx, te_idx in KFold(k, shuffle=True, random_state=seed).split(d):
                    mk = fit_tf_model(d[tr_idx], t[tr_idx], kind)
                    err += list(mk.predict(d[te_idx]) - t[te_idx])
                out[axis][abscissa][kind] = {"coef": [float(c) for c in m.coef], "knot": float(m.knot),
                                             "cv_rmse_s": float(np.sqrt(np.mean(np.square(err)))),
                                             "null_rmse_s": float(np.std(t)), "n": int(len(d))}
    return out


#: The paper's Table II (R^2 per strategy and total), for the side-by-side tables.
PAPER_TABLE_II = {"x": {"ankle": 0.97, "hip": 0.94, "toe": 0.93, "step": 0.96, "total": 0.95},
                  "z": {"ankle": 0.90, "hip": 0.91, "toe": 0.96, "step": 0.88, "total": 0.91}}
#: The files :func:`write_results` writes (the same in ``data/results/`` and in a ``vpush decode`` folder).
RESULT_FILES = ("table_ii.json", "tf_models.json", "feasibility.json", "fig10.json")


def write_results(df: pd.DataFrame, out_dir, source: dict, k: int = 5, seed: int = 0, n_jobs: int = 1,
                  z_nominal_m: float | None = None, progress: bool = False, off_com_df: pd.DataFrame | None = None,
                  off_com_source: str = "") -> dict:
    """Decode ``df`` with the paper's model (cross-validated) and with the oracle ``x_f`` (named so),
    and write :data:`RESULT_FILES` into ``out_dir`` with provenance: Table II (in-sample,
    cross-validated, null and the paper's, per strategy, with the noise floor's drops, and the label
    thresholds of :func:`calibrate` with the label count over all trials), Fig. 9's
    ``t_f`` laws (:func:`tf_models`) and the inverted pendulum's feasibility (:func:`feasibility`)
    of the paper's model. With ``off_com_df`` (trials pushed off the CoM: torso, thighs, shins),
    Table II's ``paper_model_off_com``: those decoded with the paper model's law and nothing fitted
    to them (:func:`decode_other_set`), with :func:`link_split`. Returns ``{"paper_model": result,
    "oracle_x_f": result}`` (and ``"paper_model_off_com"``)."""
    from dataclasses import asdict
    from pathlib import Path

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    variants = {"paper_model": DecoderParams(z_nominal_m=z_nominal_m),
                "oracle_x_f": DecoderParams(x_f_source="oracle")}
    results, errors = {}, {}
    for name, P in variants.items():
        try:
            results[name] = decode_frame(df, k=k, seed=seed, params=P, progress=progress, n_jobs=n_jobs)
        except ValueError as exc:  # too few trials to fit or fold: said in the files, not hidden
            results[name], errors[name] = None, str(exc)
    meta = {"k": k, "decoders": {n: asdict(P) for n, P in variants.items()}}
    first = next((r for r in results.values() if r is not None), None)
    th = calibrate(df)
    labels = {"thresholds": asdict(th), "trials": {s: int(n) for s, n in label_trials(df, th).value_counts().items()}}
    pm = results["paper_model"]
    off_com = {}
    if off_com_df is not None and pm is not None:
        res_o = results["paper_model_off_com"] = decode_other_set(pm, off_com_df, n_jobs=n_jobs)
        off_com = {"paper_model_off_com": {
            "source": off_com_source, "n_trials": int(off_com_df["trial_id"].nunique()),
            "n_survived_decoded": len(res_o["trials"]), "table": res_o["table"],
            "link_split": link_split(res_o, off_com_df)}}
    write_json(out / "table_ii.json", provenance(
        meta, seed=seed, **source, paper=PAPER_TABLE_II, n_trials=int(df["trial_id"].nunique()), strategy_labels=labels,
        n_survived_decoded=0 if first is None else len(first["trials"]),
        noise_floor_m=None if first is None else first["noise_floor_m"], errors=errors,
        **{name: None if res is None else res["table"] for name, res in results.items() if name in variants},
        **off_com))
    write_json(out / "tf_models.json", provenance(meta, seed=seed, **source, errors=errors, **{
        name: None if res is None else tf_models(res, k, seed) for name, res in results.items() if name in variants}))
    write_json(out / "feasibility.json", provenance(meta, seed=seed, **source, errors=errors,
                                                    paper_model=None if pm is None else
                                                    feasibility(pm, variants["paper_model"])))
    write_json(out / "fig10.json", provenance(meta, seed=seed, **source, errors=errors,
                                              paper_model=None if pm is None else
                                              fig10_curves(pm, variants["paper_model"])))
    return results


def loss_split(res: dict, df: pd.DataFrame, params: DecoderParams, t_f_s: float,
               sole_half_m: tuple[float, float], tol_m: float = 0.005) -> dict:
    """Where a decoding of the engineered controller loses R^2: the trials of ``res``
    (:func:`decode_frame` of ``df``) split by whether the CoP reached the QP's sole rectangles
    (``sole_half_m``, m; :func:`vpush_lib.decoding.gait.cop_at_bound` within ``tol_m``) after the push.
    Where it never does, the QP can realise the MJMPC's plan and the decoder should recover the
    controller's own ``t_f_s``; where it does, the robot follows what its feet allow, not the plan.

    Per group (``"cop_off_bound"``, ``"cop_at_bound"``) and axis: ``n``, the median and mean R^2
    of the decoded model at ``t_f_s`` (nothing fitted), the median in-sample R^2 and ``t_f`` (s);
    also the share of trials at the bound per strategy, and ``x_by_strategy_and_push_sign``: per
    strategy and push sign along x (``forward``: a force along +x), ``n``, the median R^2 at
    ``t_f_s`` and the median of the model's peak displacement less the recorded one (m)."""
    from .gait import cop_at_bound

    sat = cop_at_bound(df, *sole_half_m, tol_m=tol_m).set_index("trial_id")["cop_at_bound_share"]
    fits = res["fits"][res["fits"]["kept"]]
    by_id = {t.start.trial_id: t for t in res["trials"]}
    out: dict = {"tol_m": tol_m, "sole_half_m": list(sole_half_m), "controller_t_f_s": t_f_s, "groups": {}}
    planned: dict = {}  # (trial, axis) -> the decoded plan at t_f_s, made once

    def at_t_f(i, axis):
        if (i, axis) not in planned:
            planned[i, axis] = plan(by_id[i].start, axis, t_f_s, params)
        return planned[i, axis]

    for name, at in (("cop_off_bound", False), ("cop_at_bound", True)):
        g = {}
        for axis in AXES:
            f = fits[(fits["axis"] == axis) & fits["trial_id"].isin(sat.index)]
            f = f[(sat.loc[f["trial_id"]].to_numpy() > 0) == at]
            r_true = [r2(by_id[i].y(axis), at_t_f(i, axis)) for i in f["trial_id"]]
            g[axis] = {"n": int(len(f)),
                       "r2_at_controller_t_f": {"median": float(np.median(r_true)) if r_true else None,
                                                "mean": float(np.mean(r_true)) if r_true else None},
                       "r2_in_sample_median": float(f["r2_in_sample"].median()) if len(f) else None,
                       "t_f_in_sample_median_s": float(f["t_f"].median()) if len(f) else None}
        out["groups"][name] = g
    fx = fits[(fits["axis"] == "x") & fits["trial_id"].isin(sat.index)]
    out["share_at_bound_by_strategy"] = {s: float((sat.loc[grp["trial_id"]] > 0).mean())
                                         for s, grp in fx.groupby("strategy")}
    # x at the controller's t_f by strategy and by the push's sign along x (forward: a force along +x),
    # with the model's peak displacement less the recorded one (m): where the model over- or undershoots
    fx = fits[fits["axis"] == "x"]
    by = {}
    for (strategy, fwd), grp in fx.groupby([fx["strategy"], fx["trial_id"].map(lambda i: bool(by_id[i].start.u[0] > 0))]):
        r_true, over = [], []
        for i in grp["trial_id"]:
            tr, y_hat = by_id[i], at_t_f(i, "x")
            r_true.append(r2(tr.x, y_hat))
            over.append(float(np.max(y_hat) - np.max(tr.x)))
        by.setdefault(str(strategy), {})["forward" if fwd else "backward"] = {
            "n": len(r_true), "r2_at_controller_t_f_median": float(np.median(r_true)),
            "peak_model_minus_recorded_m_median": float(np.median(over))}
    out["x_by_strategy_and_push_sign"] = by
    return out


def touchdown_split(res: dict, df: pd.DataFrame, params: DecoderParams, t_f_s: float, axis: str = "z") -> dict:
    """Where a decoding of the engineered controller loses R^2 in ``axis`` around a step's touchdown:
    over the kept trials whose window holds a touchdown (a sole's contact flag rising, from the
    trial table), the decoded model at the controller's own ``t_f_s`` (nothing fitted) scored over
    the samples before the first touchdown and over the whole window, the share of its squared
    error that falls from the first touchdown on, and the jump of the recorded CoM velocity along
    ``axis`` across it (m/s: the sample after less the sample before; a point mass has no such
    jump). Medians, and ``n``."""
    fits = res["fits"]
    kept = fits[(fits["axis"] == axis) & fits["kept"]]
    by_id = {t.start.trial_id: t for t in res["trials"]}
    col = "com_vz" if axis == "z" else None
    tables = {int(i): g.sort_values("t") for i, g in df[df["trial_id"].isin(kept["trial_id"])].groupby("trial_id")}
    before, whole, share, jump = [], [], [], []
    for i in kept["trial_id"]:
        tr = by_id[int(i)]
        st = tr.start
        g = tables[int(i)]
        t = g["t"].to_numpy()
        rows = np.clip(np.searchsorted(t, st.t_start + st.dt * np.arange(st.n) - 1e-6), 0, len(t) - 1)
        contact = g[["contact_left", "contact_right"]].to_numpy()[rows] > 0.5
        rising = np.flatnonzero(np.any(contact[1:] & ~contact[:-1], axis=1)) + 1
        if len(rising) == 0:
            continue
        k = int(rising[0])
        y, y_hat = tr.y(axis), plan(st, axis, t_f_s, params)
        err = (y - y_hat) ** 2
        whole.append(r2(y, y_hat))
        share.append(float(err[k:].sum() / max(err.sum(), 1e-30)))
        if k >= 5:
            before.append(r2(y[:k], y_hat[:k]))
        if col is not None and 1 <= k < len(rows) - 1:
            v = g[col].to_numpy()[rows]
            jump.append(float(v[k] - v[k - 1]))
    med = lambda v: float(np.median(v)) if v else None  # noqa: E731
    return {"axis": axis, "controller_t_f_s": t_f_s, "n": len(whole), "n_before_scored": len(before),
            "r2_before_first_touchdown_median": med(before), "r2_whole_window_median": med(whole),
            "error_share_from_first_touchdown_median": med(share),
            "velocity_jump_at_touchdown_mps_median": med(jump)}


def _total_rows(cv: pd.DataFrame, axis: str) -> pd.DataFrame:
    """The rows of ``cv`` that the table's total scores along ``axis``: the decidable ones."""
    c = cv[cv["axis"] == axis]
    return c[c["decidable"]] if "decidable" in c else c


def sole_travel(df: pd.DataFrame, ground_m: float = 0.002) -> dict[int, float]:
    """Per trial of a trial table, the largest horizontal travel (m) of a sole while it stands: summed
    over consecutive samples that both find it in contact and less than ``ground_m`` above the
    ground, the larger of the two feet. A sole that stands still travels nothing; one that slides
    on the ground travels as far as it slides."""
    travel = {}
    for i, g in df.groupby("trial_id"):
        g = g.sort_values("t")
        worst = 0.0
        for foot in ("left", "right"):
            xy = g[[f"{foot}_foot_x", f"{foot}_foot_y"]].to_numpy()
            on = (g[f"contact_{foot}"].to_numpy() > 0.5) & (g[f"{foot}_foot_z"].to_numpy() < ground_m)
            both = on[1:] & on[:-1]
            worst = max(worst, float(np.linalg.norm(np.diff(xy, axis=0), axis=1)[both].sum()))
        travel[int(i)] = worst
    return travel


def slip_split(res: dict, df: pd.DataFrame, slip_m: float = 0.01, ground_m: float = 0.002) -> dict:
    """A decoding's cross-validated R^2 split by whether a foot slid (:func:`sole_travel` above
    ``slip_m``). The engineered controller's QP, like the decoder's point mass, holds its standing
    soles fixed: a trial in which one slid on the ground is one that neither models. Per axis, over
    the rows of the table's total (decidable, kept): ``n`` and the mean cross-validated R^2 of the
    ``slid`` and the ``held`` trials, and the slid trials' ids with their travel (m), keys named for
    ``res["held_out"]``. A diagnosis of where the loss sits: the rung's score is the table's total,
    slid trials included."""
    travel = sole_travel(df, ground_m)
    cv = res["cv"]
    held_out = res.get("held_out", "cross_validated")
    out = {"slip_m": slip_m, "ground_m": ground_m}
    for axis in AXES:
        c = _total_rows(cv, axis)
        slid = c["trial_id"].map(travel).fillna(0.0).to_numpy() > slip_m
        group = {}
        for name, sel in (("slid", c[slid]), ("held", c[~slid])):
            group[name] = {"n": int(len(sel)), f"{held_out}_mean": float(sel["r2_cv"].mean()) if len(sel) else None}
        group["slid"]["trials"] = [{"trial_id": int(i), "travel_m": travel[int(i)], held_out: float(r)}
                                   for i, r in zip(c.loc[slid, "trial_id"], c.loc[slid, "r2_cv"])]
        out[axis] = group
    return out


def link_split(res: dict, df: pd.DataFrame) -> dict:
    """A decoding's cross-validated and null R^2 by the link each trial's push struck (the trial
    table's ``link``): per axis and link, over the rows of the table's total (decidable, kept),
    ``n`` and the means (keys named for ``res["held_out"]``). The decoded point mass starts from the
    CoM's state at the end of the push, as if the push had struck the CoM; a push on a thigh or a
    shin acts through a leg (it bends the knee, it can slide the sole), which no point mass holds."""
    link = df.drop_duplicates("trial_id").set_index("trial_id")["link"]
    cv = res["cv"]
    held_out = f"{res.get('held_out', 'cross_validated')}_mean"
    out = {}
    for axis in AXES:
        c = _total_rows(cv, axis)
        c = c.assign(link=c["trial_id"].map(link))
        out[axis] = {str(name): {"n": int(len(g)), held_out: float(g["r2_cv"].mean()),
                                 "null_constant_t_f_mean": float(g["r2_null"].mean())}
                     for name, g in c.groupby("link")}
    return out


def law_recovery(res: dict, truth: pd.DataFrame, quantiles: tuple[float, float] = (0.1, 0.9)) -> dict:
    """How well a decoding of :func:`vpush_lib.decoding.synthetic.closed_loop_trials` recovers the
    known ``t_f`` law: per axis, over the kept trials whose true abscissa (``d_x``, ``d_z``) lies in
    the ``quantiles`` range, ``|law(start displacement) - true t_f| / true t_f`` (the law fitted on all
    kept trials, :func:`decode_frame`'s ``law``): ``{"median", "max", "share_within_5pct", "n"}``."""
    t_true = truth.set_index("trial_id")
    by_id = {tr.start.trial_id: tr for tr in res["trials"]}
    params = res.get("params", DecoderParams())
    out = {}
    for axis in AXES:
        ids = res["fits"].loc[res["fits"]["kept"] & (res["fits"]["axis"] == axis), "trial_id"]
        d = t_true.loc[ids, "d_x" if axis == "x" else "d_z"]
        mid = d[(d >= d.quantile(quantiles[0])) & (d <= d.quantile(quantiles[1]))].index
        pred = np.array([float(np.ravel(res["law"][axis].predict(start_displacement(by_id[i].start, axis, params)))[0])
                         for i in mid])
        true = t_true.loc[mid, f"t_f_{axis}"].to_numpy()
        rel = np.abs(pred - true) / true
        out[axis] = {"median": float(np.median(rel)), "max": float(rel.max()),
                     "share_within_5pct": float(np.mean(rel <= 0.05)), "n": int(len(rel))}
    return out


def write_validation(controller_df: pd.DataFrame, path, controller_params: DecoderParams, k: int = 5,
                     seed: int = 0, source: str = "", n_synthetic: int = 60, controller_t_f_s: float | None = None,
                     sole_half_m: tuple[float, float] | None = None, diagnose=None,
                     off_com_df: pd.DataFrame | None = None, off_com_source: str = "",
                     off_com_tracking: dict | None = None) -> dict:
    """The decoder's validation ladder as JSON with provenance (``controller_decoding.json``):

    * ``rung_a``: ``n_synthetic`` trials of the paper's closed loop with a known ``t_f`` law
      (:func:`vpush_lib.decoding.synthetic.closed_loop_trials`, seed 1, 0.1 mm noise), decoded, with
      ``missed_at_true_t_f``: the trials whose decoded plan at their own true ``t_f`` scores below
      0.99 and their :func:`decision_margin`; ``rung_a_x_start_push``: decoded from the known push;
    * ``rung_b``: the engineered controller's trials ``controller_df``, decoded with the model it
      implements (``controller_params``: ``vpush_lib.control.controller_trials.decoder_params(ctl)``), and
      ``rung_b_x_start_push`` / ``rung_b_x_start_end`` with the other starts (:data:`X_STARTS`);
    * ``rung_b_diagnosis``: median in-sample ``t_f`` in x (the controller's is ``t_f`` of its
      parameters), median in-sample R^2 per strategy and axis, and the median rest height against
      the target (m) of the trials with and without a step (a foot faster than 0.5 m/s);
      with ``sole_half_m`` (the QP's CoP rectangle, m) and ``controller_t_f_s`` (the controller's
      own ``t_f``), ``loss_split``: where the loss sits (:func:`loss_split`), and with the latter
      ``touchdown_split`` (:func:`touchdown_split`); ``slip_split``: the score of the trials in which a
      standing sole slid against the rest (:func:`slip_split`); with ``diagnose`` (a
      function of rung b's decoding, e.g. :func:`vpush_lib.control.controller_trials.loss_sources`,
      which runs the controller again beside its own plan), ``loss_sources``: its answer;
    * with ``off_com_df`` (the same controller's trials pushed off the CoM: torso, thighs, shins),
      ``rung_b_off_com``: those decoded with rung b's law and nothing fitted to them
      (:func:`decode_other_set`), its table and :func:`link_split`, and ``off_com_tracking`` (the
      caller's measure of how far the robot leaves its own plan after such pushes, e.g.
      :func:`vpush_lib.control.controller_trials.tracking_innovation`). Rung (b) is the pushes the
      model is for, on the pelvis (Sec. IV-A: the study's test pushes act close to the CoM); these
      are where it is not, reported beside it.
    Returns the record."""
    syn, truth = closed_loop_trials(n_synthetic, seed=1)
    res_a = decode_frame(syn, k=k, seed=seed)
    res_ap = decode_frame(syn, k=k, seed=seed, params=DecoderParams(x_start="push"))
    res_b = decode_frame(controller_df, k=k, seed=seed, params=controller_params)
    res_bp = decode_frame(controller_df, k=k, seed=seed, params=dataclasses.replace(controller_params, x_start="push"))
    res_e = decode_frame(controller_df, k=k, seed=seed, params=dataclasses.replace(controller_params, x_start="end"))
    t_true = truth.set_index("trial_id")["t_f_x"]
    missed = []  # rung (a) trials the default model misses at their true t_f, and how near the threshold
    for tr in res_a["trials"]:
        score = r2(tr.x, plan_x(tr.start, float(t_true.loc[tr.start.trial_id]), DecoderParams()))
        if score < 0.99:
            missed.append({"trial_id": tr.start.trial_id, "r2_at_true_t_f": score,
                           "decision_margin_m": decision_margin(tr.start)})
    kept = res_b["fits"][res_b["fits"]["kept"]]
    z_target = controller_params.z_nominal_m
    z_rest = {t.start.trial_id: float(np.mean(t.z[-5:])) - (t.start.z_f if z_target is None else z_target)
              for t in res_b["trials"]}
    fast = (controller_df[["left_foot_vx", "left_foot_vy"]].pow(2).sum(axis=1) > 0.25) | \
           (controller_df[["right_foot_vx", "right_foot_vy"]].pow(2).sum(axis=1) > 0.25)
    stepped = set(controller_df.loc[fast, "trial_id"].astype(int))
    diagnosis = {
        "in_sample_t_f_x_median_s": float(kept[kept["axis"] == "x"]["t_f"].median()),
        "in_sample_r2_median_by_strategy": {a: {s: float(v) for s, v in kept[kept["axis"] == a]
                                                .groupby("strategy")["r2_in_sample"].median().items()} for a in AXES},
        "z_rest_minus_target_m_median": {
            "stepped": float(np.median([v for i, v in z_rest.items() if i in stepped])) if stepped & set(z_rest) else None,
            "no_step": float(np.median([v for i, v in z_rest.items() if i not in stepped]))
            if set(z_rest) - stepped else None}}
    if sole_half_m is not None and controller_t_f_s is not None:
        diagnosis["loss_split"] = loss_split(res_b, controller_df, controller_params, controller_t_f_s, sole_half_m)
    if controller_t_f_s is not None:
        diagnosis["touchdown_split"] = {a: touchdown_split(res_b, controller_df, controller_params, controller_t_f_s, a)
                                        for a in AXES}
    diagnosis["slip_split"] = slip_split(res_b, controller_df)
    if diagnose is not None:
        diagnosis["loss_sources"] = diagnose(res_b)
    extra = {}
    if off_com_df is not None:
        res_o = decode_other_set(res_b, off_com_df)
        extra["rung_b_off_com"] = {"source": off_com_source, "n_trials": int(off_com_df["trial_id"].nunique()),
                                   "n_survived_decoded": len(res_o["trials"]),
                                   "table": res_o["table"], "link_split": link_split(res_o, off_com_df),
                                   "slip_split": slip_split(res_o, off_com_df), "tracking": off_com_tracking}
    rec = provenance({"k": k, "decoder": dataclasses.asdict(controller_params)}, seed=seed,
                     rung_a={"source": f"closed_loop_trials({n_synthetic}, seed=1): the paper's closed loop from rest "
                                       "through a known push, 0.1 mm noise", "table": res_a["table"],
                             "missed_at_true_t_f": missed, "t_f_law_relative_error": law_recovery(res_a, truth),
                             "decision_resolution_m": DecoderParams().decision_resolution_m,
                             "dcm_reconstruction_error_m": dcm_reconstruction_error(n_synthetic, seed=1)},
                     rung_a_x_start_push={"table": res_ap["table"], "t_f_law_relative_error": law_recovery(res_ap, truth)},
                     rung_b={"source": source, "n_trials": int(controller_df["trial_id"].nunique()),
                             "n_survived_decoded": len(res_b["trials"]), "table": res_b["table"]},
                     rung_b_x_start_push={"table": res_bp["table"]},
                     rung_b_x_start_end={"table": res_e["table"]}, rung_b_diagnosis=diagnosis, **extra)
    write_json(path, rec)
    return rec
