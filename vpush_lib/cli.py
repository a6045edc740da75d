"""Command line: ``vpush train | evaluate | collect | fit | decode | results`` (also ``python -m vpush_lib``).

Every error from bad input ends with one line on stderr naming the problem and exit status 2.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from .cli_options import FieldOptions
from .errors import ParameterError

__all__ = ["NOT_OPTIONS", "REFERENCE_PROB", "argv_is_cli", "collect_options", "decode_options", "main", "parser",
           "train_config", "train_options"]


# Each command imports its stage inside its function: ``vpush --help`` and ``import vpush_lib.cli`` load
# no simulator, torch or plotly (0.2 s), and a test may replace a stage's function (``trpo.train``).

#: Why each configuration field that ``vpush train``, ``vpush collect`` and ``vpush decode`` do not expose is not an option
#: (the others carry their help text and flag on the field: :mod:`vpush_lib.cli_options`).
NOT_OPTIONS = {
    "TrainConfig": {
        "target_kl": "the trust region of eq. (3): fixed, so that runs compare",
        "batch_size": "derived: min(256, n_steps x n_envs)",
        "critic_lr": "fixed, so that runs compare",
        "net_arch": "the lab's 100-50-25 network, whose 175 actor neurons Fig. 7 maps",
        "level_step_ns": "a curriculum constant (trpo's module docstring)",
        "max_impulse_ns": "a curriculum constant (trpo's module docstring)",
        "window": "a curriculum constant (trpo's module docstring)",
        "demote_rate": "a curriculum constant (trpo's module docstring)",
        "env": "set by the EnvConfig options",
        "reward": "set by the RewardConfig options",
        "pushes": "set by the RandomPushSchedule options",
        "n_critic_updates": "fixed by the preset (vpush_lib.learning.presets)",
        "cg_max_steps": "fixed by the preset (vpush_lib.learning.presets)",
        "log_std_bounds": "fixed by the preset (vpush_lib.learning.presets)",
    },
    "EnvConfig": {
        "sim_hz": "the paper's 500 Hz PD rate", "policy_hz": "the paper's 25 Hz action rate",
        "kd_ankle_stance": "PD gains (code: _default_kd)", "target_ramp": "PD reference shape (EnvConfig docstring)",
        "stance_force_n": "PD gains (code: _default_kd)", "kp": "PD gains, an array per joint",
        "kd": "PD gains, an array per joint", "action_scale": "the action bound of the study, 0.5 rad",
        "filter_hz": "the paper's 10 Hz Butterworth filter", "ground_truth": "training skips it (False)",
        "pushes": "set by the RandomPushSchedule options and the curriculum",
        "drop_height_m": "the evaluation's drop landing; training uses --drop-prob",
        "friction": "the world's constant", "solver_iterations": "the world's constant",
        "fall_height_m": "the fall criterion, fixed so that runs compare", "reward": "set by the RewardConfig options",
        "valkyrie_dir": "VPUSH_VALKYRIE_DIR",
    },
    "RewardConfig": {
        **{f"{kind}_{term}": "reward (4)'s terms, fixed so that runs compare"
           for kind in ("w", "alpha") for term in ("pose", "com_pos", "com_vel", "grf")},
        "alpha_feet": "RBF width, fixed", "alpha_dcm": "RBF width, fixed", "alpha_smooth": "RBF width, fixed",
        "alpha_stance": "RBF width, fixed",
        "c_foot": "reward (4)'s contact term, fixed", "c_body": "reward (4)'s contact term, fixed",
        "k_power": "reward (4)'s power term, fixed",
    },
    "RandomPushSchedule": {
        "max_impulse_ns": "the curriculum's level (--start-impulse)", "min_impulse_ns": "0, so that --push-min-fraction sets the floor",
        "p_push": "fixed: the unpushed episodes teach a quiet stance", "time_range_s": "fixed, so that runs compare",
        "duration_s": "fixed, so that runs compare",
    },
    "CollectConfig": {
        "sagittal_fraction": "the trial design of Sec. III-A, fixed so that datasets compare",
        "pelvis_fraction": "pushes close to the CoM (Sec. IV-A), fixed so that datasets compare",
        "push_time_s": "the trial design of Sec. III-A, fixed so that datasets compare",
        "push_duration_s": "the trial design of Sec. III-A, fixed so that datasets compare",
        "duration_s": "the trial design of Sec. III-A, fixed so that datasets compare",
        "grid": "the trial design of Sec. III-A, fixed so that datasets compare",
        "chunk_size": "a scheduling detail", "activations_every": "bounds the file size; fixed",
        "impulse_max_by_direction_ns": "read from the decoded policy's evaluation.json by the results build "
                                       "(trials matched to what it survives), not typed",
    },
    "DecodeConfig": {
        "sagittal_fraction": "the trial design of Sec. III-A, fixed so that decodings compare",
        "pelvis_fraction": "pushes close to the CoM (Sec. IV-A), fixed so that decodings compare",
        "duration_s": "the trial design of Sec. III-A, fixed so that decodings compare",
    },
}
#: ``--reference-prob`` without a value: the share of episodes started from ``--reference-states``.
REFERENCE_PROB = 0.3


def train_options() -> dict[str, FieldOptions]:
    """The option groups of ``vpush train``: title -> the fields of one configuration dataclass."""
    from .envs.config import EnvConfig
    from .envs.rewards import RewardConfig
    from .learning.trpo import TrainConfig
    from .sim.pushes import RandomPushSchedule

    env = TrainConfig().env
    return {
        "training (TrainConfig)": FieldOptions(TrainConfig, NOT_OPTIONS["TrainConfig"]),
        "environment (EnvConfig; TrainConfig.env holds those given)": FieldOptions(
            EnvConfig, NOT_OPTIONS["EnvConfig"], overrides=True, defaults={**env, "reference_prob": REFERENCE_PROB}),
        "reward (RewardConfig; TrainConfig.reward holds those given)": FieldOptions(
            RewardConfig, NOT_OPTIONS["RewardConfig"], overrides=True),
        "training pushes (RandomPushSchedule; TrainConfig.pushes holds those given)": FieldOptions(
            RandomPushSchedule, NOT_OPTIONS["RandomPushSchedule"], overrides=True),
    }


def train_config(args: argparse.Namespace):
    """The :class:`~vpush_lib.learning.trpo.TrainConfig` of parsed ``vpush train`` options."""
    from .learning.trpo import TrainConfig

    train, env, reward, pushes = (g.values(args) for g in train_options().values())
    from .learning.presets import get_preset
    from .learning.trpo import preset_config

    preset = get_preset(train.get("preset"))
    if preset.free_fields is not None:  # the lab's settings, but for the run's length, seed and checkpoints
        free = {k: v for k, v in train.items() if k in preset.free_fields and k != "log_std_init"}
        if getattr(args, "lab_log_std_init", None) is not None:  # an ablation of the lab's exploration
            free["log_std_init"] = args.lab_log_std_init
        return preset_config(preset.name, env=_lab_env(getattr(args, "lab_env", None)), **free)
    env = {**TrainConfig().env, **env}
    if env.get("reference_states") is None:  # --reference-prob applies to --reference-states only
        env.pop("reference_prob", None)
        env.pop("reference_states", None)
    else:
        env.setdefault("reference_prob", REFERENCE_PROB)
    if "direction_centres_deg" in pushes:  # --push-spread applies to --push-directions only
        pushes.setdefault("direction_spread_deg", 30.0)
    else:
        pushes.pop("direction_spread_deg", None)
    return TrainConfig(**train, env=env, reward=reward, pushes=pushes,
                       batch_size=min(256, train["n_steps"] * train["n_envs"]))


def _lab_env(text: str | None) -> dict:
    """``--lab-env action_mode=offset,push_force_std_n=600`` -> LabConfig fields (numbers as floats,
    ``LO:HI`` as a pair, ``stepping.lift_penalty=2`` as a field of a nested config)."""
    out: dict = {}
    for item in filter(None, (text or "").split(",")):
        key, sep, value = item.partition("=")
        if not sep:
            raise ParameterError(f"--lab-env: {item!r} is not KEY=VALUE")
        key, value = key.strip(), value.strip()
        try:
            parsed = [float(v) for v in value.split(":")] if ":" in value else float(value)
        except ValueError:
            parsed = value
        outer, dot, inner = key.partition(".")
        if dot:
            out.setdefault(outer, {})[inner] = parsed
        else:
            out[key] = parsed
    return out


def _train(args: argparse.Namespace) -> int:
    from .learning.trpo import train

    train(train_config(args), args.out, resume=args.resume, purpose=args.purpose,
          command=["vpush", "train", *sys.argv[2:]] if argv_is_cli() else None)
    return 0


def _train_parser(t: argparse.ArgumentParser) -> None:
    t.add_argument("--out", type=Path, default=Path("data/policy"), help="checkpoint folder")
    t.add_argument("--resume", action="store_true", help="continue from the checkpoint in --out")
    t.add_argument("--purpose", default=None, help="why this run is made (recorded in the run registry, run.json)")
    t.add_argument("--lab-env", default=None, metavar="KEY=VALUE,...",
                   help="with --preset lab: LabConfig fields that differ from the lab's, for an ablation "
                        "(e.g. action_mode=offset, push_force_std_n=600)")
    t.add_argument("--lab-log-std-init", type=float, default=None,
                   help="with --preset lab: the initial log std instead of the lab's log 2 (an ablation)")
    for title, options in train_options().items():
        options.add_to(t.add_argument_group(title))


def collect_options() -> FieldOptions:
    """The :class:`~vpush_lib.trials.rollouts.CollectConfig` options of ``vpush collect``."""
    from .trials.rollouts import CollectConfig

    return FieldOptions(CollectConfig, NOT_OPTIONS["CollectConfig"])


def _collect_parser(c: argparse.ArgumentParser) -> None:
    collect_options().add_to(c)


def decode_options() -> FieldOptions:
    """The :class:`~vpush_lib.decode.DecodeConfig` options of ``vpush decode``."""
    from .decode import DecodeConfig

    return FieldOptions(DecodeConfig, NOT_OPTIONS["DecodeConfig"])


def _decode_parser(c: argparse.ArgumentParser) -> None:
    decode_options().add_to(c)


def argv_is_cli() -> bool:
    """Whether ``sys.argv`` is this command line (and not, say, pytest's)."""
    return len(sys.argv) > 1 and sys.argv[1] == "train"


def _evaluate(args: argparse.Namespace) -> int:
    from .learning.evaluate import add_drop, add_obs_noise, add_quality, evaluate_policy_folder

    if args.drop_only:
        runs = add_drop(args.policy, out=args.out)
        print(json.dumps({k: {"survived": v["survived"], "steps": v["steps"]} for k, v in runs.items()}, indent=2))
        return 0
    if args.quality_only:
        block = add_quality(args.policy, out=args.out)
        print(json.dumps({k: {"value": v["value"], "met": v["met"]} for k, v in block["targets"].items()}, indent=2))
        return 0
    if args.noise_only:
        sweep = add_obs_noise(args.policy, out=args.out, noise_levels=args.noise_levels, seeds=args.seeds,
                              stance_s=args.noise_stance_s, diagnosis=args.noise_diagnosis)
        print(json.dumps({k: sweep[k] for k in ("levels", "survival_rate", "absorbed_up_to",
                                                "stands_where_pd_does")}, indent=2))
        return 0
    if args.noise_stance_s != 10.0 or args.noise_diagnosis:
        raise ParameterError("--noise-stance-s, --noise-diagnosis: only with --noise-only")
    result = evaluate_policy_folder(args.policy, out=args.out, seeds=3 if args.seeds is None else args.seeds,
                                    tol_ns=args.tol_ns, noise_levels=args.noise_levels)
    print(json.dumps(result["max_impulse_ns"], indent=2))
    return 0


def _collect(args: argparse.Namespace) -> int:
    from .trials.rollouts import collect

    cfg = collect_options().build(args)
    if args.policy == "engineered":
        from .control.controller_trials import collect_controller, settled

        if args.scheduler is not None:
            raise ParameterError("--scheduler: the engineered controller's trials run on local processes only")
        path = collect_controller(settled(cfg), out_dir=args.out)  # pushed once its crouch is at rest
    else:
        path = collect(args.policy, cfg, out_dir=args.out, scheduler=args.scheduler)
    print(path)
    return 0


def _z_target(value: str) -> str | float:
    """``--z-nominal``: ``valkyrie``, ``pre-push`` or a height in m within (0.3, 2.0)."""
    if value in ("valkyrie", "pre-push"):
        return value
    try:
        z = float(value)
    except ValueError:
        z = float("nan")
    if not 0.3 < z < 2.0:
        raise argparse.ArgumentTypeError(f"--z-nominal={value!r}: allowed 'valkyrie', 'pre-push' or a height in m "
                                         "in (0.3, 2.0)")
    return z


def _fit(args: argparse.Namespace) -> int:
    from .decoding import decoder
    from .trials.rollouts import read_trials

    df = read_trials(args.trials)
    z_nominal = None if args.z_nominal == "pre-push" else args.z_nominal
    if args.z_nominal == "valkyrie":
        from .sim.stance import nominal_com_height

        z_nominal = nominal_com_height()  # Valkyrie's nominal pose's CoM height
    params = decoder.DecoderParams(z_nominal_m=z_nominal)
    if args.out is not None:
        results = decoder.write_results(df, args.out, {"trials": str(args.trials)}, k=args.k, seed=args.seed,
                                        n_jobs=args.n_jobs, z_nominal_m=z_nominal)
        table = results["paper_model"]["table"]
    else:
        table = decoder.decode_frame(df, k=args.k, seed=args.seed, params=params, n_jobs=args.n_jobs)["table"]
    print(json.dumps(table, indent=2))
    return 0


def _reference_states(args: argparse.Namespace) -> int:
    from .control.controller_trials import RecordConfig, record_reference_states

    cfg = RecordConfig(n_pushes=args.n_pushes, impulse_range_ns=(args.impulse_min, args.impulse_max),
                       window_s=args.window, seed=args.seed)
    print(record_reference_states(cfg, args.out))
    return 0


def _decode(args: argparse.Namespace) -> int:
    from .decode import decode

    decode(args.policy, args.out, decode_options().build(args), scheduler=args.scheduler, trials=args.trials)
    print(args.out)
    return 0


class _LazyParser(argparse.ArgumentParser):
    """A subcommand's parser that adds its options (``populate(parser)``) only when it parses or shows
    its help: the options of ``vpush train`` come from the configuration dataclasses, whose modules
    load the simulator, and ``vpush --help`` or ``vpush fit`` need not."""

    def __init__(self, *args, populate=None, **kwargs):
        super().__init__(*args, **kwargs)
        self.populate = populate

    def _complete(self) -> None:
        populate, self.populate = self.populate, None
        if populate is not None:
            populate(self)

    def parse_known_args(self, args=None, namespace=None):
        self._complete()
        return super().parse_known_args(args, namespace)

    def format_help(self) -> str:
        self._complete()
        return super().format_help()

    def format_usage(self) -> str:
        self._complete()
        return super().format_usage()


def parser() -> argparse.ArgumentParser:
    """The argument parser (every option documents its unit)."""
    ap = argparse.ArgumentParser(prog="vpush", description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="cmd", required=True, parser_class=_LazyParser)

    t = sub.add_parser("train", help="train the TRPO push-recovery policy", populate=_train_parser)
    t.set_defaults(func=_train)

    e = sub.add_parser("evaluate", help="max impulse withstood, shin push, drop landing")
    e.add_argument("policy", help="policy folder, or 'pd' for the PD-hold baseline")
    e.add_argument("--out", type=Path, default=None, help="evaluation JSON file")
    e.add_argument("--seeds", type=int, default=None,
                   help="seeds per bisection probe and per noise level (default 3; with --noise-only the file's)")
    e.add_argument("--tol-ns", type=float, default=5.0, help="bisection tolerance (N s)")
    e.add_argument("--noise-levels", type=float, nargs="*", metavar="STD",
                   default=[0.0, 0.01, 0.02, 0.05, 0.1, 0.2],  # vpush_lib.learning.evaluate.NOISE_LEVELS (no simulator import)
                   help="observation-noise std per raw channel (its own units) for the noise sweep (key obs_noise; "
                        "none given: no sweep); default %(default)s")
    e.add_argument("--noise-only", action="store_true",
                   help="run only the noise sweep and merge it into the existing evaluation JSON")
    e.add_argument("--quality-only", action="store_true",
                   help="measure only how the policy balances (lift-offs, sole travel, flights, rest; key quality) "
                        "and merge it into the existing evaluation JSON")
    e.add_argument("--drop-only", action="store_true",
                   help="run only the 0.55 m drop (policy and PD hold) and merge it into the existing evaluation JSON")
    e.add_argument("--noise-stance-s", type=float, default=10.0,
                   help="unpushed stance of the noise sweep (s); only with --noise-only")
    e.add_argument("--noise-diagnosis", action="store_true",
                   help="with --noise-only: also which channels' noise fells the policy (obs_noise.diagnosis)")
    e.set_defaults(func=_evaluate)

    for name, helptext in (("collect", "collect push trials as Parquet"), ("decode", "collect, fit and report")):
        c = sub.add_parser(name, help=helptext, populate=_collect_parser if name == "collect" else _decode_parser)
        c.add_argument("policy", nargs="?", default=None,
                       help="policy folder, SB3 model .zip, 'pd', or module:callable (obs -> action)"
                       + ("; 'engineered' for the MJMPC + QP controller" if name == "collect" else ""))
        c.add_argument("--out", type=Path, required=(name == "decode"), default=Path("data/trials"),
                       help="output folder")
        c.add_argument("--scheduler", default=None, help="Dask scheduler address (instead of local joblib)")
        if name == "decode":  # DecodeConfig's options come from its fields (decode_options)
            c.add_argument("--trials", type=Path, default=None,
                           help="folder of recorded trials (human loader formats) instead of a policy")
        c.set_defaults(func=_collect if name == "collect" else _decode)

    f = sub.add_parser("fit", help="decode a trial file: Table II of the decoded controller (in-sample, "
                                   "k-fold cross-validated and the one-t_f null R^2 per strategy and axis)")
    f.add_argument("trials", type=Path, help="trial Parquet file or folder")
    f.add_argument("--k", type=int, default=5, help="folds of the cross-validation")
    f.add_argument("--seed", type=int, default=0, help="seed of the folds")
    f.add_argument("--n-jobs", type=int, default=1, help="local worker processes (-1: all cores)")
    f.add_argument("--z-nominal", type=_z_target, default="valkyrie",
                   help="the height target z_f: 'valkyrie' (its nominal pose's CoM height), 'pre-push' (each "
                        "trial's height before the push; recordings) or a height in m, in (0.3, 2.0) (a policy's "
                        "standing CoM height, as vpush decode and Table II take it from its evaluation.json)")
    f.add_argument("--out", type=Path, default=None,
                   help="folder for the decoder's result files (table_ii.json, tf_models.json, feasibility.json, "
                        "fig10.json)")
    f.set_defaults(func=_fit)

    r = sub.add_parser("reference-states", help="states of the engineered controller's stepping recoveries, "
                                                "to start training episodes from (RSI)")
    r.add_argument("--out", type=Path, required=True, help=".npz file to write")
    r.add_argument("--n-pushes", type=int, default=40, help="pushed episodes to run")
    r.add_argument("--impulse-min", type=float, default=50.0, help="smallest pelvis impulse (N s)")
    r.add_argument("--impulse-max", type=float, default=90.0, help="largest pelvis impulse (N s)")
    r.add_argument("--window", type=float, default=0.8, help="states kept from the end of the push for this long (s)")
    r.add_argument("--seed", type=int, default=0)
    r.set_defaults(func=_reference_states)

    res = sub.add_parser("results", help="compute and write the files of data/results/ (what the book reads)")
    res.add_argument("--settings", choices=("full", "small"), default="full",
                     help="the paper's settings (data/results/) or the book's small ones (data/cache/results_small/)")
    res.add_argument("--only", nargs="+", default=None, metavar="NAME",
                     help="only these results (step names such as table_ii, or file names such as tsne.json)")
    res.set_defaults(func=_results)
    return ap


def _results(args: argparse.Namespace) -> int:
    from .report.results import build_all

    build_all(args.settings, only=args.only, log=lambda line: print(line, flush=True))
    return 0


def main(argv: list[str] | None = None) -> int:
    """Entry point; returns the exit status."""
    args = parser().parse_args(argv)
    try:
        return args.func(args)
    except (ValueError, FileNotFoundError, ModuleNotFoundError, AttributeError, KeyError, OSError, RuntimeError) as exc:
        msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        print(f"vpush {args.cmd}: error: {msg}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
