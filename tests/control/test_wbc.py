"""Whole-body QP (eqs. 6-7): dynamics to 1e-6, every contact constraint, infeasibility reported."""

import numpy as np
import pinocchio as pin
import pytest

from vpush_lib.control.wbc import FEET, Reference, State, WBCInfeasible, WholeBodyController
from vpush_lib.sim import robot


@pytest.fixture(scope="module")
def wbc(valkyrie_dir, tmp_path_factory):
    return WholeBodyController(robot.locked_model(valkyrie_dir, cache_dir=tmp_path_factory.mktemp("c")))


def random_state(wbc, rng):
    q = pin.neutral(wbc.model)
    q[2] = 1.15
    q[wbc.q_idx] = wbc.q_nominal + rng.normal(0, 0.05, 11)
    q[3:7] = pin.Quaternion(pin.rpy.rpyToMatrix(*rng.normal(0, 0.03, 3))).coeffs()
    v = rng.normal(0, 0.2, wbc.model.nv)
    return State(q, v)


def fresh_terms(wbc, s):
    """Independent of the controller's ``terms``: a fresh pinocchio Data, the actuation matrix built
    from the joint names, the sole Jacobians (world-aligned) and placements."""
    m = wbc.model
    d = m.createData()
    S = np.zeros((m.nv, 11))
    for i, name in enumerate(robot.ACTUATED_JOINTS):  # tau is in ACTUATED_JOINTS order
        S[m.idx_vs[m.getJointId(name)], i] = 1.0
    pin.computeJointJacobians(m, d, s.q)
    pin.framesForwardKinematics(m, d, s.q)
    J = {foot: pin.getFrameJacobian(m, d, wbc.sole_ids[foot], pin.ReferenceFrame.LOCAL_WORLD_ALIGNED).copy()
         for foot in FEET}
    R = {foot: d.oMf[wbc.sole_ids[foot]].rotation.copy() for foot in FEET}
    return S, J, R


def check_solution(wbc, s, ref, out):
    # the equations of motion (7) by inverse dynamics on fresh data: rnea(q, v, qdd) + D v = M qdd + h
    # (D the URDF's joint damping, which the simulator applies) must equal S tau + sum_c J_c^T lambda_c;
    # terms of magnitude 1e3 N m, so 1e-6 is rounding
    S, J, R = fresh_terms(wbc, s)
    tau_id = pin.rnea(wbc.model, wbc.model.createData(), s.q, s.v, out["qdd"]) + np.asarray(wbc.model.damping) * s.v
    applied = S @ out["tau"] + sum(J[foot].T @ out["wrench"][foot] for foot in FEET)
    assert np.abs(tau_id - applied).max() < 1e-6
    assert np.all(np.abs(out["tau"]) <= wbc.tau_max + 1e-6)
    p = wbc.p
    for foot in FEET:
        w = out["wrench"][foot]
        if foot not in ref.contacts:
            assert np.allclose(w, 0.0, atol=1e-9)
            continue
        f, m = R[foot].T @ w[:3], R[foot].T @ w[3:]  # world-aligned -> sole frame
        fx, fy, fz, tx, ty, tz = *f, *m
        tol = 1e-6
        assert fz >= p.f_min - tol
        assert abs(fx) <= p.mu * fz + tol and abs(fy) <= p.mu * fz + tol
        assert abs(tx) <= p.half_width * fz + tol and abs(ty) <= p.half_length * fz + tol
        X, Y, mu = p.half_length, p.half_width, p.mu
        tmin = -mu * (X + Y) * fz + abs(Y * fx - mu * tx) + abs(X * fy - mu * ty)
        tmax = mu * (X + Y) * fz - abs(Y * fx + mu * tx) - abs(X * fy + mu * ty)
        assert tmin - tol <= tz <= tmax + tol


def flat_stance(wbc):
    """The nominal joints, the pelvis pitched so that both soles are flat (as ``ValkyriePushEnv._set_pose``),
    at rest: a state whose task stack is consistent (double support: 6 free DoF for CoM 3 + torso 3)."""
    q = pin.neutral(wbc.model)
    q[2] = 1.15
    q[wbc.q_idx] = wbc.q_nominal
    pitch = -float(wbc.q_nominal[2] + wbc.q_nominal[3] + wbc.q_nominal[4])  # hip + knee + ankle pitch
    q[3:7] = pin.Quaternion(pin.rpy.rpyToMatrix(0.0, pitch, 0.0)).coeffs()
    return State(q, np.zeros(wbc.model.nv))


