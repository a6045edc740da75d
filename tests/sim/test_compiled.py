"""The compiled PD loop (vpush_lib/sim/pdloop.c): built here, and the same trajectories as the
interpreted one to the bit."""

from __future__ import annotations

import os

import numpy as np
import pybullet as p
import pytest

from vpush_lib.sim import world
from vpush_lib.sim.pushes import Push
from vpush_lib.sim.world import ValkyrieSim

INTERPRETED = os.environ.get("VPUSH_INTERPRETED_PD", "") not in ("", "0")


def test_compiled_pd_is_built_and_bound_here():
    """`pip install -e .` builds the extension, and it binds to the installed pybullet's C API
    (VPUSH_INTERPRETED_PD=1 turns it off on purpose)."""
    if INTERPRETED:
        pytest.skip("VPUSH_INTERPRETED_PD is set: the interpreted loop is asked for")
    assert world.compiled_available(), "vpush_lib/sim/pdloop.c was not built or does not bind to pybullet"


def _episode(env, compiled: bool, n: int = 60):
    env.sim.compiled = compiled
    calls = {"compiled": 0}
    run = env.sim.run_pd_compiled

    def counted(*a, **k):
        calls["compiled"] += 1
        return run(*a, **k)

    env.sim.run_pd_compiled = counted
    obs0, _ = env.reset(seed=4, options={"pushes": [Push(50.0, 120.0, "torso", time_s=0.3, duration_s=0.12)]})
    actions = np.random.default_rng(1).uniform(-0.2, 0.2, (n, 11))
    out = [obs0]
    rewards, flights, forces = [], [], []
    for a in actions:
        obs, r, term, trunc, info = env.step(a)
        out.append(obs)
        rewards.append(r)
        flights.append(info["flight_s"])
        forces.append(info["contact_force"])
        if term or trunc:
            break
    state = env.sim.robot_state()
    del env.sim.run_pd_compiled
    return np.array(out), np.array(rewards), np.array(flights), np.array(forces), state, calls["compiled"]


@pytest.mark.parametrize("sense_hz", [100.0, 500.0])
def test_compiled_and_interpreted_steps_are_identical(env_factory, sense_hz):
    """A pushed episode with random actions and observation noise: the compiled loop gives the
    interpreted loop's observations, rewards, flight clock, contact forces and final state, bit for
    bit; it runs every policy step but those in which the push acts."""
    if not world.compiled_available():
        pytest.skip("the compiled PD is not available here (see test_compiled_pd_is_built_and_bound_here)")
    env = env_factory(sense_hz=sense_hz, obs_noise_std=0.02)
    fast = _episode(env, True)
    slow = _episode(env, False)
    for got, ref, name in zip(fast[:4], slow[:4], ("obs", "reward", "flight_s", "contact_force")):
        assert got.shape == ref.shape, name
        np.testing.assert_array_equal(got, ref, err_msg=name)
    for key in fast[4]:
        np.testing.assert_array_equal(fast[4][key], slow[4][key], err_msg=key)
    n_steps = len(fast[1])
    push_steps = 4  # 0.12 s from 0.3 s at 25 Hz: policy steps 7 to 10
    assert slow[5] == 0
    assert fast[5] == n_steps - push_steps


def test_body_contact_from_one_request_matches_getaabb(valkyrie_dir):
    """The AABB bottoms of one collision-information request are pybullet.getAABB's, link by link,
    and body contact agrees both ways on a robot standing and on one lying on the ground."""
    if not world.compiled_available():
        pytest.skip("the compiled PD is not available here")
    sim = ValkyrieSim(str(valkyrie_dir))
    try:
        for height in (1.2, 0.12):
            p.resetBasePositionAndOrientation(sim.robot, [0, 0, height], p.getQuaternionFromEuler([0, 1.5, 0]),
                                              physicsClientId=sim.client)
            p.performCollisionDetection(physicsClientId=sim.client)
            ref = [p.getAABB(sim.robot, link, physicsClientId=sim.client)[0][2] for link in sim.body_links]
            assert list(world.compiled_module().aabb_bottoms(sim.slot, sim.body_links)) == ref
            fast = sim.body_contact()
            sim.compiled = False
            assert sim.body_contact() == fast == (height < 0.5)
            sim.compiled = True
    finally:
        sim.close()


def test_compiled_run_rejects_bad_buffers(valkyrie_dir):
    """Wrong shapes name the parameter and step nothing."""
    if not world.compiled_available():
        pytest.skip("the compiled PD is not available here")
    sim = ValkyrieSim(str(valkyrie_dir))
    try:
        js = sim.joint_states()
        before = sim.robot_state()
        gains = [100.0] * 11
        table = gains * 4
        with pytest.raises(ValueError, match="refs"):
            sim.run_pd_compiled(np.zeros((3, 5)), gains, gains, gains, (table, 50.0), js, [True] * 3,
                                np.empty((3, 47)), np.empty((3, 2)))
        with pytest.raises(ValueError, match="rows"):
            sim.run_pd_compiled(np.zeros((3, 11)), gains, gains, gains, (table, 50.0), js, [True] * 3,
                                np.empty((2, 47)), np.empty((3, 2)))
        with pytest.raises(ValueError, match="kd_table"):
            sim.run_pd_compiled(np.zeros((3, 11)), gains, gains, gains, (gains, 50.0), js, [True] * 3,
                                np.empty((3, 47)), np.empty((3, 2)))
        with pytest.raises(ValueError, match="rows must be a C-contiguous float64"):
            sim.run_pd_compiled(np.zeros((3, 11)), gains, gains, gains, (table, 50.0), js, [True] * 3,
                                np.empty((3, 47), dtype=np.float32), np.empty((3, 2)))
        with pytest.raises(ValueError, match="sense_at"):
            sim.run_pd_compiled(np.zeros((3, 11)), gains, gains, gains, (table, 50.0), js, [True] * 2,
                                np.empty((3, 47)), np.empty((3, 2)))
        after = sim.robot_state()
        for key in before:
            np.testing.assert_array_equal(after[key], before[key], err_msg=key)
    finally:
        sim.close()


def test_closing_a_world_frees_its_slot(valkyrie_dir):
    """Each world holds one slot of the plugin; closing it gives the slot back (so a long
    collection that opens and closes worlds never runs out and falls back)."""
    if not world.compiled_available():
        pytest.skip("the compiled PD is not available here")
    first = ValkyrieSim(str(valkyrie_dir))
    slot = first.slot
    second = ValkyrieSim(str(valkyrie_dir))
    assert second.slot != slot and second.compiled
    first.close()
    third = ValkyrieSim(str(valkyrie_dir))
    assert third.slot == slot and third.compiled
    second.close()
    third.close()
