"""ValkyrieSim: the PyBullet world alone, without the gym environment."""

import numpy as np
import pytest

from vpush_lib.sim.pushes import Push
from vpush_lib.sim.robot import nominal_joint_vector
from vpush_lib.sim.world import ValkyrieSim


@pytest.fixture(scope="module")
def sim(valkyrie_dir):
    s = ValkyrieSim(str(valkyrie_dir))
    yield s
    s.close()


def _stand(sim: ValkyrieSim) -> None:
    """The nominal pose, soles on the ground, at rest."""
    q = nominal_joint_vector()
    sim.set_pose(q, [0.0, 0.0, 1.2])
    z0 = 1.2 - float(sim.sole_positions()[:, 2].min())
    sim.set_pose(q, [0.0, 0.0, z0])


def test_build(sim):
    assert len(sim.joint_ids) == 11 and sim.n_links == 11
    assert sim.link_index["pelvis"] == -1 and sim.torso_id == sim.link_index["torsoPitchLink"]
    assert len(sim.foot_ids) == 2 and not set(sim.foot_ids) & set(sim.body_links)
    assert np.all(sim.lower < sim.upper)
    assert sim.mass == pytest.approx(float(sim.masses.sum())) and 100.0 < sim.mass < 200.0
    assert sum(sim.mass_fraction) == pytest.approx(1.0)


def test_measure_at_rest_is_the_urdf_mass_weighted_com(sim):
    """At rest the CoM is the mass-weighted mean of the URDF inertial origins (world frame), its velocity zero."""
    import pybullet as p

    _stand(sim)
    m = sim.measure(sim.readings(sim.grab()))
    pos = [p.getBasePositionAndOrientation(sim.robot, physicsClientId=sim.client)[0]]
    pos += [s[0] for s in p.getLinkStates(sim.robot, sim.all_links, computeForwardKinematics=1,
                                          physicsClientId=sim.client)]
    expected = (sim.masses[:, None] * np.array(pos)).sum(axis=0) / sim.mass
    np.testing.assert_allclose(m["com"], expected, rtol=0, atol=1e-12)
    np.testing.assert_allclose(m["com_vel"], 0.0, atol=1e-12)
    # the soles are on the ground, under the CoM; nothing else touches it
    np.testing.assert_allclose(m["soles"][:, 2], 0.0, atol=1e-6)  # PyBullet stores poses in float32
    assert min(m["soles"][:, 0]) - 0.15 < m["com"][0] < max(m["soles"][:, 0]) + 0.15
    assert not m["body_contact"]
    np.testing.assert_allclose(sim.angular_momentum(m), 0.0, atol=1e-9)


def test_push_moves_the_com_along_the_push(sim):
    _stand(sim)
    c0 = sim.measure(sim.readings(sim.grab()))["com"]
    push = Push(40.0, 90.0, "pelvis", time_s=0.0)  # towards +y (pushed from the right)
    steps = int(round(push.duration_s / sim.dt))
    js = sim.joint_states()
    hold = [js[i][0] for i in range(11)]
    kp, kd, tau_max = [3000.0] * 11, [45.0] * 11, [300.0] * 11
    sim.run_pd([hold] * steps, kp, kd, tau_max, js, [False] * steps, lambda g: kd, [push], 0.0)
    m = sim.measure(sim.readings(sim.grab()))
    d = m["com"] - c0
    direction = push.force[:2] / np.linalg.norm(push.force[:2])
    assert float(d[:2] @ direction) > 1e-3
    assert abs(float(d[:2] @ np.array([-direction[1], direction[0]]))) < 0.2 * float(d[:2] @ direction)
    assert float(m["com_vel"][:2] @ direction) > 0.05


def test_get_set_state_round_trip_is_exact(valkyrie_dir):
    """A snapshot restored onto a second world continues exactly as the first after its own restore."""
    a, b = ValkyrieSim(str(valkyrie_dir)), ValkyrieSim(str(valkyrie_dir))
    try:
        _stand(a)
        js = a.joint_states()
        hold = [s[0] for s in js]
        kp, kd, tau_max = [2000.0] * 11, [30.0] * 11, [300.0] * 11
        _, _, js = a.run_pd([hold] * 50, kp, kd, tau_max, js, [False] * 50, lambda g: kd)
        blob = a.get_state()
        before = a.robot_state()
        b.set_state(blob)
        for key, val in b.robot_state().items():
            np.testing.assert_array_equal(val, before[key], err_msg=key)
        a.set_state(blob)
        outs = []
        for sim in (a, b):
            js = sim.joint_states()
            sim.run_pd([hold] * 30, kp, kd, tau_max, js, [False] * 30, lambda g: kd,
                       [Push(20.0, 0.0, "pelvis", time_s=0.0)])
            outs.append(sim.robot_state())
        for key in outs[0]:
            np.testing.assert_array_equal(outs[0][key], outs[1][key], err_msg=key)
    finally:
        a.close()
        b.close()


def test_the_nominal_com_height_is_the_environments_to_the_bit(valkyrie_dir):
    from vpush_lib.envs.push_env import ValkyriePushEnv
    from vpush_lib.sim.stance import nominal_com_height

    env = ValkyriePushEnv(valkyrie_dir=str(valkyrie_dir), sense_hz=100.0)
    try:
        assert nominal_com_height(str(valkyrie_dir)) == env.nominal_com_height
        assert 0.8 < env.nominal_com_height < 1.2  # m: a standing adult-sized humanoid
    finally:
        env.close()
    assert nominal_com_height.cache_info().currsize >= 1  # measured once, then read from the cache


def test_the_mass_constant_is_the_simulated_robots(valkyrie_dir):
    from vpush_lib.sim.constants import VALKYRIE_MASS

    sim = ValkyrieSim(str(valkyrie_dir))
    try:
        assert sim.mass == pytest.approx(VALKYRIE_MASS, rel=1e-9)  # PyBullet's masses, summed
    finally:
        sim.close()
