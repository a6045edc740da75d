"""The a0-fitted fit: a documented negative, kept only behind ``data/results/table_ii_a0_fitted.json``.

**Not the decoder** (:mod:`.decoder` is). Its "cross-validation" fits each held-out trial's start
acceleration and plans to that trial's own recorded rest, so it reads the trial it scores
(``tests/decoding/test_decoder.py::test_a0_fitted_cross_validation_leaks``); the study reports it
to show what that leak is worth, never as Table II. What it does:

Per trial and axis, from the end of the push on:

* ``x``: the horizontal CoM displacement along the push direction (m) - the sagittal axis for
  front/back pushes; ``z``: the CoM height (m).
* The MJMPC starts one sample after the push from the recorded position and velocity. The start
  acceleration cannot be read off 25 Hz samples: the one-sample difference holds the ankle's sharp
  reaction as the push ends (e.g. -1.4 m/s^2 where the CoM then keeps moving out for 0.4 s). It
  is estimated with ``t_f`` by least squares (``accel="fit"``, the default; the MJMPC trajectory
  is linear in it), as an initial state is in system identification. ``accel="slope"`` takes the
  slope of a line through the first 0.12 s of recorded velocity, ``accel="measured"`` the
  one-sample difference; chapter III-B compares the three.
* The MJMPC ends at rest at ``x_f``: the recorded final position (the mean of the last 0.2 s), where
  the policy brought the CoM to rest - a step location for stepping trials, and for ``z`` a rest
  height that can differ from the pre-push one by millimetres (``z_target="pre_push"`` uses that).
* ``t_f`` minimises the squared error between the MJMPC trajectory and the recording, over the grid
  ``t_f = N dt`` (``dt`` = the 25 Hz sample period).
* ``horizon="shrinking"`` (the default, eq. (5) as stated) plans to rest at the fixed time ``t_f``;
  ``horizon="receding"`` re-plans ``t_f`` ahead at every step, a time-invariant closed loop that
  comes to rest exponentially (:func:`vpush_lib.decoding.mpc_loop.receding_trajectory`): the scheme of the
  engineered controller, so the fit of its own trials must recover its horizon.

Trials whose peak displacement on an axis stays within the policy's unpushed sway
(:func:`noise_floor`) hold no recovery to decode: R^2 of a flat signal measures noise. They are
counted but left out of Fig. 9 and Table II on that axis.

Fig. 9: ``t_f`` against the peak CoM displacement, with a piecewise-linear and a quadratic model.
Table II: k-fold cross-validation over trials; the model fitted on the training folds predicts
``t_f`` for each held-out trial from its displacement (its start acceleration is estimated for
that ``t_f``, as above), and R^2 (:func:`r2`, ``sklearn.metrics.r2_score``'s)
compares the MJMPC trajectory with the recording; mean and standard deviation per strategy and axis.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from sklearn.model_selection import KFold

from ..decoding import mjmpc
from ..decoding.mpc_loop import receding_trajectory
from ..decoding.scores import AXES, WINDOW_S, r2
from ..decoding.tf_law import TfModel, fit_tf_model, fit_tf_model_or_none  # noqa: F401 (TfModel: old pickles)
from ..decoding.trial import noise_floor
from ..errors import ParameterError
from ..provenance import (
    FIT_CODE,
    atomic_path,
    code_digest,
    file_sha256,
    load_pickle,
    params_hash,
    provenance,
    write_json,
)
from ..trials.rollouts import read_trials
from ..trials.strategies import STRATEGIES, calibrate, label_steps, label_trials

__all__ = ["Segment", "initial_acceleration", "segments", "used", "ACCEL_MODES", "HORIZONS", "check_horizon",
           "start_state", "fitted_trajectory", "simulate", "fit_t_f", "per_trial_fits", "cross_validate", "table_ii",
           "fit_dataset", "cached_fit"]

@dataclass
class Segment:
    """One trial's post-push signal on one axis: samples ``y`` (m) every ``dt`` (s), start state ``s0``
    ``[y, ydot, yddot]`` and rest target ``y_f``."""

    trial_id: int
    axis: str
    y: np.ndarray
    dt: float
    s0: np.ndarray
    y_f: float
    a_slope: float = float("nan")

    @property
    def displacement(self) -> float:
        """Peak displacement from the start (m), the abscissa of Fig. 9."""
        return float(np.max(np.abs(self.y - self.y[0])))


def initial_acceleration(v: np.ndarray, dt: float, accel_window_s: float = 0.12) -> float:
    """Slope (m/s^2) of the least-squares line through the first ``accel_window_s`` of the velocity
    samples ``v`` (m/s) taken every ``dt`` (s); at least two samples."""
    n = min(len(v), max(2, int(round(accel_window_s / dt)) + 1))
    return float(np.polyfit(np.arange(n) * dt, np.asarray(v[:n], dtype=float), 1)[0])


def segments(df: pd.DataFrame, push_duration_s: float = 0.1, rest_window_s: float = 0.2,
             window_s: float | None = WINDOW_S, accel_window_s: float = 0.12, z_target: str = "rest") -> list[Segment]:
    """Post-push segments of every surviving trial, both axes, ``window_s`` long (None: to the end);
    ``s0`` holds the one-sample acceleration, ``a_slope`` :func:`initial_acceleration` over ``accel_window_s``;
    ``z_target`` is ``"rest"`` (the recorded final height) or ``"pre_push"``."""
    if z_target not in ("rest", "pre_push"):
        raise ParameterError(f"z_target must be 'rest' or 'pre_push', got {z_target!r}")
    out = []
    for tid, g in df.groupby("trial_id", sort=True):
        g = g.sort_values("t")
        if not bool(g["survived"].iloc[0]) or len(g) < 10:
            continue
        t = g["t"].to_numpy()
        dt = float(np.median(np.diff(t)))
        t_end = float(g["push_time_s"].iloc[0]) + push_duration_s
        pre = g[t <= float(g["push_time_s"].iloc[0]) + 1e-9]
        # the first sample whose acceleration (a difference over one step) no longer holds the push
        post = g[t >= t_end + dt - 1e-9]
        if window_s is not None:
            post = post[post["t"].to_numpy() <= t_end + dt + window_s + 1e-9]
        if len(post) < 8 or len(pre) < 1:
            continue
        a = np.radians(float(g["direction_deg"].iloc[0]))
        u = np.array([np.cos(a), np.sin(a)])
        origin = pre[["com_x", "com_y"]].to_numpy()[-1]
        x = (post[["com_x", "com_y"]].to_numpy() - origin) @ u
        vx = post[["com_vx", "com_vy"]].to_numpy() @ u
        ax = post[["com_ax", "com_ay"]].to_numpy() @ u
        ax0 = initial_acceleration(vx, dt, accel_window_s)
        n_rest = max(1, int(round(rest_window_s / dt)))
        out.append(Segment(int(tid), "x", x, dt, np.array([x[0], vx[0], ax[0]]), float(np.mean(x[-n_rest:])), ax0))
        z = post["com_z"].to_numpy(dtype=float)
        vz = post["com_vz"].to_numpy(dtype=float)
        z_f = float(np.mean(z[-n_rest:])) if z_target == "rest" else float(pre["com_z"].to_numpy()[-1])
        out.append(Segment(int(tid), "z", z, dt, np.array([z[0], vz[0], post["com_az"].iloc[0]]), z_f,
                           initial_acceleration(vz, dt, accel_window_s)))
    return out


def used(fits: pd.DataFrame) -> pd.DataFrame:
    """The per-trial fits that enter Fig. 9 and Table II: those above the noise floor (and, for the
    decoder's fits, decidable: ``kept``)."""
    if "kept" in fits.columns:
        return fits[fits["kept"]]
    return fits[fits["above_floor"]] if "above_floor" in fits.columns else fits


ACCEL_MODES = ("fit", "slope", "measured")
#: How the MJMPC's plan ends (see :func:`vpush_lib.decoding.mpc_loop.closed_loop`): at the fixed time ``t_f`` after the push
#: (``"shrinking"``, eq. (5) as the paper states it), or always ``t_f`` ahead (``"receding"``, the
#: engineered controller's scheme; then ``t_f`` is a horizon and the CoM comes to rest exponentially).
HORIZONS = ("shrinking", "receding")


def check_horizon(horizon: str) -> str:
    """``horizon`` if it is one of :data:`HORIZONS`, else ``ValueError`` naming the allowed values."""
    if horizon not in HORIZONS:
        raise ParameterError(f"horizon must be one of {HORIZONS}, got {horizon!r}")
    return horizon


def _plan(s0: np.ndarray, y_f: float, t_f: float, dt: float, n: int, horizon: str,
          bounds: mjmpc.Bounds = mjmpc.UNBOUNDED) -> np.ndarray:
    """MJMPC states (n x 3) from ``s0`` to rest at ``y_f`` for ``horizon`` (see :data:`HORIZONS`)."""
    if horizon == "shrinking":
        return mjmpc.trajectory(s0, y_f, t_f, dt, n, bounds)
    check_horizon(horizon)
    if bounds.active:
        raise ParameterError("horizon='receding' is fitted without bounds (bounds must be mjmpc.UNBOUNDED)")
    return receding_trajectory(s0, y_f, t_f, dt, n)


def start_state(seg: Segment, t_f: float, accel: str = "fit", horizon: str = "shrinking") -> np.ndarray:
    """The MJMPC's start state ``[y, ydot, yddot]`` for final time ``t_f``: recorded position and
    velocity, and the acceleration of ``accel`` (see the module docstring). With ``"fit"`` the
    acceleration minimises the squared error: the unbounded trajectory is ``base + a0 g``."""
    if accel not in ACCEL_MODES:
        raise ParameterError(f"accel must be one of {ACCEL_MODES}, got {accel!r}")
    s0 = np.array(seg.s0, dtype=float)
    if accel == "slope":
        s0[2] = seg.a_slope
    elif accel == "fit":
        s0[2] = 0.0
        n = len(seg.y)
        base = _plan(s0, seg.y_f, t_f, seg.dt, n, horizon)[:, 0]
        g = _plan(np.array([0.0, 0.0, 1.0]), 0.0, t_f, seg.dt, n, horizon)[:, 0]
        gg = float(g @ g)
        s0[2] = float(g @ (seg.y - base)) / gg if gg > 0 else 0.0
    return s0


def fitted_trajectory(seg: Segment, t_f: float, accel: str = "fit",
                      bounds: mjmpc.Bounds = mjmpc.UNBOUNDED, horizon: str = "shrinking") -> np.ndarray:
    """MJMPC position/velocity/acceleration (n x 3) at the segment's sample times."""
    return _plan(start_state(seg, t_f, accel, horizon), seg.y_f, t_f, seg.dt, len(seg.y), horizon, bounds)


def simulate(seg: Segment, t_f: float, bounds: mjmpc.Bounds = mjmpc.UNBOUNDED, accel: str = "fit",
             horizon: str = "shrinking") -> np.ndarray:
    """MJMPC positions at the segment's sample times for final time (or horizon) ``t_f``."""
    return fitted_trajectory(seg, t_f, accel, bounds, horizon)[:, 0]


def fit_t_f(seg: Segment, t_range: tuple[float, float] = (0.12, 4.0),
            bounds: mjmpc.Bounds = mjmpc.UNBOUNDED, accel: str = "fit",
            horizon: str = "shrinking") -> tuple[float, float]:
    """Least-squares ``t_f`` on the grid ``N dt`` within ``t_range``; returns ``(t_f, R^2)``."""
    n_lo = max(3, int(np.ceil(t_range[0] / seg.dt)))
    n_hi = max(n_lo, int(np.floor(t_range[1] / seg.dt)))
    best, best_sse = n_lo, np.inf
    for n in range(n_lo, n_hi + 1):
        try:
            sse = float(np.sum((simulate(seg, n * seg.dt, bounds, accel, horizon) - seg.y) ** 2))
        except mjmpc.MJMPCInfeasible:
            continue
        if sse < best_sse:
            best, best_sse = n, sse
    t_f = best * seg.dt
    return t_f, r2(seg.y, simulate(seg, t_f, bounds, accel, horizon))


# ---------------------------------------------------------------- Table II
def per_trial_fits(df: pd.DataFrame, progress: bool = False, accel: str = "fit",
                   horizon: str = "shrinking") -> pd.DataFrame:
    """One row per (trial, axis): fitted ``t_f`` and start acceleration ``a0``, in-sample R^2,
    displacement, trial strategy and whether it is above the noise floor."""
    from tqdm.auto import tqdm

    check_horizon(horizon)
    th = calibrate(df)
    if "strategy" not in df.columns:
        df = df.assign(strategy=label_steps(df, th))
    labels = label_trials(df, th)
    floor = noise_floor(df)
    rows = []
    for seg in tqdm(segments(df), desc="fit t_f", disable=not progress):
        t_f, score = fit_t_f(seg, accel=accel, horizon=horizon)
        rows.append(dict(trial_id=seg.trial_id, axis=seg.axis, t_f=t_f, r2_fit=score,
                         a0=float(start_state(seg, t_f, accel, horizon)[2]),
                         displacement=seg.displacement, strategy=labels.get(seg.trial_id, "ankle"),
                         above_floor=seg.displacement >= floor[seg.axis]))
    out = pd.DataFrame(rows)
    out.attrs["noise_floor_m"] = floor
    return out


def cross_validate(df: pd.DataFrame, fits: pd.DataFrame | None = None, k: int = 5, seed: int = 0,
                   kind: str = "piecewise", accel: str = "fit", horizon: str = "shrinking") -> pd.DataFrame:
    """k-fold CV over trials: one row per held-out (trial, axis) with predicted ``t_f`` and R^2."""
    if k < 2:
        raise ParameterError(f"k must be >= 2 folds, got {k}")
    fits = used(per_trial_fits(df, accel=accel, horizon=horizon) if fits is None else fits)
    segs = {(s.trial_id, s.axis): s for s in segments(df)}
    trials = np.array(sorted(fits["trial_id"].unique()))
    if len(trials) < k:
        raise ParameterError(f"k={k} folds need at least {k} surviving trials above the noise floor, got {len(trials)}")
    rows = []
    for fold, (tr, te) in enumerate(KFold(k, shuffle=True, random_state=seed).split(trials)):
        train_ids, test_ids = set(trials[tr]), set(trials[te])
        for axis in AXES:
            f_ax = fits[fits["axis"] == axis]
            train = f_ax[f_ax["trial_id"].isin(train_ids)]
            if len(train) < 3:
                continue  # too few trials above the noise floor on this axis: its row stays empty
            model = fit_tf_model(train["displacement"].to_numpy(), train["t_f"].to_numpy(), kind)
            for _, row in f_ax[f_ax["trial_id"].isin(test_ids)].iterrows():
                seg = segs[(int(row["trial_id"]), axis)]
                t_hat = float(model.predict(seg.displacement))
                rows.append(dict(fold=fold, trial_id=int(row["trial_id"]), axis=axis, strategy=row["strategy"],
                                 t_f_pred=t_hat, r2=r2(seg.y, simulate(seg, t_hat, accel=accel, horizon=horizon))))
    return pd.DataFrame(rows)


def table_ii(cv: pd.DataFrame) -> pd.DataFrame:
    """Mean and std of R^2 per axis (rows) and strategy (columns), plus the total and trial counts."""
    out = {}
    for axis in AXES:
        c = cv[cv["axis"] == axis]
        row = {}
        for s in STRATEGIES:
            v = c.loc[c["strategy"] == s, "r2"]
            row[(s, "mean")] = float(v.mean()) if len(v) else np.nan
            row[(s, "std")] = float(v.std(ddof=0)) if len(v) else np.nan
            row[(s, "n")] = int(len(v))
        row[("total", "mean")] = float(c["r2"].mean())
        row[("total", "std")] = float(c["r2"].std(ddof=0))
        row[("total", "n")] = int(len(c))
        out[axis.upper()] = row
    return pd.DataFrame(out).T


def fit_dataset(trials: str | os.PathLike | pd.DataFrame, k: int = 5, seed: int = 0,
                out_dir: str | os.PathLike | None = None, kind: str = "piecewise", accel: str = "fit",
                horizon: str = "shrinking") -> dict[str, Any]:
    """Fits, Fig. 9 models, CV and Table II for a trial file; optionally written to ``out_dir``."""

    df = read_trials(trials) if not isinstance(trials, pd.DataFrame) else trials
    fits = per_trial_fits(df, accel=accel, horizon=horizon)
    if fits.empty:
        raise ParameterError("no surviving trial long enough to fit")
    cv = cross_validate(df, fits, k=k, seed=seed, kind=kind, accel=accel, horizon=horizon)
    table = table_ii(cv)
    kept = used(fits)
    models = {axis: fit_tf_model_or_none(kept.loc[kept.axis == axis, "displacement"], kept.loc[kept.axis == axis, "t_f"],
                                         kind) for axis in AXES}
    floor = fits.attrs.get("noise_floor_m", {})
    excluded = {axis: int((~fits.loc[fits.axis == axis, "above_floor"]).sum()) for axis in AXES}
    result = {"fits": fits, "cv": cv, "table_df": table, "models": models, "noise_floor_m": floor, "accel": accel,
              "horizon": horizon,
              "excluded_below_floor": excluded,
              "table": {ax: {s: table.loc[ax.upper(), (s, "mean")] for s in (*STRATEGIES, "total")} for ax in AXES}}
    if out_dir is not None:
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)

        for name, frame in (("fits", fits), ("cv", cv)):
            with atomic_path(out / f"{name}.parquet") as tmp:
                frame.to_parquet(tmp)
        write_json(out / "table_ii_a0_fitted.json", provenance({"k": k, "kind": kind, "accel": accel, "horizon": horizon}, seed=seed, table=result["table"],
                                                     noise_floor_m=floor, excluded_below_floor=excluded,
                                                     models={a: None if m is None else
                                                             {"kind": m.kind, "coef": m.coef, "knot": m.knot}
                                                             for a, m in models.items()}))
    return result


