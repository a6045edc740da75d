"""Push trials of the engineered controller, in the schema of :mod:`vpush_lib.trials.rollouts`.

A positive control for the decoding of Sec. III-B: the engineered controller *is* an MJMPC
(receding horizon, ``t_f`` = :attr:`ControllerParams.t_f`) behind a whole-body QP, so fitting the
MJMPC to its recorded CoM must give R^2 near 1 if the fitting is sound, whatever the learned
policy does. Same pushes as :func:`vpush_lib.trials.rollouts.trial_pushes`, the same 25 Hz rows (the
controller runs at 500 Hz; a row is written every policy period), the action columns ``a_*`` NaN
(the controller commands torques, not PD targets).
"""

from __future__ import annotations

import dataclasses
import json
import os
import shutil
import sys
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from ..decoding.decoder import DecoderParams
from ..envs import reference_states
from ..envs.push_env import ValkyriePushEnv
from ..errors import EmptyResultError, ParameterError
from ..provenance import CONTROLLER_CODE, atomic_path, code_digest, params_hash, provenance
from ..sim.pushes import Push
from ..trials import store
from ..trials.rollouts import (
    STEP_COLUMNS,
    CollectConfig,
    partial_dir,
    run_chunks,
    step_row,
    trial_frame,
    trial_pushes,
    write_parquet,
)
from .controller import ControllerParams, EngineeredController
from .wbc import WBCParams

__all__ = ["run_controller_trial", "run_controller_chunk", "collect_controller", "settled", "decoder_params",
           "reference_trial", "loss_sources", "tracking_innovation", "RecordConfig", "record_reference_states"]


def run_controller_trial(ctl: EngineeredController, push: Push, trial_id: int, duration_s: float,
                         plan_log: list | None = None) -> dict:
    """One trial of ``ctl`` on its environment; returns ``{"rows", "acts", "trial"}`` like
    :func:`vpush_lib.trials.rollouts.run_trial`. With ``plan_log``, each row's reference (the
    controller's plan state the QP tracks then, :meth:`EngineeredController.plan_state`) is appended to it."""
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
        rows.append(step_row(env.info(m, acc, 0.0), nan_action))
        if plan_log is not None:
            plan_log.append(ctl.plan_state(t - env.dt))
        if fell:
            status, fell_at = "fell", float(t)
    trial = dict(trial_id=trial_id, impulse_ns=push.impulse_ns, direction_deg=push.direction_deg, link=push.link,
                 push_time_s=push.time_s, survived=(status == "ok"), fell_at_s=fell_at, status=status)
    return {"rows": rows, "acts": None, "trial": trial}


def run_controller_chunk(params: dict, pushes: list[Push], first_id: int, duration_s: float) -> pd.DataFrame:
    """Consecutive trials ``first_id, ...`` in a fresh environment and controller."""

    env = ValkyriePushEnv(sense_hz=100.0, episode_s=duration_s + 1.0)
    try:
        ctl = EngineeredController(env, ControllerParams(**params))
        frames = [trial_frame(run_controller_trial(ctl, push, first_id + k, duration_s), 0) for k, push in enumerate(pushes)]
    finally:
        env.close()
    return pd.concat(frames, ignore_index=True)


def settled(cfg: CollectConfig, params: ControllerParams | None = None) -> CollectConfig:
    """``cfg`` with its pushes at the controller's ``settle_s`` at the earliest, the trial lengthened
    by the same shift (the window after the push unchanged). The controller crouches from the
    nominal pose first; pushed before its CoM is at rest, the pre-push pose that the decoder takes
    for the controller's rest is off by up to 4 mm (:class:`~vpush_lib.control.controller.ControllerParams`)."""
    params = params or ControllerParams()
    return cfg.pushed_after(params.settle_s)


