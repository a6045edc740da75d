"""vpush_lib.learning.quality: the balance-quality measures, on made-up traces and on the lab's PD hold."""

import numpy as np
import pytest

from vpush_lib.errors import ParameterError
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


def _rest_trace(speeds, fell=False):
    """A 25 Hz trace whose CoM moves at ``speeds`` (m/s, along x), both feet loaded and still."""
    speeds = np.asarray(speeds, float)
    n = len(speeds)
    com = np.zeros((n, 3))
    com[:, 0] = np.concatenate([[0.0], np.cumsum(speeds[1:]) / 25.0])
    return {"t": np.arange(n) / 25.0, "contact": np.ones((n, 2), bool), "fell": fell,
            "com_vel": np.column_stack([speeds, np.zeros(n), np.zeros(n)]), "sole_speed": np.zeros((n, 2)),
            "com": com}


def test_rest_time_is_the_start_of_the_last_run_at_rest_after_the_push():
    # rests until 1 s, moves from 1 s to 2 s (with a still sample at 1.4 s), rests from 2 s on
    speeds = np.zeros(126)
    speeds[25:50] = 0.2
    speeds[35] = 0.0  # a moment at rest inside the motion does not count
    assert q.rest_time(_rest_trace(speeds), 1.0) == pytest.approx(1.0)
    assert q.rest_time(_rest_trace(np.zeros(126)), 1.0) == 0.0  # never moved: at rest at the push
    moving_at_end = speeds.copy()
    moving_at_end[-1] = 0.2
    assert q.rest_time(_rest_trace(moving_at_end), 1.0) is None  # never settles
    assert q.rest_time(_rest_trace(speeds, fell=True), 1.0) is None


def test_com_peak_is_the_largest_excursion_per_axis_from_the_last_sample_before_the_push():
    tr = _rest_trace(np.zeros(101))
    tr["com"] = np.tile([0.1, 0.0, 1.0], (101, 1))
    tr["com"][:24] = [0.5, 0.5, 0.5]  # before the push (t < 1 s): not counted, except the last sample
    tr["com"][25] = [0.11, 0.0, 1.0]  # the push's first sample has moved already
    tr["com"][40] = [0.13, -0.02, 1.0]
    tr["com"][60] = [0.09, 0.01, 0.99]
    assert q.com_peak(tr, 1.0) == pytest.approx([0.03, 0.02, 0.01])


def _ev(quiet, floor, sweep, mi, small_lifts=0):
    pushes = {f"small_{d}": {"impulse_ns": 30.0, "direction": d, "survived": True, "lift_offs": small_lifts,
                             "flights": 0, "at_rest": True} for d in ("forward", "left", "backward", "right")}
    block = {"quiet_stance": dict(zip(("lift_offs", "sole_travel_m", "pelvis_travel_m"), quiet)), "pushes": pushes,
             "noise_floor": {"peak_m": dict(zip("xyz", floor))}, "step_sweep": [
                 {"impulse_ns": j, "direction": d, "survived": s is not None, "steps": s or 0, "flights": 0,
                  "at_rest": s is not None} for d in ("forward", "backward") for j, s in sweep]}
    return {"quality": {"policy": block},
            "max_impulse_ns": {d: {"policy": p, "pd_baseline": b} for d, (p, b) in mi.items()},
            "policy": {"shin_push_108ns": {"survived": True, "steps": 1}, "drop_0p55m": {"survived": True}}}


