"""vpush_lib.report.quality: chapter II's balance-quality tables from evaluation records."""

from vpush_lib.learning.quality import EVALUATION_TARGETS, TARGETS, evaluation_targets, targets
from vpush_lib.report.quality import pushes_frame, targets_frame


def _block(lift, fell_large=False):
    pushes = {"small_forward": {"impulse_ns": 30.0, "direction": "forward", "survived": True, "lift_offs": lift,
                                "sole_travel_m": 0.02 * lift, "at_rest": True, "flights": 0},
              "large_forward": {"impulse_ns": 90.0, "direction": "forward", "survived": not fell_large,
                                "lift_offs": 2, "sole_travel_m": 0.3, "at_rest": False, "flights": 0}}
    return {"quiet_stance": {"lift_offs": lift, "sole_travel_m": 0.001 + lift * 0.05, "pelvis_travel_m": 0.01},
            "pushes": pushes, "flight_share": 0.0, "high_frequency_share": 0.1,
            "max_impulse_ns": {"forward": 50.0 + 50 * lift, "backward": 40.0, "left": 70.0, "right": 80.0}}


def _evaluation(lift):
    pol, pd = _block(lift), _block(0, fell_large=True)
    return {"quality": {"policy": pol, "pd_hold": pd, "targets": targets(pol, pd)}}


def test_the_targets_table_has_a_row_per_target_and_says_met_or_missed():
    df = targets_frame({"a": _evaluation(0), "b": _evaluation(3)})
    assert list(df.index) == [*TARGETS.values(), *EVALUATION_TARGETS.values()]
    assert df.loc[EVALUATION_TARGETS["drop_lands"], "a"] == "n/a"  # no drop in this record
    assert list(df.columns) == ["a", "a: PD hold", "b"]  # one environment, one PD hold: shown once
    row = df.loc[TARGETS["quiet_lift_offs"]]
    assert row["a"] == "0 (met)" and row["b"] == "3 (missed)" and row["a: PD hold"] == "0"


def test_policies_of_other_environments_each_show_their_pd_hold():
    other = _evaluation(3)
    other["quality"]["pd_hold"] = _block(1)  # another environment's hold
    df = targets_frame({"a": _evaluation(0), "b": _evaluation(3), "c": other})
    assert list(df.columns) == ["a", "a: PD hold", "b", "c", "c: PD hold"]
    assert list(pushes_frame({"a": _evaluation(0), "c": other}).columns) == ["a", "a: PD hold", "c", "c: PD hold"]


def test_the_pushes_table_reads_lift_offs_travel_rest_and_falls():
    df = pushes_frame({"a": _evaluation(3)})
    assert list(df.columns) == ["a", "a: PD hold"]
    assert df.loc["30 N s forward", "a"] == "3 lift-offs, 6.0 cm, at rest"
    assert df.loc["90 N s forward", "a: PD hold"] == "falls"
    assert df.loc["unpushed, 10 s", "a"].startswith("3 lift-offs")


def test_an_evaluation_without_a_quality_block_adds_no_column():
    df = targets_frame({"a": _evaluation(0), "old": {"max_impulse_ns": {}}})
    assert "old" not in df.columns


def test_the_evaluation_targets_read_the_shin_push_drop_noise_and_step_counts():
    """Lift-offs that grow with the impulse (survived pushes; <= 2 at the large one), the shin push
    survived by stepping, the drop landed, and standing under noise wherever the PD hold stands."""
    ev = _evaluation(0)
    ev["policy"] = {"shin_push_108ns": {"survived": True, "steps": 0}, "drop_0p55m": None}
    ev["pd_baseline"] = {"shin_push_108ns": {"survived": True, "steps": 1}, "drop_0p55m": {"survived": True}}
    ev["obs_noise"] = {"levels": [0.0, 0.1], "stands_where_pd_does": False,
                       "survival_rate": {"stance": {"policy": [1.0, 0.0], "pd_baseline": [1.0, 1.0]}}}
    t = evaluation_targets(ev)
    assert t["steps_grow_with_impulse"] == {"value": "forward 0/2", "met": True,
                                           "target": EVALUATION_TARGETS["steps_grow_with_impulse"]}
    assert t["shin_push_stepping"]["value"] == "survived, 0 steps" and not t["shin_push_stepping"]["met"]
    assert t["drop_lands"]["value"] == "not run" and not t["drop_lands"]["met"]
    assert t["noise_stands"]["value"] == "falls at 0.1" and not t["noise_stands"]["met"]
    pd = evaluation_targets(ev, "pd_baseline")
    assert pd["shin_push_stepping"]["met"] and pd["drop_lands"]["value"] == "landed" and "noise_stands" not in pd
    assert pd["steps_grow_with_impulse"]["value"] == "forward 0/fell"
    ev["quality"]["policy"]["pushes"]["large_forward"]["lift_offs"] = 3  # three steps at the large push
    assert not evaluation_targets(ev)["steps_grow_with_impulse"]["met"]
    ev["quality"]["policy"]["pushes"]["large_forward"]["lift_offs"] = 0  # fewer lift-offs for a larger push
    ev["quality"]["policy"]["pushes"]["small_forward"]["lift_offs"] = 1
    assert not evaluation_targets(ev)["steps_grow_with_impulse"]["met"]
    ev["quality"]["policy"]["pushes"]["small_forward"].update(lift_offs=0, survived=False)  # falls where a step is due
    ev["quality"]["policy"]["pushes"]["large_forward"].update(survived=False)
    assert evaluation_targets(ev)["steps_grow_with_impulse"]["value"] == "forward fell/fell"
    assert not evaluation_targets(ev)["steps_grow_with_impulse"]["met"]  # not met by falling everywhere
    df = targets_frame({"a": ev})
    assert df.loc[EVALUATION_TARGETS["shin_push_stepping"], "a: PD hold"] == "survived, 1 steps"


def test_the_shipping_table_sets_each_policy_beside_the_paper_and_the_pd_hold():
    from vpush_lib.learning.quality import SHIPPING_TARGETS
    from vpush_lib.report.quality import PAPER_READING, shipping_frame

    ev = _evaluation(0)
    ev["max_impulse_ns"] = {d: {"policy": 2.0 * b, "pd_baseline": b}
                            for d, b in {"forward": 60, "left": 80, "backward": 40, "right": 80}.items()}
    df = shipping_frame({"shipped": ev, "previous": _evaluation(3)})
    assert list(df.index) == list(SHIPPING_TARGETS.values())
    assert list(df.columns) == ["paper", "shipped", "previous", "PD hold"]
    assert set(PAPER_READING) == set(SHIPPING_TARGETS)
    assert df.loc[SHIPPING_TARGETS["quiet_lift_offs"], "shipped"] == "0 (met)"
    assert df.loc[SHIPPING_TARGETS["quiet_lift_offs"], "previous"] == "3 (missed)"
    assert df.loc[SHIPPING_TARGETS["max_impulse_sagittal"], "shipped"] == "2 (met)"
    assert df.loc[SHIPPING_TARGETS["max_impulse_sagittal"], "previous"] == "n/a"  # no max-impulse record
    assert df.loc[SHIPPING_TARGETS["max_impulse_sagittal"], "PD hold"] == "1"
    assert df.loc[SHIPPING_TARGETS["noise_floor_m"], "shipped"] == "n/a"  # an evaluation older than the measure
