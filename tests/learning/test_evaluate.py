"""Evaluation: the max-impulse scan, step counting, the PD baseline's numbers, the noise sweep."""

import json

import numpy as np
import pytest

from vpush_lib.envs.push_env import ButterworthFilter, ValkyriePushEnv
from vpush_lib.learning import policies
from vpush_lib.learning.evaluate import (
    absorbed_up_to,
    add_obs_noise,
    filtered_noise_gain,
    noise_diagnosis,
    obs_noise_comparison,
    run_episode,
    scan_max,
)
from vpush_lib.sim.pushes import Push

_STARTLE = {"step": 0, "tripped": False}


def startle(obs):
    """A tiny policy that reads its observation: it holds the nominal pose until, from the 10th
    policy step of an episode on (past the settling of the first 0.3 s), the norm of the 11 filtered
    joint velocities exceeds 0.15 rad/s; then it bends every joint by the full 0.5 rad until the next
    episode (a reset reads no foot force yet: foot-force sum below 0.05). Measured at 100 Hz sensing
    over policy steps 10-50 of a quiet stance: noise-free the norm peaks at 0.019 rad/s, with noise
    0.02 at 0.051; with noise 0.2 (0.1 per channel after the filter) it is 0.13-0.45 and above 0.15
    at 39 or 40 of the 40 steps."""
    o = np.asarray(obs)
    if o[36] + o[37] < 0.05:
        _STARTLE.update(step=0, tripped=False)
    _STARTLE["step"] += 1
    if _STARTLE["step"] >= 10 and np.linalg.norm(o[11:22]) > 0.15:
        _STARTLE["tripped"] = True
    return np.ones(11) if _STARTLE["tripped"] else np.zeros(11)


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


def test_absorbed_up_to():
    assert absorbed_up_to([0.0, 0.01, 0.05, 0.1], [1.0, 1.0, 1.0, 2 / 3]) == 0.05
    assert absorbed_up_to([0.1, 0.0, 0.05], [0.0, 1.0, 1.0]) == 0.05  # sorted by level
    assert absorbed_up_to([0.0, 0.1], [1.0, 1.0]) == 0.1
    assert absorbed_up_to([0.0, 0.1], [1.0, 0.0]) == 0.0
    assert absorbed_up_to([], []) is None


@pytest.mark.parametrize("fs", [100.0, 500.0])
def test_filtered_noise_gain_matches_filtered_white_noise(fs):
    f = ButterworthFilter(10.0, fs, 1)
    x = np.random.default_rng(0).normal(size=(40000, 1))
    y = np.array([f(row)[0] for row in x])
    assert filtered_noise_gain(10.0, fs) == pytest.approx(np.std(y[200:]), rel=0.02)
    assert filtered_noise_gain(None, fs) == 1.0


def test_obs_noise_sweep_separates_a_noise_sensitive_policy(valkyrie_dir):
    # 1.5 s stance and a 40 N s push run 1 s past it, 2 seeds, levels 0.02 and 0.2 for the policy
    # above and the PD baseline (which never reads the observation, so noise cannot fell it)
    r = obs_noise_comparison("tests.learning.test_evaluate:startle", [0.02, 0.2], seeds=2, stance_s=1.5, after_s=1.0,
                             progress=False)
    assert r["levels"] == [0.02, 0.2] and r["seeds"] == 2
    assert r["survival_rate"]["stance"]["pd_baseline"] == [1.0, 1.0]
    assert r["survival_rate"]["push"]["pd_baseline"] == [1.0, 1.0]
    assert r["survival_rate"]["stance"]["policy"] == [1.0, 0.0]
    assert r["absorbed_up_to"]["stance"] == 0.02
    assert r["stands_where_pd_does"] is False
    assert len(r["policy"]["stance"]["survived"]) == 2 and len(r["policy"]["stance"]["survived"][0]) == 2
    assert max(r["policy"]["stance"]["t_end"][1]) < 1.5  # fell before the end
    assert r["policy"]["filtered_noise_gain"] == pytest.approx(filtered_noise_gain(10.0, 100.0))
    with pytest.raises(ValueError, match="noise levels"):
        obs_noise_comparison("pd", [-0.1], seeds=1, progress=False)


