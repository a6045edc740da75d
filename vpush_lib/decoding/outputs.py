"""What a decoding writes: Table II, Fig. 9's laws, the inverted pendulum's feasibility and Fig. 10
(:data:`RESULT_FILES`, the same in ``data/results/`` and in a ``vpush decode`` folder)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pandas as pd
from sklearn.model_selection import KFold

from ..errors import InputError, ParameterError
from ..provenance import provenance, write_json
from ..trials.strategies import STRATEGIES, calibrate, label_trials
from . import feasibility as ip
from .diagnostics import link_split
from .fit import decode_frame, decode_other_set
from .model import plan, plan_x_many, recorded_rest
from .params import DecoderParams
from .registry import check_models, decoder
from .scores import AXES
from .tf_law import fit_tf_model
from .trial import Trial

__all__ = ["write_decoding", "paths_and_wrenches", "feasibility", "fig10_curves", "median_trial", "tf_models", "PAPER_TABLE_II",
           "RESULT_FILES", "rivals_block", "write_results"]


def write_decoding(res: dict, path, source: str, k: int = 5, seed: int = 0,
                   params: DecoderParams = DecoderParams(), **extra) -> dict:
    """Write a :func:`decode_frame` result as JSON with provenance: Table II (in-sample,
    cross-validated and null R^2 per strategy), the ``t_f`` law on all trials per axis, the noise
    floor and ``source`` (what was decoded). Returns the written record."""
    from dataclasses import asdict


    laws = {a: None if m is None else {"kind": m.kind, "coef": [float(c) for c in m.coef], "knot": float(m.knot),
                                       "abscissa": "start_displacement_m"} for a, m in res["law"].items()}
    rec = provenance({"k": k, "decoder": asdict(params)}, seed=seed, source=source, table=res["table"],
                     t_f_law=laws, noise_floor_m=res["noise_floor_m"], n_trials_decoded=len(res["trials"]),
                     **extra)
    write_json(path, rec)
    return rec


def paths_and_wrenches(tr: Trial, t_x: float, t_z: float, params: DecoderParams) -> dict:
    """The decoded plan at ``t_x``, ``t_z`` (s) (``"mjmpc"``; pivot: the model's support centre) and the
    recording (``"policy"``; pivot: the recorded CoP) of one trial, each as ``(series, wrench)``:
    ``series`` holds ``x`` (m along the push from the pre-push pose), ``z`` (m), their velocities
    ``xdot``, ``zdot`` (m/s, central differences at the sample rate) and the inverted pendulum's
    required kick ``force`` (N) and pivot ``torque`` (N m) (:func:`~.feasibility.required_wrench`,
    accelerations by second differences), ``wrench`` the :class:`~.feasibility.Wrench`."""
    dt = tr.start.dt
    if params.x_f_source == "step_optimiser":
        (x,), (piv,) = plan_x_many(tr.start, [t_x], params, support=True)
    else:
        x, piv = plan(tr.start, "x", t_x, params, recorded_rest(tr, "x", params)), np.zeros(tr.start.n)
    z = plan(tr.start, "z", t_z, params, recorded_rest(tr, "z", params))
    out = {}
    for source, (xs, zs, pv) in (("mjmpc", (x, z, piv)),
                                 ("policy", (tr.x, tr.z, tr.cop if tr.cop is not None else np.zeros_like(tr.x)))):
        vx, vz = np.gradient(xs, dt), np.gradient(zs, dt)
        w = ip.required_wrench(xs, zs, np.gradient(vx, dt), np.gradient(vz, dt), pivot_x=np.nan_to_num(pv),
                               mass=params.mass_kg)
        out[source] = ({"x": xs, "xdot": vx, "force": w.force, "z": zs, "zdot": vz, "torque": w.torque}, w)
    return out


def feasibility(res: dict, params: DecoderParams = DecoderParams(), f_max: float | None = None,
                tau_max: float | None = None) -> dict:
    """Inverted-pendulum feasibility (Fig. 10, :mod:`vpush_lib.decoding.feasibility`) of every held-out
    trial of a :func:`decode_frame` result: the decoded plan with its cross-validated ``t_f``
    (``"mjmpc"``; pivot: the model's support centre) and the recording (``"policy"``; pivot: the
    recorded CoP; accelerations by second differences of the 25 Hz positions). Per strategy and in
    total: peak kick force (N), lowest kick force (N; below 0 the leg would pull), peak |pivot
    torque| (N m), and the share of trials with ``0 <= F <= f_max`` and ``|tau| <= tau_max``."""

    f_max = ip.F_MAX if f_max is None else f_max
    tau_max = ip.TAU_MAX if tau_max is None else tau_max
    cv = res["cv"]
    if cv.empty:  # no trial held out (too few above the noise floor)
        return {"limits": {"f_max_n": f_max, "tau_max_nm": tau_max}, "n_trials": 0, "mjmpc": {}, "policy": {}}
    t_cv = {(int(r.trial_id), r.axis): float(r.t_f_cv) for r in cv.itertuples()}
    strat = {int(r.trial_id): r.strategy for r in cv.itertuples()}
    rows = []
    for tr in res["trials"]:
        tid = tr.start.trial_id
        if (tid, "x") not in t_cv or (tid, "z") not in t_cv:
            continue
        for source, (_, w) in paths_and_wrenches(tr, t_cv[(tid, "x")], t_cv[(tid, "z")], params).items():
            rows.append(dict(trial_id=tid, source=source, strategy=strat[tid], peak_force=float(w.force.max()),
                             min_force=float(w.force.min()), peak_torque=float(np.abs(w.torque).max()),
                             feasible=w.feasible(f_max, tau_max)))
    df = pd.DataFrame(rows, columns=["trial_id", "source", "strategy", "peak_force", "min_force", "peak_torque",
                                     "feasible"])
    out = {"limits": {"f_max_n": f_max, "tau_max_nm": tau_max}, "n_trials": int(df["trial_id"].nunique())}
    for source in ("mjmpc", "policy"):
        d = df[df["source"] == source]
        out[source] = {}
        for s in (*STRATEGIES, "total"):
            sel = d if s == "total" else d[d["strategy"] == s]
            out[source][s] = {"n": int(len(sel))} if len(sel) == 0 else {
                "n": int(len(sel)), "peak_force_n": float(sel["peak_force"].max()),
                "min_force_n": float(sel["min_force"].min()), "peak_torque_nm": float(sel["peak_torque"].max()),
                "share_feasible": float(sel["feasible"].mean())}
    return out


def median_trial(r2_x: pd.Series) -> int:
    """The median trial of a strategy, by its cross-validated x R^2 (``r2_x``: R^2 by trial id): the
    lower median of the sorted values (index ``(n - 1) // 2``, ties kept in trial order), so that an
    even count picks one trial, the same for ``fig10.json`` and ``report.md``."""
    if not len(r2_x):
        raise ParameterError("median_trial: no trial to pick from (allowed: at least one)")
    ranked = r2_x.sort_values(kind="mergesort")
    return int(ranked.index[(len(ranked) - 1) // 2])


def fig10_curves(res: dict, params: DecoderParams = DecoderParams()) -> dict:
    """Fig. 10's curves: per strategy, the held-out trial whose cross-validated x R^2 is the
    strategy's median, as the policy recorded it and as the decoded MJMPC runs it with its
    cross-validated ``t_f`` (nothing fitted to the trial): x (m, along the push, from the pre-push
    pose) and z (m) with their velocities (m/s, central differences at the sample rate), and the
    inverted pendulum's required kick force (N) and pivot torque (N m) (:func:`feasibility`'s
    pivots). Returns ``{"strategies": {s: {"trial_id", "impulse_ns", "direction_deg", "t_f_cv_s":
    {"x", "z"}, "r2_cv": {"x", "z"}, "t": [...], "policy": {...}, "mjmpc": {...}}}}`` with the
    series ``x, xdot, force, z, zdot, torque`` (lists) under each source; ``t`` is s after the
    start sample."""
    cv = res["cv"]
    out: dict = {"strategies": {}}
    if cv.empty:
        return out
    by_id = {t.start.trial_id: t for t in res["trials"]}
    wide = cv.pivot_table(index="trial_id", columns="axis", values=["t_f_cv", "r2_cv"], aggfunc="first")
    if not all((c, a) in wide.columns for c in ("t_f_cv", "r2_cv") for a in AXES):
        return out  # no trial held out on both axes (one axis below the noise floor throughout)
    wide = wide.dropna()
    strat = cv.drop_duplicates("trial_id").set_index("trial_id")["strategy"]
    for s in STRATEGIES:
        ids = [i for i in wide.index if strat.get(i) == s]
        if not ids:
            continue
        tid = median_trial(wide.loc[ids, ("r2_cv", "x")])
        tr = by_id[tid]
        dt = tr.start.dt
        t_x, t_z = float(wide.loc[tid, ("t_f_cv", "x")]), float(wide.loc[tid, ("t_f_cv", "z")])
        series = {source: {k: list(map(float, v)) for k, v in ser.items()}
                  for source, (ser, _) in paths_and_wrenches(tr, t_x, t_z, params).items()}
        g = res["fits"]
        trial_row = g[g["trial_id"] == tid].iloc[0]
        out["strategies"][s] = {"trial_id": tid, "impulse_ns": float(tr.start.impulse_ns),
                                "direction_deg": float(np.degrees(np.arctan2(tr.start.u[1], tr.start.u[0]))) % 360.0,
                                "t_f_cv_s": {"x": t_x, "z": t_z},
                                "r2_cv": {"x": float(wide.loc[tid, ("r2_cv", "x")]),
                                          "z": float(wide.loc[tid, ("r2_cv", "z")])},
                                "strategy": str(trial_row["strategy"]),
                                "t": [float(i * dt) for i in range(tr.start.n)], **series}
    return out


def tf_models(res: dict, k: int = 5, seed: int = 0) -> dict:
    """Fig. 9's two laws of ``t_f``, piecewise-linear and quadratic, per axis: fitted on all trials
    above the noise floor over the start displacement (the abscissa the cross-validation uses) and
    over the peak recorded displacement (the paper's Fig. 9, descriptive: it reads each trial's
    future), with coefficients and the k-fold cross-validated RMSE of ``t_f`` (s); ``points``: per
    axis the per-trial ``t_f`` (s) with both abscissae (m), strategy and ``above_floor`` (Fig. 9's
    scatter)."""
    allfits = res["fits"]
    fits = allfits[allfits["kept"]]
    out: dict = {"points": {a: {c: [v.item() if hasattr(v, "item") else v for v in allfits.loc[allfits["axis"] == a, c]]
                                for c in ("trial_id", "t_f", "start_displacement", "peak_displacement", "strategy",
                                          "above_floor")} for a in AXES}}
    for axis in AXES:
        f = fits[fits["axis"] == axis]
        out[axis] = {}
        for abscissa in ("start_displacement", "peak_displacement"):
            d, t = f[abscissa].to_numpy(), f["t_f"].to_numpy()
            out[axis][abscissa] = {}
            for kind in ("piecewise", "quadratic"):
                if len(d) < max(3, k) or len(d) - int(np.ceil(len(d) / k)) < 3:  # every training fold >= 3
                    out[axis][abscissa][kind] = None
                    continue
                m = fit_tf_model(d, t, kind)
                err = []
                for tr_idx, te_idx in KFold(k, shuffle=True, random_state=seed).split(d):
                    mk = fit_tf_model(d[tr_idx], t[tr_idx], kind)
                    err += list(mk.predict(d[te_idx]) - t[te_idx])
                out[axis][abscissa][kind] = {"coef": [float(c) for c in m.coef], "knot": float(m.knot),
                                             "cv_rmse_s": float(np.sqrt(np.mean(np.square(err)))),
                                             "null_rmse_s": float(np.std(t)), "n": int(len(d))}
    return out


#: The paper's Table II (R^2 per strategy and total), for the side-by-side tables.
PAPER_TABLE_II = {"x": {"ankle": 0.97, "hip": 0.94, "toe": 0.93, "step": 0.96, "total": 0.95},
                  "z": {"ankle": 0.90, "hip": 0.91, "toe": 0.96, "step": 0.88, "total": 0.91}}
#: The files :func:`write_results` writes (the same in ``data/results/`` and in a ``vpush decode`` folder).
RESULT_FILES = ("table_ii.json", "tf_models.json", "feasibility.json", "fig10.json")


def rivals_block(results: dict) -> dict:
    """Table II's "MJMPC against rivals": ``results`` (model name -> its :func:`decode_frame` result,
    ``None`` where it failed), each model's cross-validated R^2 per axis and strategy (and total) in
    the three readings (mean +- std, median, pooled: :func:`~.scores.readings`) with ``n``, its
    open parameter and unit, and per axis and strategy the model of the highest pooled R^2
    (``best_pooled``). All models are fitted, folded and scored on the same trials and folds."""
    out: dict = {"models": list(results), "parameters": {}, "cross_validated": {}}
    for name, res in results.items():
        if res is None:
            out["cross_validated"][name] = None
            continue
        dec = res.get("decoder") or decoder(name, res["params"])
        out["parameters"][name] = {"parameter": dec.parameter, "unit": dec.unit, "law_in_log10": dec.log_law}
        out["cross_validated"][name] = {
            a: {s: {"n": res["table"][a][s]["n"], **res["table"][a][s][dec.held_out_name()]} for s in (*STRATEGIES, "total")}
            for a in AXES}
    best: dict = {}
    for a in AXES:
        best[a] = {}
        for s in (*STRATEGIES, "total"):
            got = {n: c[a][s].get("pooled") for n, c in out["cross_validated"].items() if c is not None}
            got = {n: v for n, v in got.items() if v is not None}
            best[a][s] = max(got, key=got.get) if got else None
    out["best_pooled"] = best
    return out


def write_results(df: pd.DataFrame, out_dir, source: dict, k: int = 5, seed: int = 0, n_jobs: int = 1,
                  z_nominal_m: float | None = None, progress: bool = False, off_com_df: pd.DataFrame | None = None,
                  off_com_source: str = "", decode=None, params: DecoderParams | None = None,
                  models=("mjmpc",), noise_floor_m: dict[str, float] | None = None) -> dict:
    """Decode ``df`` with the paper's model (cross-validated; ``paper_model``, eq. (5)'s ``t_f`` read as a
    fixed horizon, and ``paper_model_arrival_time``, read as the time of arrival at rest) and with
    the oracle ``x_f`` (named so),
    and write :data:`RESULT_FILES` into ``out_dir`` with provenance: Table II (in-sample,
    cross-validated, null and the paper's, per strategy, with the noise floor's drops, and the label
    thresholds of :func:`calibrate` with the label count over all trials), Fig. 9's
    ``t_f`` laws (:func:`tf_models`) and the inverted pendulum's feasibility (:func:`feasibility`)
    of the paper's model. With ``off_com_df`` (trials pushed off the CoM: torso, thighs, shins),
    Table II's ``paper_model_off_com``: those decoded with the paper model's law and nothing fitted
    to them (:func:`decode_other_set`), with :func:`link_split`. Returns ``{"paper_model": result,
    "paper_model_arrival_time": result, "oracle_x_f": result}`` (and ``"paper_model_off_com"``). ``decode``: a callable with
    :func:`decode_frame`'s signature that gives the decodings (e.g. from a cache). ``params``: the
    paper model's settings in place of ``DecoderParams(z_nominal_m=z_nominal_m)`` (the oracle's are
    the same with ``x_f_source="oracle"``). ``models`` (:data:`~.registry.MODELS`): with any rival of
    the MJMPC among them, Table II's ``rivals`` (:func:`rivals_block`): each rival decoded with the
    paper model's settings, beside the paper model (``"rivals"`` in the returned dict: name -> result).
    ``noise_floor_m`` (m per axis; e.g. from the policy's unpushed trials, ``source`` saying so): the
    floor every decoding uses, default each calibrated on ``df``'s pushes of at most 5 N s.
    The returned dict also holds ``"tf_models"`` (the laws of ``tf_models.json``, by variant) and
    ``"errors"`` (variant or rival -> why it failed), so that no caller reads back a file written here."""
    from dataclasses import asdict
    from pathlib import Path

    models = check_models(models)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    if params is None:
        params = DecoderParams(z_nominal_m=z_nominal_m)
        oracle = DecoderParams(z_nominal_m=z_nominal_m, x_f_source="oracle")
    else:  # a body of its own (e.g. a person's, vpush_lib.human.body)
        oracle = dataclasses.replace(params, x_f_source="oracle")
    variants = {"paper_model": params, "paper_model_arrival_time": dataclasses.replace(params, reading="arrival_time"),
                "oracle_x_f": oracle}
    results, errors = {}, {}
    for name, P in variants.items():
        try:
            results[name] = (decode_frame if decode is None else decode)(df, params=P, k=k, seed=seed,
                                                                           progress=progress, n_jobs=n_jobs,
                                                                           floor=noise_floor_m)
        except ValueError as exc:  # too few trials to fit or fold: said in the files, not hidden
            results[name], errors[name] = None, str(exc)
    meta = {"k": k, "decoders": {n: asdict(P) for n, P in variants.items()}}
    first = next((r for r in results.values() if r is not None), None)
    th = calibrate(df)
    labels = {"thresholds": asdict(th), "trials": {s: int(n) for s, n in label_trials(df, th).value_counts().items()}}
    pm = results["paper_model"]
    off_com = {}
    if off_com_df is not None and pm is not None:
        res_o = results["paper_model_off_com"] = decode_other_set(pm, off_com_df, n_jobs=n_jobs)
        off_com = {"paper_model_off_com": {
            "source": off_com_source, "n_trials": int(off_com_df["trial_id"].nunique()),
            "n_survived_decoded": len(res_o["trials"]), "table": res_o["table"],
            "link_split": link_split(res_o, off_com_df)}}
    rivals = {}
    if any(m != "mjmpc" for m in models):  # the paper model beside its rivals, on the same trials and folds
        fitted = {"mjmpc": pm}
        for name in (m for m in models if m != "mjmpc"):
            try:
                fitted[name] = decode_frame(df, k=k, seed=seed, params=params, progress=progress, n_jobs=n_jobs,
                                            decoder=decoder(name, params), floor=noise_floor_m)
            except ValueError as exc:
                fitted[name], errors[f"rival_{name}"] = None, str(exc)
        results["rivals"] = fitted
        rivals = {"rivals": rivals_block(fitted)}
    write_json(out / "table_ii.json", provenance(
        meta, seed=seed, **source, paper=PAPER_TABLE_II, n_trials=int(df["trial_id"].nunique()), strategy_labels=labels,
        n_survived_decoded=0 if first is None else len(first["trials"]),
        survived_share=_survived_share(df),
        noise_floor_m=None if first is None else first["noise_floor_m"], errors=errors,
        **{name: None if res is None else res["table"] for name, res in results.items() if name in variants},
        **off_com, **rivals))
    laws = {name: None if res is None else tf_models(res, k, seed) for name, res in results.items() if name in variants}
    write_json(out / "tf_models.json", provenance(meta, seed=seed, **source, errors=errors, **laws))
    write_json(out / "feasibility.json", provenance(meta, seed=seed, **source, errors=errors,
                                                    paper_model=None if pm is None else
                                                    feasibility(pm, variants["paper_model"])))
    write_json(out / "fig10.json", provenance(meta, seed=seed, **source, errors=errors,
                                              paper_model=None if pm is None else
                                              fig10_curves(pm, variants["paper_model"])))
    results["tf_models"], results["errors"] = laws, errors  # what the files hold, in memory for the caller
    return results


def _survived_share(df: pd.DataFrame) -> float:
    """The share of ``df``'s trials that survived (the trial table's ``survived`` column)."""
    if "survived" not in df.columns:
        raise InputError("the trial table has no 'survived' column: which trials survived is unknown")
    per_trial = df.groupby("trial_id")["survived"].all()
    return float(per_trial.mean()) if len(per_trial) else float("nan")
