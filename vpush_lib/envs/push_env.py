"""``vpush/ValkyriePush-v0``: Valkyrie push recovery in PyBullet (Yuan et al. 2020, Sec. II-B).

* Action: 11 target joint angles at 25 Hz, as offsets from the nominal stance,
  ``q_target = q_nominal + action_scale * a`` with ``a`` in [-1, 1]^11 (so ``a = 0`` holds the
  nominal pose), clipped to the URDF joint limits; tracked by a torque PD loop at 500 Hz,
  ``tau = K_p (q_target - q) - K_d qdot``, clipped to the torques of Table I.
* Observation: the 47 values of :data:`OBS_LAYOUT`, sampled at 500 Hz and filtered per channel by a
  first-order Butterworth low-pass (10 Hz cut-off), optionally with Gaussian sensor noise.
  "Local" means the yaw-aligned frame at the pelvis: rotated by the pelvis yaw, origin at the pelvis.
* Reward (4): ``r = r_pose + r_CoM pos + r_CoM vel + r_GRF + r_contact + r_power`` and the study's
  added terms, in :mod:`.rewards` (:class:`~.rewards.RewardConfig`).
* ``info`` carries world-frame ground truth: ``com``, ``com_vel``, ``com_acc``, ``cop``, feet sole
  positions and velocities, centroidal angular momentum, contact flags and forces.
"""

from __future__ import annotations

import copy
import math
from dataclasses import replace
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from ..errors import ParameterError
from ..sim.constants import GRAVITY
from ..sim.limits import actuated_limits
from ..sim.pushes import PUSH_LINKS, Push, RandomPushSchedule
from ..sim.robot import nominal_joint_vector
from ..sim.stance import stand
from ..sim.world import Readings, ValkyrieSim, render_rgb
from . import reference_states
from .config import EnvConfig
from .observation import OBS_BOUND, OBS_DIM, OBS_LAYOUT, ButterworthFilter, obs_slices
from .rewards import Nominal
from .rewards import reward as reward_4


def _yaw_rot(yaw: float) -> np.ndarray:
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])  # world -> local


