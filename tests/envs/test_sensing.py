"""Sensing at 100 Hz (the training's ``sense_hz``) against the paper's 500 Hz, on one recorded trajectory.

Two environments with different ``sense_hz`` diverge (the stance damping switches at the sensing
instants, and the physics is chaotic), so the comparison is made on ONE recording: a
``ValkyriePushEnv(sim_hz=500, policy_hz=500, sense_hz=500, filter_hz=None)`` is stepped one physics
step at a time through pelvis pushes of 40 and 80 N s (force forward, backward, left), and its raw
47-vector is kept at every 500 Hz sample, up to 2.5 s or the fall. That raw stream is then filtered

(a) at 500 Hz by the 10 Hz first-order Butterworth (``ButterworthFilter(10, 500, 47)``), as the paper;
(b) subsampled to 100 Hz (every 5th sample, the instants at which the training environment senses)
    and filtered by the same filter designed at 100 Hz (``ButterworthFilter(10, 100, 47)``),

both started at steady state on the reset reading, and compared at the policy instants (every 40 ms,
25 Hz), channel by channel, as ``|a - b| / std``, ``std`` the channel's standard deviation over all
recordings of the test. ``torso_pos[1]`` (the torso's lateral offset from the pelvis, std 2e-9 m: the
torso pitch joint cannot move it) is left out.

Two recordings: the PD baseline (action 0; it survives 40 N s forward and left and 80 N s left and
falls in the other three: the falls stay in, up to the fall detection), and the shipped policy
``data/policy`` driving the same pushes at its 25 Hz (fed the 100 Hz-filtered observation it was
trained on, its targets ramped over the 40 ms as the environment does; it falls only at 80 N s
forward), which steps and so brings touch-down impacts.

Why the two differ: at 100 Hz, content of the raw signal above the 50 Hz Nyquist frequency folds
back into 0-50 Hz (a component at f aliases to |f - 100 k|), where the 100 Hz filter passes it as a
low frequency; at 500 Hz the same component is attenuated by the filter at its true frequency
(|H| about 10 Hz / f: 0.2 at 50 Hz, 0.04 at 250 Hz). A first-order filter at 10 Hz is no anti-alias
filter for 100 Hz sampling. Below 50 Hz, the two bilinear designs differ only slightly (both put the
cut-off at exactly 10 Hz).

Measured (this file's recordings, pybullet 3.2.7; max, rms and 99th percentile over the policy
instants of |a - b| / std; PD / policy):

========================================================= ============= ============= =============
channels                                                  max           rms           99 %
========================================================= ============= ============= =============
"slow": pelvis linear velocity, pelvis roll/pitch, CoM     0.16 / 0.20   0.009 / 0.008 0.04 / 0.04
velocity and position, torso and foot positions
joint positions (largest: the ankle rolls)                1.01 / 0.93   0.07 / 0.05   0.32 / 0.24
"fast": joint velocities, pelvis angular velocity, foot   3.28 / 3.71   0.35 / 0.25   1.76 / 1.33
contact forces (largest: the ankle roll velocities)
========================================================= ============= ============= =============

The fast channels carry much of their power above 50 Hz (in the worst recordings up to 97 % for the
ankle and knee joint velocities: the explicit 500 Hz PD chatters near the 250 Hz physics Nyquist
frequency, e.g. 231-250 Hz in the policy's ankle velocity), and contact forces jump at touch-downs.
So the tolerance holds for the slow channels only:

* slow channels: max 0.3 std (measured 0.20 on the policy shipped before the protocol campaign):
  100 Hz sensing matched 500 Hz there. On the protocol policy shipped until session 11
  (protocol_g_s101_noise_803k, sensed at 100 Hz) it does not: slow channels max 0.48 std (the pelvis's
  lateral velocity), rms 0.026, 99 % 0.13. The policy shipped since senses at the paper's 500 Hz, so
  the 100 Hz check is required only of a policy sensed at 100 Hz (a strict xfail there);
* joint positions: max 1.5 std and rms 0.1 std (measured 1.01, 0.07);
* fast channels: rms 0.5 std (measured 0.35), max 5 std (measured 3.71); this is NOT a match, and
  the test pins it (max above 1 std): a policy trained on 100 Hz observations sees aliased joint
  velocities and contact forces that a 500 Hz-sensed one would not, and vice versa; 100 Hz sensing
  is acceptable for the slow channels, and for the fast ones only as a different (noisier) sensor.
"""

import json
from pathlib import Path

import numpy as np
import pytest

