"""The lab preset (vpush_lib.envs.lab) against ``shared/paper/lab_protocol.md``, group by group:
simulation and control, action, observation, reward, episodes, TRPO."""

import math
import re
from pathlib import Path

import numpy as np
import pybullet as p
import pytest

from vpush_lib.envs import lab
from vpush_lib.envs.lab import (
    LAB_GAINS,
    LAB_JOINT_BOUNDS,
    LAB_REWARD,
    LAB_TORQUE_LIMITS,
    LAB_VELOCITY_LIMITS,
    LabConfig,
    LabPushEnv,
    LabRewardConfig,
    ScalarKalman,
    cubic_targets,
    lab_reward,
)
from vpush_lib.errors import ParameterError
from vpush_lib.sim.pushes import Push

PROTOCOL = Path(__file__).resolve().parents[3] / "shared" / "paper" / "lab_protocol.md"


@pytest.fixture(scope="module")
def protocol() -> str:
    if not PROTOCOL.is_file():
        pytest.fail(f"{PROTOCOL} is missing: the lab preset is tested against it (CI lays shared/ beside the clone)")
    return PROTOCOL.read_text()


@pytest.fixture(scope="module")
def env(valkyrie_dir):
    e = LabPushEnv(LabConfig(pushes=[], ground_truth=False))
    yield e
    e.close()


def _table(text: str, header: str) -> list[list[str]]:
    """The rows of the markdown table whose header row starts with ``header``."""
    lines = [ln.strip() for ln in text.splitlines()]
    start = next(i for i, ln in enumerate(lines) if ln.startswith(header))
    rows = []
    for ln in lines[start + 2:]:
        if not ln.startswith("|"):
            break
        rows.append([c.strip() for c in ln.strip("|").split("|")])
    return rows


# ---------------------------------------------------------------- simulation and control
def test_the_gains_are_the_protocols_training_gains(protocol):
    rows = {r[0]: (float(r[1]), float(r[2])) for r in _table(protocol, "| joint | Kp | Kd |")}
    index = {"torso pitch": [0], "hip roll": [1, 6], "hip pitch": [2, 7], "knee": [3, 8], "ankle pitch": [4, 9],
             "ankle roll": [5, 10]}
    assert set(rows) == set(index)
    for joint, (kp, kd) in rows.items():
        for j in index[joint]:
            assert (LAB_GAINS[0][j], LAB_GAINS[1][j]) == (kp, kd), joint
    cfg = LabConfig()
    assert np.array_equal(cfg.kp, LAB_GAINS[0]) and np.array_equal(cfg.kd, LAB_GAINS[1])


def test_the_rates_limits_and_filters_are_the_protocols(protocol):
    cfg = LabConfig()
    assert "Physics runs at 1000 Hz and the PD at 500 Hz" in protocol and "20 PD ticks per action" in protocol
    assert (cfg.sim_hz, cfg.pd_hz, cfg.policy_hz, cfg.hold, cfg.ticks) == (1000.0, 500.0, 25.0, 2, 20)
    m = re.search(r"hip and knee (\d+) N m, ankle (\d+), torso pitch/roll (\d+)", protocol)
    hip_knee, ankle, torso = map(float, m.groups())
    assert list(LAB_TORQUE_LIMITS) == [torso] + [hip_knee] * 3 + [ankle] * 2 + [hip_knee] * 3 + [ankle] * 2
    m = re.search(r"hip pitch and knee ([\d.]+) rad/s, hip roll (\d+), ankle (\d+), torso (\d+)", protocol)
    hp_knee, hip_roll, ankle_v, torso_v = map(float, m.groups())
    assert list(LAB_VELOCITY_LIMITS) == [torso_v] + [hip_roll, hp_knee, hp_knee, ankle_v, ankle_v] * 2
    m = re.search(r"position Q ([\d.e-]*\d), R ([\d.e-]*\d); velocity Q ([\d.e-]*\d), R ([\d.e-]*\d)", protocol)
    k = cfg.kalman
    assert (k.q_process, k.q_measure, k.qd_process, k.qd_measure) == tuple(map(float, m.groups()))
    assert cfg.torque_mode == "velocity_motor" and cfg.solver_iterations == 50 and cfg.friction == 1.0


