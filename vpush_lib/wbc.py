"""QP whole-body controller, eqs. (6)-(7) of the paper (Sec. III-C), on the locked Valkyrie.

Decision variables ``X = [qdd (17), tau (11), lambda (6 per foot)]``; the contact wrench
``lambda = [f_x, f_y, f_z, tau_x, tau_y, tau_z]`` acts at the sole centre, expressed in the
world-aligned frame there.

    min_X  sum_i w_i^2 |A_i X - b_i|^2 + eps |X|^2                                   (6)
    s.t.   M(q) qdd - S tau - J_c(q)^T lambda + h(q, qdot) = 0                       (7)
           per contact, in the sole frame: |f_x|, |f_y| <= mu f_z, f_z >= f_min,
           |tau_x| <= Y f_z, |tau_y| <= X f_z,
           tau_min <= tau_z <= tau_max with the paper's expressions (each absolute value split
           into its two linear halves, the wrench cone of Caron et al. 2015);
           |tau| <= Table I torques; a swing foot's wrench is zero.

Tasks: CoM acceleration (the MJMPC reference plus PD feedback), swing-foot acceleration, torso
orientation, posture, and the contact feet's zero acceleration ``J_c qdd + Jdot_c qdot = 0``.
The contact accelerations are a task of high weight, not an equality: with hip yaw locked the two
feet's yaw rows are linearly dependent, and a hard double-support equality would be rank-deficient.
The dense QP is solved by DAQP; an infeasible QP raises :class:`WBCInfeasible` and
:meth:`WholeBodyController.safe_torques` gives the fallback (gravity compensation plus posture PD).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from .limits import actuated_limits
from .robot import ACTUATED_JOINTS, SOLE_OFFSET, LockedModel, load_pinocchio, nominal_joint_vector

FEET = ("leftFoot", "rightFoot")


class WBCInfeasible(RuntimeError):
    """The QP had no solution (the message says which solver flag)."""


@dataclass
class WBCParams:
    """Weights, gains and contact parameters (SI units). Sole half-sizes X, Y from the 0.27 x 0.16 m box."""

    mu: float = 0.7
    half_length: float = 0.12   # X (m), a little inside the sole
    half_width: float = 0.07    # Y (m)
    f_min: float = 10.0         # N, unilateral margin
    w_com: float = 10.0
    w_contact: float = 100.0
    w_swing: float = 10.0
    w_torso: float = 3.0
    w_posture: float = 0.3
    eps: float = 1e-6
    kp_com: float = 60.0
    kd_com: float = 15.0
    kp_torso: float = 100.0
    kd_torso: float = 20.0
    kp_posture: float = 50.0
    kd_posture: float = 10.0
    kp_swing: float = 400.0
    kd_swing: float = 40.0


@dataclass
class State:
    """Pinocchio configuration ``q`` (18) and velocity ``v`` (17, base part in the base frame)."""

    q: np.ndarray
    v: np.ndarray


@dataclass
class Reference:
    """What the tasks track: CoM position/velocity/acceleration (world, m), swing foot (name and
    position/velocity/acceleration of its sole centre), contact feet."""

    com: np.ndarray
    com_vel: np.ndarray = field(default_factory=lambda: np.zeros(3))
    com_acc: np.ndarray = field(default_factory=lambda: np.zeros(3))
    contacts: tuple[str, ...] = FEET
    swing: str | None = None
    swing_pos: np.ndarray | None = None
    swing_vel: np.ndarray | None = None
    swing_acc: np.ndarray | None = None


class WholeBodyController:
    """Eqs. (6)-(7) for the 17-DoF locked model; one :meth:`solve` per 500 Hz tick."""

    def __init__(self, model: LockedModel, params: WBCParams | None = None):
        self.p = params or WBCParams()
        self.model, self.data = load_pinocchio(model)
        m = self.model
        self.nv = m.nv
        self.sole_ids = {}
        for foot in FEET:
            fid = m.getFrameId(foot)
            frame = m.frames[fid]
            placement = frame.placement * pin.SE3(np.eye(3), SOLE_OFFSET)
            self.sole_ids[foot] = m.addFrame(pin.Frame(foot + "Sole", frame.parentJoint, fid, placement,
                                                       pin.FrameType.OP_FRAME))
        self.data = m.createData()
        self.torso_id = m.getFrameId("torsoPitchLink")
        self.v_idx = np.array([m.idx_vs[m.getJointId(j)] for j in ACTUATED_JOINTS])
        self.q_idx = np.array([m.idx_qs[m.getJointId(j)] for j in ACTUATED_JOINTS])
        self.q_nominal = nominal_joint_vector()
        _, _, _, self.tau_max = actuated_limits()
        self.S = np.zeros((self.nv, 11))
        self.S[self.v_idx, np.arange(11)] = 1.0
        self.n_x = self.nv + 11 + 12
        self._cone = self._wrench_cone()
        self.last: dict | None = None
        self.tolerance = 1e-6  # largest constraint violation accepted from the solver

    # ---------------------------------------------------------------- constraints
    def _wrench_cone(self) -> np.ndarray:
        """Rows ``C w >= 0`` for a sole wrench ``w`` in the sole frame (Sec. III-C)."""
        mu, X, Y = self.p.mu, self.p.half_length, self.p.half_width
        rows = [
            [-1, 0, mu, 0, 0, 0], [1, 0, mu, 0, 0, 0],     # |f_x| <= mu f_z
            [0, -1, mu, 0, 0, 0], [0, 1, mu, 0, 0, 0],     # |f_y| <= mu f_z
            [0, 0, Y, -1, 0, 0], [0, 0, Y, 1, 0, 0],       # |tau_x| <= Y f_z
            [0, 0, X, 0, -1, 0], [0, 0, X, 0, 1, 0],       # |tau_y| <= X f_z
        ]
        # tau_z >= -mu (X + Y) f_z + |Y f_x - mu tau_x| + |X f_y - mu tau_y|
        # tau_z <=  mu (X + Y) f_z - |Y f_x + mu tau_x| - |X f_y + mu tau_y|
        for s1 in (-1, 1):
            for s2 in (-1, 1):
                rows.append([-s1 * Y, -s2 * X, mu * (X + Y), s1 * mu, s2 * mu, 1])
                rows.append([-s1 * Y, -s2 * X, mu * (X + Y), -s1 * mu, -s2 * mu, -1])
        return np.array(rows, dtype=float)

    # ---------------------------------------------------------------- terms
    def terms(self, s: State) -> dict:
        """Pinocchio terms: M, h, CoM Jacobian and drift, frame Jacobians and drifts (world-aligned)."""
        m, d = self.model, self.data
        pin.computeAllTerms(m, d, s.q, s.v)
        pin.updateFramePlacements(m, d)
        out = {"M": d.M.copy(), "h": d.nle.copy(), "com": d.com[0].copy(), "com_vel": d.vcom[0].copy(),
               "J_com": d.Jcom.copy()}
        pin.computeJointJacobiansTimeVariation(m, d, s.q, s.v)
        pin.centerOfMass(m, d, s.q, s.v, np.zeros(self.nv))
        out["com_drift"] = d.acom[0].copy()  # J_com_dot v
        rf = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        for name, fid in [*self.sole_ids.items(), ("torso", self.torso_id)]:
            J = pin.getFrameJacobian(m, d, fid, rf)
            a = pin.getFrameClassicalAcceleration(m, d, fid, rf)
            out[name] = (J, np.concatenate([a.linear, a.angular]), d.oMf[fid].copy())
        v_frame = {n: pin.getFrameVelocity(m, d, fid, rf) for n, fid in self.sole_ids.items()}
        out["sole_vel"] = {n: np.concatenate([v.linear, v.angular]) for n, v in v_frame.items()}
        out["torso_vel"] = pin.getFrameVelocity(m, d, self.torso_id, rf).angular.copy()
        return out

    # ---------------------------------------------------------------- QP
    def build(self, s: State, ref: Reference, t: dict | None = None):
        """Assemble ``(H, f, A_eq, b_eq, A_in, lb_in, lb_x, ub_x)`` of the QP and the tasks."""
        p, nv = self.p, self.nv
        t = t or self.terms(s)
        nq_, nt, nl = nv, 11, 12
        sl_q, sl_t = slice(0, nq_), slice(nq_, nq_ + nt)  # noqa: F841 - nl documents the layout
        # every task acts on qdd alone: accumulate H_qq = sum w^2 J^T J, f_q = -sum w^2 J^T (a_des - drift)
        Hq = np.zeros((nv, nv))
        fq = np.zeros(nv)

        def task(J, drift, a_des, w):
            w2 = w * w
            Hq[:] += w2 * (J.T @ J)
            fq[:] -= w2 * (J.T @ (a_des - drift))

        c_err = ref.com - t["com"]
        v_err = ref.com_vel - t["com_vel"]
        task(t["J_com"], t["com_drift"], ref.com_acc + p.kp_com * c_err + p.kd_com * v_err, p.w_com)
        for foot in ref.contacts:
            J, drift, _ = t[foot]
            task(J, drift, np.zeros(6), p.w_contact)
        if ref.swing is not None:
            J, drift, M = t[ref.swing]
            vel = t["sole_vel"][ref.swing]
            a_lin = (ref.swing_acc if ref.swing_acc is not None else 0) + p.kp_swing * (ref.swing_pos - M.translation) \
                + p.kd_swing * ((ref.swing_vel if ref.swing_vel is not None else 0) - vel[:3])
            a_ang = p.kp_swing * (-pin.log3(M.rotation)) - p.kd_swing * vel[3:]
            task(J, drift, np.concatenate([a_lin, a_ang]), p.w_swing)
        J, drift, M = t["torso"]
        a_torso = p.kp_torso * (-pin.log3(M.rotation)) - p.kd_torso * t["torso_vel"]
        task(J[3:], drift[3:], a_torso, p.w_torso)
        q_j = s.q[self.q_idx]
        v_j = s.v[self.v_idx]
        w2 = p.w_posture ** 2  # posture: qdd_j = K_p (q_nom - q) - K_d qdot on the actuated joints
        Hq[self.v_idx, self.v_idx] += w2
        fq[self.v_idx] -= w2 * (p.kp_posture * (self.q_nominal - q_j) - p.kd_posture * v_j)
        H = p.eps * np.eye(self.n_x)
        H[sl_q, sl_q] += Hq
        f = np.zeros(self.n_x)
        f[sl_q] = fq
        # (7): M qdd - S tau - J_c^T lambda = -h
        A_eq = np.zeros((nv, self.n_x))
        A_eq[:, sl_q] = t["M"]
        A_eq[:, sl_t] = -self.S
        for i, foot in enumerate(FEET):
            A_eq[:, nq_ + nt + 6 * i: nq_ + nt + 6 * i + 6] = -t[foot][0].T
        b_eq = -t["h"]
        # contact wrench cones in each sole frame, zero wrench on a swing foot
        A_in, lb_in = [], []
        lb_x = np.full(self.n_x, -1e9)
        ub_x = np.full(self.n_x, 1e9)
        lb_x[sl_t], ub_x[sl_t] = -self.tau_max, self.tau_max
        for i, foot in enumerate(FEET):
            cols = slice(nq_ + nt + 6 * i, nq_ + nt + 6 * i + 6)
            if foot in ref.contacts:
                R = t[foot][2].rotation
                Rb = np.zeros((6, 6))
                Rb[:3, :3] = R.T
                Rb[3:, 3:] = R.T
                rows = np.zeros((len(self._cone) + 1, self.n_x))
                rows[:-1, cols] = self._cone @ Rb
                rows[-1, cols] = (np.array([0, 0, 1, 0, 0, 0]) @ Rb)
                A_in.append(rows)
                lb_in.append(np.concatenate([np.zeros(len(self._cone)), [p.f_min]]))
            else:
                lb_x[cols] = 0.0
                ub_x[cols] = 0.0
        A_in = np.vstack(A_in) if A_in else np.zeros((0, self.n_x))
        lb_in = np.concatenate(lb_in) if lb_in else np.zeros(0)
        return H, f, A_eq, b_eq, A_in, lb_in, lb_x, ub_x, t

    def solve(self, s: State, ref: Reference) -> dict:
        """One tick: returns ``{"qdd", "tau", "wrench": {foot: 6-vector}, "terms"}``."""
        import daqp

        H, f, A_eq, b_eq, A_in, lb_in, lb_x, ub_x, t = self.build(s, ref)
        A = np.vstack([A_eq, A_in])
        bl = np.concatenate([lb_x, b_eq, lb_in])
        bu = np.concatenate([ub_x, b_eq, np.full(len(lb_in), 1e9)])
        sense = np.zeros(len(bl), dtype=np.int32)
        sense[self.n_x:self.n_x + len(b_eq)] = 5
        x, _, flag, _ = daqp.solve(H, f, A, bu, bl, sense)
        if flag < 1:
            raise WBCInfeasible(f"whole-body QP infeasible (DAQP exit flag {flag})")
        x = np.asarray(x)
        viol = max(float(np.max(np.abs(A_eq @ x - b_eq), initial=0.0)),
                   float(np.max(lb_in - A_in @ x, initial=0.0)) if len(lb_in) else 0.0,
                   float(np.max(lb_x - x, initial=0.0)), float(np.max(x - ub_x, initial=0.0)))
        if viol > self.tolerance:
            raise WBCInfeasible(f"whole-body QP returned a point that violates its constraints by {viol:.3g} "
                                f"(DAQP exit flag {flag}): no feasible torques for these tasks")
        nv = self.nv
        out = {"qdd": x[:nv], "tau": x[nv:nv + 11], "terms": t,
               "wrench": {foot: x[nv + 11 + 6 * i: nv + 17 + 6 * i] for i, foot in enumerate(FEET)}, "x": x}
        self.last = out
        return out

    def safe_torques(self, s: State) -> np.ndarray:
        """Fallback when the QP fails: gravity compensation plus the posture PD, within Table I."""
        g = pin.computeGeneralizedGravity(self.model, self.data, s.q)[self.v_idx]
        tau = g + 300.0 * (self.q_nominal - s.q[self.q_idx]) - 20.0 * s.v[self.v_idx]
        return np.clip(tau, -self.tau_max, self.tau_max)

    def com_of(self, s: State) -> np.ndarray:
        return pin.centerOfMass(self.model, self.data, s.q).copy()