def test_random_states_satisfy_dynamics_and_contacts(wbc, rng):
    for _ in range(10):
        s = random_state(wbc, rng)
        com = wbc.com_of(s)
        ref = Reference(com=com + rng.normal(0, 0.02, 3), com_acc=rng.normal(0, 0.5, 3))
        check_solution(wbc, s, ref, wbc.solve(s, ref))


def test_single_support_and_swing_task(wbc, rng):
    s = random_state(wbc, rng)
    pin.framesForwardKinematics(wbc.model, wbc.data, s.q)
    sole = wbc.data.oMf[wbc.sole_ids["rightFoot"]].translation.copy()
    ref = Reference(com=wbc.com_of(s), contacts=("leftFoot",), swing="rightFoot", swing_pos=sole + [0.05, 0, 0.05],
                    swing_vel=np.zeros(3), swing_acc=np.zeros(3))
    out = wbc.solve(s, ref)
    check_solution(wbc, s, ref, out)
    assert out["wrench"]["leftFoot"][2] > 500  # the stance foot carries the robot


def test_double_support_is_well_posed(wbc, rng):
    """Hip yaw is locked: the feet's yaw rows are dependent, yet the QP Hessian is positive definite."""
    s = random_state(wbc, rng)
    s.q[wbc.q_idx] = wbc.q_nominal  # the nominal stance: both legs in sagittal planes
    s.q[3:7] = [0, 0, 0, 1]
    H, f, A, *_ = wbc.build(s, Reference(com=wbc.com_of(s)))
    assert np.linalg.eigvalsh(H).min() > 0
    Jl, Jr = wbc.terms(s)["leftFoot"][0], wbc.terms(s)["rightFoot"][0]
    stacked = np.vstack([Jl, Jr])
    assert np.linalg.matrix_rank(stacked, tol=1e-8) < 12  # the rank deficiency of a hard formulation
    out = wbc.solve(s, Reference(com=wbc.com_of(s)))
    check_solution(wbc, s, Reference(com=wbc.com_of(s)), out)
    assert np.linalg.matrix_rank(A[:6]) == 6  # the floating-base rows of (7), the only equalities, are full rank


def test_infeasible_is_reported(wbc, rng):
    s = random_state(wbc, rng)
    tight = wbc.with_params(half_length=-0.01)  # an empty CoP region: no wrench can satisfy the cone
    with pytest.raises(WBCInfeasible):
        tight.solve(s, Reference(com=wbc.com_of(s)))
    assert np.all(np.abs(wbc.safe_torques(s)) <= wbc.tau_max)


