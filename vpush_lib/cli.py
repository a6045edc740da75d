"""Command line: ``vpush train | evaluate | collect | fit | decode | results`` (also ``python -m vpush_lib``).

Every error from bad input ends with one line on stderr naming the problem and exit status 2.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

__all__ = ["REWARD_OPTIONS", "argv_is_cli", "parser", "main"]


# Each command imports its stage inside its function: ``vpush --help`` and ``import vpush_lib.cli`` load
# no simulator, torch or plotly (0.2 s), and a test may replace a stage's function (``trpo.train``).

#: ``vpush train`` options (argparse names) that set a :class:`vpush_lib.envs.push_env.RewardConfig` field.
REWARD_OPTIONS = {"feet_gate": "feet_gate_mps", "w_dcm": "w_dcm", "w_feet": "w_feet", "c_flight": "c_flight",
                  "w_smooth": "w_smooth", "k_rate": "k_rate", "k_rise": "k_rise"}


def _train(args: argparse.Namespace) -> int:
    from .learning.trpo import TrainConfig, train

    env = {"sense_hz": args.sense_hz, "episode_s": args.episode_s, "ground_truth": False,
           **{name: getattr(args, name) for name in ("action_filter_hz", "max_flight_s", "drop_prob", "drop_max_m",
                                                     "obs_noise_std")
              if getattr(args, name) is not None}}
    if args.reference_states is not None:
        env.update(reference_states=str(args.reference_states), reference_prob=args.reference_prob)
    cfg = TrainConfig(timesteps=args.timesteps, seed=args.seed, n_envs=args.n_envs,
                      checkpoint_every=args.checkpoint_every, max_hours=args.max_hours, env=env,
                      n_steps=args.n_steps, batch_size=min(256, args.n_steps * args.n_envs),
                      gamma=args.gamma, gae_lambda=args.gae_lambda, log_std_init=args.log_std_init,
                      start_impulse_ns=args.start_impulse, promote_rate=args.promote_rate,
                      reward={field: getattr(args, arg) for arg, field in REWARD_OPTIONS.items()
                              if getattr(args, arg) is not None},
                      log_std_joints=None if args.log_std_joints is None else
                      tuple(float(v) for v in args.log_std_joints.split(",")),
                      init_from=None if args.init_from is None else str(args.init_from),
                      pushes=_push_options(args), use_sde=args.use_sde, sde_sample_freq=args.sde_sample_freq)
    train(cfg, args.out, resume=args.resume, purpose=args.purpose, command=["vpush", "train", *sys.argv[2:]]
          if argv_is_cli() else None)
    return 0


def argv_is_cli() -> bool:
    """Whether ``sys.argv`` is this command line (and not, say, pytest's)."""
    return len(sys.argv) > 1 and sys.argv[1] == "train"


def _push_options(args: argparse.Namespace) -> dict:
    out = {}
    if args.push_min_fraction is not None:
        out["min_fraction"] = args.push_min_fraction
    if args.push_directions is not None:
        out["direction_centres_deg"] = tuple(float(v) for v in args.push_directions.split(","))
        out["direction_spread_deg"] = args.push_spread
    if args.push_links is not None:
        out["link_weights"] = {k: 1.0 for k in args.push_links.split(",")}
    return out


def _evaluate(args: argparse.Namespace) -> int:
    from .learning.evaluate import add_obs_noise, evaluate_policy_folder

    if args.noise_only:
        sweep = add_obs_noise(args.policy, out=args.out, noise_levels=args.noise_levels, seeds=args.seeds,
                              stance_s=args.noise_stance_s, diagnosis=args.noise_diagnosis)
        print(json.dumps({k: sweep[k] for k in ("levels", "survival_rate", "absorbed_up_to",
                                                "stands_where_pd_does")}, indent=2))
        return 0
    if args.noise_stance_s != 10.0 or args.noise_diagnosis:
        raise ValueError("--noise-stance-s, --noise-diagnosis: only with --noise-only")
    result = evaluate_policy_folder(args.policy, out=args.out, seeds=3 if args.seeds is None else args.seeds,
                                    tol_ns=args.tol_ns, noise_levels=args.noise_levels)
    print(json.dumps(result["max_impulse_ns"], indent=2))
    return 0


def _collect(args: argparse.Namespace) -> int:
    from .trials.rollouts import CollectConfig, collect

    cfg = CollectConfig(n_trials=args.n_trials, impulse_range_ns=(args.impulse_min, args.impulse_max),
                        seed=args.seed, n_jobs=args.n_jobs)
    if args.policy == "engineered":
        from .control.controller_trials import collect_controller

        if args.scheduler is not None:
            raise ValueError("--scheduler: the engineered controller's trials run on local processes only")
        path = collect_controller(cfg, out_dir=args.out)
    else:
        path = collect(args.policy, cfg, out_dir=args.out, scheduler=args.scheduler)
    print(path)
    return 0


def _fit(args: argparse.Namespace) -> int:
    from .decoding.fitting import fit_dataset

    result = fit_dataset(args.trials, k=args.k, seed=args.seed, out_dir=args.out)
    print(json.dumps(result["table"], indent=2))
    return 0


def _reference_states(args: argparse.Namespace) -> int:
    from .control.controller_trials import RecordConfig, record_reference_states

    cfg = RecordConfig(n_pushes=args.n_pushes, impulse_range_ns=(args.impulse_min, args.impulse_max),
                       window_s=args.window, seed=args.seed)
    print(record_reference_states(cfg, args.out))
    return 0


def _decode(args: argparse.Namespace) -> int:
    from .decode import DecodeConfig, decode

    cfg = DecodeConfig(n_trials=args.n_trials, impulse_range_ns=(args.impulse_min, args.impulse_max),
                       seed=args.seed, k=args.k, n_jobs=args.n_jobs, env_id=args.env_id,
                       max_impulse=not args.no_max_impulse)
    decode(args.policy, args.out, cfg, scheduler=args.scheduler, trials=args.trials)
    print(args.out)
    return 0


def parser() -> argparse.ArgumentParser:
    """The argument parser (every option documents its unit)."""
    ap = argparse.ArgumentParser(prog="vpush", description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="cmd", required=True)

    t = sub.add_parser("train", help="train the TRPO push-recovery policy")
    t.add_argument("--out", type=Path, default=Path("data/policy"), help="checkpoint folder")
    t.add_argument("--timesteps", type=int, default=1_500_000, help="total policy steps (25 Hz)")
    t.add_argument("--seed", type=int, default=0)
    t.add_argument("--n-envs", type=int, default=1, help="environments (processes when > 1)")
    t.add_argument("--n-steps", type=int, default=2048, help="policy steps per env per TRPO update")
    t.add_argument("--gamma", type=float, default=0.99, help="discount per policy step (the authors' lab: 0.95)")
    t.add_argument("--gae-lambda", type=float, default=0.95, help="GAE lambda")
    t.add_argument("--log-std-init", type=float, default=-3.0,
                   help="initial log std of the Gaussian policy (action units; 1 unit = 0.5 rad)")
    t.add_argument("--start-impulse", type=float, default=20.0, help="first curriculum level (N s)")
    t.add_argument("--promote-rate", type=float, default=0.8,
                   help="survival rate over the curriculum window that raises the level")
    t.add_argument("--feet-gate", type=float, default=None,
                   help="ask for still feet only while the CoM is slower than about this (m/s)")
    t.add_argument("--w-dcm", type=float, default=None,
                   help="weight of the capture-point-over-the-feet reward term (0 or unset: off)")
    t.add_argument("--reference-states", default=None,
                   help="a .npz of `vpush reference-states`: start some episodes mid-recovery (RSI)")
    t.add_argument("--reference-prob", type=float, default=0.3,
                   help="share of episodes started from --reference-states")
    t.add_argument("--w-feet", type=float, default=None,
                   help="weight of the still-feet reward term (default 0.15; 0: off, as in the paper)")
    t.add_argument("--c-flight", type=float, default=None,
                   help="penalty per policy step with both feet off the ground (default 0: off, as in the paper)")
    t.add_argument("--w-smooth", type=float, default=None,
                   help="weight of the slowly-changing-joint-target reward term (default 0: off, as in the paper)")
    t.add_argument("--k-rate", type=float, default=None,
                   help="quadratic penalty per rad^2 of joint-target change per policy step (default 0: off, as in the paper)")
    t.add_argument("--k-rise", type=float, default=None,
                   help="quadratic penalty per (m/s)^2 of upward CoM velocity per policy step (default 0: off, as in the paper)")
    t.add_argument("--max-flight-s", type=float, default=None,
                   help="end an episode as failed once both feet are off the ground longer than this (s; default: off)")
    t.add_argument("--drop-prob", type=float, default=None,
                   help="share of episodes started in the air, at rest, without a push (default: 0, as in the paper)")
    t.add_argument("--drop-max-m", type=float, default=None,
                   help="drop starts fall from U(0, this] m above the ground (default 0.55, the drop of Sec. II-C)")
    t.add_argument("--action-filter-hz", type=float, default=None,
                   help="low-pass the joint targets at the policy rate with this cut-off (Hz; default: off, as in the paper)")
    t.add_argument("--log-std-joints", default=None,
                   help="comma list of log stds: torso then one leg (hip roll, hip pitch, knee, ankle pitch, ankle roll), or 11")
    t.add_argument("--push-min-fraction", type=float, default=None,
                   help="draw impulses from [fraction x level, level] (default: [0, level])")
    t.add_argument("--push-directions", default=None,
                   help="comma list of force directions (deg, 0 = forward, 90 = left); default: all around")
    t.add_argument("--push-spread", type=float, default=30.0, help="spread around each --push-directions entry (deg)")
    t.add_argument("--push-links", default=None, help="comma list of links pushed, equally likely (default: pelvis 0.7, torso 0.3, as in the paper)")
    t.add_argument("--init-from", type=Path, default=None,
                   help="policy folder whose weights and normaliser start a new run")
    t.add_argument("--sense-hz", type=float, default=100.0, help="observation sampling rate (Hz)")
    t.add_argument("--episode-s", type=float, default=5.0, help="episode length (s)")
    t.add_argument("--checkpoint-every", type=int, default=50_000, help="policy steps between checkpoints")
    t.add_argument("--max-hours", type=float, default=None, help="stop (and checkpoint) after this wall time (h)")
    t.add_argument("--resume", action="store_true", help="continue from the checkpoint in --out")
    t.add_argument("--obs-noise", dest="obs_noise_std", type=float, default=None,
                   help="std of Gaussian noise on each raw observation channel in training (its units; default 0)")
    t.add_argument("--use-sde", action="store_true",
                   help="state-dependent exploration (gSDE): noise that is a function of the state, not white")
    t.add_argument("--sde-sample-freq", type=int, default=-1,
                   help="with --use-sde: redraw the exploration matrix every this many steps (-1: once per rollout)")
    t.add_argument("--purpose", default=None, help="why this run is made (recorded in the run registry, run.json)")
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
    e.add_argument("--noise-stance-s", type=float, default=10.0,
                   help="unpushed stance of the noise sweep (s); only with --noise-only")
    e.add_argument("--noise-diagnosis", action="store_true",
                   help="with --noise-only: also which channels' noise fells the policy (obs_noise.diagnosis)")
    e.set_defaults(func=_evaluate)

    for name, helptext in (("collect", "collect push trials as Parquet"), ("decode", "collect, fit and report")):
        c = sub.add_parser(name, help=helptext)
        c.add_argument("policy", nargs="?", default=None,
                       help="policy folder, SB3 model .zip, 'pd', or module:callable (obs -> action)"
                       + ("; 'engineered' for the MJMPC + QP controller" if name == "collect" else ""))
        c.add_argument("--out", type=Path, required=(name == "decode"), default=Path("data/trials"),
                       help="output folder")
        c.add_argument("--n-trials", type=int, default=2000, help="number of pushes")
        c.add_argument("--impulse-min", type=float, default=0.0, help="smallest impulse (N s)")
        c.add_argument("--impulse-max", type=float, default=210.0, help="largest impulse (N s)")
        c.add_argument("--seed", type=int, default=0)
        c.add_argument("--n-jobs", type=int, default=-1, help="local worker processes (-1: all cores)")
        c.add_argument("--scheduler", default=None, help="Dask scheduler address (instead of local joblib)")
        if name == "decode":
            c.add_argument("--k", type=int, default=5, help="folds of the cross-validation")
            c.add_argument("--env-id", default="vpush/ValkyriePush-v0", help="gymnasium environment id")
            c.add_argument("--trials", type=Path, default=None,
                           help="folder of recorded trials (human loader formats) instead of a policy")
            c.add_argument("--no-max-impulse", action="store_true", help="skip the max-impulse bisection")
        c.set_defaults(func=_collect if name == "collect" else _decode)

    f = sub.add_parser("fit", help="fit t_f per trial and cross-validate R^2 (Table II)")
    f.add_argument("trials", type=Path, help="trial Parquet file or folder")
    f.add_argument("--k", type=int, default=5, help="folds")
    f.add_argument("--seed", type=int, default=0)
    f.add_argument("--out", type=Path, default=None, help="output folder for the fit results")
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
