"""The engineered controller (step optimiser + MJMPC + QP) balances the simulated Valkyrie."""

import dataclasses

import numpy as np
import pytest

from vpush_lib.control.controller import EngineeredController, swing_path
from vpush_lib.envs.push_env import ValkyriePushEnv
from vpush_lib.sim.pushes import Push


@pytest.fixture(scope="module")
def ctl(valkyrie_dir):
    env = ValkyriePushEnv(sense_hz=100.0, episode_s=60.0)
    yield EngineeredController(env)
    env.close()


def test_state_mapping_matches_pybullet(ctl):
    ctl.env.reset(seed=0)
    s = ctl.read_state()
    com = ctl.wbc.com_of(s)
    ctl.env.sense()
    np.testing.assert_allclose(com, ctl.env.measure()["com"], atol=1e-6)


def test_stands_and_absorbs_an_ankle_size_push(ctl):
    r = ctl.run([Push(40.0, 180.0, "pelvis", 0.3)], 2.5)
    assert r["survived"] and r["steps"] == 0 and r["fallbacks"] == 0
    assert np.abs(r["log"][-1, 1:3] - r["log"][0, 1:3]).max() < 0.03  # back near the start


def test_steps_for_a_push_beyond_the_ankle_strategy(ctl):
    r = ctl.run([Push(75.0, 0.0, "pelvis", 0.3)], 3.0)
    assert r["survived"] and r["steps"] >= 1
    assert np.linalg.norm(r["log"][-1, 4:6]) < 0.15  # the CoM came to rest


def _run_watching_the_qp(ctl, push: Push, duration_s: float, watch) -> dict:
    """``ctl.run([push], duration_s)`` with ``watch(s, ref, out)`` called after each tick's QP."""
    solve = ctl.wbc.solve

    def watched(s, ref):
        out = solve(s, ref)
        watch(s, ref, out)
        return out

    ctl.wbc.solve = watched
    try:
        return ctl.run([push], duration_s)
    finally:
        del ctl.wbc.solve


def _qp_against_the_robot(ctl, push: Push, duration_s: float) -> np.ndarray:
    """Per tick after the push, |the CoM acceleration the simulator gave - the one the QP solved
    for| (m/s^2; x, y, z), the realised one from the next tick's CoM velocity."""
    log = []

    def watch(s, ref, out):
        t = out["terms"]
        log.append((t["com_vel"].copy(), t["J_com"] @ out["qdd"] + t["com_drift"]))

    assert _run_watching_the_qp(ctl, push, duration_s, watch)["survived"]
    v, a_qp = np.array([a for a, _ in log]), np.array([b for _, b in log])
    err = np.abs((v[1:] - v[:-1]) / ctl.env.dt - a_qp[:-1])
    return err[int((push.time_s + push.duration_s + 0.05) / ctl.env.dt):]


def test_the_robot_moves_as_its_qp_says(ctl):
    """A 75 N s push at 45 deg puts the CoP on the sole's corner, and the QP leans on the torso
    pitch and the knees. With the joint limits in the QP (acceleration bounds that keep q + qdot T
    + qdd T^2 / 2 within the URDF's limits, T = limit_horizon) the simulator realises the CoM
    acceleration the QP solved for (measured p95 0.002 / 0.004 / 0.006 m/s^2 in x, y, z); without
    them the QP drove the torso pitch into its stop, PyBullet's limit held it, and the robot did
    not move as solved (p95 0.10 / 0.02 / 0.22 m/s^2): the height rose while the QP lowered it,
    and the MJMPC's replanning from the measured state hid it (issue 19's rung b)."""
    push = Push(75.0, 45.0, "pelvis", 0.3)
    with_limits = np.percentile(_qp_against_the_robot(ctl, push, 1.8), 95, axis=0)
    assert np.all(with_limits < 0.03), with_limits
    p = ctl.wbc.p
    horizon, p.limit_horizon = p.limit_horizon, 0.0
    ctl.wbc.rebuild()
    try:
        without = np.percentile(_qp_against_the_robot(ctl, push, 1.8), 95, axis=0)
    finally:
        p.limit_horizon = horizon
        ctl.wbc.rebuild()
    assert without[2] > 5 * with_limits[2] and without[2] > 0.05, without


def _largest_swing_tilt_deg(ctl, push: Push, duration_s: float) -> float:
    """The largest tilt (deg) of the swinging sole from flat, over a run with ``push``."""
    tilts = []

    def watch(s, ref, out):
        if ref.swing is not None:
            R = out["terms"][ref.swing][2].rotation
            tilts.append(np.degrees(np.arccos(np.clip(R[2, 2], -1.0, 1.0))))

    r = _run_watching_the_qp(ctl, push, duration_s, watch)
    assert r["survived"] and r["steps"] >= 1 and tilts
    return max(tilts)