def test_the_kalman_filter_is_the_scalar_recursion_of_a_hand_loop(rng):
    z = rng.normal(0.3, 0.05, size=(200, 3))
    kf = ScalarKalman(1e-6, 1e-4, 3)
    kf.reset(z[0])
    x, P = z[0].copy(), np.full(3, 1e-4)
    for zk in z[1:]:
        out = kf(zk)
        for i in range(3):  # the textbook scalar filter, one channel at a time
            P[i] = P[i] + 1e-6
            K = P[i] / (P[i] + 1e-4)
            x[i] = x[i] + K * (zk[i] - x[i])
            P[i] = (1 - K) * P[i]
        np.testing.assert_allclose(out, x, rtol=0, atol=1e-15)
    # the variance settles on the Riccati fixed point P = (P + Q) R / (P + Q + R)
    Q, R = 1e-6, 1e-4
    P_inf = (-Q + math.sqrt(Q * Q + 4 * Q * R)) / 2
    np.testing.assert_allclose(kf.P, P_inf, rtol=1e-6)


def test_the_pd_torque_is_clipped_to_the_lab_limits(env):
    q = env.q_nominal
    tau = env.pd_torque(q + 0.001, q, np.zeros(11))
    np.testing.assert_allclose(tau, LAB_GAINS[0] * 0.001)
    tau = env.pd_torque(q, q, np.full(11, 0.01))
    np.testing.assert_allclose(tau, -LAB_GAINS[1] * 0.01)
    np.testing.assert_array_equal(env.pd_torque(q + 10.0, q, np.zeros(11)), LAB_TORQUE_LIMITS)
    np.testing.assert_array_equal(env.pd_torque(q - 10.0, q, np.zeros(11)), -LAB_TORQUE_LIMITS)


def test_the_velocity_motor_applies_the_pd_torque(valkyrie_dir):
    """The motor's target is sign(tau) v_max and its force |tau|: away from v_max, the joint gets tau."""
    e = LabPushEnv(LabConfig(pushes=[], ground_truth=False))
    try:
        e.reset(seed=0)
        tau = np.array([40.0, -30.0, 20.0, -60.0, 15.0, -5.0, 30.0, -20.0, 60.0, -15.0, 5.0])
        e.apply_torque(tau)
        e.sim.step()
        applied = np.array([s[3] for s in e.sim.joint_states()])
        np.testing.assert_allclose(applied, tau, rtol=1e-9, atol=1e-9)
    finally:
        e.close()


def test_the_torque_path_is_the_motor_or_raw_torque_as_configured(valkyrie_dir, monkeypatch):
    calls = []
    real = p.setJointMotorControlArray
    monkeypatch.setattr(lab.p, "setJointMotorControlArray", lambda *a, **kw: (calls.append((a, kw)), real(*a, **kw))[1])
    e = LabPushEnv(LabConfig(pushes=[], ground_truth=False, settle_s=0.0))
    e.sim.compiled = False  # the Python ticks; the compiled ones give the same doubles (test below)
    try:
        e.reset(seed=0)
        calls.clear()
        steps = []
        real_step = e.sim.step
        monkeypatch.setattr(e.sim, "step", lambda: (steps.append(1), real_step())[1])
        e.step(e.hold_action)
        assert len(calls) == 20 and len(steps) == 40  # one motor command per PD tick, held for 2 physics steps
        (_, _, mode), kw = calls[0]
        assert mode == p.VELOCITY_CONTROL
        np.testing.assert_allclose(np.abs(kw["targetVelocities"]), np.where(np.array(kw["forces"]) > 0,
                                                                              LAB_VELOCITY_LIMITS, 0.0))
    finally:
        e.close()
    with pytest.raises(ParameterError, match="torque_mode"):
        LabConfig(torque_mode="position").validate()


# ---------------------------------------------------------------- action
def test_actions_rescale_onto_the_protocols_joint_bounds(env, protocol):
    lo, hi = LAB_JOINT_BOUNDS
    np.testing.assert_allclose(env.targets(-np.ones(11)), lo)
    np.testing.assert_allclose(env.targets(np.ones(11)), hi)
    np.testing.assert_allclose(env.targets(np.zeros(11)), (lo + hi) / 2)
    np.testing.assert_allclose(env.targets(5 * np.ones(11)), hi)  # clipped to [-1, 1] first
    for name, j in (("torso pitch", 0), ("hip pitch", 2), ("knee", 3), ("ankle pitch", 4), ("ankle roll", 5)):
        m = re.search(rf"{name} \[([-\d.]+), ([-\d.]+)\]", protocol)
        assert (lo[j], hi[j]) == tuple(map(float, m.groups())), name
    m = re.search(r"hip roll \[([-\d.]+), ([-\d.]+)\] right, mirrored left", protocol)
    r_lo, r_hi = map(float, m.groups())
    assert (lo[6], hi[6]) == (r_lo, r_hi) and (lo[1], hi[1]) == (-r_hi, -r_lo)
    np.testing.assert_allclose(env.targets(env.hold_action), env.q_nominal, atol=1e-12)


