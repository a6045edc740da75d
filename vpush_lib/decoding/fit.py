"""Fitting the decoded controller to trials (Sec. III-B, Table II), and cross-validating it.

* **In-sample**: per trial and axis, the least-squares ``t_f`` (s) of :func:`~.model.plan` on the
  grid ``DecoderParams.t_f_grid``, then every ``control_dt`` within one grid step of its best point.
* **Cross-validated** (k-fold over trials): a held-out trial's ``t_f`` is Fig. 9's piecewise law
  (:mod:`.tf_law`) fitted on the other folds' kept rows, at its start displacement
  (:func:`~.trial.start_displacement`, known at the start sample); nothing is fitted to the held-out
  trial, and its recording after the start sample enters only its score.
* **Null**: every held-out trial gets one constant ``t_f`` per axis, the other folds' median.

Each R^2 (:func:`~.scores.r2`) stands beside the null's in :func:`table_ii`.

Every function takes a ``decoder`` (:class:`~.interface.Decoder`; default the paper's MJMPC with
``params``, :class:`~.mjmpc_decoder.MJMPC`): the rivals (:mod:`.rivals`) are fitted, folded and
scored the same way, on the same trials and folds, their parameter in place of ``t_f`` (the
columns ``<parameter>``, ``<parameter>_cv``, ``<parameter>_null``).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pandas as pd
from sklearn.model_selection import KFold

from ..errors import DecodingError, ParameterError
from ..trials.strategies import STRATEGIES, calibrate, label_trials
from .interface import Decoder
from .mjmpc_decoder import MJMPC
from .params import DecoderParams
from .scores import AXES, r2, readings
from .tf_law import TfModel, fit_tf_model
from .trial import Trial, noise_floor, trials_from_frame

__all__ = ["fit_t_f", "per_trial_fits", "cross_validate", "check_held_out", "OTHER_SET_LAW", "table_ii",
           "decode_frame", "decode_other_set", "sst_by_trial"]


def fit_t_f(trial: Trial, axis: str, params: DecoderParams = DecoderParams()) -> tuple[float, float]:
    """In-sample least-squares ``t_f`` (s) of one axis: ``(t_f, R^2)``: :meth:`.MJMPC.fit` (the grid
    ``t_f_grid``, then every ``control_dt`` within one grid step of its best point)."""
    return MJMPC(params).fit(trial, axis)


def _decoder(decoder: Decoder | None, params: DecoderParams) -> Decoder:
    """``decoder``, or the paper's MJMPC with ``params``."""
    return MJMPC(params) if decoder is None else decoder


def _fit_rows(trials: list[Trial], dec: Decoder, axes: tuple[str, ...] = AXES) -> list[dict]:
    """``(trial_id, axis, <parameter>, r2_in_sample, start_displacement, peak_displacement, decidable)``
    rows of a chunk (``start_displacement``: the decoder's feature, the law's abscissa); an axis not
    in ``axes`` is not fitted (parameter and R^2 NaN)."""
    rows = []
    for tr in trials:
        for axis in AXES:
            y = tr.y(axis)
            value, score = dec.fit(tr, axis) if axis in axes else (math.nan, math.nan)
            rows.append(dict(trial_id=tr.start.trial_id, axis=axis, **{dec.parameter: value}, r2_in_sample=score,
                             start_displacement=dec.feature(tr.start, axis),
                             peak_displacement=float(np.max(np.abs(y - y[0]))),
                             decidable=bool(dec.decidable(tr.start, axis))))
    return rows