class ValkyriePushEnv(gym.Env):
    """Valkyrie push recovery; see the module docstring for the spaces and the reward."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 25}

    def __init__(self, config: EnvConfig | None = None, render_mode: str | None = None, **overrides: Any):
        self.config = replace(config or EnvConfig(), **overrides)
        self.config.validate()
        if render_mode not in (None, "rgb_array"):
            raise ParameterError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        self.render_mode = render_mode
        cfg = self.config
        self.dt = 1.0 / cfg.sim_hz
        self.substeps = int(round(cfg.sim_hz / cfg.policy_hz))
        self.q_nominal = nominal_joint_vector()
        self.kp = np.asarray(cfg.kp, dtype=float)
        self.kd = np.asarray(cfg.kd, dtype=float)
        # Ankle damping while a sole carries load (the swing values in ``kd`` would leave the
        # whole-body sway undamped; stance values this high are unstable for a foot in the air).
        self._kd_stance = self.kd.copy()
        self._kd_stance[[4, 5, 9, 10]] = list(cfg.kd_ankle_stance) * 2
        self._kd_now = self.kd.copy()
        # the ankle damping for (left stance) + 2 (right stance): (list for the PD, array for _kd_now)
        self._kd_table = []
        for i in range(4):
            kd = self.kd.copy()
            for side, (ia, ib) in enumerate(((4, 5), (9, 10))):
                if i >> side & 1:
                    kd[[ia, ib]] = self._kd_stance[[ia, ib]]
            self._kd_table.append((kd.tolist(), kd))
        self._kd_list = self._kd_now.tolist()
        self._kd_rule = ([x for kd_i, _ in self._kd_table for x in kd_i], cfg.stance_force_n)
        self.action_scale = np.broadcast_to(np.asarray(cfg.action_scale, dtype=float), (11,)).copy()
        _, _, _, self.tau_max = actuated_limits()
        self._tau_max_list = self.tau_max.tolist()
        self._kp_list = self.kp.tolist()

        self.sim = ValkyrieSim(cfg.valkyrie_dir, cfg.sim_hz, cfg.solver_iterations, cfg.friction)
        self.model = self.sim.model
        self._build_world()
        self.action_space = spaces.Box(-1.0, 1.0, shape=(11,), dtype=np.float32)
        self.observation_space = spaces.Box(-OBS_BOUND, OBS_BOUND, shape=(OBS_DIM,), dtype=np.float32)
        self.sense_every = int(round(cfg.sim_hz / cfg.sense_hz))
        self.ramp_steps = int(round(cfg.target_ramp * self.substeps))
        rs = self.ramp_steps
        self._ramps = np.array([min(1.0, (k + 1) / rs) if rs else 1.0 for k in range(self.substeps)])[:, None]
        self._sense_at = [(k + 1) % self.sense_every == 0 for k in range(self.substeps)]
        self._rows = np.empty((sum(self._sense_at), OBS_DIM))  # the raw readings of one policy step
        self._forces = np.empty((len(self._rows), 2))  # their normal forces (N), left and right
        f_a = cfg.action_filter_hz
        self.action_beta = 1.0 if f_a is None else 1.0 - math.exp(-2.0 * math.pi * f_a / cfg.policy_hz)
        self.filter = ButterworthFilter(cfg.filter_hz, cfg.sense_hz, OBS_DIM) if cfg.filter_hz else None
        self._pushes: list[Push] = []
        self.t = 0.0
        self._touched_down, self._flight_s = False, 0.0  # the hop clock of max_flight_s
        self._references = None
        if cfg.reference_states is not None:
            self._references = reference_states.load(cfg.reference_states)
        self.reference_start = False
        self.drop_start = False

    # ------------------------------------------------------------------ world
    #: Read-only views of the simulator's ids and constants (``env.sim`` holds them).
    client = property(lambda self: self.sim.client)
    robot = property(lambda self: self.sim.robot)
    plane = property(lambda self: self.sim.plane)
    joint_ids = property(lambda self: self.sim.joint_ids)
    link_index = property(lambda self: self.sim.link_index)
    foot_ids = property(lambda self: self.sim.foot_ids)
    torso_id = property(lambda self: self.sim.torso_id)
    n_links = property(lambda self: self.sim.n_links)
    body_links = property(lambda self: self.sim.body_links)
    lower = property(lambda self: self.sim.lower)
    upper = property(lambda self: self.sim.upper)
    masses = property(lambda self: self.sim.masses)
    mass = property(lambda self: self.sim.mass)
    inertia_diag = property(lambda self: self.sim.inertia_diag)
    base_inertial_pos = property(lambda self: self.sim.base_inertial_pos)
    base_inertial_orn = property(lambda self: self.sim.base_inertial_orn)

    def _build_world(self) -> None:
        """The start state: the nominal pose standing on the ground (``drop_height_m`` above it)."""
        sim = self.sim
        self.track_ground = False
        self._inv_weight = 1.0 / (sim.mass * GRAVITY)
        self._raw = np.zeros(OBS_DIM)
        # Stand the nominal pose with the soles on the ground.
        z0 = stand(sim, self.q_nominal, self.config.drop_height_m)
        self.base_start = [0.0, 0.0, z0]
        self._initial_state = sim.save()
        # After restoreState, getContactPoints still lists the last step's contacts; a reset
        # therefore reports the readings taken here, before any step (no contact force yet).
        self._reset_raw = self.sense().copy()
        self._reset_st = self._st
        self._reset_kd = self._kd_now.copy()
        self.nominal_com_height = float(self._st.com[2]) - self.config.drop_height_m
        soles = self.measure()["soles"]
        #: What reward (4) compares the robot with (:class:`~.rewards.Nominal`).
        self.nominal = Nominal(com_height=self.nominal_com_height, weight_n=self.mass * GRAVITY,
                               omega=math.sqrt(GRAVITY / self.nominal_com_height),  # LIPM eigenfrequency (1/s)
                               stance0=(float(soles[1][0] - soles[0][0]), float(soles[1][1] - soles[0][1])))
        self._noise_std = self.config.obs_noise_std

    def _set_pose(self, q: np.ndarray, base_pos) -> None:
        self.sim.set_pose(q, base_pos)

    # ------------------------------------------------------------------ state
    # The robot's state and ground truth, for env.step and for code that drives the robot without it
    # (the engineered controller, capturability):
    def sense(self) -> np.ndarray:
        """Read the robot's state now (one sensing instant, :meth:`_grab` then :meth:`_row`): the raw
        47-vector the observation is made of; keeps the readings in ``self._st``."""
        raw = np.array(self._row(self._grab()))
        self._raw = raw
        return raw

    def _grab(self) -> tuple:
        """The PyBullet reads of one sensing instant, and what the next physics step needs of them:
        the joint states (``self._qqd_list``) and the ankle damping (``self._kd_now`` / ``self._kd_list``,
        from the contact normal forces). Returns the readings for :meth:`_row`.

        :meth:`step` grabs at every sensing instant but turns the readings into observation rows
        only after its last physics step, in one loop (:meth:`_row`)."""
        g = self.sim.grab()
        self._update_kd(g)
        return g

    def _update_kd(self, g: tuple) -> list[float]:
        """Keep the joint states of the readings ``g`` (``self._qqd_list``: the PD reads st[0], st[1])
        and set the ankle damping from their normal forces; returns the damping as a list."""
        self._qqd_list = g[0]
        thr = self.config.stance_force_n
        kd = self._kd_table[(g[5] > thr) + 2 * (g[6] > thr)]
        if self._kd_list is not kd[0]:  # the ankle damping changes (or was restored): update both views
            self._kd_list = kd[0]
            self._kd_now[:] = kd[1]
        return kd[0]

    def _row(self, grab: tuple) -> list[float]:
        """The raw 47 observation values (a list) of the readings ``grab`` of :meth:`_grab`; keeps the
        derived readings in ``self._st`` (what :meth:`measure` turns into ground truth).

        Scalar Python arithmetic on PyBullet's tuples: numpy's per-call overhead on 3-vectors would
        cost more than the arithmetic; the filter runs once per policy step on all rows."""
        self._st = st = self.sim.readings(grab)
        js, (cx, cy_, cz, cvx, cvy, cvz), _, _, _, bvel, bomg, ppos, _, (roll, pitch, yaw), sole_l, sole_r, torso, \
            (f_l, f_r), _ = st
        # positions relative to the pelvis, then velocities, all rotated into the local frame
        c_, s_ = math.cos(yaw), math.sin(yaw)
        px, py, pz = ppos
        bvx, bvy, bvz = bvel
        wx, wy, wz = bomg
        rx, ry = cx - px, cy_ - py
        tx, ty, tz = torso
        tx, ty = tx - px, ty - py
        lx, ly, lz = sole_l
        lx, ly = lx - px, ly - py
        qx, qy, qz = sole_r
        qx, qy = qx - px, qy - py
        w = self._inv_weight
        # layout: q, qd, pelvis v, pelvis w, roll, pitch, com v, com p, forces, torso, feet
        raw = [st[0] for st in js]
        raw += [st[1] for st in js]
        raw += (c_ * bvx + s_ * bvy, -s_ * bvx + c_ * bvy, bvz, c_ * wx + s_ * wy, -s_ * wx + c_ * wy, wz,
                roll, pitch, c_ * cvx + s_ * cvy, -s_ * cvx + c_ * cvy, cvz,
                c_ * rx + s_ * ry, -s_ * rx + c_ * ry, cz - pz, f_l * w, f_r * w,
                c_ * tx + s_ * ty, -s_ * tx + c_ * ty, tz - pz, c_ * lx + s_ * ly, -s_ * lx + c_ * ly, lz - pz,
                c_ * qx + s_ * qy, -s_ * qx + c_ * qy, qz - pz)
        return raw

    def measure(self) -> dict[str, Any]:
        """World-frame ground truth (CoM, velocities, soles, contacts) of the last readings, at the
        policy rate (:meth:`vpush_lib.sim.world.ValkyrieSim.measure`)."""
        return self.sim.measure(self._st)

    def _filtered(self, raw: np.ndarray) -> np.ndarray:
        if self._noise_std > 0:
            raw = raw + self.np_random.normal(0.0, self._noise_std, raw.shape)
        return self.filter(raw) if self.filter is not None else raw.copy()

    def _filtered_rows(self, rows: np.ndarray) -> np.ndarray:
        """The observation after the sensing instants ``rows`` (n x 47, in order; overwritten):
        noise per row, then the filter over all rows; the same numbers as :meth:`_filtered` row by row."""
        if self._noise_std > 0:
            rows += self.np_random.normal(0.0, self._noise_std, rows.shape)
        return self.filter.run(rows) if self.filter is not None else rows[-1].copy()

    def angular_momentum(self, m: dict[str, Any]) -> np.ndarray:
        """Centroidal angular momentum (kg m^2/s) of measurement ``m`` (:meth:`ValkyrieSim.angular_momentum`)."""
        return self.sim.angular_momentum(m)

    # ------------------------------------------------------------------ gym API
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        options = options or {}
        self.sim.restore(self._initial_state)
        self.t = 0.0
        self.q_target = self.q_nominal.copy()
        self._touched_down, self._flight_s = False, 0.0
        if self.config.obs_noise_max is not None:  # drawn only when set: other streams stay as they were
            self._noise_std = float(self.np_random.uniform(self.config.obs_noise_std, self.config.obs_noise_max))
        pushes = options.get("pushes", self.config.pushes)
        self.drop_start = False
        self.reference_start = bool(self._references is not None and "pushes" not in options
                                    and self.np_random.random() < self.config.reference_prob)
        if self.reference_start:
            return self._reset_to_reference()
        self.drop_start = bool(self.config.drop_prob > 0.0 and "pushes" not in options
                               and self.np_random.random() < self.config.drop_prob)
        if self.drop_start:
            return self._reset_to_drop()
        if isinstance(pushes, RandomPushSchedule):
            self._pushes = pushes.sample(self.np_random)
        else:
            self._pushes = list(pushes or [])
        for push in self._pushes:
            if not isinstance(push, Push):
                raise ParameterError(f"pushes must be Push objects, got {push!r}")
        raw = self._reset_raw.copy()
        self._st = self._reset_st
        self._qqd_list = [st[:2] for st in self._st.joints]
        self._kd_now[:] = self._reset_kd
        return self._start(raw)

    def _start(self, raw: np.ndarray):
        """Finish a reset from the raw observation ``raw`` of the start state: filter, ground truth."""
        self._kd_list = self._kd_now.tolist()
        m = self.measure()
        if self.filter is not None:
            self.filter.reset(raw)
        self._obs = raw
        self._last = m
        return np.clip(raw, -OBS_BOUND, OBS_BOUND).astype(np.float32), self.info(m, np.zeros(3), 0.0)

    def _reset_to_reference(self):
        """The rest of :meth:`reset` for a start from a drawn reference state (no push)."""
        state = reference_states.pick(self._references, self.np_random)
        reference_states.restore(self, state)
        self.q_target = np.clip(state["q"], self.lower, self.upper)
        self._pushes = []
        return self._start(self.sense().copy())

    def _reset_to_drop(self):
        """The rest of :meth:`reset` for a drop start: the standing pose ``U(0, drop_max_m]`` m higher
        than the configured start, at rest, no push."""
        h = float(self.config.drop_max_m * (1.0 - self.np_random.random()))
        base = [self.base_start[0], self.base_start[1], self.base_start[2] + self.config.drop_height_m + h]
        self._set_pose(self.q_nominal, base)
        self._kd_now[:] = self._reset_kd
        self._pushes = []
        return self._start(self.sense().copy())

    def step(self, action):
        a = np.array(action, dtype=float).reshape(-1)  # a copy: clipped in place below
        if a.shape != (11,):
            raise ParameterError(f"action must have 11 entries, got shape {np.shape(action)}")
        if not np.all(np.isfinite(a)):
            raise ParameterError("action contains NaN or inf")
        np.minimum(np.maximum(a, -1.0, out=a), 1.0, out=a)  # np.clip's values, without its Python wrapper
        q_prev = self.q_target
        q_cmd = np.minimum(np.maximum(self.q_nominal + self.action_scale * a, self.lower), self.upper)
        self.q_target = q_cmd if self.action_beta == 1.0 else q_prev + self.action_beta * (q_cmd - q_prev)
        ground_impulse = np.zeros(3)
        longest_flight = 0.0
        dt = self.dt
        # the PD reference of each substep: it ramps linearly from the last target to the new one
        # over ``target_ramp`` of the policy period (same arithmetic as ``prev + ramp * delta``)
        refs = q_prev + self._ramps * (self.q_target - q_prev)
        rows, track, sim = self._rows, self.track_ground, self.sim
        if sim.compiled and not track and self._sense_at[-1] and not self._push_within(self.t):
            # the same steps in compiled code: the rows and normal forces of every sensing step
            energy, g = sim.run_pd_compiled(refs, self._kp_list, self._kd_list, self._tau_max_list, self._kd_rule,
                                            self._qqd_list, self._sense_at, rows, self._forces)
            flight_clock = self._advance_flight_clock
            for fn in self._forces.tolist():
                f = flight_clock(fn)
                if f > longest_flight:
                    longest_flight = f
            self._update_kd(g)
            self._st = sim.readings(g)
            t = self.t
            for _ in range(self.substeps):
                t += dt
            self.t = t
        else:
            energy, longest_flight, ground_impulse = self._run_pd_interpreted(refs, track)
        self._raw = rows[-1].copy()
        self._obs = self._filtered_rows(rows)
        energy *= self.dt
        obs = self._obs
        m = self.measure()
        com_acc = (m["com_vel"] - self._last["com_vel"]) / (self.substeps * self.dt)
        self._last = m
        power = energy / (self.substeps * self.dt)
        rc = self.config.reward
        dq2 = float(np.sum((self.q_target - q_prev) ** 2)) if rc.w_smooth or rc.k_rate else 0.0
        reward, terms = self.reward(m, power, dq2)
        vx, vy, vz = self._st.com[3:]
        blown = not np.isfinite(obs).all() or max(abs(vx), abs(vy), abs(vz)) > 50.0
        fell = m["pelvis_pos"][2] < self.config.fall_height_m or m["body_contact"]
        limit = self.config.max_flight_s
        hopped = bool(limit is not None and longest_flight > limit + 1e-9)
        terminated = bool(blown or fell or hopped)
        truncated = bool(self.t >= self.config.episode_s - 1e-9) and not terminated
        info = self.info(m, com_acc, power)
        info.update(reward_terms=terms, ground_impulse=ground_impulse, fell=bool(fell), blown_up=bool(blown),
                    hopped=hopped, flight_s=longest_flight)
        if blown:
            obs = np.nan_to_num(obs, nan=0.0, posinf=0.0, neginf=0.0)
            reward = -1.0
        return np.clip(obs, -OBS_BOUND, OBS_BOUND).astype(np.float32), float(reward), terminated, truncated, info

    def _run_pd_interpreted(self, refs: np.ndarray, track: bool) -> tuple[float, float, np.ndarray]:
        """One policy step of the PD in Python (:meth:`ValkyrieSim.run_pd`), the pushes applied; fills
        ``self._rows``. Returns ``(sum of |tau qdot| over the steps, the longest flight (s), the
        ground impulse (N s, when ``track``))``."""
        grabs, rows, dt = [], self._rows, self.dt
        flight_clock, update_kd = self._advance_flight_clock, self._update_kd
        longest_flight, ground_impulse = 0.0, np.zeros(3)

        def on_sense(g):
            nonlocal longest_flight
            grabs.append(g)
            f = flight_clock(g[5:7])
            if f > longest_flight:
                longest_flight = f
            return update_kd(g)

        def on_step(g):  # the ground force of the latest readings (the rows are made as they come)
            nonlocal ground_impulse
            if g is not None:
                rows[len(grabs) - 1] = self._row(g)
            ground_impulse = ground_impulse + self.sim.ground_force(self._st.contacts) * dt

        energy, self.t, _ = self.sim.run_pd(refs, self._kp_list, self._kd_list, self._tau_max_list, self._qqd_list,
                                            self._sense_at, on_sense, self._pushes, self.t,
                                            on_step if track else None)
        if not track:
            row = self._row
            for i, g in enumerate(grabs):
                rows[i] = row(g)
        return energy, longest_flight, ground_impulse

    def _push_within(self, t: float) -> bool:
        """Whether a push acts at any physics step of the policy step that starts at ``t`` (s)."""
        if not self._pushes:
            return False
        dt = self.dt
        for _ in range(self.substeps):
            for push in self._pushes:
                if push.active(t):
                    return True
            t += dt
        return False

    def _advance_flight_clock(self, normal_force) -> float:
        """Advance the flight clock by one sensing period: the time (s) both feet have been unloaded
        (normal force < 1 N each) since the last contact, counted only once the robot has touched down."""
        if normal_force[0] >= 1.0 or normal_force[1] >= 1.0:
            self._touched_down, self._flight_s = True, 0.0
        elif self._touched_down:
            self._flight_s += 1.0 / self.config.sense_hz
        return self._flight_s

    def push_link(self, push: Push) -> None:
        """Apply ``push``'s force for one physics step at the CoM of its link (world frame)."""
        self.sim.push_link(push)

    def reward(self, m: dict[str, Any], power: float, dq2: float = 0.0) -> tuple[float, dict[str, float]]:
        """Reward (4) and its terms (:func:`vpush_lib.envs.rewards.reward`) for the ground truth ``m``
        (:meth:`measure`), the mean power ``power`` (W) and the squared change of the joint targets
        ``dq2`` (rad^2) this policy step, with the pelvis heading of the last sensing instant."""
        return reward_4(m, power, dq2, self.config.reward, self.nominal, self._st.pelvis_orn)

    def info(self, m: dict[str, Any], com_acc: np.ndarray, power: float) -> dict[str, Any]:
        """The ``info`` dict of :meth:`step` for measurement ``m``, CoM acceleration (m/s^2), power (W)."""
        return dict(
            t=self.t, com=m["com"].copy(), com_vel=m["com_vel"].copy(), com_acc=np.asarray(com_acc),
            cop=m["cop"], left_foot=m["soles"][0], right_foot=m["soles"][1],
            left_foot_vel=m["sole_vel"][0], right_foot_vel=m["sole_vel"][1],
            angular_momentum=self.angular_momentum(m) if self.config.ground_truth else np.zeros(3), contact=(m["normal_force"] > 1.0),
            contact_force=m["normal_force"].copy(), pelvis=m["pelvis_pos"], pelvis_quat=np.asarray(self._st.pelvis_orn),
            power=power,
            q=m["q"], q_target=self.q_target.copy(), push_active=any(pu.active(self.t) for pu in self._pushes),
            reference_start=self.reference_start,
            drop_start=self.drop_start,
        )

    # ------------------------------------------------------------------ the episode, read-only
    #: Integrate the ground's force at every physics step into ``info["ground_impulse"]`` (N s; else
    #: zeros): the interpreted PD loop, slower; for checking that a push changes the momentum by its impulse.
    track_ground: bool

    @property
    def pushes(self) -> tuple[Push, ...]:
        """This episode's pushes, drawn or given at :meth:`reset` (none after a reference or drop start)."""
        return tuple(self._pushes)

    @property
    def noise_std(self) -> float:
        """This episode's observation noise std per raw channel (its units): ``obs_noise_std``, or drawn
        from ``[obs_noise_std, obs_noise_max]`` at :meth:`reset`."""
        return self._noise_std

    @property
    def sensing_substeps(self) -> tuple[int, ...]:
        """The physics steps of one policy step (1-based) after which the state is sensed (``sense_hz``)."""
        return tuple(k + 1 for k, s in enumerate(self._sense_at) if s)

    @property
    def readings(self) -> Readings:
        """The readings of the last sensing instant (:class:`vpush_lib.sim.world.Readings`, world frame)."""
        return self._st

    @property
    def inertial_to_urdf(self) -> tuple[tuple[float, ...], tuple[float, ...]]:
        """``(position, quaternion)`` taking PyBullet's base (the pelvis inertial frame) to the pelvis URDF frame."""
        return self.sim.inertial_to_urdf

    #: What an episode changes besides the physics and the random generator (see :meth:`get_state`).
    EPISODE_ATTRS: tuple[str, ...] = ("t", "q_target", "_pushes", "_touched_down", "_flight_s", "_obs", "_last",
                                      "_st", "_qqd_list", "_kd_now", "_kd_list", "_raw", "reference_start",
                                      "drop_start", "_noise_std")

    def get_state(self) -> dict[str, Any]:
        """A picklable snapshot of the whole environment mid-episode: Bullet's world (positions,
        velocities, contact manifolds, as ``saveBullet`` bytes), the filter, the episode's Python
        state, the random generator and the push level. :meth:`set_state` on an environment of the
        same configuration continues as this one would after ``set_state`` of its own snapshot."""
        bullet = self.sim.get_state()
        python = {k: getattr(self, k) for k in self.EPISODE_ATTRS}
        if self.filter is not None:
            python.update(filter_x=self.filter.x, filter_y=self.filter.y)
        pushes = self.config.pushes
        return {"bullet": bullet, "python": copy.deepcopy(python),  # one deepcopy keeps shared arrays shared
                "np_random": copy.deepcopy(self.np_random.bit_generator.state),
                "max_impulse_ns": pushes.max_impulse_ns if isinstance(pushes, RandomPushSchedule) else None}

    def set_state(self, state: dict[str, Any]) -> None:
        """Restore a snapshot of :meth:`get_state` (same configuration; the push level included).

        ``saveBullet`` files hold no contact manifolds, so the manifolds are cleared first (as at a
        reset): restored onto any environment, fresh or the one that took it, a snapshot continues the
        same way. Against the environment that was never snapshotted, the first physics step after it
        differs by the solver's warm start (0.1 m/s in a joint velocity, ``tests/envs/test_env.py``)."""
        self.sim.set_state(state["bullet"])
        python = copy.deepcopy(state["python"])
        if self.filter is not None:
            self.filter.x, self.filter.y = python.pop("filter_x"), python.pop("filter_y")
        for k in self.EPISODE_ATTRS:
            setattr(self, k, python[k])
        rng = np.random.Generator(np.random.PCG64())
        rng.bit_generator.state = state["np_random"]
        self.np_random = rng
        if state.get("max_impulse_ns") is not None:
            self.set_max_impulse(state["max_impulse_ns"])

    def set_max_impulse(self, impulse_ns: float) -> None:
        """Curriculum hook: set the upper end of the random push schedule (N s)."""
        if not (math.isfinite(impulse_ns) and impulse_ns >= 0):
            raise ParameterError(f"impulse_ns must be >= 0, got {impulse_ns!r}")
        if isinstance(self.config.pushes, RandomPushSchedule):
            self.config.pushes.max_impulse_ns = float(impulse_ns)

    def render(self):
        if self.render_mode != "rgb_array":
            return None
        return self.sim.render(self._last["com"])

    def close(self):
        if getattr(self, "sim", None) is not None:
            self.sim.close()


def make_env(**kwargs: Any) -> ValkyriePushEnv:
    """Entry point of ``vpush/ValkyriePush-v0``."""
    return ValkyriePushEnv(**kwargs)


__all__ = ["ValkyriePushEnv", "EnvConfig", "OBS_LAYOUT", "OBS_DIM", "obs_slices",
           "make_env", "render_rgb", "PUSH_LINKS"]
