"""MJMPC, eq. (5): quintic without bounds, boundary conditions, bounds, CVXPY = fast path, errors."""

import numpy as np
import pytest

from vpush_lib import mjmpc

S0 = np.array([0.0, 0.5, 0.0])


def test_unbounded_equals_closed_form_quintic():
    for dt in (0.004, 0.002, 0.001):
        sol = mjmpc.solve(S0, 0.1, 1.0, dt)
        q = mjmpc.quintic(S0, [0.1, 0, 0], 1.0, sol.t)
        err = np.abs(sol.s - q).max(axis=0)
        assert err[0] < 2e-6 * (dt / 0.001) ** 2 + 1e-9  # ZOH error, O(dt^2)
        assert err[1] < 1e-5 * (dt / 0.001) ** 2 + 1e-9


def test_boundary_conditions_hold():
    sol = mjmpc.solve([0.02, -0.3, 1.0], 0.25, 0.8, 0.02)
    np.testing.assert_allclose(sol.s[0], [0.02, -0.3, 1.0])
    np.testing.assert_allclose(sol.s[-1], [0.25, 0.0, 0.0], atol=1e-10)
    assert len(sol.u) == 40 and sol.t[-1] == pytest.approx(0.8)


BOUNDS = mjmpc.Bounds(x=(-1.0, 0.12), v=(-1.0, 0.6), a=(-3.0, 3.0), j=(-40.0, 40.0))


def test_bounds_hold_and_are_active():
    free = mjmpc.solve(S0, 0.1, 1.0, 0.02)
    assert free.s[:, 0].max() > 0.12  # the free solution overshoots the bound
    sol = mjmpc.solve(S0, 0.1, 1.0, 0.02, BOUNDS)
    assert sol.s[:, 0].max() <= 0.12 + 1e-7
    assert np.all(np.abs(sol.s[:, 2]) <= 3 + 1e-7) and np.all(np.abs(sol.u) <= 40 + 1e-7)
    np.testing.assert_allclose(sol.s[-1], [0.1, 0, 0], atol=1e-7)
    assert sol.cost > free.cost


@pytest.mark.parametrize("bounds", [mjmpc.UNBOUNDED, BOUNDS])
def test_cvxpy_reference_equals_fast_path(bounds):
    fast = mjmpc.solve(S0, 0.1, 1.0, 0.02, bounds)
    ref = mjmpc.CvxpyMJMPC(1.0, 0.02, bounds)
    slow = ref.solve(S0, 0.1)
    np.testing.assert_allclose(fast.u, slow.u, atol=1e-6)
    np.testing.assert_allclose(fast.s, slow.s, atol=1e-6)
    again = ref.solve([0.01, 0.2, 0.0], 0.05)  # parameters: compiled once, solved again
    np.testing.assert_allclose(again.s, mjmpc.solve([0.01, 0.2, 0.0], 0.05, 1.0, 0.02, bounds).s, atol=1e-6)


def test_closed_loop_reproduces_the_plan():
    plan = mjmpc.solve(S0, 0.1, 1.0, 0.02)
    cl = mjmpc.closed_loop(S0, 0.1, 1.0, 0.02, duration=1.4)
    np.testing.assert_allclose(cl[:51], plan.s, atol=1e-9)
    np.testing.assert_allclose(cl[51:], np.tile([0.1, 0, 0], (20, 1)), atol=1e-9)
    rec = mjmpc.closed_loop(S0, 0.1, 0.5, 0.02, duration=4.0, horizon="receding")
    assert abs(rec[-1, 0] - 0.1) < 1e-3  # the receding horizon converges to x_f


def test_trajectory_rests_after_t_f():
    tr = mjmpc.trajectory(S0, 0.1, 0.5, 0.04, 30)
    assert tr.shape == (30, 3) and np.allclose(tr[13:], [0.1, 0, 0])


@pytest.mark.parametrize("args, match", [
    (dict(t_f=0.0), "t_f"), (dict(t_f=-1.0), "t_f"), (dict(t_f=0.001), "shorter than one step"),
    (dict(s0=[np.nan, 0, 0]), "not finite"), (dict(dt=0.0), "dt"),
])
def test_bad_input_is_rejected(args, match):
    kw = dict(s0=S0, x_f=0.1, t_f=1.0, dt=0.02) | args
    with pytest.raises(ValueError, match=match):
        mjmpc.solve(**kw)


def test_infeasible_bounds_name_bound_and_state():
    with pytest.raises(mjmpc.MJMPCInfeasible, match="initial state s0 velocity"):
        mjmpc.solve([0, 2.0, 0], 0.1, 1.0, 0.02, BOUNDS)
    with pytest.raises(mjmpc.MJMPCInfeasible, match="final state s_f position"):
        mjmpc.solve(S0, 0.5, 1.0, 0.02, BOUNDS)
    tight = mjmpc.Bounds(j=(-1.0, 1.0))
    with pytest.raises(mjmpc.MJMPCInfeasible, match="no minimum-jerk trajectory"):
        mjmpc.solve(S0, 0.1, 0.3, 0.02, tight)
    with pytest.raises(ValueError, match="Bounds.x"):
        mjmpc.Bounds(x=(1.0, -1.0))


def test_receding_closed_form_equals_the_re_solved_closed_loop():
    s0 = [0.02, 0.4, -1.0]
    closed_form = mjmpc.receding_trajectory(s0, 0.05, 0.6, 0.04, 60)
    re_solved = mjmpc.closed_loop(s0, 0.05, 0.6, 0.04, 59 * 0.04, horizon="receding")
    np.testing.assert_allclose(closed_form, re_solved, atol=1e-12)
    np.testing.assert_allclose(closed_form[-1], [0.05, 0.0, 0.0], atol=1e-4)  # rests at x_f
    with pytest.raises(ValueError, match="t_f"):
        mjmpc.receding_trajectory(s0, 0.05, 0.0, 0.04, 10)