def cached_fit(trial_path: str | os.PathLike, k: int = 5, seed: int = 0, kind: str = "piecewise",
               cache_dir: str | os.PathLike = "data/cache", accel: str = "fit",
               horizon: str = "shrinking") -> dict[str, Any]:
    """:func:`fit_dataset` on a trial file, cached by the file's hash and the parameters."""
    import pickle


    key = params_hash({"file": file_sha256(trial_path), "k": k, "seed": seed, "kind": kind, "accel": accel, "v": 5,
                       "code": code_digest(FIT_CODE),
                       **({} if horizon == "shrinking" else {"horizon": horizon})})
    path = Path(cache_dir) / f"fit_{key}.pkl"
    if path.is_file():
        with open(path, "rb") as fh:
            return load_pickle(fh)
    result = fit_dataset(trial_path, k=k, seed=seed, kind=kind, accel=accel, horizon=horizon)
    kept = used(result["fits"])
    result["models_quadratic"] = {axis: fit_tf_model_or_none(kept.loc[kept.axis == axis, "displacement"],
                                                             kept.loc[kept.axis == axis, "t_f"], "quadratic")
                                  for axis in AXES}
    with atomic_path(path) as tmp:
        with open(tmp, "wb") as fh:
            pickle.dump(result, fh)
    return result