from vpush_lib.envs.observation import OBS_LAYOUT, ButterworthFilter, obs_slices
from vpush_lib.envs.push_env import ValkyriePushEnv
from vpush_lib.sim.pushes import Push

ROOT = Path(__file__).resolve().parents[2]
PUSHES = [(j, d) for j in (40.0, 80.0) for d in (0.0, 180.0, 90.0)]
SL = obs_slices()
SLOW = np.r_[tuple(np.arange(47)[SL[k]] for k in ("pelvis_lin_vel", "pelvis_roll_pitch", "com_vel", "com_pos",
                                                   "torso_pos", "left_foot_pos", "right_foot_pos"))]
FAST = np.r_[tuple(np.arange(47)[SL[k]] for k in ("joint_vel", "pelvis_ang_vel", "contact_force"))]
JOINT_POS = np.arange(47)[SL["joint_pos"]]
CONSTANT = SL["torso_pos"].start + 1  # torso_pos[1]
NAMES = [f"{n}[{i}]" for n, m in OBS_LAYOUT for i in range(m)]


def _raw_env(episode_s):
    return ValkyriePushEnv(sim_hz=500.0, policy_hz=500.0, sense_hz=500.0, filter_hz=None, ground_truth=False,
                           episode_s=episode_s)


def record_pd() -> list[np.ndarray]:
    """Raw 500 Hz readings (n x 47, row 0 the reset) of the PD hold through :data:`PUSHES` at 0.3 s."""
    env = _raw_env(3.0)
    recs = []
    try:
        for j, d in PUSHES:
            obs, _ = env.reset(seed=0, options={"pushes": [Push(j, d, "pelvis", 0.3)]})
            rows = [obs]
            for _ in range(int(2.5 * 500)):
                obs, _, terminated, _, _ = env.step(np.zeros(11))
                rows.append(obs)
                if terminated:
                    break
            recs.append(np.asarray(rows, dtype=float))
    finally:
        env.close()
    return recs


def policy_sense_hz(policy_dir: Path) -> float:
    """The sensing rate the policy of ``policy_dir`` was trained with: its provenance's
    ``env_config.sense_hz`` (100 Hz where unrecorded, the older default)."""
    prov = json.loads((policy_dir / "provenance.json").read_text())
    return float(prov.get("env_config", {}).get("sense_hz", 100.0))


def record_policy(policy_dir: Path, com: bool = False) -> list[np.ndarray]:
    """The same with the policy of ``policy_dir`` acting at 25 Hz on the observation filtered at
    its own sensing rate (its training input: 100 Hz, every 5th row, or 500 Hz, every row), its
    action ramped linearly over the 20 physics steps; pushes at 0.5 s. With ``com``, the
    ground-truth CoM (n x 3, ``info["com"]``) at each row instead of the readings."""
    from vpush_lib.learning import policies

    pol = policies.load(str(policy_dir))
    fs = policy_sense_hz(policy_dir)
    every = int(round(500.0 / fs))
    env = _raw_env(4.0)
    recs = []
    try:
        for j, d in PUSHES:
            obs, info = env.reset(seed=0, options={"pushes": [Push(j, d, "pelvis", 0.5)]})
            filt = ButterworthFilter(10.0, fs, 47)
            filt.reset(np.asarray(obs, dtype=float))
            rows, a_prev, y = [info["com"] if com else obs], np.zeros(11), np.asarray(obs, dtype=float)
            terminated = False
            for _ in range(int(3.5 * 25)):
                a = np.clip(pol(y), -1.0, 1.0)
                for k in range(20):
                    obs, _, terminated, _, info = env.step(a_prev + (k + 1) / 20 * (a - a_prev))
                    rows.append(info["com"] if com else obs)
                    if (len(rows) - 1) % every == 0:  # rows 5, 10, ... (100 Hz) or every row (500 Hz)
                        y = filt(np.asarray(obs, dtype=float))
                    if terminated:
                        break
                if terminated:
                    break
                a_prev = a
            recs.append(np.asarray(rows, dtype=float))
    finally:
        env.close()
    return recs


def filtered(rec: np.ndarray, fs: float) -> np.ndarray:
    """``rec`` (500 Hz rows) filtered by the 10 Hz Butterworth at ``fs`` (500: every row; 100: every
    5th row, 5, 10, ...); rows without a sample are NaN."""
    every = int(round(500.0 / fs))
    f = ButterworthFilter(10.0, fs, rec.shape[1])
    f.reset(rec[0])
    out = np.full_like(rec, np.nan)
    for i in range(every, len(rec), every):
        out[i] = f(rec[i])
    return out