def test_the_cubic_starts_and_ends_at_rest():
    q0, q1 = np.linspace(-0.5, 0.5, 11), np.linspace(0.3, -0.2, 11)
    refs = cubic_targets(q0, q1, 20)
    assert refs.shape == (20, 11)
    np.testing.assert_allclose(refs[-1], q1, atol=1e-15)
    np.testing.assert_allclose(refs[9], 0.5 * (q0 + q1), atol=1e-15)  # s = 1/2
    fine = cubic_targets(q0, q1, 10_000)
    v = np.diff(np.vstack([q0, fine]), axis=0) * 10_000  # d q / d s
    peak = 1.5 * np.abs(q1 - q0)  # the cubic's largest slope
    assert np.all(np.abs(v[0]) < 1e-3 * peak) and np.all(np.abs(v[-1]) < 1e-3 * peak)
    np.testing.assert_allclose(np.abs(v).max(axis=0), peak, rtol=1e-3)


def test_a_step_tracks_the_cubic_from_the_last_target(valkyrie_dir, monkeypatch):
    e = LabPushEnv(LabConfig(pushes=[], ground_truth=False, settle_s=0.0))
    e.sim.compiled = False  # the Python ticks; the compiled ones give the same doubles (test below)
    try:
        e.reset(seed=0)
        seen = []
        real = e.pd_torque
        monkeypatch.setattr(e, "pd_torque", lambda ref, q, qd: (seen.append(ref.copy()), real(ref, q, qd))[1])
        a = e.hold_action + 0.05
        e.step(a)
        np.testing.assert_allclose(np.array(seen), cubic_targets(e.q_nominal, e.targets(a), 20), atol=1e-15)
    finally:
        e.close()


# ---------------------------------------------------------------- observation
def test_the_observation_filter_is_the_protocols_butterworth(env, protocol):
    m = re.search(r"y = ([\d.]+) \(x_k \+ x_\{k-1\}\) \+ ([\d.]+) y_\{k-1\}", protocol)
    b, a = map(float, m.groups())
    assert env.filter.b0 == pytest.approx(b, abs=5e-5) and env.filter.b1 == pytest.approx(b, abs=5e-5)
    assert -env.filter.a1 == pytest.approx(a, abs=5e-5)


def test_the_observation_is_scaled_as_the_lab_scales_it(env):
    from vpush_lib.envs.observation import obs_slices

    sl = obs_slices()
    obs, _ = env.reset(seed=0)
    assert obs.shape == (47,) and np.all(np.abs(obs) < 5)  # no running normaliser: the channels are O(1)
    m = env.measure()
    np.testing.assert_allclose(obs[sl["contact_force"]], m["normal_force"] / 800.0, rtol=1e-5, atol=1e-6)
    np.testing.assert_allclose(env.obs_scale[sl["joint_vel"]], 1.0 / LAB_VELOCITY_LIMITS)


# ---------------------------------------------------------------- reward
def _quat(roll: float, pitch: float) -> tuple:
    return p.getQuaternionFromEuler([roll, pitch, 0.0])


