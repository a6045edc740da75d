"""DCM step optimiser: no step within the ankle strategy's capacity, a bounded step beyond it."""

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


def test_bad_input():
    with pytest.raises(ValueError, match="com_vel_xy"):
        plan_step([0, 0], [np.nan, 0], LEFT, RIGHT)
    with pytest.raises(ValueError, match="t_min"):
        StepParams(t_min=1.0, t_nom=0.5)
