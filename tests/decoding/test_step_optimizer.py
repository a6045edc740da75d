"""DCM step optimiser: no step within the ankle strategy's capacity, a bounded step beyond it."""

import math

import numpy as np
import pytest

from vpush_lib.decoding.step_optimizer import StepParams, dcm, plan_step

LEFT, RIGHT = [0.04, 0.138], [0.04, -0.138]


def test_small_push_no_step():
    plan = plan_step([0.02, 0.0], [0.2, 0.0], LEFT, RIGHT)
    assert not plan.step and plan.location is None
    np.testing.assert_allclose(plan.x_f, [0.04, 0.0])


@pytest.mark.parametrize("v", [0.6, 1.0, 1.6])
def test_large_push_steps_forward_within_limits(v):
    p = StepParams()
    plan = plan_step([0.02, 0.0], [v, 0.0], LEFT, RIGHT, p)
    assert plan.step and plan.location[0] > 0.2
    assert p.t_min - 1e-9 <= plan.time_s <= p.t_max + 1e-9
    stance = np.array(LEFT if plan.swing_foot == "right" else RIGHT)
    assert np.all(np.abs(plan.location - stance) <= np.array(p.step_max) + 1e-9)
    assert abs(plan.location[1] - stance[1]) >= p.width_min - 1e-9
    assert plan.x_f[0] == pytest.approx((plan.location[0] + stance[0]) / 2)


def test_backward_and_lateral_pushes():
    back = plan_step([0.02, 0.0], [-1.0, 0.0], LEFT, RIGHT)
    assert back.step and back.location[0] < 0
    side = plan_step([0.02, 0.0], [0.0, 1.0], LEFT, RIGHT)
    assert side.step and side.swing_foot == "left" and side.location[1] > LEFT[1]


def test_capture_point_definition():
    p = StepParams(com_height=1.0)
    np.testing.assert_allclose(dcm([0.0, 0.0], [1.0, 0.0], p), [1.0 / np.sqrt(9.81), 0.0])
    # at another height, by hand: xi = c + v / sqrt(g / z_0) (a height of 1 m hides a wrong omega)
    p = StepParams(com_height=0.85)
    np.testing.assert_allclose(dcm([0.1, -0.02], [0.5, 0.2], p),
                               [0.1 + 0.5 * math.sqrt(0.85 / 9.81), -0.02 + 0.2 * math.sqrt(0.85 / 9.81)], rtol=1e-12)


def test_bad_input():
    with pytest.raises(ValueError, match="com_vel_xy"):
        plan_step([0, 0], [np.nan, 0], LEFT, RIGHT)
    with pytest.raises(ValueError, match="t_min"):
        StepParams(t_min=1.0, t_nom=0.5)


@pytest.mark.parametrize("w_tau, com_vel", [(0.1, (0.3, 0.05)), (1.0, (0.25, 0.02)), (0.1, (0.9, 0.25))])
def test_the_step_time_and_location_are_those_of_an_independent_solve(w_tau, com_vel):
    """The module docstring's QP written again in CVXPY (not the DAQP matrices of _solve): the same
    step location, step time and final CoM state; the first two cases keep the step's x (and the
    second its time) off their bounds, the third is a large push at the bounds."""
    import cvxpy as cvx

    p = StepParams(v_max=100.0, w_tau=w_tau)  # the velocity bound's re-solve left out
    left, right = np.array([0.0, 0.14]), np.array([0.0, -0.14])
    c, v = np.array([0.05, 0.0]), np.array(com_vel)
    plan = plan_step(c, v, left, right, p)
    assert plan.step and plan.swing_foot == "left"
    w = math.sqrt(9.81 / p.com_height)
    xi = c + v / w
    half = np.array([p.foot_half_length - p.margin, p.foot_half_width - p.margin])
    u0 = np.clip(xi, right - half, right + half)  # the stance CoP, as far towards the DCM as the sole allows
    d, tau_nom = xi - u0, math.exp(w * p.t_nom)
    u_nom = u0 + 2 * d * tau_nom
    u_nom[1] = u0[1] + max(2 * p.foot_half_width + p.width_min, u_nom[1] - u0[1])
    u, tau, b = cvx.Variable(2), cvx.Variable(), cvx.Variable(2)
    objective = (p.w_u * cvx.sum_squares(u - u_nom) + p.w_tau * cvx.square(tau - tau_nom)
                 + p.w_b * cvx.sum_squares(b + (u - right) / 2))
    constraints = [u + b - d * tau == u0, cvx.abs(u[0] - right[0]) <= p.step_max[0],
                   u[1] >= right[1] + p.width_min, u[1] <= right[1] + p.step_max[1],
                   tau >= math.exp(w * p.t_min), tau <= math.exp(w * p.t_max)]
    cvx.Problem(cvx.Minimize(objective), constraints).solve(solver=cvx.CLARABEL)
    np.testing.assert_allclose(plan.location, u.value, atol=1e-6)
    assert plan.time_s == pytest.approx(math.log(float(tau.value)) / w, abs=1e-6)
    np.testing.assert_allclose(plan.x_f, (u.value + right) / 2, atol=1e-6)
