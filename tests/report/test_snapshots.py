"""Fig. 1's trials: one survived trial per strategy label, the median impulse of its label."""

import pandas as pd

from vpush_lib.report.snapshots import strategy_trials


def test_strategy_trials_pick_the_median_survived_trial_of_each_label():
    rows = [dict(trial_id=i, impulse_ns=j, direction_deg=d, link="pelvis", push_time_s=0.3, survived=ok)
            for i, j, d, ok in [(0, 10.0, 0.0, True), (1, 30.0, 90.0, True), (2, 20.0, 180.0, True),
                                (3, 150.0, 0.0, True), (4, 200.0, 0.0, False), (5, 60.0, 270.0, True)]]
    trials = pd.DataFrame(rows + rows)  # two rows per trial, as in a trial table
    labels = pd.Series({0: "ankle", 1: "ankle", 2: "ankle", 3: "step", 4: "step", 5: "hip"})
    picked = strategy_trials(trials, labels)
    assert set(picked) == {"ankle", "step", "hip"}  # no toe trial: no toe strip
    assert picked["ankle"]["trial_id"] == 2 and picked["ankle"]["impulse_ns"] == 20.0  # median of 10, 20, 30
    assert picked["step"]["trial_id"] == 3  # the fallen 200 N s trial is not shown
    assert picked["hip"] == {"trial_id": 5, "impulse_ns": 60.0, "direction_deg": 270.0, "link": "pelvis",
                             "push_time_s": 0.3}
