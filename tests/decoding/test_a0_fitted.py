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
        t0 = t[np.searchsorted(t, float(g["push_time_s"].iloc[0]) + 0.1 + dt - 1e-9)]  # a0_fitted.segments' start
        v0, tf_x, tf_z = rng.uniform(0.4, 0.8), rng.uniform(0.5, 1.5), rng.uniform(0.4, 1.2)
        tau = np.clip(t - t0, 0.0, None)
        moving = t >= t0 - 1e-9
        x, vx = (np.where(moving, q, 0.0) for q in _quintic([0.0, v0, 0.0], [0.45 * v0 * tf_x, 0.0, 0.0], tf_x, tau))
        z, vz = (np.where(moving, q, 0.0) for q in _quintic([-0.03, 0.0, 0.0], [0.0, 0.0, 0.0], tf_z, tau))
        sgn = 1.0 if g["direction_deg"].iloc[0] == 0.0 else -1.0
        df.loc[g.index, ["com_x", "com_vx", "com_z", "com_vz"]] = np.column_stack([sgn * x, sgn * vx, 1.05 + z, vz])
        truth[tid] = {"x": tf_x, "z": tf_z}
    fits = a0_fitted.per_trial_fits(df)
    err = [abs(row["t_f"] - truth[row["trial_id"]][row["axis"]]) for _, row in fits.iterrows()]
    assert np.median(err) <= 0.02 and max(err) <= 0.15, err
    assert (fits["r2_fit"] > 0.999).all()


def test_cross_validated_table(synth):
    df, _ = synth
    res = a0_fitted.fit_dataset(df, k=4, seed=0)
    table = res["table_df"]
    assert set(table.index) == {"X", "Z"}
    assert res["table"]["x"]["total"] > 0.95
    assert table.loc["X", ("total", "n")] == 24
    # strategies present in the synthetic set: ankle (small) and step (large)
    assert table.loc["X", ("step", "n")] > 0 and table.loc["X", ("ankle", "n")] > 0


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
        a0_fitted.cross_validate(df, k=1)


def test_fit_dataset_writes_results(synth, tmp_path):
    df, _ = synth
    a0_fitted.fit_dataset(df, k=3, out_dir=tmp_path)
    for name in ("fits.parquet", "cv.parquet", "table_ii_a0_fitted.json"):
        assert (tmp_path / name).is_file()
    assert len(pd.read_parquet(tmp_path / "fits.parquet")) == 48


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
    res = a0_fitted.fit_dataset(both, k=4, seed=0)
    flagged = res["fits"][res["fits"].trial_id == 10_000]
    assert len(flagged) == 2 and not flagged["above_floor"].any()
    assert res["excluded_below_floor"] == {"x": 1, "z": 1}
    assert 10_000 not in set(res["cv"]["trial_id"])
    assert res["table_df"].loc["X", ("total", "n")] == 24


def test_start_acceleration_is_recovered_by_least_squares(synth):
    """On MJMPC-made trials the fitted start acceleration equals the true one; a bad mode is named."""
    df, truth = synth
    seg = next(s for s in a0_fitted.segments(df) if s.axis == "x")
    t_f = float(truth.loc[truth.trial_id == seg.trial_id, "t_f_x"].iloc[0])
    shifted = a0_fitted.Segment(seg.trial_id, "x", seg.y, seg.dt, seg.s0 + [0.0, 0.0, 5.0], seg.y_f)
    assert a0_fitted.start_state(shifted, t_f, "fit")[2] == pytest.approx(seg.s0[2], abs=0.1)
    assert scores.r2(seg.y, a0_fitted.simulate(shifted, t_f, accel="fit")) > 0.999
    assert a0_fitted.start_state(shifted, t_f, "measured")[2] == pytest.approx(seg.s0[2] + 5.0)
    assert scores.r2(seg.y, a0_fitted.simulate(shifted, t_f, accel="measured")) < 0.99
    with pytest.raises(ValueError, match="accel"):
        a0_fitted.start_state(seg, t_f, "guess")


def test_cached_fit_keeps_the_start_acceleration_mode(synth, tmp_path):
    df, _ = synth
    path = tmp_path / "trials.parquet"
    df.to_parquet(path)
    fit = a0_fitted.cached_fit(path, k=3, cache_dir=tmp_path / "cache")
    slope = a0_fitted.cached_fit(path, k=3, cache_dir=tmp_path / "cache", accel="slope")
    assert fit["accel"] == "fit" and slope["accel"] == "slope"
    assert not np.allclose(fit["fits"]["a0"], slope["fits"]["a0"])


def _receding_segment(horizon_s: float = 0.6, dt: float = 0.04, n: int = 50) -> a0_fitted.Segment:
    from vpush_lib.decoding.mpc_loop import receding_trajectory

    s0 = np.array([0.0, 0.5, -2.0])
    y = receding_trajectory(s0, 0.08, horizon_s, dt, n)[:, 0]
    return a0_fitted.Segment(0, "x", y, dt, s0 + [0.0, 0.0, 3.0], 0.08)  # a wrong recorded start acceleration


def test_receding_horizon_fit_recovers_the_horizon():
    """On a receding-horizon MJMPC's own trajectory the receding fit finds its horizon and R^2 ~ 1;
    the shrinking-horizon family cannot reproduce its exponential approach as well."""
    seg = _receding_segment()
    t_f, score = a0_fitted.fit_t_f(seg, horizon="receding")
    assert t_f == pytest.approx(0.6, abs=1e-9) and score > 0.9999
    assert a0_fitted.start_state(seg, t_f, "fit", "receding")[2] == pytest.approx(-2.0, abs=1e-6)
    _, shrinking = a0_fitted.fit_t_f(seg)
    assert shrinking < score


def test_bad_horizon_is_named(synth):
    from vpush_lib.decoding import mjmpc

    df, _ = synth
    with pytest.raises(ValueError, match=r"horizon must be one of \('shrinking', 'receding'\), got 'fixed'"):
        a0_fitted.per_trial_fits(df, horizon="fixed")
    with pytest.raises(ValueError, match="bounds"):
        a0_fitted.simulate(_receding_segment(), 0.6, bounds=mjmpc.Bounds(j=(-10.0, 10.0)), horizon="receding")


def test_r2_is_sklearns_r2_score():
    """scores.r2 (numpy, no input validation) gives sklearn's r2_score on random, perfect, constant
    and exactly-met constant series, and names bad shapes."""
    from sklearn.metrics import r2_score

    rng = np.random.default_rng(0)
    for _ in range(50):
        y = rng.normal(size=int(rng.integers(2, 80)))
        y_hat = y + rng.normal(scale=float(rng.uniform(0.01, 3.0)), size=len(y))
        assert scores.r2(y, y_hat) == pytest.approx(r2_score(y, y_hat), rel=1e-12, abs=1e-12)
    y = rng.normal(size=20)
    assert scores.r2(y, y) == r2_score(y, y) == 1.0
    flat = np.full(10, 0.25)  # a mean met exactly
    assert scores.r2(flat, flat) == r2_score(flat, flat) == 1.0
    assert scores.r2(flat, flat + 0.1) == r2_score(flat, flat + 0.1) == 0.0
    with pytest.raises(ValueError, match="shapes"):
        scores.r2(np.zeros(5), np.zeros(4))
