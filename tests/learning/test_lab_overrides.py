"""A lab-preset policy acts in the environment it learned in: its run's LabConfig overrides
(``--lab-env``, here ``action_mode=offset``) reach its evaluation and its trials; the lab's PD hold
keeps the preset's own environment."""

from pathlib import Path

import numpy as np

from vpush_lib.learning import evaluate, policies
from vpush_lib.trials import rollouts

RUN = Path(__file__).resolve().parents[2] / "data" / "runs" / "lab_offset_std0p2_s0"  # trained with action_mode=offset


def test_the_runs_overrides_reach_evaluation_and_trials(valkyrie_dir):
    pol = policies.load(str(RUN))
    assert pol.preset == "lab" and policies.lab_overrides(pol) == {"action_mode": "offset"}
    env = evaluate.eval_env(pol)
    pd_env = evaluate.eval_env(policies.load("lab-pd"))
    trial_env = rollouts.trial_env({"preset": "lab", "episode_s": 3.0, "ground_truth": True, **policies.lab_overrides(pol)})
    try:
        assert env.lab.action_mode == trial_env.lab.action_mode == "offset" and pd_env.lab.action_mode == "absolute"
        assert trial_env.lab.episode_s == 3.0 and not trial_env.lab.pushes  # the evaluation's own settings stay
        obs, _ = env.reset(seed=0)
        for _ in range(50):  # 2 s unpushed: in the offset environment it learned in, it stands
            obs, _, terminated, _, info = env.step(pol(obs))
            assert not terminated
        assert np.isfinite(info["com"]).all() and info["com"][2] > 0.9
    finally:
        for e in (env, pd_env, trial_env):
            e.close()