def test_the_reward_by_hand_away_from_the_nominal_pose(protocol):
    rows = {r[0]: (float(r[2]), float(r[3].split()[0])) for r in _table(protocol, "| term | target | alpha | weight |")}
    assert rows["CoM xy position"] == LAB_REWARD["com_xy"] and rows["CoM z position"] == LAB_REWARD["com_z"]
    assert rows["CoM xy velocity"] == LAB_REWARD["com_vel_xy"] and rows["CoM z velocity"] == LAB_REWARD["com_vel_z"]
    assert rows["torso pitch, torso roll"] == LAB_REWARD["torso_pitch"] == LAB_REWARD["torso_roll"]
    assert rows["pelvis pitch, pelvis roll"] == LAB_REWARD["pelvis_pitch"] == LAB_REWARD["pelvis_roll"]
    assert rows["each foot's vertical force"] == LAB_REWARD["force_left"] == LAB_REWARD["force_right"]
    assert sum(w for _, w in LAB_REWARD.values()) == 14
    soles = np.array([[0.10, 0.15, 0.03], [-0.05, -0.13, 0.03]])  # on a 3 cm platform
    com, vel = np.array([0.08, 0.04, 1.00]), np.array([0.3, -0.2, 0.05])
    torso, pelvis = _quat(0.05, -0.1), _quat(-0.02, 0.08)
    h, mg = 1.05, 1333.0
    # by hand: both feet touch, the centre is the soles' midpoint (0.025, 0.01, 0.03)
    ex, ey = 0.08 - 0.025, 0.04 - 0.01
    w = math.sqrt(9.81 / h)
    terms = [2 * math.exp(-19.51 * (ex ** 2 + ey ** 2)),
             3 * math.exp(-113.84 * ((1.00 - 0.03) - 1.02 * h) ** 2),
             2 * math.exp(-0.57 * ((0.3 + ex * w) ** 2 + (-0.2 + ey * w) ** 2)),
             1 * math.exp(-3.69 * 0.05 ** 2),
             math.exp(-4.68 * torso[1] ** 2), math.exp(-4.68 * torso[0] ** 2),
             math.exp(-4.68 * pelvis[1] ** 2), math.exp(-4.68 * pelvis[0] ** 2),
             math.exp(-2e-5 * (900 - mg / 2) ** 2), math.exp(-2e-5 * (400 - mg / 2) ** 2)]
    r, parts = lab_reward(com, vel, soles, [900.0, 400.0], torso, pelvis, h, mg, LabRewardConfig())
    assert r == pytest.approx(10 * sum(terms) / 14, rel=1e-12)
    assert 0 < r < 9 and set(parts) == set(LAB_REWARD)
    # one foot: the errors are measured from that sole; none: the midpoint, and -1
    r1, _ = lab_reward(com, vel, soles, [0.0, 1300.0], torso, pelvis, h, mg, LabRewardConfig())
    ex1, ey1 = 0.08 + 0.05, 0.04 + 0.13
    assert _["com_xy"] == pytest.approx(math.exp(-19.51 * (ex1 ** 2 + ey1 ** 2)), rel=1e-12)
    r0, parts0 = lab_reward(com, vel, soles, [0.0, 0.0], torso, pelvis, h, mg, LabRewardConfig())
    assert r0 == pytest.approx(10 * sum(LAB_REWARD[k][1] * v for k, v in parts0.items()) / 14 - 1.0, rel=1e-12)
    assert r1 != r


def test_the_reward_of_a_step_is_the_mean_of_its_20_ticks(valkyrie_dir, monkeypatch):
    ticks = iter(range(10_000))
    monkeypatch.setattr(lab, "lab_reward", lambda *a, **k: (float(next(ticks)), {n: 0.0 for n in LAB_REWARD}))
    e = LabPushEnv(LabConfig(pushes=[], ground_truth=False, settle_s=0.0))
    try:
        e.reset(seed=0)
        _, r, *_ = e.step(e.hold_action)
        assert r == pytest.approx(np.mean(np.arange(20)))
        _, r, *_ = e.step(e.hold_action)
        assert r == pytest.approx(np.mean(np.arange(20, 40)))
    finally:
        e.close()


def test_the_pd_hold_earns_nearly_the_reward_ceiling_standing(env):
    env.reset(seed=0)
    rs = [env.step(env.hold_action)[1] for _ in range(5)]
    assert all(9.0 < r <= 10.0 for r in rs)


# ---------------------------------------------------------------- episodes
def test_episodes_push_the_pelvis_three_times_at_the_protocols_times(env):
    env_cfg = LabConfig()
    assert (env_cfg.episode_s, env_cfg.settle_s, env_cfg.push_times_s, env_cfg.push_duration_s) == (16.0, 1.0, (1.0, 6.0, 11.0), 0.04)
    assert env_cfg.fall_height_m == 0.3 and env_cfg.push_force_std_n == 300.0
    rng = np.random.default_rng(1)
    draws = [env.sample_pushes(rng) for _ in range(2000)]
    assert all(len(d) == 3 and [pu.time_s for pu in d] == [1.0, 6.0, 11.0] for d in draws)
    assert all(pu.link == "pelvis" and pu.duration_s == 0.04 for d in draws for pu in d)
    forces = np.array([pu.impulse_ns / 0.04 for d in draws for pu in d])
    # |N(0, 300)|: mean 300 sqrt(2/pi) = 239 N, i.e. about 10 N s over 40 ms
    assert forces.mean() == pytest.approx(300 * math.sqrt(2 / math.pi), rel=0.05)
    dirs = np.array([pu.direction_deg for d in draws for pu in d])
    assert np.histogram(dirs, bins=4, range=(0, 360))[0].min() > 1200  # uniform horizontal direction


