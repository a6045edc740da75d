import numpy as np
import pandas as pd
import pytest

from vpush_lib.decoding import gait

DT = 0.04


def _trial(tid: int, left: list[int], right: list[int], survived: bool = True) -> pd.DataFrame:
    """Rows every DT: 5 samples before a push at 0.16 s (the window starts at 0.30 s), then the
    contact pattern given."""
    pre = 8
    n = pre + len(left)
    return pd.DataFrame(dict(trial_id=tid, t=np.arange(n) * DT, push_time_s=0.16, survived=survived,
                             contact_left=[1] * pre + left, contact_right=[1] * pre + right))


def test_touchdowns_and_flight_are_counted_in_the_window():
    # right foot lifts, lands; then both off (a 2-sample hop) and both land
    left = [1, 1, 1, 1, 0, 0, 1, 1]
    right = [1, 0, 0, 1, 0, 0, 1, 1]
    ev = gait.contact_events(_trial(3, left, right), window_s=1.0).set_index("trial_id")
    assert ev.loc[3, "touchdowns"] == 3  # right at index 3, both at index 6
    assert ev.loc[3, "flight_s"] == pytest.approx(2 * DT)
    assert ev.loc[3, "single_support_s"] == pytest.approx(2 * DT)
    assert ev.loc[3, "longest_flight_s"] == pytest.approx(2 * DT)


def test_falls_are_left_out_and_a_bad_window_is_named():
    df = pd.concat([_trial(0, [1] * 6, [1] * 6), _trial(1, [0] * 6, [0] * 6, survived=False)])
    ev = gait.contact_events(df)
    assert ev["trial_id"].tolist() == [0]
    assert ev["touchdowns"].tolist() == [0] and ev["flight_s"].tolist() == [0.0]
    with pytest.raises(ValueError, match="window_s"):
        gait.contact_events(df, window_s=0.0)


def test_survival_counts_trials_not_rows():
    df = pd.concat([_trial(0, [1] * 6, [1] * 6), _trial(1, [0] * 2, [0] * 2, survived=False),
                    _trial(2, [1] * 3, [1] * 3)])
    assert gait.survival(df) == {"n_trials": 3, "survived": pytest.approx(2 / 3)}


def test_r2_by_touchdowns_bins_the_scores():
    events = pd.DataFrame(dict(trial_id=[0, 1, 2, 3], touchdowns=[0, 1, 4, 20]))
    scores = pd.DataFrame(dict(trial_id=[0, 1, 2, 3, 9], r2=[0.9, 0.8, 0.5, 0.1, 0.0]))
    out = gait.r2_by_touchdowns(scores, events)
    assert out.index.tolist() == ["0", "1-2", "3-5", "6-10", "> 10"]
    assert out["trials"].tolist() == [1, 1, 1, 0, 1]  # trial 9 has no events: left out
    assert out.loc["3-5", "mean"] == pytest.approx(0.5)
    with pytest.raises(ValueError, match="bins"):
        gait.r2_by_touchdowns(scores, events, bins=(5, 2))


def test_high_frequency_share_separates_a_slow_and_a_fast_signal():
    t = np.arange(51) * DT  # 2 s: whole periods of both
    slow = 0.01 * np.sin(2 * np.pi * 0.5 * t)
    fast = 0.01 * np.sin(2 * np.pi * 5.0 * t)
    line = 0.1 * t
    assert gait.high_frequency_share(slow, DT) < 0.05
    assert gait.high_frequency_share(fast, DT) > 0.95
    assert gait.high_frequency_share(line, DT) == 0.0
    with pytest.raises(ValueError, match=r"cutoff_hz must be in \(0, 12.5\) Hz"):
        gait.high_frequency_share(slow, DT, cutoff_hz=20.0)


