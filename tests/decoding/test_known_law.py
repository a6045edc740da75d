"""Rung (c)'s truth and score (vpush_lib.experiments.known_law), computed by hand."""

import math
from types import SimpleNamespace

import numpy as np
import pandas as pd
import pytest

from vpush_lib.control.controller import ControllerParams
from vpush_lib.experiments import known_law
from vpush_lib.sim.constants import GRAVITY

pytestmark = pytest.mark.quick


def _start(tid, c0, v0, z_f=1.0):
    return SimpleNamespace(trial_id=tid, c0=np.array(c0), v0=np.array(v0), origin=np.zeros(2),
                           u=np.array([1.0, 0.0]), z_f=z_f)


def test_the_truth_is_the_law_at_the_capture_offset_and_is_clipped():
    cp = ControllerParams(t_f_law=(0.4, 4.0))
    st = _start(0, [0.02, 0.3], [0.25, 0.9])  # only the push direction's components count
    d = 0.02 + 0.25 / math.sqrt(GRAVITY / 1.0)
    assert known_law.true_t_f(st, cp) == pytest.approx(0.4 + 4.0 * d)
    assert known_law.true_t_f(_start(1, [5.0, 0.0], [0.0, 0.0]), cp) == pytest.approx(cp.t_f_range[1])


def test_the_score_is_the_median_relative_error_against_the_truth():
    cp = ControllerParams(t_f_law=(0.4, 4.0))
    starts = [_start(i, [0.01 * (i + 1), 0.0], [0.0, 0.0]) for i in range(3)]
    truth = [0.4 + 4.0 * 0.01 * (i + 1) for i in range(3)]
    fits = pd.DataFrame({"trial_id": [0, 1, 2, 0], "axis": ["x", "x", "x", "z"], "kept": [True, True, True, True],
                         "t_f": [truth[0] * 1.1, truth[1] * 0.8, truth[2] * 1.9, 7.0]})
    cv = pd.DataFrame({"trial_id": [0, 1], "axis": ["x", "x"], "t_f_cv": [truth[0], truth[1] * 1.5]})
    res = {"trials": [SimpleNamespace(start=s) for s in starts], "fits": fits, "cv": cv, "table": {"t": 1}}
    out = known_law.score(res, cp)
    assert out["true_t_f_s"] == {"min": pytest.approx(truth[0]), "max": pytest.approx(truth[2]), "n": 3}
    assert out["in_sample_t_f_relative_error_median"] == pytest.approx(0.2)  # median of 0.1, 0.2 and 0.9 (x only)
    assert out["cross_validated_t_f_relative_error_median"] == pytest.approx(0.25)  # median of 0 and 0.5
    assert out["table"] == {"t": 1}
    empty = known_law.score({**res, "fits": fits.iloc[:0], "cv": cv.iloc[:0]}, cp)
    assert empty["in_sample_t_f_relative_error_median"] is None and empty["true_t_f_s"]["n"] == 0
