"""Where a decoding loses R^2: diagnostic splits of its trials (chapter III-B's positive control).

:func:`loss_split` (the CoP at the sole's bound or not), :func:`touchdown_split` (before and after a
step's touchdown), :func:`slip_split` (a standing sole slid), :func:`link_split` (the link the push
struck). Each reads a :func:`~.fit.decode_frame` result and the trial table it decoded.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from .model import plan
from .params import DecoderParams
from .scores import AXES, r2

__all__ = ["loss_split", "touchdown_split", "sole_travel", "slip_split", "link_split"]


def loss_split(res: dict, df: pd.DataFrame, params: DecoderParams, t_f_s: float,
               sole_half_m: tuple[float, float], tol_m: float = 0.005) -> dict:
    """Where a decoding of the engineered controller loses R^2: the trials of ``res``
    (:func:`decode_frame` of ``df``) split by whether the CoP reached the QP's sole rectangles
    (``sole_half_m``, m; :func:`vpush_lib.decoding.gait.cop_at_bound` within ``tol_m``) after the push.
    Where it never does, the QP can realise the MJMPC's plan and the decoder should recover the
    controller's own ``t_f_s``; where it does, the robot follows what its feet allow, not the plan.

    Per group (``"cop_off_bound"``, ``"cop_at_bound"``) and axis: ``n``, the median and mean R^2
    of the decoded model at ``t_f_s`` (nothing fitted), the median in-sample R^2 and ``t_f`` (s);
    also the share of trials at the bound per strategy, and ``x_by_strategy_and_push_sign``: per
    strategy and push sign along x (``forward``: a force along +x), ``n``, the median R^2 at
    ``t_f_s`` and the median of the model's peak displacement less the recorded one (m)."""
    from .gait import cop_at_bound

    sat = cop_at_bound(df, *sole_half_m, tol_m=tol_m).set_index("trial_id")["cop_at_bound_share"]
    fits = res["fits"][res["fits"]["kept"]]
    by_id = {t.start.trial_id: t for t in res["trials"]}
    out: dict = {"tol_m": tol_m, "sole_half_m": list(sole_half_m), "controller_t_f_s": t_f_s, "groups": {}}
    planned: dict = {}  # (trial, axis) -> the decoded plan at t_f_s, made once

    def at_t_f(i, axis):
        if (i, axis) not in planned:
            planned[i, axis] = plan(by_id[i].start, axis, t_f_s, params)
        return planned[i, axis]

    for name, at in (("cop_off_bound", False), ("cop_at_bound", True)):
        g = {}
        for axis in AXES:
            f = fits[(fits["axis"] == axis) & fits["trial_id"].isin(sat.index)]
            f = f[(sat.loc[f["trial_id"]].to_numpy() > 0) == at]
            r_true = [r2(by_id[i].y(axis), at_t_f(i, axis)) for i in f["trial_id"]]
            g[axis] = {"n": int(len(f)),
                       "r2_at_controller_t_f": {"median": float(np.median(r_true)) if r_true else None,
                                                "mean": float(np.mean(r_true)) if r_true else None},
                       "r2_in_sample_median": float(f["r2_in_sample"].median()) if len(f) else None,
                       "t_f_in_sample_median_s": float(f["t_f"].median()) if len(f) else None}
        out["groups"][name] = g
    fx = fits[(fits["axis"] == "x") & fits["trial_id"].isin(sat.index)]
    out["share_at_bound_by_strategy"] = {s: float((sat.loc[grp["trial_id"]] > 0).mean())
                                         for s, grp in fx.groupby("strategy")}
    # x at the controller's t_f by strategy and by the push's sign along x (forward: a force along +x),
    # with the model's peak displacement less the recorded one (m): where the model over- or undershoots
    fx = fits[fits["axis"] == "x"]
    by = {}
    for (strategy, fwd), grp in fx.groupby([fx["strategy"], fx["trial_id"].map(lambda i: bool(by_id[i].start.u[0] > 0))]):
        r_true, over = [], []
        for i in grp["trial_id"]:
            tr, y_hat = by_id[i], at_t_f(i, "x")
            r_true.append(r2(tr.x, y_hat))
            over.append(float(np.max(y_hat) - np.max(tr.x)))
        by.setdefault(str(strategy), {})["forward" if fwd else "backward"] = {
            "n": len(r_true), "r2_at_controller_t_f_median": float(np.median(r_true)),
            "peak_model_minus_recorded_m_median": float(np.median(over))}
    out["x_by_strategy_and_push_sign"] = by
    return out