def test_an_episode_lasts_400_actions(valkyrie_dir):
    e = LabPushEnv(LabConfig(pushes=[], ground_truth=False, episode_s=0.4, settle_s=0.0, push_times_s=()))
    try:
        e.reset(seed=0)
        out = [e.step(e.hold_action)[3] for _ in range(10)]
        assert out == [False] * 9 + [True]
    finally:
        e.close()


def test_the_pd_hold_stands_unpushed_and_holds_the_lab_test_pushes(valkyrie_dir):
    """``lab_protocol.md``'s probe: with the Kalman filters, the lab's PD hold stands 10 s with the
    soles still, and holds the pelvis pushes it held there: 60 N s forward, 40 backward, 80 left and
    80 right (``bench/results/lab_hold.json``: the same with raw torque; 70 / 50 / 90 / 90 fall).
    Without the filters the same hold falls under 60 N s forward (here it falls unpushed too)."""
    e = LabPushEnv(LabConfig(pushes=[], ground_truth=False))
    try:
        _, info = e.reset(seed=0)
        soles0 = np.r_[info["left_foot"], info["right_foot"]]
        for _ in range(250):
            _, _, term, _, info = e.step(e.hold_action)
            assert not term
        assert np.abs(np.r_[info["left_foot"], info["right_foot"]] - soles0).max() < 0.01

        def holds(impulse_ns, direction_deg):
            e.reset(seed=0, options={"pushes": [Push(impulse_ns, direction_deg, "pelvis", 1.0, 0.04)]})
            return not any(e.step(e.hold_action)[2] for _ in range(100))  # 3 s after the push

        assert holds(60.0, 0.0) and holds(40.0, 180.0) and holds(80.0, 90.0) and holds(80.0, 270.0)
        assert not holds(70.0, 0.0) and not holds(50.0, 180.0)
    finally:
        e.close()
    raw = LabPushEnv(LabConfig(pushes=[], ground_truth=False, kalman=lab.KalmanConfig(enabled=False)))
    try:
        raw.reset(seed=0, options={"pushes": [Push(60.0, 0.0, "pelvis", 1.0, 0.04)]})
        assert any(raw.step(raw.hold_action)[2] for _ in range(75))
    finally:
        raw.close()


def test_a_snapshot_continues_the_episode_exactly(valkyrie_dir):
    a = LabPushEnv(LabConfig(ground_truth=False, settle_s=0.2))
    b = LabPushEnv(LabConfig(ground_truth=False, settle_s=0.2))
    try:
        a.reset(seed=3)
        acts = np.random.default_rng(0).uniform(-0.1, 0.1, (12, 11)) + a.hold_action
        for x in acts[:4]:
            a.step(x)
        snap = a.get_state()
        a.set_state(snap)
        b.reset(seed=9)
        b.set_state(snap)
        for x in acts[4:]:
            oa, ra, *_ = a.step(x)
            ob, rb, *_ = b.step(x)
            np.testing.assert_array_equal(oa, ob)
            assert ra == rb
    finally:
        a.close()
        b.close()


def test_bad_lab_parameters_name_the_parameter_and_range():
    with pytest.raises(ParameterError, match=r"LabConfig.pd_hz=.*divisor of sim_hz"):
        LabConfig(pd_hz=300.0).validate()
    with pytest.raises(ParameterError, match=r"LabConfig.push_force_std_n"):
        LabConfig(push_force_std_n=-1.0).validate()
    with pytest.raises(ParameterError, match="KalmanConfig.q_measure"):
        cfg = LabConfig()
        cfg.kalman.q_measure = 0.0
        cfg.validate()