def collect_controller(cfg: CollectConfig | None = None, params: ControllerParams | None = None,
                       out_dir: str | os.PathLike = "data/trials", progress: bool = True,
                       use_cache: bool = True) -> Path:
    """Trials of the engineered controller into ``out_dir/controller_trials_<hash>.parquet``
    (joblib over ``cfg.n_jobs`` local processes; cached by the configuration's hash). The pushes
    start at ``params.settle_s`` or later (:func:`settled` makes such a configuration); default:
    200 trials over 0-100 N s."""
    from tqdm.auto import tqdm

    params = params or ControllerParams()
    cfg = settled(CollectConfig(n_trials=200, impulse_range_ns=(0.0, 100.0)), params) if cfg is None else cfg
    cfg.validate()
    if cfg.push_time_s < params.settle_s - 1e-9:
        raise ParameterError(f"CollectConfig.push_time_s={cfg.push_time_s} s: the engineered controller's pushes "
                             f"start once its crouch is at rest, allowed >= ControllerParams.settle_s="
                             f"{params.settle_s} s (controller_trials.settled(cfg) shifts them)")
    pdict = {k: (list(v) if isinstance(v, tuple) else v) for k, v in asdict(params).items()}
    c = asdict(cfg)
    c.pop("n_jobs")
    # the QP's own parameters too (joint limits, weights); schema 2: the QP tracks plan_state (ab57caf);
    # 3: its working-set KKT solve; 4: its joint-limit rows and the height row's weight (f61d755);
    # 5: the URDF's joint damping in its dynamics; 6: the 6 cm crouch, pushed at settle_s; 7: the swing
    # sole lands at land_speed (swing_path, its first lift tau^2 (1 - tau)^4); 8: its symmetric lift
    key = params_hash({"controller": pdict, "wbc": asdict(WBCParams()), "cfg": c, "schema": 8,
                       "code": code_digest(CONTROLLER_CODE)})  # and the code that made them
    out = Path(out_dir) / f"controller_trials_{key}.parquet"
    found = store.reusable(out_dir, "controller_trials", key) if use_cache else None  # checked, never stale
    if found is not None:
        return found
    parts = {"policy_digest": "engineered controller", "code_digest": code_digest(CONTROLLER_CODE),
             "settings": params_hash({"controller": pdict, "wbc": asdict(WBCParams()), "cfg": c, "schema": 8})}
    print(store.why_collect(out_dir, "controller_trials", parts, "the engineered controller", cfg.n_trials),
          file=sys.stderr)
    t_start = time.time()
    pushes = trial_pushes(cfg)
    chunks = [(i, pushes[i:i + cfg.chunk_size]) for i in range(0, len(pushes), cfg.chunk_size)]
    bar = tqdm(total=len(pushes), desc="controller trials", unit="trial", disable=not progress)
    partial = partial_dir(Path(out_dir), key)
    frames = run_chunks(run_controller_chunk, [(asdict(params), ch, first, cfg.duration_s) for first, ch in chunks],
                        [(first, len(ch)) for first, ch in chunks], partial, cfg.n_jobs, bar)
    bar.close()
    data = pd.concat(frames, ignore_index=True)
    data["link"] = data["link"].astype("category")
    data[STEP_COLUMNS] = data[STEP_COLUMNS].astype(np.float32)
    data["t"] = data["t"].astype(np.float64)
    meta = provenance(asdict(cfg), seed=cfg.seed, policy="engineered controller", controller=pdict, cache_key=key,
                      n_rows=len(data), wall_time_s=time.time() - t_start,
                      role=cfg.role, **parts)
    out.parent.mkdir(parents=True, exist_ok=True)
    write_parquet(data, out, meta)
    shutil.rmtree(partial, ignore_errors=True)  # the table is whole: its chunks go
    store.supersede(out_dir, "controller_trials", out)  # the table it replaces leaves the tree
    return out


def decoder_params(ctl: EngineeredController, **overrides):
    """The :class:`vpush_lib.decoding.decoder.DecoderParams` of the model the engineered controller
    implements: its plan period (``control_dt = plan_dt``), height bounds, step optimiser and height
    target (``z_nominal_m = ctl.z_target``, m: the starting CoM height less ``crouch_m``; measured
    at a reset of ``ctl``'s environment when ``ctl`` has not been reset) and the CoP rectangle its QP
    allows around each sole (``cop_half_m``). ``overrides`` go to
    ``DecoderParams`` (e.g. ``x_start``)."""

    if not hasattr(ctl, "z_target"):
        ctl.env.reset(seed=0)
        ctl.reset()
    kw = dict(control_dt=ctl.cp.plan_dt, z_bounds=tuple(ctl.cp.z_bounds), step=ctl.sp, z_nominal_m=float(ctl.z_target),
              cop_half_m=(float(ctl.wbc.p.half_length), float(ctl.wbc.p.half_width)))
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
        ref = ctl.plan_state(t - ctl.env.dt)[0]  # position row of (state, axis), the last tick's reference
        x_f = getattr(ctl, "x_f", np.full(2, np.nan))
        rows.append(dict(t=t, com_x=m["com"][0], com_y=m["com"][1], com_z=m["com"][2], ref_x=ref[0], ref_y=ref[1],
                         ref_z=ref[2], x_f_x=float(x_f[0]), x_f_y=float(x_f[1]), swinging=ctl.swing is not None,
                         steps=ctl.steps, fell=fell))
    return pd.DataFrame(rows)


