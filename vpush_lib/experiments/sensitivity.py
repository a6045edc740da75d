"""How much Table II moves with the decoder's open choices, and where its x score is lost (issue 37).

* :func:`sensitivity`: Table II's totals (mean and median, in-sample, cross-validated and the
  one-``t_f`` null) with the noise floor in x at other heights (its in-sample fits reused: a floor
  only decides which trials are scored and train the laws), with the ``t_f`` search ending later
  (refitted on each axis some of whose kept fits lie at the search's end), and with each reading of
  eq. (5).
* :func:`x_f_error`: the step optimiser's final ``x_f`` at each held-out trial's cross-validated
  ``t_f`` against where the trial comes to rest (the mean of its last 0.2 s), per strategy.
* :func:`where_x_is_lost`: x's Table II total along the chain in-sample -> cross-validated, with
  the step optimiser's ``x_f`` and with the recorded rest, so that the loss splits into the part of
  ``x_f`` and the part of ``t_f``.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pandas as pd

from ..decoding.fit import cross_validate, decode_frame, table_ii
from ..decoding.model import plan_x_many
from ..decoding.params import READINGS, DecoderParams
from ..decoding.scores import AXES
from ..trials.strategies import STRATEGIES

__all__ = ["total_row", "sensitivity", "x_f_error", "where_x_is_lost", "Z_F_PRE_PUSH"]

#: The variant of :func:`sensitivity` whose height target is the trial's mean height over the 0.2 s
#: before the push (``DecoderParams(z_nominal_m=None)``) instead of the decoding's own z_f (``z_nominal_m``).
Z_F_PRE_PUSH = "z_f the standing height before the push"

_COLUMNS = ("in_sample", "cross_validated", "null_constant_t_f")


def total_row(table: dict, variant: str, axis: str) -> dict:
    """One row of the sensitivity table: ``table``'s total on ``axis``, mean and median per column."""
    tot = table[axis]["total"]
    row = {"variant": variant, "axis": axis, "n": tot["n"]}
    for col in _COLUMNS:
        row[f"{col}_mean"] = tot[col]["mean"]
        row[f"{col}_median"] = tot[col]["median"]
    return row


def sensitivity(df: pd.DataFrame, params: DecoderParams, k: int = 5, seed: int = 0,
                floors_x_m: tuple[float, ...] = (0.0, 0.02, 0.04), t_f_ends_s: tuple[float, ...] = (4.0, 6.0),
                decode=None, n_jobs: int = 1) -> dict:
    """Table II's totals of ``df`` decoded with ``params`` (``"as decoded"``) and with one choice changed
    at a time: the noise floor in x at each of ``floors_x_m`` (m), the ``t_f`` search ending at each of
    ``t_f_ends_s`` (s; refitted on the axes some of whose kept fits lie at the search's end,
    ``in_sample_at_t_f_max``; an axis none of whose kept fits lies there keeps Table II's fits and has
    no row: its least squares lie inside the search, and its refit, the costliest, is skipped), each reading of eq. (5)
    (:data:`READINGS`), and, where ``params`` plans the height to the nominal pose's, z_f the
    trial's standing height before the push (:data:`Z_F_PRE_PUSH`: known before the push, so nothing
    of the outcome is read; z alone is refitted, the only axis it changes). ``decode``: a callable
    with :func:`~.fit.decode_frame`'s signature (e.g. a cache). Returns ``{"rows": [...],
    "noise_floor_m": the decoding's own floor, "t_f_end_s": its own search end, "t_f_end_axes": the
    axes refitted with the later ends}``."""
    decode = decode_frame if decode is None else decode
    base = decode(df, params=params, k=k, seed=seed, progress=False, n_jobs=n_jobs)
    rows = [total_row(base["table"], "as decoded", a) for a in AXES]
    fits0 = base["fits"]
    for floor in floors_x_m:
        fits = fits0.copy()
        on_x = fits["axis"] == "x"
        fits.loc[on_x, "above_floor"] = fits.loc[on_x, "peak_displacement"] >= floor
        fits["kept"] = fits["above_floor"] & fits["decidable"]
        cv, _ = cross_validate(base["trials"], fits, k, seed, params, n_jobs)
        rows.append(total_row(table_ii(cv, fits, params), f"noise floor in x {floor:.2f} m", "x"))
    censored = tuple(a for a in AXES if base["table"][a]["in_sample_at_t_f_max"] > 0)
    for end in t_f_ends_s if censored else ():
        lo, _, step = params.t_f_grid
        res = decode(df, params=dataclasses.replace(params, t_f_grid=(lo, float(end), step)), k=k, seed=seed,
                     progress=False, n_jobs=n_jobs, axes=censored)
        rows += [total_row(res["table"], f"t_f search to {end:.1f} s", a) for a in censored]
    for reading in READINGS:
        if reading == params.reading:
            continue
        res = decode(df, params=dataclasses.replace(params, reading=reading), k=k, seed=seed, progress=False,
                     n_jobs=n_jobs)
        rows += [total_row(res["table"], f"reading {reading}", a) for a in AXES]
    if params.z_nominal_m is not None:  # z_f the trial's own standing height before the push (known then: no leak)
        res = decode(df, params=dataclasses.replace(params, z_nominal_m=None), k=k, seed=seed, progress=False,
                     n_jobs=n_jobs, axes=("z",))
        rows.append(total_row(res["table"], Z_F_PRE_PUSH, "z"))
    return {"rows": rows, "noise_floor_m": base["noise_floor_m"], "t_f_end_s": params.t_f_grid[1],
            "t_f_end_axes": list(censored), "reading": params.reading}


