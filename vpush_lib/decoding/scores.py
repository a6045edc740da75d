"""What every decoding shares: the axes, the analysis window, the noise floor's base, R^2 and its
three readings over a set of trials (:func:`readings`, :func:`r2_readings`).

``x`` is the CoM displacement along the push from the pre-push pose (m), ``z`` the CoM height (m);
both are scored over :data:`WINDOW_S` from the first sample a full period after the push.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from ..errors import ParameterError

__all__ = ["AXES", "WINDOW_S", "MIN_DISPLACEMENT_M", "r2", "readings", "r2_readings", "pooled_r2"]

AXES = ("x", "z")
#: Analysis window after the push (s): the recovery, as long as the paper's Fig. 10 panels.
WINDOW_S = 2.0
#: Smallest peak displacement (m) a trial needs on each axis to enter Table II
#: (:func:`vpush_lib.decoding.trial.noise_floor` never goes below it).
MIN_DISPLACEMENT_M = {"x": 0.01, "z": 0.002}


def r2(y: np.ndarray, y_hat: np.ndarray) -> float:
    """Coefficient of determination of ``y_hat`` for ``y``, ``1 - sum (y - y_hat)^2 / sum (y - mean y)^2``:
    ``sklearn.metrics.r2_score`` of one output (1 for a constant ``y`` met exactly, 0 for one missed;
    tested against it) without its input validation, which cost more than the sum (the decoder
    scores each trial's plans many times)."""
    y, y_hat = np.asarray(y, dtype=float), np.asarray(y_hat, dtype=float)
    if y.ndim != 1 or y.shape != y_hat.shape or len(y) < 2:
        raise ParameterError(f"r2 needs two 1-D arrays of one length >= 2, got shapes {y.shape} and {y_hat.shape}")
    res = float(((y - y_hat) ** 2).sum())
    tot = float(((y - y.mean()) ** 2).sum())
    if not (math.isfinite(res) and math.isfinite(tot)):
        raise ParameterError("r2: y and y_hat must be finite")
    if tot == 0.0:
        return 1.0 if res == 0.0 else 0.0
    return 1.0 - res / tot


def pooled_r2(sse, sst) -> float | None:
    """The pooled R^2 of a set of trials, ``1 - sum_i SSE_i / sum_i SST_i`` (SSE, SST in m^2: the
    residual and total sums of squares of each trial, :func:`r2`'s numerator and denominator): each
    trial weighs by its own variance, so a trial that hardly moves (small SST) cannot rule it.
    ``None`` for no trial or ``sum SST = 0``."""
    sse, sst = np.asarray(sse, dtype=float), np.asarray(sst, dtype=float)
    if sse.shape != sst.shape or sse.ndim != 1:
        raise ParameterError(f"pooled_r2 needs two 1-D arrays of one length, got shapes {sse.shape} and {sst.shape}")
    tot = float(sst.sum())
    return None if len(sst) == 0 or tot == 0.0 else 1.0 - float(sse.sum()) / tot


def readings(r2s, sst=None) -> dict:
    """The readings of per-trial R^2 values ``r2s`` over a set of trials: ``mean``, ``std``
    (population, ddof 0: the mean +- std of the paper's "average over trials"), ``median`` and, with
    each trial's ``sst`` (m^2), ``pooled`` (:func:`pooled_r2`, from ``SSE_i = (1 - R^2_i) SST_i``;
    a trial with ``SST_i = 0`` adds nothing to either sum). ``None`` for an empty set."""
    v = r2s if isinstance(r2s, pd.Series) else pd.Series(np.asarray(r2s, dtype=float))
    out = {"mean": float(v.mean()) if len(v) else None,
           "std": float(v.std(ddof=0)) if len(v) else None,
           "median": float(v.median()) if len(v) else None}
    if sst is not None:
        w = np.asarray(sst, dtype=float)
        out["pooled"] = pooled_r2((1.0 - v.to_numpy(dtype=float)) * w, w)
    return out


def r2_readings(sse, sst) -> dict:
    """:func:`readings` of trials given by their sums of squares (m^2): per trial
    ``R^2_i = 1 - SSE_i / SST_i`` (:func:`r2`'s convention where ``SST_i = 0``: 1 if ``SSE_i = 0``,
    else 0), and the pooled ``1 - sum SSE / sum SST``; with ``n``, the number of trials."""
    sse, sst = np.asarray(sse, dtype=float), np.asarray(sst, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        per = np.where(sst > 0, 1.0 - sse / np.where(sst > 0, sst, 1.0), np.where(sse == 0, 1.0, 0.0))
    out = readings(per)
    out["pooled"] = pooled_r2(sse, sst)
    out["n"] = int(len(sse))
    return out