def test_a_swinging_foot_stays_flat(ctl):
    """The QP's dynamics hold the URDF's joint damping that PyBullet applies (0.1-0.3 N m s/rad):
    a swinging foot is light enough for it to matter. With it the swing sole stays flat (measured
    0.04 deg at most over a 60 N s step); without it the foot does not turn as the QP solves: with
    the swing gains of 400 / 40 it tilted by 2.8 deg, landed on one contact point, and the impact
    lifted the CoM (issue 19's rung b); with 1600 / 80 it still tilts by 1.2 deg."""
    push = Push(60.0, 0.0, "pelvis", 0.3)
    damped = _largest_swing_tilt_deg(ctl, push, 0.8)
    assert damped < 0.3
    ctl.wbc.joint_damping = False
    try:
        assert _largest_swing_tilt_deg(ctl, push, 0.8) > 10 * damped
    finally:
        ctl.wbc.joint_damping = True


def test_the_swing_path_lifts_and_lands_at_the_landing_speed():
    """:func:`swing_path`: from the start at zero velocity to the target, its apex at ``step_height``
    plus at most ``4/27 land_speed T`` (the approach term's largest), meeting the ground at ``tau = 1`` descending at
    ``land_speed`` and going on at that speed; velocity and acceleration are the derivatives of
    the position (central differences)."""
    start, target, T, h, v = np.array([0.1, -0.1, 0.0]), np.array([0.35, -0.05, 0.0]), 0.3, 0.07, 0.03
    path = [swing_path(tau, T, start, target, h, v) for tau in np.linspace(0.0, 1.0, 3001)]
    pos0, vel0, acc0 = path[0]
    np.testing.assert_allclose(pos0, start, atol=1e-15)
    np.testing.assert_allclose([*vel0, *acc0[:2]], 0.0, atol=1e-12)
    assert acc0[2] == pytest.approx(2 * v / T)  # the lift starts at zero acceleration, the approach term does not
    pos1, vel1, acc1 = path[-1]
    np.testing.assert_allclose(pos1, target, atol=1e-12)
    np.testing.assert_allclose(vel1, [0.0, 0.0, -v], atol=1e-12)
    apex = max(p[0][2] for p in path)
    assert h < apex < h + 4 / 27 * v * T
    later = swing_path(1.2, T, start, target, h, v)
    np.testing.assert_allclose(later[0], target - [0.0, 0.0, v * 0.2 * T], atol=1e-12)
    np.testing.assert_allclose(later[1], [0.0, 0.0, -v], atol=1e-12)
    dt = 1e-6
    for tau in (0.2, 0.5, 0.9):
        lo, mid, hi = (swing_path(tau + k * dt / T, T, start, target, h, v) for k in (-1, 0, 1))
        np.testing.assert_allclose((hi[0] - lo[0]) / (2 * dt), mid[1], atol=1e-6)
        np.testing.assert_allclose((hi[1] - lo[1]) / (2 * dt), mid[2], atol=1e-4)


def test_a_step_lands_without_kicking_the_com(ctl):
    """At touch-down the CoM's vertical velocity changes by less than 12 mm/s (from the tick before to
    8 ms after; measured 3-8 mm/s). The former landing path (zero velocity at ``tau = 1`` only,
    swing gains 400 / 40) met the ground at 0.16-0.22 m/s and kicked the CoM up by about 20 mm/s at
    every touch-down, the loss of rung (b) in z (issue 19)."""
    t = ctl.cp.settle_s
    for push in (Push(52.4, 180.0, "pelvis", t), Push(85.0, 0.0, "pelvis", t)):
        vz, swinging = [], []

        def watch(s, ref, out, vz=vz, swinging=swinging):
            vz.append(float(out["terms"]["com_vel"][2]))
            swinging.append(ref.swing is not None)

        r = _run_watching_the_qp(ctl, push, t + 1.0, watch)
        downs = [i for i in range(1, len(vz)) if swinging[i - 1] and not swinging[i]]
        assert r["survived"] and r["steps"] >= 1 and downs
        jumps = [vz[min(i + 4, len(vz) - 1)] - vz[i - 1] for i in downs]
        assert max(np.abs(jumps)) < 0.012, jumps


def _rest_after(ctl, push: Push, after_s: float = 3.0) -> tuple[dict, np.ndarray]:
    """Run ``push`` and ``after_s`` more; returns the run and the CoM's rest error (x, y, z; m)
    against the MJMPC's targets (``ctl.x_f``, ``ctl.z_target``)."""
    r = ctl.run([push], push.time_s + after_s)
    return r, r["log"][-1, 1:4] - np.array([*ctl.x_f, ctl.z_target])


