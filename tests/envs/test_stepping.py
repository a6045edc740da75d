"""The stepping terms of the lab preset's reward (vpush_lib.envs.stepping), computed by hand at a
state whose capture point is inside the stance polygon and at one where it is outside."""

import math

import numpy as np
import pytest

from vpush_lib.envs import lab
from vpush_lib.envs.lab import LabConfig, LabPushEnv
from vpush_lib.envs.stepping import SteppingConfig, StepTracker, capture_point, in_stance_polygon
from vpush_lib.errors import ParameterError
from vpush_lib.sim.robot import SOLE_SIZE

H = 1.0  # m: the CoM height of these hand cases, omega = sqrt(9.81)
OMEGA = math.sqrt(9.81 / H)
#: both soles side by side, 0.25 m apart: the stance polygon spans x in [-0.115, 0.115] (2 cm margin)
SOLES = np.array([[0.0, 0.125, 0.0], [0.0, -0.125, 0.0]])


def test_the_capture_point_is_the_com_plus_its_velocity_over_omega():
    assert capture_point([0.1, -0.2, 1.0], [0.5, 0.3, 0.0], H) == pytest.approx((0.1 + 0.5 / OMEGA, -0.2 + 0.3 / OMEGA))


def test_the_stance_polygon_is_the_hull_of_both_soles_shrunk_by_the_margin():
    half_x = 0.5 * SOLE_SIZE[0] - 0.02
    assert in_stance_polygon((half_x - 1e-6, 0.0), SOLES, 0.02)
    assert not in_stance_polygon((half_x + 1e-6, 0.0), SOLES, 0.02)
    assert in_stance_polygon((0.0, 0.125 + 0.5 * SOLE_SIZE[1] - 0.02 - 1e-6), SOLES, 0.02)
    # a diagonal stance: a bounding-box corner outside both rectangles is outside the hull
    diag = np.array([[0.2, 0.125, 0.0], [-0.2, -0.125, 0.0]])
    assert in_stance_polygon((0.0, 0.0), diag, 0.0)
    assert not in_stance_polygon((0.3, -0.2), diag, 0.0)


def _still(vx: float) -> tuple:
    """A CoM at the origin moving at vx (m/s): the capture point is at x = vx / omega."""
    return np.array([0.0, 0.0, H]), np.array([vx, 0.0, 0.0])


def test_a_lift_costs_only_while_the_capture_point_is_inside():
    cfg = SteppingConfig(lift_penalty=2.0, touchdown_bonus=10.0, margin_m=0.02, min_swing_s=0.0)
    tr = StepTracker(cfg, H, 500.0)
    inside, outside = _still(0.05), _still(0.6)  # xi = 0.016 m (inside) and 0.19 m (beyond 0.115 m)
    assert capture_point(*inside, H)[0] < 0.115 < capture_point(*outside, H)[0]
    assert tr.tick(*inside, SOLES, [600.0, 600.0]) == (0.0, 0.0)       # both down: no cost
    assert tr.tick(*inside, SOLES, [0.0, 600.0]) == (2.0, 0.0)         # a foot up, xi inside: the cost
    assert tr.tick(*outside, SOLES, [0.0, 600.0]) == (0.0, 0.0)        # a foot up, xi outside: free


def test_a_touch_down_pays_once_when_the_step_was_needed_and_captures():
    cfg = SteppingConfig(lift_penalty=2.0, touchdown_bonus=10.0, margin_m=0.02, min_swing_s=0.1)
    inside, outside = _still(0.05), _still(0.6)
    stepped = np.array([[0.3, 0.125, 0.0], [0.0, -0.125, 0.0]])  # the left foot landed 0.3 m ahead
    xi_after = (np.array([0.19, 0.0, H]), np.zeros(3))              # xi = 0.19 m, inside the new hull
    assert in_stance_polygon((0.19, 0.0), stepped, 0.02) and not in_stance_polygon((0.19, 0.0), SOLES, 0.02)
    tr = StepTracker(cfg, H, 500.0)
    for _ in range(60):  # 0.12 s in the air with xi outside
        assert tr.tick(*outside, SOLES, [0.0, 600.0]) == (0.0, 0.0)
    assert tr.tick(*xi_after, stepped, [600.0, 600.0]) == (0.0, 10.0)
    assert tr.tick(*xi_after, stepped, [600.0, 600.0]) == (0.0, 0.0)  # once per step
    assert tr.steps == 1
    # not needed: a swing with xi inside all along pays nothing at landing (and costs each tick)
    tr.reset()
    for _ in range(60):
        assert tr.tick(*inside, SOLES, [0.0, 600.0]) == (2.0, 0.0)
    assert tr.tick(*inside, SOLES, [600.0, 600.0]) == (0.0, 0.0)
    # not captured: xi still outside the new hull at landing
    tr.reset()
    for _ in range(60):
        tr.tick(*outside, SOLES, [0.0, 600.0])
    assert tr.tick(*_still(2.0), stepped, [600.0, 600.0]) == (0.0, 0.0)
    # too short a swing (a stamp): 20 ms in the air
    tr.reset()
    for _ in range(10):
        tr.tick(*outside, SOLES, [0.0, 600.0])
    assert tr.tick(*xi_after, stepped, [600.0, 600.0]) == (0.0, 0.0)