def errors(recs: list[np.ndarray]) -> np.ndarray:
    """``|a - b| / std`` at the policy instants (rows 20, 40, ...) of all recordings, stacked."""
    std = np.concatenate(recs).std(axis=0)
    std[CONSTANT] = np.inf
    out = []
    for rec in recs:
        idx = np.arange(20, len(rec), 20)
        out.append(np.abs(filtered(rec, 500.0)[idx] - filtered(rec, 100.0)[idx]) / std)
    return np.concatenate(out)


def test_100hz_subsampling_lands_on_the_environments_sensing_instants(valkyrie_dir):
    # the training environment (sim 500 Hz, sense 100 Hz) senses after physics steps 5, 10, 15, 20
    # of each policy step; row i of a recording is the reading after physics step i
    env = ValkyriePushEnv(sense_hz=100.0)
    try:
        assert env.sensing_substeps == (5, 10, 15, 20)
    finally:
        env.close()
    # the filters: the 500 Hz one is the lab's y = 0.0592 (x_k + x_{k-1}) + 0.8816 y_{k-1}
    f = ButterworthFilter(10.0, 500.0, 1)
    assert (f.b0, f.b1, -f.a1) == pytest.approx((0.0592, 0.0592, 0.8816), abs=1e-4)


def _check(e: np.ndarray, slow_max: float, jp_max: float, fast_max: float) -> None:
    assert np.isfinite(e).all() and len(e) > 100
    assert e[:, SLOW].max() <= slow_max, NAMES[SLOW[e[:, SLOW].max(0).argmax()]]
    assert e[:, JOINT_POS].max() <= jp_max and np.sqrt((e[:, JOINT_POS] ** 2).mean()) <= 0.1
    assert np.sqrt((e[:, FAST] ** 2).mean()) <= 0.5 and e[:, FAST].max() <= fast_max
    assert e[:, FAST].max() > 1.0  # the measured weakness: the fast channels do not match


@pytest.fixture(scope="module")
def pd_recordings(valkyrie_dir):
    return record_pd()


def test_pd_recording_slow_channels_match(pd_recordings):
    assert [len(r) for r in pd_recordings][:1] == [1251]  # 40 N s forward: survived 2.5 s
    assert any(len(r) < 1251 for r in pd_recordings)  # the falls are part of the recording
    _check(errors(pd_recordings), slow_max=0.3, jp_max=1.5, fast_max=5.0)


SHIPPED = ROOT / "data" / "policy"
SHIPPED_HZ = policy_sense_hz(SHIPPED) if (SHIPPED / "model.zip").is_file() else None


def test_the_shipped_policy_is_sensed_as_it_was_trained(valkyrie_dir):
    """Evaluation and collection sense the shipped policy at its training rate (its provenance);
    at the paper's 500 Hz every physics step is a sensing instant."""
    from vpush_lib.learning import policies

    assert SHIPPED_HZ in (100.0, 500.0), "no shipped policy in data/policy, or an unknown rate"
    assert policies.eval_env_kwargs(policies.load(str(SHIPPED)))["sense_hz"] == SHIPPED_HZ
    env = ValkyriePushEnv(sense_hz=SHIPPED_HZ)
    try:
        assert len(env.sensing_substeps) == int(SHIPPED_HZ / 25.0)
    finally:
        env.close()


@pytest.mark.xfail(SHIPPED_HZ == 100.0, strict=True, reason=(
    "measured on protocol_g_s101_noise_803k (sensed at 100 Hz): a dithering stepper "
    "puts fast content into the pelvis velocity; slow channels max 0.48 std (pelvis_lin_vel[1]) against the 0.3 "
    "tolerance: 100 Hz sensing does not match 500 Hz on it. Strict: passing again must be noticed"))
def test_policy_recording_slow_channels_match_or_the_policy_senses_at_500hz(valkyrie_dir):
    """A policy sensed at 100 Hz must see, on the slow channels of its own recording, what 500 Hz
    sensing gives (the tolerance of the PD recording); a policy sensed at the paper's 500 Hz needs
    no such excuse, and its recording is checked for what the comparison needs (it stands most
    pushes, every channel finite)."""
    recs = record_policy(SHIPPED)
    e = errors(recs)
    assert np.isfinite(e).all() and sum(len(r) == 1741 for r in recs) >= 4  # it stands most of these pushes
    if SHIPPED_HZ == 500.0:
        return
    _check(e, slow_max=0.3, jp_max=1.5, fast_max=5.0)
