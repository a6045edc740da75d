"""The results of the policy's own chapters that no decoding makes: the engineered controller's
evaluation (:func:`wbc_eval`, chapter III-C), the capturability bounds (:func:`capturability`,
chapter II), the t-SNE of Fig. 7 (:func:`tsne`) and Fig. 1's trials (:func:`fig1`). Each writes one
file of ``data/results/`` atomically with provenance; :mod:`.results` registers them as steps."""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

from ..paths import CACHE, relative, require, resolve
from .book_settings import Settings, policy_trials

__all__ = ["N_STEPS", "wbc_eval", "capturability", "tsne", "fig1"]

#: The step counts of the capturability bounds (chapter II).
N_STEPS = (0, 1, 2, 4, 50)

def wbc_eval(s: Settings) -> Path:
    """``wbc_eval.json``: the engineered controller's max impulse in four directions and the 108 N s
    shin push (:func:`vpush_lib.control.controller.evaluate_controller`)."""
    from ..control.controller import evaluate_controller

    out = s.results / "wbc_eval.json"
    out.parent.mkdir(parents=True, exist_ok=True)
    evaluate_controller(tol_ns=s.tol_ns, out=str(out), progress=False)
    return out


def capturability(s: Settings) -> Path:
    """``capturability.json``: the LIP's N-step bound on the impulse (step optimiser's limits and
    hip-roll reach), beside the measured max impulses (policy, PD hold, and the engineered
    controller where ``wbc_eval.json`` of the same results folder exists)."""
    from ..control import capturability as cap
    from ..envs.push_env import EnvConfig, ValkyriePushEnv
    from ..provenance import provenance, write_json

    ev_path = require(Path(resolve(s.policy)) / "evaluation.json")
    ev = json.loads(ev_path.read_text())
    env = ValkyriePushEnv(EnvConfig(sense_hz=100.0, ground_truth=False))
    try:
        env.reset(seed=0)
        models = {"step optimiser's limits": cap.from_env(env),
                  "hip-roll reach": cap.from_env(env, kinematic_reach=True)}
    finally:
        env.close()
    bounds = {name: cap.bounds_table(m, N_STEPS) for name, m in models.items()}
    measured = {"policy": {d: v["policy"] for d, v in ev["max_impulse_ns"].items()},
                "PD hold": {d: v["pd_baseline"] for d, v in ev["max_impulse_ns"].items()}}
    wbc_path = s.results / "wbc_eval.json"
    if wbc_path.is_file():
        measured["engineered controller (WBC)"] = json.loads(wbc_path.read_text())["max_impulse_ns"]
    gait = []
    if s.side_push_probe:  # how the policy goes past the bound sideways: its steps, hops and crossings
        from ..learning import policies
        from ..learning.evaluate import eval_env
        from ..learning.quality import side_push_gait

        pol = policies.load(str(resolve(s.policy)))
        penv = eval_env(pol)
        try:
            side = {d: max(b[d][N_STEPS[-1]] for b in bounds.values()) for d in ("left", "right")}
            impulses = sorted({round(side["left"] / 10) * 10, measured["policy"]["left"]})
            gait = side_push_gait(pol, penv, impulses, direction_deg=90.0, seeds=3)
        finally:
            penv.close()
    return write_json(s.results / "capturability.json", provenance(
        {"n_steps": list(N_STEPS), "evaluation": relative(ev_path)}, seed=0,
        models={name: vars(m) for name, m in models.items()},
        bounds={name: {d: {str(n): v for n, v in r.items()} for d, r in b.items()} for name, b in bounds.items()},
        measured=measured, policy_side_push_gait=gait))


def tsne(s: Settings) -> Path:
    """``tsne.json`` (Fig. 7): points per strategy, silhouettes, neighbourhood purity; the embedding
    itself goes to ``data/cache/tsne_<hash>.parquet``, named in the file (``embedding``)."""
    import pandas as pd

    from ..decoding.tsne import embed
    from ..provenance import provenance, write_json
    from ..trials.rollouts import read_trials

    path = policy_trials(s)
    emb = embed(read_trials(path), max_points=s.max_points, perplexity=s.perplexity, seed=s.seed)
    key = hashlib.sha256(f"{path.name}|{s.max_points}|{s.perplexity}|{s.seed}".encode()).hexdigest()[:16]
    emb_path = CACHE / f"tsne_{key}.parquet"
    emb_path.parent.mkdir(parents=True, exist_ok=True)
    rows = emb.rows[["trial_id", "impulse_ns", "t"]].reset_index(drop=True)
    table = rows.assign(x=emb.xy[:, 0], y=emb.xy[:, 1], label=emb.labels)
    tmp = emb_path.with_suffix(".tmp.parquet")
    table.to_parquet(tmp, index=False)
    tmp.replace(emb_path)
    counts = pd.Series(emb.labels).value_counts()
    return write_json(s.results / "tsne.json", provenance(
        {"n_trials": s.n_trials, "max_points": s.max_points, "perplexity": s.perplexity, "trials": relative(path)},
        seed=s.seed, points=counts.to_dict(), silhouette_embedding=emb.silhouette,
        silhouette_activations=emb.silhouette_activations, silhouette_per_label=emb.silhouette_present,
        neighbour_purity_k10=emb.purity, embedding=relative(emb_path)))


def fig1(s: Settings) -> Path:
    """``fig1.json``: Fig. 1's trials, one survived trial per strategy label of the policy's trial
    set, the median impulse of its label (:func:`vpush_lib.report.snapshots.fig1_trials`); chapter
    II replays and renders them."""
    from ..provenance import provenance, write_json
    from ..trials.rollouts import read_trials
    from .snapshots import fig1_trials

    path = policy_trials(s)
    return write_json(s.results / "fig1.json", provenance({"trials": relative(path)}, seed=s.seed,
                                                          trials=fig1_trials(read_trials(path))))