def per_trial_fits(trials: list[Trial], df: pd.DataFrame, params: DecoderParams = DecoderParams(),
                   progress: bool = False, n_jobs: int = 1, chunk: int = 50, thresholds=None,
                   floor: dict[str, float] | None = None, decoder: Decoder | None = None,
                   axes: tuple[str, ...] = AXES) -> pd.DataFrame:
    """One row per (trial, axis of ``axes``): in-sample ``t_f`` (``decoder``'s parameter) and R^2, the start displacement (the law's
    abscissa), the peak recorded displacement (Fig. 9's, descriptive), strategy, the noise floor
    flag ``above_floor``, ``decidable`` (:attr:`DecoderParams.decision_resolution_m`) and ``kept``
    (both: the rows that are fitted, cross-validated and enter the t_f law).
    The strategy thresholds and the noise floor are calibrated on ``df``'s unpushed trials unless
    given (``thresholds``: :class:`vpush_lib.trials.strategies.Thresholds`; ``floor``: m per axis);
    both are in the result's ``attrs``.
    ``n_jobs > 1`` fits chunks of ``chunk`` trials on local processes (joblib); -1: all cores.
    ``decoder``: the model fitted (default the MJMPC with ``params``; else its own settings).
    ``axes``: the axes fitted, a non-empty subset of :data:`~.scores.AXES` (a variant that changes
    one axis refits that one); another axis keeps its rows unfitted (parameter and R^2 NaN, never
    ``kept``), so that its trials above the floor are folded as in a decoding of both axes."""
    from functools import partial

    from tqdm.auto import tqdm

    axes = _check_axes(axes)
    dec = _decoder(decoder, params)
    th = calibrate(df) if thresholds is None else thresholds
    labels = label_trials(df, th)
    floor = noise_floor(df) if floor is None else dict(floor)
    chunks = [trials[i:i + chunk] for i in range(0, len(trials), chunk)]
    bar = tqdm(total=len(trials), desc=f"decode {dec.parameter}", unit="trial", disable=not progress)
    rows = []
    for ch, part in zip(chunks, _map_chunks(partial(_fit_rows, axes=axes), chunks, dec, n_jobs)):
        rows += part
        bar.update(len(ch))
    bar.close()
    out = pd.DataFrame(rows)
    out["strategy"] = [labels.get(int(t), "ankle") for t in out["trial_id"]]
    out["above_floor"] = out["peak_displacement"] >= out["axis"].map(floor)
    out["kept"] = out["above_floor"] & out["decidable"] & out["axis"].isin(axes)
    out.attrs["noise_floor_m"] = floor
    out.attrs["thresholds"] = th
    return out


def _check_axes(axes) -> tuple[str, ...]:
    """``axes`` as a tuple in :data:`~.scores.AXES`' order; a :class:`~vpush_lib.errors.ParameterError`
    names the allowed ones where it is empty or holds another."""
    axes = tuple(axes)
    if not axes or any(a not in AXES for a in axes):
        raise ParameterError(f"axes={axes!r}: allowed a non-empty subset of {AXES}")
    return tuple(a for a in AXES if a in axes)


def cross_validate(trials: list[Trial], fits: pd.DataFrame, k: int = 5, seed: int = 0,
                   params: DecoderParams = DecoderParams(), n_jobs: int = 1,
                   decoder: Decoder | None = None) -> tuple[pd.DataFrame, dict[str, list[TfModel]]]:
    """k-fold CV over trials above the noise floor. Per held-out (trial, axis): ``t_f_cv`` from the
    piecewise law fitted on the other folds' kept rows (``fits["kept"]``) over
    :func:`start_displacement` and its ``r2_cv``; ``t_f_null`` (the other folds' median ``t_f``) and
    ``r2_null``; ``decidable``: undecidable held-out rows are scored too, for the total that
    includes them, but never train a law. Returns the rows and each fold's law. ``n_jobs``: processes
    that score the held-out trials (:func:`per_trial_fits`'s). ``decoder``: as :func:`per_trial_fits`'s
    (its parameter in place of ``t_f``; the law in its :meth:`~.interface.Decoder.to_law` space,
    clipped to its :meth:`~.interface.Decoder.law_range`); :func:`check_held_out` guards each fold."""
    dec = _decoder(decoder, params)
    p = dec.parameter
    if k < 2:
        raise ParameterError(f"k must be >= 2 folds, got {k}")
    scored = fits[fits["above_floor"]]  # held out and scored; only kept rows train
    by_id = {tr.start.trial_id: tr for tr in trials}
    ids = np.array(sorted(scored["trial_id"].unique()))
    if len(ids) < k:
        raise DecodingError(f"k={k} folds need at least {k} trials above the noise floor, got {len(ids)}")
    tasks, laws = [], {a: [] for a in AXES}
    for fold, (tr_idx, te_idx) in enumerate(KFold(k, shuffle=True, random_state=seed).split(ids)):
        train_ids, test_ids = set(ids[tr_idx]), set(ids[te_idx])
        for axis in AXES:
            f_ax = scored[scored["axis"] == axis]
            train = f_ax[f_ax["trial_id"].isin(train_ids) & f_ax["kept"]]
            if len(train) < 3:
                continue
            check_held_out(train["trial_id"], test_ids)
            law = fit_tf_model(train["start_displacement"].to_numpy(), dec.to_law(train[p].to_numpy()), "piecewise")
            law.t_range = dec.law_range()
            laws[axis].append(law)
            t_null = float(np.median(train[p]))
            tasks += [({"fold": fold}, by_id[int(row["trial_id"])], axis, row, law, t_null)
                      for row in f_ax[f_ax["trial_id"].isin(test_ids)].to_dict("records")]
    rows = _held_out_rows(tasks, dec, n_jobs)  # none: no axis had 3 kept training rows in any fold
    return pd.DataFrame(rows, columns=["fold", *_held_out_columns(p)]).astype({"decidable": bool}), laws


