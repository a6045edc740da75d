"""The decoder (closed-loop MJMPC, ``x_f`` from the step optimiser, ``t_f`` its only open parameter):
rung (a) of its validation, and cross-validation that cannot leak."""

import dataclasses
import math

import numpy as np
import pandas as pd
import pytest
from scipy.integrate import solve_ivp

from vpush_lib.decoding import decoder, validation
from vpush_lib.decoding import fit as fit_module
from vpush_lib.decoding.mjmpc_decoder import MJMPC
from vpush_lib.decoding.trial import trials_from_frame
from vpush_lib.decoding.validation.synthetic import closed_loop_trials
from vpush_lib.errors import ParameterError
from vpush_lib.experiments import a0_fitted

OMEGA = math.sqrt(9.81 / 1.05)  # the synthetic trials' LIP eigenfrequency (com_height 1.05 m)


PUSH = decoder.DecoderParams(x_start="push")  # the point mass given the known push: exact for rung (a)


@pytest.fixture(scope="module")
def synthetic():
    df, truth = closed_loop_trials(60, seed=1)
    return df, truth, decoder.decode_frame(df, k=5, params=PUSH)


def test_rung_a_closed_loop_trials_are_decoded(synthetic):
    """Rung (a): trials of the paper's closed loop (QP re-solved at 50 Hz, steps from the step
    optimiser, 0.1 mm noise: 1000 times the float32 resolution of the recorded ground truth),
    decoded from the known push, give cross-validated R^2 >= 0.98 on both axes, and the t_f law
    comes back within 5 % over the middle 80 % of the displacements."""
    df, truth, res = synthetic
    for axis in ("x", "z"):
        assert res["table"][axis]["total"]["cross_validated"]["mean"] >= 0.98, axis
        assert res["table"][axis]["total"]["n"] + res["table"][axis]["below_noise_floor"] == len(truth)
    laws = {"x": lambda d: 0.4 + 1.5 * d, "z": lambda d: 0.3 + 10.0 * d}  # closed_loop_trials' defaults
    for axis, d in (("x", truth["d_x"]), ("z", truth["d_z"])):
        grid = np.linspace(*np.quantile(d, [0.1, 0.9]), 20)
        rel = np.abs(res["law"][axis].predict(grid) - laws[axis](grid)) / laws[axis](grid)
        assert rel.max() <= 0.05, (axis, rel.max())
    assert (truth["n_steps"] > 0).mean() > 0.2  # stepping trials are in


def test_the_measured_start_misses_only_trials_at_the_step_threshold(synthetic):
    """Rung (a) from the measured start (the default): the model runs from the recorded state after
    the push, its step decided on the recorded push (25 Hz, interpolated to 50 Hz). It reproduces
    every trial at its true t_f (R^2 >= 0.99) except where the DCM passed within a millimetre of
    the step threshold during the push: there the recording cannot say which 50 Hz instant the
    step began at (2 of these 60 trials, margins 0.1 and 0.4 mm). No other trial is missed."""
    df, truth, _ = synthetic
    t_true = truth.set_index("trial_id")["t_f_x"]
    missed = []
    for tr in decoder.trials_from_frame(df):
        score = decoder.r2(tr.x, decoder.plan_x(tr.start, float(t_true.loc[tr.start.trial_id])))
        if score < 0.99:
            missed.append(decoder.decision_margin(tr.start))
    assert len(missed) <= 0.05 * len(truth)
    assert all(m < 0.001 for m in missed), missed


def test_push_window_interpolates_the_recorded_push_at_the_control_rate(synthetic):
    """push_window(): every control_dt from the last pre-push sample, through the samples exactly."""
    tr = synthetic[2]["trials"][0]
    t, c, v = decoder.push_window(tr.start)
    assert np.allclose(np.diff(t), 0.02) and t[0] == tr.start.push_t[0] and t[-1] < tr.start.t_start
    for k, ts in enumerate(tr.start.push_t):
        i = int(np.argmin(np.abs(t - ts)))
        np.testing.assert_allclose([c[i], v[i]], [tr.start.push_c[k], tr.start.push_v[k]], atol=1e-12)


def test_held_out_recording_does_not_enter_its_prediction(synthetic):
    """Scrambling a held-out trial's recording after its start sample leaves its cross-validated
    t_f and plan unchanged; only its score moves."""
    df, _, res = synthetic
    trials, fits = res["trials"], res["fits"]
    cv, _ = decoder.cross_validate(trials, fits)
    victim = trials[3]
    rng = np.random.default_rng(0)
    scrambled = [decoder.Trial(t.start, rng.permutation(t.x), rng.permutation(t.z)) if t is victim else t
                 for t in trials]
    cv2, _ = decoder.cross_validate(scrambled, fits)
    a = cv[cv.trial_id == victim.start.trial_id].set_index("axis")
    b = cv2[cv2.trial_id == victim.start.trial_id].set_index("axis")
    assert (a["t_f_cv"] == b["t_f_cv"]).all() and (a["t_f_null"] == b["t_f_null"]).all()
    assert (a["r2_cv"] != b["r2_cv"]).all()  # the score reads the recording, the prediction does not
    others = cv[cv.trial_id != victim.start.trial_id].reset_index(drop=True)
    assert others.equals(cv2[cv2.trial_id != victim.start.trial_id].reset_index(drop=True))


