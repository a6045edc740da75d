"""Whole-body QP (eqs. 6-7): dynamics to 1e-6, every contact constraint, infeasibility reported."""

import numpy as np
import pinocchio as pin
import pytest

from vpush_lib import robot
from vpush_lib.wbc import FEET, Reference, State, WBCInfeasible, WBCParams, WholeBodyController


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


def check_solution(wbc, s, ref, out):
    t = out["terms"]
    tau_full = wbc.S @ out["tau"]
    for i, foot in enumerate(FEET):
        tau_full = tau_full + t[foot][0].T @ out["wrench"][foot]
    residual = t["M"] @ out["qdd"] + t["h"] - tau_full
    assert np.abs(residual).max() < 1e-6
    assert np.all(np.abs(out["tau"]) <= wbc.tau_max + 1e-6)
    p = wbc.p
    for foot in FEET:
        w = out["wrench"][foot]
        if foot not in ref.contacts:
            assert np.allclose(w, 0.0, atol=1e-9)
            continue
        R = t[foot][2].rotation
        f, m = R.T @ w[:3], R.T @ w[3:]
        fx, fy, fz, tx, ty, tz = *f, *m
        tol = 1e-6
        assert fz >= p.f_min - tol
        assert abs(fx) <= p.mu * fz + tol and abs(fy) <= p.mu * fz + tol
        assert abs(tx) <= p.half_width * fz + tol and abs(ty) <= p.half_length * fz + tol
        X, Y, mu = p.half_length, p.half_width, p.mu
        tmin = -mu * (X + Y) * fz + abs(Y * fx - mu * tx) + abs(X * fy - mu * ty)
        tmax = mu * (X + Y) * fz - abs(Y * fx + mu * tx) - abs(X * fy + mu * ty)
        assert tmin - tol <= tz <= tmax + tol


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
    tight = WholeBodyController.__new__(WholeBodyController)
    tight.__dict__.update(wbc.__dict__)
    tight.p = WBCParams(half_length=-0.01)  # an empty CoP region: no wrench can satisfy the cone
    tight._cone = tight._wrench_cone()
    tight._setup()
    with pytest.raises(WBCInfeasible):
        tight.solve(s, Reference(com=wbc.com_of(s)))
    assert np.all(np.abs(wbc.safe_torques(s)) <= wbc.tau_max)
