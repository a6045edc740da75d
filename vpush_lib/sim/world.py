"""The PyBullet world of the study: the locked Valkyrie on a plane, and what can be done to it.

:class:`ValkyrieSim` builds the world (a DIRECT client, the locked URDF of :mod:`.robot`, the
ground plane, joint and link ids, the base's inertial offset), reads it (:meth:`~ValkyrieSim.grab`:
the raw PyBullet readings of one sensing instant; :meth:`~ValkyrieSim.readings`: the world-frame
quantities derived from them, CoM, pelvis frame, soles, contact normal forces), measures ground
truth (:meth:`~ValkyrieSim.measure`: CoP, sole velocities, ground force, body contact;
:meth:`~ValkyrieSim.angular_momentum`), pushes (:meth:`~ValkyrieSim.push_link`), applies joint
torques and runs the explicit torque PD at the physics rate (:meth:`~ValkyrieSim.run_pd`), saves
and restores its state (``saveBullet`` bytes), renders and closes.

The gym environment (:class:`vpush_lib.envs.push_env.ValkyriePushEnv`) owns one as ``env.sim``
and adds spaces, observation layout, filter, resets and reward; the engineered controller drives
the same object directly. SI units, world frame; PyBullet's base is the pelvis *inertial* frame.

The hot paths are scalar Python on PyBullet's tuples: numpy's per-call overhead on 3-vectors and
11-vectors costs more than the arithmetic. The hottest, the PD and sensing between two policy
steps, also runs compiled (:attr:`ValkyrieSim.compiled`, the pybullet plugin ``pdloop.c``), with
the same server requests in the same order, hence the same trajectories to the bit.
"""

from __future__ import annotations

import contextlib
import os
import sys
import tempfile
from operator import itemgetter, mul
from typing import Any, NamedTuple

import numpy as np
import pybullet as p

from ..errors import ParameterError
from .constants import GRAVITY
from .pushes import Push
from .robot import ACTUATED_JOINTS, FEET, SOLE_OFFSET, locked_model

__all__ = ["Readings", "ValkyrieSim", "compiled_available", "compiled_module", "render_rgb"]

_QI = (0.0, 0.0, 0.0, 1.0)
_qdot = itemgetter(1)  # a joint state's velocity


class Readings(NamedTuple):
    """The world-frame quantities of one sensing instant (:meth:`ValkyrieSim.readings`), named; SI
    units, PyBullet's tuples as it returns them. A tuple underneath (cheap at 500 Hz), so it unpacks
    in this order."""

    joints: tuple  #: PyBullet's joint states of the 11 joints: (q (rad), qdot (rad/s), reaction, torque)
    com: list  #: [c_x, c_y, c_z, v_x, v_y, v_z]: the CoM (m) and its velocity (m/s)
    links: tuple  #: PyBullet's link states (with velocities) of every link
    base_pos: tuple  #: PyBullet's base (the pelvis inertial frame) position (m)
    base_orn: tuple  #: ... and quaternion (x, y, z, w)
    base_vel: tuple  #: base linear velocity (m/s)
    base_omega: tuple  #: base angular velocity (rad/s)
    pelvis_pos: tuple  #: the pelvis URDF frame's position (m)
    pelvis_orn: tuple  #: ... and quaternion
    rpy: tuple  #: (roll, pitch, yaw) of the pelvis (rad)
    sole_left: tuple  #: centre of the left sole (m)
    sole_right: tuple  #: centre of the right sole (m)
    torso: tuple  #: torso link position (m)
    normal_force: list  #: [f_left, f_right]: ground normal force on each foot (N)
    contacts: tuple  #: PyBullet's contact points of the robot with the ground plane