def test_a_step_leaves_the_com_at_its_target(ctl):
    """After a recovery step the CoM rests at the MJMPC's targets: the height target (the nominal
    height less ``crouch_m``) and the step optimiser's ``x_f``. With ``crouch_m`` = 0.06 m the
    stance a step leaves can reach both (measured: within 0.1 mm after 3 s, 60-90 N s steps
    forward and back), and the QP's posture rows no longer pull towards the nominal joints
    (``WBCParams.kp_posture = 0``). With 0.03 m, after the 89 N s forward step the rear knee rested
    straight and the torso pitch at its stop, and the CoM stayed 25 mm ahead of and 16 mm beside
    ``x_f``: that is asserted too. The controller before that rested 10-15 mm low."""
    t = ctl.cp.settle_s
    for push in (Push(89.0, 0.0, "pelvis", t), Push(65.0, 180.0, "pelvis", t)):
        r, err = _rest_after(ctl, push)
        assert r["survived"] and r["steps"] >= 1
        assert abs(err[2]) < 0.05 * ctl.cp.crouch_m and np.abs(err[:2]).max() < 2e-3
        assert ctl.z_target == pytest.approx(ctl.com0[2] - ctl.cp.crouch_m)
    shallow = EngineeredController(ctl.env, dataclasses.replace(ctl.cp, crouch_m=0.03))
    r, err = _rest_after(shallow, Push(89.0, 0.0, "pelvis", t))
    assert r["survived"] and r["steps"] >= 1 and np.abs(err[:2]).max() > 0.01


def test_the_reference_is_the_plan_at_the_instant(ctl):
    """The QP tracks the plan at the current time: at each plan sample its stored state, between
    samples the triple integrator with that interval's jerk (continuous in position, velocity and
    acceleration), not the next sample."""
    ctl.run([Push(30.0, 0.0, "pelvis", 0.3)], 0.5)
    s, h, t0 = ctl.plan["s"], ctl.cp.plan_dt, ctl.plan["t0"]
    for k in range(3):
        np.testing.assert_allclose(ctl.plan_state(t0 + k * h), s[k], atol=1e-12)
        np.testing.assert_allclose(ctl.plan_state(t0 + (k + 1) * h - 1e-9), s[k + 1], atol=1e-6)
    mid = ctl.plan_state(t0 + 0.5 * h)
    assert not np.allclose(mid, s[1]) and not np.allclose(mid, s[0])


@pytest.mark.parametrize("push", [Push(20.0, 90.0, "pelvis", 0.3), Push(40.0, 270.0, "pelvis", 0.3)],
                         ids=["20Ns_left", "40Ns_right"])
def test_the_decoder_recovers_the_controller_t_f_where_it_tracks(ctl, push):
    """Rung (b) where the controller is an MJMPC: a lateral push the QP tracks (the CoP off its
    bound) decodes, in-sample, to the controller's own ``t_f`` within 5 % and R^2 >= 0.99. Before
    the reference was sampled at the instant, these fitted 0.52-0.56 s against the true 0.6 s."""
    from vpush_lib.control.controller_trials import decoder_params, run_controller_trial
    from vpush_lib.decoding import decoder
    from vpush_lib.trials.rollouts import trial_frame

    push = dataclasses.replace(push, time_s=ctl.cp.settle_s)  # the protocol of the controller's trials
    frame = trial_frame(run_controller_trial(ctl, push, 0, push.time_s + 2.7), 0)
    (trial,) = decoder.trials_from_frame(frame)
    t_f, r2 = decoder.fit_t_f(trial, "x", decoder_params(ctl))
    assert abs(t_f - ctl.cp.t_f) <= 0.05 * ctl.cp.t_f
    assert r2 >= 0.99


def test_a_t_f_law_sets_each_pushs_t_f_from_its_capture_offset(ctl):
    """Rung (c)'s controller: with ``t_f_law`` the first re-plan a sample after the push latches
    ``t_f = a + b d`` from the CoM's capture offset along the push, a larger push a longer t_f, and the
    plans use it; without the law t_f stays the constant."""
    from vpush_lib.control.controller import ControllerParams
    from vpush_lib.sim.constants import GRAVITY

    law = ControllerParams(t_f_law=(0.4, 4.0))
    latched, seen = [], []
    for impulse in (15.0, 45.0):
        c = EngineeredController(ctl.env, law)
        push = Push(impulse, 0.0, "pelvis", time_s=law.settle_s)
        t_latch = push.time_s + push.duration_s + law.law_sample_s
        log = [(t, m["com"].copy(), m["com_vel"].copy()) for t, m, _ in c.episode([push], law.settle_s + 0.5)]
        pre = min(log, key=lambda r: abs(r[0] - push.time_s))[1]  # the measurements nearest the onset
        _, com, vel = min(log, key=lambda r: abs(r[0] - t_latch))  # and the latch
        seen.append(abs(com[0] - pre[0]) + abs(vel[0]) / np.sqrt(GRAVITY / pre[2]))
        latched.append(c.t_f_now)
        assert c.plan["s"].shape[0] - 1 == int(round(c.t_f_now / law.plan_dt))  # the plan's horizon is t_f
    assert law.t_f_range[0] < latched[0] < latched[1] <= law.t_f_range[1]
    for t_f, d in zip(latched, seen):  # the law at the capture offset, to the 20 ms between samples and latch
        assert t_f == pytest.approx(0.4 + 4.0 * d, abs=0.02)
    plain = EngineeredController(ctl.env)
    plain.run([Push(45.0, 0.0, "pelvis", time_s=law.settle_s)], law.settle_s + 0.5)
    assert plain.t_f_now == plain.cp.t_f