def test_a_held_out_trials_own_fit_does_not_enter_its_prediction(synthetic):
    """Changing a held-out trial's row of ``fits`` (its fitted t_f and in-sample R^2) leaves its
    cross-validated t_f and score, and its null, as they were: only the other folds' rows predict it."""
    _, _, res = synthetic
    trials, fits = res["trials"], res["fits"]
    cv, _ = decoder.cross_validate(trials, fits)
    kept = fits[fits["kept"]]
    victim = int(kept["trial_id"].iloc[0])
    changed = fits.copy()
    rows = changed["trial_id"] == victim
    changed.loc[rows, "t_f"] = 2.4  # the end of the t_f search: a law or a null that saw it would move
    changed.loc[rows, "r2_in_sample"] = -5.0
    cv2, _ = decoder.cross_validate(trials, changed)
    cols = ["t_f_cv", "r2_cv", "t_f_null", "r2_null"]
    a = cv[cv.trial_id == victim].set_index("axis")[cols]
    b = cv2[cv2.trial_id == victim].set_index("axis")[cols]
    assert len(a) >= 1
    pd.testing.assert_frame_equal(a, b)
    # the trials of its fold are scored by the same law too; the other folds' laws saw the change
    moved = cv2.set_index(["trial_id", "axis"])["t_f_cv"] != cv.set_index(["trial_id", "axis"])["t_f_cv"]
    assert moved.any()


def test_each_folds_law_and_null_are_fitted_on_the_other_folds_only(synthetic, monkeypatch):
    """The trials that reach each fold's t_f law (fit_tf_model's points) and its null (the median t_f
    of the held-out rows' t_f_null) are exactly the kept rows of the other folds."""
    from sklearn.model_selection import KFold

    _, _, res = synthetic
    trials, fits = res["trials"], res["fits"]
    seen = []
    real = fit_module.fit_tf_model
    monkeypatch.setattr(fit_module, "fit_tf_model", lambda x, y, kind: (seen.append((np.array(x), np.array(y))),
                                                                     real(x, y, kind))[1])
    cv, _ = decoder.cross_validate(trials, fits, k=5, seed=0)
    scored = fits[fits["above_floor"]]
    ids = np.array(sorted(scored["trial_id"].unique()))
    calls = iter(seen)
    for fold, (tr_idx, te_idx) in enumerate(KFold(5, shuffle=True, random_state=0).split(ids)):
        for axis in ("x", "z"):
            f_ax = scored[scored["axis"] == axis]
            train = f_ax[f_ax["trial_id"].isin(ids[tr_idx]) & f_ax["kept"]]
            if len(train) < 3:
                continue
            x, y = next(calls)
            np.testing.assert_array_equal(np.sort(x), np.sort(train["start_displacement"].to_numpy()))
            np.testing.assert_array_equal(np.sort(y), np.sort(train["t_f"].to_numpy()))
            held = cv[(cv["fold"] == fold) & (cv["axis"] == axis)]
            assert set(held["trial_id"]) == set(f_ax.loc[f_ax["trial_id"].isin(ids[te_idx]), "trial_id"])
            assert not set(held["trial_id"]) & set(train["trial_id"])
            assert (held["t_f_null"] == float(np.median(train["t_f"]))).all()
    assert next(calls, None) is None


def test_a0_fitted_cross_validation_leaks(synthetic):
    """Why the old Table II was not cross-validated: its held-out plan changes with the held-out
    recording after the start (the start acceleration is fitted to it, the target is its recorded
    rest), where the decoder's plan for the same t_f reads nothing after the start sample."""
    df, _, _ = synthetic
    tid = 3
    rng = np.random.default_rng(0)
    bad = df.copy()
    rows = (bad.trial_id == tid) & (bad.t > 0.7)
    bad.loc[rows, "com_x"] = rng.permutation(bad.loc[rows, "com_x"].to_numpy()) * 1.5
    tr, tr_bad = (next(t for t in trials_from_frame(d) if t.start.trial_id == tid) for d in (df, bad))
    old, new = a0_fitted.A0FittedDecoder(), MJMPC(decoder.DecoderParams())
    assert not np.allclose(old.plan(tr, "x", 0.8), old.plan(tr_bad, "x", 0.8))
    np.testing.assert_array_equal(new.plan(tr, "x", 0.8), new.plan(tr_bad, "x", 0.8))
    assert a0_fitted.HELD_OUT in a0_fitted.decode(df, k=5)["table"]["x"]["total"]  # never called cross-validated


def _g(tau_max: float = 20.0):
    """The receding MJMPC's closed loop in its own time scale (derived, not the project's code):
    with ``x = v0 t_f g(t / t_f)`` the loop ``x''' = -(60 x / t_f^3 + 36 x' / t_f^2 + 9 x'' / t_f)``
    (docstring of ``mpc_loop.receding_trajectory``) becomes ``g''' = -(60 g + 36 g' + 9 g'')``,
    ``g(0) = 0, g'(0) = 1, g''(0) = 0``, the same for every trial."""
    sol = solve_ivp(lambda s, y: [y[1], y[2], -(60 * y[0] + 36 * y[1] + 9 * y[2])], (0, tau_max), [0, 1, 0],
                    dense_output=True, rtol=1e-10, atol=1e-12)
    return lambda tau: sol.sol(np.minimum(tau, tau_max))[0]


