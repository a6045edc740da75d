"""Evaluation: the max-impulse scan, step counting, the PD baseline's numbers."""

import pytest

from vpush_lib import policies
from vpush_lib.env import ValkyriePushEnv
from vpush_lib.evaluate import run_episode, scan_max
from vpush_lib.pushes import Push


def test_scan_handles_non_monotonic_survival():
    # survive below 47 N s, step 10, tol 1: the scan passes 10..40 and fails at 50, so [lo, hi] =
    # [40, 50]; bisection: 45 ok -> [45, 50]; 47.5 fails -> [45, 47.5]; 46.25 ok -> [46.25, 47.5];
    # 46.875 ok -> [46.875, 47.5], width 0.625 <= 1: returns lo = 46.875 (exact in binary)
    assert scan_max(lambda j: j < 47.0, tol_ns=1.0) == 46.875
    seen = []
    assert scan_max(lambda j: seen.append(j) or j < 47.0, tol_ns=1.0) < 47.0  # never an impulse that fails
    assert seen == [10.0, 20.0, 30.0, 40.0, 50.0, 45.0, 47.5, 46.25, 46.875]
    assert scan_max(lambda j: True) == 250.0  # never fails: the top of the 10..250 grid
    # fails in a middle gap [35, 80], survives above it: 10, 20, 30 pass, 40 fails -> [30, 40];
    # 35 fails (35 < 35 is false) -> [30, 35], width 5 <= tol 5: the answer 30 is below the gap,
    # and the survivals above 80 are never reached
    assert scan_max(lambda j: j < 35.0 or j > 80.0, tol_ns=5.0) == 30.0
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