def check_held_out(train_ids, held_out_ids) -> None:
    """The held-out rule: a fold's law and null are fitted on trials none of which is held out in
    that fold. Raises :class:`~vpush_lib.errors.DecodingError` naming the trials in both."""
    both = sorted(set(int(i) for i in train_ids) & set(int(i) for i in held_out_ids))
    if both:
        raise DecodingError(f"a fold's law would be fitted on held-out trials {both[:10]}: the held-out rule is broken")


def _held_out_columns(p: str) -> tuple[str, ...]:
    """The held-out rows' columns with the parameter ``p`` (``t_f``: the MJMPC's)."""
    return ("trial_id", "axis", "strategy", "decidable", f"{p}_cv", "r2_cv", f"{p}_null", "r2_null", "r2_in_sample")


def _held_out_row(tr: Trial, axis: str, row, law: TfModel, t_null: float, dec: Decoder) -> dict:
    """A held-out trial's scores: ``t_f_cv`` (the decoder's parameter) from ``law`` at its feature
    (:meth:`~.interface.Decoder.predict`: the MJMPC's rounded to ``control_dt``) and its ``r2_cv``,
    the constant ``t_null`` and its ``r2_null``, beside its in-sample R^2 (``row``: its
    :func:`per_trial_fits` row). Neither ``law`` nor ``t_null`` may come from this trial."""
    t_cv = dec.predict(law, dec.feature(tr.start, axis))
    y = tr.y(axis)
    y_cv, y_null = dec.plan_many(tr, axis, [t_cv, t_null])
    p = dec.parameter
    return dict(trial_id=tr.start.trial_id, axis=axis, strategy=row["strategy"], decidable=bool(row["decidable"]),
                **{f"{p}_cv": t_cv}, r2_cv=r2(y, y_cv), **{f"{p}_null": t_null}, r2_null=r2(y, y_null),
                r2_in_sample=float(row["r2_in_sample"]))


def _held_out_rows(tasks: list[tuple], dec: Decoder, n_jobs: int = 1) -> list[dict]:
    """:func:`_held_out_row` of each ``(extra, trial, axis, row, law, t_null)`` task, ``extra`` (a dict)
    prepended to its row, in order; ``n_jobs > 1`` (-1: all cores) scores them in about four chunks per
    local process (joblib)."""
    if n_jobs == 1 or len(tasks) < 40:
        return _score_held_out(tasks, dec)
    from joblib import effective_n_jobs

    size = max(20, math.ceil(len(tasks) / (4 * effective_n_jobs(n_jobs))))
    parts = [tasks[i:i + size] for i in range(0, len(tasks), size)]
    return [r for rows in _map_chunks(_score_held_out, parts, dec, n_jobs) for r in rows]


def _map_chunks(fn, chunks: list, dec: Decoder, n_jobs: int):
    """``fn(chunk, dec)`` of each chunk, in order, as they finish: here (``n_jobs == 1``, or a single
    chunk, where a worker would only add its start-up) or on local processes (joblib, loky; -1: all
    cores)."""
    if n_jobs == 1 or len(chunks) == 1:
        return (fn(ch, dec) for ch in chunks)
    from joblib import Parallel, delayed

    return Parallel(n_jobs=n_jobs, return_as="generator", backend="loky")(delayed(fn)(ch, dec) for ch in chunks)


