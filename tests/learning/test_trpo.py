"""TRPO wrapper: 175 actor neurons, checkpoints with provenance, resume continues the same run."""

import json
import pickle

import numpy as np
import pytest

from vpush_lib.learning import policies
from vpush_lib.learning.trpo import TrainConfig, load_policy, train
from vpush_lib.sim.pushes import Push

TINY = dict(n_steps=64, batch_size=64, checkpoint_every=64, env={"sense_hz": 100.0, "episode_s": 1.0,
                                                                 "ground_truth": False})


@pytest.fixture(scope="module")
def trained(tmp_path_factory, valkyrie_dir):
    out = tmp_path_factory.mktemp("policy")
    train(TrainConfig(timesteps=128, **TINY), out)
    return out


def test_network_has_175_actor_neurons(trained):
    model, norm, env_kwargs = load_policy(trained)
    pol = policies.load(trained)
    assert pol.n_activations == 175
    pol(np.zeros(47, dtype=np.float32))
    assert pol.last_activations.shape == (175,)
    assert env_kwargs["sense_hz"] == 100.0


def test_checkpoint_files_and_provenance(trained):
    for name in ("model.zip", "vecnormalize.pkl", "train_state.json", "training_log.csv", "provenance.json"):
        assert (trained / name).is_file(), name
    prov = json.loads((trained / "provenance.json").read_text())
    assert prov["seed"] == 0 and prov["total_timesteps"] == 128 and prov["wall_time_s"] > 0
    assert prov["machine"]["cores"] >= 1 and "torch" in prov["versions"]


def test_resume_continues_steps_and_normaliser(trained):
    with open(trained / "vecnormalize.pkl", "rb") as fh:
        before = pickle.load(fh).obs_rms.count
    train(TrainConfig(timesteps=256, **TINY), trained, resume=True)
    state = json.loads((trained / "train_state.json").read_text())
    with open(trained / "vecnormalize.pkl", "rb") as fh:
        after = pickle.load(fh).obs_rms.count
    assert state["timesteps"] == 256
    assert after == pytest.approx(before + 128, abs=1)  # statistics carried over and updated
    rows = (trained / "training_log.csv").read_text().strip().splitlines()
    assert rows[0].startswith("timesteps") and int(rows[-1].split(",")[0]) == 256


def test_bad_config():
    with pytest.raises(ValueError, match="gamma"):
        TrainConfig(gamma=1.5).validate()
    with pytest.raises(FileNotFoundError):
        train(TrainConfig(timesteps=10, **TINY), "/nonexistent/x", resume=True)


def test_resume_with_larger_batches_keeps_weights(trained):
    from stable_baselines3.common.vec_env import VecNormalize

    from vpush_lib.learning.trpo import load_for_resume, load_policy, make_vec_env

    before = load_policy(trained)[0].policy.state_dict()
    cfg = TrainConfig(timesteps=512, **dict(TINY, n_steps=TINY["n_steps"] * 2))
    state = json.loads((trained / "train_state.json").read_text())
    venv = VecNormalize.load(str(trained / "vecnormalize.pkl"), make_vec_env(cfg, state["level_ns"]))
    try:
        model = load_for_resume(cfg, trained, venv, state)
    finally:
        venv.close()
    assert model.n_steps == cfg.n_steps and model.rollout_buffer.buffer_size == cfg.n_steps
    assert state["changes"][-1]["was"]["n_steps"] == TINY["n_steps"]
    for k, v in model.policy.state_dict().items():
        assert (v == before[k]).all(), k


def test_resume_drops_log_rows_written_after_the_checkpoint(tmp_path):
    from vpush_lib.learning.trpo import _truncate_log

    log = tmp_path / "training_log.csv"
    log.write_text("timesteps,mean_return\n100,1.0\n200,2.0\n300,3.0\n")
    _truncate_log(log, 200)  # a run killed at 300 resumes from its checkpoint at 200
    assert log.read_text() == "timesteps,mean_return\n100,1.0\n200,2.0\n"


def test_provenance_names_the_revision_the_run_started_from(trained):
    prov = json.loads((trained / "provenance.json").read_text())
    state = json.loads((trained / "train_state.json").read_text())
    assert prov["git_revision"] == state["git_revisions"][-1]["revision"]
    assert state["git_revisions"][0]["at_timesteps"] == 0


