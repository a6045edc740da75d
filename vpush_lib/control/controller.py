"""The engineered policy (Fig. 11): step optimiser -> MJMPC -> whole-body QP -> torques.

Per 500 Hz tick on the same PyBullet model as the learned policy:

* every ``plan_every`` ticks (50 Hz): the step optimiser checks the DCM against the support
  polygon and, in double support, may start a step (swing foot, location, duration); the MJMPC
  (eq. 5) plans the CoM from its measured state to rest at ``x_f`` (the support centre, or the
  middle of the new double support) within ``t_f`` (receding horizon), for x, y and z;
* the whole-body QP (eqs. 6-7) tracks the planned CoM state, the swing foot's path
  (:func:`swing_path`: apex ``step_height``, landing at ``land_speed``), an upright torso and the nominal posture; its torques go to the robot.

Contacts switch at touch-down (the swing foot's sole reports a normal force after half the step,
which it reaches descending at ``land_speed``: :func:`swing_path`).
An infeasible QP falls back to :meth:`WholeBodyController.safe_torques`.

The height target is ``z_target = com0_z - crouch_m``, below the CoM height of the nominal pose
the episode starts in (``com0_z``). Reason: the nominal legs are nearly straight, and the paper's
whole-body controller assumes a gait "not performed with stretched knees" (Sec. III-C). With the
whole-body QP's joint limits, a stretched knee or a torso pitch at its stop leaves the QP no joint
to move the CoM with: both feet in contact and hip yaw locked, the 11 joints have 5 degrees of
freedom left for 3 of CoM and 2 of torso attitude. With ``crouch_m`` = 0.03 m, after an 89 N s
forward step the rear knee rested straight and the torso pitch at its lower stop, the QP realised
none of the 0.5 m/s^2 its CoM task asked, and the CoM rested 25 mm ahead of and 16 mm beside its
target for good (``tests/control/test_controller.py::test_a_step_leaves_the_com_at_its_target``);
at 0.06 m it rests on target, and the step trials' height moves half as much. 0.09 m fell at that
push. The crouch is one eq. (5) plan from the rest at the start to the rest at ``z_target`` in
``crouch_s`` (what a shrinking horizon gives when tracked); from ``crouch_s`` on the receding plan
holds the height. The crouch moves the CoM horizontally too (4 mm at 0.24 s), which the receding
plan returns to its target by about 1 s: the controller's trials push at ``settle_s`` (1.2 s,
within 0.01 mm of the target), so that the pre-push pose the decoder starts from is its rest
(``vpush_lib.control.controller_trials.settled``).
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ..decoding import mjmpc
from ..decoding.step_optimizer import StepParams, plan_step
from ..envs.push_env import ValkyriePushEnv
from ..learning.evaluate import scan_max
from ..origins import origins
from ..provenance import provenance, write_json
from ..sim.constants import GRAVITY
from ..sim.pushes import DIRECTIONS, Push
from .wbc import FEET, Reference, State, WBCInfeasible, WBCParams, WholeBodyController

__all__ = ["ControllerParams", "EngineeredController", "swing_path", "max_impulse", "evaluate_controller"]


@origins(
    paper=("t_f_law",),  # Fig. 9: t_f as a function of the displacement
    study=("t_f", "plan_dt", "plan_every", "z_bounds", "crouch_m", "crouch_s", "settle_s", "t_f_range"),
    addition=("step_height", "land_speed", "adapt_steps", "law_sample_s"),
)
@dataclass
class ControllerParams:
    """Outer-loop settings (SI units)."""

    t_f: float = 0.6  # s; a scan of 0.45-0.9 (10 N s resolution): 0.55-0.7 withstand the most,
    # 90/80/70/80 N s fwd/left/back/right, against 65/75/70/75 with 0.9 (a slower return steps laterally and falls)
    plan_dt: float = 0.02
    plan_every: int = 10
    step_height: float = 0.07  # m; the swing sole's apex above its start (:func:`swing_path`)
    land_speed: float = 0.03  # m/s; the swing sole's descent at touch-down (:func:`swing_path`)
    z_bounds: tuple[float, float] = (0.85, 1.2)
    crouch_m: float = 0.06  # m; the height target lies this far below the starting (nominal) CoM height
    crouch_s: float = 0.24  # s; the crouch from the nominal pose, an eq. (5) plan ending here
    settle_s: float = 1.2  # s; the CoM is at rest on its target from here: the trials' pushes start here
    adapt_steps: bool = False  # re-solve the step location during the swing (Khadiv et al. 2016)
    #: ``(a, b)``: a ``t_f`` that depends on the push (rung (c) of the decoder's validation),
    #: ``t_f = a + b d`` (s) with ``d`` the capture offset along the push at the first re-plan a full
    #: ``law_sample_s`` after it, ``|(c - c_pre) . u| + |cdot . u| / omega`` (m; ``c_pre`` the CoM at
    #: the push's onset, ``u`` its direction, ``omega = sqrt(g / z_pre)``), clipped to ``t_f_range``
    #: and held for the rest of the episode; ``None``: the constant ``t_f``.
    t_f_law: tuple[float, float] | None = None
    t_f_range: tuple[float, float] = (0.4, 1.2)
    law_sample_s: float = 0.04

    def __post_init__(self) -> None:
        from ..errors import ParameterError

        if self.t_f_law is not None and not (len(self.t_f_law) == 2 and all(np.isfinite(self.t_f_law))):
            raise ParameterError(f"ControllerParams.t_f_law={self.t_f_law}: allowed None or (a, b), finite, "
                                 "t_f = a + b d in s")
        if not (0.12 <= self.t_f_range[0] < self.t_f_range[1] <= 4.0):
            raise ParameterError(f"ControllerParams.t_f_range={self.t_f_range} s: allowed 0.12 <= lo < hi <= 4")


#: ``1 / max tau^3 (1 - tau)^3`` (at tau = 1/2): the lift term of :func:`swing_path` peaks at ``step_height``
_LIFT_SCALE = 64.0


def swing_path(tau: float, T: float, start: np.ndarray, target: np.ndarray, step_height: float,
               land_speed: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The swing sole's reference at phase ``tau = (t - t_0) / T``: position (m), velocity (m/s),
    acceleration (m/s^2), each a 3-vector.

    Horizontally a minimum-jerk move ``start + s(tau) (target - start)``, ``s = 10 tau^3 - 15 tau^4 +
    6 tau^5``. Vertically, above the start height::

        z(tau) = h c tau^3 (1 - tau)^3 + v T tau^2 (1 - tau),   c = 64,  h = step_height,  v = land_speed

    The lift term rises to ``h`` at ``tau = 1/2`` and leaves and returns with zero velocity and
    acceleration; the approach term leaves ``tau = 0`` at rest and meets the ground at ``tau = 1``
    descending at ``v``. Past ``tau = 1`` the sole keeps descending at ``v`` until the contact is
    detected.

    Why: the landing foot's vertical speed at contact, through the leg's operational-space inertia,
    is an impulse on the whole robot. The former path ``16 h tau^2 (1 - tau)^2`` reaches the ground
    with zero velocity only at ``tau = 1`` exactly; with the sole 0.3 mm below its reference the
    contact came at ``tau`` = 0.975 at 0.16-0.22 m/s, and the CoM's vertical velocity jumped by
    about 20 mm/s at every touchdown (``rung_b_diagnosis.touchdown_split`` of
    ``data/results/controller_decoding.json`` before this path), a disturbance no point-mass MJMPC
    holds. The lift's timing trades x against z: an apex at ``tau`` = 3/7 (``tau^3 (1 - tau)^4``) or
    1/3 fitted the step trials' x worse, one at 4/7 their z (21 pushes of 55-85 N s decoded at the
    controller's ``t_f``, exploratory); the symmetric lift kept x where the former path had it.
    """
    x = min(max(tau, 0.0), 1.0)  # the phase, held at 1 past the step's end
    u = 1.0 - x
    s = 10 * x ** 3 - 15 * x ** 4 + 6 * x ** 5
    ds = (30 * x ** 2 - 60 * x ** 3 + 30 * x ** 4) / T
    dds = (60 * x - 180 * x ** 2 + 120 * x ** 3) / T ** 2
    d = np.asarray(target, dtype=float) - np.asarray(start, dtype=float)
    pos, vel, acc = start + s * d, ds * d, dds * d
    hc, v = step_height * _LIFT_SCALE, land_speed
    pos[2] += hc * x ** 3 * u ** 3 + v * T * x ** 2 * u
    vel[2] += hc * (3 * x ** 2 * u ** 3 - 3 * x ** 3 * u ** 2) / T + v * (2 * x - 3 * x ** 2)
    acc[2] += hc * (6 * x * u ** 3 - 18 * x ** 2 * u ** 2 + 6 * x ** 3 * u) / T ** 2 + v * (2 - 6 * x) / T
    if tau > 1.0:  # the approach goes on through the ground plane until the contact is detected
        pos[2] -= v * (tau - 1.0) * T
        vel[2], acc[2] = -v, 0.0
    return pos, vel, acc