def _score_held_out(tasks: list[tuple], dec: Decoder) -> list[dict]:
    return [dict(**extra, **_held_out_row(tr, axis, row, law, t_null, dec))
            for extra, tr, axis, row, law, t_null in tasks]


#: The held-out column of a decoding of another set's trials (:func:`decode_other_set`): ``t_f`` from
#: the law fitted on all of the other set, nothing fitted to these trials, and no k-fold.
OTHER_SET_LAW = "other_set_law"


def sst_by_trial(trials: list[Trial]) -> dict[tuple[int, str], float]:
    """``(trial_id, axis) -> SST = sum_k (y_k - mean y)^2`` (m^2) of each trial's recording: the
    denominator of its R^2, which the pooled reading sums (:func:`~.scores.readings`)."""
    return {(tr.start.trial_id, a): float(np.sum((tr.y(a) - tr.y(a).mean()) ** 2)) for tr in trials for a in AXES}


def table_ii(cv: pd.DataFrame, fits: pd.DataFrame, params: DecoderParams = DecoderParams(),
             held_out: str | None = None, trials: list[Trial] | None = None,
             decoder: Decoder | None = None) -> dict:
    """Table II: per axis and strategy (and total), mean, std, median and n of the in-sample, the
    cross-validated and the null R^2 over the decidable rows of ``cv``, and with ``trials`` (the
    recordings the rows score) their ``pooled`` R^2, ``1 - sum SSE / sum SST`` over the rows
    (:func:`~.scores.readings`); per axis the trials the
    noise floor left out, those above it left out as undecidable (``below_decision_resolution``),
    the kept fits whose in-sample ``t_f`` is the search's upper end ``t_f_grid[1]``
    (``in_sample_at_t_f_max``: censored, their least squares lie there or beyond), and
    ``total_with_undecidable``: the total with them scored too. With
    ``x_f_source="oracle"`` the held-out column is named ``held_out_t_f_oracle_x_f``: its t_f is
    predicted, its x_f is the held-out trial's own rest, so it is not cross-validated. ``held_out``
    names that column otherwise (:data:`OTHER_SET_LAW`). ``decoder``: whose rows these are (default
    the MJMPC with ``params``); a rival's parameter stands for ``t_f`` in the names
    (``null_constant_<parameter>``, ``in_sample_at_<parameter>_max``)."""
    dec = _decoder(decoder, params)
    p = dec.parameter
    out = {}
    if held_out is None:
        held_out = dec.held_out_name()
    sst = None if trials is None else sst_by_trial(trials)
    for axis in AXES:
        c_all = cv[cv["axis"] == axis]
        c = c_all[c_all["decidable"]] if "decidable" in c_all else c_all
        row = {}
        for s in (*STRATEGIES, "total", "total_with_undecidable"):
            sel = c_all if s == "total_with_undecidable" else c if s == "total" else c[c["strategy"] == s]
            row[s] = {"n": int(len(sel))}
            w = None if sst is None else np.array([sst[(int(t), axis)] for t in sel["trial_id"]])
            for col, name in (("r2_in_sample", "in_sample"), ("r2_cv", held_out), ("r2_null", f"null_constant_{p}")):
                # R^2 has no floor: a few trials far below zero move the mean, not the median
                row[s][name] = readings(sel[col], w)
        f_ax = fits[fits["axis"] == axis]
        row["below_noise_floor"] = int((~f_ax["above_floor"]).sum())
        row["below_decision_resolution"] = int((f_ax["above_floor"] & ~f_ax["decidable"]).sum())
        # kept fits whose least squares lie at or beyond the search's end: their t_f is censored
        at_max = dec.at_upper_bound(f_ax[p])
        row[f"in_sample_at_{p}_max"] = int((f_ax["kept"] & at_max).sum())
        out[axis] = row
    return out


