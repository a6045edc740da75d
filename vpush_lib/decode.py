"""``vpush decode``: the study's method as one command for any black-box balance policy.

Record the policy's behaviour under pushes (or read recorded trials), decode them with the study's
decoder (:mod:`vpush_lib.decoding.decoder`: ``t_f`` per trial in-sample, k-fold cross-validated R^2
per strategy and axis beside the one-``t_f`` null, Table II), and write a report. The output folder
appears only when everything succeeded (it is built beside the target and renamed). Recorded trials
(``--trials``) are read by :mod:`vpush_lib.human.loaders`, the velocities and accelerations the
decoder starts from differenced from positions low-passed at ``--cutoff-hz``
(:mod:`vpush_lib.human.filtering`), the scores against the positions as recorded; the cut-off is in
``provenance.json`` and in the source of every result file.

Output folder: the decoder's files in the schema of ``data/results/``
(:data:`vpush_lib.decoding.decoder.RESULT_FILES`: ``table_ii.json``, ``tf_models.json``,
``feasibility.json``, ``fig10.json``); the paper model's ``fits.parquet`` (in-sample ``t_f`` per
trial and axis) and ``cv.parquet`` (held-out rows), ``t_f_model.json`` (Fig. 9's two laws over the
start displacement), ``trials.parquet``, ``fig9.html/.png``, ``fig10.html/.png``,
``strategy_mix.html/.png``, ``report.md``, ``report.html``, ``provenance.json``, and for a policy's
rollouts ``gait.json`` (:func:`vpush_lib.decoding.gait.summarize`: touchdowns, hops and fast motion
against the cross-validated R^2). ``--models`` adds the MJMPC's rivals (PD, LQR, first order:
:mod:`vpush_lib.decoding.registry`), decoded on the same trials and folds, to ``table_ii.json``
(``rivals``) and ``report.md``; by default the MJMPC alone.
"""

from __future__ import annotations

import json
import os
import shutil
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from . import ENV_ID
from .errors import DecodingError, ParameterError
from .human.filtering import DEFAULT_CUTOFF_HZ, check_cutoff, cutoff_arg
from .origins import origins
from .provenance import provenance, write_json
from .settings import FULL

# The stages (simulator, torch, sklearn, plotly) are imported inside the functions that use them, as in
# cli.py: this module is on the top floor and importing it (``vpush decode --help``) stays light.

__all__ = ["DecodeConfig", "decode"]


@origins(
    paper=("n_trials", "impulse_range_ns"),  # Sec. III-A (vpush_lib.settings)
    study=("k", "sagittal_fraction", "pelvis_fraction", "duration_s", "cutoff_hz"),
    addition=("models",),  # the paper's footnote 1: the rival controllers, fitted the same way
    run=("seed", "n_jobs", "env_id", "max_impulse", "png"),
)
@dataclass
class DecodeConfig:
    """Settings of one decoding run (impulses in N s).

    A field with a ``"help"`` is an option of ``vpush decode`` (:mod:`vpush_lib.cli_options`); the
    others are listed, with their reason, in :data:`vpush_lib.cli.NOT_OPTIONS`.
    """

    n_trials: int = field(default=FULL.n_trials, metadata={"help": "number of pushes"})
    impulse_range_ns: tuple[float, float] = field(default=FULL.impulse_range_ns, metadata={
        "help": ("smallest impulse (N s)", "largest impulse (N s)"), "flag": ("impulse-min", "impulse-max")})
    seed: int = field(default=FULL.seed, metadata={"help": "random seed of the push draws and the folds"})
    k: int = field(default=FULL.k, metadata={"help": "folds of the cross-validation"})
    n_jobs: int = field(default=-1, metadata={"help": "local worker processes (-1: all cores)"})
    env_id: str = field(default=ENV_ID, metadata={"help": "gymnasium environment id"})
    sagittal_fraction: float = FULL.sagittal_fraction
    pelvis_fraction: float = FULL.pelvis_fraction  # pushes at the pelvis, close to the CoM (Sec. IV-A; CollectConfig)
    max_impulse: bool = field(default=True, metadata={"help": "skip the max-impulse bisection"})
    duration_s: float = FULL.duration_s
    png: bool = field(default=True, metadata={"help": "skip the figures' PNGs (kaleido starts a Chrome, about 9 s); "
                                                      "the HTML figures stay"})
    cutoff_hz: float = field(default=DEFAULT_CUTOFF_HZ, metadata={
        "help": "with --trials: cut-off (Hz) of the zero-lag Butterworth low-pass of the recorded positions before "
                "they are differentiated (Winter 2009's 6 Hz; 0 or none: raw differences; allowed 0.5 Hz up to "
                "below half the sample rate); the decoding is scored against the unfiltered positions",
        "type": cutoff_arg})
    models: tuple[str, ...] = field(default=("mjmpc",), metadata={
        "help": "decoders, comma-separated, of mjmpc, pd, lqr, first_order (vpush_lib.decoding.registry): with "
                "any rival, Table II's 'rivals' block compares them with the MJMPC on the same trials and folds"})

    def validate(self) -> None:
        from .decoding.registry import check_models

        if self.k < 2:
            raise ParameterError(f"k={self.k} out of range: allowed >= 2 folds")
        if self.n_trials < self.k:
            raise ParameterError(f"n_trials={self.n_trials} out of range: allowed >= k={self.k}")
        check_cutoff(self.cutoff_hz)  # against the sample rate once the recordings are read
        check_models(self.models)


