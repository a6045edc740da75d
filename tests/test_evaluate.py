"""Evaluation: the max-impulse scan, step counting, the PD baseline's numbers."""

import pytest

from vpush_lib import policies
from vpush_lib.env import ValkyriePushEnv
from vpush_lib.evaluate import run_episode, scan_max
from vpush_lib.pushes import Push


def test_scan_handles_non_monotonic_survival():
    assert scan_max(lambda j: j < 47.0, tol_ns=1.0) == pytest.approx(46.25, abs=1.0)
    assert scan_max(lambda j: True) == 250.0
    # fails in a middle gap, survives above it: the answer is the start of the gap
    assert scan_max(lambda j: j < 35.0 or j > 80.0, tol_ns=5.0) < 35.0
    with pytest.raises(ValueError, match="tol_ns"):
        scan_max(lambda j: True, tol_ns=0.0)


@pytest.fixture(scope="module")
def pd_env(valkyrie_dir):
    env = ValkyriePushEnv(sense_hz=100.0, episode_s=30.0)
    yield policies.load("pd"), env
    env.close()


def test_pd_baseline_small_and_large_pushes(pd_env):
    pol, env = pd_env
    small = run_episode(pol, env, [Push(20.0, 0.0, "pelvis", 0.3)], 3.0)
    assert small["survived"] and small["steps"] == 0 and small["travel_m"]["left_foot"] < 0.01
    big = run_episode(pol, env, [Push(200.0, 0.0, "pelvis", 0.3)], 3.0)
    assert not big["survived"]


def test_quiet_stance_travel(pd_env):
    pol, env = pd_env
    r = run_episode(pol, env, [], 4.0)
    assert r["survived"] and r["travel_m"]["left_foot"] < 0.005 and r["travel_m"]["pelvis"] < 0.05
