"""The options of ``vpush train``, ``vpush collect`` and ``vpush decode`` come from the configuration dataclasses: one
option per field (or a reason why not), the defaults are the dataclasses', and a command line builds
the configuration it names."""

import dataclasses

import pytest

from vpush_lib import cli
from vpush_lib.cli_options import FieldOptions, comma_weights, field_flags
from vpush_lib.decode import DecodeConfig
from vpush_lib.envs.config import EnvConfig
from vpush_lib.envs.rewards import RewardConfig
from vpush_lib.learning.trpo import TrainConfig
from vpush_lib.sim.pushes import RandomPushSchedule
from vpush_lib.trials.rollouts import CollectConfig

CLASSES = [TrainConfig, EnvConfig, RewardConfig, RandomPushSchedule, CollectConfig, DecodeConfig]
#: The command whose options come from each class (the others: ``vpush train``).
COMMAND = {CollectConfig: "collect", DecodeConfig: "decode"}


def _flags(command: str) -> list[str]:
    sub = cli.parser()
    action = next(a for a in sub._actions if a.dest == "cmd")  # noqa: SLF001 (argparse's subparsers)
    p = action.choices[command]
    p.format_help()  # adds the options
    return [s for a in p._actions for s in a.option_strings if s.startswith("--")]  # noqa: SLF001


@pytest.mark.parametrize("cls", CLASSES, ids=lambda c: c.__name__)
def test_every_field_is_one_option_or_has_a_reason(cls):
    exposed, hidden = field_flags(cls), cli.NOT_OPTIONS[cls.__name__]
    names = {f.name for f in dataclasses.fields(cls)}
    assert set(exposed) | set(hidden) == names and not set(exposed) & set(hidden)
    assert all(reason.strip() for reason in hidden.values())
    flags = _flags(COMMAND.get(cls, "train"))
    for name, fl in exposed.items():
        for flag in fl:
            # a bool field that defaults to True is the option --no-<flag>
            default = next(f.default for f in dataclasses.fields(cls) if f.name == name)
            option = f"--no-{flag}" if default is True else f"--{flag}"
            assert flags.count(option) == 1, (name, option)


def test_a_field_without_a_decision_is_an_error():
    with pytest.raises(ValueError, match="neither"):
        FieldOptions(CollectConfig, {k: v for k, v in cli.NOT_OPTIONS["CollectConfig"].items() if k != "grid"})


def test_the_option_set_is_the_documented_one():
    train = set(_flags("train"))
    assert train == {f"--{n}" for n in (
        "help out resume purpose timesteps seed n-envs gamma gae-lambda n-steps log-std-init log-std-joints "
        "start-impulse promote-rate checkpoint-every max-hours init-from use-sde sde-sample-freq sense-hz obs-noise obs-noise-max "
        "episode-s reference-states reference-prob action-filter-hz max-flight-s drop-prob drop-max-m w-feet "
        "feet-gate w-dcm c-flight w-smooth k-rate k-rise w-stance push-links push-min-fraction push-directions "
        "push-spread preset lab-env lab-log-std-init").split()}
    assert set(_flags("collect")) == {"--help", "--out", "--scheduler", "--n-trials", "--impulse-min",
                                      "--impulse-max", "--seed", "--n-jobs"}
    # the flags vpush decode declared by hand before its options came from DecodeConfig, --no-png and --models
    assert set(_flags("decode")) == {"--help", "--out", "--scheduler", "--trials", "--n-trials", "--impulse-min",
                                     "--impulse-max", "--seed", "--n-jobs", "--k", "--env-id", "--no-max-impulse",
                                     "--no-png", "--cutoff-hz", "--models"}


def test_parsing_the_defaults_gives_the_dataclass_defaults():
    assert cli.train_config(cli.parser().parse_args(["train"])) == TrainConfig()
    assert cli.collect_options().build(cli.parser().parse_args(["collect"])) == CollectConfig()
    args = cli.parser().parse_args(["decode", "--out", "d"])
    assert cli.decode_options().build(args) == DecodeConfig()
    assert (args.policy, args.scheduler, args.trials) == (None, None, None)


