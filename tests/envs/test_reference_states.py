"""Reference-state initialisation: recording, loading, and environment resets from the states."""

import json

import numpy as np
import pytest

from vpush_lib.control.controller_trials import RecordConfig, record_reference_states
from vpush_lib.envs import reference_states as rs
from vpush_lib.sim.pushes import Push


@pytest.fixture(scope="module")
def recorded(tmp_path_factory, valkyrie_dir):
    """The engineered controller's stepping recoveries (seeded: 3 of these 6 pushes step and survive)."""
    out = tmp_path_factory.mktemp("ref") / "states.npz"
    return record_reference_states(RecordConfig(n_pushes=6, seed=0), out, progress=False)


def test_record_keeps_states_after_the_push_with_provenance(recorded):
    arrays = rs.load(recorded)
    n = len(arrays["q"])
    assert n >= 21  # at least one episode: 0.8 s of 25 Hz states
    assert {k: v.shape for k, v in arrays.items()} == {k: (n, w) for k, w in rs.WIDTHS.items()}
    with np.load(recorded) as z:
        meta = json.loads(str(z["provenance"]))
    assert meta["seed"] == 0 and meta["params"]["n_pushes"] == 6 and meta["states"] == n
    speeds = np.linalg.norm(arrays["base_lin"][:, :2], axis=1)
    assert speeds.max() > 0.2  # pushed states, not standing ones


def test_capture_and_restore_round_trip(env_factory):
    env = env_factory(sense_hz=100.0)
    env.reset(seed=0, options={"pushes": [Push(60.0, 0.0, "pelvis", 0.0)]})
    for _ in range(5):
        env.step(np.zeros(11))
    state = rs.capture(env)
    env.reset(seed=0)
    rs.restore(env, state)
    again = rs.capture(env)
    for k in rs.KEYS:
        np.testing.assert_allclose(again[k], state[k], atol=1e-9)


def test_env_starts_from_a_reference_state_and_runs(env_factory, recorded):
    arrays = rs.load(recorded)
    env = env_factory(sense_hz=100.0, reference_states=str(recorded), reference_prob=1.0)
    obs, info = env.reset(seed=3)
    assert info["reference_start"] and not info["push_active"]
    base = np.asarray(rs.capture(env)["base_pos"])
    assert np.min(np.linalg.norm(arrays["base_pos"] - base, axis=1)) < 1e-9  # one of the file's states
    assert np.linalg.norm(info["com_vel"][:2]) > 0.0 and obs.shape == (47,) and np.all(np.isfinite(obs))
    np.testing.assert_allclose(info["q_target"], info["q"], atol=1e-6)  # PD targets at the state's joints
    _, _, _, _, info = env.step(np.zeros(11))
    assert info["reference_start"]
    # explicit pushes (evaluation, trials) always start standing
    _, info = env.reset(seed=3, options={"pushes": []})
    assert not info["reference_start"]


def test_reference_share_follows_the_probability(env_factory, recorded):
    env = env_factory(sense_hz=100.0, reference_states=str(recorded), reference_prob=0.5)
    starts = [env.reset(seed=s)[1]["reference_start"] for s in range(40)]
    assert 8 <= sum(starts) <= 32


def test_bad_reference_settings_are_named(valkyrie_dir, tmp_path):
    from vpush_lib.envs.push_env import ValkyriePushEnv

    with pytest.raises(ValueError, match=r"reference_prob=1.5 is out of range: allowed \[0, 1\]"):
        ValkyriePushEnv(reference_prob=1.5)
    with pytest.raises(ValueError, match="reference_prob=0.3 is out of range: allowed 0 unless reference_states"):
        ValkyriePushEnv(reference_prob=0.3)
    with pytest.raises(FileNotFoundError, match="reference_states="):
        rs.load(tmp_path / "missing.npz")
    bad = tmp_path / "bad.npz"
    np.savez(bad, **{k: np.zeros((2, 1)) for k in rs.KEYS})
    with pytest.raises(ValueError, match="base_pos must be 2 finite rows of 3"):
        rs.load(bad)
    with pytest.raises(ValueError, match=r"RecordConfig.impulse_range_ns=\(90.0, 50.0\)"):
        RecordConfig(impulse_range_ns=(90.0, 50.0)).validate()
