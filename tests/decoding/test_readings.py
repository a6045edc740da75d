"""The three readings of R^2 over a strategy's trials (scores.readings, Table II's cells): mean +- std
and median of the per-trial R^2, and the pooled 1 - sum SSE / sum SST, checked by hand."""

import numpy as np
import pandas as pd
import pytest

from vpush_lib.decoding import decoder, scores
from vpush_lib.decoding.trial import trials_from_frame
from vpush_lib.decoding.validation.reference_trials import reference_trials


def test_r2_readings_by_hand():
    """Three trials with SSE 1, 2, 3 and SST 10, 4, 2 (m^2): per trial R^2 0.9, 0.5, -0.5."""
    got = scores.r2_readings([1.0, 2.0, 3.0], [10.0, 4.0, 2.0])
    per = [1 - 1 / 10, 1 - 2 / 4, 1 - 3 / 2]
    assert got["n"] == 3
    assert got["mean"] == pytest.approx((per[0] + per[1] + per[2]) / 3)
    assert got["std"] == pytest.approx(np.sqrt(sum((p - sum(per) / 3) ** 2 for p in per) / 3))
    assert got["median"] == pytest.approx(per[1])
    assert got["pooled"] == pytest.approx(1 - (1 + 2 + 3) / (10 + 4 + 2))
    assert scores.pooled_r2([], []) is None and scores.readings([])["mean"] is None


def test_table_ii_pools_a_three_trial_frame_by_hand():
    """A frame of three recorded trials, each "predicted" by a path of its own error: Table II's
    pooled cell is 1 - (SSE_1 + SSE_2 + SSE_3) / (SST_1 + SST_2 + SST_3), summed here by hand, and
    its mean and median those of the three per-trial R^2."""
    trials = trials_from_frame(reference_trials(3, seed=8, impulse_range_ns=(10.0, 20.0))[0])
    assert len(trials) == 3
    rows, sse, sst = [], 0.0, 0.0
    for i, tr in enumerate(trials):
        for axis in ("x", "z"):
            y = tr.y(axis)
            y_hat = y + (i + 1) * 0.3 * (y - y.mean()) * np.linspace(-1, 1, len(y))  # a different miss per trial
            e, t = 0.0, 0.0
            for a, b in zip(y, y_hat):
                e += (a - b) ** 2
            for a in y:
                t += (a - sum(y) / len(y)) ** 2
            if axis == "x":
                sse, sst = sse + e, sst + t
            score = decoder.r2(y, y_hat)
            rows.append(dict(trial_id=tr.start.trial_id, axis=axis, strategy="ankle", decidable=True, r2_cv=score,
                             r2_null=score, r2_in_sample=score))
    cv = pd.DataFrame(rows)
    fits = pd.DataFrame(dict(axis=cv["axis"], t_f=0.5, above_floor=True, decidable=True, kept=True))
    table = decoder.table_ii(cv, fits, trials=trials)
    cell = table["x"]["ankle"]["cross_validated"]
    per = cv.loc[cv["axis"] == "x", "r2_cv"].to_numpy()
    assert cell["pooled"] == pytest.approx(1 - sse / sst, rel=1e-12)
    assert cell["mean"] == pytest.approx(per.mean()) and cell["median"] == pytest.approx(np.median(per))
    assert cell["pooled"] != pytest.approx(cell["mean"])  # the readings differ on this frame
    assert table["x"]["total"]["cross_validated"]["pooled"] == cell["pooled"]
    assert "pooled" not in decoder.table_ii(cv, fits)["x"]["total"]["cross_validated"]  # no recordings given