def test_shipping_targets_read_an_evaluation_record():
    pd = {"forward": 60, "left": 80, "backward": 40, "right": 80}
    good = _ev((0, 0.004, 0.02), (0.01, 0.008, 0.002), [(0, 0), (60, 0), (100, 1), (160, 2)],
               {d: (2.5 * b, b) for d, b in pd.items()})
    t = q.shipping_targets(good)
    assert set(t) == set(q.SHIPPING_TARGETS)
    assert all(v["met"] for v in t.values()), {k: v for k, v in t.items() if not v["met"]}
    assert t["steps_grow_with_impulse"]["value"] == "forward 0/0/1/2; backward 0/0/1/2"  # from the sweep
    assert t["max_impulse_sagittal"]["value"] == pytest.approx(2.5)
    bad = _ev((1, 0.02, 0.067), (0.046, 0.01, 0.002), [(0, 0), (60, 3), (100, 2), (160, None)],
              {"forward": (50, 60), "left": (85, 80), "backward": (65, 40), "right": (80, 80)}, small_lifts=1)
    t = q.shipping_targets(bad)
    unmet = {k for k, v in t.items() if not v["met"]}
    assert unmet == {"quiet_lift_offs", "quiet_sole_travel_m", "quiet_pelvis_travel_m", "noise_floor_m",
                     "small_pushes_no_lift", "steps_grow_with_impulse", "max_impulse_sagittal", "max_impulse_lateral"}
    assert t["max_impulse_sagittal"]["value"] == pytest.approx(50 / 60)
    assert t["max_impulse_lateral"]["value"] == pytest.approx(1.0)
    assert t["noise_floor_m"]["value"] == "0.046 / 0.010 / 0.002"
    assert "steps_at_100ns" not in unmet  # 2 steps at 100 N s, at rest: met


def test_the_standing_height_and_sway_read_the_second_half_of_an_unpushed_trace():
    tr = _rest_trace(np.zeros(100))
    tr["com"] = np.zeros((100, 3))
    tr["com"][:50, 2] = 0.5  # settling: not read
    tr["com"][50:, 2] = np.where(np.arange(50) % 2, 1.02, 1.00)
    tr["com"][50:, 0] = np.linspace(0.0, 0.004, 50)
    assert q.standing_height(tr) == pytest.approx(1.01)
    assert q.com_travel(tr) == pytest.approx([0.004, 0.0, 0.02])
    tr["fell"] = True
    assert q.standing_height(tr) is None


def test_the_anatomy_of_a_fall_without_a_step():
    """A made-up forward fall 1.5 s after a push at 1 s: both feet stay loaded, the left sole's
    reference point rises 12 cm while loaded (tipping onto its toe), the right one's 24 cm only while
    unloaded (does not count); and a survived push with one step."""
    n, dt = 64, 0.04
    t = np.arange(n) * dt  # the push at sample 25 (1.0 s), the fall at the last sample (2.52 s)
    contact = np.ones((n, 2), bool)
    soles = np.zeros((n, 2, 3))
    soles[:, 0, 2] = np.clip((t - 1.0) * 0.1, 0.0, 0.12)
    soles[:, 1, 2] = 0.01  # already 1 cm up at the push: the rise is from there
    soles[40:45, 1, 2] = 0.25  # a swing: higher than the tipping sole, but unloaded
    contact[40:45, 1] = False
    soles[45:, 1, 0] = 0.18  # it lands 18 cm ahead (along the push, direction 0) and 5 cm aside
    soles[45:, 1, 1] = 0.05
    com = np.zeros((n, 3))
    com[25:, 0] = np.linspace(0.0, 0.9, n - 25)
    com[25:, 1] = np.linspace(0.0, 0.12, n - 25)
    fall = q.fall_anatomy({"t": t, "contact": contact, "soles": soles, "com": com, "fell": True}, 1.0)
    assert fall["fell"] and fall["fell_after_s"] == pytest.approx(t[-1] - 1.0)
    assert fall["lift_offs"] == 1 and fall["both_loaded_at_end"]
    assert fall["first_lift_after_s"] == pytest.approx(t[40] - 1.0) and fall["longest_step_m"] == pytest.approx(0.18)
    assert q.fall_anatomy({"t": t, "contact": contact, "soles": soles, "com": com, "fell": True}, 1.0,
                          direction_deg=180.0)["longest_step_m"] == pytest.approx(-0.18)  # against a backward push
    assert fall["loaded_sole_rise_m"] == pytest.approx(0.12)  # not the unloaded right sole's 24 cm
    assert fall["com_travel_m"] == pytest.approx(np.hypot(0.9, 0.12))
    stood = q.fall_anatomy({"t": t, "contact": contact, "soles": np.zeros((n, 2, 3)), "com": com, "fell": False}, 1.0)
    assert stood["fell_after_s"] is None and stood["loaded_sole_rise_m"] == 0.0 and stood["longest_step_m"] == 0.0
    with pytest.raises(ParameterError, match="push_time_s=9.0"):
        q.fall_anatomy({"t": t, "contact": contact, "soles": soles, "com": com, "fell": True}, 9.0)