def test_add_obs_noise_merges_into_an_existing_file(valkyrie_dir, tmp_path):
    path = tmp_path / "evaluation.json"
    before = {"created_utc": "then", "params": {"seeds": 1}, "policy": {"policy_digest": policies.load("pd").digest,
                                                                      "max_impulse_ns": {"forward": 40.0}}}
    path.write_text(json.dumps(before))
    sweep = add_obs_noise("pd", out=path, noise_levels=[0.0, 0.1], stance_s=1.0, after_s=0.5, progress=False,
                          baseline=False)
    after = json.loads(path.read_text())
    assert {k: v for k, v in after.items() if k != "obs_noise"} == before  # the rest untouched
    assert after["obs_noise"]["seeds"] == 1  # the file's seeds
    assert after["obs_noise"]["survival_rate"]["stance"]["policy"] == [1.0, 1.0]
    assert after["obs_noise"]["provenance"]["params"]["noise_levels"] == [0.0, 0.1]
    assert "git_revision" in after["obs_noise"]["provenance"] and sweep["levels"] == [0.0, 0.1]
    before["policy"]["policy_digest"] = "another"
    path.write_text(json.dumps(before))
    with pytest.raises(ValueError, match="digest"):
        add_obs_noise("pd", out=path, noise_levels=[0.0], stance_s=1.0, progress=False)


def test_cli_noise_only(valkyrie_dir, tmp_path, capsys):
    from vpush_lib.cli import main

    path = tmp_path / "evaluation.json"
    path.write_text(json.dumps({"params": {"seeds": 1}, "policy": {"policy_digest": "pd-hold"}}))
    assert main(["evaluate", "pd", "--out", str(path), "--noise-only", "--noise-levels", "0.05",
                 "--noise-stance-s", "1"]) == 0
    printed = json.loads(capsys.readouterr().out)
    assert printed["levels"] == [0.05] and printed["stands_where_pd_does"] is True
    assert json.loads(path.read_text())["obs_noise"]["trials"]["stance_s"] == 1.0
    assert main(["evaluate", "pd", "--out", str(path), "--noise-only", "--noise-levels"]) == 2  # no level
    assert "noise levels" in capsys.readouterr().err


def test_noise_diagnosis_channel_noise(valkyrie_dir):
    # a callable policy has no normaliser: only the level cases; startle reads joint velocities, which
    # "0.2 on all but torso_pos, com_pos" reaches and "0.2 on torso_pos only" does not
    r = noise_diagnosis("tests.learning.test_evaluate:startle", seeds=1, stance_s=1.5, levels=(0.2,))
    assert r["train_std"] is None and set(r["cases"]) == {"0.2 on all but torso_pos, com_pos", "0.2 on torso_pos only"}
    assert r["cases"]["0.2 on all but torso_pos, com_pos"]["rate"] == 0.0
    assert r["cases"]["0.2 on torso_pos only"]["rate"] == 1.0


def test_a_lab_policy_is_swept_and_dropped_in_the_lab_environment(valkyrie_dir, tmp_path, capsys):
    """A lab-preset policy's noise sweep runs in the lab's environment (500 Hz rows, its 10 Hz filter:
    that pair's gain) beside the lab's PD hold; `vpush evaluate --drop-only` (add_drop) merges the
    0.55 m drop of the policy and of its PD hold into an existing file, its other keys kept, and
    refuses a file of another policy."""
    from pathlib import Path

    from vpush_lib.cli import main
    from vpush_lib.learning.evaluate import add_drop

    shipped = Path(__file__).resolve().parents[2] / "data" / "policy"
    pol = policies.load(str(shipped))
    assert pol.preset == "lab"
    r = obs_noise_comparison(str(shipped), [0.0, 0.1], seeds=1, stance_s=1.0, after_s=0.5, progress=False)
    assert r["policy"]["sense_hz"] == 500.0
    assert r["policy"]["filtered_noise_gain"] == pytest.approx(filtered_noise_gain(10.0, 500.0))
    assert r["pd_baseline"]["policy"] == "lab-pd" and r["survival_rate"]["stance"]["pd_baseline"] == [1.0, 1.0]
    path = tmp_path / "evaluation.json"
    before = {"params": {"seeds": 1}, "policy": {"policy_digest": pol.digest}, "pd_baseline": {"policy": "lab-pd"}}
    path.write_text(json.dumps(before))
    assert main(["evaluate", str(shipped), "--out", str(path), "--drop-only"]) == 0
    printed = json.loads(capsys.readouterr().out)
    after = json.loads(path.read_text())
    for block in ("policy", "pd_baseline"):
        drop = after[block].pop("drop_0p55m")
        assert drop["survived"] is printed[block]["survived"] and 0.0 < drop["t_end"] <= 4.0 + 1e-9
    assert after.pop("drop_provenance")["params"]["drop_height_m"] == 0.55
    assert after == before
    path.write_text(json.dumps({"policy": {"policy_digest": "another"}}))
    with pytest.raises(ValueError, match="digest"):
        add_drop(str(shipped), out=path)
