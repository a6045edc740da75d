"""The lab preset: the Edinburgh lab's own Valkyrie push-recovery environment (``lab_protocol.md``).

Every number here is a row of ``shared/paper/lab_protocol.md`` (the lab's public framework, the one
behind ref. [5] of the paper); where this module departs from it, the protocol table of the book
says so and why. It differs from the study's :class:`~vpush_lib.envs.push_env.ValkyriePushEnv` in
its low level, its action path, its reward and its episodes:

* **Low level.** Physics at ``sim_hz`` = 1000 Hz; a PD at ``pd_hz`` = 500 Hz whose torque is held for
  2 physics steps,

      tau = clip(K_p (q* - q_hat) - K_d qdot_hat, -tau_max, tau_max)                    (N m)

  on scalar Kalman estimates ``q_hat``, ``qdot_hat`` (:class:`ScalarKalman`), applied as the lab
  applies it: a velocity motor with target velocity ``sign(tau) v_max`` and maximum force ``|tau|``.
* **Action.** Absolute targets: ``a`` in [-1, 1]^11 rescaled linearly to :data:`LAB_JOINT_BOUNDS`;
  the PD reference goes from the last target to the new one along the cubic of
  :func:`cubic_targets` (zero end velocities) over the 40 ms policy period, at 500 Hz.
* **Observation.** The paper's 47 channels (:data:`~vpush_lib.envs.observation.OBS_LAYOUT`), sampled at
  500 Hz and filtered by the first-order Butterworth at 10 Hz, ``y = 0.0592 (x_k + x_{k-1}) +
  0.8816 y_{k-1}``; scaled as the lab scales them (joint velocities / v_max, foot forces / 800 N),
  no running normalisation.
* **Reward** (:func:`~.lab_reward.lab_reward`), at every PD tick and averaged over the 20 ticks of an action.

The settings (gains, limits, bounds, reward table, Kalman filters, :class:`~.lab_config.LabConfig`)
are in :mod:`.lab_config`, the reward in :mod:`.lab_reward`; this module re-exports them and holds
the environment, its estimator (:class:`ScalarKalman`) and its action path (:func:`cubic_targets`).
* **Episodes.** 1 s of settling under the PD hold, then 16 s (400 actions) with 40 ms pelvis pushes
  at 1, 6 and 11 s in a uniform horizontal direction, force ``|N(0, push_force_std_n)|``. A fall:
  pelvis or CoM below 0.3 m, or any link but the feet on the ground.
"""

from __future__ import annotations

from dataclasses import replace
from operator import mul
from typing import Any

import numpy as np
import pybullet as p

from ..errors import ParameterError
from ..sim.constants import GRAVITY
from ..sim.pushes import Push
from ..sim.world import compiled_module
from .config import EnvConfig
from .lab_config import (
    LAB_GAINS,
    LAB_JOINT_BOUNDS,
    LAB_REWARD,
    LAB_TORQUE_LIMITS,
    LAB_VELOCITY_LIMITS,
    KalmanConfig,
    LabConfig,
    LabRewardConfig,
)
from .lab_reward import lab_reward, support_centre
from .observation import OBS_DIM, obs_slices
from .push_env import ValkyriePushEnv
from .stepping import StepTracker

__all__ = ["LAB_GAINS", "LAB_TORQUE_LIMITS", "LAB_VELOCITY_LIMITS", "LAB_JOINT_BOUNDS", "LAB_REWARD",
           "LabRewardConfig", "KalmanConfig", "LabConfig", "ScalarKalman", "cubic_targets", "support_centre",
           "lab_reward", "LabPushEnv", "make_lab_env"]

class ScalarKalman:
    """Independent scalar Kalman filters on a random walk, one per channel:

        predict:  P <- P + Q
        update:   K = P / (P + R);  x <- x + K (z - x);  P <- (1 - K) P

    ``Q`` the process and ``R`` the measurement noise variance (the lab: angles 1e-6 / 1e-4 rad^2,
    velocities 1e-5 / 1e-3 (rad/s)^2). Started at the first measurement with ``P = R``."""

    def __init__(self, q_process: float, r_measure: float, n: int):
        self.Q, self.R = float(q_process), float(r_measure)
        self.x = np.zeros(n)
        self.P = np.full(n, self.R)

    def reset(self, z: np.ndarray) -> None:
        self.x = np.array(z, dtype=float)
        self.P = np.full(len(self.x), self.R)

    def __call__(self, z) -> np.ndarray:
        P = self.P + self.Q
        K = P / (P + self.R)
        self.x = self.x + K * (np.asarray(z, dtype=float) - self.x)
        self.P = (1.0 - K) * P
        return self.x


