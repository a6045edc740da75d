"""The push-recovery environment: API, determinism, standing, pushes, bad input."""

import warnings

import gymnasium as gym
import numpy as np
import pytest

import vpush_lib
from vpush_lib.envs.config import EnvConfig
from vpush_lib.envs.observation import OBS_DIM, OBS_LAYOUT, ButterworthFilter, obs_slices
from vpush_lib.sim.pushes import Push, RandomPushSchedule


def test_layout_is_47():
    assert OBS_DIM == 47 and sum(n for _, n in OBS_LAYOUT) == 47
    s = obs_slices()
    assert s["joint_pos"] == slice(0, 11) and s["right_foot_pos"] == slice(44, 47)


def test_registered_and_check_env(valkyrie_dir):
    from gymnasium.utils.env_checker import check_env

    env = gym.make(vpush_lib.ENV_ID, sense_hz=100.0)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env.unwrapped, skip_render_check=True)
    relevant = [w for w in caught if "vpush" in str(w.filename) or "env_checker" in str(w.filename)]
    assert not relevant, [str(w.message) for w in relevant]
    env.close()


def test_same_seed_same_observations(env_factory):
    cfg = dict(pushes=RandomPushSchedule(max_impulse_ns=80.0, time_range_s=(0.2, 0.6)), obs_noise_std=0.01,
               sense_hz=100.0, episode_s=10.0)
    runs = []
    for _ in range(2):
        env = env_factory(**cfg)
        obs, _ = env.reset(seed=123)
        rng = np.random.default_rng(5)
        seq = [obs]
        for _ in range(200):
            obs, _, term, trunc, _ = env.step(rng.uniform(-0.2, 0.2, 11))
            seq.append(obs)
            if term or trunc:
                obs, _ = env.reset()
        runs.append(np.array(seq))
    np.testing.assert_array_equal(runs[0], runs[1])


def test_zero_action_stands_still(env_factory):
    env = env_factory()  # the paper's 500 Hz sensing
    _, info = env.reset(seed=0)
    p0 = info["pelvis"].copy()
    for _ in range(125):  # 5 s
        _, r, term, trunc, info = env.step(np.zeros(11))
        assert not term
    drift = np.linalg.norm(info["pelvis"][:2] - p0[:2])
    assert drift < 0.01, drift
    assert info["contact"].all() and r > 0.5


def test_push_changes_momentum_by_the_impulse(env_factory):
    impulse = 60.0
    env = env_factory(pushes=[Push(impulse, 0.0, "pelvis", time_s=0.2, duration_s=0.02)], sense_hz=500.0)
    env.track_ground = True  # integrate the ground force too
    _, info = env.reset(seed=0)
    p_before = None
    ground = np.zeros(3)
    for k in range(8):
        _, _, _, _, info = env.step(np.zeros(11))
        if k == 3:  # t = 0.16 s, before the push
            p_before = env.mass * info["com_vel"][:2]
        elif k > 3:
            ground += info["ground_impulse"]
        if k == 5:  # t = 0.24 s, after the push
            dp = env.mass * info["com_vel"][:2] - p_before
            break
    # Newton: m dv = J_push + J_ground over 0.16-0.24 s (gravity is vertical), so the horizontal
    # momentum change minus the ground's impulse is the push, 60 N s along +x. Measured: 2e-4 of it
    # (the ground force is read once per 2 ms physics step, the link velocities one step late, see
    # test_sensed_links_are_current_after_a_step); asserted to 1 %, inside the 5 % asked of it.
    assert np.linalg.norm(dp - ground[:2]) == pytest.approx(impulse, rel=0.01)
    assert abs((dp - ground[:2])[1]) < 0.01 * impulse  # no sideways component: the push is at 0 deg
    assert ground[0] < 0.0  # friction holds the feet: the ground takes part of the push (dp alone < J)


def test_large_push_falls_and_terminates(env_factory):
    env = env_factory(pushes=[Push(400.0, 0.0, "pelvis", time_s=0.2)], sense_hz=100.0)
    env.reset(seed=0)
    for _ in range(100):
        _, r, term, trunc, info = env.step(np.zeros(11))
        if term:
            break
    assert term and info["fell"] and not trunc


def test_truncation_at_episode_end(env_factory):
    env = env_factory(episode_s=0.2, sense_hz=100.0)
    env.reset(seed=0)
    flags = [env.step(np.zeros(11))[3] for _ in range(5)]
    assert flags == [False, False, False, False, True]