# ---------------------------------------------------------------- TRPO
def test_the_lab_trpo_settings_are_the_protocols(protocol):
    from vpush_lib.learning.trpo import lab_train_config

    cfg = lab_train_config(timesteps=1000)
    protocol = " ".join(protocol.split())
    assert "gamma 0.95, GAE lambda 0.95, KL limit 0.003" in protocol and "At least 4096 steps" in protocol
    assert (cfg.gamma, cfg.gae_lambda, cfg.target_kl) == (0.95, 0.95, 0.003) and cfg.n_steps >= 4096
    assert "conjugate gradient with 30 iterations, damping 0.1 and 10 line-search" in protocol
    assert cfg.cg_max_steps == 30
    assert "Actor and critic [100, 50, 25] ReLU. The critic uses Adam 3e-4, batch 128, 40 epochs." in protocol
    assert cfg.net_arch == (100, 50, 25) and (cfg.critic_lr, cfg.batch_size, cfg.n_critic_updates) == (3e-4, 128, 40)
    assert "log-std initialised at log 2 and bounded to [log 0.01, log 2]" in protocol
    assert cfg.log_std_init == math.log(2) and cfg.log_std_bounds == (math.log(0.01), math.log(2))
    assert cfg.preset == "lab" and cfg.env == {} and cfg.pushes == {} and cfg.reward == {}
    with pytest.raises(ParameterError, match="fixed by the lab preset"):
        lab_train_config(gamma=0.99)


def test_the_bounded_policy_keeps_its_std_within_the_bounds():
    import gymnasium as gym
    import torch

    from vpush_lib.learning.bounded_policy import BoundedLogStdPolicy

    pol = BoundedLogStdPolicy(gym.spaces.Box(-1, 1, (47,)), gym.spaces.Box(-1, 1, (11,)), lambda _: 1e-3,
                              log_std_init=math.log(2), log_std_bounds=(math.log(0.01), math.log(2)))
    obs = torch.zeros(1, 47)
    std = pol.get_distribution(obs).distribution.stddev
    torch.testing.assert_close(std, torch.full((1, 11), 2.0))
    with torch.no_grad():
        pol.log_std.fill_(5.0)
    torch.testing.assert_close(pol.get_distribution(obs).distribution.stddev, torch.full((1, 11), 2.0))
    with torch.no_grad():
        pol.log_std.fill_(-9.0)
    torch.testing.assert_close(pol.get_distribution(obs).distribution.stddev, torch.full((1, 11), 0.01))


def test_vpush_train_preset_lab_gives_the_lab_config():
    from vpush_lib.cli import parser, train_config
    from vpush_lib.learning.trpo import lab_train_config

    args = parser().parse_args(["train", "--preset", "lab", "--timesteps", "5000", "--seed", "3"])
    assert train_config(args) == lab_train_config(timesteps=5000, seed=3)


@pytest.mark.parametrize("mode, kalman", [("velocity_motor", True), ("torque", False)])
def test_the_compiled_loop_gives_the_interpreted_loops_doubles(valkyrie_dir, mode, kalman):
    """``sim/pdloop.c`` run_lab against the Python ticks: the same observations, rewards, power and
    Kalman states to the bit, across a push (its step runs in Python) and random actions."""
    runs = []
    for compiled in (True, False):
        e = LabPushEnv(LabConfig(pushes=[Push(40.0, 30.0, "pelvis", 0.2, 0.04)], ground_truth=False,
                                 torque_mode=mode, kalman=lab.KalmanConfig(enabled=kalman)))
        try:
            assert e.sim.compiled, "the compiled PD is not built here (pip install -e . builds vpush_lib/sim/pdloop.c)"
            e.sim.compiled = compiled
            e.reset(seed=0)
            rng = np.random.default_rng(1)
            rec = []
            for _ in range(12):
                o, r, term, _, info = e.step(e.hold_action + rng.normal(0.0, 0.02, 11))
                rec.append((o, r, info["power"], e.get_state()["python"]["_kf_q_state"][0], info["com"]))
                if term:
                    break
            runs.append(rec)
        finally:
            e.close()
    fast, slow = runs
    assert len(fast) == len(slow) == 12
    for (o1, r1, p1, k1, c1), (o2, r2, p2, k2, c2) in zip(fast, slow):
        np.testing.assert_array_equal(o1, o2)
        np.testing.assert_array_equal(k1, k2)
        np.testing.assert_array_equal(c1, c2)
        assert r1 == r2 and p1 == p2


