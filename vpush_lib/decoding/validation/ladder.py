"""The decoder's validation ladder (``controller_decoding.json``): rung (a), the paper's closed loop
with a known ``t_f`` law (:mod:`.synthetic`); rung (b), the engineered controller's trials
(:mod:`vpush_lib.control.controller_trials`), and how each comes back; the discrimination rung,
the MJMPC against its rivals on trials of known controllers (:mod:`.discrimination`)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pandas as pd

from ...provenance import provenance, write_json
from ..diagnostics import link_split, loss_split, slip_split, touchdown_split
from ..fit import decode_frame, decode_other_set
from ..model import plan_x
from ..params import READINGS, DecoderParams
from ..scores import AXES, r2
from ..trial import decision_margin, push_window, start_displacement, trials_from_frame
from .discrimination import discrimination_rung
from .reference_trials import reference_trials
from .synthetic import closed_loop_trials

__all__ = ["dcm_reconstruction_error", "law_recovery", "t_f_recovery", "reference_rung", "write_validation"]


def dcm_reconstruction_error(n_trials: int = 60, seed: int = 1, noise_m: float = 1e-4,
                             params: DecoderParams = DecoderParams()) -> dict:
    """How well :func:`push_window` rebuilds the DCM between 25 Hz samples: the closed loop of
    :func:`vpush_lib.decoding.validation.synthetic.closed_loop_trials` recorded at ``control_dt`` without
    noise is the truth; every other sample of it, with ``noise_m`` (m) on the positions, is the
    record. Returns ``{"max": , "p99": , "median": , "n": }``: the error (m, largest over x and y)
    of ``c + v / omega`` at the control instants of the push windows, the basis of
    :attr:`DecoderParams.decision_resolution_m`."""
    fine, _ = closed_loop_trials(n_trials, seed=seed, dt=params.control_dt, noise_m=0.0)
    ratio = int(round(0.04 / params.control_dt))
    k = np.rint(fine["t"].to_numpy() / params.control_dt).astype(int)
    coarse = fine[k % ratio == 0].copy()
    rng = np.random.default_rng(seed)
    for col in ("com_x", "com_y", "com_z"):
        coarse[col] = coarse[col] + rng.normal(0.0, noise_m, len(coarse))
    omega = params.step.omega
    errs = []
    by_id = {tid: g.set_index(np.rint(g["t"].to_numpy() / params.control_dt).astype(int))
             for tid, g in fine.groupby("trial_id")}
    for tr in trials_from_frame(coarse):
        g = by_id[tr.start.trial_id]
        for t, c, v in zip(*push_window(tr.start, params)):
            row = g.loc[int(round(t / params.control_dt))]
            true = np.array([row["com_x"], row["com_y"]]) + np.array([row["com_vx"], row["com_vy"]]) / omega
            errs.append(float(np.max(np.abs(c + v / omega - true))))
    e = np.asarray(errs)
    return {"max": float(e.max()), "p99": float(np.percentile(e, 99)), "median": float(np.median(e)), "n": int(e.size)}



def law_recovery(res: dict, truth: pd.DataFrame, quantiles: tuple[float, float] = (0.1, 0.9)) -> dict:
    """How well a decoding of :func:`vpush_lib.decoding.validation.synthetic.closed_loop_trials` recovers the
    known ``t_f`` law: per axis, over the kept trials whose true abscissa (``d_x``, ``d_z``) lies in
    the ``quantiles`` range, ``|law(start displacement) - true t_f| / true t_f`` (the law fitted on all
    kept trials, :func:`decode_frame`'s ``law``): ``{"median", "max", "share_within_5pct", "n"}``."""
    t_true = truth.set_index("trial_id")
    by_id = {tr.start.trial_id: tr for tr in res["trials"]}
    params = res.get("params", DecoderParams())
    out = {}
    for axis in AXES:
        ids = res["fits"].loc[res["fits"]["kept"] & (res["fits"]["axis"] == axis), "trial_id"]
        d = t_true.loc[ids, "d_x" if axis == "x" else "d_z"]
        mid = d[(d >= d.quantile(quantiles[0])) & (d <= d.quantile(quantiles[1]))].index
        pred = np.array([float(np.ravel(res["law"][axis].predict(start_displacement(by_id[i].start, axis, params)))[0])
                         for i in mid])
        true = t_true.loc[mid, f"t_f_{axis}"].to_numpy()
        rel = np.abs(pred - true) / true
        out[axis] = {"median": float(np.median(rel)), "max": float(rel.max()),
                     "share_within_5pct": float(np.mean(rel <= 0.05)), "n": int(len(rel))}
    return out


def t_f_recovery(res: dict, truth: pd.DataFrame) -> dict:
    """How far the in-sample ``t_f`` of a decoding's kept fits lies from each trial's true ``t_f``
    (``truth``: ``trial_id``, ``t_f_x``, ``t_f_z``; s): per axis the median and largest absolute
    error, the median signed error (decoded less true) and the share within half a sample period."""
    t_true = truth.set_index("trial_id")
    out = {}
    for axis in AXES:
        f = res["fits"][res["fits"]["kept"] & (res["fits"]["axis"] == axis)]
        err = f["t_f"].to_numpy() - t_true.loc[f["trial_id"], f"t_f_{axis}"].to_numpy()
        half = 0.5 * res["trials"][0].start.dt if res["trials"] else float("nan")
        out[axis] = {"n": int(len(err)), "abs_error_median_s": float(np.median(np.abs(err))) if len(err) else None,
                     "abs_error_max_s": float(np.max(np.abs(err))) if len(err) else None,
                     "error_median_s": float(np.median(err)) if len(err) else None,
                     "share_within_half_sample": float(np.mean(np.abs(err) <= half + 1e-9)) if len(err) else None,
                     "half_sample_s": half}
    return out


def reference_rung(n_trials: int = 100, seed: int = 1, k: int = 5, fold_seed: int = 0,
                   base: DecoderParams = DecoderParams(), n_jobs: int = 1) -> dict:
    """Rung (a) from the independent generator (:func:`vpush_lib.decoding.validation.reference_trials.reference_trials`):
    per generated reading, its ``n_trials`` trials decoded with each reading of ``base``
    (:data:`READINGS`), each with its Table II, :func:`t_f_recovery` and :func:`law_recovery`:
    ``{generated: {decoded: {...}}}``, and the generator's ``truth`` ranges (s)."""
    out = {}
    for gen in READINGS:
        df, truth = reference_trials(n_trials, reading=gen, seed=seed)
        out[gen] = {"t_f_range_s": {a: [float(truth[f"t_f_{a}"].min()), float(truth[f"t_f_{a}"].max())] for a in AXES}}
        for rd in READINGS:
            res = decode_frame(df, k=k, seed=fold_seed, params=dataclasses.replace(base, reading=rd), n_jobs=n_jobs)
            out[gen][rd] = {"table": res["table"], "t_f_recovery": t_f_recovery(res, truth),
                            "t_f_law_relative_error": law_recovery(res, truth)}
    return out


def write_validation(controller_df: pd.DataFrame, path, controller_params: DecoderParams, k: int = 5,
                     seed: int = 0, source: str = "", n_synthetic: int = 60, controller_t_f_s: float | None = None,
                     sole_half_m: tuple[float, float] | None = None, diagnose=None,
                     off_com_df: pd.DataFrame | None = None, off_com_source: str = "",
                     off_com_tracking: dict | None = None, decode_b=None, n_reference: int = 100,
                     n_discrimination: int = 60, discrimination_measured: dict | None = None, n_jobs: int = 1) -> dict:
    """The decoder's validation ladder as JSON with provenance (``controller_decoding.json``):

    * ``rung_a``: ``n_synthetic`` trials of the paper's closed loop with a known ``t_f`` law
      (:func:`vpush_lib.decoding.validation.synthetic.closed_loop_trials`, seed 1, 0.1 mm noise), decoded, with
      ``missed_at_true_t_f``: the trials whose decoded plan at their own true ``t_f`` scores below
      0.99 and their :func:`decision_margin`; ``rung_a_x_start_push``: decoded from the known push;
    * ``rung_b``: the engineered controller's trials ``controller_df``, decoded with the model it
      implements (``controller_params``: ``vpush_lib.control.controller_trials.decoder_params(ctl)``), and
      ``rung_b_x_start_push`` / ``rung_b_x_start_end`` with the other starts (:data:`X_STARTS`);
    * ``rung_b_diagnosis``: median in-sample ``t_f`` in x (the controller's is ``t_f`` of its
      parameters), median in-sample R^2 per strategy and axis, and the median rest height against
      the target (m) of the trials with and without a step (a foot faster than 0.5 m/s);
      with ``sole_half_m`` (the QP's CoP rectangle, m) and ``controller_t_f_s`` (the controller's
      own ``t_f``), ``loss_split``: where the loss sits (:func:`loss_split`), and with the latter
      ``touchdown_split`` (:func:`touchdown_split`); ``slip_split``: the score of the trials in which a
      standing sole slid against the rest (:func:`slip_split`); with ``diagnose`` (a
      function of rung b's decoding, e.g. :func:`vpush_lib.control.controller_trials.loss_sources`,
      which runs the controller again beside its own plan), ``loss_sources``: its answer;
    * with ``off_com_df`` (the same controller's trials pushed off the CoM: torso, thighs, shins),
      ``rung_b_off_com``: those decoded with rung b's law and nothing fitted to them
      (:func:`decode_other_set`), its table and :func:`link_split`, and ``off_com_tracking`` (the
      caller's measure of how far the robot leaves its own plan after such pushes, e.g.
      :func:`vpush_lib.control.controller_trials.tracking_innovation`). Rung (b) is the pushes the
      model is for, on the pelvis (Sec. IV-A: the study's test pushes act close to the CoM); these
      are where it is not, reported beside it.
    * ``rung_a_reference``: rung (a) from the independent generator (:func:`reference_rung`,
      ``n_reference`` trials per reading), each reading's trials decoded with both readings;
    * ``rung_b_arrival_time``: rung (b) decoded with the other reading of eq. (5) (``reading=
      "arrival_time"``; rung (b) itself is the controller's own, the fixed horizon);
    * ``rung_discrimination`` (``n_discrimination`` trials per set; 0: left out): the MJMPC against
      its rivals on minimum-jerk, PD and LQR trials (:func:`~.discrimination.discrimination_rung`):
      which model won per set and axis, R^2 per model in three readings, and whether the MJMPC won
      where it must and lost where it must; with ``discrimination_measured`` (``{name: (trials,
      source)}``, e.g. the PD hold's own trials) those sets beside the synthetic ones.
    ``decode_b``: a callable giving rung b's decoding (:func:`decode_frame` of ``controller_df`` with
    ``controller_params``, ``k``, ``seed``), e.g. from a cache. ``n_jobs``: local processes for each
    decoding (-1: all cores; the figures do not depend on it). Returns the record."""
    syn, truth = closed_loop_trials(n_synthetic, seed=1)
    res_a = decode_frame(syn, k=k, seed=seed, n_jobs=n_jobs)
    res_ap = decode_frame(syn, k=k, seed=seed, params=DecoderParams(x_start="push"), n_jobs=n_jobs)
    res_b = (decode_frame(controller_df, k=k, seed=seed, params=controller_params, n_jobs=n_jobs) if decode_b is None
             else decode_b())
    res_bp = decode_frame(controller_df, k=k, seed=seed, params=dataclasses.replace(controller_params, x_start="push"),
                          n_jobs=n_jobs)
    res_e = decode_frame(controller_df, k=k, seed=seed, params=dataclasses.replace(controller_params, x_start="end"),
                         n_jobs=n_jobs)
    res_ba = decode_frame(controller_df, k=k, seed=seed,
                          params=dataclasses.replace(controller_params, reading="arrival_time"), n_jobs=n_jobs)
    kept_ba = res_ba["fits"][res_ba["fits"]["kept"]]
    t_true = truth.set_index("trial_id")["t_f_x"]
    missed = []  # rung (a) trials the default model misses at their true t_f, and how near the threshold
    for tr in res_a["trials"]:
        score = r2(tr.x, plan_x(tr.start, float(t_true.loc[tr.start.trial_id]), DecoderParams()))
        if score < 0.99:
            missed.append({"trial_id": tr.start.trial_id, "r2_at_true_t_f": score,
                           "decision_margin_m": decision_margin(tr.start)})
    kept = res_b["fits"][res_b["fits"]["kept"]]
    z_target = controller_params.z_nominal_m
    z_rest = {t.start.trial_id: float(np.mean(t.z[-5:])) - (t.start.z_f if z_target is None else z_target)
              for t in res_b["trials"]}
    fast = (controller_df[["left_foot_vx", "left_foot_vy"]].pow(2).sum(axis=1) > 0.25) | \
           (controller_df[["right_foot_vx", "right_foot_vy"]].pow(2).sum(axis=1) > 0.25)
    stepped = set(controller_df.loc[fast, "trial_id"].astype(int))
    diagnosis = {
        "in_sample_t_f_x_median_s": float(kept[kept["axis"] == "x"]["t_f"].median()),
        "in_sample_r2_median_by_strategy": {a: {s: float(v) for s, v in kept[kept["axis"] == a]
                                                .groupby("strategy")["r2_in_sample"].median().items()} for a in AXES},
        "z_rest_minus_target_m_median": {
            "stepped": float(np.median([v for i, v in z_rest.items() if i in stepped])) if stepped & set(z_rest) else None,
            "no_step": float(np.median([v for i, v in z_rest.items() if i not in stepped]))
            if set(z_rest) - stepped else None}}
    if sole_half_m is not None and controller_t_f_s is not None:
        diagnosis["loss_split"] = loss_split(res_b, controller_df, controller_params, controller_t_f_s, sole_half_m)
    if controller_t_f_s is not None:
        diagnosis["touchdown_split"] = {a: touchdown_split(res_b, controller_df, controller_params, controller_t_f_s, a)
                                        for a in AXES}
    diagnosis["slip_split"] = slip_split(res_b, controller_df)
    if diagnose is not None:
        diagnosis["loss_sources"] = diagnose(res_b)
    extra = {}
    if off_com_df is not None:
        res_o = decode_other_set(res_b, off_com_df, n_jobs=n_jobs)
        extra["rung_b_off_com"] = {"source": off_com_source, "n_trials": int(off_com_df["trial_id"].nunique()),
                                   "n_survived_decoded": len(res_o["trials"]),
                                   "table": res_o["table"], "link_split": link_split(res_o, off_com_df),
                                   "slip_split": slip_split(res_o, off_com_df), "tracking": off_com_tracking}
    rec = provenance({"k": k, "decoder": dataclasses.asdict(controller_params)}, seed=seed,
                     rung_a={"source": f"closed_loop_trials({n_synthetic}, seed=1): the paper's closed loop from rest "
                                       "through a known push, 0.1 mm noise", "table": res_a["table"],
                             "missed_at_true_t_f": missed, "t_f_law_relative_error": law_recovery(res_a, truth),
                             "decision_resolution_m": DecoderParams().decision_resolution_m,
                             "dcm_reconstruction_error_m": dcm_reconstruction_error(n_synthetic, seed=1)},
                     rung_a_x_start_push={"table": res_ap["table"], "t_f_law_relative_error": law_recovery(res_ap, truth)},
                     rung_b={"source": source, "n_trials": int(controller_df["trial_id"].nunique()),
                             "n_survived_decoded": len(res_b["trials"]), "table": res_b["table"]},
                     rung_b_x_start_push={"table": res_bp["table"]},
                     rung_b_x_start_end={"table": res_e["table"]}, rung_b_diagnosis=diagnosis,
                     rung_a_reference=reference_rung(n_reference, seed=1, k=k, fold_seed=seed, n_jobs=n_jobs),
                     rung_b_arrival_time={"table": res_ba["table"], "in_sample_t_f_x_median_s":
                                          float(kept_ba[kept_ba["axis"] == "x"]["t_f"].median())}, **extra)
    if n_discrimination > 0:
        rec["rung_discrimination"] = discrimination_rung(n_discrimination, seed=1, k=k, fold_seed=seed,
                                                         measured=discrimination_measured, n_jobs=n_jobs)
    write_json(path, rec)
    return rec