def test_push_on_shin_and_drop_start(env_factory):
    env = env_factory(drop_height_m=0.55, sense_hz=100.0)
    _, info = env.reset(seed=0)
    assert info["pelvis"][2] > 1.6 and not info["contact"].any()
    shin = env_factory(pushes=[Push(108.0, 180.0, "leftKneePitchLink", 0.2)], sense_hz=100.0)
    _, info0 = shin.reset(seed=0)
    for _ in range(10):
        _, _, _, _, info = shin.step(np.zeros(11))
    assert info["left_foot"][0] < info0["left_foot"][0] - 0.01  # the shin was pulled back


def test_drop_starts_fall_from_a_drawn_height_without_a_push(env_factory):
    """``drop_prob`` 1: every reset starts the standing pose U(0, drop_max_m] above the ground, at
    rest and in the air; explicit ``pushes`` still start on the ground; 0 never drops."""
    env = env_factory(drop_prob=1.0, drop_max_m=0.4, sense_hz=100.0,
                      pushes=RandomPushSchedule(max_impulse_ns=50.0))
    ground = env_factory(sense_hz=100.0)
    _, standing = ground.reset(seed=0)
    heights = []
    for seed in range(6):
        _, info = env.reset(seed=seed)
        assert info["drop_start"] and not info["contact"].any() and env.pushes == ()
        heights.append(info["pelvis"][2] - standing["pelvis"][2])
    assert 0.0 < min(heights) and max(heights) <= 0.4 + 1e-6 and np.ptp(heights) > 0.05
    _, info = env.reset(seed=0, options={"pushes": []})
    assert not info["drop_start"] and abs(info["pelvis"][2] - standing["pelvis"][2]) < 1e-6
    _, info = env.reset(seed=1)
    for _ in range(40):  # a drop start lands and stands within 1.6 s
        _, _, terminated, _, info = env.step(np.zeros(11))
        assert not terminated
    assert info["contact"].all()
    _, info = ground.reset(seed=0)
    assert not info["drop_start"]


@pytest.mark.parametrize("kwargs, match", [
    (dict(impulse_ns=-1.0), "impulse_ns"),
    (dict(impulse_ns=float("nan")), "impulse_ns"),
    (dict(impulse_ns=10.0, link="nose"), "link"),
    (dict(impulse_ns=10.0, duration_s=0.0), "duration_s"),
])
def test_bad_push_is_named(kwargs, match):
    with pytest.raises(ValueError, match=match):
        Push(**kwargs)


@pytest.mark.parametrize("kwargs, match", [
    (dict(policy_hz=30.0), "policy_hz"), (dict(episode_s=-1.0), "episode_s"),
    (dict(sense_hz=300.0), "sense_hz"), (dict(friction=0.0), "friction"),
    (dict(drop_prob=1.5), "drop_prob"), (dict(drop_max_m=0.0), "drop_max_m"),
])
def test_bad_config_is_named(valkyrie_dir, kwargs, match):
    from vpush_lib.envs.push_env import ValkyriePushEnv

    with pytest.raises(ValueError, match=match):
        ValkyriePushEnv(**kwargs)


def test_bad_action(env_factory):
    env = env_factory(sense_hz=100.0)
    env.reset(seed=0)
    with pytest.raises(ValueError, match="11"):
        env.step(np.zeros(3))
    with pytest.raises(ValueError, match="NaN"):
        env.step(np.full(11, np.nan))