def test_a_training_command_line_builds_its_configs():
    argv = ("train --timesteps 3000000 --max-hours 1.75 --seed 101 --n-steps 8192 --gamma 0.95 --gae-lambda 0.95 "
            "--log-std-init -2.0 --start-impulse 20 --promote-rate 0.6 --feet-gate 0.3 --w-dcm 0.3 --obs-noise 0.01 "
            "--use-sde --sde-sample-freq 4 --checkpoint-every 25000 --resume --init-from data/runs/g "
            "--purpose why --push-links pelvis,torso --out data/runs/x --push-directions 0,180 "
            "--reference-states r.npz --log-std-joints=-2,-2,-1.5,-1.5,-3,-3").split()
    args = cli.parser().parse_args(argv)
    cfg = cli.train_config(args)
    assert cfg == TrainConfig(
        timesteps=3_000_000, max_hours=1.75, seed=101, n_steps=8192, batch_size=256, gamma=0.95, gae_lambda=0.95,
        log_std_init=-2.0, start_impulse_ns=20.0, promote_rate=0.6, use_sde=True, sde_sample_freq=4,
        checkpoint_every=25_000, init_from="data/runs/g", log_std_joints=(-2.0, -2.0, -1.5, -1.5, -3.0, -3.0),
        env={"sense_hz": 100.0, "episode_s": 5.0, "ground_truth": False, "obs_noise_std": 0.01,
             "reference_states": "r.npz", "reference_prob": 0.3},
        reward={"feet_gate_mps": 0.3, "w_dcm": 0.3},
        pushes={"link_weights": {"pelvis": 1.0, "torso": 1.0}, "direction_centres_deg": (0.0, 180.0),
                "direction_spread_deg": 30.0})
    assert (args.resume, args.purpose, str(args.out)) == (True, "why", "data/runs/x")
    # the environment the policy trains in takes these fields
    env = EnvConfig(**cfg.env, reward=RewardConfig(**cfg.reward), pushes=RandomPushSchedule(**cfg.pushes))
    assert env.obs_noise_std == 0.01 and env.reward.w_dcm == 0.3 and env.pushes.link_weights == {"pelvis": 1.0, "torso": 1.0}


def test_companion_options_apply_only_with_their_leader():
    cfg = cli.train_config(cli.parser().parse_args(["train", "--reference-prob", "0.5", "--push-spread", "10"]))
    assert cfg.env == TrainConfig().env and cfg.pushes == {}
    cfg = cli.train_config(cli.parser().parse_args(["train", "--reference-states", "r.npz", "--reference-prob", "0.5",
                                                    "--push-directions", "90", "--push-spread", "10"]))
    assert cfg.env["reference_prob"] == 0.5 and cfg.pushes == {"direction_centres_deg": (90.0,),
                                                               "direction_spread_deg": 10.0}


def test_collect_command_line():
    args = cli.parser().parse_args("collect pd --n-trials 6 --impulse-min 10 --impulse-max 40 --seed 3 --n-jobs 1".split())
    assert cli.collect_options().build(args) == CollectConfig(n_trials=6, impulse_range_ns=(10.0, 40.0), seed=3, n_jobs=1)


def test_decode_command_line():
    args = cli.parser().parse_args("decode pd --out d --n-trials 16 --impulse-min 10 --impulse-max 60 --seed 3 --k 3 "
                                   "--n-jobs 1 --env-id other/Env-v0 --no-max-impulse --scheduler tcp://h:8786".split())
    assert cli.decode_options().build(args) == DecodeConfig(n_trials=16, impulse_range_ns=(10.0, 60.0), seed=3, k=3,
                                                            n_jobs=1, env_id="other/Env-v0", max_impulse=False)
    assert (args.policy, str(args.out), args.scheduler, args.trials) == ("pd", "d", "tcp://h:8786", None)
    args = cli.parser().parse_args(["decode", "--out", "d", "--impulse-max", "90"])
    assert cli.decode_options().build(args).impulse_range_ns == (0.0, 90.0)


def test_comma_weights():
    assert comma_weights("pelvis, torso=0.5") == {"pelvis": 1.0, "torso": 0.5}


def test_help_stays_light():
    import subprocess
    import sys

    code = "import sys; from vpush_lib import cli; cli.parser(); print('pybullet' in sys.modules, 'torch' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split()
    assert out == ["False", "False"]


def test_fit_refuses_a_height_target_out_of_range(capsys):
    """`vpush fit --z-nominal` takes 'valkyrie', 'pre-push' or a height in (0.3, 2.0) m; else exit 2 naming it."""
    from vpush_lib import cli as vcli

    for bad in ("5", "metres"):
        with pytest.raises(SystemExit) as e:
            vcli.main(["fit", "no_such_trials.parquet", "--z-nominal", bad])
        assert e.value.code == 2
        assert f"--z-nominal={bad!r}: allowed" in capsys.readouterr().err
    parse = vcli.parser().parse_args
    assert parse(["fit", "t.parquet", "--z-nominal", "1.094"]).z_nominal == 1.094
    assert parse(["fit", "t.parquet", "--z-nominal", "pre-push"]).z_nominal == "pre-push"
