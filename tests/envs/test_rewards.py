"""Reward (4) and the study's added terms (vpush_lib.envs.rewards), without a simulator."""

import math

import numpy as np
import pytest

from vpush_lib.envs import rewards
from vpush_lib.envs.rewards import ADDED_TERMS, PAPER_TERMS, TERMS, Nominal, RewardConfig


def _standing(**over):
    """A ground truth ``m`` of a robot standing still on both feet, 0.28 m apart, at 1.05 m."""
    m = dict(soles=np.array([[0.0, 0.14, 0.0], [0.0, -0.14, 0.0]]), com=np.array([0.0, 0.0, 1.05]),
             com_vel=np.zeros(3), normal_force=np.array([666.0, 666.0]), torso_rp=(0.0, 0.0),
             sole_vel=np.zeros((2, 3)), body_contact=False)
    m.update(over)
    return m


NOMINAL = Nominal(com_height=1.05, weight_n=1332.0, omega=math.sqrt(9.81 / 1.05), stance0=(0.0, -0.28))
UPRIGHT = (0.0, 0.0, 0.0, 1.0)


def test_every_term_is_labelled_the_papers_or_the_studys():
    assert set(PAPER_TERMS) | set(ADDED_TERMS) == set(TERMS) and not set(PAPER_TERMS) & set(ADDED_TERMS)
    _, terms = rewards.reward(_standing(), 0.0, 0.0, RewardConfig(), NOMINAL, UPRIGHT)
    assert set(PAPER_TERMS) <= set(terms) <= set(TERMS)
    assert set(terms) - set(PAPER_TERMS) == {"feet"}  # the one added term on by default
    assert list(terms) == [t for t in TERMS if t in terms]  # summed in TERMS' order


def test_a_robot_standing_at_the_nominal_pose_earns_every_weight():
    """Every exp term at its weight, no contact charge, no power: the reward's ceiling."""
    rc = RewardConfig()
    r, terms = rewards.reward(_standing(), 0.0, 0.0, rc, NOMINAL, UPRIGHT)
    assert terms["pose"] == rc.w_pose and terms["com_pos"] == rc.w_com_pos and terms["com_vel"] == rc.w_com_vel
    assert terms["grf"] == rc.w_grf and terms["feet"] == rc.w_feet and terms["contact"] == 0.0
    assert r == pytest.approx(rc.w_pose + rc.w_com_pos + rc.w_com_vel + rc.w_grf + rc.w_feet, rel=1e-12)


def test_speed_gate_frees_the_feet_of_a_fast_com():
    assert rewards.speed_gate(0.2, 1.0, None) == 0.2  # no gate: the plain still-feet factor
    assert rewards.speed_gate(0.2, 0.0, 0.3) == pytest.approx(0.2)  # CoM at rest: feet asked to be still
    assert rewards.speed_gate(0.2, 1.0, 0.3) == pytest.approx(1.0, abs=1e-4)  # 1 m/s: stepping costs nothing
    lo, mid = rewards.speed_gate(0.2, 0.01, 0.3), rewards.speed_gate(0.2, 0.09, 0.3)
    assert 0.2 < lo < mid < 1.0  # monotone in the CoM speed


def test_heading_of_a_pelvis_quaternion():
    assert rewards.heading(UPRIGHT) == 0.0
    assert rewards.heading((0.0, 0.0, math.sin(math.pi / 4), math.cos(math.pi / 4))) == pytest.approx(math.pi / 2)


def test_stance_term_turns_with_the_pelvis():
    """The stance is read in the pelvis' heading frame: a stance turned 90 deg with the pelvis is kept."""
    rc = RewardConfig(w_stance=0.2)
    yawed = (0.0, 0.0, math.sin(math.pi / 4), math.cos(math.pi / 4))
    turned = _standing(soles=np.array([[-0.14, 0.0, 0.0], [0.14, 0.0, 0.0]]))  # facing +y, the right sole is at +x
    assert rewards.reward(turned, 0.0, 0.0, rc, NOMINAL, yawed)[1]["stance"] == pytest.approx(0.2)
    assert rewards.reward(turned, 0.0, 0.0, rc, NOMINAL, UPRIGHT)[1]["stance"] < 0.2 * 1e-3
