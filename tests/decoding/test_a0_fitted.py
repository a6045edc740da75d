"""The a0-fitted fit (the documented negative behind table_ii_a0_fitted.json), Fig. 9's law and R^2,
on synthetic trials with known t_f."""

import numpy as np
import pandas as pd
import pytest

from vpush_lib.decoding import scores, tf_law, trial
from vpush_lib.decoding.validation.synthetic import synthetic_trials
from vpush_lib.experiments import a0_fitted


@pytest.fixture(scope="module")
def synth():
    return synthetic_trials(n_trials=24, seed=1)


def _quintic(s0, s_f, T, t):
    """Minimum-jerk position and velocity from state ``s0`` to ``s_f`` ([pos, vel, acc]) in time
    ``T``, from its six boundary conditions (no project code); held at ``s_f`` after ``T``."""
    M = np.array([[T ** i if d == 0 else (i * T ** (i - 1) if d == 1 else i * (i - 1) * T ** max(i - 2, 0))
                   for i in range(6)] for d in range(3)])
    c = np.zeros(6)  # x = sum c_i t^i: c0..c2 from s0, c3..c5 from the end conditions
    c[0], c[1], c[2] = s0[0], s0[1], s0[2] / 2
    c[3:] = np.linalg.solve(M[:, 3:], np.asarray(s_f, float) - M[:, :3] @ c[:3])
    tt = np.minimum(t, T)
    return np.polyval(c[::-1], tt), np.polyval(np.polyder(c[::-1]), tt)


def test_fit_recovers_t_f_and_r2(synth):
    """Trials rewritten as closed-form minimum-jerk motions (no project code) from the fit's start
    sample, t_f off the 25 Hz grid: the old shrinking-horizon fit (ZOH jerk on that grid, start
    acceleration fitted) finds the median trial's t_f within half a sample and R^2 > 0.999 on all.
    A measured weakness, pinned: with the start acceleration free, its error surface over t_f has a
    second minimum, and some trials come back several samples off (up to 0.15 s here). The new
    decoder has no free start acceleration and meets half a sample on every trial
    (tests/decoding/test_decoder.py::test_t_f_comes_back_within_half_a_sample_from_the_continuous_closed_loop)."""
    df, _ = synth
    df = df.copy()
    rng = np.random.default_rng(3)
    truth = {}
    for tid, g in df.groupby("trial_id"):
        t = g["t"].to_numpy()
        dt = float(np.median(np.diff(t)))
        t0 = t[np.searchsorted(t, float(g["push_time_s"].iloc[0]) + 0.1 + dt - 1e-9)]  # the decoder's start sample
        v0, tf_x, tf_z = rng.uniform(0.4, 0.8), rng.uniform(0.5, 1.5), rng.uniform(0.4, 1.2)
        tau = np.clip(t - t0, 0.0, None)
        moving = t >= t0 - 1e-9
        x, vx = (np.where(moving, q, 0.0) for q in _quintic([0.0, v0, 0.0], [0.45 * v0 * tf_x, 0.0, 0.0], tf_x, tau))
        z, vz = (np.where(moving, q, 0.0) for q in _quintic([-0.03, 0.0, 0.0], [0.0, 0.0, 0.0], tf_z, tau))
        sgn = 1.0 if g["direction_deg"].iloc[0] == 0.0 else -1.0
        df.loc[g.index, ["com_x", "com_vx", "com_z", "com_vz"]] = np.column_stack([sgn * x, sgn * vx, 1.05 + z, vz])
        truth[tid] = {"x": tf_x, "z": tf_z}
    fits = a0_fitted.decode(df, k=4)["fits"]
    err = [abs(row["t_f"] - truth[row["trial_id"]][row["axis"]]) for _, row in fits.iterrows()]
    assert np.median(err) <= 0.02 and max(err) <= 0.15, err
    assert (fits["r2_in_sample"] > 0.999).all()


def test_its_table_is_fit_pys_with_the_held_out_column_named_for_what_it_reads(synth):
    df, _ = synth
    res = a0_fitted.decode(df, k=4, seed=0)
    table = res["table"]
    assert set(table) >= {"x", "z"} and a0_fitted.HELD_OUT != "cross_validated"
    assert table["x"]["total"][a0_fitted.HELD_OUT]["mean"] > 0.95
    assert "cross_validated" not in table["x"]["total"]
    assert table["x"]["total"]["n"] == 24
    # strategies present in the synthetic set: ankle (small) and step (large)
    assert table["x"]["step"]["n"] > 0 and table["x"]["ankle"]["n"] > 0


