"""vpush_lib.learning.quality: the balance-quality measures, on made-up traces and on the lab's PD hold."""

import numpy as np
import pytest

from vpush_lib.learning import quality as q


def test_lift_offs_count_each_loaded_to_unloaded_transition():
    c = np.array([[1, 1], [1, 0], [1, 0], [1, 1], [0, 1], [0, 0]], dtype=bool)
    assert q.lift_offs(c) == 3  # right at 1, left at 4, right at 5 (and one touch-down, right at 3)
    assert q.lift_offs(np.ones((10, 2), dtype=bool)) == 0


def test_flights_are_runs_of_two_samples_with_both_feet_unloaded():
    c = np.ones((12, 2), dtype=bool)
    c[2] = False  # one sample: not a flight
    c[5:8] = False  # three samples: one flight
    c[10:12] = False  # two samples: one flight
    assert q.flights(c) == 2 and q.flights(c, min_samples=3) == 1


def test_path_length_is_horizontal():
    xyz = np.array([[0, 0, 0], [0.03, 0.04, 5.0], [0.03, 0.04, -2.0]])
    assert q.path_length(xyz) == pytest.approx(0.05)
    soles = np.stack([xyz, xyz], axis=1)  # n x 2 x 3: both soles summed
    assert q.path_length(soles) == pytest.approx(0.10)


def test_the_high_frequency_share_splits_the_power_at_2_hz():
    t = np.arange(250) / 25.0
    slow = np.sin(2 * np.pi * 1.0 * t)[:, None] * np.ones(11)
    fast = np.sin(2 * np.pi * 5.0 * t)[:, None] * np.ones(11)
    assert q.high_frequency_share(slow + 3.0, 25.0) == pytest.approx(0.0, abs=1e-12)
    assert q.high_frequency_share(fast, 25.0) == pytest.approx(1.0, abs=1e-12)
    assert q.high_frequency_share(slow + fast, 25.0) == pytest.approx(0.5, abs=1e-9)
    assert q.high_frequency_share(np.ones((50, 11)), 25.0) == 0.0


def _trace(com_speed, sole_speed=0.0, contact=True, fell=False):
    n = 101
    return {"t": np.arange(n) / 25.0, "contact": np.full((n, 2), contact), "fell": fell,
            "com_vel": np.tile([com_speed, 0.0, 0.0], (n, 1)), "sole_speed": np.full((n, 2), sole_speed)}


def test_at_rest_needs_both_feet_loaded_and_slow_com_and_soles():
    assert q.at_rest(_trace(0.01), 4.0)
    assert not q.at_rest(_trace(0.08), 4.0)
    assert not q.at_rest(_trace(0.01, sole_speed=0.05), 4.0)
    assert not q.at_rest(_trace(0.01, contact=False), 4.0)
    assert not q.at_rest(_trace(0.01, fell=True), 4.0)
    assert not q.at_rest(_trace(0.01), 9.0)  # the trace ends before: not at rest


def test_asymmetry_of_the_max_impulse():
    assert q.asymmetry({"left": 215.0, "right": 120.0}) == pytest.approx(95 / 215)
    assert q.asymmetry({"left": 80.0, "right": 80.0}) == 0.0


def _block(lift, travel, pelvis, push_lifts, flight_share=0.0, rest=True, mi=None):
    pushes = {k: {"survived": True, "lift_offs": n, "at_rest": rest} for k, n in push_lifts.items()}
    out = {"quiet_stance": {"lift_offs": lift, "sole_travel_m": travel, "pelvis_travel_m": pelvis},
           "pushes": pushes, "flight_share": flight_share}
    if mi:
        out["max_impulse_ns"] = mi
    return out


def test_targets_score_a_policy_against_the_pd_hold():
    pd = _block(0, 0.002, 0.01, {"small_forward": 0, "large_forward": 3},
                mi={"forward": 45, "backward": 30, "left": 75, "right": 85})
    good = _block(0, 0.004, 0.02, {"small_forward": 0, "large_forward": 1},
                  mi={"forward": 95, "backward": 60, "left": 80, "right": 90})
    t = q.targets(good, pd)
    assert all(v["met"] for v in t.values()), t
    assert t["no_step_where_pd_stands"]["value"] == "1 of 1"
    stamping = _block(3, 0.17, 0.1, {"small_forward": 4, "large_forward": 6}, flight_share=0.5, rest=False,
                      mi={"forward": 165, "backward": 215, "left": 215, "right": 120})
    t = q.targets(stamping, pd)
    unmet = {k for k, v in t.items() if not v["met"]}
    assert unmet == {"quiet_lift_offs", "quiet_sole_travel_m", "quiet_pelvis_travel_m", "no_step_where_pd_stands",
                     "flight_share", "at_rest_share"}
    assert t["max_impulse_sagittal"]["value"] == pytest.approx(min(165 / 45, 215 / 30))


def test_the_lab_pd_hold_stands_still_and_absorbs_a_small_push(valkyrie_dir):
    env = q.make_env("lab")
    try:
        block = q.quality(lambda _obs: env.hold_action, env, impulses={"small": 20.0}, stance_s=4.0)
    finally:
        env.close()
    quiet = block["quiet_stance"]
    assert quiet["survived"] and quiet["lift_offs"] == 0 and quiet["sole_travel_m"] < 0.01
    assert set(block["pushes"]) == {"small_forward", "small_left", "small_backward", "small_right"}
    assert all(v["survived"] and v["lift_offs"] == 0 for v in block["pushes"].values())
    assert block["high_frequency_share"] == 0.0  # constant targets
    assert block["flight_share"] == 0.0
