"""What a recovery holds besides one smooth plan: contact events and fast motion (Table II, z).

From the 25 Hz rows of a trial file (``contact_left``, ``contact_right``: 1 while the foot carries
load), within the decoder's analysis window (:mod:`vpush_lib.decoding.trial`: from one sample after the end
of the push, ``window_s`` long):

* ``touchdowns``: samples where a foot goes from unloaded to loaded, both feet counted;
* ``flight_s``: time (s) with both feet unloaded (a hop), ``n dt`` for ``n`` such samples;
* ``single_support_s``: time (s) with exactly one foot loaded;
* ``longest_flight_s``: the longest run of samples with both feet unloaded, ``n dt`` (s).

A minimum-jerk plan from the post-push state to rest (eq. (5)) is one smooth excursion; every
touchdown jolts the CoM height. The more touchdowns a trial has, the less of its height signal one
plan can follow, if touchdowns are what limits it: :func:`r2_by_touchdowns` tests that.

:func:`high_frequency_share` is the share of a signal's variance above a cut-off frequency, after
removing the straight line from its first to its last sample: motion faster than any minimum-jerk
plan of ``t_f`` ~ 1/cutoff or longer, which caps the R^2 such a plan can reach at about one minus it.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from ..errors import ParameterError
from .scores import WINDOW_S
from .trial import trials_from_frame

__all__ = ["TOUCHDOWN_BINS", "contact_events", "cop_at_bound", "r2_by_touchdowns", "action_high_frequency_share",
           "high_frequency_share", "view", "survival", "summarize"]

#: Bins of the touchdown count for :func:`r2_by_touchdowns` (upper edges, inclusive).
TOUCHDOWN_BINS = (0, 2, 5, 10, 1000)


def _windows(df: pd.DataFrame, push_duration_s: float, window_s: float, min_rows: int):
    """``(trial_id, rows)`` of each surviving trial's analysis window (sorted by time, at least
    ``min_rows`` of them), the sample period in ``rows.attrs["dt"]`` (s)."""
    if not np.isfinite(window_s) or window_s <= 0:
        raise ParameterError(f"window_s must be a finite number > 0 s, got {window_s!r}")
    for tid, g in df.groupby("trial_id", sort=True):
        if not bool(g["survived"].iloc[0]) or len(g) < max(2, min_rows):
            continue
        g = g.sort_values("t")
        t = g["t"].to_numpy()
        dt = float(np.median(np.diff(t)))
        t0 = float(g["push_time_s"].iloc[0]) + push_duration_s + dt
        rows = g[(t >= t0 - 1e-9) & (t <= t0 + window_s + 1e-9)]
        if len(rows) < min_rows:
            continue
        rows.attrs["dt"] = dt
        yield int(tid), rows


def contact_events(df: pd.DataFrame, push_duration_s: float = 0.1, window_s: float = WINDOW_S) -> pd.DataFrame:
    """One row per surviving trial: ``touchdowns``, ``flight_s``, ``single_support_s`` in the window
    after the push (see the module docstring)."""
    rows = []
    for tid, g in _windows(df, push_duration_s, window_s, min_rows=2):
        dt = g.attrs["dt"]
        left = g["contact_left"].to_numpy() > 0.5
        right = g["contact_right"].to_numpy() > 0.5
        down = int(np.sum(left[1:] & ~left[:-1]) + np.sum(right[1:] & ~right[:-1]))
        off = ~left & ~right
        rows.append(dict(trial_id=int(tid), touchdowns=down, flight_s=float(np.sum(off)) * dt,
                         single_support_s=float(np.sum(left ^ right)) * dt,
                         longest_flight_s=_longest_run(off) * dt))
    return pd.DataFrame(rows, columns=["trial_id", "touchdowns", "flight_s", "single_support_s", "longest_flight_s"])


def cop_at_bound(df: pd.DataFrame, half_length: float, half_width: float, tol_m: float = 0.005,
                 push_duration_s: float = 0.1, window_s: float = WINDOW_S) -> pd.DataFrame:
    """One row per surviving trial: ``cop_at_bound_share``, the share of its samples from the push
    on (``push_duration_s + window_s`` s) whose centre of pressure lies within ``tol_m`` (m) of the
    support's edge along the push, and ``min_margin_m``, the least such distance (m).

    The support is the soles in contact (``contact_left/right``), each a rectangle of half sizes
    ``half_length`` x ``half_width`` (m) about ``left_foot_x/y`` (resp. right), axis-aligned (the
    locked hip yaw keeps the feet facing +x); its edge along the unit push direction ``u`` is the
    largest ``u . corner``. A CoP at the edge means the contact can give no more moment that way:
    a whole-body QP whose CoP bound is these rectangles then cannot realise a larger CoM
    acceleration than the one it has, whatever its CoM plan asks (the plan stops being tracked)."""
    if not (half_length > 0 and half_width > 0 and tol_m >= 0):
        raise ParameterError(f"half_length={half_length}, half_width={half_width} must be > 0 m and tol_m={tol_m} >= 0 m")
    rows = []
    for tid, g in df.groupby("trial_id", sort=True):
        if not bool(g["survived"].iloc[0]):
            continue
        g = g.sort_values("t")
        t = g["t"].to_numpy()
        t_push = float(g["push_time_s"].iloc[0])
        g = g[(t >= t_push - 1e-9) & (t <= t_push + push_duration_s + window_s + 1e-9)]
        if len(g) < 2:
            continue
        a = np.radians(float(g["direction_deg"].iloc[0]))
        u = np.array([np.cos(a), np.sin(a)])
        reach = abs(u[0]) * half_length + abs(u[1]) * half_width  # a rectangle's corner along u
        edge = np.full(len(g), -np.inf)
        for side in ("left", "right"):
            c = g[[f"{side}_foot_x", f"{side}_foot_y"]].to_numpy(dtype=float) @ u + reach
            edge = np.where(g[f"contact_{side}"].to_numpy() > 0.5, np.maximum(edge, c), edge)
        ok = np.isfinite(edge)
        if not ok.any():
            continue
        margin = edge[ok] - g[["cop_x", "cop_y"]].to_numpy(dtype=float)[ok] @ u
        rows.append(dict(trial_id=int(tid), cop_at_bound_share=float(np.mean(margin < tol_m)),
                         min_margin_m=float(margin.min())))
    return pd.DataFrame(rows, columns=["trial_id", "cop_at_bound_share", "min_margin_m"])


def _longest_run(mask: np.ndarray) -> int:
    """Length of the longest run of True in ``mask``."""
    best = cur = 0
    for m in mask.tolist():
        cur = cur + 1 if m else 0
        best = max(best, cur)
    return best


def r2_by_touchdowns(scores: pd.DataFrame, events: pd.DataFrame, column: str = "r2",
                     bins: tuple[int, ...] = TOUCHDOWN_BINS) -> pd.DataFrame:
    """Mean and median of ``scores[column]`` (one row per trial, with ``trial_id``) and the trial count,
    per bin of the touchdown count of ``events`` (:func:`contact_events`); bins ``(lo, hi]`` from
    ``bins``, the first one ``[0, bins[0]]``."""
    if list(bins) != sorted(set(bins)):
        raise ParameterError(f"bins must be strictly increasing, got {bins!r}")
    merged = scores.merge(events, on="trial_id", how="inner")
    edges = [-1, *bins]
    labels = [f"{lo + 1}-{hi}" if hi > lo + 1 else f"{hi}" for lo, hi in zip(edges[:-1], edges[1:])]
    labels[-1] = f"> {bins[-2]}" if len(bins) > 1 else labels[-1]
    merged["touchdown_bin"] = pd.cut(merged["touchdowns"], edges, labels=labels)
    out = merged.groupby("touchdown_bin", observed=False)[column].agg(["mean", "median", "count"])
    out.index.name = "touchdowns"
    return out.rename(columns={"count": "trials"})


def action_high_frequency_share(df: pd.DataFrame, cutoff_hz: float = 2.0, push_duration_s: float = 0.1,
                                window_s: float = WINDOW_S) -> pd.DataFrame:
    """Per surviving trial, in the analysis window: the median over the action columns ``a_0, a_1, ...``
    of :func:`high_frequency_share` (``action_hf_share``), how much the policy dithers its targets, and
    the mean over policy steps of ``sum_j (a_j[n] - a_j[n-1])^2`` (``action_change2``, action units^2;
    times ``action_scale^2`` it is the squared joint-target change in rad^2 that
    ``RewardConfig.w_smooth`` and ``k_rate`` see, wherever no joint limit clips the target)."""
    cols = sorted((c for c in df.columns if c.startswith("a_") and c[2:].isdigit()), key=lambda c: int(c[2:]))
    if not cols:
        raise ParameterError("the trials have no action columns a_0, a_1, ...")
    rows = []
    for tid, g in _windows(df, push_duration_s, window_s, min_rows=4):
        shares = [high_frequency_share(g[c].to_numpy(), g.attrs["dt"], cutoff_hz) for c in cols]
        change2 = float(np.mean(np.sum(np.diff(g[cols].to_numpy(dtype=float), axis=0) ** 2, axis=1)))
        rows.append(dict(trial_id=int(tid), action_hf_share=float(np.median(shares)),  # NaN if any is NaN
                         action_change2=change2))
    return pd.DataFrame(rows, columns=["trial_id", "action_hf_share", "action_change2"])


def high_frequency_share(y: np.ndarray, dt: float, cutoff_hz: float = 2.0) -> float:
    """Share in [0, 1] of the detrended power of the samples ``y`` (every ``dt`` s) at frequencies above
    ``cutoff_hz`` (Hz), from its discrete Fourier transform (the mean is left out); 0 for a straight
    line (to rounding), NaN when ``y`` holds a non-finite sample (e.g. actions a controller does not record)."""
    nyquist = 0.5 / dt
    if not (np.isfinite(cutoff_hz) and 0.0 < cutoff_hz < nyquist):
        raise ParameterError(f"cutoff_hz must be in (0, {nyquist:g}) Hz (the Nyquist frequency), got {cutoff_hz!r}")
    y = np.asarray(y, dtype=float)
    if not np.all(np.isfinite(y)):
        return float("nan")
    r = y - np.linspace(y[0], y[-1], len(y))
    p = np.abs(np.fft.rfft(r - r.mean())) ** 2
    f = np.fft.rfftfreq(len(y), dt)
    total = float(p[1:].sum())
    scale = len(y) * float(np.sum((y - y.mean()) ** 2))  # Parseval: the power of y itself
    return float(p[f > cutoff_hz].sum()) / total if total > 1e-20 * scale and total > 0 else 0.0


def view(df: pd.DataFrame, cv: pd.DataFrame, cutoff_hz: float = 2.0) -> pd.DataFrame:
    """The held-out rows ``cv`` of a decoding of ``df`` (one per trial and axis with ``r2``: the
    decoder's ``r2_cv``, :func:`vpush_lib.decoding.fit.decode_frame`), each with its trial's
    :func:`contact_events`, the share of power above ``cutoff_hz`` of its recorded CoM on that axis
    (``hf_share``, :func:`high_frequency_share`) and, where ``df`` holds actions, theirs (``action_hf_share``)."""
    if "r2" not in cv.columns:
        cv = cv.rename(columns={"r2_cv": "r2"})
    recs = {tr.start.trial_id: tr for tr in trials_from_frame(df)}
    out = cv.merge(contact_events(df), on="trial_id", how="left")
    if any(c.startswith("a_") and c[2:].isdigit() for c in df.columns):
        out = out.merge(action_high_frequency_share(df, cutoff_hz), on="trial_id", how="left")
    out["hf_share"] = [high_frequency_share(recs[t].y(a), recs[t].start.dt, cutoff_hz) if t in recs else np.nan
                       for t, a in zip(out.trial_id, out.axis)]
    out.attrs["cutoff_hz"] = float(cutoff_hz)
    out.attrs["dt"] = float(np.median(np.diff(df.loc[df["trial_id"] == df["trial_id"].iloc[0], "t"].to_numpy())))
    return out


def survival(df: pd.DataFrame) -> dict[str, float]:
    """The trials of a rollout table ``df`` and the share of them that survived (``n_trials``, ``survived``)."""
    per_trial = df.groupby("trial_id")["survived"].first().astype(bool)
    return {"n_trials": int(len(per_trial)), "survived": float(per_trial.mean()) if len(per_trial) else float("nan")}


def summarize(v: pd.DataFrame) -> dict[str, dict[str, float]]:
    """Per axis (``"X"``, ``"Z"``) of a :func:`view`: trials, mean CV R^2, median share above the cut-off
    (of the signal and of the actions), its correlation with R^2, median touchdowns and theirs, the share
    of trials with a hop and the mean R^2 of the trials with and without one."""
    def corr(c: pd.DataFrame, col: str) -> float:
        return float(c[[col, "r2"]].corr().iloc[0, 1]) if len(c) > 2 else float("nan")

    above = f"share > {v.attrs.get('cutoff_hz', 2.0):g} Hz"
    out = {}
    for ax in sorted(v["axis"].unique()):
        c = v[v["axis"] == ax]
        hop = c["flight_s"] > 0
        out[ax.upper()] = {
            "trials": int(len(c)), "CV R^2": float(c["r2"].mean()),
            f"median {above}": float(c["hf_share"].median()),
            f"actions: median {above}": float(c["action_hf_share"].median()) if "action_hf_share" in c else float("nan"),
            "actions: median squared change per step": float(c["action_change2"].median())
            if "action_change2" in c else float("nan"),
            "corr(share, R^2)": corr(c, "hf_share"),
            "median touchdowns": float(c["touchdowns"].median()),
            "corr(touchdowns, R^2)": corr(c, "touchdowns"),
            "trials with a hop": float(hop.mean()),
            "trials with a hop of 2+ samples": float((c["longest_flight_s"] > 1.5 * v.attrs.get("dt", 0.04)).mean())
            if "longest_flight_s" in c else float("nan"),
            "CV R^2, trials with a hop": float(c.loc[hop, "r2"].mean()),
            "CV R^2, trials without": float(c.loc[~hop, "r2"].mean())}
    return out