def loss_sources(res: dict, df: pd.DataFrame, params: "DecoderParams", t_f_s: float, per_strategy: int = 10,
                 seed: int = 0, progress: bool = False) -> dict:
    """Where the decoding of the engineered controller loses R^2 (issue 19's rung b), measured on
    up to ``per_strategy`` trials of each strategy of ``res`` (:func:`vpush_lib.decoding.decoder.decode_frame`
    of the controller's trials ``df`` with ``params``), each run again with the controller's own
    plan beside it (the runs are deterministic: the recorded CoM comes back to the file's float32). Per trial and
    axis (x along the push, z), R^2 against the recorded CoM of:

    * ``reference``: the MJMPC reference the QP tracks at each sample (QP tracking error);
    * ``decoded``: the decoder's closed loop at the controller's own ``t_f_s`` (nothing fitted);
    * ``decoded_from_reference_start``: the same, started from the controller's reference state
      (position, velocity, acceleration) at the start sample instead of the 25 Hz record: the
      difference is the error of the measured start, its finite-difference acceleration above all;
    * z only, ``decoded_zero_start_acceleration``: started with zero vertical acceleration.

    Each trial is scored on its rerun, which the reference belongs to; ``replay_max_error_m`` is how
    far a rerun's CoM came from the file's (m, float32 rounding when the trial runs after the same
    trials as in the collection; more where it runs after others: the environment's reset does not
    restore all that PyBullet carries from one episode to the next, not traced further). Also the start acceleration's error (recorded less
    reference, m/s^2, along the axis). The
    reference is re-planned from the measured state every ``plan_dt``, so it stays near the CoM by
    construction; what the point mass cannot foresee after the start (the swing leg, the
    touchdown's impact) is what neither variant recovers. Returns medians per strategy and axis,
    overall, and the trial ids."""

    from tqdm.auto import tqdm

    from ..decoding.decoder import plan, trials_from_frame
    from ..decoding.scores import r2

    fits = res["fits"]
    kept = fits[(fits["axis"] == "x") & fits["kept"]]
    by_id = {t.start.trial_id: t for t in res["trials"]}
    rng = np.random.default_rng(seed)
    ids = []
    for _, g in kept.groupby("strategy", sort=True):
        ids += sorted(int(i) for i in rng.choice(g["trial_id"].to_numpy(), size=min(per_strategy, len(g)), replace=False))
    meta = df.groupby("trial_id").first()
    strategy = kept.set_index("trial_id")["strategy"]
    rows, fell_on_rerun = [], []
    env = ValkyriePushEnv(sense_hz=100.0, episode_s=5.0)
    try:
        ctl = EngineeredController(env, ControllerParams())
        for i in tqdm(ids, desc="rung (b) loss sources", disable=not progress):
            m, tr = meta.loc[i], by_id[i]
            st = tr.start
            push = Push(float(m["impulse_ns"]), float(m["direction_deg"]), str(m["link"]), float(m["push_time_s"]))
            ref: list = []
            rerun = trial_frame(run_controller_trial(ctl, push, i, float(df.loc[df["trial_id"] == i, "t"].max()) + 1e-6,
                                                     plan_log=ref), 0)
            ref = np.array(ref)  # (rows, (position, velocity, acceleration), (x, y, z))
            again = trials_from_frame(rerun)
            if not again:  # the rerun fell (see replay_max_error_m): counted, not scored
                fell_on_rerun.append(i)
                continue
            replay_error = max(float(np.max(np.abs(again[0].x - tr.x))) if len(again[0].x) == len(tr.x) else np.inf,
                               float(np.max(np.abs(again[0].z - tr.z))) if len(again[0].z) == len(tr.z) else np.inf)
            tr = again[0]  # everything below on the rerun, which the reference belongs to
            st = tr.start
            ts = rerun["t"].to_numpy()
            rows_at = np.clip(np.searchsorted(ts, st.t_start + st.dt * np.arange(st.n) - 1e-6), 0, len(ts) - 1)
            ref0 = ref[rows_at[0]]
            st_ref = dataclasses.replace(st, c0=ref0[0, :2].copy(), v0=ref0[1, :2].copy(), a0=ref0[2, :2].copy(),
                                         s0_z=ref0[:, 2].copy())
            st_zero = dataclasses.replace(st, s0_z=np.array([st.s0_z[0], st.s0_z[1], 0.0]))
            for axis in ("x", "z"):
                y = tr.y(axis)
                y_ref = (ref[rows_at, 0, :2] - st.origin) @ st.u if axis == "x" else ref[rows_at, 0, 2]
                a_err = float((st.a0 - ref0[2, :2]) @ st.u) if axis == "x" else float(st.s0_z[2] - ref0[2, 2])
                row = {"trial_id": i, "strategy": str(strategy.loc[i]), "axis": axis, "reference": r2(y, y_ref),
                       "decoded": r2(y, plan(st, axis, t_f_s, params)),
                       "decoded_from_reference_start": r2(y, plan(st_ref, axis, t_f_s, params)),
                       "start_acceleration_error_mps2": a_err, "replay_max_error_m": replay_error}
                if axis == "z":
                    row["decoded_zero_start_acceleration"] = r2(y, plan(st_zero, axis, t_f_s, params))
                rows.append(row)
    finally:
        env.close()
    table = pd.DataFrame(rows)
    cols = ["reference", "decoded", "decoded_from_reference_start", "decoded_zero_start_acceleration",
            "start_acceleration_error_mps2"]

    def medians(frame):
        return {c: float(frame[c].median()) for c in cols if c in frame and frame[c].notna().any()}

    return {"t_f_s": t_f_s, "per_strategy": per_strategy, "trial_ids": ids, "fell_on_rerun": fell_on_rerun,
            "replay_max_error_m": float(table["replay_max_error_m"].max()),
            "median_r2": {axis: {"all": medians(g), **{s_: medians(gs) for s_, gs in g.groupby("strategy")},
                                 "n": int(len(g))} for axis, g in table.groupby("axis")}}