def test_the_offset_action_ablation_holds_the_pose_at_zero(valkyrie_dir):
    """action_mode='offset' (an ablation: the study's action path on the lab's low level and reward):
    a = 0 is the nominal pose, a = 1 is 0.5 rad above it, within the joint bounds."""
    e = LabPushEnv(LabConfig(pushes=[], ground_truth=False, settle_s=0.0, action_mode="offset"))
    try:
        np.testing.assert_array_equal(e.hold_action, np.zeros(11))
        np.testing.assert_allclose(e.targets(np.zeros(11)), e.q_nominal)
        np.testing.assert_allclose(e.targets(np.ones(11)), np.minimum(e.q_nominal + 0.5, LAB_JOINT_BOUNDS[1]))
    finally:
        e.close()
    with pytest.raises(ParameterError, match="action_mode"):
        LabConfig(action_mode="relative").validate()


def test_a_lab_ablation_from_the_command_line():
    from vpush_lib.cli import parser, train_config
    from vpush_lib.learning.trpo import lab_train_config

    args = parser().parse_args(["train", "--preset", "lab", "--lab-env", "action_mode=offset,push_force_std_n=600",
                                "--lab-log-std-init", "-1.5"])
    cfg = train_config(args)
    assert cfg == lab_train_config(env={"action_mode": "offset", "push_force_std_n": 600.0}, log_std_init=-1.5)
    cfg.validate()
    bad = lab_train_config(env={"bogus": 1.0})
    with pytest.raises(ParameterError, match="bogus"):
        bad.validate()


def test_raw_torque_is_applied_at_both_physics_steps_of_a_tick(valkyrie_dir, monkeypatch):
    """PyBullet applies a TORQUE_CONTROL torque for one physics step: torque_mode='torque' sends it
    before each of the 2 steps of a tick (so the lab's PD hold stands either way, lab_protocol.md)."""
    e = LabPushEnv(LabConfig(pushes=[], ground_truth=False, torque_mode="torque"))
    e.sim.compiled = False
    try:
        sent = []
        real = e.sim.apply_torques
        monkeypatch.setattr(e.sim, "apply_torques", lambda tau: (sent.append(list(tau)), real(tau))[1])
        e.reset(seed=0)
        e.step(e.hold_action)
        assert len(sent) == 40 and sent[0] == sent[1]
        e.sim.compiled = True
        e.reset(seed=0)
        assert not any(e.step(e.hold_action)[2] for _ in range(100))  # stands 4 s
    finally:
        e.close()


def test_a_drop_start_lifts_the_settled_robot_at_rest(env):
    """``options={"drop_height_m": h}``: the settled stance h higher, no foot on the ground, at rest;
    it lands on its soles within 0.5 s (the paper's 0.55 m drop test); out of [0, 2] m it is refused."""
    _, info = env.reset(seed=0)
    z0 = info["pelvis"][2]
    _, info = env.reset(seed=0, options={"drop_height_m": 0.55})
    assert env.drop_start and info["pelvis"][2] - z0 == pytest.approx(0.55, abs=1e-4)
    lin, ang = p.getBaseVelocity(env.sim.robot, physicsClientId=env.sim.client)
    assert not info["contact"].any() and max(map(abs, lin + ang)) < 1e-9
    landed = False
    for _ in range(12):  # 0.48 s
        _, _, _, _, info = env.step(env.hold_action)
        landed = landed or bool(info["contact"].all())
    assert landed
    _, info = env.reset(seed=0)
    assert not env.drop_start and info["pelvis"][2] == pytest.approx(z0)
    for bad in (-0.1, 2.5, "high"):
        with pytest.raises(ParameterError, match="drop_height_m"):
            env.reset(seed=0, options={"drop_height_m": bad})


def test_observation_noise_enters_every_row_before_the_filter(valkyrie_dir):
    """``obs_noise_std`` (the evaluation's sweep) changes the filtered observation and nothing of the
    robot's motion under the PD hold (which reads its Kalman estimates, not the observation); 0 is the
    noise-free environment to the bit; out of [0, 10] it is refused."""
    obs = {}
    for std in (0.0, 0.05):
        e = LabPushEnv(LabConfig(pushes=[], obs_noise_std=std))
        try:
            e.reset(seed=0)
            for _ in range(5):
                o, _, _, _, info = e.step(e.hold_action)
            obs[std] = (o, info["pelvis"].copy())
        finally:
            e.close()
    assert not np.allclose(obs[0.0][0], obs[0.05][0]) and np.array_equal(obs[0.0][1], obs[0.05][1])
    with pytest.raises(ParameterError, match="obs_noise_std"):
        LabConfig(obs_noise_std=-1.0).validate()