def test_init_from_takes_weights_and_normaliser_resets_std(trained, tmp_path):
    import torch

    src = load_policy(trained)
    out = tmp_path / "warm"
    cfg = TrainConfig(timesteps=64, init_from=str(trained), log_std_init=-2.0,
                      reward={"feet_gate_mps": 0.3}, **TINY)
    from stable_baselines3.common.vec_env import VecNormalize

    from vpush_lib.learning.trpo import init_from_policy, make_vec_env

    venv = VecNormalize(make_vec_env(cfg, 20.0))
    try:
        from sb3_contrib import TRPO

        model = TRPO("MlpPolicy", venv, n_steps=64, batch_size=64, device="cpu",
                     policy_kwargs=dict(net_arch=dict(pi=[100, 50, 25], vf=[100, 50, 25]), activation_fn=torch.nn.ReLU))
        took = init_from_policy(model, venv, trained, -2.0)
        for k, v in src[0].policy.state_dict().items():
            if k != "log_std":
                assert torch.equal(model.policy.state_dict()[k], v), k
        assert torch.all(model.policy.log_std == -2.0)
        assert np.array_equal(venv.obs_rms.mean, src[1].obs_rms.mean)
        assert took["timesteps"] == int(src[0].num_timesteps) and len(took["model_sha256"]) == 64
    finally:
        venv.close()
    train(cfg, out)
    prov = json.loads((out / "provenance.json").read_text())
    assert prov["params"]["init_from"] == str(trained) and prov["params"]["reward"] == {"feet_gate_mps": 0.3}
    assert json.loads((out / "train_state.json").read_text())["init_from"]["folder"] == str(trained)


def test_init_from_a_policy_that_normalises_nothing(trained, tmp_path):
    """The lab preset saves its VecNormalize switched off (no obs_rms): a warm start from it takes
    the weights and no statistics, and a run that normalises refuses to start from it."""
    import shutil

    import torch
    from sb3_contrib import TRPO
    from stable_baselines3.common.vec_env import VecNormalize

    from vpush_lib.errors import ParameterError
    from vpush_lib.learning.trpo import init_from_policy, make_vec_env

    cfg = TrainConfig(timesteps=64, **TINY)
    plain = tmp_path / "plain"
    plain.mkdir()
    shutil.copy(trained / "model.zip", plain / "model.zip")
    arch = dict(net_arch=dict(pi=[100, 50, 25], vf=[100, 50, 25]), activation_fn=torch.nn.ReLU)
    for normalise in (False, True):
        venv = VecNormalize(make_vec_env(cfg, 20.0), norm_obs=normalise, norm_reward=normalise)
        try:
            if not normalise:
                venv.save(str(plain / "vecnormalize.pkl"))
            model = TRPO("MlpPolicy", venv, n_steps=64, batch_size=64, device="cpu", policy_kwargs=arch)
            if normalise:
                with pytest.raises(ParameterError, match="init_from=.*does not normalise"):
                    init_from_policy(model, venv, plain, -2.0)
            else:
                took = init_from_policy(model, venv, plain, -2.0)
                src = TRPO.load(plain / "model.zip", device="cpu").policy.state_dict()
                assert all(torch.equal(model.policy.state_dict()[k], v) for k, v in src.items() if k != "log_std")
                assert torch.all(model.policy.log_std == -2.0) and took["log_std_reset_to"] == -2.0
                assert "obs_rms" not in vars(venv)
        finally:
            venv.close()


def test_init_from_and_reward_are_checked(trained, tmp_path):
    with pytest.raises(ValueError, match="init_from"):
        TrainConfig(init_from=str(tmp_path)).validate()
    with pytest.raises(ValueError, match="reward"):
        TrainConfig(reward={"w_nose": 1.0}).validate()
    with pytest.raises(ValueError, match="feet_gate_mps"):
        TrainConfig(reward={"feet_gate_mps": -1.0}).validate()
    with pytest.raises(ValueError, match="pushes"):
        TrainConfig(pushes={"max_impulse_ns": 5.0}).validate()  # the curriculum owns the level
    with pytest.raises(ValueError, match="min_fraction"):
        TrainConfig(pushes={"min_fraction": 2.0}).validate()
    with pytest.raises(ValueError, match="network"):
        train(TrainConfig(timesteps=64, init_from=str(trained), **dict(TINY, net_arch=(8,))), tmp_path / "x")


