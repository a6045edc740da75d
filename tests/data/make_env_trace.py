"""Record the environment trace that tests/envs/test_env.py::test_env_reproduces_the_recorded_trace replays.

    VPUSH_VALKYRIE_DIR=... .venv/bin/python tests/data/make_env_trace.py

Random actions (uniform in [-0.3, 0.3]) and a 60 N s pelvis push at 0.5 s, 250 policy steps
(10 s, with a reset whenever an episode ends), at sense_hz 100 (ground_truth False, the training
setting) and 500 (ground_truth True, the paper's setting). Recorded with the code of the commit
before the speed-ups of issue 22: the trajectories must not change."""

from __future__ import annotations

from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
N_STEPS = 250
CASES = {"s100": dict(sense_hz=100.0, ground_truth=False), "s500": dict(sense_hz=500.0, ground_truth=True)}
INFO_KEYS = ("com", "com_vel", "contact_force", "left_foot", "right_foot", "pelvis", "q", "angular_momentum", "ground_impulse")


def run(name: str) -> dict[str, np.ndarray]:
    from vpush_lib.envs.push_env import ValkyriePushEnv
    from vpush_lib.sim.pushes import Push

    env = ValkyriePushEnv(episode_s=10.0, pushes=[Push(60.0, 30.0, "pelvis", time_s=0.5)], **CASES[name])
    acts = np.random.default_rng(22).uniform(-0.3, 0.3, (N_STEPS, 11))
    obs0, _ = env.reset(seed=0)
    out = {"obs": [], "reward": [], "done": []} | {k: [] for k in INFO_KEYS}
    for a in acts:
        obs, r, term, trunc, info = env.step(a)
        out["obs"].append(obs)
        out["reward"].append(r)
        out["done"].append(term or trunc)
        for k in INFO_KEYS:
            out[k].append(np.asarray(info[k], dtype=float))
        if term or trunc:
            env.reset()
    env.close()
    res = {f"{name}_{k}": np.asarray(v) for k, v in out.items()}
    res[f"{name}_obs0"] = obs0
    res[f"{name}_actions"] = acts
    return res


if __name__ == "__main__":
    data = {}
    for name in CASES:
        data |= run(name)
    np.savez_compressed(HERE / "env_trace.npz", **data)
    print({k: v.shape for k, v in data.items()}, "done:", data["s100_done"].sum(), data["s500_done"].sum())