def _check_env(env_id: str) -> None:
    import gymnasium as gym

    try:
        spec = gym.spec(env_id)
    except Exception as exc:  # noqa: BLE001 - gymnasium raises several kinds
        raise ParameterError(f"environment id {env_id!r} does not exist ({type(exc).__name__})") from exc
    if "vpush_lib.envs.push_env" not in str(spec.entry_point):
        raise ParameterError(f"environment {env_id!r} is not a vpush push-recovery environment")


def decode(policy_spec: str | os.PathLike | None, out: str | os.PathLike, cfg: DecodeConfig = DecodeConfig(),
           scheduler: str | None = None, trials: str | os.PathLike | None = None, progress: bool = True) -> Path:
    """Run the whole decoding and write ``out``; returns its path."""
    from .human import loaders as human
    from .learning import policies
    from .trials.rollouts import CollectConfig, collect, read_trials

    cfg.validate()
    out = Path(out)
    if out.exists():
        raise ParameterError(f"output folder {out} exists already; choose a new one")
    if trials is None:
        _check_env(cfg.env_id)
        policy = policies.load(None if policy_spec is None else str(policy_spec))  # fails early on a bad model
        source = {"policy": policy.name, "policy_digest": policy.digest}
    else:  # read first: a recording or a cut-off out of range writes nothing
        source = {"trials": str(trials), "cutoff_hz": cfg.cutoff_hz}
        recorded = human.load_recordings(trials, cutoff_hz=cfg.cutoff_hz)
    tmp = out.parent / f".{out.name}.partial-{os.getpid()}"
    shutil.rmtree(tmp, ignore_errors=True)
    tmp.mkdir(parents=True)
    try:
        if trials is not None:
            df = recorded
        else:
            ccfg = CollectConfig(n_trials=cfg.n_trials, impulse_range_ns=tuple(cfg.impulse_range_ns), seed=cfg.seed,
                                 n_jobs=cfg.n_jobs, sagittal_fraction=cfg.sagittal_fraction,
                                 pelvis_fraction=cfg.pelvis_fraction, duration_s=cfg.duration_s)
            path = collect(policy_spec, ccfg, out_dir=tmp / "cache", scheduler=scheduler, progress=progress)
            df = read_trials(path)
            os.replace(path, tmp / "trials.parquet")
            shutil.rmtree(tmp / "cache", ignore_errors=True)
        if trials is not None:
            df.to_parquet(tmp / "trials.parquet")
        from .decoding import decoder

        if trials is None:  # a simulated policy: z_f its standing CoM height (evaluation.json), else the nominal pose's
            from .learning.policy_facts import standing_com_height
            from .sim.stance import nominal_com_height

            z_f = standing_com_height(policy_spec) if policy_spec and Path(str(policy_spec)).is_dir() else None
            source["z_f_source"] = "standing CoM height (evaluation.json)" if z_f is not None else "nominal pose"
            params = decoder.DecoderParams(z_nominal_m=nominal_com_height() if z_f is None else z_f)
        else:  # recordings of people: the same decoder with a person's body
            from .human.body import human_decoder_params

            params = human_decoder_params(df)
        results = decoder.write_results(df, tmp, source, k=cfg.k, seed=cfg.seed, n_jobs=cfg.n_jobs,
                                        params=params, progress=progress, models=cfg.models)
        res = results["paper_model"]
        if res is None:
            raise DecodingError(f"the paper model could not be decoded: {results['errors']}")
        for name, frame in (("fits", res["fits"]), ("cv", res["cv"])):
            frame = frame.copy()
            frame.attrs = {}  # the thresholds and the noise floor are in table_ii.json
            frame.to_parquet(tmp / f"{name}.parquet")
        laws = results["tf_models"]["paper_model"]
        write_json(tmp / "t_f_model.json", {a: laws[a]["start_displacement"] for a in ("x", "z")})
        extra: dict[str, Any] = {}
        if trials is None and cfg.max_impulse:
            extra["max_impulse_ns"] = _max_impulse(policy)
        _report(tmp, df, res, laws, source, extra, cfg,
                rivals=decoder.rivals_block(results["rivals"]) if "rivals" in results else None)
        if trials is None:  # recordings carry no foot contacts (the loader marks both feet down)
            from .decoding import gait

            write_json(tmp / "gait.json", provenance({"cutoff_hz": 2.0, **source}, seed=cfg.seed, **gait.survival(df),
                                                     summary=gait.summarize(gait.view(df, res["cv"]))))
        settings = {**asdict(cfg), "cutoff_hz": cfg.cutoff_hz if trials is not None else None}  # recordings only
        write_json(tmp / "provenance.json", provenance(settings, seed=cfg.seed, **source, **extra))
        os.replace(tmp, out)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return out


