"""Trials of the engineered controller: the rollouts schema, and the MJMPC fits its own CoM."""

import numpy as np
import pandas as pd
import pytest

from vpush_lib.control.controller import ControllerParams, EngineeredController
from vpush_lib.control.controller_trials import collect_controller, decoder_params, settled
from vpush_lib.decoding import decoder
from vpush_lib.envs.push_env import ValkyriePushEnv
from vpush_lib.errors import ParameterError
from vpush_lib.trials.rollouts import SCHEMA, CollectConfig, read_provenance, read_trials


@pytest.fixture(scope="module")
def trials(tmp_path_factory, valkyrie_dir):
    cfg = settled(CollectConfig(n_trials=4, impulse_range_ns=(0.0, 60.0), grid=4, chunk_size=4, n_jobs=1,
                                duration_s=2.5))
    out = tmp_path_factory.mktemp("ctrl")
    return collect_controller(cfg, out_dir=out, progress=False), cfg, out


def test_schema_and_outcomes(trials):
    path, cfg, _ = trials
    df = read_trials(path)
    assert list(df.columns) == SCHEMA  # no activation columns: the controller has no network
    per = df.groupby("trial_id").first()
    assert list(per["impulse_ns"]) == [0.0, 0.0, 60.0, 60.0] and per["survived"].all()
    assert df[[f"a_{i}" for i in range(11)]].isna().all().all()  # torques, not PD targets
    assert np.allclose(np.diff(df[df.trial_id == 0]["t"]), 0.04)  # 25 Hz rows
    prov = read_provenance(path)
    assert prov["policy"] == "engineered controller" and prov["controller"]["t_f"] > 0


def test_pushes_wait_for_the_crouch_to_settle(trials, tmp_path):
    """The controller's trials push once its crouch is at rest: ``settled`` moves the push to
    ``ControllerParams.settle_s`` and keeps the window after it; an earlier push is refused and
    writes nothing."""
    _, cfg, _ = trials
    assert cfg.push_time_s == ControllerParams().settle_s and cfg.duration_s - cfg.push_time_s == pytest.approx(2.2)
    with pytest.raises(ParameterError, match="push_time_s"):
        collect_controller(CollectConfig(n_trials=1, n_jobs=1), out_dir=tmp_path, progress=False)
    assert not any(tmp_path.iterdir())


def test_cached_by_configuration(trials):
    path, cfg, out = trials
    before = path.stat().st_mtime_ns
    assert collect_controller(cfg, out_dir=out, progress=False) == path and path.stat().st_mtime_ns == before


def test_mjmpc_fits_the_controller_it_is(trials, valkyrie_dir):
    """The decoder, with the model the controller implements, fits its pushed trials in-sample."""
    df = read_trials(trials[0])
    env = ValkyriePushEnv(sense_hz=100.0)
    try:
        params = decoder_params(EngineeredController(env))
    finally:
        env.close()
    fits = decoder.per_trial_fits(decoder.trials_from_frame(df), df, params)
    pushed = fits[(fits.axis == "x") & fits.above_floor]
    assert len(pushed) == 2 and (pushed["r2_in_sample"] > 0.9).all()  # a 60 N s push, forward and back (a step)


def test_decoder_params_are_the_controllers(valkyrie_dir):
    """The decoded model's fixed settings are read off the controller, the height target included:
    the starting CoM height less the crouch, where the controller's CoM rests after a run."""
    env = ValkyriePushEnv(sense_hz=100.0, episode_s=5.0)
    try:
        ctl = EngineeredController(env)
        p = decoder_params(ctl, x_start="end")
        assert p.control_dt == ctl.cp.plan_dt and p.z_bounds == tuple(ctl.cp.z_bounds) and p.step == ctl.sp
        assert p.x_start == "end"
        assert p.z_nominal_m == pytest.approx(env.nominal_com_height - ctl.cp.crouch_m, abs=1e-3 * ctl.cp.crouch_m)
        r = ctl.run([], 2.0)
        # the receding plan (t_f = 0.6 s) leaves exp(-(2.0 - crouch_s) / t_f)-like remainders of the
        # crouch's tracking lag (mm at crouch_s); a tenth of the crouch bounds them
        assert abs(r["log"][-1, 3] - p.z_nominal_m) < 0.1 * ctl.cp.crouch_m
    finally:
        env.close()