def test_per_joint_log_std(tmp_path):
    from vpush_lib.learning.trpo import joint_log_std

    v = joint_log_std([-3.5, -3.0, -2.5, -2.4, -3.6, -4.0])
    assert v.shape == (11,) and v[0] == -3.5 and np.array_equal(v[1:6], v[6:])
    with pytest.raises(ValueError, match="log_std_joints"):
        TrainConfig(log_std_joints=(1.0, 2.0)).validate()
    train(TrainConfig(timesteps=64, log_std_joints=tuple(v.tolist()), **TINY), tmp_path)
    assert np.allclose(load_policy(tmp_path)[0].policy.log_std.detach().numpy(), v, atol=0.05)


def test_resume_refuses_another_reward(trained):
    with pytest.raises(ValueError, match="reward: checkpoint"):
        train(TrainConfig(timesteps=512, reward={"w_dcm": 0.3}, **TINY), trained, resume=True)
    with pytest.raises(ValueError, match="gamma"):
        train(TrainConfig(timesteps=512, gamma=0.9, **TINY), trained, resume=True)


def test_reference_starts_leave_the_curriculum_alone(tmp_path, valkyrie_dir):
    """Episodes started from reference states (RSI) train the policy but are not pushes of the
    curriculum's level: with every episode such a start, a one-episode window never moves the level."""
    from vpush_lib.envs import reference_states as rs
    from vpush_lib.envs.push_env import ValkyriePushEnv

    env = ValkyriePushEnv(sense_hz=100.0)
    try:
        env.reset(seed=0, options={"pushes": [Push(40.0, 0.0, "pelvis", 0.0)]})
        states = []
        for _ in range(3):
            env.step(np.zeros(11))
            states.append(rs.capture(env))
    finally:
        env.close()
    ref = tmp_path / "ref.npz"
    np.savez(ref, **{k: np.stack([s[k] for s in states]) for k in rs.KEYS})
    tiny = dict(TINY, env={**TINY["env"], "reference_states": str(ref), "reference_prob": 1.0})
    out = tmp_path / "run"
    train(TrainConfig(timesteps=128, window=1, start_impulse_ns=20.0, promote_rate=0.01, demote_rate=0.0, **tiny), out)
    state = json.loads((out / "train_state.json").read_text())
    assert state["episodes"] >= 2 and state["level_ns"] == 20.0
    plain = tmp_path / "plain"
    train(TrainConfig(timesteps=128, window=1, start_impulse_ns=20.0, promote_rate=0.01, demote_rate=0.0, **TINY), plain)
    assert json.loads((plain / "train_state.json").read_text())["level_ns"] > 20.0  # the same run without RSI moves


def test_drop_starts_leave_the_curriculum_alone(tmp_path, valkyrie_dir):
    """Drop starts (``drop_prob``) train landing but are not pushes of the curriculum's level."""
    tiny = dict(TINY, env={**TINY["env"], "drop_prob": 1.0})
    out = tmp_path / "run"
    train(TrainConfig(timesteps=128, window=1, start_impulse_ns=20.0, promote_rate=0.01, demote_rate=0.0, **tiny), out)
    state = json.loads((out / "train_state.json").read_text())
    assert state["episodes"] >= 2 and state["level_ns"] == 20.0


def _run_record(out):
    """What a run leaves that a resume must reproduce: weights, normaliser, curriculum, the environments."""
    from vpush_lib.learning.trpo import RESUME_FILE

    model, norm, _ = load_policy(out)
    with open(out / RESUME_FILE, "rb") as fh:
        envs = pickle.load(fh)["envs"]
    state = json.loads((out / "train_state.json").read_text())
    log = [row.rsplit(",", 1)[0] for row in (out / "training_log.csv").read_text().splitlines()]  # without wall_s
    return model.policy.state_dict(), norm, state, log, envs


