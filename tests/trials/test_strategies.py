"""Strategy labels on synthetic trials of each kind (Fig. 7 caption)."""

import pandas as pd
import pytest

from vpush_lib.trials.rollouts import SCHEMA
from vpush_lib.trials.strategies import Thresholds, calibrate, label_steps, label_trials


def _trial(tid, foot_v=0.0, L=0.0, vz=0.0, n=20):
    rows = []
    for k in range(n):
        active = 8 <= k < 13
        row = {c: 0.0 for c in SCHEMA}
        row.update(trial_id=tid, t=0.04 * k, push_time_s=0.3, survived=True, link="pelvis", status="ok",
                   left_foot_vx=foot_v if active else 0.0, L_y=L if active else 0.0,
                   com_vz=vz if active else 0.0, left_foot_x=foot_v * 0.1 * max(0, min(k, 13) - 8))
        row["left_foot_y"] = 0.138
        rows.append(row)
    return rows


@pytest.fixture
def trials():
    rows = _trial(0) + _trial(1, L=20.0) + _trial(2, vz=0.1) + _trial(3, foot_v=0.5, vz=0.1, L=20.0)
    return pd.DataFrame(rows)


def test_each_kind_gets_its_label(trials):
    labels = label_trials(trials)
    assert labels.to_dict() == {0: "ankle", 1: "hip", 2: "toe", 3: "step"}


def test_a_tapping_foot_is_not_a_step(trials):
    tap = pd.DataFrame(_trial(7, foot_v=0.5))
    tap["left_foot_x"] = 0.0  # fast but going nowhere
    assert label_trials(tap)[7] == "ankle"


def test_step_labels_and_thresholds(trials):
    steps = label_steps(trials)
    assert "step" in set(steps[trials.trial_id == 3].unique())  # once the foot has moved 8 cm
    loose = label_trials(trials, Thresholds(com_vz=0.5, angular_momentum=50.0))
    assert loose[1] == "ankle" and loose[2] == "ankle" and loose[3] == "step"
    with pytest.raises(ValueError, match="foot_speed"):
        Thresholds(foot_speed=0.0)


def test_calibration_ignores_the_policys_own_sway():
    quiet = pd.DataFrame(_trial(10, vz=0.08, n=40) + _trial(11, vz=0.08, n=40))
    quiet["impulse_ns"] = 0.0
    pushed = pd.DataFrame(_trial(12, vz=0.2) + _trial(13, vz=0.08))
    pushed["impulse_ns"] = 50.0
    df = pd.concat([quiet, pushed], ignore_index=True)
    th = calibrate(df)
    assert th.com_vz == pytest.approx(0.12)
    labels = label_trials(df, th)
    assert labels[12] == "toe" and labels[13] == "ankle" and labels[10] == "ankle"


def test_calibration_ignores_feet_that_wander_unpushed():
    """A policy whose feet drift 10 cm when nobody pushes it: the step needs 1.5 times that drift, so
    its unpushed and small-push trials are not steps, and a 40 cm step still is."""
    def drifting(tid, reach, impulse):
        d = pd.DataFrame(_trial(tid, foot_v=0.5, n=20))
        d["left_foot_x"] = [reach * max(0, min(k, 13) - 8) / 5 for k in range(20)]
        d["impulse_ns"] = impulse
        return d

    df = pd.concat([drifting(20, 0.10, 0.0), drifting(21, 0.10, 0.0), drifting(22, 0.15, 30.0),
                    drifting(23, 0.40, 100.0)], ignore_index=True)
    th = calibrate(df)
    assert th.step_displacement == pytest.approx(1.5 * 0.10, rel=0.02)
    labels = label_trials(df, th)
    assert labels[20] != "step" and labels[22] != "step" and labels[23] == "step"
    assert label_trials(df)[22] == "step"  # uncalibrated, the 15 cm wander is a step