def tracking_innovation(df: pd.DataFrame, per_link: int = 6, window_s: float = 1.0, min_impulse_ns: float = 40.0,
                        seed: int = 0, progress: bool = False) -> dict:
    """How far the engineered controller's CoM leaves its own plan after a push, by the pushed link:
    up to ``per_link`` surviving trials of ``df`` per link, pushed with at least ``min_impulse_ns``,
    are run again and, at each re-plan over ``window_s`` after the push has ended, the measured CoM
    velocity is compared with the last plan's at that instant
    (:attr:`EngineeredController.innovations`). A point mass that moves as planned leaves zero:
    the MJMPC's own model then holds, and the decoder, which runs that model, can recover it. Per
    link: ``n`` and the median and the largest over trials of the RMS innovation (m/s, per 20 ms
    re-plan) along the push and vertically, in double support and during a swing (single support: the CoP on one sole
    bounds what the QP realises), under ``by_link``; the trial ids under ``trial_ids``."""
    from tqdm.auto import tqdm

    meta = df.groupby("trial_id").first()
    pool = meta[meta["survived"].astype(bool) & (meta["impulse_ns"] >= min_impulse_ns)]
    rng = np.random.default_rng(seed)
    ids = {str(link): sorted(int(i) for i in rng.choice(g.index.to_numpy(), size=min(per_link, len(g)), replace=False))
           for link, g in pool.groupby("link", sort=True)}
    env = ValkyriePushEnv(sense_hz=100.0, episode_s=5.0)
    out: dict = {"window_s": window_s, "min_impulse_ns": min_impulse_ns, "trial_ids": ids, "by_link": {}}
    try:
        ctl = EngineeredController(env, ControllerParams())
        for link, chosen in tqdm(ids.items(), desc="tracking innovation", disable=not progress):
            per_trial = []
            for i in chosen:
                m = meta.loc[i]
                push = Push(float(m["impulse_ns"]), float(m["direction_deg"]), link, float(m["push_time_s"]))
                t_end = push.time_s + push.duration_s
                ctl.run([push], t_end + window_s)
                a = np.radians(push.direction_deg)
                u = np.array([np.cos(a), np.sin(a), 0.0])
                rms = {}
                for phase, swinging in (("double_support", False), ("swing", True)):
                    dv = np.array([[float(v @ u), float(v[2])] for t, _, v, sw in ctl.innovations
                                   if t_end < t <= t_end + window_s and sw == swinging]).reshape(-1, 2)
                    rms[phase] = np.sqrt(np.mean(dv ** 2, axis=0)) if len(dv) else None
                per_trial.append(rms)
            summary = {"n": len(chosen)}
            for phase in ("double_support", "swing"):
                for j, axis in enumerate(("along_push", "vertical")):
                    vals = [r[phase][j] for r in per_trial if r[phase] is not None]
                    summary[f"rms_{phase}_{axis}_mps_median"] = float(np.median(vals)) if vals else None
                    summary[f"rms_{phase}_{axis}_mps_max"] = float(np.max(vals)) if vals else None
            out["by_link"][link] = summary
    finally:
        env.close()
    return out