def _max_impulse(pol) -> dict[str, float]:
    """The max pelvis impulse (N s) of the loaded policy ``pol`` per direction, in its preset's evaluation environment."""
    from .learning.evaluate import max_impulse
    from .learning.presets import get_preset
    from .sim.pushes import DIRECTIONS

    env = get_preset(pol.preset).eval_env(pol)
    try:
        return {d: max_impulse(pol, env, deg, seeds=1, tol_ns=10.0) for d, deg in DIRECTIONS.items()}
    finally:
        env.close()


def _save(figs: dict, folder: Path, png: bool = True) -> dict[str, list[str]]:
    """Each figure of ``figs`` (name -> plotly figure) as ``<name>.html`` and, with ``png``,
    ``<name>.png`` in ``folder``: ``{name: [its files]}``. The PNGs in one batch
    (``plotly.io.write_images``: one browser for all, a third of the time of one ``write_image``
    each); where the export fails (kaleido needs a Chrome), ``<name>.png.txt`` says why and the HTML
    stands alone."""
    import plotly.io as pio

    from .report.plots import html

    files = {}
    for name, fig in figs.items():
        (folder / f"{name}.html").write_text(f"<html><body>{html(fig)}</body></html>")
        files[name] = [f"{name}.html"]
    if not png:
        return files
    try:
        pio.write_images(list(figs.values()), [str(folder / f"{name}.png") for name in figs])
        for name in figs:
            files[name].append(f"{name}.png")
    except Exception as exc:  # noqa: BLE001 - PNG export needs kaleido and a Chrome; HTML always works
        for name in figs:
            (folder / f"{name}.png.txt").write_text(f"PNG export unavailable: {exc}\n")
    return files