def test_cross_validation_beats_the_constant_t_f_baseline_by_the_derived_margin():
    """On trials without steps the null model's loss follows from time scaling alone: trial i is
    ``v0 t_f,i g(t / t_f,i)``, so the null R^2 of one constant ``t_c`` is
    ``1 - int (t_f g(t/t_f) - t_c g(t/t_c))^2 / int (t_f g(t/t_f) - mean)^2`` over the 2 s window,
    whatever ``v0``. The cross-validated R^2 must beat the null by half the null's expected loss."""
    df, truth = closed_loop_trials(30, seed=5, v_max=0.3)  # no step below 0.3 m/s
    res = decoder.decode_frame(df, k=5, params=PUSH)  # the derivation runs each trial from the push
    g = _g()
    t = np.arange(0.0, decoder.WINDOW_S + 1e-9, 0.04)
    t_f = truth["t_f_x"].to_numpy()
    t_c = float(np.median(t_f))

    def r2(tf):
        y = tf * g(t / tf)
        return 1 - np.sum((y - t_c * g(t / t_c)) ** 2) / np.sum((y - y.mean()) ** 2)

    expected_null = float(np.mean([r2(tf) for tf in t_f]))
    margin = 0.5 * (1.0 - expected_null)
    assert margin > 0.005  # the law spreads t_f enough for the test to mean something
    total = res["table"]["x"]["total"]
    assert (truth["n_steps"] == 0).all()
    assert total["cross_validated"]["mean"] - total["null_constant_t_f"]["mean"] >= margin
    assert total["null_constant_t_f"]["mean"] == pytest.approx(expected_null, abs=0.02)  # the derivation holds
    # the old fit (start acceleration fitted to each held-out trial) cannot tell its law from one constant t_f:
    old = a0_fitted.decode(df, k=5)["table"]["x"]["total"]
    assert old[a0_fitted.HELD_OUT]["mean"] - old["null_constant_t_f"]["mean"] < margin


def test_decoder_bounds_are_the_engineered_controllers(valkyrie_dir):
    from vpush_lib.control.controller import ControllerParams

    cp, dp = ControllerParams(), decoder.DecoderParams()
    assert (dp.control_dt, dp.z_bounds) == (cp.plan_dt, cp.z_bounds)


@pytest.mark.parametrize("kw, match", [(dict(control_dt=0.5), "control_dt"), (dict(t_f_grid=(0.01, 2.0, 0.1)), "t_f_grid"),
                                       (dict(z_bounds=(1.2, 0.8)), "z_bounds")])
def test_bad_decoder_params_are_named(kw, match):
    with pytest.raises(ValueError, match=match):
        decoder.DecoderParams(**kw)


def test_t_f_comes_back_within_half_a_sample_from_the_continuous_closed_loop():
    """Independent reference: trials of the continuous receding-horizon loop (``_g``, integrated
    by scipy, no project code), t_f off the grid, no step (|v0| <= 0.25 m/s stays in the feet): the
    decoder's fit (ZOH jerk at 50 Hz, sampled at 25 Hz) finds t_f within half a sample (0.02 s)."""
    g = _g()
    dt = 0.04
    t = np.arange(0.0, decoder.WINDOW_S + 1e-9, dt)
    rng = np.random.default_rng(7)
    for _ in range(6):
        v0, t_f = rng.uniform(0.05, 0.25), rng.uniform(0.45, 1.3)
        x = v0 * t_f * g(t / t_f)
        vel = np.gradient(x, dt)  # only the start sample's velocity is read: set it exactly
        vel[0] = v0
        start = decoder.TrialStart(trial_id=0, c0=np.zeros(2), v0=np.array([v0, 0.0]), a0=np.zeros(2),
                                   s0_z=np.array([1.05, 0.0, 0.0]), u=np.array([1.0, 0.0]), origin=np.zeros(2),
                                   z_f=1.05, left=np.array([0.0, 0.138]), right=np.array([0.0, -0.138]),
                                   offset=np.zeros(2), dt=dt, n=len(t))
        trial = decoder.Trial(start, x, np.full(len(t), 1.05))
        fit, score = decoder.fit_t_f(trial, "x", decoder.DecoderParams(x_start="end"))  # from the measured state
        assert abs(fit - t_f) <= 0.02 + 1e-9 and score > 0.999, (t_f, fit, score)


def test_half_a_millimetre_flips_a_step_decision_at_the_threshold():
    """A measured negative: the step optimiser's threshold (the DCM leaving the shrunk support) makes
    the decoded plan discontinuous in its start. Noise-free, trial 33 of this set is reproduced at its
    true t_f (R^2 1); with 0.5 mm of position noise its pre-push pose moves enough for the model to
    take another step decision at that t_f, and R^2 falls below 0."""
    scores = {}
    for noise in (0.0, 0.0005):
        df, truth = closed_loop_trials(34, seed=1, noise_m=noise)
        tr = decoder.trials_from_frame(df[df.trial_id == 33])[0]
        scores[noise] = decoder.r2(tr.x, decoder.plan_x(tr.start, float(truth.loc[33, "t_f_x"]), PUSH))
    assert scores[0.0] > 0.999 and scores[0.0005] < 0.0


def test_oracle_x_f_is_never_called_cross_validated(synthetic):
    """x_f_source='oracle' plans to the held-out trial's own recorded rest: its held-out column has
    another name, and its prediction moves when the held-out recording does."""
    df, _, res = synthetic
    P = decoder.DecoderParams(x_f_source="oracle")
    trials = res["trials"][:12]
    fits = decoder.per_trial_fits(trials, df[df.trial_id.isin([t.start.trial_id for t in trials])], P)
    cv, _ = decoder.cross_validate(trials, fits, k=3, params=P)
    table = decoder.table_ii(cv, fits, P)
    assert "cross_validated" not in table["x"]["total"] and "held_out_t_f_oracle_x_f" in table["x"]["total"]
    victim = trials[0]
    moved = decoder.Trial(victim.start, victim.x + 0.05, victim.z)  # another rest, same start
    y_a = decoder.plan(victim.start, "x", 0.6, P, rest=float(np.mean(victim.x[-5:])))
    y_b = decoder.plan(moved.start, "x", 0.6, P, rest=float(np.mean(moved.x[-5:])))
    assert np.abs(y_a - y_b).max() > 0.01
    with pytest.raises(ValueError, match="rest"):
        decoder.plan(victim.start, "x", 0.6, P)