def test_butterworth_is_a_10hz_lowpass():
    """First-order Butterworth by the bilinear transform with pre-warping, K = tan(pi f_c / f_s):
    H(z) = K (1 + z^-1) / ((1 + K) + (K - 1) z^-1), so b0 = b1 = K / (1 + K), a1 = (K - 1) / (K + 1) and
    |H(f)|^2 = 1 / (1 + (tan(pi f / f_s) / K)^2): -3 dB exactly at f_c, at any sense rate."""
    from scipy.optimize import brentq

    for fs in (500.0, 100.0):  # the paper's sensing and the training's
        f = ButterworthFilter(10.0, fs, 1)
        K = np.tan(np.pi * 10.0 / fs)
        assert (f.b0, f.b1, f.a1) == pytest.approx((K / (1 + K), K / (1 + K), (K - 1) / (K + 1)), rel=1e-12)

        def gain(hz):  # |H(e^{j 2 pi hz / fs})| from the filter's own coefficients
            z1 = np.exp(-2j * np.pi * hz / fs)  # noqa: B023 - called within this iteration
            return abs((f.b0 + f.b1 * z1) / (1.0 + f.a1 * z1))  # noqa: B023 - called within this iteration

        cutoff = brentq(lambda hz: gain(hz) - 1 / np.sqrt(2), 0.1, fs / 2 - 1e-6)
        assert cutoff == pytest.approx(10.0, rel=0.02)
        assert cutoff == pytest.approx(10.0, rel=1e-9)  # pre-warping puts it on f_c, not just near it
        # the stateful filter realises that response: steady-state amplitude of a sine (least-squares
        # fit of sin and cos over the last second; the start transient decays as |a1|^n, a1 = -0.88
        # at 500 Hz: 0.88^fs < 1e-27 after one second)
        n = int(2 * fs)
        t = np.arange(n) / fs
        for hz in (1.0, 10.0, 40.0):
            f.reset(np.zeros(1))
            y = np.array([f(np.array([np.sin(2 * np.pi * hz * ti)]))[0] for ti in t])
            basis = np.column_stack([np.sin(2 * np.pi * hz * t), np.cos(2 * np.pi * hz * t)])[n // 2:]
            coef = np.linalg.lstsq(basis, y[n // 2:], rcond=None)[0]
            expected = 1.0 / np.sqrt(1.0 + (np.tan(np.pi * hz / fs) / K) ** 2)
            assert np.hypot(*coef) == pytest.approx(expected, rel=1e-6), (fs, hz)


def test_reward_terms_by_hand(env_factory):
    """Reward (4) and the optional terms from a constructed measurement, each value derived here:
    r_i = w_i exp(-alpha_i e_i^2) with the RewardConfig defaults (w, alpha) = pose (0.2, 20),
    com_pos (0.2, 50), com_vel (0.2, 5), grf (0.1, 5), feet (0.15, 50); c_foot 0.1, c_body 1,
    k_power 1e-5; and here w_dcm 0.3 (alpha 10), c_flight 0.5, w_smooth 0.2 (alpha 200), k_rate 2, k_rise 4."""
    from vpush_lib.envs.rewards import RewardConfig
    from vpush_lib.sim.constants import GRAVITY

    rc = RewardConfig(w_dcm=0.3, c_flight=0.5, w_smooth=0.2, k_rate=2.0, k_rise=4.0)
    env = env_factory(sense_hz=100.0, reward=rc)
    h0, mg = env.nominal_com_height, env.mass * GRAVITY
    m = dict(
        soles=np.array([[0.0, 0.1, 0.0], [0.2, -0.1, 0.0]]),  # mid-sole point (0.1, 0)
        com=np.array([0.16, 0.08, h0]),                      # offset (0.06, 0.08, 0): e^2 = 0.01 m^2
        com_vel=np.array([0.3, 0.0, 0.4]),                   # |v|^2 = 0.25 (m/s)^2, rising at 0.4 m/s
        torso_rp=(0.06, 0.08),                               # roll^2 + pitch^2 = 0.01 rad^2
        normal_force=np.array([0.2 * mg, 0.0]),              # (f_l - f_r) / mg = 0.2; right foot off
        sole_vel=np.array([[0.1, 0.0, 0.0], [0.0, 0.0, 0.0]]),  # sum |v_foot|^2 = 0.01 (m/s)^2
        body_contact=True,
    )
    omega = np.sqrt(GRAVITY / h0)  # LIPM: xi = c + v / omega
    e_dcm2 = (0.06 + 0.3 / omega) ** 2 + 0.08 ** 2
    expected = {
        "pose": 0.2 * np.exp(-20 * 0.01),      # 0.2 e^-0.2
        "com_pos": 0.2 * np.exp(-50 * 0.01),   # 0.2 e^-0.5
        "com_vel": 0.2 * np.exp(-5 * 0.25),    # 0.2 e^-1.25
        "grf": 0.1 * np.exp(-5 * 0.2 ** 2),    # 0.1 e^-0.2
        "feet": 0.15 * np.exp(-50 * 0.01),     # 0.15 e^-0.5 (no gate)
        "contact": -0.1 * 1 - 1.0,             # one foot off, an upper-body contact
        "power": -1e-5 * 1000.0,               # 1 kW
        "dcm": 0.3 * np.exp(-10 * e_dcm2),
        "smooth": 0.2 * np.exp(-200 * 0.005),  # 0.2 e^-1 for dq^2 = 0.005 rad^2
        "rate": -2.0 * 0.005,
        "rise": -4.0 * 0.4 ** 2,               # -0.64
        "flight": 0.0,                         # the left foot carries 0.2 m g
    }
    r, terms = env.reward(m, 1000.0, 0.005)
    assert set(terms) == set(expected)
    for k, v in expected.items():
        assert terms[k] == pytest.approx(v, rel=1e-12, abs=1e-15), k
    assert r == pytest.approx(sum(expected.values()), rel=1e-12)
    # both feet off, equal forces, no body contact, lowering: grf at its maximum 0.1, two feet off,
    # the flight charge, no rise charge
    m.update(normal_force=np.array([0.5, 0.5]), body_contact=False, com_vel=np.array([0.3, 0.0, -0.4]))
    _, terms = env.reward(m, 0.0, 0.0)
    assert terms["grf"] == pytest.approx(0.1, rel=1e-12) and terms["contact"] == pytest.approx(-0.2)
    assert terms["flight"] == -0.5 and terms["rise"] == 0.0 and terms["power"] == 0.0
    assert terms["smooth"] == 0.2 and terms["rate"] == 0.0


def test_info_ground_truth(env_factory):
    env = env_factory(sense_hz=100.0)
    env.reset(seed=0)
    _, _, _, _, info = env.step(np.zeros(11))
    for key in ("com", "com_vel", "com_acc", "cop", "left_foot", "right_foot", "left_foot_vel",
                "angular_momentum", "contact", "contact_force"):
        assert key in info
    # standing: CoP under the CoM, weight on the feet
    np.testing.assert_allclose(info["cop"][:2], info["com"][:2], atol=0.02)
    assert info["contact_force"].sum() == pytest.approx(env.mass * 9.81, rel=0.05)
    assert EnvConfig().sense_hz == 500.0


def test_feet_gate_frees_the_feet_of_a_fast_com(env_factory):
    from vpush_lib.envs.rewards import RewardConfig

    gated = env_factory(sense_hz=100.0, reward=RewardConfig(feet_gate_mps=0.3))
    gated.reset(seed=0)
    m = gated.measure()
    m["sole_vel"] = np.full((2, 3), 0.1)  # feet moving: the plain term charges them
    m["com_vel"] = np.array([1.0, 0.0, 0.0])
    assert gated.reward(m, 0.0)[1]["feet"] == pytest.approx(0.15, abs=1e-4)  # the env applies the gate


def test_bad_feet_gate_is_named(valkyrie_dir):
    from vpush_lib.envs.push_env import ValkyriePushEnv
    from vpush_lib.envs.rewards import RewardConfig

    with pytest.raises(ValueError, match="feet_gate_mps"):
        ValkyriePushEnv(reward=RewardConfig(feet_gate_mps=0.0))
    with pytest.raises(ValueError, match=r"w_feet=-0.1 is out of range: allowed >= 0"):
        ValkyriePushEnv(reward=RewardConfig(w_feet=-0.1))


def test_flight_term_charges_only_while_both_feet_are_off(env_factory):
    from vpush_lib.envs.rewards import RewardConfig

    rc = RewardConfig(c_flight=0.5)
    falling = env_factory(sense_hz=100.0, reward=rc, drop_height_m=0.55)
    falling.reset(seed=0)
    assert falling.step(np.zeros(11))[4]["reward_terms"]["flight"] == -rc.c_flight  # 40 ms into the drop
    standing = env_factory(sense_hz=100.0, reward=rc)
    standing.reset(seed=0)
    assert standing.step(np.zeros(11))[4]["reward_terms"]["flight"] == 0.0
    plain = env_factory(sense_hz=100.0)
    plain.reset(seed=0)
    assert "flight" not in plain.step(np.zeros(11))[4]["reward_terms"]  # c_flight = 0 leaves it out
    with pytest.raises(ValueError, match=r"c_flight=-1.0 is out of range: allowed >= 0"):
        env_factory(reward=RewardConfig(c_flight=-1.0))


def test_smooth_term_is_full_for_a_held_target_and_drops_for_a_jump(env_factory):
    from vpush_lib.envs.rewards import RewardConfig

    rc = RewardConfig(w_smooth=0.2)
    env = env_factory(sense_hz=100.0, reward=rc)
    env.reset(seed=0)
    assert env.step(np.zeros(11))[4]["reward_terms"]["smooth"] == pytest.approx(rc.w_smooth)  # a = 0 holds q_nominal
    assert np.all(env.q_nominal + 0.1 <= env.upper)  # no joint limit clips the jump below
    jump = env.step(np.full(11, 0.2))[4]["reward_terms"]["smooth"]
    # a = 0.2 at 0.5 rad per unit: every target moves 0.1 rad, dq^2 = 11 x 0.01 = 0.11 rad^2,
    # smooth = 0.2 exp(-200 x 0.11) = 0.2 e^-22
    assert jump == pytest.approx(0.2 * np.exp(-22.0), rel=1e-9)
    assert jump < 0.5 * rc.w_smooth
    plain = env_factory(sense_hz=100.0)
    plain.reset(seed=0)
    assert "smooth" not in plain.step(np.zeros(11))[4]["reward_terms"]


def test_rate_term_is_quadratic_in_the_target_change(env_factory):
    from vpush_lib.envs.rewards import RewardConfig

    rc = RewardConfig(k_rate=2.0)
    env = env_factory(sense_hz=100.0, reward=rc)
    env.reset(seed=0)
    assert env.step(np.zeros(11))[4]["reward_terms"]["rate"] == 0.0  # a = 0 holds q_nominal
    assert np.all(env.q_nominal + 0.1 <= env.upper)  # no joint limit clips the jump below
    # every target moves 0.5 rad x 0.2 = 0.1 rad: dq^2 = 11 x 0.01 = 0.11 rad^2, rate = -2 x 0.11 = -0.22
    assert env.step(np.full(11, 0.2))[4]["reward_terms"]["rate"] == pytest.approx(-0.22, rel=1e-9)
    with pytest.raises(ValueError, match=r"k_rate=-1.0 is out of range: allowed >= 0"):
        env_factory(reward=RewardConfig(k_rate=-1.0))


def test_rise_term_charges_a_rising_com_only(env_factory):
    from vpush_lib.envs.rewards import RewardConfig

    rc = RewardConfig(k_rise=4.0)
    env = env_factory(sense_hz=100.0, reward=rc)
    env.reset(seed=0)
    m = env.measure()
    m["com_vel"] = np.array([0.3, 0.0, 0.5])  # rising at 0.5 m/s
    assert env.reward(m, 0.0)[1]["rise"] == pytest.approx(-rc.k_rise * 0.25)
    m["com_vel"] = np.array([0.3, 0.0, -0.5])  # lowering costs nothing
    assert env.reward(m, 0.0)[1]["rise"] == 0.0
    falling = env_factory(sense_hz=100.0, reward=rc, drop_height_m=0.55)
    falling.reset(seed=0)
    assert falling.step(np.zeros(11))[4]["reward_terms"]["rise"] == 0.0  # free fall: v_z < 0
    plain = env_factory(sense_hz=100.0)
    plain.reset(seed=0)
    assert "rise" not in plain.step(np.zeros(11))[4]["reward_terms"]  # k_rise = 0 leaves it out
    with pytest.raises(ValueError, match=r"k_rise=-1.0 is out of range: allowed >= 0"):
        env_factory(reward=RewardConfig(k_rise=-1.0))


def test_max_flight_ends_a_hop_but_not_a_drop(env_factory):
    import pybullet as p

    dropped = env_factory(sense_hz=100.0, drop_height_m=0.55, max_flight_s=0.0)
    dropped.reset(seed=0)
    info = dropped.step(np.zeros(11))[4]
    assert not info["contact"].any() and not info["hopped"] and info["flight_s"] == 0.0  # never touched down
    env = env_factory(sense_hz=100.0, max_flight_s=0.0)
    env.reset(seed=0)
    _, _, terminated, _, info = env.step(np.zeros(11))
    assert not terminated and not info["hopped"]
    p.resetBaseVelocity(env.robot, [0.0, 0.0, 2.0], [0.0, 0.0, 0.0], physicsClientId=env.client)  # thrown up
    _, _, terminated, _, info = env.step(np.zeros(11))
    assert terminated and info["hopped"] and not info["fell"] and info["flight_s"] > 0.0
    with pytest.raises(ValueError, match=r"max_flight_s=-0.1 is out of range: allowed None or \[0, episode_s\] s"):
        env_factory(max_flight_s=-0.1)


def test_action_filter_moves_the_target_a_fraction_of_the_way(env_factory):
    import math

    env = env_factory(sense_hz=100.0, action_filter_hz=5.0)
    env.reset(seed=0)
    env.step(np.full(11, 0.2))
    q_cmd = env.q_nominal + 0.1  # 0.5 rad per unit x 0.2, inside every joint limit
    assert np.all(q_cmd <= env.upper)
    beta = 1.0 - math.exp(-2.0 * math.pi * 5.0 / 25.0)  # EnvConfig.action_filter_hz: 0.715 at 5 Hz, 25 Hz
    assert np.allclose(env.q_target, env.q_nominal + beta * (q_cmd - env.q_nominal))
    env.step(np.full(11, 0.2))  # the second step closes the same fraction of what is left
    assert np.allclose(q_cmd - env.q_target, (1.0 - beta) ** 2 * (q_cmd - env.q_nominal))
    with pytest.raises(ValueError, match=r"action_filter_hz=20.0 is out of range: allowed None or \(0, policy_hz/2\] Hz"):
        env_factory(action_filter_hz=20.0)


def test_dcm_term_drops_when_a_push_throws_the_capture_point_out(env_factory):
    from vpush_lib.envs.rewards import RewardConfig

    rc = RewardConfig(w_dcm=0.3)
    env = env_factory(sense_hz=100.0, reward=rc, pushes=[Push(80.0, 0.0, "pelvis", 0.1)])
    env.reset(seed=0)
    _, _, _, _, info = env.step(np.zeros(11))
    at_rest = info["reward_terms"]["dcm"]
    assert at_rest == pytest.approx(rc.w_dcm, rel=0.05)  # capture point over the feet
    for _ in range(4):  # through the end of the push at 0.2 s
        _, _, _, _, info = env.step(np.zeros(11))
    xi = info["com"][0] + info["com_vel"][0] / env.nominal.omega
    mid = 0.5 * (info["left_foot"][0] + info["right_foot"][0])
    assert xi - mid > 0.1  # the push moved the capture point ahead of the feet
    assert info["reward_terms"]["dcm"] < 0.8 * at_rest
    plain = env_factory(sense_hz=100.0)
    plain.reset(seed=0)
    assert "dcm" not in plain.step(np.zeros(11))[4]["reward_terms"]  # w_dcm = 0 leaves it out


def test_snapshot_continues_on_a_fresh_environment(env_factory):
    """get_state / set_state (resume): a snapshot taken mid-episode, after a reset and a push, and
    restored onto a fresh environment (reset with another seed) continues as it does on its own env."""
    kw = dict(sense_hz=100.0, ground_truth=False, episode_s=1.0, pushes=RandomPushSchedule(max_impulse_ns=60.0))
    acts = np.random.default_rng(1).uniform(-0.3, 0.3, (60, 11))
    a = env_factory(**kw)
    a.reset(seed=3)
    for x in acts[:32]:  # one reset at 25 steps: the snapshot is 7 steps into the second episode
        if any(a.step(x)[2:4]):
            a.reset()
    snap = a.get_state()
    a.set_state(snap)
    ref = [a.step(x) for x in acts[32:]]
    b = env_factory(**kw)
    b.reset(seed=99)
    b.set_state(snap)
    out = [b.step(x) for x in acts[32:]]
    for (o1, r1, *_), (o2, r2, *_) in zip(ref, out):
        assert np.array_equal(o1, o2) and r1 == r2
    assert b.np_random.bit_generator.state == a.np_random.bit_generator.state


@pytest.mark.parametrize("deg, axis, sign", [(0.0, 0, 1), (90.0, 1, 1), (180.0, 0, -1), (270.0, 1, -1)])
def test_push_direction_moves_the_com_that_way(env_factory, deg, axis, sign):
    """Force directions (pushes.py): 0 deg = +x, 90 = +y, 180 = -x, 270 = -y. A 40 N s pelvis push
    over 0.04-0.14 s gives the 136 kg robot 0.29 m/s; at 0.16 s the CoM velocity points that way."""
    env = env_factory(sense_hz=100.0, pushes=[Push(40.0, deg, "pelvis", time_s=0.04)])
    _, info0 = env.reset(seed=0)
    for _ in range(4):
        _, _, _, _, info = env.step(np.zeros(11))
    v = info["com_vel"][:2]
    assert sign * v[axis] > 0.15 and abs(v[1 - axis]) < 0.3 * abs(v[axis])
    assert sign * (info["com"][axis] - info0["com"][axis]) > 0.0


def test_left_sole_is_at_plus_y(env_factory):
    """The robot faces +x: its left sole is at +y, the right one at -y, symmetric about the pelvis."""
    env = env_factory(sense_hz=100.0)
    _, info = env.reset(seed=0)
    assert info["left_foot"][1] > 0.05 and info["right_foot"][1] < -0.05
    assert info["left_foot"][1] - info["pelvis"][1] == pytest.approx(info["pelvis"][1] - info["right_foot"][1], abs=1e-6)


def _refresh_link_states(env):
    """Reset each joint to its own state: the robot is unchanged, PyBullet's cached link states are
    recomputed by forward kinematics from the current base pose."""
    import pybullet as p

    for j, st in zip(env.joint_ids, p.getJointStates(env.robot, env.joint_ids, physicsClientId=env.client)):
        p.resetJointState(env.robot, j, st[0], st[1], physicsClientId=env.client)


def test_sensed_links_are_current_after_a_step(env_factory):
    """After a step, the link CoMs that _sense reads are those of the current state: PyBullet's
    cached link states are one physics step (2 ms) older than the base pose, so _sense asks for
    forward kinematics (the lag was v dt, 7e-4 m here, before the fix)."""
    import pybullet as p

    env = env_factory(sense_hz=100.0, pushes=[Push(60.0, 30.0, "pelvis", time_s=0.04)])
    env.reset(seed=0)
    for _ in range(4):  # 0.3 m/s after the push
        env.step(np.zeros(11))
    sensed = env.readings.links  # the link states of the last sensing
    current = p.getLinkStates(env.robot, env.sim.all_links, computeForwardKinematics=1, physicsClientId=env.client)
    lag = max(np.abs(np.subtract(a[0], b[0])).max() for a, b in zip(sensed, current))
    assert lag < 1e-12, lag


def test_local_frame_is_unchanged_by_a_yaw_of_the_whole_robot(env_factory):
    """Rotate the whole moving robot about the world z axis through the pelvis (base pose and both
    base velocities; joints unchanged) and sense again: every local-frame entry of the observation is
    the same, while the world-frame CoM moves. Contact forces are the last step's readings (no step)."""
    import pybullet as p

    env = env_factory(sense_hz=100.0, filter_hz=None, pushes=[Push(60.0, 30.0, "pelvis", time_s=0.04)])
    env.reset(seed=0)
    for _ in range(4):  # pushed: the robot moves, so velocities are not zero
        env.step(np.zeros(11))
    c, rob = env.client, env.robot
    _refresh_link_states(env)  # see test_sensed_links_are_current_after_a_step
    before = env.sense().copy()
    com_before = env.measure()["com"]
    pelvis = env.measure()["pelvis_pos"]
    yaw = 1.1  # rad
    Rz = np.array([[np.cos(yaw), -np.sin(yaw), 0.0], [np.sin(yaw), np.cos(yaw), 0.0], [0.0, 0.0, 1.0]])
    bpos, born = p.getBasePositionAndOrientation(rob, physicsClientId=c)
    bvel, bomg = p.getBaseVelocity(rob, physicsClientId=c)
    qz = p.getQuaternionFromEuler([0.0, 0.0, yaw])
    new_pos = pelvis + Rz @ (np.asarray(bpos) - pelvis)
    new_orn = p.multiplyTransforms([0, 0, 0], qz, [0, 0, 0], born)[1]
    p.resetBasePositionAndOrientation(rob, new_pos.tolist(), new_orn, physicsClientId=c)
    p.resetBaseVelocity(rob, (Rz @ bvel).tolist(), (Rz @ bomg).tolist(), physicsClientId=c)
    _refresh_link_states(env)
    after = env.sense().copy()
    com_after = env.measure()["com"]
    assert np.linalg.norm(com_after[:2] - com_before[:2]) > 0.01  # the world view moved
    np.testing.assert_allclose(com_after - pelvis, Rz @ (com_before - pelvis), rtol=0, atol=1e-7)
    sl = obs_slices()
    for name in ("joint_pos", "joint_vel", "pelvis_lin_vel", "pelvis_ang_vel", "pelvis_roll_pitch", "com_vel",
                 "com_pos", "contact_force", "torso_pos", "left_foot_pos", "right_foot_pos"):
        # 1e-7: the base state written back by resetBasePositionAndOrientation / resetBaseVelocity comes
        # back to about single precision (7e-9 m/s on 0.26 m/s measured); a frame error would be ~0.1
        np.testing.assert_allclose(after[sl[name]], before[sl[name]], rtol=0, atol=1e-7, err_msg=name)


def test_env_reproduces_the_recorded_trace(valkyrie_dir, monkeypatch):
    """The environment's trajectories are unchanged by its speed-ups: 250 policy steps of random
    actions with a push and resets (tests/data/make_env_trace.py, recorded before issue 22's
    optimisations), at sense_hz 100 and 500, reproduce observations, rewards and the info ground
    truth to 1e-9; where it is built, the compiled PD loop ran all but the pushed steps."""
    from pathlib import Path

    from tests.data.make_env_trace import CASES, INFO_KEYS, run
    from vpush_lib.sim import world

    calls = []
    compiled = world.compiled_available()
    if compiled:
        run_pd_compiled = world.ValkyrieSim.run_pd_compiled
        monkeypatch.setattr(world.ValkyrieSim, "run_pd_compiled",
                            lambda self, *a: calls.append(1) or run_pd_compiled(self, *a))

    ref = np.load(Path(__file__).resolve().parents[1] / "data" / "env_trace.npz")
    for name in CASES:
        got = run(name)
        for key in ("obs0", "obs", "reward", "done") + INFO_KEYS:
            k = f"{name}_{key}"
            np.testing.assert_allclose(got[k], ref[k], rtol=0, atol=1e-9, err_msg=k)
    if compiled:  # 2 x 250 policy steps, of which a few push steps per episode run interpreted
        assert 400 < len(calls) < 500


def test_stance_term_by_hand(env_factory):
    """w_stance exp(-alpha_stance |d - d0|^2), d the right sole less the left in the pelvis' heading
    frame: the start's stance scores w_stance, the same stance turned 90 deg with the pelvis too, and a
    stance 0.1 m wider w_stance e^-0.5 (alpha 50); the CoM-speed gate frees a fast robot."""
    from vpush_lib.envs.rewards import RewardConfig

    env = env_factory(sense_hz=100.0, reward=RewardConfig(w_stance=0.2))
    env.reset(seed=0)
    from vpush_lib.envs.rewards import stance_kept

    dx0, dy0 = env.nominal.stance0
    assert dx0 == pytest.approx(0.0, abs=1e-3) and -0.3 < dy0 < -0.25  # feet side by side, ~0.28 m apart

    def kept(dx, dy, yaw=0.0, v_xy2=0.0, gate=None):
        return stance_kept(dx, dy, yaw, v_xy2, (dx0, dy0), 50.0, gate)

    assert kept(dx0, dy0) == pytest.approx(1.0)
    assert kept(dx0, dy0 - 0.1) == pytest.approx(np.exp(-50 * 0.01))
    assert kept(-dy0, dx0, yaw=np.pi / 2) == pytest.approx(1.0)  # the start's stance, turned with the pelvis
    assert kept(dx0, dy0, yaw=np.pi / 2) < 1e-3  # the world-frame start stance is now 0.39 m off
    assert kept(dx0, dy0 - 0.1, v_xy2=1.0, gate=0.3) == pytest.approx(1.0, abs=1e-4)  # 1 m/s: free
    env.reset(seed=0)
    terms = env.step(np.zeros(11))[4]["reward_terms"]
    assert 0.0 < terms["stance"] <= 0.2
    plain = env_factory(sense_hz=100.0)
    plain.reset(seed=0)
    assert "stance" not in plain.step(np.zeros(11))[4]["reward_terms"]  # w_stance = 0 leaves it out
    with pytest.raises(ValueError, match=r"w_stance=-1.0 is out of range: allowed >= 0"):
        env_factory(reward=RewardConfig(w_stance=-1.0))


def test_noise_range_is_drawn_per_episode(env_factory):
    """obs_noise_max: each reset draws the episode's noise std from U(obs_noise_std, obs_noise_max);
    without it the std is obs_noise_std and reset draws nothing more (the streams stay as they were)."""
    ranged = env_factory(sense_hz=100.0, obs_noise_std=0.02, obs_noise_max=0.2)
    stds = []
    for s in range(6):
        ranged.reset(seed=s)
        stds.append(ranged.noise_std)
    assert all(0.02 <= v <= 0.2 for v in stds) and len(set(stds)) == 6
    fixed = env_factory(sense_hz=100.0, obs_noise_std=0.02)
    fixed.reset(seed=3)
    assert fixed.noise_std == 0.02
    state_before = fixed.np_random.bit_generator.state
    fixed.reset()
    assert fixed.np_random.bit_generator.state == state_before  # no draw for the noise when it is fixed
    with pytest.raises(ValueError, match=r"obs_noise_max=0.01 is out of range: allowed None or >= obs_noise_std"):
        env_factory(obs_noise_std=0.02, obs_noise_max=0.01)