def test_com_acceleration_tracks_the_reference_on_a_feasible_state(wbc, rng):
    """Double support, flat stance at rest: the CoM acceleration of the solution (pinocchio on fresh
    data, from qdd) is the task's reference ``com_acc + K_p (com_ref - com) + K_d (vel_ref - vel)``.
    With the posture weight 1e-3 instead of 0.3 the posture pulls the consistent CoM task off by
    O((w_posture / w_com)^2) = 1e-8; what remains is the regulariser eps |x|^2 acting on the ~660 N
    contact forces (eps lambda ~ 7e-4 against w_com^2 = 100): 0.1 % of the reference measured, 1 % asserted."""
    c = wbc.with_params(w_posture=1e-3)
    s = flat_stance(c)
    com = c.com_of(s)
    for _ in range(3):
        dc, acc = rng.normal(0, 0.01, 3), rng.normal(0, 0.3, 3)
        out = c.solve(s, Reference(com=com + dc, com_acc=acc))
        check_solution(c, s, Reference(com=com + dc), out)
        d = c.model.createData()
        pin.centerOfMass(c.model, d, s.q, s.v, out["qdd"])
        a_ref = acc + c.p.kp_com * dc  # at rest: no velocity feedback
        assert np.linalg.norm(d.acom[0] - a_ref) < 0.01 * np.linalg.norm(a_ref)
        d = c.model.createData()
        pin.forwardKinematics(c.model, d, s.q, s.v, out["qdd"])
        for foot in FEET:  # the contact task: the soles do not accelerate (w_contact = 100)
            a = pin.getFrameClassicalAcceleration(c.model, d, c.sole_ids[foot], pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
            assert np.abs(a.vector).max() < 0.01 * np.linalg.norm(a_ref)


def test_swing_foot_acceleration_tracks_the_reference_on_a_feasible_state(wbc, rng):
    """Single support on the left foot, flat stance at rest, the CoM task off (w_com = 0: with the CoM
    0.1 m beside the stance sole it could not be held) the posture weight 1e-3 and the swing stiffness 400 /s^2: the right sole's
    linear acceleration (fresh data) is ``swing_acc + K_p (swing_pos - p)`` (at rest) to 1 %."""
    c = wbc.with_params(w_posture=1e-3, w_com=0.0, kp_swing=400.0)  # within the torques at these offsets
    s = flat_stance(c)
    d0 = c.model.createData()
    pin.framesForwardKinematics(c.model, d0, s.q)
    sole = d0.oMf[c.sole_ids["rightFoot"]].translation.copy()
    for _ in range(3):
        dp, acc = rng.normal(0, 0.02, 3), rng.normal(0, 1.0, 3)
        ref = Reference(com=c.com_of(s), contacts=("leftFoot",), swing="rightFoot", swing_pos=sole + dp,
                        swing_vel=np.zeros(3), swing_acc=acc)
        out = c.solve(s, ref)
        check_solution(c, s, ref, out)
        d = c.model.createData()
        pin.forwardKinematics(c.model, d, s.q, s.v, out["qdd"])
        a = pin.getFrameClassicalAcceleration(c.model, d, c.sole_ids["rightFoot"], pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
        a_ref = acc + c.p.kp_swing * dp
        assert np.linalg.norm(a.linear - a_ref) < 0.01 * np.linalg.norm(a_ref)


def test_posture_rows_do_not_pull_at_rest_off_the_nominal_joints(wbc):
    """At rest on a flat stance with the knees bent off the nominal joints (hip, knee, ankle pitch
    changed by -d, 2d, -d: the soles stay flat) and the CoM on its reference, a posture stiffness
    (the former ``kp_posture`` = 50 /s^2) pulls the CoM up, back towards the nominal joints
    (measured 0.25 m/s^2); the default (``kp_posture = 0``: the rows damp, they do not pull) does
    not. What it leaves (0.02 m/s^2 measured) is the torso task's own pull at this stance, whose
    pelvis is pitched to keep the soles flat (0.04 m/s^2 without the bend); a quarter of the
    stiff pull is asserted."""
    bend = 0.15  # rad, about the knee bend of a 3 cm crouch

    def com_acc(c, d_q):
        s = flat_stance(c)
        for leg in (1, 6):  # the hip roll of each leg in ACTUATED_JOINTS; then hip pitch, knee, ankle pitch
            s.q[c.q_idx[leg + 1]] -= d_q
            s.q[c.q_idx[leg + 2]] += 2 * d_q
            s.q[c.q_idx[leg + 3]] -= d_q
        ref = Reference(com=c.com_of(s), contacts=FEET)
        out = c.solve(s, ref)
        check_solution(c, s, ref, out)
        d = c.model.createData()
        pin.centerOfMass(c.model, d, s.q, s.v, out["qdd"])
        return d.acom[0].copy()

    assert wbc.p.kp_posture == 0.0
    alike = wbc.p.w_com  # the CoM rows weighted alike, as when this was measured
    wbc = wbc.with_params(w_com_z=alike)
    stiff = wbc.with_params(kp_posture=50.0, w_com_z=alike)
    assert np.allclose(com_acc(stiff, 0.0), com_acc(wbc, 0.0))  # on the nominal joints the stiffness asks nothing
    pull = com_acc(stiff, bend)
    assert pull[2] > 0  # up, towards the nominal (straighter) legs
    assert np.linalg.norm(com_acc(wbc, bend)) < 0.25 * np.linalg.norm(pull)


def numpy_qp(wbc, s, ref):
    """Eqs. (6)-(7) written out in numpy from the pinocchio terms: the weighted stack ``W qdd ~ r``,
    ``H = W^T W + eps I``, ``f = -W^T r``, the rows ``[M, -J_c^T]`` with their bounds and the rotated
    cones; the reference the compiled assembly must equal."""
    p, nv, n_x = wbc.p, wbc.nv, wbc.n_x
    t = wbc.terms(s)
    q_nom = np.zeros(nv - 6)
    q_nom[wbc.v_idx - 6] = wbc.q_nominal
    rows, rhs = [], []

    def task(J, drift, a_des, w):
        rows.append(w * J)
        rhs.append(w * (a_des - drift))

    task(np.eye(nv)[6:], np.zeros(nv - 6), p.kp_posture * (q_nom - s.q[7:]) - p.kd_posture * s.v[6:], p.w_posture)
    a_com = ref.com_acc + p.kp_com * (ref.com - t["com"]) + p.kd_com * (ref.com_vel - t["com_vel"])
    task(t["J_com"][:2], t["com_drift"][:2], a_com[:2], p.w_com)
    task(t["J_com"][2:], t["com_drift"][2:], a_com[2:], p.w_com_z)
    for foot in ref.contacts:
        task(t[foot][0], t[foot][1], np.zeros(6), p.w_contact)
    if ref.swing is not None:
        J, drift, M = t[ref.swing]
        vel = t["sole_vel"][ref.swing]
        a_lin = ref.swing_acc + p.kp_swing * (ref.swing_pos - M.translation) + p.kd_swing * (ref.swing_vel - vel[:3])
        task(J, drift, np.concatenate([a_lin, -p.kp_swing * pin.log3(M.rotation) - p.kd_swing * vel[3:]]), p.w_swing)
    J, drift, M = t["torso"]
    task(J[3:], drift[3:], -p.kp_torso * pin.log3(M.rotation) - p.kd_torso * t["torso_vel"], p.w_torso)
    W, r = np.vstack(rows), np.concatenate(rhs)
    H = p.eps * np.eye(n_x)
    H[:nv, :nv] += W.T @ W
    f = np.zeros(n_x)
    f[:nv] = -W.T @ r
    A = np.zeros((nv + 2 * 17 + nv - 6, n_x))
    A[:nv, :nv] = t["M"]
    A[nv + 2 * 17:, 6:nv] = np.eye(nv - 6)  # the joint limits, on qdd
    A[:nv, nv:nv + 6], A[:nv, nv + 6:] = -t[FEET[0]][0].T, -t[FEET[1]][0].T
    for i, foot in enumerate(FEET):
        if foot in ref.contacts:
            Rt = t[foot][2].rotation.T
            A[nv + 17 * i:nv + 17 * (i + 1), nv + 6 * i:nv + 6 * i + 6] = wbc.wrench_cone[0] @ np.kron(np.eye(2), Rt)
    return H, f, A


@pytest.mark.parametrize("support", ["double", "left"])
def test_compiled_assembly_equals_the_numpy_equations(wbc, rng, support):
    """The compiled assembly (vpush_lib.control.wbc_kernels) builds the same H, f and A as eqs.
    (6)-(7) written in numpy, to rounding, in double support and with the right foot swinging; the
    joint-limit rows bound qdd by q + qdot T + qdd T^2 / 2 within the URDF's limits."""
    for _ in range(3):
        s = random_state(wbc, rng)
        com = wbc.com_of(s)
        kw = {} if support == "double" else dict(
            contacts=("leftFoot",), swing="rightFoot", swing_pos=rng.normal(0, 0.1, 3), swing_vel=rng.normal(0, 0.1, 3),
            swing_acc=rng.normal(0, 0.1, 3))
        ref = Reference(com=com + rng.normal(0, 0.02, 3), com_vel=rng.normal(0, 0.1, 3), com_acc=rng.normal(0, 0.5, 3),
                        **kw)
        H, f, A, lo, hi, _ = wbc.build(s, ref)
        H0, f0, A0 = numpy_qp(wbc, s, ref)
        for got, want in ((H, H0), (f, f0), (A, A0)):
            np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-9 * max(1.0, np.abs(want).max()))
        h = wbc.terms(s)["h"]
        np.testing.assert_allclose(lo[wbc.n_x:wbc.n_x + 6], -h[:6], rtol=1e-13)
        T, cap, n_post = wbc.p.limit_horizon, wbc.p.limit_acc, wbc.nv - 6
        drift = s.q[7:] + s.v[6:] * T
        q_lo, q_hi = np.zeros(n_post), np.zeros(n_post)
        q_lo[wbc.v_idx - 6], q_hi[wbc.v_idx - 6] = wbc.q_lower, wbc.q_upper
        np.testing.assert_allclose(lo[-n_post:], np.clip(2 * (q_lo - drift) / T ** 2, -cap, cap), rtol=1e-12, atol=1e-9)
        np.testing.assert_allclose(hi[-n_post:], np.clip(2 * (q_hi - drift) / T ** 2, -cap, cap), rtol=1e-12, atol=1e-9)


def test_compiled_log3_is_pinocchios(rng):
    """wbc_kernels.log3 equals pinocchio.log3 from near 0 to near pi."""
    from vpush_lib.control.wbc_kernels import log3

    out = np.zeros(3)
    for angle in (0.0, 1e-7, 1e-5, 1e-3, 0.3, 1.5, 3.0, np.pi - 1e-4, np.pi - 1e-6):
        for _ in range(5):
            axis = rng.normal(size=3)
            axis /= np.linalg.norm(axis)
            R = pin.exp3(angle * axis)
            np.testing.assert_allclose(log3(R, out), pin.log3(R), atol=1e-7, err_msg=str(angle))


@pytest.mark.parametrize("contacts", [FEET, ("leftFoot",)])
def test_working_set_of_rows_gives_the_full_qps_answer(wbc, rng, contacts):
    """The lazy working set (the equalities and the rows that bound the last optimum, grown by the
    rows its optimum violates) returns the optimum of the QP with every row, tick after tick, on
    states whose references are large enough that cone rows bind and the set changes."""
    lazy, full = wbc.with_params(), wbc.with_params()
    full.lazy_rows = False
    sizes, bound = set(), 0
    for _ in range(12):
        s = random_state(wbc, rng)
        swing = None if len(contacts) == 2 else "rightFoot"
        ref = Reference(com=wbc.com_of(s) + rng.normal(0, 0.05, 3), com_acc=rng.normal(0, 3.0, 3),
                        contacts=contacts, swing=swing,
                        swing_pos=None if swing is None else wbc.com_of(s) * [1, 1, 0] + [0.1, -0.14, 0.05])
        before = len(lazy.working_rows)
        out_l, out_f = lazy.solve(s, ref), full.solve(s, ref)
        H, f, A, lo, hi, _ = full.build(s, ref)
        for out in (out_l, out_f):  # both within DAQP's primal tolerance of every bound
            z = np.concatenate([out["x"], A @ out["x"]])
            assert max((lo - z).max(), (z - hi).max()) < 1e-6
        cost = [0.5 * o["x"] @ H @ o["x"] + f @ o["x"] for o in (out_l, out_f)]
        assert cost[0] == pytest.approx(cost[1], rel=1e-9, abs=1e-8)  # the same optimum ...
        # ... to the QP's conditioning: eps = 1e-6 on the wrenches leaves directions where 1e-5 N moves
        # the cost by 1e-10 (forces of 1e3 N), and DAQP's 1e-6 primal tolerance on rows whose multipliers
        # reach 1e2 (the height row's weight w_com_z = 100) moves it by 1e-4 of 5e5
        np.testing.assert_allclose(out_l["x"], out_f["x"], rtol=0, atol=1e-5)
        np.testing.assert_allclose(out_l["tau"], out_f["tau"], rtol=0, atol=1e-5)
        check_solution(wbc, s, ref, out_l)
        sizes.add((before, len(lazy.working_rows)))
        bound += len(lazy.working_rows) > 6
    assert bound > 0 and len(sizes) > 1  # rows beyond the equalities bound, and the set changed
    assert set(range(6)) <= set(lazy.working_rows.tolist()) and len(lazy.working_rows) < A.shape[0]


def test_a_working_set_held_at_the_wrong_bound_still_gives_the_full_qps_answer(wbc, rng):
    """A cone row held at its upper bound (1e9: no wrench reaches it) cannot fool the tick: the
    check against every row catches the point, and DAQP answers, as with every row."""
    lazy, full = wbc.with_params(), wbc.with_params()
    full.lazy_rows = False
    s = random_state(wbc, rng)
    ref = Reference(com=wbc.com_of(s), com_acc=rng.normal(0, 1.0, 3))
    row = 6 + 11 + 3  # a cone row of the left foot (after the equalities and the torque limits)
    lazy._mask[row], lazy._side[row] = True, 1
    out_l, out_f = lazy.solve(s, ref), full.solve(s, ref)
    np.testing.assert_allclose(out_l["tau"], out_f["tau"], rtol=0, atol=1e-5)
    check_solution(wbc, s, ref, out_l)