def cubic_targets(q0: np.ndarray, q1: np.ndarray, n: int) -> np.ndarray:
    """The PD references of one action (n x 11): the cubic from ``q0`` to ``q1`` with zero end
    velocities, ``q(s) = q0 + (q1 - q0)(3 s^2 - 2 s^3)``, sampled at ``s = k / n``, k = 1..n."""
    s = np.arange(1, n + 1, dtype=float) / n
    h = (3.0 * s * s - 2.0 * s * s * s)[:, None]
    return q0 + h * (np.asarray(q1) - q0)

class LabPushEnv(ValkyriePushEnv):
    """The lab's environment on the study's simulator (module docstring); a gymnasium ``Env`` with
    the study's 47-channel observation layout and ``info``.

    :attr:`hold_action` is the action that holds the nominal pose (the PD hold of this preset)."""

    #: what an episode changes beyond the base environment's (see ``get_state``)
    EPISODE_ATTRS = ValkyriePushEnv.EPISODE_ATTRS + ("_kf_q_state", "_kf_qd_state", "_js", "_steps", "_step_tracker")

    def __init__(self, config: LabConfig | None = None, render_mode: str | None = None, **overrides: Any):
        lab = replace(config or LabConfig(), **overrides)
        lab.validate()
        self.lab = lab
        base = EnvConfig(sim_hz=lab.sim_hz, policy_hz=lab.policy_hz, sense_hz=lab.pd_hz, filter_hz=lab.filter_hz,
                         kp=np.asarray(lab.kp, float), kd=np.asarray(lab.kd, float), episode_s=lab.episode_s,
                         solver_iterations=lab.solver_iterations, friction=lab.friction,
                         fall_height_m=lab.fall_height_m, valkyrie_dir=lab.valkyrie_dir, ground_truth=lab.ground_truth, kd_ankle_stance=(0.0, 0.0),
                         target_ramp=1.0, obs_noise_std=lab.obs_noise_std)
        self._kf_q = ScalarKalman(lab.kalman.q_process, lab.kalman.q_measure, 11)
        self._kf_qd = ScalarKalman(lab.kalman.qd_process, lab.kalman.qd_measure, 11)
        super().__init__(base, render_mode=render_mode)
        self.kd = np.asarray(lab.kd, dtype=float)  # the base's stance-damping switch is not the lab's
        self.tau_max = np.asarray(lab.tau_max, dtype=float)
        self.v_max = np.asarray(lab.v_max, dtype=float)
        self.lower_a = np.asarray(lab.joint_lower, dtype=float)
        self.upper_a = np.asarray(lab.joint_upper, dtype=float)
        self.hold_action = (np.zeros(11) if lab.action_mode == "offset" else
                            np.clip(2.0 * (self.q_nominal - self.lower_a) / (self.upper_a - self.lower_a) - 1.0,
                                    -1.0, 1.0))
        sl = obs_slices()
        scale = np.ones(OBS_DIM)
        scale[sl["joint_vel"]] = 1.0 / self.v_max
        scale[sl["contact_force"]] = self.mass * GRAVITY / lab.force_scale_n  # the base row is f / (m g)
        self.obs_scale = scale
        # the compiled loop's arguments (sim/pdloop.c run_lab)
        self._lists = [np.asarray(x, dtype=float).tolist() for x in (lab.kp, lab.kd, lab.tau_max, lab.v_max)]
        k = lab.kalman
        self._kalman_args = [k.q_process, k.q_measure, k.qd_process, k.qd_measure, 1.0 if k.enabled else 0.0]
        self._kf_buf = np.zeros((4, 11))
        self._extras = np.zeros((lab.ticks, 22))
        self._settle()
        self._step_tracker = StepTracker(lab.stepping, self.nominal.com_height, lab.pd_hz)

    # ------------------------------------------------------------------ low level
    def targets(self, action: np.ndarray) -> np.ndarray:
        """Joint targets (rad) of an action in [-1, 1]^11: the linear map onto the lab's bounds (or,
        with ``action_mode='offset'``, ``q_nominal + offset_scale_rad a`` clipped to them)."""
        a = np.clip(np.asarray(action, dtype=float), -1.0, 1.0)
        if self.lab.action_mode == "offset":
            return np.clip(self.q_nominal + self.lab.offset_scale_rad * a, self.lower_a, self.upper_a)
        return self.lower_a + 0.5 * (a + 1.0) * (self.upper_a - self.lower_a)

    def pd_torque(self, q_ref: np.ndarray, q_hat: np.ndarray, qd_hat: np.ndarray) -> np.ndarray:
        """``clip(K_p (q* - q_hat) - K_d qdot_hat, -tau_max, tau_max)`` (N m)."""
        return np.clip(self.kp * (q_ref - q_hat) - self.kd * qd_hat, -self.tau_max, self.tau_max)

    def apply_torque(self, tau: np.ndarray) -> None:
        """Apply ``tau``: the lab's velocity motor (target ``sign(tau) v_max``, maximum force ``|tau|``),
        which holds until the next command, or raw torque control (``torque_mode='torque'``), which
        PyBullet applies for the next physics step only (:meth:`_tick` applies it before each)."""
        sim = self.sim
        if self.lab.torque_mode == "velocity_motor":
            p.setJointMotorControlArray(sim.robot, sim.joint_ids, p.VELOCITY_CONTROL,
                                        targetVelocities=(np.sign(tau) * self.v_max).tolist(),
                                        forces=np.abs(tau).tolist(), physicsClientId=sim.client)
        else:
            sim.apply_torques(tau.tolist())

    def _estimate(self, js) -> tuple[np.ndarray, np.ndarray]:
        q = np.fromiter((s[0] for s in js), float, 11)
        qd = np.fromiter((s[1] for s in js), float, 11)
        if not self.lab.kalman.enabled:
            return q, qd
        return self._kf_q(q), self._kf_qd(qd)

    def _tick(self, q_ref: np.ndarray, pushes, t: float) -> tuple[tuple, float]:
        """One PD tick: estimate, torque, ``hold`` physics steps (pushes applied), then the readings
        of :meth:`~vpush_lib.sim.world.ValkyrieSim.grab`. Returns ``(grab, sum_j |tau_j qdot_j|)``."""
        q_hat, qd_hat = self._estimate(self._js)
        tau = self.pd_torque(q_ref, q_hat, qd_hat)
        self.apply_torque(tau)
        sim = self.sim
        power = 0.0
        torque = self.lab.torque_mode == "torque"
        for h in range(self.lab.hold):
            if torque and h:  # PyBullet applies a TORQUE_CONTROL torque for one physics step only
                self.apply_torque(tau)
            for push in pushes:
                if push.active(t):
                    sim.push_link(push)
            sim.step()
            t += self.dt
        g = sim.grab()
        self._js = g[0]
        power = sum(map(abs, map(mul, tau.tolist(), [s[1] for s in g[0]])))  # run_lab's order of sums
        return g, power

    def _settle(self) -> None:
        """``settle_s`` of PD hold from the standing pose; the settled world is every reset's start."""
        sim = self.sim
        sim.restore(self._initial_state)
        self._js = sim.joint_states()
        self._kf_q.reset([s[0] for s in self._js])
        self._kf_qd.reset([s[1] for s in self._js])
        g = None
        for _ in range(int(round(self.lab.settle_s * self.lab.pd_hz))):
            g, _ = self._tick(self.q_nominal, (), 0.0)
        if g is None:
            g = sim.grab()
        self._initial_state = sim.save()
        self._settled = (g, self._kf_q.x.copy(), self._kf_q.P.copy(), self._kf_qd.x.copy(), self._kf_qd.P.copy())
        st = sim.readings(g)
        self._reset_st = st
        self._st = st
        self._reset_raw = np.array(self._row_of(g)) * self.obs_scale

    def _row_of(self, g: tuple) -> list[float]:
        self._qqd_list = g[0]
        return self._row(g)

    # ------------------------------------------------------------------ gym API
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        """Start an episode from the settled stance (:meth:`_settle`). ``options``: ``pushes`` (a list
        of :class:`~vpush_lib.sim.pushes.Push`; default the configured or sampled training pushes) and
        ``drop_height_m`` (in [0, 2] m; > 0 lifts the settled robot that high, at rest, for a drop start)."""
        super(ValkyriePushEnv, self).reset(seed=seed)
        options = options or {}
        self.sim.restore(self._initial_state)
        self.t = 0.0
        self._steps = 0
        self._step_tracker.reset()
        self.q_target = self.q_nominal.copy()
        g, xq, pq, xqd, pqd = self._settled
        self._js = g[0]
        self._kf_q.x, self._kf_q.P, self._kf_qd.x, self._kf_qd.P = xq.copy(), pq.copy(), xqd.copy(), pqd.copy()
        pushes = options.get("pushes", self.lab.pushes)
        if pushes is None:
            pushes = self.sample_pushes(self.np_random)
        self._pushes = list(pushes)
        for push in self._pushes:
            if not isinstance(push, Push):
                raise ParameterError(f"pushes must be Push objects, got {push!r}")
        drop = options.get("drop_height_m", 0.0)
        if not isinstance(drop, (int, float)) or not 0.0 <= float(drop) <= 2.0:
            raise ParameterError(f"drop_height_m={drop!r}: the height of a drop start, a number in [0, 2] m")
        self.reference_start = False
        self.drop_start = float(drop) > 0.0
        if self.drop_start:  # the settled robot lifted, at rest: it falls onto its soles (the paper's drop test)
            self.sim.lift(float(drop))
            g = self.sim.grab()
            self._js = g[0]
            self._st = self.sim.readings(g)
            return self._start(np.array(self._row_of(g)) * self.obs_scale)
        self._st = self._reset_st
        self._qqd_list = self._js
        return self._start(self._reset_raw.copy())

    def sample_pushes(self, rng: np.random.Generator) -> list[Push]:
        """The training pushes of one episode: at each of ``push_times_s``, 40 ms on the pelvis in a
        uniform horizontal direction, the force ``|N(0, push_force_std_n)|`` N (``push_sampler='lab'``)
        or the impulse uniform in ``push_small_ns`` or ``push_large_ns`` with equal odds (``'mixture'``;
        a share ``push_large_aim_share`` of the large ones aimed uniform in ``push_large_aim_deg``)."""
        lab = self.lab
        out = []
        for t in lab.push_times_s:
            large = False
            if lab.push_sampler == "mixture":
                large = not rng.random() < 0.5
                lo, hi = lab.push_large_ns if large else lab.push_small_ns
                impulse = float(rng.uniform(lo, hi))
            else:
                impulse = abs(float(rng.normal(0.0, lab.push_force_std_n))) * lab.push_duration_s
            direction = float(rng.uniform(0.0, 360.0))
            if large and lab.push_large_aim_share > 0.0 and rng.random() < lab.push_large_aim_share:
                # a draw more only when aiming is on, so the default's random stream is unchanged
                direction = float(rng.uniform(*lab.push_large_aim_deg)) % 360.0
            out.append(Push(impulse_ns=min(impulse, 5000.0), direction_deg=direction, link="pelvis",
                            time_s=float(t), duration_s=lab.push_duration_s))
        return out

    def step(self, action):
        a = np.array(action, dtype=float).reshape(-1)
        if a.shape != (11,):
            raise ParameterError(f"action must have 11 entries, got shape {np.shape(action)}")
        if not np.all(np.isfinite(a)):
            raise ParameterError("action contains NaN or inf")
        lab, sim = self.lab, self.sim
        q_prev = self.q_target
        self.q_target = self.targets(a)
        refs = cubic_targets(q_prev, self.q_target, lab.ticks)
        rows = self._rows
        pushes = [pu for pu in self._pushes if pu.time_s < self.t + 1.0 / lab.policy_hz + 1e-9
                  and pu.time_s + pu.duration_s > self.t - 1e-9]
        reward_sum, energy, terms_sum = 0.0, 0.0, None
        nominal, rc = self.nominal, lab.reward
        torso_id, t = sim.torso_id, self.t
        flight = 0.0
        if sim.compiled and not pushes:  # the same ticks in compiled code (sim/pdloop.c run_lab), to the bit
            kf = self._kf_buf
            kf[0], kf[1], kf[2], kf[3] = self._kf_q.x, self._kf_q.P, self._kf_qd.x, self._kf_qd.P
            energy, g = compiled_module().run_lab(sim.slot, refs, self._lists[0], self._lists[1], self._lists[2],
                                                  self._lists[3], lab.hold, lab.torque_mode == "velocity_motor",
                                                  self._kalman_args, kf, self._js, rows, self._extras)
            self._kf_q.x, self._kf_q.P, self._kf_qd.x, self._kf_qd.P = kf[0].copy(), kf[1].copy(), kf[2].copy(), kf[3].copy()
            self._js = self._qqd_list = g[0]
            self._st = sim.readings(g)
            ticks = [(e[0:3], e[3:6], np.array([e[6:9], e[9:12]]), e[20:22], e[12:16], e[16:20])
                     for e in self._extras.tolist()]
            t += lab.ticks * lab.hold * self.dt
        else:
            ticks = []
            for k in range(lab.ticks):
                g, power = self._tick(refs[k], pushes, t)
                t += lab.hold * self.dt
                energy += power
                rows[k] = self._row(g)  # also keeps the readings in self._st
                st = self._st
                com = st[1]
                ticks.append((com[:3], com[3:], np.array([st[10], st[11]]), st[13], st[2][torso_id][5], st[8]))
        tracker = self._step_tracker if lab.stepping.active else None
        lift_sum, touchdown = 0.0, 0.0
        for com, com_vel, soles, fn, torso_q, pelvis_q in ticks:
            r, terms = lab_reward(com, com_vel, soles, fn, torso_q, pelvis_q, nominal.com_height, nominal.weight_n, rc)
            reward_sum += r
            if tracker is not None:
                lift, bonus = tracker.tick(com, com_vel, soles, fn)
                lift_sum += lift
                touchdown += bonus
            if terms_sum is None:
                terms_sum = dict(terms)
            else:
                for kk, v in terms.items():
                    terms_sum[kk] += v
            f = self._advance_flight_clock(fn)
            flight = max(flight, f)
        self.t = t
        self._steps += 1
        if self._noise_std > 0:  # sensor noise in each channel's own units, before the scaling and the filter
            rows += self.np_random.normal(0.0, self._noise_std, rows.shape)
        rows *= self.obs_scale
        self._raw = rows[-1].copy()
        self._obs = self.filter.run(rows)
        obs = self._obs
        m = self.measure()
        com_acc = (m["com_vel"] - self._last["com_vel"]) * lab.policy_hz
        self._last = m
        reward = (reward_sum - lift_sum) / lab.ticks + touchdown
        terms = {k: v / lab.ticks for k, v in terms_sum.items()}
        vx, vy, vz = self._st.com[3:]
        blown = not np.isfinite(obs).all() or max(abs(vx), abs(vy), abs(vz)) > 50.0
        fell = bool(m["pelvis_pos"][2] < lab.fall_height_m or m["com"][2] < lab.fall_height_m or m["body_contact"])
        terminated = bool(blown or fell)
        if fell:
            reward += rc.fall
        truncated = bool(self._steps >= int(round(lab.episode_s * lab.policy_hz))) and not terminated
        power = energy / lab.ticks
        info = self.info(m, com_acc, power)
        info.update(reward_terms=terms, ground_impulse=np.zeros(3), fell=fell, blown_up=bool(blown), hopped=False,
                    flight_s=flight, stepping=dict(lift=lift_sum / lab.ticks, touchdown=touchdown))
        if blown:
            obs = np.nan_to_num(obs, nan=0.0, posinf=0.0, neginf=0.0)
            reward = rc.fall
        return np.clip(obs, -1000.0, 1000.0).astype(np.float32), float(reward), terminated, truncated, info

    def _advance_flight_clock(self, normal_force) -> float:
        if normal_force[0] >= 1.0 or normal_force[1] >= 1.0:
            self._touched_down, self._flight_s = True, 0.0
        elif self._touched_down:
            self._flight_s += 1.0 / self.lab.pd_hz
        return self._flight_s

    # ------------------------------------------------------------------ snapshots
    @property
    def _kf_q_state(self):
        return (self._kf_q.x.copy(), self._kf_q.P.copy())

    @_kf_q_state.setter
    def _kf_q_state(self, v):
        self._kf_q.x, self._kf_q.P = v[0].copy(), v[1].copy()

    @property
    def _kf_qd_state(self):
        return (self._kf_qd.x.copy(), self._kf_qd.P.copy())

    @_kf_qd_state.setter
    def _kf_qd_state(self, v):
        self._kf_qd.x, self._kf_qd.P = v[0].copy(), v[1].copy()

    def set_max_impulse(self, impulse_ns: float) -> None:
        """The lab trains without a curriculum: refused, so that no curriculum changes this task."""
        raise ParameterError("LabPushEnv has no push curriculum (the lab's pushes are N(0, push_force_std_n))")


def make_lab_env(**kwargs: Any) -> LabPushEnv:
    """Entry point of ``vpush/ValkyriePushLab-v0``."""
    return LabPushEnv(**kwargs)
