"""Strategy labels on synthetic trials of each kind (Fig. 7 caption)."""

import numpy as np
import pandas as pd
import pytest

from vpush_lib.rollouts import SCHEMA
from vpush_lib.strategies import Thresholds, label_steps, label_trials


def _trial(tid, foot_v=0.0, L=0.0, vz=0.0, n=20):
    rows = []
    for k in range(n):
        active = 8 <= k < 13
        row = {c: 0.0 for c in SCHEMA}
        row.update(trial_id=tid, t=0.04 * k, push_time_s=0.3, survived=True, link="pelvis", status="ok",
                   left_foot_vx=foot_v if active else 0.0, L_y=L if active else 0.0,
                   com_vz=vz if active else 0.0)
        rows.append(row)
    return rows


@pytest.fixture
def trials():
    rows = _trial(0) + _trial(1, L=20.0) + _trial(2, vz=0.1) + _trial(3, foot_v=0.5, vz=0.1, L=20.0)
    return pd.DataFrame(rows)


def test_each_kind_gets_its_label(trials):
    labels = label_trials(trials)
    assert labels.to_dict() == {0: "ankle", 1: "hip", 2: "toe", 3: "step"}


def test_step_labels_and_thresholds(trials):
    steps = label_steps(trials)
    assert set(steps[trials.trial_id == 3].unique()) == {"ankle", "step"}
    loose = label_trials(trials, Thresholds(com_vz=0.5, angular_momentum=50.0))
    assert loose[1] == "ankle" and loose[2] == "ankle" and loose[3] == "step"
    with pytest.raises(ValueError, match="foot_speed"):
        Thresholds(foot_speed=0.0)
