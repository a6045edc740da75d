"""QP whole-body controller, eqs. (6)-(7) of the paper (Sec. III-C), on the locked Valkyrie.

Decision variables of eq. (6) ``X = [qdd (17), tau (11), lambda (6 per foot)]``; the contact
wrench ``lambda = [f_x, f_y, f_z, tau_x, tau_y, tau_z]`` acts at the sole centre, expressed in the
world-aligned frame there.

    min_X  sum_i w_i^2 |A_i X - b_i|^2 + eps |X|^2                                   (6)
    s.t.   M(q) qdd - S tau - J_c(q)^T lambda + h(q, qdot) = 0                       (7)

The 11 actuated rows of (7) give ``tau = (M qdd + h - J_c^T lambda)_a`` exactly, so the QP is
solved in ``x = [qdd, lambda]`` (29 variables): the 6 floating-base rows of (7) stay equalities
and the torque limits become rows on ``x``. Same optimum, a third fewer variables, and ``tau``
satisfies (7) to rounding by construction.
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

import daqp
import numpy as np
import pinocchio as pin

from ..sim.limits import actuated_limits
from ..sim.robot import ACTUATED_JOINTS, SOLE_OFFSET, LockedModel, load_pinocchio, nominal_joint_vector

__all__ = ["FEET", "WBCInfeasible", "WBCParams", "State", "Reference", "WholeBodyController"]

FEET = ("leftFoot", "rightFoot")


class WBCInfeasible(RuntimeError):
    """The QP had no solution (the message says which solver flag)."""


@dataclass
class WBCParams:
    """Weights, gains and contact parameters (SI units). Sole half-sizes X, Y from the 0.27 x 0.16 m box.

    The posture task asks ``qdd_j = K_p (q_nom - q) - K_d qdot`` of every joint at weight
    ``w_posture``. A stiffness ``K_p > 0`` pulls towards the nominal joints, whose CoM height and
    stance are those of the start: after a step (a wider stance) or at any other height target the
    pull is inconsistent with the CoM task, and the weighted least squares (6) settles where the
    two balance, off the CoM target. With the default ``K_p = 50`` the engineered controller rested
    13-15 mm below its height target after a step (the QP gave a CoM acceleration of 0.001 of the
    0.35 m/s^2 its CoM task asked; with ``w_posture`` = 1e-3 at the same state, all of it). With
    ``K_p = 0`` the posture rows are a joint damping and a regulariser of the redundant directions:
    at rest they ask nothing, and the CoM task's reference is met at steady state (test_wbc).
    The max impulse of the engineered controller is unchanged by it (data/results/wbc_eval.json)."""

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
    kp_posture: float = 0.0     # 1/s^2; 0: the posture rows damp the joints and bias no state at rest (below)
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
        self._cone = self._wrench_cone()
        self.last: dict | None = None
        self._setup()
        self.tolerance = 1e-6  # largest constraint violation accepted from the solver

    def _setup(self) -> None:
        """Preallocate the QP of :meth:`build` (its sparsity pattern does not change).

        Internally the joints are in pinocchio's velocity order (floating base ``0:6``, then the
        joints ``6:nv``), so every block is a contiguous slice; ``tau`` is permuted to
        ``ACTUATED_JOINTS`` order only on output."""
        nv = self.nv
        if sorted(self.v_idx.tolist()) != list(range(6, nv)) or sorted(self.q_idx.tolist()) != list(range(7, nv + 1)):
            raise ValueError("expected a free-flyer base followed by the 11 actuated joints")
        self._act = self.v_idx - 6                     # pinocchio joint slot of each ACTUATED_JOINTS entry
        self._q_nom_pin = np.zeros(nv - 6)
        self._q_nom_pin[self._act] = self.q_nominal
        self._tau_max_pin = np.zeros(nv - 6)
        self._tau_max_pin[self._act] = self.tau_max
        self.n_x = nv + 12
        self._cone_fz = np.vstack([self._cone, [0, 0, 1, 0, 0, 0]])
        self._cone_lb = np.concatenate([np.zeros(len(self._cone)), [self.p.f_min]])
        nc = len(self._cone_fz)
        n_rows = nv + 2 * nc
        self._A = np.zeros((n_rows, self.n_x))
        self._lo = np.zeros(self.n_x + n_rows)
        self._hi = np.zeros(self.n_x + n_rows)
        self._z = np.zeros(self.n_x + n_rows)
        self._sense = np.zeros(self.n_x + n_rows, dtype=np.int32)
        self._sense[self.n_x:self.n_x + 6] = 5  # equality rows
        self._H = np.zeros((self.n_x, self.n_x))
        self._H_eps = self.p.eps * np.eye(self.n_x)
        self._f = np.zeros(self.n_x)
        # the weighted task stack W qdd ~ r: posture (fixed rows), CoM, contacts, swing, torso
        n_post = nv - 6
        self._W = np.zeros((n_post + 3 + 12 + 6 + 3, nv))
        self._W[np.arange(n_post), 6 + np.arange(n_post)] = self.p.w_posture
        self._r = np.zeros(len(self._W))
        self._Rb = np.zeros((6, 6))
        self._zero_v = np.zeros(nv)
        self._frames = [*self.sole_ids.items(), ("torso", self.torso_id)]
        self._tmp = np.zeros(self.n_x + n_rows)
        self._bounds_for = None  # the contact set the contact-dependent bounds in _lo, _hi were set for
        n_x = self.n_x
        self._hi[n_x + nv:] = 1e9  # the cone rows' upper bounds never change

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
        """Pinocchio terms: M, h, CoM Jacobian and drift, frame Jacobians and drifts (world-aligned).

        ``computeAllTerms`` gives M, h = C qdot + g, the joint Jacobians and the CoM; a forward
        pass with ``qdd = 0`` gives the drifts ``Jdot qdot`` (frames and CoM). Arrays ``M``, ``h``,
        ``com``, ``com_vel``, ``J_com``, ``com_drift`` are views into pinocchio's data, valid until
        the next call. Per frame: ``(J (6 x nv), Jdot qdot (6), placement)``, motion as [linear; angular]."""
        m, d = self.model, self.data
        pin.computeAllTerms(m, d, s.q, s.v)
        out = {"M": d.M, "h": d.nle, "com": d.com[0], "com_vel": d.vcom[0], "J_com": d.Jcom}
        pin.forwardKinematics(m, d, s.q, s.v, self._zero_v)
        pin.centerOfMass(m, d, pin.KinematicLevel.ACCELERATION, False)
        pin.updateFramePlacements(m, d)
        out["com_drift"] = d.acom[0]  # J_com_dot v
        rf = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        jac, acc, vel = pin.getFrameJacobian, pin.getFrameClassicalAcceleration, pin.getFrameVelocity
        sole_vel = {}
        for name, fid in self._frames:
            out[name] = (jac(m, d, fid, rf), acc(m, d, fid, rf).vector, d.oMf[fid])
            sole_vel[name] = vel(m, d, fid, rf).vector
        out["torso_vel"] = sole_vel.pop("torso")[3:]
        out["sole_vel"] = sole_vel
        return out

    # ---------------------------------------------------------------- QP
    def build(self, s: State, ref: Reference, t: dict | None = None):
        """Assemble the QP in ``x = [qdd, lambda]``: ``(H, f, A, lo, hi, t)`` with
        ``lo <= [x; A x] <= hi`` (DAQP's layout: simple bounds on x, then the rows of A: the 6
        floating-base rows of (7) as equalities, 11 torque limits, then each contact foot's wrench
        cone and ``f_z >= f_min``). All are buffers reused by the next call.

        Tasks act on ``qdd`` alone: with the weighted stack ``W qdd ~ r`` (rows ``w_i J_i`` and
        ``w_i (a_i,des - Jdot_i qdot)``), ``H_qq = W^T W + eps I`` and ``f_q = -W^T r``."""
        p, nv = self.p, self.nv
        t = t or self.terms(s)
        W, r = self._W, self._r
        # posture: qdd_j = K_p (q_nom - q) - K_d qdot on the actuated joints (rows fixed in W)
        k = nv - 6
        r[:k] = p.w_posture * (p.kp_posture * (self._q_nom_pin - s.q[7:]) - p.kd_posture * s.v[6:])

        def task(J, drift, a_des, w):
            nonlocal k
            n = len(drift)
            np.multiply(J, w, out=W[k:k + n])
            np.subtract(a_des, drift, out=r[k:k + n])
            r[k:k + n] *= w
            k += n

        task(t["J_com"], t["com_drift"],
             ref.com_acc + p.kp_com * (ref.com - t["com"]) + p.kd_com * (ref.com_vel - t["com_vel"]), p.w_com)
        for foot in ref.contacts:
            J, drift, _ = t[foot]
            task(J, drift, 0.0, p.w_contact)
        if ref.swing is not None:
            J, drift, M = t[ref.swing]
            vel = t["sole_vel"][ref.swing]
            a_lin = (ref.swing_acc if ref.swing_acc is not None else 0) + p.kp_swing * (ref.swing_pos - M.translation) \
                + p.kd_swing * ((ref.swing_vel if ref.swing_vel is not None else 0) - vel[:3])
            a_ang = p.kp_swing * (-pin.log3(M.rotation)) - p.kd_swing * vel[3:]
            task(J, drift, np.concatenate([a_lin, a_ang]), p.w_swing)
        J, drift, M = t["torso"]
        task(J[3:], drift[3:], p.kp_torso * (-pin.log3(M.rotation)) - p.kd_torso * t["torso_vel"], p.w_torso)
        Wk = W[:k]
        H, f = self._H, self._f
        np.copyto(H, self._H_eps)
        H[:nv, :nv] += Wk.T @ Wk
        np.matmul(r[:k], Wk, out=f[:nv])
        f[:nv] *= -1.0
        # (7): [M, -J_c^T] x = S tau - h; floating-base rows = -h, actuated rows within Table I
        A, lo, hi, n_x = self._A, self._lo, self._hi, self.n_x
        h = t["h"]
        A[:nv, :nv] = t["M"]
        np.negative(t[FEET[0]][0].T, out=A[:nv, nv:nv + 6])
        np.negative(t[FEET[1]][0].T, out=A[:nv, nv + 6:nv + 12])
        contacts = tuple(ref.contacts)
        bounds_set = self._bounds_for == contacts  # simple bounds and cone lower bounds depend on the contacts only
        if not bounds_set:
            lo[:n_x], hi[:n_x] = -1e9, 1e9
        np.negative(h[:6], out=lo[n_x:n_x + 6])
        hi[n_x:n_x + 6] = lo[n_x:n_x + 6]
        np.subtract(-self._tau_max_pin, h[6:], out=lo[n_x + 6:n_x + nv])
        np.subtract(self._tau_max_pin, h[6:], out=hi[n_x + 6:n_x + nv])
        nc = len(self._cone_fz)
        Rb = self._Rb
        for i, foot in enumerate(FEET):
            r0, c0 = nv + i * nc, nv + 6 * i
            if foot in contacts:
                Rt = t[foot][2].rotation.T  # world -> sole
                Rb[:3, :3] = Rt
                Rb[3:, 3:] = Rt
                np.matmul(self._cone_fz, Rb, out=A[r0:r0 + nc, c0:c0 + 6])
                if not bounds_set:
                    lo[n_x + r0:n_x + r0 + nc] = self._cone_lb
            elif not bounds_set:
                A[r0:r0 + nc, c0:c0 + 6] = 0.0
                lo[n_x + r0:n_x + r0 + nc] = -1e9  # an empty row; the swing wrench is zero
                lo[c0:c0 + 6] = hi[c0:c0 + 6] = 0.0
        self._bounds_for = contacts
        return H, f, A, lo, hi, t

    def solve(self, s: State, ref: Reference) -> dict:
        """One tick: returns ``{"qdd", "tau", "wrench": {foot: 6-vector}, "terms"}``."""
        H, f, A, lo, hi, t = self.build(s, ref)
        x, _, flag, _ = daqp.solve(H, f, A, hi, lo, self._sense)
        if flag < 1:
            raise WBCInfeasible(f"whole-body QP infeasible (DAQP exit flag {flag})")
        z, n_x, nv = self._z, self.n_x, self.nv
        z[:n_x] = x  # [x; A x], checked against [lo, hi]
        np.dot(A, x, out=z[n_x:])
        tmp = self._tmp
        np.subtract(lo, z, out=tmp)
        viol = float(tmp.max())
        np.subtract(z, hi, out=tmp)
        viol = max(viol, float(tmp.max()))
        if viol > self.tolerance:
            raise WBCInfeasible(f"whole-body QP returned a point that violates its constraints by {viol:.3g} "
                                f"(DAQP exit flag {flag}): no feasible torques for these tasks")
        x = z[:n_x].copy()
        tau = (z[n_x + 6:n_x + nv] + t["h"][6:])[self._act]  # the actuated rows of (7), ACTUATED_JOINTS order
        out = {"qdd": x[:nv], "tau": tau, "terms": t,
               "wrench": {foot: x[nv + 6 * i: nv + 6 * i + 6] for i, foot in enumerate(FEET)}, "x": x}
        self.last = out
        return out

    def safe_torques(self, s: State) -> np.ndarray:
        """Fallback when the QP fails: gravity compensation plus the posture PD, within Table I."""
        g = pin.computeGeneralizedGravity(self.model, self.data, s.q)[self.v_idx]
        tau = g + 300.0 * (self.q_nominal - s.q[self.q_idx]) - 20.0 * s.v[self.v_idx]
        return np.clip(tau, -self.tau_max, self.tau_max)

    def com_of(self, s: State) -> np.ndarray:
        return pin.centerOfMass(self.model, self.data, s.q).copy()
