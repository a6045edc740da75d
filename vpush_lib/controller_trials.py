"""Push trials of the engineered controller, in the schema of :mod:`vpush_lib.rollouts`.

A positive control for the decoding of Sec. III-B: the engineered controller *is* an MJMPC
(receding horizon, ``t_f`` = :attr:`ControllerParams.t_f`) behind a whole-body QP, so fitting the
MJMPC to its recorded CoM must give R^2 near 1 if the fitting is sound, whatever the learned
policy does. Same pushes as :func:`vpush_lib.rollouts.trial_pushes`, the same 25 Hz rows (the
controller runs at 500 Hz; a row is written every policy period), the action columns ``a_*`` NaN
(the controller commands torques, not PD targets).
"""

from __future__ import annotations

import os
import time
from dataclasses import asdict
from pathlib import Path

import numpy as np
import pandas as pd

from .controller import ControllerParams, EngineeredController
from .provenance import params_hash, provenance
from .pushes import Push
from .rollouts import STEP_COLUMNS, CollectConfig, _frame, _row, joblib_frames, trial_pushes, write_parquet


def run_controller_trial(ctl: EngineeredController, push: Push, trial_id: int, duration_s: float) -> dict:
    """One trial of ``ctl`` on its environment; returns ``{"rows", "acts", "trial"}`` like
    :func:`vpush_lib.rollouts.run_trial`."""
    env = ctl.env
    rows = []
    v_last = None
    status, fell_at = "ok", float("nan")
    nan_action = np.full(11, np.nan)
    for t, m, fell in ctl.episode([push], duration_s, seed=trial_id):
        v = m["com_vel"]
        acc = np.zeros(3) if v_last is None else (v - v_last) / (env.substeps * env.dt)
        v_last = v.copy()
        env.t = t
        rows.append(_row(env._info(m, acc, 0.0), nan_action))
        if fell:
            status, fell_at = "fell", float(t)
    trial = dict(trial_id=trial_id, impulse_ns=push.impulse_ns, direction_deg=push.direction_deg, link=push.link,
                 push_time_s=push.time_s, survived=(status == "ok"), fell_at_s=fell_at, status=status)
    return {"rows": rows, "acts": None, "trial": trial}


def run_controller_chunk(params: dict, pushes: list[Push], first_id: int, duration_s: float) -> pd.DataFrame:
    """Consecutive trials ``first_id, ...`` in a fresh environment and controller."""
    from .env import ValkyriePushEnv

    env = ValkyriePushEnv(sense_hz=100.0, episode_s=duration_s + 1.0)
    try:
        ctl = EngineeredController(env, ControllerParams(**params))
        frames = [_frame(run_controller_trial(ctl, push, first_id + k, duration_s), 0) for k, push in enumerate(pushes)]
    finally:
        env.close()
    return pd.concat(frames, ignore_index=True)


def collect_controller(cfg: CollectConfig = CollectConfig(n_trials=200, impulse_range_ns=(0.0, 100.0)),
                       params: ControllerParams | None = None, out_dir: str | os.PathLike = "data/trials",
                       progress: bool = True, use_cache: bool = True) -> Path:
    """Trials of the engineered controller into ``out_dir/controller_trials_<hash>.parquet``
    (joblib over ``cfg.n_jobs`` local processes; cached by the configuration's hash)."""
    from tqdm.auto import tqdm

    cfg.validate()
    params = params or ControllerParams()
    pdict = {k: (list(v) if isinstance(v, tuple) else v) for k, v in asdict(params).items()}
    c = asdict(cfg)
    c.pop("n_jobs")
    key = params_hash({"controller": pdict, "cfg": c, "schema": 1})
    out = Path(out_dir) / f"controller_trials_{key}.parquet"
    if use_cache and out.is_file():
        return out
    t_start = time.time()
    pushes = trial_pushes(cfg)
    chunks = [(i, pushes[i:i + cfg.chunk_size]) for i in range(0, len(pushes), cfg.chunk_size)]
    bar = tqdm(total=len(pushes), desc="controller trials", unit="trial", disable=not progress)
    frames = joblib_frames(run_controller_chunk, [(asdict(params), ch, first, cfg.duration_s) for first, ch in chunks],
                           [len(ch) for _, ch in chunks], cfg.n_jobs, bar)
    bar.close()
    data = pd.concat(frames, ignore_index=True)
    data["link"] = data["link"].astype("category")
    data[STEP_COLUMNS] = data[STEP_COLUMNS].astype(np.float32)
    data["t"] = data["t"].astype(np.float64)
    meta = provenance(asdict(cfg), seed=cfg.seed, policy="engineered controller", controller=pdict, cache_key=key,
                      n_rows=len(data), wall_time_s=time.time() - t_start)
    out.parent.mkdir(parents=True, exist_ok=True)
    return write_parquet(data, out, meta)


def decoder_params(ctl: EngineeredController, **overrides):
    """The :class:`vpush_lib.decoder.DecoderParams` of the model the engineered controller
    implements: its plan period (``control_dt = plan_dt``), height bounds, step optimiser and height
    target (``z_nominal_m = ctl.z_target``, m: the starting CoM height less ``crouch_m``; measured
    at a reset of ``ctl``'s environment when ``ctl`` has not been reset). ``overrides`` go to
    ``DecoderParams`` (e.g. ``x_start``)."""
    from .decoder import DecoderParams

    if not hasattr(ctl, "z_target"):
        ctl.env.reset(seed=0)
        ctl.reset()
    kw = dict(control_dt=ctl.cp.plan_dt, z_bounds=tuple(ctl.cp.z_bounds), step=ctl.sp, z_nominal_m=float(ctl.z_target))
    kw.update(overrides)
    return DecoderParams(**kw)


def reference_trial(ctl: EngineeredController, push: Push, duration_s: float, seed: int = 0) -> pd.DataFrame:
    """One trial of ``ctl`` with its own plan beside the outcome, per policy period: the actual CoM
    (``com_*``, m), the MJMPC reference the QP tracks at that tick (``ref_*``), the step optimiser's
    horizontal target (``x_f_x``, ``x_f_y``), whether a foot swings, the number of steps so far and
    ``fell``. Where the decoding of the controller loses R^2, this tells QP tracking error
    (actual against reference) from the decoder's model error (decoded plan against reference)."""
    rows = []
    for t, m, fell in ctl.episode([push], duration_s, seed=seed):
        plan = ctl.plan
        k = min(int((t - ctl.env.dt - plan["t0"]) / ctl.cp.plan_dt) + 1, len(plan["s"]) - 1)
        ref = plan["s"][k][0]  # position row of (state, axis)
        x_f = getattr(ctl, "x_f", np.full(2, np.nan))
        rows.append(dict(t=t, com_x=m["com"][0], com_y=m["com"][1], com_z=m["com"][2], ref_x=ref[0], ref_y=ref[1],
                         ref_z=ref[2], x_f_x=float(x_f[0]), x_f_y=float(x_f[1]), swinging=ctl.swing is not None,
                         steps=ctl.steps, fell=fell))
    return pd.DataFrame(rows)