def test_vectorised_plans_equal_the_plain_loop(synthetic):
    """plan_x_many (the fit's grid at once) gives each candidate the row it gets alone (plan_x), steps
    included: no candidate's step or landing leaks into another's row."""
    _, truth, res = synthetic
    grid = [0.3, 0.6, 0.9, 1.4]
    for tr in [t for t in res["trials"] if truth.set_index("trial_id").loc[t.start.trial_id, "n_steps"] > 0][:4]:
        for params in (PUSH, decoder.DecoderParams(), decoder.DecoderParams(cop_half_m=(0.05, 0.03))):
            many = decoder.plan_x_many(tr.start, grid, params)  # known push, measured start, a bounded CoP
            for row, t_f in zip(many, grid):
                np.testing.assert_allclose(row, decoder.plan_x(tr.start, t_f, params), atol=1e-12)
            np.testing.assert_array_equal(decoder.plan_many(tr.start, "x", grid, params), many)
            for row, t_f in zip(decoder.plan_many(tr.start, "z", grid, params), grid):
                np.testing.assert_array_equal(row, decoder.plan_z(tr.start, t_f, params))


def test_held_out_trials_scored_on_two_processes_are_scored_as_on_one(synthetic):
    """per_trial_fits(n_jobs=2) and cross_validate(n_jobs=2) fit and score in chunks on two processes:
    the same rows, in the same order, as on one."""
    df, _, res = synthetic
    fits_two = decoder.per_trial_fits(res["trials"][:8], df, PUSH, n_jobs=2, chunk=3)
    pd.testing.assert_frame_equal(fits_two, decoder.per_trial_fits(res["trials"][:8], df, PUSH, n_jobs=1, chunk=3))
    one, _ = decoder.cross_validate(res["trials"], res["fits"], 5, 0, PUSH, n_jobs=1)
    two, _ = decoder.cross_validate(res["trials"], res["fits"], 5, 0, PUSH, n_jobs=2)
    assert len(one) >= 40  # enough rows to be chunked
    pd.testing.assert_frame_equal(one, two)


def test_feasibility_and_tf_models_of_a_decoding(synthetic):
    """feasibility(): every held-out trial once per source, shares in [0, 1], a standing CoM needs
    about its weight (m g = 1333 N for 135.9 kg); tf_models(): the laws' CV error beats the spread."""
    _, _, res = synthetic
    feas = decoder.feasibility(res)
    both = res["cv"].groupby("trial_id")["axis"].nunique()
    assert feas["n_trials"] == int((both == 2).sum())  # held out on both axes
    for source in ("mjmpc", "policy"):
        tot = feas[source]["total"]
        assert tot["n"] == feas["n_trials"] and 0.0 <= tot["share_feasible"] <= 1.0
        assert tot["min_force_n"] < 135.9 * 9.81 < tot["peak_force_n"]
    laws = decoder.tf_models(res)
    law = laws["x"]["start_displacement"]["piecewise"]
    assert law["cv_rmse_s"] < 0.5 * law["null_rmse_s"]


def test_write_validation_records_both_rungs(tmp_path):
    """The ladder's file: rung (a) decoded from its own synthetic set, rung (b) from the trials given
    (here closed-loop trials stand in for the controller's), and the diagnosis."""
    df, _ = closed_loop_trials(12, seed=3)
    seen = []
    rec = validation.write_validation(df, tmp_path / "v.json", decoder.DecoderParams(), k=3, n_synthetic=12,
                                   n_reference=6, n_discrimination=0,
                                   diagnose=lambda res: seen.append(len(res["trials"])) or {"n": len(res["trials"])})
    on_disk = __import__("json").loads((tmp_path / "v.json").read_text())
    assert on_disk["rung_b"]["n_survived_decoded"] == rec["rung_b"]["n_survived_decoded"] == on_disk["rung_b"]["n_trials"] == 12
    for rung in ("rung_a", "rung_b", "rung_b_x_start_end"):
        assert set(on_disk[rung]["table"]) == {"x", "z"}
    assert on_disk["rung_b_diagnosis"]["z_rest_minus_target_m_median"]["no_step"] is not None
    assert "rung_discrimination" not in on_disk  # n_discrimination=0 (the rung: tests/decoding/test_rivals.py)
    assert seen == [12] and on_disk["rung_b_diagnosis"]["loss_sources"] == {"n": 12}  # diagnose() on rung b's decoding
    assert "rung_b_off_com" not in on_disk  # only with a set pushed off the CoM


def test_write_validation_decodes_the_off_com_set_beside_rung_b(tmp_path):
    """With ``off_com_df``, the ladder's file has ``rung_b_off_com``: that set decoded with rung b's
    law (its held-out column named for it), split by link, with the caller's tracking measure."""
    df, _ = closed_loop_trials(12, seed=3)
    off, _ = closed_loop_trials(6, seed=5)
    off = off.assign(link="torso")
    rec = validation.write_validation(df, tmp_path / "v.json", decoder.DecoderParams(), k=3, n_synthetic=12,
                                   n_reference=6, n_discrimination=0, off_com_df=off, off_com_source="six torso pushes",
                                   off_com_tracking={"t": 1})
    o = rec["rung_b_off_com"]
    assert o["source"] == "six torso pushes" and o["n_survived_decoded"] == 6 and o["tracking"] == {"t": 1}
    assert decoder.OTHER_SET_LAW in o["table"]["x"]["total"] and "cross_validated" not in o["table"]["x"]["total"]
    assert set(o["link_split"]["x"]) == {"torso"} and f"{decoder.OTHER_SET_LAW}_mean" in o["link_split"]["x"]["torso"]