def decode_frame(df: pd.DataFrame, k: int = 5, seed: int = 0, params: DecoderParams = DecoderParams(),
                 progress: bool = False, n_jobs: int = 1, decoder: Decoder | None = None,
                 floor: dict[str, float] | None = None, axes: tuple[str, ...] = AXES) -> dict:
    """The whole decoding of a trial table: fits, CV rows, the per-fold laws, Table II and the law
    fitted on all trials (Fig. 9). ``decoder``: the model (default the MJMPC with ``params``; a
    rival with its own settings, :mod:`.registry`), in the result under ``"decoder"``. ``floor``
    (m per axis): the noise floor, e.g. from the policy's unpushed trials in the same window
    (:func:`~.trial.noise_floor`); default: calibrated on ``df``'s pushes of at most 5 N s. ``axes``:
    the axes decoded (:func:`per_trial_fits`'s): each as in a decoding of both, the same folds
    included; the table's other axis holds no scored trial."""
    dec = _decoder(decoder, params)
    params = dec.params
    p = dec.parameter
    trials = trials_from_frame(df)
    if not trials:
        raise DecodingError("no surviving trial long enough to decode")
    fits = per_trial_fits(trials, df, params, progress, n_jobs=n_jobs, decoder=dec, floor=floor, axes=axes)
    cv_all, laws = cross_validate(trials, fits, k, seed, params, n_jobs, decoder=dec)
    cv = cv_all[cv_all["decidable"]].reset_index(drop=True) if len(cv_all) else cv_all
    kept = fits[fits["kept"]]
    law = {a: dec.full_law(fit_tf_model(kept.loc[kept.axis == a, "start_displacement"].to_numpy(),
                                        dec.to_law(kept.loc[kept.axis == a, p].to_numpy())))
           if (kept.axis == a).sum() >= 3 else None for a in AXES}
    return {"trials": trials, "fits": fits, "cv": cv, "fold_laws": laws, "law": law, "params": params,
            "table": table_ii(cv_all, fits, params, trials=trials, decoder=dec), "held_out": "cross_validated",
            "noise_floor_m": fits.attrs.get("noise_floor_m", {}), "thresholds": fits.attrs.get("thresholds"),
            "decoder": dec}


def decode_other_set(res: dict, df: pd.DataFrame, n_jobs: int = 1) -> dict:
    """The trials of ``df``, a set apart from the one :func:`decode_frame` decoded into ``res``,
    decoded with what ``res`` learnt and nothing else: its decoder and parameters, strategy thresholds and
    noise floor, ``t_f`` from its law fitted on all its kept trials (``res["law"]``, Fig. 9), and
    for the null its median in-sample ``t_f`` per axis. Nothing is fitted to ``df``'s trials; their
    in-sample fits are reported beside, as in Table II. For a set of pushes the law was not fitted
    on (e.g. off the CoM, :func:`vpush_lib.trials.rollouts.trial_pushes` with ``pelvis_fraction`` 0):
    whether the decoded controller holds there. The held-out column is :data:`OTHER_SET_LAW` (a
    law from another set, not a k-fold). Returns ``{"trials", "fits", "cv", "table", "held_out"}``."""
    params = res["params"]
    dec = _decoder(res.get("decoder"), params)
    p = dec.parameter
    trials = trials_from_frame(df)
    if not trials:
        raise DecodingError("no surviving trial long enough to decode")
    fits = per_trial_fits(trials, df, params, n_jobs=n_jobs, thresholds=res.get("thresholds"),
                          floor=res["noise_floor_m"] or None, decoder=dec)
    by_id = {tr.start.trial_id: tr for tr in trials}
    kept = res["fits"][res["fits"]["kept"]]
    tasks = []
    for axis in AXES:
        if res["law"][axis] is None:
            continue
        law = dataclasses.replace(res["law"][axis], t_range=dec.law_range())  # as each fold's
        t_null = float(np.median(kept.loc[kept["axis"] == axis, p]))
        f_ax = fits[(fits["axis"] == axis) & fits["above_floor"]]
        tasks += [({}, by_id[int(row["trial_id"])], axis, row, law, t_null) for row in f_ax.to_dict("records")]
    rows = _held_out_rows(tasks, dec, n_jobs)
    # no row: no axis had a law or a trial to score; the dtype keeps an empty mask a mask
    cv_all = pd.DataFrame(rows, columns=list(_held_out_columns(p))).astype({"decidable": bool})
    cv = cv_all[cv_all["decidable"]].reset_index(drop=True)
    return {"trials": trials, "fits": fits, "cv": cv, "held_out": OTHER_SET_LAW,
            "table": table_ii(cv_all, fits, params, held_out=OTHER_SET_LAW, trials=trials, decoder=dec)}