def test_resume_continues_the_uninterrupted_run(tmp_path, valkyrie_dir):
    """N steps straight = N/2, stop, resume, N/2: same weights, normaliser, curriculum, log and the
    same environments (pushes drawn, random generator, physics), not a replay of step 0's pushes."""
    cfg = dict(TINY, start_impulse_ns=40.0, window=4, promote_rate=0.5, demote_rate=0.25)
    train(TrainConfig(timesteps=256, **cfg), tmp_path / "straight")
    train(TrainConfig(timesteps=128, **cfg), tmp_path / "split")
    train(TrainConfig(timesteps=256, **cfg), tmp_path / "split", resume=True)
    w1, n1, s1, log1, e1 = _run_record(tmp_path / "straight")
    w2, n2, s2, log2, e2 = _run_record(tmp_path / "split")
    for k in w1:
        assert torch_equal(w1[k], w2[k]), k
    assert np.array_equal(n1.obs_rms.mean, n2.obs_rms.mean) and np.array_equal(n1.obs_rms.var, n2.obs_rms.var)
    assert np.array_equal(n1.ret_rms.var, n2.ret_rms.var)
    for key in ("timesteps", "episodes", "level_ns", "window_outcomes", "recent_returns"):
        assert s1[key] == s2[key], key
    assert s1["episodes"] >= 8  # 1 s episodes: the pushes of several episodes were drawn after the resume
    assert log1 == log2
    (a,), (b,) = e1, e2
    assert a["env"]["np_random"] == b["env"]["np_random"]  # the same draws still to come
    pa, pb = a["env"]["python"], b["env"]["python"]  # (Bullet's bytes hold pointers: compare the readings)
    assert pa["_pushes"] == pb["_pushes"] and pa["t"] == pb["t"] and np.array_equal(pa["_raw"], pb["_raw"])


def test_resume_of_an_old_checkpoint_does_not_replay_the_first_pushes(tmp_path, valkyrie_dir):
    """A checkpoint without saved environments (older runs) resumes with seeds drawn from the step count."""
    from vpush_lib.learning.trpo import RESUME_FILE, env_seed

    cfg = TrainConfig(timesteps=64, **TINY)
    train(cfg, tmp_path)
    (tmp_path / RESUME_FILE).unlink()
    train(TrainConfig(timesteps=128, **TINY), tmp_path, resume=True)
    state = json.loads((tmp_path / "train_state.json").read_text())
    assert state["changes"][-1] == {"at_timesteps": 64, "resumed_without": RESUME_FILE}
    assert env_seed(cfg, 0, 64) != env_seed(cfg, 0, 0) == cfg.seed


def torch_equal(a, b):
    import torch

    return torch.equal(a, b)


def test_run_record_names_command_parent_revision_and_purpose(trained):
    from vpush_lib.learning.trpo import RUN_FILE

    train(TrainConfig(timesteps=320, **TINY), trained, resume=True, purpose="ignored on resume",
          command=["vpush", "train", "--resume"])
    rec = json.loads((trained / RUN_FILE).read_text())
    assert rec["id"] == trained.name and rec["parent"] is None and rec["verdict"] is None
    assert rec["commands"][-1] == {"at_timesteps": 256, "argv": ["vpush", "train", "--resume"]}
    assert len(rec["commands"]) >= 2 and rec["revisions"][0]["at_timesteps"] == 0


def test_sde_and_per_joint_std_exclude_each_other():
    with pytest.raises(ValueError, match="log_std_joints"):
        TrainConfig(use_sde=True, log_std_joints=(-3.0,) * 6).validate()


# ---------------------------------------------------------------- curriculum on fake episode infos
class _FakeVecEnv:
    """Records the ``env_method`` calls the curriculum makes (``set_max_impulse`` on every env)."""

    def __init__(self):
        self.calls = []

    def env_method(self, name, *args):
        self.calls.append((name, *args))


class _FakeBar:
    n = 0

    def update(self, k):
        self.n += k


def _curriculum(tmp_path, **kw):
    """The callback of :func:`train` on a fake model: window 4, levels 20 .. 40 N s in 10 N s steps,
    promote at a survival rate >= 0.75, demote below 0.5."""
    from types import SimpleNamespace

    from vpush_lib.learning.trpo import _callback_class

    cfg = TrainConfig(**{**dict(window=4, start_impulse_ns=20.0, level_step_ns=10.0, max_impulse_ns=40.0,
                                promote_rate=0.75, demote_rate=0.5), **kw})
    state = {"timesteps": 0, "level_ns": cfg.start_impulse_ns, "episodes": 0, "wall_s_before": 0.0}
    cb = _callback_class()(cfg, tmp_path, state, 0.0, _FakeBar())
    venv = _FakeVecEnv()
    cb.init_callback(SimpleNamespace(num_timesteps=0, get_env=lambda: venv))
    return cb, venv