def test_action_share_sees_a_dithering_policy():
    df = _trial(0, [1] * 50, [1] * 50)
    k = np.arange(len(df))
    df["a_0"] = 0.1 * (-1.0) ** k  # flips every step: all its power at 12.5 Hz
    df["a_1"] = 0.1 * (-1.0) ** k
    df["a_2"] = 0.0
    smooth = df.assign(a_0=0.001 * k, a_1=0.002 * k)
    assert gait.action_high_frequency_share(df)["action_hf_share"].iloc[0] > 0.8  # leakage: the window is not whole periods
    assert gait.action_high_frequency_share(smooth)["action_hf_share"].iloc[0] == pytest.approx(0.0, abs=1e-9)
    assert gait.action_high_frequency_share(df)["action_change2"].iloc[0] == pytest.approx(2 * 0.2 ** 2)  # two joints flip by 0.2
    assert gait.action_high_frequency_share(smooth)["action_change2"].iloc[0] == pytest.approx(0.001 ** 2 + 0.002 ** 2)
    assert np.isnan(gait.action_high_frequency_share(df.assign(a_0=np.nan, a_1=np.nan, a_2=np.nan))["action_hf_share"].iloc[0])
    with pytest.raises(ValueError, match="action columns"):
        gait.action_high_frequency_share(df.drop(columns=["a_0", "a_1", "a_2"]))


def test_summarize_splits_r2_by_hops_per_axis():
    v = pd.DataFrame(dict(trial_id=[0, 1, 2, 0, 1, 2], axis=["x"] * 3 + ["z"] * 3,
                          r2=[0.9, 0.8, 0.7, 0.9, 0.1, 0.2], flight_s=[0.0, 0.08, 0.04] * 2,
                          touchdowns=[0, 4, 2] * 2, hf_share=[0.01, 0.02, 0.03, 0.1, 0.7, 0.5],
                          action_hf_share=[0.6, 0.7, 0.65] * 2, action_change2=[0.1, 0.3, 0.2] * 2,
                          longest_flight_s=[0.0, 0.08, 0.04] * 2))
    v.attrs["dt"] = 0.04
    out = gait.summarize(v)
    assert set(out) == {"X", "Z"}
    z = out["Z"]
    assert z["trials"] == 3 and z["CV R^2"] == pytest.approx(0.4)
    assert z["trials with a hop"] == pytest.approx(2 / 3)
    assert z["trials with a hop of 2+ samples"] == pytest.approx(1 / 3)
    assert z["CV R^2, trials with a hop"] == pytest.approx(0.15) and z["CV R^2, trials without"] == pytest.approx(0.9)
    assert z["median share > 2 Hz"] == pytest.approx(0.5) and z["actions: median share > 2 Hz"] == pytest.approx(0.65)
    assert z["actions: median squared change per step"] == pytest.approx(0.2)
    assert z["corr(share, R^2)"] < -0.9  # the more fast motion, the worse the fit


def test_cop_at_bound_measures_the_cop_against_the_soles_edge_along_the_push():
    """A backward push (180 deg) with the CoP 0.118 m behind both sole centres of half length 0.12 m
    sits within 5 mm of the edge along the push; at the sole centres it is 0.12 m inside; a foot in
    the air does not count as support."""
    t = np.arange(0.0, 1.0, 0.04)
    base = dict(trial_id=0, impulse_ns=40.0, direction_deg=180.0, push_time_s=0.3, survived=True, t=t,
                left_foot_x=0.0, left_foot_y=0.1, right_foot_x=0.0, right_foot_y=-0.1, contact_left=1.0,
                contact_right=1.0, cop_y=0.0)
    at = gait.cop_at_bound(pd.DataFrame({**base, "cop_x": -0.118}), 0.12, 0.07)
    assert at["cop_at_bound_share"].iloc[0] == 1.0 and at["min_margin_m"].iloc[0] == pytest.approx(0.002)
    mid = gait.cop_at_bound(pd.DataFrame({**base, "cop_x": 0.0}), 0.12, 0.07)
    assert mid["cop_at_bound_share"].iloc[0] == 0.0 and mid["min_margin_m"].iloc[0] == pytest.approx(0.12)
    lateral = pd.DataFrame({**base, "direction_deg": 90.0, "cop_x": 0.0, "cop_y": 0.16, "contact_left": 0.0})
    assert gait.cop_at_bound(lateral, 0.12, 0.07)["min_margin_m"].iloc[0] == pytest.approx(-0.1 + 0.07 - 0.16)  # right sole only
    with pytest.raises(ValueError, match="half_length"):
        gait.cop_at_bound(pd.DataFrame({**base, "cop_x": 0.0}), 0.0, 0.07)
