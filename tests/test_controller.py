"""The engineered controller (step optimiser + MJMPC + QP) balances the simulated Valkyrie."""

import numpy as np
import pytest

from vpush_lib.controller import EngineeredController
from vpush_lib.env import ValkyriePushEnv
from vpush_lib.pushes import Push


@pytest.fixture(scope="module")
def ctl(valkyrie_dir):
    env = ValkyriePushEnv(sense_hz=100.0, episode_s=60.0)
    yield EngineeredController(env)
    env.close()


def test_state_mapping_matches_pybullet(ctl):
    ctl.env.reset(seed=0)
    s = ctl.read_state()
    com = ctl.wbc.com_of(s)
    ctl.env._sense()
    np.testing.assert_allclose(com, ctl.env._s["com_pv"][:3], atol=1e-6)


def test_stands_and_absorbs_an_ankle_size_push(ctl):
    r = ctl.run([Push(40.0, 180.0, "pelvis", 0.3)], 2.5)
    assert r["survived"] and r["steps"] == 0 and r["fallbacks"] == 0
    assert np.abs(r["log"][-1, 1:3] - r["log"][0, 1:3]).max() < 0.03  # back near the start


def test_steps_for_a_push_beyond_the_ankle_strategy(ctl):
    r = ctl.run([Push(75.0, 0.0, "pelvis", 0.3)], 3.0)
    assert r["survived"] and r["steps"] >= 1
    assert np.linalg.norm(r["log"][-1, 4:6]) < 0.15  # the CoM came to rest