def _episodes(cb, *outcomes, **flags):
    """Feed one step whose infos end one episode per outcome ('S' survived, 'F' fell, 'H' hopped)."""
    infos = [dict(episode={"r": 1.0, "l": 25}, fell=o == "F", hopped=o == "H", **flags) for o in outcomes]
    cb.model.num_timesteps += 25
    cb.locals = {"infos": infos + [{}]}  # an info without "episode" (an episode in progress) is no episode
    assert cb.on_step() is True


def test_curriculum_promotes_demotes_and_clamps_on_fake_infos(tmp_path):
    cb, venv = _curriculum(tmp_path)
    _episodes(cb, "S", "S", "S")  # 3 of a 4-episode window: no decision yet
    assert cb.state["level_ns"] == 20.0 and venv.calls == [] and len(cb.outcomes) == 3
    _episodes(cb, "S")  # 4/4 = 1.0 >= 0.75: 20 + 10
    assert cb.state["level_ns"] == 30.0 and venv.calls == [("set_max_impulse", 30.0)] and len(cb.outcomes) == 0
    _episodes(cb, "S", "F", "S", "S")  # 3/4 = 0.75, the promote rate itself: promote (>=)
    assert cb.state["level_ns"] == 40.0 and venv.calls[-1] == ("set_max_impulse", 40.0)
    _episodes(cb, "S", "S", "S", "S")  # promote again: min(40 + 10, max 40) = 40, no call, window restarts
    assert cb.state["level_ns"] == 40.0 and len(venv.calls) == 2 and len(cb.outcomes) == 0
    _episodes(cb, "F", "F", "S", "S")  # 2/4 = 0.5: neither >= 0.75 nor < 0.5, the window slides on
    assert cb.state["level_ns"] == 40.0 and list(cb.outcomes) == [False, False, True, True]
    _episodes(cb, "F")  # [F, S, S, F]: 0.5, still in between
    assert cb.state["level_ns"] == 40.0 and len(cb.outcomes) == 4
    _episodes(cb, "F", "F")  # [S, S, F, F] 0.5, then [S, F, F, F] 0.25 < 0.5: 40 - 10
    assert cb.state["level_ns"] == 30.0 and venv.calls[-1] == ("set_max_impulse", 30.0) and len(cb.outcomes) == 0
    _episodes(cb, "H", "H", "S", "H")  # a hop ends the episode like a fall: 1/4 < 0.5: 30 - 10
    assert cb.state["level_ns"] == 20.0 and venv.calls[-1] == ("set_max_impulse", 20.0)
    _episodes(cb, "F", "F", "F", "F")  # demote at the start level: max(20 - 10, 20) = 20, no call
    assert cb.state["level_ns"] == 20.0 and len(venv.calls) == 4  # 30, 40, 30, 20
    # 3 + 1 + 4 + 4 + 4 + 1 + 2 + 4 + 4 = 27 episodes in 9 steps of 25 timesteps; returns kept 20 deep
    assert cb.state["episodes"] == 27 and cb.state["timesteps"] == 9 * 25 == cb.bar.n
    assert len(cb.returns) == 20 and list(cb.lengths) == [25] * 20


@pytest.mark.parametrize("flag", ["reference_start", "drop_start"])
def test_curriculum_ignores_reference_and_drop_starts_on_fake_infos(tmp_path, flag):
    """Episodes from a reference state or a drop count as episodes (returns, lengths) but are no
    pushes of the level: with a one-episode window they never move it; plain episodes do."""
    cb, venv = _curriculum(tmp_path, window=1)
    _episodes(cb, "S", "S", "F", **{flag: True})
    assert cb.state["level_ns"] == 20.0 and venv.calls == [] and len(cb.outcomes) == 0
    assert cb.state["episodes"] == 3 and len(cb.returns) == 3
    _episodes(cb, "S", **{flag: False})  # the same episode as a plain push: 1/1 survived, 20 + 10
    assert cb.state["level_ns"] == 30.0 and venv.calls == [("set_max_impulse", 30.0)]
    _episodes(cb, "F", **{flag: False})  # 0/1 < 0.5: back to 20
    assert cb.state["level_ns"] == 20.0 and cb.state["episodes"] == 5