def x_f_error(res: dict, tol_m: float = 0.02) -> dict:
    """The step optimiser's ``x_f`` at the end of each held-out x trial's window, planned at its
    cross-validated ``t_f``, against the trial's recorded rest (mean of its last 0.2 s; m along the
    push from the pre-push pose). Per strategy and in total: ``n``, the median of
    ``|x_f - rest|`` (m), the median signed error and the share within ``tol_m``."""
    params = res["params"]
    cv = res["cv"][res["cv"]["axis"] == "x"]
    by_id = {tr.start.trial_id: tr for tr in res["trials"]}
    rows = []
    for r in cv.itertuples():
        tr = by_id[int(r.trial_id)]
        _, (tgt,) = plan_x_many(tr.start, [float(r.t_f_cv)], params, targets=True)
        rest = float(np.mean(tr.x[-max(1, int(round(0.2 / tr.start.dt))):]))
        rows.append((r.strategy, float(tgt[-1]) - rest))
    err = pd.DataFrame(rows, columns=["strategy", "error"])
    out = {"tol_m": tol_m}
    for s in (*STRATEGIES, "total"):
        e = err["error"] if s == "total" else err.loc[err["strategy"] == s, "error"]
        out[s] = {"n": int(len(e))} if len(e) == 0 else {
            "n": int(len(e)), "abs_error_median_m": float(e.abs().median()), "error_median_m": float(e.median()),
            "share_within_tol": float((e.abs() <= tol_m).mean())}
    return out


def where_x_is_lost(paper: dict, oracle: dict, axis: str = "x") -> dict:
    """From two Table II dicts on the same trials, the paper model's (``x_f`` from the step optimiser)
    and the oracle's (``x_f`` the recorded rest): the total mean and median of the in-sample and the
    held-out R^2 of each, and the steps between them: ``t_f`` (held out less in-sample, with the
    recorded rest) and ``x_f`` (the paper model less the oracle, both held out)."""
    p, o = paper[axis]["total"], oracle[axis]["total"]
    held = "held_out_t_f_oracle_x_f"
    out = {"axis": axis, "n": {"paper_model": p["n"], "oracle_x_f": o["n"]}}
    for stat in ("mean", "median"):
        out[stat] = {"oracle_in_sample": o["in_sample"][stat], "oracle_held_out_t_f": o[held][stat],
                     "paper_in_sample": p["in_sample"][stat], "paper_cross_validated": p["cross_validated"][stat],
                     "loss_to_t_f": _less(o[held][stat], o["in_sample"][stat]),
                     "loss_to_x_f": _less(p["cross_validated"][stat], o[held][stat])}
    return out


def _less(a: float | None, b: float | None) -> float | None:
    """``a - b``, ``None`` where either is (a total with no trial above the noise floor)."""
    return None if a is None or b is None else a - b