def _report(tmp: Path, df: pd.DataFrame, res: dict, laws: dict, source: dict, extra: dict, cfg: DecodeConfig,
            rivals: dict | None = None) -> None:
    """``report.md`` / ``report.html`` and the figures of a decoding ``res`` (the paper model's) of ``df``;
    with ``rivals`` (Table II's block, :func:`vpush_lib.decoding.outputs.rivals_block`), its table."""
    import plotly.express as px

    from .decoding import decoder
    from .report import plots
    from .trials.strategies import COLORS, STRATEGIES, calibrate, label_trials

    tf = json.loads((tmp / "tf_models.json").read_text())["paper_model"]
    figs = {"fig9": plots.fig9_models(tf, "start_displacement",
                                      "Fig. 9: in-sample t_f over the start displacement, the laws the CV uses")}
    cv = res["cv"]
    by_id = {tr.start.trial_id: tr for tr in res["trials"]}
    curves = []
    wide = cv.pivot_table(index="trial_id", columns="axis", values=["t_f_cv", "r2_cv"], aggfunc="first")
    if not all(("t_f_cv", a) in wide.columns for a in decoder.AXES):
        cv = cv.iloc[:0]  # no trial held out on both axes (one axis under the noise floor throughout): no curves
    wide = wide.dropna()
    for strategy, g in cv[cv.axis == "x"].groupby("strategy"):
        ids = [i for i in g["trial_id"] if i in wide.index]
        if not ids:
            continue
        tid = decoder.median_trial(wide.loc[ids, ("r2_cv", "x")])  # the strategy's median held-out trial in x
        tr = by_id[tid]
        t = tr.start.dt * np.arange(tr.start.n)
        for axis in decoder.AXES:
            y_hat = decoder.plan(tr.start, axis, float(wide.loc[tid, ("t_f_cv", axis)]), res["params"])
            curves += [dict(t=t, axis=axis, row="position", y=y_hat, strategy=strategy, source="mjmpc"),
                       dict(t=t, axis=axis, row="position", y=tr.y(axis), strategy=strategy, source="policy")]
    figs["fig10"] = plots.trajectories(curves, "Fig. 10 style: decoded MJMPC at its cross-validated t_f solid, "
                                               "recording dashed", rows=("position",), units=("m",))
    trial = df.groupby("trial_id").first()
    trial["strategy"] = label_trials(df, calibrate(df))
    trial["bin"] = (trial["impulse_ns"] // 15) * 15
    mix = trial.groupby(["bin", "strategy"]).size().rename("trials").reset_index()
    figs["strategy_mix"] = px.bar(mix, x="bin", y="trials", color="strategy", color_discrete_map=COLORS,
                                  category_orders={"strategy": list(STRATEGIES)},
                                  labels={"bin": "impulse (N s)"}, title="Strategy mix against impulse")
    files = _save(figs, tmp, cfg.png)
    table = res["table"]
    cols = ("in_sample", "cross_validated", "null_constant_t_f")
    lines = ["# Decoding report", "", f"Source: {json.dumps(source)}", "",
             f"Trials: {trial.shape[0]}, surviving and decoded: {len(res['trials'])}, k = {cfg.k}, seed = {cfg.seed}",
             "", "## Table II: mean R^2 of the decoded controller (table_ii.json, paper_model)", "",
             "In-sample / cross-validated (t_f from the other folds' law) / null (one constant t_f per axis); "
             "n held-out trials.", "",
             "| axis | " + " | ".join((*STRATEGIES, "total")) + " |", "|---" * (len(STRATEGIES) + 2) + "|"]

    def cell(c):
        return "-" if not c["n"] else " / ".join(f"{c[k]['mean']:.3f}" for k in cols) + f" (n={c['n']})"

    for ax in decoder.AXES:
        lines.append(f"| {ax.upper()} | " + " | ".join(cell(table[ax][s]) for s in (*STRATEGIES, "total")) + " |")
    floor = res.get("noise_floor_m", {})
    if floor:
        lines += ["", "Trials whose peak CoM displacement stays below the noise floor (m) "
                  + ", ".join(f"{a}: {v:.4f}" for a, v in floor.items()) + " are left out: "
                  + ", ".join(f"{a}: {table[a]['below_noise_floor']}" for a in decoder.AXES) + "."]
    if rivals:
        lines += ["", "## MJMPC against rivals (table_ii.json, rivals)", "",
                  "Cross-validated R^2 of all held-out trials, pooled (1 - sum SSE / sum SST) / median / mean; "
                  "each model fitted, folded and scored on the same trials and folds.", "",
                  "| model | parameter | X | Z |", "|---|---|---|---|"]
        for name, c in rivals["cross_validated"].items():
            par = rivals["parameters"].get(name, {})

            def reading(t):
                return "-" if not t["n"] else " / ".join("-" if t[r] is None else f"{t[r]:.3f}"
                                                          for r in ("pooled", "median", "mean")) + f" (n={t['n']})"

            lines.append(f"| {name} | {par.get('parameter', '-')} ({par.get('unit', '')}) | "
                         + (" | ".join(reading(c[a]["total"]) for a in decoder.AXES) if c else "failed | failed") + " |")
    if "max_impulse_ns" in extra:
        lines += ["", "## Max impulse survived (N s, pelvis)", ""]
        lines += [f"- {d}: {v:.0f}" for d, v in extra["max_impulse_ns"].items()]
    lines += ["", "## Figures", ""] + [f"- {name}: " + ", ".join(f) for name, f in files.items()]
    md = "\n".join(lines) + "\n"
    (tmp / "report.md").write_text(md)
    body = "".join(f"<h2>{n}</h2>{plots.html(f)}" for n, f in figs.items())
    (tmp / "report.html").write_text("<html><head><meta charset='utf-8'><title>vpush decode</title></head><body>"
                                     f"<pre>{md}</pre>{body}</body></html>")