def test_tf_models_fit_fig9_shapes():
    d = np.linspace(0, 0.4, 40)
    t = np.where(d < 0.2, 0.6 + 2.0 * d, 1.0 + 0.5 * (d - 0.2))
    pw = tf_law.fit_tf_model(d, t, "piecewise")
    np.testing.assert_allclose(pw.predict(d), t, atol=0.02)
    quad = tf_law.fit_tf_model(d, 1 + d ** 2, "quadratic")
    np.testing.assert_allclose(quad.predict(d), 1 + d ** 2, atol=1e-9)
    with pytest.raises(ValueError, match="kind"):
        tf_law.fit_tf_model(d, t, "cubic")


def test_cv_rejects_bad_k(synth):
    df, _ = synth
    with pytest.raises(ValueError, match="k"):
        a0_fitted.decode(df, k=1)


def test_trials_within_the_noise_floor_are_left_out(synth):
    """A trial that barely moves holds no recovery: it is counted, flagged and kept out of Table II."""
    df, _ = synth
    still = df[df.trial_id == df.trial_id.min()].copy()
    still["trial_id"] = 10_000
    still["impulse_ns"] = 0.0
    for col in ("com_x", "com_y", "com_z"):
        still[col] = still[col].iloc[0] + 1e-4 * np.sin(still["t"].to_numpy() * 7.0)
    for col in ("com_vx", "com_vy", "com_vz", "com_ax", "com_ay", "com_az"):
        still[col] = 0.0
    both = pd.concat([df, still], ignore_index=True)
    floor = trial.noise_floor(both)
    assert floor["x"] >= scores.MIN_DISPLACEMENT_M["x"] and floor["z"] >= scores.MIN_DISPLACEMENT_M["z"]
    res = a0_fitted.decode(both, k=4, seed=0)
    flagged = res["fits"][res["fits"].trial_id == 10_000]
    assert len(flagged) == 2 and not flagged["above_floor"].any()
    assert {a: res["table"][a]["below_noise_floor"] for a in ("x", "z")} == {"x": 1, "z": 1}
    assert 10_000 not in set(res["cv"]["trial_id"])
    assert res["table"]["x"]["total"]["n"] == 24


def test_start_acceleration_is_recovered_by_least_squares(synth):
    """On MJMPC-made trials the fitted start acceleration equals the true one; a bad mode is named."""
    df, truth = synth
    seg = a0_fitted.segment(trial.trials_from_frame(df)[0], "x")
    t_f = float(truth.loc[truth.trial_id == seg.trial_id, "t_f_x"].iloc[0])
    shifted = a0_fitted.Segment(seg.trial_id, "x", seg.y, seg.dt, seg.s0 + [0.0, 0.0, 5.0], seg.y_f)
    assert a0_fitted.start_state(shifted, t_f, "fit")[2] == pytest.approx(seg.s0[2], abs=0.1)
    assert scores.r2(seg.y, a0_fitted.simulate(shifted, t_f, accel="fit")) > 0.999
    assert a0_fitted.start_state(shifted, t_f, "measured")[2] == pytest.approx(seg.s0[2] + 5.0)
    assert scores.r2(seg.y, a0_fitted.simulate(shifted, t_f, accel="measured")) < 0.99
    with pytest.raises(ValueError, match="accel"):
        a0_fitted.start_state(seg, t_f, "guess")


def test_each_start_acceleration_mode_is_a_decoder_of_its_own(synth):
    """The mode and the horizon are in the decoder's repr (its decodings' cache key) and change its fits."""
    df, _ = synth
    fit, slope = a0_fitted.A0FittedDecoder(accel="fit"), a0_fitted.A0FittedDecoder(accel="slope")
    assert repr(fit) != repr(slope) != repr(a0_fitted.A0FittedDecoder(horizon="receding"))
    tr = trial.trials_from_frame(df)[0]
    assert fit.plan(tr, "x", 0.8).tolist() != slope.plan(tr, "x", 0.8).tolist()
    with pytest.raises(ValueError, match="accel"):
        a0_fitted.A0FittedDecoder(accel="guess")