def touchdown_split(res: dict, df: pd.DataFrame, params: DecoderParams, t_f_s: float, axis: str = "z") -> dict:
    """Where a decoding of the engineered controller loses R^2 in ``axis`` around a step's touchdown:
    over the kept trials whose window holds a touchdown (a sole's contact flag rising, from the
    trial table), the decoded model at the controller's own ``t_f_s`` (nothing fitted) scored over
    the samples before the first touchdown and over the whole window, the share of its squared
    error that falls from the first touchdown on, and the jump of the recorded CoM velocity along
    ``axis`` across it (m/s: the sample after less the sample before; a point mass has no such
    jump). Medians, and ``n``."""
    fits = res["fits"]
    kept = fits[(fits["axis"] == axis) & fits["kept"]]
    by_id = {t.start.trial_id: t for t in res["trials"]}
    col = "com_vz" if axis == "z" else None
    tables = {int(i): g.sort_values("t") for i, g in df[df["trial_id"].isin(kept["trial_id"])].groupby("trial_id")}
    before, whole, share, jump = [], [], [], []
    for i in kept["trial_id"]:
        tr = by_id[int(i)]
        st = tr.start
        g = tables[int(i)]
        t = g["t"].to_numpy()
        rows = np.clip(np.searchsorted(t, st.t_start + st.dt * np.arange(st.n) - 1e-6), 0, len(t) - 1)
        contact = g[["contact_left", "contact_right"]].to_numpy()[rows] > 0.5
        rising = np.flatnonzero(np.any(contact[1:] & ~contact[:-1], axis=1)) + 1
        if len(rising) == 0:
            continue
        k = int(rising[0])
        y, y_hat = tr.y(axis), plan(st, axis, t_f_s, params)
        err = (y - y_hat) ** 2
        whole.append(r2(y, y_hat))
        share.append(float(err[k:].sum() / max(err.sum(), 1e-30)))
        if k >= 5:
            before.append(r2(y[:k], y_hat[:k]))
        if col is not None and 1 <= k < len(rows) - 1:
            v = g[col].to_numpy()[rows]
            jump.append(float(v[k] - v[k - 1]))
    med = lambda v: float(np.median(v)) if v else None  # noqa: E731
    return {"axis": axis, "controller_t_f_s": t_f_s, "n": len(whole), "n_before_scored": len(before),
            "r2_before_first_touchdown_median": med(before), "r2_whole_window_median": med(whole),
            "error_share_from_first_touchdown_median": med(share),
            "velocity_jump_at_touchdown_mps_median": med(jump)}


def _total_rows(cv: pd.DataFrame, axis: str) -> pd.DataFrame:
    """The rows of ``cv`` that the table's total scores along ``axis``: the decidable ones."""
    c = cv[cv["axis"] == axis]
    return c[c["decidable"]] if "decidable" in c else c


def sole_travel(df: pd.DataFrame, ground_m: float = 0.002) -> dict[int, float]:
    """Per trial of a trial table, the largest horizontal travel (m) of a sole while it stands: summed
    over consecutive samples that both find it in contact and less than ``ground_m`` above the
    ground, the larger of the two feet. A sole that stands still travels nothing; one that slides
    on the ground travels as far as it slides."""
    travel = {}
    for i, g in df.groupby("trial_id"):
        g = g.sort_values("t")
        worst = 0.0
        for foot in ("left", "right"):
            xy = g[[f"{foot}_foot_x", f"{foot}_foot_y"]].to_numpy()
            on = (g[f"contact_{foot}"].to_numpy() > 0.5) & (g[f"{foot}_foot_z"].to_numpy() < ground_m)
            both = on[1:] & on[:-1]
            worst = max(worst, float(np.linalg.norm(np.diff(xy, axis=0), axis=1)[both].sum()))
        travel[int(i)] = worst
    return travel


def slip_split(res: dict, df: pd.DataFrame, slip_m: float = 0.01, ground_m: float = 0.002) -> dict:
    """A decoding's cross-validated R^2 split by whether a foot slid (:func:`sole_travel` above
    ``slip_m``). The engineered controller's QP, like the decoder's point mass, holds its standing
    soles fixed: a trial in which one slid on the ground is one that neither models. Per axis, over
    the rows of the table's total (decidable, kept): ``n`` and the mean cross-validated R^2 of the
    ``slid`` and the ``held`` trials, and the slid trials' ids with their travel (m), keys named for
    ``res["held_out"]``. A diagnosis of where the loss sits: the rung's score is the table's total,
    slid trials included."""
    travel = sole_travel(df, ground_m)
    cv = res["cv"]
    held_out = res.get("held_out", "cross_validated")
    out = {"slip_m": slip_m, "ground_m": ground_m}
    for axis in AXES:
        c = _total_rows(cv, axis)
        slid = c["trial_id"].map(travel).fillna(0.0).to_numpy() > slip_m
        group = {}
        for name, sel in (("slid", c[slid]), ("held", c[~slid])):
            group[name] = {"n": int(len(sel)), f"{held_out}_mean": float(sel["r2_cv"].mean()) if len(sel) else None}
        group["slid"]["trials"] = [{"trial_id": int(i), "travel_m": travel[int(i)], held_out: float(r)}
                                   for i, r in zip(c.loc[slid, "trial_id"], c.loc[slid, "r2_cv"])]
        out[axis] = group
    return out


def link_split(res: dict, df: pd.DataFrame) -> dict:
    """A decoding's cross-validated and null R^2 by the link each trial's push struck (the trial
    table's ``link``): per axis and link, over the rows of the table's total (decidable, kept),
    ``n`` and the means (keys named for ``res["held_out"]``). The decoded point mass starts from the
    CoM's state at the end of the push, as if the push had struck the CoM; a push on a thigh or a
    shin acts through a leg (it bends the knee, it can slide the sole), which no point mass holds."""
    link = df.drop_duplicates("trial_id").set_index("trial_id")["link"]
    cv = res["cv"]
    held_out = f"{res.get('held_out', 'cross_validated')}_mean"
    out = {}
    for axis in AXES:
        c = _total_rows(cv, axis)
        c = c.assign(link=c["trial_id"].map(link))
        out[axis] = {str(name): {"n": int(len(g)), held_out: float(g["r2_cv"].mean()),
                                 "null_constant_t_f_mean": float(g["r2_null"].mean())}
                     for name, g in c.groupby("link")}
    return out

