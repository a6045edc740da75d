import math

import numpy as np
import pytest

from vpush_lib.control import capturability as cap
from vpush_lib.sim.constants import GRAVITY

MODEL = cap.CaptureModel(mass_kg=100.0, com_height_m=1.0, step_time_s=0.3, stance_width_m=0.3, com_offset_m=0.0,
                         sole_front_m=0.15, sole_back_m=0.1, sole_side_m=0.05, step_length_m=0.5,
                         separation_max_m=0.6, separation_min_m=0.2)


def test_ankle_strategy_is_the_sole_edge_over_the_pendulum_time_constant():
    w = math.sqrt(GRAVITY / 1.0)
    assert cap.max_impulse_ns(MODEL, "forward", 0) == pytest.approx(100.0 * w * 0.15)
    assert cap.max_impulse_ns(MODEL, "backward", 0) == pytest.approx(100.0 * w * 0.1)
    assert cap.max_impulse_ns(MODEL, "left", 0) == pytest.approx(100.0 * w * (0.15 + 0.05))


def test_the_bound_scales_with_the_pendulum_of_the_model_height():
    """At a CoM height of 0.9 m, by hand: the ankle bound m sqrt(g / z_0) x edge."""
    low = cap.CaptureModel(**{**MODEL.__dict__, "com_height_m": 0.9})
    assert low.omega == pytest.approx(math.sqrt(9.81 / 0.9), rel=1e-12)
    assert cap.max_impulse_ns(low, "forward", 0) == pytest.approx(100.0 * math.sqrt(9.81 / 0.9) * 0.15, rel=1e-12)


def test_one_forward_step_matches_the_capture_point_recursion():
    # xi_1 = e + (xi_0 - e) g must reach the new edge L + e: xi_0 <= e + L / g (Koolen et al. 2012)
    w = math.sqrt(GRAVITY)
    g = math.exp(w * 0.3)
    assert cap.max_impulse_ns(MODEL, "forward", 1) == pytest.approx(100.0 * w * (0.15 + 0.5 / g))
    d2 = 0.15 + (0.5 + 0.5 / g) / g  # two steps: one more L, discounted again
    assert cap.max_impulse_ns(MODEL, "forward", 2) == pytest.approx(100.0 * w * d2)


def test_a_pendulum_pushed_just_inside_the_bound_is_caught_and_just_outside_is_not():
    w = MODEL.omega
    for n in (1, 3):
        j = cap.max_impulse_ns(MODEL, "forward", n)
        for scale, caught in ((0.999, True), (1.001, False)):
            xi, support = scale * j / (MODEL.mass_kg * w), 0.0
            for _ in range(n):
                edge = support + MODEL.sole_front_m
                if xi <= edge:
                    break
                xi = edge + (xi - edge) * math.exp(w * MODEL.step_time_s)
                support += MODEL.step_length_m
            assert (xi <= support + MODEL.sole_front_m) is caught


def test_more_steps_never_hurt_and_sideways_only_every_other_step_gains():
    wide = cap.CaptureModel(**{**MODEL.__dict__, "separation_max_m": 1.0})
    table = cap.bounds_table(wide, n_steps=(0, 1, 2, 3, 4, 40))
    for d, row in table.items():
        vals = list(row.values())
        assert all(b >= a - 1e-9 for a, b in zip(vals, vals[1:])), d
    assert table["left"][2] == pytest.approx(table["left"][1])  # the far foot closing in gains nothing
    assert table["left"][3] > table["left"][2]
    assert table["left"] == table["right"]
    assert table["left"][40] < table["forward"][40]  # legs that cannot cross reach less to the side
    narrow = cap.bounds_table(MODEL, n_steps=(0, 4))["left"]
    # a side step starts on the far foot, whose edge lies behind the CoM: a short one is worse than none
    assert narrow[4] == pytest.approx(narrow[0])


def test_bad_input_is_named():
    with pytest.raises(ValueError, match=r"CaptureModel.step_time_s=0.0 is out of range"):
        cap.max_impulse_ns(cap.CaptureModel(**{**MODEL.__dict__, "step_time_s": 0.0}), "left", 1)
    with pytest.raises(ValueError, match=r"stance_width_m=0.1 is out of range: allowed \[separation_min_m=0.2"):
        cap.max_impulse_ns(cap.CaptureModel(**{**MODEL.__dict__, "stance_width_m": 0.1}), "left", 1)
    with pytest.raises(ValueError, match="direction='up'"):
        cap.max_impulse_ns(MODEL, "up", 1)
    with pytest.raises(ValueError, match=r"n_steps=-1 is out of range"):
        cap.max_impulse_ns(MODEL, "left", -1)


def test_valkyrie_model_from_the_environment(env_factory):
    env = env_factory(sense_hz=100.0)
    env.reset(seed=0)
    limits = cap.from_env(env)
    reach = cap.from_env(env, kinematic_reach=True)
    assert limits.mass_kg == pytest.approx(env.mass) and limits.com_height_m == pytest.approx(env.nominal_com_height)
    soles = env.measure()["soles"]
    assert limits.stance_width_m == pytest.approx(abs(soles[0][1] - soles[1][1]))
    assert reach.separation_max_m > limits.separation_max_m > limits.stance_width_m
    assert np.isfinite(cap.max_impulse_ns(reach, "left", 4))
