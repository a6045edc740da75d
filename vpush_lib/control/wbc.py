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
Each tick solves the dense QP as the small KKT system of a working set of rows (those that bound
the last tick's optimum), checked against every row, and by DAQP where that does not settle
(:meth:`WholeBodyController.solve`); an infeasible QP raises :class:`WBCInfeasible` and
:meth:`WholeBodyController.safe_torques` gives the fallback (gravity compensation plus posture PD).
"""

from __future__ import annotations

import copy
from dataclasses import dataclass, field, replace

import daqp
import numpy as np
import pinocchio as pin

from ..errors import ParameterError, WBCInfeasible
from ..sim.limits import actuated_limits
from ..sim.robot import ACTUATED_JOINTS, SOLE_OFFSET, LockedModel, load_pinocchio, nominal_joint_vector
from .wbc_kernels import GAINS, assemble, finish, gather, grow, hold, kkt, layout

__all__ = ["FEET", "WBCInfeasible", "WBCParams", "State", "Reference", "WholeBodyController"]

FEET = ("leftFoot", "rightFoot")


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
    w_com_z: float = 100.0      # the height row of the CoM task (w_com: the horizontal rows; below)
    limit_horizon: float = 0.05  # s; the joint limits hold over this horizon at constant acceleration (0: off)
    limit_acc: float = 1000.0    # rad/s^2; the joint-limit acceleration bounds are clipped to +- this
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
    kp_swing: float = 1600.0    # 1/s^2; with 400 / 40 the landing sole ran 0.3 mm below and 20 mm/s faster
    kd_swing: float = 80.0      # 1/s than its reference, and met the ground early and fast (controller.swing_path)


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
        # the URDF's joint position limits (rad), which the simulator enforces
        self.q_lower = np.asarray(m.lowerPositionLimit)[self.q_idx].copy()
        self.q_upper = np.asarray(m.upperPositionLimit)[self.q_idx].copy()
        self.S = np.zeros((self.nv, 11))
        self.S[self.v_idx, np.arange(11)] = 1.0
        self._damping = np.asarray(m.damping, dtype=float).copy()  # N m s/rad per velocity, 0 on the base
        #: whether the QP's dynamics hold the URDF's joint damping, which PyBullet applies and
        #: pinocchio's ``nle`` leaves out (a test contrasts it with False)
        self.joint_damping = bool(np.any(self._damping))
        self.last: dict | None = None
        self._setup()
        self.tolerance = 1e-6  # largest constraint violation accepted from the solver
        self.lazy_rows = True  # solve on a working set of rows (:meth:`solve`); False: every row each tick
        self.lazy_tolerance = 1e-9  # a row of the full QP violated by more than this joins the working set
        self.dual_tolerance = 1e-9  # a held row whose multiplier is wrong by more than this (relative) leaves it

    def rebuild(self) -> None:
        """Re-read the parameters ``p`` after they changed: the QP's rows are laid out from them
        once (:meth:`_setup`), e.g. the wrench cone from ``p.mu``, ``half_length``, ``half_width``."""
        self._setup()

    def with_params(self, **changes) -> WholeBodyController:
        """A controller of the same model with the :class:`WBCParams` fields ``changes`` (the pinocchio
        model shared, its data and the QP its own)."""
        c = copy.copy(self)
        c.p = replace(self.p, **changes)
        c.data = c.model.createData()
        c.last = None
        c.rebuild()
        return c

    @property
    def wrench_cone(self) -> tuple[np.ndarray, np.ndarray]:
        """``(C, lb)``: the rows ``C w >= lb`` on one sole's wrench ``w = (f, tau)`` in the sole frame
        (N, N m): the friction pyramid, the CoP rectangle and the yaw torque (:meth:`_wrench_cone`),
        then ``f_z >= f_min``."""
        return self._cone_fz.copy(), self._cone_lb.copy()

    def _setup(self) -> None:
        """Preallocate the QP of :meth:`build` (its sparsity pattern does not change).

        Internally the joints are in pinocchio's velocity order (floating base ``0:6``, then the
        joints ``6:nv``), so every block is a contiguous slice; ``tau`` is permuted to
        ``ACTUATED_JOINTS`` order only on output."""
        nv = self.nv
        if sorted(self.v_idx.tolist()) != list(range(6, nv)) or sorted(self.q_idx.tolist()) != list(range(7, nv + 1)):
            raise ParameterError("expected a free-flyer base followed by the 11 actuated joints")
        self._act = self.v_idx - 6                     # pinocchio joint slot of each ACTUATED_JOINTS entry
        self._q_nom_pin = np.zeros(nv - 6)
        self._q_nom_pin[self._act] = self.q_nominal
        self._tau_max_pin = np.zeros(nv - 6)
        self._tau_max_pin[self._act] = self.tau_max
        self.n_x = nv + 12
        self._cone = self._wrench_cone()
        self._cone_fz = np.vstack([self._cone, [0, 0, 1, 0, 0, 0]])
        self._cone_lb = np.concatenate([np.zeros(len(self._cone)), [self.p.f_min]])
        nc = len(self._cone_fz)
        n_post = nv - 6
        n_rows = nv + 2 * nc + n_post  # (7)'s 6 equalities, 11 torque limits, 2 cones, 11 joint limits
        ws_at, n_ws, cs_at, n_cs = layout(nv, nc)
        self._ws, self._cs = np.zeros(n_ws), np.zeros(n_cs)
        for name, (o, shape) in ws_at.items():  # views of the flat workspace the compiled assembly fills
            setattr(self, "_" + name, self._ws[o:o + int(np.prod(shape))].reshape(shape))
        lo_pin, hi_pin = np.zeros(n_post), np.zeros(n_post)
        lo_pin[self._act], hi_pin[self._act] = self.q_lower, self.q_upper
        consts = {"cone_fz": self._cone_fz, "q_nom": self._q_nom_pin, "tau_max": self._tau_max_pin,
                  "q_lo": lo_pin, "q_hi": hi_pin, "g": np.array([getattr(self.p, g) for g in GAINS], dtype=float)}
        for name, (o, shape) in cs_at.items():
            self._cs[o:o + int(np.prod(shape))] = np.asarray(consts[name], dtype=float).ravel()
        self._sense = np.zeros(self.n_x + n_rows, dtype=np.int32)
        self._sense[self.n_x:self.n_x + 6] = 5  # equality rows
        self._lo_rows, self._hi_rows = self._lo[self.n_x:], self._hi[self.n_x:]  # views: the rows of A only
        self._sense_rows = self._sense[self.n_x:]
        # the working set of rows of :meth:`solve` and its buffers (rows of A first, then the simple bounds)
        self._mask = np.zeros(n_rows, dtype=np.bool_)
        self._mask[:6] = True  # the floating-base equalities
        self._side = np.zeros(n_rows, dtype=np.int64)  # the bound each row of the set binds (-1 lo, +1 hi, 0 both)
        self._x, self._lam = np.zeros(self.n_x), np.zeros(n_rows)
        self._A_sub = np.zeros((n_rows, self.n_x))
        self._lo_sub, self._hi_sub = np.zeros(self.n_x + n_rows), np.zeros(self.n_x + n_rows)
        self._sense_sub = np.zeros(self.n_x + n_rows, dtype=np.int32)
        # the weighted task stack W qdd ~ r: posture (fixed rows), CoM, contacts, swing, torso
        n_post = nv - 6
        self._W[np.arange(n_post), 6 + np.arange(n_post)] = self.p.w_posture
        self._zero_v = np.zeros(nv)
        self._frames = [*self.sole_ids.items(), ("torso", self.torso_id)]
        self._bounds_for = None  # the contact set the contact-dependent bounds in _lo, _hi were set for
        self._zero3 = np.zeros(3)
        self._no_swing = (self._zero3, self._zero3, self._zero3, self._zero3, np.eye(3), np.zeros(6))
        n_x = self.n_x
        self._hi[n_x + nv:] = 1e9  # the cone rows' upper bounds never change
        for j in range(n_post):  # the joint-limit rows: qdd_j (their bounds move with q, qdot)
            self._A[nv + 2 * nc + j, 6 + j] = 1.0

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

        ``computeAllTerms`` gives M, h = C qdot + g (plus ``D qdot``, the URDF's joint damping,
        which PyBullet applies: without it a swinging foot, light enough for 0.1-0.3 N m s/rad to
        matter, tilted by 3 deg over a step and landed on its edge), the joint Jacobians and the CoM; a forward
        pass with ``qdd = 0`` gives the drifts ``Jdot qdot`` (frames and CoM). Arrays ``M``,
        ``com``, ``com_vel``, ``J_com``, ``com_drift`` are views into pinocchio's data, valid until
        the next call. Per frame: ``(J (6 x nv), Jdot qdot (6), placement)``, motion as [linear; angular]."""
        m, d = self.model, self.data
        pin.computeAllTerms(m, d, s.q, s.v)
        # h also holds the URDF's joint damping, which the simulator applies (-D qdot at each joint)
        h = d.nle + self._damping * s.v if self.joint_damping else d.nle
        out = {"M": d.M, "h": h, "com": d.com[0], "com_vel": d.vcom[0], "J_com": d.Jcom}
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
        ``w_i (a_i,des - Jdot_i qdot)``), ``H_qq = W^T W + eps I`` and ``f_q = -W^T r``. The
        posture rows ask ``qdd_j = K_p (q_nom - q) - K_d qdot``; the CoM row the reference
        acceleration plus PD feedback; the contact feet zero acceleration; the swing sole its
        reference plus PD (orientation: to flat, ``-log3 R``); the torso upright. The filling is
        compiled (:func:`.wbc_kernels.assemble`); only the contact-set-dependent bounds are set
        here, when the contact set changes."""
        t = t or self.terms(s)
        nv, n_x = self.nv, self.n_x
        lo, hi, A = self._lo, self._hi, self._A
        contacts = tuple(ref.contacts)
        if self._bounds_for != contacts:  # simple bounds and cone lower bounds depend on the contacts only
            lo[:n_x], hi[:n_x] = -1e9, 1e9
            nc = len(self._cone_fz)
            for i, foot in enumerate(FEET):
                r0, c0 = nv + i * nc, nv + 6 * i
                if foot in contacts:
                    lo[n_x + r0:n_x + r0 + nc] = self._cone_lb
                else:
                    A[r0:r0 + nc, c0:c0 + 6] = 0.0
                    lo[n_x + r0:n_x + r0 + nc] = -1e9  # an empty row; the swing wrench is zero
                    lo[c0:c0 + 6] = hi[c0:c0 + 6] = 0.0
            self._bounds_for = contacts
        J_l, d_l, M_l = t[FEET[0]]
        J_r, d_r, M_r = t[FEET[1]]
        J_t, d_t, M_t = t["torso"]
        if ref.swing is not None:
            sw = FEET.index(ref.swing)
            M_s = t[ref.swing][2]
            z3 = self._zero3
            sw_args = (ref.swing_pos, z3 if ref.swing_vel is None else ref.swing_vel,
                       z3 if ref.swing_acc is None else ref.swing_acc, M_s.translation, M_s.rotation,
                       t["sole_vel"][ref.swing])
        else:
            sw, sw_args = -1, self._no_swing
        self._k = assemble(self._ws, self._cs, s.q, s.v, ref.com, ref.com_vel, ref.com_acc,
                           t["J_com"], t["com_drift"], t["com"], t["com_vel"], t["M"], t["h"],
                           J_l, d_l, M_l.rotation, J_r, d_r, M_r.rotation, J_t, d_t, M_t.rotation, t["torso_vel"],
                           FEET[0] in contacts, FEET[1] in contacts, sw, *sw_args)
        return self._H, self._f, A, lo, hi, t

    def solve(self, s: State, ref: Reference) -> dict:
        """One tick: returns ``{"qdd", "tau", "wrench": {foot: 6-vector}, "terms"}``.

        Most rows of (7)'s inequalities are slack at the optimum, and from one 2 ms tick to the next
        the rows that bind rarely change. So the QP is first solved as the small KKT system of a
        working set (:func:`.wbc_kernels.kkt`): the 6 equalities, the swing foot's zero wrench and
        the rows that bound the last tick's optimum, each held at its bound; a held row whose
        multiplier has the wrong sign leaves the set. Its point is checked against every row
        (:func:`.wbc_kernels.finish`); the rows it violates by more than :attr:`lazy_tolerance` join
        the set and it is solved again. A point with multipliers of the right sign that satisfies
        every row meets the KKT conditions of the full QP, which is strictly convex: it is the full
        QP's optimum. Where this does not settle (dependent rows, a cycle), DAQP solves the QP on the
        working set, grown the same way, and its binding rows start the next tick. ``lazy_rows =
        False`` hands DAQP every row each tick; a test compares the two."""
        H, f, A, lo, hi, t = self.build(s, ref)
        n_x, nv = self.n_x, self.nv
        n_contacts = len(ref.contacts)
        double = n_contacts == len(FEET)  # then no simple bound can bind: DAQP gets the rows alone
        mask, side = self._mask, self._side
        lazy = self.lazy_rows
        solved = False
        if lazy and n_contacts > 0:  # the small KKT system of the working set, grown by what it breaks
            swing = -1 if double else 1 - FEET.index(ref.contacts[0])
            x = self._x
            for _ in range(8):  # dropping and adding rows could cycle: DAQP settles what 8 rounds do not
                if not kkt(self._ws, self._cs, nv, mask, side, swing, x, self._lam, self.dual_tolerance, 8):
                    break
                viol, tau = finish(self._ws, self._cs, x, t["h"], self._act)
                if viol <= self.lazy_tolerance or grow(self._ws, self._cs, nv, mask, side, self.lazy_tolerance) == 0:
                    solved = viol <= self.tolerance  # else a held row is off its bound: DAQP decides
                    break
            x, flag = (x.copy() if solved else x), 1
        while not solved:
            if lazy:
                n_simple = 0 if double else n_x
                k = gather(self._ws, self._cs, nv, mask, n_simple, self._sense, self._A_sub, self._lo_sub,
                           self._hi_sub, self._sense_sub)
                m = n_simple + k
                x, _, flag, info = daqp.solve(H, f, self._A_sub[:k], self._hi_sub[:m], self._lo_sub[:m],
                                              self._sense_sub[:m])
            elif double:
                x, _, flag, info = daqp.solve(H, f, A, self._hi_rows, self._lo_rows, self._sense_rows)
            else:  # a swing foot's wrench is held at zero by its simple bounds
                x, _, flag, info = daqp.solve(H, f, A, hi, lo, self._sense)
            if flag < 1:
                if lazy:  # a feasible QP has a feasible relaxation: report on the full one
                    lazy = False
                    continue
                raise WBCInfeasible(f"whole-body QP infeasible (DAQP exit flag {flag})")
            viol, tau = finish(self._ws, self._cs, x, t["h"], self._act)  # [x; A x] against [lo, hi]; eq. (7)'s tau
            if not lazy or viol <= self.lazy_tolerance or grow(self._ws, self._cs, nv, mask, side,
                                                                 self.lazy_tolerance) == 0:
                if lazy:  # the next tick starts from the equalities and the rows that bound this optimum
                    hold(self._ws, self._cs, nv, mask, side, info["lam"], n_simple, 6)
                else:
                    mask[:] = False
                    mask[:6] = True
                break
        if viol > self.tolerance:
            raise WBCInfeasible(f"whole-body QP returned a point that violates its constraints by {viol:.3g} "
                                f"(DAQP exit flag {flag}): no feasible torques for these tasks")
        out = {"qdd": x[:nv], "tau": tau, "terms": t,
               "wrench": {FEET[0]: x[nv:nv + 6], FEET[1]: x[nv + 6:nv + 12]}, "x": x}
        self.last = out
        return out

    def reset(self) -> None:
        """Forget the working set (back to the equalities): an episode's ticks then do not depend
        on what ran before it, to the last bit."""
        self._mask[:] = False
        self._mask[:6] = True
        self._side[:] = 0

    @property
    def working_rows(self) -> np.ndarray:
        """The rows of :meth:`build`'s ``A`` the next tick starts from (indices, a copy)."""
        return np.flatnonzero(self._mask)

    @property
    def sense(self) -> np.ndarray:
        """DAQP's constraint types of :meth:`build`'s rows (5: the floating-base equalities, 0: the
        rest), for solving its QP elsewhere (a copy)."""
        return self._sense.copy()

    def safe_torques(self, s: State) -> np.ndarray:
        """Fallback when the QP fails: gravity compensation plus the posture PD, within Table I."""
        g = pin.computeGeneralizedGravity(self.model, self.data, s.q)[self.v_idx]
        tau = g + 300.0 * (self.q_nominal - s.q[self.q_idx]) - 20.0 * s.v[self.v_idx]
        return np.clip(tau, -self.tau_max, self.tau_max)

    def com_of(self, s: State) -> np.ndarray:
        return pin.centerOfMass(self.model, self.data, s.q).copy()