# ---------------------------------------------------------------- reference states (RSI)
@dataclass
class RecordConfig:
    """Which engineered-controller episodes give reference states.

    ``n_pushes`` pelvis pushes with impulses uniform in ``impulse_range_ns`` (N s) and directions
    uniform all around; from each episode that survives and steps, one state every policy period
    from the end of the push for ``window_s`` (s).
    """

    n_pushes: int = 40
    impulse_range_ns: tuple[float, float] = (50.0, 90.0)
    window_s: float = 0.8
    push_time_s: float = 0.3
    after_s: float = 2.5
    seed: int = 0

    def validate(self) -> None:
        lo, hi = self.impulse_range_ns
        checks = [("n_pushes", self.n_pushes >= 1, ">= 1"),
                  ("impulse_range_ns", 0.0 <= lo <= hi <= 250.0, "0 <= low <= high <= 250 N s"),
                  ("window_s", 0.0 < self.window_s <= self.after_s, "(0, after_s] s"),
                  ("push_time_s", 0.0 <= self.push_time_s <= 5.0, "[0, 5] s"),
                  ("after_s", 0.0 < self.after_s <= 30.0, "(0, 30] s")]
        for name, ok, allowed in checks:
            if not ok:
                raise ParameterError(f"RecordConfig.{name}={getattr(self, name)!r} is out of range: allowed {allowed}")


def record_reference_states(cfg: RecordConfig, out: str | os.PathLike, progress: bool = True) -> Path:
    """Run the engineered controller's pushed episodes and write their reference states to ``out``
    (``.npz``, atomically; the provenance as a JSON string under ``provenance``). Returns the path."""
    from tqdm.auto import tqdm


    cfg.validate()
    rng = np.random.default_rng(cfg.seed)
    env = ValkyriePushEnv(sense_hz=100.0, episode_s=60.0)
    states: list[dict[str, np.ndarray]] = []
    kept = 0
    try:
        ctl = EngineeredController(env)
        for i in tqdm(range(cfg.n_pushes), desc="reference states", disable=not progress):
            push = Push(float(rng.uniform(*cfg.impulse_range_ns)), float(rng.uniform(0.0, 360.0)), "pelvis",
                        cfg.push_time_s)
            t_end = push.time_s + push.duration_s
            episode, fell = [], False
            for t, _, fell in ctl.episode([push], t_end + cfg.after_s, seed=i):  # noqa: B007 - the last value is read after the loop
                if t_end - 1e-9 <= t <= t_end + cfg.window_s + 1e-9:
                    episode.append(reference_states.capture(env))
            if not fell and ctl.steps > 0:
                states += episode
                kept += 1
    finally:
        env.close()
    if not states:
        raise EmptyResultError(f"no pushed episode of the engineered controller survived with a step "
                               f"(impulse_range_ns={cfg.impulse_range_ns}); nothing written to {out}")
    arrays = {k: np.stack([s[k] for s in states]) for k in reference_states.KEYS}
    meta = provenance(asdict(cfg), seed=cfg.seed, episodes_kept=kept, states=len(states))
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(out) as tmp:
        with open(tmp, "wb") as fh:
            np.savez_compressed(fh, provenance=json.dumps(meta, default=str), **arrays)
    return out
