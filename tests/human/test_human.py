"""Human recordings (C3D and tabular) into the trial schema; the surrogate; malformed files named."""

import numpy as np
import pytest

from vpush_lib.decoding import decoder
from vpush_lib.human import loaders as human
from vpush_lib.human.body import human_decoder_params
from vpush_lib.human.surrogate import SURROGATE_LABEL, surrogate_trials


def _markers(n=100, rate=100.0, sway=0.05):
    """A standing marker set whose every marker sways forward by ``sway`` m (so the CoM does too)."""
    t = np.arange(n) / rate
    dx = sway * np.sin(np.pi * np.clip(t - 0.3, 0, None))
    base = {"HEAD": (0, 0, 1.7), "LSHO": (0, 0.2, 1.45), "RSHO": (0, -0.2, 1.45), "LELB": (0, 0.25, 1.15),
            "RELB": (0, -0.25, 1.15), "LWRA": (0, 0.25, 0.9), "RWRA": (0, -0.25, 0.9), "LHIP": (0, 0.1, 0.95),
            "RHIP": (0, -0.1, 0.95), "LKNE": (0, 0.1, 0.5), "RKNE": (0, -0.1, 0.5), "LANK": (0, 0.1, 0.08),
            "RANK": (0, -0.1, 0.08), "LTOE": (0.15, 0.1, 0.02), "RTOE": (0.15, -0.1, 0.02)}
    return t, {k: np.column_stack([np.full(n, v[0]) + dx, np.full(n, v[1]), np.full(n, v[2])]) for k, v in base.items()}


def _force(n_points=100, rate=100.0, arate=1000.0, impulse=30.0, t0=0.3, dur=0.1):
    m = int(n_points * arate / rate)
    t = np.arange(m) / arate
    return np.where((t >= t0) & (t < t0 + dur), impulse / dur, 0.0)


def test_segment_model_weights_sum_to_one():
    assert sum(s[3] for s in human.SEGMENTS) == pytest.approx(1.0, abs=1e-9)
    _, mk = _markers(n=5, sway=0.0)
    com = human.segment_com(mk)
    assert 0.85 < com[0, 2] < 1.1  # an adult's CoM height for this marker set


def test_c3d_roundtrip(tmp_path):
    t, mk = _markers()
    path = human.write_c3d(tmp_path / "trial.c3d", 100.0, mk, _force(), 1000.0)
    df = human.read_c3d(path, trial_id=3)
    assert set(df["trial_id"]) == {3} and len(df) == 100
    assert df["impulse_ns"].iloc[0] == pytest.approx(30.0, rel=0.02)
    assert df["push_time_s"].iloc[0] == pytest.approx(0.3, abs=0.002)
    assert df["com_x"].max() == pytest.approx(0.05, abs=0.005)  # every marker swayed 5 cm
    metres = human.write_c3d(tmp_path / "m.c3d", 100.0, mk, _force(), 1000.0, units="m")
    np.testing.assert_allclose(human.read_c3d(metres)["com_z"], df["com_z"], atol=1e-6)


def test_malformed_c3d_named(tmp_path):
    t, mk = _markers()
    del mk["LKNE"]
    with pytest.raises(human.RecordingError, match="LKNE"):
        human.read_c3d(human.write_c3d(tmp_path / "missing.c3d", 100.0, mk, _force(), 1000.0))
    (tmp_path / "junk.c3d").write_bytes(b"not a c3d file")
    with pytest.raises(human.RecordingError, match="junk.c3d"):
        human.read_c3d(tmp_path / "junk.c3d")


def test_tabular_and_folder(tmp_path):
    df, _ = surrogate_trials(4, seed=1)
    table = df[["trial_id", "t", "com_x", "com_z", "impulse_ns", "push_time_s"]]
    table.to_csv(tmp_path / "a.csv", index=False)
    table.to_parquet(tmp_path / "b.parquet")
    loaded = human.load_recordings(tmp_path)
    assert loaded["trial_id"].nunique() == 8
    np.testing.assert_allclose(loaded[loaded.trial_id < 4]["com_x"].to_numpy(), df["com_x"].to_numpy())


@pytest.mark.parametrize("mutate, match", [
    (lambda d: d.drop(columns=["impulse_ns"]), "impulse_ns"),
    (lambda d: d.assign(t=d["t"][::-1].to_numpy()), "increasing"),
    (lambda d: d.assign(com_z=d["com_z"] * 1000), "metres"),
])
def test_malformed_tables_named(tmp_path, mutate, match):
    df, _ = surrogate_trials(1, seed=2)
    bad = mutate(df[["trial_id", "t", "com_x", "com_z", "impulse_ns"]].copy())
    bad.to_csv(tmp_path / "bad.csv", index=False)
    with pytest.raises(human.RecordingError, match=match):
        human.read_table(tmp_path / "bad.csv")


def test_surrogate_is_labelled_and_fits():
    df, prov = surrogate_trials(30, seed=0)
    assert prov["label"] == SURROGATE_LABEL and (df["status"] == "surrogate").all()
    # the decoder with a person's body: with x_f at the recorded rest, one minimum-jerk plan per trial
    # follows the surrogate's sway and steps in-sample
    res = decoder.decode_frame(df, k=3, params=human_decoder_params(x_f_source="oracle"))
    assert res["table"]["x"]["total"]["in_sample"]["mean"] > 0.9
    with pytest.raises(ValueError, match="n_trials"):
        surrogate_trials(0)


def test_the_human_decoder_runs_at_a_period_that_divides_every_recording():
    import pandas as pd

    from vpush_lib.errors import ParameterError

    def rec(tid, dt):
        return pd.DataFrame({"trial_id": tid, "t": np.arange(20) * dt})

    assert human_decoder_params(rec(0, 0.04)).control_dt == 0.02  # 25 Hz: the decoder's 50 Hz divides it
    assert human_decoder_params(pd.concat([rec(0, 0.04), rec(1, 0.01)])).control_dt == pytest.approx(0.01)
    with pytest.raises(ParameterError, match="periods"):
        human_decoder_params(pd.concat([rec(0, 0.03), rec(1, 0.04)]))