class EngineeredController:
    """Step optimiser + MJMPC + whole-body QP, driving a :class:`ValkyriePushEnv`'s robot directly."""

    def __init__(self, env: ValkyriePushEnv, params: ControllerParams | None = None,
                 wbc_params: WBCParams | None = None, step_params: StepParams | None = None):
        self.env = env
        self.cp = params or ControllerParams()
        self.wbc = WholeBodyController(env.model, wbc_params)
        self.sp = step_params or StepParams()
        r = np.asarray(env.sim.base_inertial_pos)
        self._r_inertial = r
        self.fallbacks = 0
        self.ticks = 0

    # ---------------------------------------------------------------- state
    def read_state(self) -> State:
        """PyBullet -> pinocchio: pelvis URDF pose, base velocity in the base frame, joints."""
        sim = self.env.sim
        ppos, porn, R, bvel, bomg = sim.pelvis_state()
        w = np.asarray(bomg)
        v_origin = np.asarray(bvel) - np.cross(w, R @ self._r_inertial)
        js = sim.joint_states()
        q = np.zeros(self.wbc.model.nq)
        v = np.zeros(self.wbc.model.nv)
        q[:3], q[3:7] = ppos, porn
        v[:3], v[3:6] = R.T @ v_origin, R.T @ w
        q[self.wbc.q_idx] = [s[0] for s in js]
        v[self.wbc.v_idx] = [s[1] for s in js]
        return State(q, v)

    # ---------------------------------------------------------------- episode
    def reset(self) -> None:
        self.wbc.reset()  # the QP's working set: each episode from the same start
        s = self.read_state()
        t = self.wbc.terms(s)
        self.com0 = t["com"].copy()
        self.z_target = float(self.com0[2]) - self.cp.crouch_m  # m, the MJMPC's height target
        # eq. (5) from the rest at the start to the rest at z_target in crouch_s (a shrinking horizon
        # tracked exactly is this one plan); (N+1, 3) rows of (z, zdot, zddot) every plan_dt
        n_c = int(round(self.cp.crouch_s / self.cp.plan_dt))
        self._crouch = mjmpc.solve(np.array([self.com0[2], 0.0, 0.0]), self.z_target, n_c * self.cp.plan_dt,
                                   self.cp.plan_dt, warm=False).s if n_c >= 3 else np.zeros((0, 3))
        self.feet = {f: t[f][2].translation.copy() for f in FEET}
        self.com_offset = self.com0[:2] - np.mean([self.feet[f][:2] for f in FEET], axis=0)
        self.contacts = list(FEET)
        self.swing = None
        self.plan = None
        self.fallbacks = 0
        self.ticks = 0
        self.steps = 0
        #: per re-plan after the first of a plan: ``(t, com - planned com, com velocity - planned
        #: velocity, swinging)`` (s, m, m/s): the measured CoM against the last plan's state at that
        #: instant. A point mass that moves as planned leaves zeros; QP tracking error and what the
        #: plan's point mass does not hold (a leg's motion after a push on it) leave the rest.
        self.innovations: list[tuple[float, np.ndarray, np.ndarray, bool]] = []
        self.t_f_now = self.cp.t_f  # s; with ``t_f_law``, the push's t_f from its latch on
        self._law = None  # (push, CoM at its onset) until t_f is latched

    def _support_target(self) -> np.ndarray:
        """Rest point of the CoM: the middle of the contact soles plus the nominal stance's offset."""
        pts = np.array([self.feet[f][:2] for f in self.contacts])
        return pts.mean(axis=0) + (self.com_offset if len(self.contacts) == 2 else 0.0)

    def _latch_t_f(self, t_now: float, com: np.ndarray, com_vel: np.ndarray) -> None:
        """``t_f_law``: hold the CoM at the push's onset, then set ``t_f_now`` from the capture offset
        (:class:`ControllerParams`) at the first re-plan a full ``law_sample_s`` after the push."""
        cp = self.cp
        if cp.t_f_law is None or self._law is None or self._law[0] is None:
            return
        push, c_pre = self._law
        if t_now <= push.time_s + 1e-9:
            self._law = (push, com.copy())
        elif c_pre is not None and t_now >= push.time_s + push.duration_s + cp.law_sample_s - 1e-9:
            u = np.array([np.cos(np.radians(push.direction_deg)), np.sin(np.radians(push.direction_deg))])
            omega = np.sqrt(GRAVITY / c_pre[2])
            d = abs(float((com[:2] - c_pre[:2]) @ u)) + abs(float(com_vel[:2] @ u)) / omega
            self.t_f_now = float(np.clip(cp.t_f_law[0] + cp.t_f_law[1] * d, *cp.t_f_range))
            self._law = (None, None)

    def _replan(self, t_now: float, com: np.ndarray, com_vel: np.ndarray) -> None:
        cp = self.cp
        self._latch_t_f(t_now, com, com_vel)
        if self.plan is not None:  # what the last plan did not foresee (see ``innovations``)
            ref = self.plan_state(t_now)
            self.innovations.append((t_now, com - ref[0], com_vel - ref[1], self.swing is not None))
        if self.swing is not None and cp.adapt_steps and t_now - self.swing["t0"] < 0.6 * self.swing["T"]:
            # step adaptation (Khadiv et al. 2016): re-solve the location for the swinging foot
            stance = self.contacts[0]
            feet = {stance: self.feet[stance][:2], self.swing["foot"]: self.swing["start"][:2]}
            sp = plan_step(com[:2], com_vel[:2], feet["leftFoot"], feet["rightFoot"], self.sp)
            if sp.step and ("leftFoot" if sp.swing_foot == "left" else "rightFoot") == self.swing["foot"]:
                self.swing["target"][:2] = sp.location
                self.x_f = np.array(sp.x_f)
        if self.swing is None:
            sp = plan_step(com[:2], com_vel[:2], self.feet["leftFoot"][:2], self.feet["rightFoot"][:2], self.sp)
            if sp.step:
                foot = "leftFoot" if sp.swing_foot == "left" else "rightFoot"
                T = float(np.clip(sp.time_s, self.sp.t_min, self.sp.t_max))
                start = self.feet[foot].copy()
                target = np.array([sp.location[0], sp.location[1], start[2]])
                self.swing = dict(foot=foot, t0=t_now, T=T, start=start, target=target)
                self.contacts = [f for f in FEET if f != foot]
                self.x_f = np.array(sp.x_f)
        if self.swing is None:
            self.x_f = self._support_target()
        a_prev = self.plan["acc"] if self.plan is not None else np.zeros(3)
        traj = []
        targets = [self.x_f[0], self.x_f[1], self.z_target]
        for i in range(3):
            bounds = mjmpc.Bounds(x=cp.z_bounds) if i == 2 else mjmpc.UNBOUNDED
            s0 = np.array([com[i], com_vel[i], a_prev[i]])
            if i == 2:
                s0[0] = np.clip(s0[0], *cp.z_bounds)
                k = int(round(t_now / cp.plan_dt))
                if k < len(self._crouch) - 1:  # the crouch: its plan from the start, the rest that is left
                    traj.append(self._crouch[k:])
                    continue
            sol = mjmpc.solve(s0, targets[i], self.t_f_now, cp.plan_dt, bounds, warm=False)  # history-free
            traj.append(sol.s)
        n = max(len(tr) for tr in traj)  # a shorter (crouch) plan rests at its end: hold its last state
        traj = np.stack([np.vstack([tr, np.repeat(tr[-1:], n - len(tr), axis=0)]) for tr in traj], axis=2)  # (N+1, 3, 3)
        self.plan = dict(t0=t_now, s=traj, acc=traj[1, 2])

    def plan_state(self, t_now: float) -> np.ndarray:
        """The reference the QP tracks at ``t_now`` (s): the current plan's ``(position, velocity,
        acceleration) x (x, y, z)`` at that instant, the triple integrator of eq. (5) run from the
        plan sample before ``t_now`` with that interval's jerk ``(a_{k+1} - a_k) / plan_dt``.

        It used to be the plan's next sample (up to ``plan_dt`` ahead): the QP then tracked a
        state 0-20 ms in the future, and the closed loop rested faster than its ``t_f``, so that
        the decoder fitted 0.52-0.56 s to trials of ``t_f = 0.6`` s; sampled at the instant, small
        lateral pushes decode to ``t_f`` = 0.58-0.60 s (``tests/control/test_controller.py``)."""
        s, h = self.plan["s"], self.cp.plan_dt
        tau = t_now - self.plan["t0"]
        if len(s) < 2 or tau <= 0.0:
            return s[0].copy()
        k = min(int(tau / h + 1e-9), len(s) - 2)
        d = min(tau - k * h, h)
        j = (s[k + 1, 2] - s[k, 2]) / h
        p0, v0, a0 = s[k]
        return np.array([p0 + v0 * d + a0 * d * d / 2 + j * d ** 3 / 6, v0 + a0 * d + j * d * d / 2, a0 + j * d])

    def _swing_reference(self, t_now: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        sw = self.swing
        return swing_path((t_now - sw["t0"]) / sw["T"], sw["T"], sw["start"], sw["target"], self.cp.step_height,
                          self.cp.land_speed)

    def tick(self, t_now: float) -> np.ndarray:
        """Torques for this 500 Hz tick."""
        s = self.read_state()
        pin.centerOfMass(self.wbc.model, self.wbc.data, s.q, s.v)
        com, com_vel = self.wbc.data.com[0].copy(), self.wbc.data.vcom[0].copy()
        if self.swing is not None:
            sw = self.swing
            fn = self._foot_force(sw["foot"])
            if t_now - sw["t0"] >= 0.5 * sw["T"] and (fn > 30.0 or t_now - sw["t0"] > 1.5 * sw["T"]):
                self.feet[sw["foot"]] = self._sole_position(s, sw["foot"])
                self.contacts = list(FEET)
                self.swing = None
                self.steps += 1
                self.plan = None
        if self.plan is None or self.ticks % self.cp.plan_every == 0:
            self._replan(t_now, com, com_vel)
        st = self.plan_state(t_now)
        ref = Reference(com=st[0], com_vel=st[1], com_acc=st[2], contacts=tuple(self.contacts))
        if self.swing is not None:
            pos, vel, acc = self._swing_reference(t_now)
            ref.swing, ref.swing_pos, ref.swing_vel, ref.swing_acc = self.swing["foot"], pos, vel, acc
        self.ticks += 1
        try:
            return self.wbc.solve(s, ref)["tau"]
        except WBCInfeasible:
            self.fallbacks += 1
            return self.wbc.safe_torques(s)

    def _foot_force(self, foot: str) -> float:
        return self.env.sim.foot_force(FEET.index(foot))

    def _sole_position(self, s: State, foot: str) -> np.ndarray:
        """The sole centre from the last tick's kinematics (2 ms old)."""
        return self.wbc.data.oMf[self.wbc.sole_ids[foot]].translation.copy()

    def episode(self, pushes: list[Push], duration_s: float, seed: int = 0) -> Iterator[tuple[float, dict, bool]]:
        """Reset, then run the 500 Hz torque loop; every policy period yield ``(t, measurement,
        fell)`` (the environment's ground truth), stopping after ``duration_s`` or at a fall."""
        env, sim = self.env, self.env.sim
        env.reset(seed=seed, options={"pushes": pushes})
        self.reset()
        if self.cp.t_f_law is not None and pushes:
            self._law = (pushes[0], None)  # the first push sets t_f (rung (c) pushes once)
        for k in range(int(round(duration_s * env.config.sim_hz))):
            t_now = k * env.dt
            tau = np.clip(self.tick(t_now), -env.tau_max, env.tau_max)
            sim.apply_torques(tau)
            for push in pushes:
                if push.active(t_now):
                    sim.push_link(push)
            sim.step()
            if k % env.substeps == env.substeps - 1:
                env.sense()
                m = env.measure()
                fell = bool(m["pelvis_pos"][2] < env.config.fall_height_m or m["body_contact"])
                yield t_now + env.dt, m, fell
                if fell:
                    return

    def run(self, pushes: list[Push], duration_s: float, seed: int = 0) -> dict:
        """One episode in torque control at 500 Hz; returns survival, steps, fallbacks and the CoM log."""
        log, fell = [], False
        for t, m, fell in self.episode(pushes, duration_s, seed):  # noqa: B007 - the last value is read after the loop
            log.append([t, *m["com"], *m["com_vel"]])
        return {"survived": not fell, "steps": self.steps, "fallbacks": self.fallbacks,
                "log": np.array(log), "ticks": self.ticks}


def max_impulse(ctl: EngineeredController, direction_deg: float, tol_ns: float = 5.0, hi_ns: float = 250.0,
                link: str = "pelvis", push_time_s: float = 0.3, after_s: float = 3.0, step_ns: float = 10.0) -> float:
    """Largest impulse (N s) below which the engineered controller survives every push: the same
    upward scan and bisection as :func:`vpush_lib.learning.evaluate.max_impulse`."""

    return scan_max(lambda j: ctl.run([Push(j, direction_deg, link, push_time_s)], push_time_s + after_s)["survived"],
                    tol_ns, hi_ns, step_ns)


def evaluate_controller(tol_ns: float = 5.0, out: str | None = None, progress: bool = True) -> dict:
    """Max impulse in the four directions and the 108 N s shin push, for the engineered controller,
    each push at ``ControllerParams.settle_s``."""
    from tqdm.auto import tqdm


    env = ValkyriePushEnv(sense_hz=100.0, episode_s=60.0)
    try:
        ctl = EngineeredController(env)
        result = {"max_impulse_ns": {}}
        for name, deg in tqdm(DIRECTIONS.items(), desc="engineered max impulse", disable=not progress):
            result["max_impulse_ns"][name] = max_impulse(ctl, deg, tol_ns)
        t_push = ctl.cp.settle_s
        shin = ctl.run([Push(108.0, 180.0, "leftKneePitchLink", t_push)], t_push + 3.7)
        result["shin_push_108ns"] = {"survived": shin["survived"], "steps": shin["steps"]}
    finally:
        env.close()
    if out is not None:
        write_json(out, provenance({"tol_ns": tol_ns}, seed=0, **result))
    return result