def test_fig10_curves_are_each_strategys_median_held_out_trial(synthetic):
    """Fig. 10's curves: per strategy the held-out trial of median cross-validated x R^2, the MJMPC
    run with that trial's cross-validated t_f (nothing fitted to it) beside its recording."""
    _, _, res = synthetic
    curves = decoder.fig10_curves(res, PUSH)["strategies"]
    assert curves
    cv = res["cv"]
    by_id = {t.start.trial_id: t for t in res["trials"]}
    for s, c in curves.items():
        r2x = cv[(cv["axis"] == "x") & (cv["strategy"] == s)].set_index("trial_id")["r2_cv"]
        r2x = r2x[r2x.index.isin(cv[cv["axis"] == "z"]["trial_id"])].sort_values()
        assert c["trial_id"] == int(r2x.index[(len(r2x) - 1) // 2])
        tr = by_id[c["trial_id"]]
        t_cv = cv[(cv["trial_id"] == c["trial_id"]) & (cv["axis"] == "x")]["t_f_cv"].iloc[0]
        np.testing.assert_allclose(c["mjmpc"]["x"], decoder.plan(tr.start, "x", float(t_cv), PUSH), atol=1e-12)
        np.testing.assert_allclose(c["policy"]["x"], tr.x)
        assert len(c["t"]) == len(c["policy"]["torque"]) == len(c["mjmpc"]["zdot"]) == tr.start.n


def test_loss_split_puts_every_decoded_trial_in_one_group(synthetic):
    """loss_split(): each trial above the floor lands in exactly one group (CoP at or off the sole
    rectangles' edge); soles too large for the CoP to reach put every trial off the bound."""
    df, _, res = synthetic
    kept = res["fits"][res["fits"]["above_floor"]]
    for half, all_off in (((5.0, 5.0), True), ((0.12, 0.07), False)):
        split = decoder.loss_split(res, df, PUSH, 0.6, half)
        for axis in ("x", "z"):
            n = [split["groups"][g][axis]["n"] for g in ("cop_off_bound", "cop_at_bound")]
            assert sum(n) == int((kept["axis"] == axis).sum())
            if all_off:
                assert n[1] == 0
        by = split["x_by_strategy_and_push_sign"]  # every kept x trial once, by strategy and push sign
        assert sum(c["n"] for s in by.values() for c in s.values()) == int((kept["axis"] == "x").sum())
        assert set(by) <= {"ankle", "hip", "toe", "step"} and all(set(s) <= {"forward", "backward"} for s in by.values())


def test_tf_models_carry_fig9s_points_and_plot(synthetic):
    """tf_models(): one point per fit and axis (JSON-ready), and plots.fig9_models draws them with
    the two laws on the chosen abscissa."""
    import json

    from vpush_lib.report import plots

    _, _, res = synthetic
    laws = json.loads(json.dumps(decoder.tf_models(res)))  # what the file holds
    for axis in ("x", "z"):
        pts = laws["points"][axis]
        assert len(pts["t_f"]) == int((res["fits"]["axis"] == axis).sum()) == len(pts["peak_displacement"])
    fig = plots.fig9_models(laws, "start_displacement")
    names = {tr.name for tr in fig.data}
    assert {"piecewise fit", "quadratic fit"} <= names


@pytest.fixture(scope="module")
def measured():
    """Rung (a) decoded with the defaults: the measured start after the push."""
    df, truth = closed_loop_trials(60, seed=1)
    return truth, decoder.decode_frame(df, k=5)


def test_rung_a_from_the_measured_start_over_decidable_trials(measured):
    """Rung (a) from the default measured start: over the trials whose step decision the record
    resolves (DCM at least ``decision_resolution_m`` from the threshold during the push), the
    cross-validated R^2 is >= 0.98 in x and z and the t_f law comes back within 5 %; the few left
    out are counted, and the total that scores them too stays in the table."""
    truth, res = measured
    tab = res["table"]
    for axis in ("x", "z"):
        t = tab[axis]
        assert t["total"]["cross_validated"]["mean"] >= 0.98, axis
        assert t["total"]["n"] + t["below_noise_floor"] + t["below_decision_resolution"] == len(truth)
    assert 0 < tab["x"]["below_decision_resolution"] <= 0.1 * len(truth)
    assert tab["z"]["below_decision_resolution"] == 0  # the height's plan takes no step decision
    assert tab["x"]["total_with_undecidable"]["n"] == tab["x"]["total"]["n"] + tab["x"]["below_decision_resolution"]
    assert tab["x"]["total_with_undecidable"]["cross_validated"]["mean"] < tab["x"]["total"]["cross_validated"]["mean"]
    # the law's abscissa here is the measured capture offset, not the push's J / (m omega): its
    # t_f per kept trial is compared with that trial's true t_f over the middle 80 %. In z within
    # 5 %. In x within 5 % in the median and 10 % at most (the measured values are
    # controller_decoding.json's rung_a.t_f_law_relative_error): the band just above the step threshold (d_x
    # 0.14-0.16 m), where a step starts within a control period of the push's end, fits t_f up
    # to 0.1 s long and pulls the law's lower end up. From the known push it is within 5 % (above).
    err = validation.law_recovery(res, truth)
    assert err["z"]["max"] <= 0.05, err
    assert err["x"]["median"] <= 0.05 and err["x"]["max"] <= 0.10, err


def test_undecidable_trials_neither_train_nor_enter_the_table(measured):
    """An undecidable trial is scored when held out (for ``total_with_undecidable``) but is never in
    a training fold's law, in Fig. 9's law, or in the cv rows the figures read."""
    _, res = measured
    fits = res["fits"]
    bad = set(fits.loc[~fits["decidable"], "trial_id"])
    assert bad and not (bad & set(res["cv"].loc[res["cv"]["axis"] == "x", "trial_id"]))
    assert set(fits.loc[fits["kept"], "trial_id"]) >= set(res["cv"]["trial_id"])
    kept_x = fits[fits["kept"] & (fits["axis"] == "x")]
    assert not (bad & set(kept_x["trial_id"]))


def test_decision_resolution_is_above_the_reconstruction_error():
    """The DCM that push_window rebuilds between 25 Hz samples (the known push's force added, the
    rest of the acceleration constant between samples) is within decision_resolution_m of the 50 Hz
    truth of the synthetic closed loop at every control instant of every push window."""
    err = validation.dcm_reconstruction_error(60, seed=1)
    assert err["n"] > 100
    assert err["median"] < 0.5e-3
    assert err["max"] < decoder.DecoderParams().decision_resolution_m, err


def test_decision_resolution_is_checked():
    with pytest.raises(ParameterError, match="decision_resolution_m"):
        decoder.DecoderParams(decision_resolution_m=-1.0)


def test_a_bounded_cop_limits_the_point_mass_deceleration(synthetic):
    """cop_half_m: a support so wide that the ground can always push leaves the plan unchanged; a narrow
    one bounds the deceleration omega^2 (x - p), so the pushed CoM runs further before it returns;
    the rectangle is checked."""
    _, _, res = synthetic
    big = max(res["trials"], key=lambda t: t.start.impulse_ns)
    s = big.start
    free = decoder.plan_x(s, 0.6)
    np.testing.assert_allclose(decoder.plan_x(s, 0.6, decoder.DecoderParams(cop_half_m=(5.0, 5.0))), free, atol=1e-12)
    tight = decoder.plan_x(s, 0.6, decoder.DecoderParams(cop_half_m=(0.01, 0.01)))
    assert np.max(tight) > np.max(free) + 0.01
    with pytest.raises(ParameterError, match="cop_half_m"):
        decoder.DecoderParams(cop_half_m=(0.0, 0.1))


def test_the_bounded_step_clips_the_com_not_the_plan():
    """saturated_step: inside the support it is the triple integrator's exact step; where the
    support binds, the CoM's acceleration is omega^2 (x - p) with p the CoP in the support nearest
    to the one the plan asks, at every 500 Hz substep, while the plan's acceleration (what the
    controller re-plans from) follows the jerk unclipped, as the engineered controller's a_prev does."""
    from vpush_lib.decoding import mjmpc

    h, w2 = 0.02, 9.5
    A, B = mjmpc.dynamics(h)
    S = np.array([[0.05, 0.3, -0.5], [0.0, -0.1, 0.2]])
    jerk = np.array([-4.0, 2.0])
    wide = np.array([10.0, 10.0])
    np.testing.assert_allclose(decoder.saturated_step(S, jerk, h, w2, np.zeros(2), np.zeros(2), wide),
                               S @ A.T + np.outer(jerk, B), atol=1e-14)
    # one box: x within [-0.2, 0.07] (the CoP at most 2 cm ahead of the CoM), y within +-0.5
    c, half = np.array([-0.065, 0.0]), np.array([0.135, 0.5])
    out = decoder.saturated_step(S, jerk, h, w2, c, c, half)
    assert out[0, 2] == pytest.approx(S[0, 2] + jerk[0] * h)  # the plan's acceleration, unclipped
    # the plan asks -0.5 .. -0.58 m/s^2; the ground gives at most omega^2 (x - 0.07) = -0.19 (x = 0.05 m, rising)
    dv = out[0, 1] - S[0, 1]
    assert w2 * (S[0, 0] - 0.07) * h - 1e-12 <= dv < 0.0
    assert dv > (S[0, 2] + jerk[0] * h / 2) * h + 1e-3  # decelerated less than planned
    # y: the CoP the plan asks is inside along y, so y gets the plan's acceleration, held over each
    # 2 ms substep once the point is clipped (its velocity exact, its position within jerk d^3 / 12)
    np.testing.assert_allclose(out[1], (S @ A.T + np.outer(jerk, B))[1], atol=1e-6)


def test_the_support_is_the_hull_of_both_soles():
    """support.in_support / project_support: the double support is the convex hull of both soles' boxes,
    not their bounding box (a diagonal stance leaves the box's far corners out; there the QP could
    not push the CoM back and the robot rested off its target); the projection is the nearest
    point of the hull, against a brute-force sweep of the box along the segment."""
    from vpush_lib.decoding import support

    def inside(p, a, b):
        return support.in_support(*p, *a, *b, *half)

    def nearest(p, a, b):
        return np.array(support.project_support(*p, *a, *b, *half, support.GOLDEN_ITERS))

    half = np.array([0.12, 0.07])
    ca, cb = np.array([0.0, 0.14]), np.array([0.25, -0.31])  # a long diagonal step
    corner = np.array([0.3, 0.15])  # in the bounding box, out of the hull
    assert not inside(corner, ca, cb) and inside(0.5 * (ca + cb), ca, cb)
    assert inside(ca + half, ca, cb) and inside(cb - half, ca, cb)
    rng = np.random.default_rng(0)
    s = np.linspace(0.0, 1.0, 4001)
    for _ in range(200):
        ca, cb, p = rng.uniform(-0.3, 0.3, 2), rng.uniform(-0.3, 0.3, 2), rng.uniform(-0.8, 0.8, 2)
        cs = ca + s[:, None] * (cb - ca)
        pts = cs + np.clip(p - cs, -half, half)
        d2 = np.sum((p - pts) ** 2, axis=1)
        assert inside(p, ca, cb) == (d2.min() == 0.0)
        np.testing.assert_allclose(nearest(p, ca, cb), pts[np.argmin(d2)], atol=2e-4)


def test_law_recovery_from_the_known_push_is_within_5_percent(synthetic):
    """law_recovery() (written to controller_decoding.json) agrees with the direct check above:
    from the known push, every kept trial in the middle 80 % gets its true t_f within 5 %."""
    _, truth, res = synthetic
    err = validation.law_recovery(res, truth)
    for axis in ("x", "z"):
        assert err[axis]["n"] > 20 and err[axis]["max"] <= 0.05 and err[axis]["share_within_5pct"] == 1.0, err


def _stance_table(trial_id: int, slide_m: float, lift_m: float = 0.0) -> pd.DataFrame:
    """A 25 Hz trial table of two standing soles; the left one slides ``slide_m`` along x in its
    second half while standing, or (``lift_m``) steps that far at ``lift_m`` height (a swing)."""
    t = np.arange(50) * 0.04
    x = np.where(t > 1.0, np.minimum((t - 1.0) / 0.4, 1.0) * slide_m, 0.0)
    z = np.where((t > 1.0) & (t < 1.4), lift_m, 0.0)
    return pd.DataFrame({"trial_id": trial_id, "t": t, "left_foot_x": x, "left_foot_y": 0.1, "left_foot_z": z,
                         "right_foot_x": 0.0, "right_foot_y": -0.1, "right_foot_z": 0.0,
                         "contact_left": 1.0, "contact_right": 1.0})


def test_a_sliding_sole_is_told_from_a_step():
    """:func:`decoder.sole_travel` sums a standing sole's horizontal travel: a sole that slides 3 cm
    travels 3 cm, one that steps 3 cm through the air (its contact flag left on, as a 25 Hz record
    can) travels nothing, one that stands travels nothing; :func:`decoder.slip_split` puts the slid
    trial, and only it, in its ``slid`` group with its own R^2."""
    df = pd.concat([_stance_table(0, 0.03), _stance_table(1, 0.03, lift_m=0.05), _stance_table(2, 0.0)])
    travel = decoder.sole_travel(df)
    assert travel[0] == pytest.approx(0.03, abs=1e-9)
    assert travel[1] < 1e-9 and travel[2] == 0.0
    cv = pd.DataFrame({"trial_id": [0, 1, 2] * 2, "axis": ["x"] * 3 + ["z"] * 3, "decidable": True,
                       "r2_cv": [-2.0, 0.9, 0.95, 0.5, 0.99, 0.98]})
    split = decoder.slip_split({"cv": cv}, df)
    assert split["x"]["slid"]["n"] == 1 and split["x"]["slid"]["trials"][0]["trial_id"] == 0
    assert split["x"]["slid"]["cross_validated_mean"] == pytest.approx(-2.0)
    assert split["x"]["held"]["n"] == 2 and split["x"]["held"]["cross_validated_mean"] == pytest.approx(0.925)
    assert split["z"]["slid"]["cross_validated_mean"] == pytest.approx(0.5)


def test_the_score_is_split_by_the_pushed_link():
    """:func:`decoder.link_split` groups the table's rows (decidable ones) by the link each push
    struck, with their mean cross-validated and null R^2."""
    df = pd.DataFrame({"trial_id": [0, 0, 1, 2, 3], "link": ["pelvis", "pelvis", "pelvis", "leftKneePitchLink", "torso"]})
    cv = pd.DataFrame({"trial_id": [0, 1, 2, 3], "axis": "x", "decidable": [True, True, True, False],
                       "r2_cv": [0.9, 1.0, -3.0, 0.5], "r2_null": [0.8, 0.9, -4.0, 0.4]})
    split = decoder.link_split({"cv": cv}, df)["x"]
    assert set(split) == {"pelvis", "leftKneePitchLink"}  # the undecidable torso push is not a row of the total
    assert split["pelvis"]["n"] == 2 and split["pelvis"]["cross_validated_mean"] == pytest.approx(0.95)
    assert split["leftKneePitchLink"]["null_constant_t_f_mean"] == pytest.approx(-4.0)


def test_another_set_is_decoded_with_the_first_sets_law_alone(synthetic):
    """:func:`decoder.decode_other_set`: trials apart from the decoded set get ``t_f`` from its law
    fitted on all its trials, at their own start displacement, and the null its median ``t_f``;
    scrambling their recordings moves only their scores. The column says it is a law from another
    set, not a k-fold; on trials of the same closed loop that law holds (R^2 >= 0.98)."""
    _, _, res = synthetic
    other, _ = closed_loop_trials(12, seed=4)
    out = decoder.decode_other_set(res, other)
    for axis in ("x", "z"):
        row = out["table"][axis]["total"]
        assert decoder.OTHER_SET_LAW in row and "cross_validated" not in row
        assert row[decoder.OTHER_SET_LAW]["mean"] >= 0.98, axis
    cv = out["cv"]
    by_id = {t.start.trial_id: t for t in out["trials"]}
    kept = res["fits"][res["fits"]["kept"]]
    for _, r in cv.iterrows():
        d = decoder.start_displacement(by_id[r["trial_id"]].start, r["axis"], res["params"])
        expect = round(float(res["law"][r["axis"]].predict(d)) / 0.02) * 0.02
        assert r["t_f_cv"] == pytest.approx(expect)
        assert r["t_f_null"] == pytest.approx(float(np.median(kept.loc[kept["axis"] == r["axis"], "t_f"])))
    rng = np.random.default_rng(0)
    shuffled = other.copy()
    late = shuffled["t"] > 1.0  # after every start sample
    shuffled.loc[late, "com_x"] = rng.permutation(shuffled.loc[late, "com_x"].to_numpy())
    again = decoder.decode_other_set(res, shuffled)["cv"]  # the noise floor reads the recording: common rows
    both = cv.merge(again, on=["trial_id", "axis"], suffixes=("", "_scrambled"))
    assert len(both) >= 0.8 * len(cv) and (both["t_f_cv"] == both["t_f_cv_scrambled"]).all()
    x = both[both["axis"] == "x"]
    assert not np.allclose(x["r2_cv"], x["r2_cv_scrambled"])


def test_the_t_f_search_keeps_its_range_and_counts_the_fits_at_its_end(synthetic):
    """fit_t_f never leaves t_f_grid's [lo, hi]: with hi below the known t_f of the synthetic closed
    loop (0.46-0.84 s in x), those trials fit hi exactly (the refinement around the coarse grid's best
    point stops there), and Table II counts them as censored (in_sample_at_t_f_max)."""
    df, truth, res = synthetic
    t_true = truth.set_index("trial_id")["t_f_x"]
    short = decoder.DecoderParams(x_start="push", t_f_grid=(0.12, 0.48, 0.08))  # the coarse grid ends at 0.44
    slow = [tr for tr in res["trials"] if t_true.loc[tr.start.trial_id] >= 0.6][:3]
    assert len(slow) == 3
    for tr in slow:
        assert decoder.fit_t_f(tr, "x", short)[0] == pytest.approx(0.48)  # not 0.50, 0.44 + 3 control steps
    for tr in res["trials"][:6]:  # the full range: the fit within it, near the truth
        t_f, _ = decoder.fit_t_f(tr, "x", PUSH)
        assert PUSH.t_f_grid[0] <= t_f <= PUSH.t_f_grid[1]
    fits = res["fits"]
    assert res["table"]["x"]["in_sample_at_t_f_max"] == int((fits["kept"] & (fits["axis"] == "x")
                                                             & (fits["t_f"] >= PUSH.t_f_grid[1] - 0.01)).sum()) == 0
    censored = fits.assign(t_f=np.where(fits["t_f"] > 0.6, 0.48, fits["t_f"]))
    tab = decoder.table_ii(res["cv"], censored, short)
    assert tab["x"]["in_sample_at_t_f_max"] == int((censored["kept"] & (censored["axis"] == "x")
                                                    & (censored["t_f"] >= 0.48 - 0.01)).sum()) > 0


def _exhaustive_fit(tr, axis: str, params) -> tuple[float, float]:
    """MJMPC.fit's search without giving up on any plan: every grid point and every control period
    within one grid step of the best planned whole (plan), the least squares taken over all."""
    y = tr.y(axis)
    lo, hi, st = params.t_f_grid
    h = params.control_dt
    rows = {}

    def sse(t_fs):
        for t in t_fs:
            rows.setdefault(float(t), decoder.plan(tr.start, axis, float(t), params))
        return np.array([np.sum((rows[float(t)] - y) ** 2) for t in t_fs])

    grid = np.round(np.arange(lo, hi + 1e-9, st) / h) * h
    best = float(grid[int(np.argmin(sse(grid)))])
    fine = np.round(np.arange(max(lo, best - st + h), min(hi, best + st - h) + h / 2, h) / h) * h
    best = float(fine[int(np.argmin(sse(fine)))])
    return best, decoder.r2(y, rows[best])


def test_the_height_search_that_gives_up_on_a_plan_finds_the_exhaustive_least_squares(synthetic, monkeypatch):
    """MJMPC.fit drops a bounded height plan once its squared error passes the best so far
    (SquaredErrorBudget): from the heights of the shipped policy after a push (rising fast, as in
    the bounded loop's test), with plans to 6 s, many of which overshoot the height bounds and run the
    bounded loop, it gives up on many and still returns the t_f and R^2 of the exhaustive search; on
    recordings that are a bounded plan off the grid with noise (its least squares a bounded plan too) as well."""
    from vpush_lib.decoding import model
    from vpush_lib.decoding.mpc_loop import SquaredErrorBudget

    gave_up = {"n": 0}

    class Counting(SquaredErrorBudget):
        def __call__(self, states, k):
            out = super().__call__(states, k)
            gave_up["n"] += out
            return out

    monkeypatch.setattr(model, "SquaredErrorBudget", Counting)
    _, _, res = synthetic
    params = dataclasses.replace(decoder.DecoderParams(), t_f_grid=(0.12, 6.0, 0.08))
    rng = np.random.default_rng(0)
    for tr, s0_z in zip(res["trials"][:6], ([1.0918, 0.3107, 4.6539], [1.092, 0.2823, 3.5157], [1.08, 0.2, 1.0]) * 2):
        tr = dataclasses.replace(tr, start=dataclasses.replace(tr.start, s0_z=np.array(s0_z)))
        assert MJMPC(params).fit(tr, "z") == _exhaustive_fit(tr, "z", params)
        bounded = decoder.plan_z(tr.start, 3.02, params)  # overshoots 1.2 m: the bounded loop's
        assert bounded.max() > params.z_bounds[1] - 1e-3
        # off the grid and with noise that dominates the error: the refinement's plans are all bounded
        # and improve on the grid's best by a small factor, which a budget below the best would drop
        tr = dataclasses.replace(tr, z=bounded + 3e-3 * rng.standard_normal(len(bounded)))
        assert MJMPC(params).fit(tr, "z") == _exhaustive_fit(tr, "z", params)
    assert gave_up["n"] > 20


def test_decoding_one_axis_gives_that_axis_of_the_whole_decoding(synthetic):
    """decode_frame(axes=("z",)) fits, folds and scores z as the decoding of both axes does, and
    leaves x unscored; an axis outside x, z is named."""
    df, _, whole = synthetic
    z = decoder.decode_frame(df, k=5, params=PUSH, axes=("z",))
    on_z = z["fits"]["axis"] == "z"
    pd.testing.assert_frame_equal(z["fits"][on_z], whole["fits"][on_z])
    assert z["fits"].loc[~on_z, "t_f"].isna().all() and not z["fits"].loc[~on_z, "kept"].any()
    assert z["table"]["z"] == whole["table"]["z"] and z["table"]["x"]["total"]["n"] == 0 < whole["table"]["x"]["total"]["n"]
    with pytest.raises(ParameterError, match="axes=.*allowed a non-empty subset"):
        decoder.decode_frame(df, k=5, params=PUSH, axes=("y",))