def test_loss_sources_replays_the_trials_beside_the_controllers_plan(tmp_path, valkyrie_dir):
    """loss_sources(): the picked trials run again exactly (the recorded CoM comes back), the QP
    tracks its own re-planned reference (R^2 near 1), and each variant of the decoded model is scored."""
    from vpush_lib.control.controller_trials import loss_sources
    from vpush_lib.decoding.decoder import decode_frame

    cfg = settled(CollectConfig(n_trials=6, impulse_range_ns=(20.0, 80.0), grid=6, chunk_size=6, n_jobs=1,
                                duration_s=2.5))
    df = read_trials(collect_controller(cfg, out_dir=tmp_path, progress=False))
    env = ValkyriePushEnv(sense_hz=100.0, episode_s=5.0)
    try:
        ctl = EngineeredController(env)
        params, t_f = decoder_params(ctl), float(ctl.cp.t_f)
    finally:
        env.close()
    res = decode_frame(df, k=2, seed=0, params=params)
    out = loss_sources(res, df, params, t_f, per_strategy=8)
    kept = res["fits"][(res["fits"]["axis"] == "x") & res["fits"]["kept"]]
    assert sorted(out["trial_ids"]) == sorted(int(i) for i in kept["trial_id"])  # at most 8 per strategy: all of them here
    assert out["replay_max_error_m"] < 1e-6  # the file holds float32: 6e-8 m at 1 m
    for axis in ("x", "z"):
        med = out["median_r2"][axis]["all"]
        assert med["reference"] > 0.99
        assert {"decoded", "decoded_from_reference_start", "start_acceleration_error_mps2"} <= set(med)
    assert "decoded_zero_start_acceleration" in out["median_r2"]["z"]["all"]
    from vpush_lib.decoding.decoder import touchdown_split

    split = touchdown_split(res, df, params, t_f, "z")  # the pushes forward and back that step
    n_kept = int((res["fits"]["kept"] & (res["fits"]["axis"] == "z")).sum())
    assert 1 <= split["n"] <= n_kept and 0.0 <= split["error_share_from_first_touchdown_median"] <= 1.0
    assert split["velocity_jump_at_touchdown_mps_median"] is not None


def test_a_shin_push_leaves_the_plan_that_a_pelvis_push_keeps(valkyrie_dir):
    """:func:`tracking_innovation`: after a push on the pelvis the robot's CoM moves in double support
    as the MJMPC planned it (the point mass the decoder runs); after the same push on the shin the
    bent leg takes the CoM off its plan at every re-plan, vertically above all, for as long as the
    leg recovers. That is why the decoder is validated on pelvis pushes and the shin's are reported
    beside them."""
    from vpush_lib.control.controller_trials import tracking_innovation

    t_push = ControllerParams().settle_s
    meta = pd.DataFrame({"trial_id": [0, 1], "impulse_ns": 71.5, "direction_deg": 0.0,
                         "link": ["pelvis", "rightKneePitchLink"], "push_time_s": t_push, "survived": True})
    out = tracking_innovation(meta, per_link=1, window_s=0.5)
    pelvis, shin = out["by_link"]["pelvis"], out["by_link"]["rightKneePitchLink"]
    assert out["trial_ids"] == {"pelvis": [0], "rightKneePitchLink": [1]}
    key = "rms_double_support_vertical_mps_median"
    assert shin[key] > 0.005 and shin[key] > 10 * pelvis[key], (shin, pelvis)