def compiled_module():
    """The compiled PD (``vpush_lib.sim.pdloop``) bound to the loaded pybullet, or None where it
    was not built (``pip install -e .`` builds it; it is optional) or pybullet's C API differs;
    ``VPUSH_INTERPRETED_PD=1`` also turns it off."""
    global _FASTPD
    if _FASTPD is None:
        _FASTPD = False
        if os.environ.get("VPUSH_INTERPRETED_PD", "") not in ("", "0"):
            return None
        try:
            from . import pdloop
            pdloop.bind(p.__file__, p.getAPIVersion())
            _FASTPD = pdloop
        except ImportError:
            pass
    return _FASTPD or None


_FASTPD = None


def compiled_available() -> bool:
    """Whether the compiled PD loop can run here (built, and pybullet's C API is the one it states)."""
    return compiled_module() is not None


@contextlib.contextmanager
def _quiet_stdout():
    """Silence C-level writes to stdout (file descriptor 1)."""
    sys.stdout.flush()
    saved = os.dup(1)
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, 1)
        yield
    finally:
        os.dup2(saved, 1)
        os.close(devnull)
        os.close(saved)


class ValkyrieSim:
    """The locked Valkyrie in a PyBullet DIRECT world (module docstring).

    Attributes (read-only after construction): ``client``, ``robot``, ``plane``, ``model`` (the
    :class:`~vpush_lib.sim.robot.LockedModel`), ``dt`` (s), ``joint_ids`` (ACTUATED_JOINTS order),
    ``link_index`` (link name -> PyBullet index, ``pelvis`` -1, ``torso`` the merged upper body),
    ``foot_ids``, ``torso_id``, ``n_links``, ``body_links`` (every link but the feet: they do not
    collide with the ground, their contact is read from their AABB), ``lower``/``upper`` (joint
    limits, rad), ``masses``, ``mass`` (kg), ``mass_fraction`` (list), ``inertia_diag``,
    ``base_inertial_pos``/``base_inertial_orn`` (pelvis URDF frame -> PyBullet base) and
    :attr:`inertial_to_urdf` (its inverse).
    """

    def __init__(self, valkyrie_dir: str | None = None, sim_hz: float = 500.0, solver_iterations: int = 50,
                 friction: float = 1.0, body_contact_z: float = 0.01):
        self.model = locked_model(valkyrie_dir)
        self.dt = 1.0 / sim_hz
        self.body_contact_z = body_contact_z  # m: a non-foot link whose AABB reaches below this touches the ground
        self.client = p.connect(p.DIRECT)
        c = self.client
        p.setGravity(0, 0, -GRAVITY, physicsClientId=c)
        p.setTimeStep(self.dt, physicsClientId=c)
        p.setPhysicsEngineParameter(numSolverIterations=solver_iterations, physicsClientId=c)
        self.plane = p.createMultiBody(0, p.createCollisionShape(p.GEOM_PLANE, physicsClientId=c),
                                       physicsClientId=c)
        flags = p.URDF_USE_INERTIA_FROM_FILE  # the locked file is merged already (robot.merge_fixed_links)
        with _quiet_stdout():
            self.robot = p.loadURDF(str(self.model.urdf_path), [0, 0, 1.2], flags=flags, physicsClientId=c)
        names = {}
        for j in range(p.getNumJoints(self.robot, physicsClientId=c)):
            info = p.getJointInfo(self.robot, j, physicsClientId=c)
            names[info[1].decode()] = j
            names["link:" + info[12].decode()] = j
        self.joint_ids = [names[j] for j in ACTUATED_JOINTS]
        self.n_links = p.getNumJoints(self.robot, physicsClientId=c)
        self.link_index = {k[5:]: v for k, v in names.items() if k.startswith("link:")}
        self.link_index["pelvis"] = -1
        self.link_index["torso"] = self.link_index["torsoPitchLink"]  # the upper body, merged
        self.foot_ids = [self.link_index[f] for f in FEET]
        self.torso_id = self.link_index["torso"]
        self.left_id, self.right_id = self.foot_ids
        self.all_links = list(range(self.n_links))
        self.sole_offset = SOLE_OFFSET.tolist()
        self.lower = np.array([p.getJointInfo(self.robot, j, physicsClientId=c)[8] for j in self.joint_ids])
        self.upper = np.array([p.getJointInfo(self.robot, j, physicsClientId=c)[9] for j in self.joint_ids])
        p.setJointMotorControlArray(self.robot, self.joint_ids, p.VELOCITY_CONTROL,
                                    forces=[0.0] * 11, physicsClientId=c)
        for link in [-1] + list(range(self.n_links)):
            p.changeDynamics(self.robot, link, linearDamping=0.0, angularDamping=0.0, physicsClientId=c)
        for link in self.foot_ids:
            p.changeDynamics(self.robot, link, lateralFriction=friction, physicsClientId=c)
        # Only the soles collide with the ground (the upper body alone is 49 convex meshes and
        # halves the physics rate); ground contact of any other link is detected from its AABB.
        self.body_links = [-1] + [i for i in range(self.n_links) if i not in self.foot_ids]
        for link in self.body_links:
            p.setCollisionFilterPair(self.robot, self.plane, link, -1, 0, physicsClientId=c)
        p.changeDynamics(self.plane, -1, lateralFriction=friction, physicsClientId=c)
        dyn = p.getDynamicsInfo(self.robot, -1, physicsClientId=c)
        self.base_inertial_pos, self.base_inertial_orn = dyn[3], dyn[4]
        self.inertial_to_urdf = p.invertTransform(dyn[3], dyn[4])
        self.masses = np.array([dyn[0]] + [p.getDynamicsInfo(self.robot, i, physicsClientId=c)[0]
                                           for i in range(self.n_links)])
        self.mass = float(self.masses.sum())
        self.mass_fraction = (self.masses / self.mass).tolist()
        self.inertia_diag = np.array([dyn[2]] + [p.getDynamicsInfo(self.robot, i, physicsClientId=c)[2]
                                                 for i in range(self.n_links)])
        self.u_index = [p.getJointInfo(self.robot, j, physicsClientId=c)[4] for j in self.joint_ids]
        self._slot = self._load_compiled()
        #: Whether :meth:`run_pd_compiled` may run (the compiled PD is loaded); set False to keep
        #: the interpreted loop (the trajectories are the same).
        self.compiled = self._slot is not None

    @property
    def slot(self) -> int | None:
        """The compiled PD's slot for this world (:mod:`vpush_lib.sim.pdloop`), or None where it is not loaded."""
        return self._slot

    def _load_compiled(self) -> int | None:
        """Load the compiled PD (a pybullet plugin) into this world; its slot, or None."""
        mod = compiled_module()
        if mod is None:
            return None
        with _quiet_stdout():
            plugin = p.loadPlugin(mod.__file__, "_vpush", physicsClientId=self.client)
        if plugin < 0:
            return None
        slot = mod.claim()
        pos, orn = self.inertial_to_urdf
        mod.configure(slot, self.robot, self.plane, self.joint_ids, self.u_index, self.all_links, self.left_id,
                      self.right_id, self.torso_id, self.mass_fraction, pos, orn, self.sole_offset,
                      1.0 / (self.mass * GRAVITY))
        return slot

    # ------------------------------------------------------------------ poses and states
    def set_pose(self, q, base_pos) -> None:
        """Pelvis URDF frame at ``base_pos``, pitched so that both soles are flat (sagittal chain
        ``pelvis pitch + hip + knee + ankle = 0``), joints at ``q`` (ACTUATED_JOINTS order), at rest."""
        c = self.client
        pitch = -float(q[2] + q[3] + q[4])
        base_orn = p.getQuaternionFromEuler([0.0, pitch, 0.0])
        pos, orn = p.multiplyTransforms(base_pos, base_orn, self.base_inertial_pos, self.base_inertial_orn)
        p.resetBasePositionAndOrientation(self.robot, pos, orn, physicsClientId=c)
        p.resetBaseVelocity(self.robot, [0, 0, 0], [0, 0, 0], physicsClientId=c)
        for j, qi in zip(self.joint_ids, q):
            p.resetJointState(self.robot, j, float(qi), 0.0, physicsClientId=c)

    def lift(self, height_m: float) -> None:
        """Move the whole robot ``height_m`` m straight up, its orientation and joint angles kept, at rest
        (base and joint velocities zeroed): the start of a drop."""
        c = self.client
        pos, orn = p.getBasePositionAndOrientation(self.robot, physicsClientId=c)
        p.resetBasePositionAndOrientation(self.robot, [pos[0], pos[1], pos[2] + float(height_m)], orn,
                                          physicsClientId=c)
        p.resetBaseVelocity(self.robot, [0, 0, 0], [0, 0, 0], physicsClientId=c)
        for j in self.joint_ids:
            q = p.getJointState(self.robot, j, physicsClientId=c)[0]
            p.resetJointState(self.robot, j, q, 0.0, physicsClientId=c)

    def sole_positions(self) -> np.ndarray:
        """The two sole centres (2 x 3, left then right), from forward kinematics now."""
        ls = p.getLinkStates(self.robot, self.foot_ids, computeForwardKinematics=1, physicsClientId=self.client)
        return np.array([p.multiplyTransforms(s[4], s[5], self.sole_offset, _QI)[0] for s in ls])

    def link_position(self, name: str) -> tuple[float, float, float]:
        """World position of the URDF frame of link ``name`` (a key of ``link_index``, not ``pelvis``)."""
        return p.getLinkState(self.robot, self.link_index[name], computeForwardKinematics=1,
                              physicsClientId=self.client)[4]

    def save(self) -> int:
        """An in-memory snapshot (``saveState``) for :meth:`restore`."""
        return p.saveState(physicsClientId=self.client)

    def restore(self, state_id: int) -> None:
        """Back to a snapshot of :meth:`save`, the contact manifolds cleared first (:meth:`clear_contacts`)."""
        self.clear_contacts()
        p.restoreState(state_id, physicsClientId=self.client)

    def clear_contacts(self) -> None:
        """Drop Bullet's persistent contact manifolds (their warm-start impulses survive
        ``restoreState`` and would make an episode depend on the one before it)."""
        c = self.client
        for link in self.foot_ids:
            p.setCollisionFilterPair(self.robot, self.plane, link, -1, 0, physicsClientId=c)
        p.performCollisionDetection(physicsClientId=c)
        for link in self.foot_ids:
            p.setCollisionFilterPair(self.robot, self.plane, link, -1, 1, physicsClientId=c)

    def get_state(self) -> bytes:
        """Bullet's world (positions, velocities, as ``saveBullet`` bytes)."""
        fd, path = tempfile.mkstemp(suffix=".bullet")
        os.close(fd)
        try:
            p.saveBullet(path, physicsClientId=self.client)
            with open(path, "rb") as fh:
                return fh.read()
        finally:
            os.unlink(path)

    def set_state(self, bullet: bytes) -> None:
        """Restore :meth:`get_state` bytes; the contact manifolds are cleared first (``saveBullet``
        files hold none), so a snapshot continues the same way on any world of the same build."""
        self.clear_contacts()
        fd, path = tempfile.mkstemp(suffix=".bullet")
        try:
            with os.fdopen(fd, "wb") as fh:
                fh.write(bullet)
            p.restoreState(fileName=path, physicsClientId=self.client)
        finally:
            os.unlink(path)

    def robot_state(self) -> dict[str, np.ndarray]:
        """Base (inertial frame) pose and velocity and the 11 joints: ``base_pos``, ``base_orn``,
        ``base_lin``, ``base_ang``, ``q``, ``qd``."""
        c, rob = self.client, self.robot
        pos, orn = p.getBasePositionAndOrientation(rob, physicsClientId=c)
        lin, ang = p.getBaseVelocity(rob, physicsClientId=c)
        js = p.getJointStates(rob, self.joint_ids, physicsClientId=c)
        return {"base_pos": np.array(pos), "base_orn": np.array(orn), "base_lin": np.array(lin),
                "base_ang": np.array(ang), "q": np.array([s[0] for s in js]), "qd": np.array([s[1] for s in js])}

    def set_robot_state(self, state: dict[str, np.ndarray]) -> None:
        """The inverse of :meth:`robot_state`."""
        c, rob = self.client, self.robot
        p.resetBasePositionAndOrientation(rob, state["base_pos"].tolist(), state["base_orn"].tolist(),
                                          physicsClientId=c)
        p.resetBaseVelocity(rob, state["base_lin"].tolist(), state["base_ang"].tolist(), physicsClientId=c)
        for j, q, qd in zip(self.joint_ids, state["q"].tolist(), state["qd"].tolist()):
            p.resetJointState(rob, j, q, qd, physicsClientId=c)

    # ------------------------------------------------------------------ sensing
    def joint_states(self) -> tuple:
        """PyBullet's joint states now, ``(q, qdot, reaction, torque)`` per actuated joint."""
        return p.getJointStates(self.robot, self.joint_ids, physicsClientId=self.client)

    def pelvis_state(self) -> tuple:
        """``(position, quaternion, R (3 x 3 array), linear velocity, angular velocity)`` of the
        pelvis URDF frame now (the velocities are the base's, i.e. at its inertial origin; world frame)."""
        c, rob = self.client, self.robot
        bpos, born = p.getBasePositionAndOrientation(rob, physicsClientId=c)
        bvel, bomg = p.getBaseVelocity(rob, physicsClientId=c)
        ppos, porn = p.multiplyTransforms(bpos, born, *self.inertial_to_urdf)
        R = np.array(p.getMatrixFromQuaternion(porn)).reshape(3, 3)
        return ppos, porn, R, bvel, bomg

    def foot_force(self, i: int) -> float:
        """Normal ground force (N) on foot ``i`` (0 left, 1 right) from the last physics step."""
        return float(sum(cp[9] for cp in p.getContactPoints(self.robot, self.plane, self.foot_ids[i],
                                                             physicsClientId=self.client)))

    def grab(self) -> tuple:
        """The PyBullet reads of one sensing instant: ``(joint states, base pose, base velocity,
        link states (with velocities), contact points, left normal force, right normal force)``."""
        c, rob = self.client, self.robot
        js = p.getJointStates(rob, self.joint_ids, physicsClientId=c)
        base = p.getBasePositionAndOrientation(rob, physicsClientId=c)
        vel = p.getBaseVelocity(rob, physicsClientId=c)
        ls = p.getLinkStates(rob, self.all_links, computeLinkVelocity=1, computeForwardKinematics=1,
                             physicsClientId=c)
        contacts = p.getContactPoints(rob, self.plane, physicsClientId=c)
        left = self.left_id
        f_l = f_r = 0.0
        for cp in contacts:
            if cp[3] == left:
                f_l += cp[9]
            else:
                f_r += cp[9]
        return js, base, vel, ls, contacts, f_l, f_r

    def readings(self, grab: tuple) -> Readings:
        """The world-frame quantities (:class:`Readings`) of the readings ``grab`` of :meth:`grab`:
        CoM and its velocity (mass-weighted over the base and the 11 links), pelvis frame and
        angles, sole centres, torso, normal forces."""
        js, (bpos, born), (bvel, bomg), ls, contacts, f_l, f_r = grab
        # CoM position and velocity: mass-weighted sums over the base and the 11 links
        mf = self.mass_fraction
        m0 = mf[0]
        cx, cy, cz = m0 * bpos[0], m0 * bpos[1], m0 * bpos[2]
        cvx, cvy, cvz = m0 * bvel[0], m0 * bvel[1], m0 * bvel[2]
        for mi, st in zip(mf[1:], ls):
            (x, y, z), (vx, vy, vz) = st[0], st[6]
            cx += mi * x
            cy += mi * y
            cz += mi * z
            cvx += mi * vx
            cvy += mi * vy
            cvz += mi * vz
        mt = p.multiplyTransforms
        ppos, porn = mt(bpos, born, *self.inertial_to_urdf)
        rpy = p.getEulerFromQuaternion(porn)
        fl, fr = ls[self.left_id], ls[self.right_id]
        sole = self.sole_offset
        sole_l = mt(fl[4], fl[5], sole, _QI)[0]
        sole_r = mt(fr[4], fr[5], sole, _QI)[0]
        return Readings(js, [cx, cy, cz, cvx, cvy, cvz], ls, bpos, born, bvel, bomg, ppos, porn, rpy, sole_l, sole_r,
                        ls[self.torso_id][4], [f_l, f_r], contacts)

    def measure(self, st: Readings) -> dict[str, Any]:
        """World-frame ground truth of the readings ``st`` of :meth:`readings`: joints, CoM and its
        velocity, pelvis, soles and their velocities, torso roll and pitch, normal forces, ground
        force, CoP (NaN without load) and upper-body ground contact (now)."""
        js, com, ls, bpos, born, bvel, bomg, ppos, _, rpy, sole_l, sole_r, torso, fn, contacts = st
        m = dict(q=np.array([s[0] for s in js]), qd=np.array([s[1] for s in js]), com=np.array(com[:3]),
                 com_vel=np.array(com[3:]), ls=ls, base_pos=bpos,
                 base_orn=born, pelvis_pos=np.array(ppos), pelvis_vel=np.array(bvel),
                 pelvis_omega=np.array(bomg), roll=rpy[0], pitch=rpy[1], yaw=rpy[2],
                 soles=np.array([sole_l, sole_r]), torso_pos=np.array(torso),
                 normal_force=np.array(fn), contacts=contacts)
        sole_vel = []
        for fid, sole in zip(self.foot_ids, (sole_l, sole_r)):
            s = ls[fid]
            (vx, vy, vz), (wx, wy, wz) = s[6], s[7]
            rx, ry, rz = sole[0] - s[0][0], sole[1] - s[0][1], sole[2] - s[0][2]
            sole_vel.append((vx + wy * rz - wz * ry, vy + wz * rx - wx * rz, vz + wx * ry - wy * rx))
        t_roll, t_pitch, _ = p.getEulerFromQuaternion(ls[self.torso_id][5])
        fx, fy, fz, cop = self._ground_force(contacts)
        fsum = fn[0] + fn[1]
        m.update(body_contact=self.body_contact(), sole_vel=np.array(sole_vel), torso_rp=(t_roll, t_pitch),
                 ground_force=np.array([fx, fy, fz]),
                 cop=np.array(cop) / fsum if fsum > 1e-6 else np.full(3, np.nan))
        return m

    def _ground_force(self, contacts) -> tuple:
        """Total ground force (x, y, z) of ``contacts`` and the normal-force-weighted sum of the
        feet's contact positions."""
        fx = fy = fz = cx = cy = cz = 0.0
        feet = self.foot_ids
        for cp in contacts:
            n, n1, n2 = cp[7], cp[11], cp[13]
            f0, f1, f2 = cp[9], cp[10], cp[12]
            fx += f0 * n[0] + f1 * n1[0] + f2 * n2[0]
            fy += f0 * n[1] + f1 * n1[1] + f2 * n2[1]
            fz += f0 * n[2] + f1 * n1[2] + f2 * n2[2]
            if cp[3] in feet:
                cx += f0 * cp[6][0]
                cy += f0 * cp[6][1]
                cz += f0 * cp[6][2]
        return fx, fy, fz, (cx, cy, cz)

    def ground_force(self, contacts) -> np.ndarray:
        """Total ground force (N, world frame) of the contact points ``contacts``."""
        fx, fy, fz, _ = self._ground_force(contacts)
        return np.array([fx, fy, fz])

    def body_contact(self) -> bool:
        """Whether a link other than the feet touches the ground now (its AABB below ``body_contact_z``)."""
        z = self.body_contact_z
        if self.compiled:  # one request for every link
            return min(_FASTPD.aabb_bottoms(self._slot, self.body_links)) < z
        aabb, c, rob = p.getAABB, self.client, self.robot
        for link in self.body_links:
            if aabb(rob, link, physicsClientId=c)[0][2] < z:
                return True
        return False

    def angular_momentum(self, m: dict[str, Any]) -> np.ndarray:
        """Centroidal angular momentum (kg m^2/s) of measurement ``m`` of :meth:`measure`:
        sum m_i (r_i - c) x (v_i - v_c) + R_i I_i R_i^T w_i."""
        pv = np.array([tuple(m["base_pos"]) + tuple(m["pelvis_vel"])] + [st[0] + st[6] for st in m["ls"]])
        r = pv[:, :3] - m["com"]
        v = pv[:, 3:] - m["com_vel"]
        L = (self.masses[:, None] * np.cross(r, v)).sum(axis=0)
        orns = [m["base_orn"]] + [s[1] for s in m["ls"]]
        omegas = [m["pelvis_omega"]] + [np.asarray(s[7]) for s in m["ls"]]
        for orn, w, inertia in zip(orns, omegas, self.inertia_diag):
            Rl = np.array(p.getMatrixFromQuaternion(orn)).reshape(3, 3)
            L += Rl @ (np.asarray(inertia) * (Rl.T @ w))
        return L

    # ------------------------------------------------------------------ acting
    def push_link(self, push: Push) -> None:
        """Apply ``push``'s force for the next physics step at the CoM of its link (world frame)."""
        idx = self.link_index[push.link]
        if idx == -1:
            com = p.getBasePositionAndOrientation(self.robot, physicsClientId=self.client)[0]
        else:
            com = p.getLinkState(self.robot, idx, computeForwardKinematics=1, physicsClientId=self.client)[0]
        p.applyExternalForce(self.robot, idx, push.force.tolist(), com, p.WORLD_FRAME, physicsClientId=self.client)

    def apply_torques(self, tau) -> None:
        """Joint torques (N m, ACTUATED_JOINTS order) for the next physics step."""
        p.setJointMotorControlArray(self.robot, self.joint_ids, p.TORQUE_CONTROL, forces=tau,
                                    physicsClientId=self.client)

    def step(self) -> None:
        """One physics step (``dt``)."""
        p.stepSimulation(physicsClientId=self.client)

    def run_pd(self, refs, kp, kd, tau_max, js, sense_at, on_sense, pushes=(), t: float = 0.0,
               on_step=None) -> tuple[float, float, tuple]:
        """The explicit torque PD at the physics rate, one physics step per row of ``refs``:
        ``tau = K_p (ref - q) - K_d qdot`` clipped to ``+-tau_max``, from the joint states of the
        step before (``js`` for the first), the active ``pushes`` applied, then ``stepSimulation``.

        ``kp``, ``kd``, ``tau_max`` and each row of ``refs`` are lists of 11 floats. Where
        ``sense_at`` is true, ``on_sense(grab)`` gets the readings of :meth:`grab` after the step
        and returns the damping (a list) of the steps that follow; ``on_step(grab or None)``, if
        given, runs after every step. Returns ``(sum over steps of sum_j |tau_j qdot_j|,
        the time t after the steps, the last joint states)``.

        Scalar Python: 11 joints are cheaper than numpy's per-call overhead."""
        if isinstance(refs, np.ndarray):
            refs = refs.tolist()
        c, rob, ids = self.client, self.robot, self.joint_ids
        dt = self.dt
        set_motors, torque_mode = p.setJointMotorControlArray, p.TORQUE_CONTROL
        step_sim, joint_states, grab, push_link, qdot = p.stepSimulation, p.getJointStates, self.grab, self.push_link, _qdot
        power = 0.0
        for ref, sense in zip(refs, sense_at):
            tau = [tm if (u := kp_i * (r_i - st[0]) - kd_i * st[1]) > tm else (-tm if u < -tm else u)
                   for kp_i, kd_i, tm, r_i, st in zip(kp, kd, tau_max, ref, js)]
            power += sum(map(abs, map(mul, tau, map(qdot, js))))
            set_motors(rob, ids, torque_mode, forces=tau, physicsClientId=c)
            if pushes:
                for push in pushes:
                    if push.active(t):
                        push_link(push)
            step_sim(physicsClientId=c)
            t += dt
            if sense:
                g = grab()
                js = g[0]
                kd = on_sense(g)
            else:
                g = None
                js = joint_states(rob, ids, physicsClientId=c)
            if on_step is not None:
                on_step(g)
        return power, t, js

    def run_pd_compiled(self, refs: np.ndarray, kp, kd, tau_max, kd_rule, js, sense_at, rows: np.ndarray,
                        forces: np.ndarray) -> tuple[float, tuple]:
        """:meth:`run_pd` in compiled code (needs :attr:`compiled`), for steps with no push acting:
        the same torques, the same physics steps, the same readings, to the bit.

        ``refs`` is an n x 11 float64 array. The damping follows ``kd_rule = (table, stance_force_n)``:
        after each sensing step it is row ``(f_left > stance_force_n) + 2 (f_right > stance_force_n)``
        of ``table`` (4 x 11 floats, flat). At the i-th sensing step ``rows[i]`` gets the 47 raw
        observation values of :class:`~vpush_lib.envs.push_env.ValkyriePushEnv` (``_row``'s layout and
        arithmetic) and ``forces[i]`` the feet's normal forces (N). Returns ``(sum over steps of
        sum_j |tau_j qdot_j|, the readings of :meth:`grab` at the last sensing step)``."""
        table, thr = kd_rule
        if refs.dtype != np.float64 or not refs.flags.c_contiguous:
            refs = np.ascontiguousarray(refs, dtype=np.float64)
        for name, buf in (("rows", rows), ("forces", forces)):
            if buf.dtype != np.float64 or not buf.flags.c_contiguous:
                raise ParameterError(f"run_pd_compiled: {name} must be a C-contiguous float64 array, got dtype {buf.dtype} "
                                     f"(contiguous: {buf.flags.c_contiguous})")
        power, _, last = _FASTPD.run(self._slot, refs, kp, kd, tau_max, table, thr, js, sense_at, rows, forces)
        return power, last

    # ------------------------------------------------------------------ output
    def render(self, target, width: int = 320, height: int = 320, yaw: float = 50.0) -> np.ndarray:
        """An RGB image of the world, looking at ``target`` (see :func:`render_rgb`)."""
        return render_rgb(self.client, target, width, height, yaw)

    def close(self) -> None:
        if getattr(self, "client", None) is not None and p.isConnected(self.client):
            p.disconnect(self.client)
        self.client = None


def render_rgb(client: int, target, width: int = 320, height: int = 320, yaw: float = 50.0) -> np.ndarray:
    """An RGB image (H x W x 3, uint8) from PyBullet's offline TinyRenderer."""
    view = p.computeViewMatrixFromYawPitchRoll(list(target), 3.0, yaw, -15, 0, 2, physicsClientId=client)
    proj = p.computeProjectionMatrixFOV(50, width / height, 0.1, 20, physicsClientId=client)
    img = p.getCameraImage(width, height, view, proj, renderer=p.ER_TINY_RENDERER, physicsClientId=client)
    return np.reshape(np.asarray(img[2], dtype=np.uint8), (height, width, 4))[:, :, :3]