def test_bad_stepping_parameters_name_the_parameter_and_range():
    for kw, name in [({"lift_penalty": -1.0}, "lift_penalty"), ({"margin_m": 0.1}, "margin_m"),
                     ({"touchdown_bonus": float("nan")}, "touchdown_bonus")]:
        with pytest.raises(ParameterError, match=f"SteppingConfig.{name}=.*allowed"):
            SteppingConfig(**kw).validate()
    with pytest.raises(ParameterError, match="push_large_ns"):
        LabConfig(push_large_ns=(150.0, 60.0)).validate()
    with pytest.raises(ParameterError, match="push_sampler"):
        LabConfig(push_sampler="normal").validate()


def test_a_lab_config_from_json_rebuilds_its_nested_configs():
    cfg = LabConfig(**{"stepping": {"lift_penalty": 2.0}, "push_large_ns": [60.0, 150.0]})
    assert cfg.stepping == SteppingConfig(lift_penalty=2.0) and cfg.push_large_ns == (60.0, 150.0)


def test_the_command_line_sets_nested_fields_and_pairs():
    from vpush_lib.cli import _lab_env

    assert _lab_env("push_sampler=mixture,push_large_ns=60:150,stepping.lift_penalty=2") == {
        "push_sampler": "mixture", "push_large_ns": [60.0, 150.0], "stepping": {"lift_penalty": 2.0}}


def test_the_mixture_draws_half_small_half_large_pushes(valkyrie_dir):
    e = LabPushEnv(LabConfig(push_sampler="mixture", ground_truth=False, settle_s=0.0))
    try:
        rng = np.random.default_rng(0)
        imp = np.array([pu.impulse_ns for _ in range(300) for pu in e.sample_pushes(rng)])
        small, large = imp[imp <= 50.0], imp[imp >= 60.0]
        assert len(small) + len(large) == len(imp) == 900
        assert 0.45 < len(small) / len(imp) < 0.55
        assert small.min() >= 10.0 and large.max() <= 150.0
        durations = {pu.duration_s for pu in e.sample_pushes(rng)}
        assert durations == {0.04}
    finally:
        e.close()


def test_aimed_large_pushes_point_into_their_cone_and_leave_the_default_stream_alone(valkyrie_dir):
    """push_large_aim_share=1: every large push's force heading lies in push_large_aim_deg, the small
    ones stay all round; with aiming off (the default) the mixture draws what it drew before the option."""
    aimed = LabPushEnv(LabConfig(push_sampler="mixture", push_large_aim_share=1.0,
                                 push_large_aim_deg=(-30.0, 30.0), ground_truth=False, settle_s=0.0))
    plain = LabPushEnv(LabConfig(push_sampler="mixture", ground_truth=False, settle_s=0.0))
    try:
        rng = np.random.default_rng(1)
        pushes = [pu for _ in range(200) for pu in aimed.sample_pushes(rng)]
        heading = np.array([(pu.direction_deg + 180.0) % 360.0 - 180.0 for pu in pushes])
        large = np.array([pu.impulse_ns >= 60.0 for pu in pushes])
        assert large.sum() > 200 and np.all(np.abs(heading[large]) <= 30.0)
        assert np.abs(heading[~large]).max() > 150.0  # the small ones still come from behind the robot too
        assert all(0.0 <= pu.direction_deg < 360.0 for pu in pushes)
        r1, r2 = np.random.default_rng(7), np.random.default_rng(7)
        for _ in range(20):  # the plain mixture's draws, by hand: which half, the impulse, the heading
            by_hand = []
            for _t in (1.0, 6.0, 11.0):
                lo, hi = (10.0, 50.0) if r2.random() < 0.5 else (60.0, 150.0)
                by_hand.append((r2.uniform(lo, hi), r2.uniform(0.0, 360.0)))
            assert [(pu.impulse_ns, pu.direction_deg) for pu in plain.sample_pushes(r1)] == by_hand
    finally:
        for e in (aimed, plain):
            e.close()
    with pytest.raises(ParameterError, match="push_large_aim_share"):
        LabConfig(push_large_aim_share=1.5).validate()
    with pytest.raises(ParameterError, match="push_large_aim_deg"):
        LabConfig(push_large_aim_deg=(45.0, -45.0)).validate()


def test_the_step_reward_subtracts_the_mean_lift_and_adds_the_touch_down(valkyrie_dir, monkeypatch):
    """The environment's reward: the lab's mean over 20 ticks, less the mean lift cost, plus the bonus."""
    costs = iter([(1.0, 0.0)] * 10 + [(0.0, 0.0)] * 9 + [(0.0, 5.0)])
    monkeypatch.setattr(StepTracker, "tick", lambda self, *a: next(costs))
    e = LabPushEnv(LabConfig(pushes=[], ground_truth=False, settle_s=0.0,
                             stepping=SteppingConfig(lift_penalty=1.0, touchdown_bonus=5.0)))
    off = LabPushEnv(LabConfig(pushes=[], ground_truth=False, settle_s=0.0))
    try:
        e.reset(seed=0)
        off.reset(seed=0)
        _, r, _, _, info = e.step(e.hold_action)
        _, r0, *_ = off.step(off.hold_action)
        assert r == pytest.approx(r0 - 10.0 / 20 + 5.0, rel=1e-12)
        assert info["stepping"] == {"lift": pytest.approx(0.5), "touchdown": 5.0}
    finally:
        e.close()
        off.close()
    assert lab.LabConfig().stepping.active is False  # the lab has neither term
