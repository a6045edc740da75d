"""How much white marker noise costs the recordings path, with and without the low-pass (:mod:`.filtering`).

Every decoding here goes through the loaders (:func:`vpush_lib.human.loaders.load_recordings`):
the CoM positions, with white Gaussian noise of ``noise_m`` (m, standard deviation, each axis),
are written as a tabular recording and read back, so that the velocity and acceleration the
decoder starts from are differences of noisy positions, filtered at ``cutoff_hz`` or not
(0), while each plan is scored against the noisy positions as recorded.

Three sources:

* **Synthetic**: the paper's closed loop with a known ``t_f`` law
  (:func:`vpush_lib.decoding.validation.synthetic.closed_loop_trials`, the decoder's rung (a): minimum-jerk
  plans re-solved every control period, steps from the step optimiser), sampled at ``rate_hz``
  and decoded with the body that made it (:class:`~vpush_lib.decoding.params.DecoderParams`, the
  control period the sample period where it is under 20 ms). The generator gives exact derivative
  columns, and its height steps to ``z_f + dz0`` at the start sample, which no marker records; its
  recordings here dip over the push instead (a quintic from rest to rest, :func:`_continuous_height`),
  the height from the start sample on unchanged.
* **Surrogate humans** (:func:`vpush_lib.human.surrogate.surrogate_trials`, 25 Hz), decoded with a
  person's body (:func:`vpush_lib.human.body.human_decoder_params`), the surrogate's own marker
  noise (``HumanParams.marker_noise_m``) set to each level.

* **The shipped policy** (:func:`policy_cells`): ``n_policy`` of its surviving trials, taken from
  the trial table the results build decodes for Table II (``vpush_lib.report.results.policy_trials``),
  their CoM with the same noise, written as a recording and decoded through the loaders with the
  robot's decoder (Table II's). A robot decodes from a state estimate, not from the simulator's
  ground truth; the cell ``recorded_derivatives`` is the same trials decoded from the simulator's
  own velocity and acceleration, as Table II decodes them.

Each cell reports the cross-validated R^2 (k-fold over trials, Table II's ``total``), mean and
median, on X and Z. The results step ``noise_robustness`` (:mod:`vpush_lib.report.human_steps`)
writes the study's file with all three sources; ``python -m vpush_lib.human.noise_robustness OUT.json``
(``--help`` for the sizes) writes the first two.
"""

from __future__ import annotations

import os
import sys
import tempfile
from pathlib import Path

import numpy as np
import pandas as pd

from ..decoding.params import DecoderParams
from ..decoding.scores import AXES
from .filtering import DEFAULT_CUTOFF_HZ

__all__ = ["NOISE_LEVELS_M", "RATES_HZ", "CUTOFFS_HZ", "TABLE_COLUMNS", "add_marker_noise", "as_recording",
           "read_recording", "synthetic_recordings", "surrogate_recordings", "synthetic_params", "decode_recordings",
           "policy_recordings", "policy_cells", "decode_cells", "sweep", "write_sweep"]

#: White marker noise (m, standard deviation per axis): the issue's 0, 0.5, 1 and 2 mm.
NOISE_LEVELS_M = (0.0, 0.0005, 0.001, 0.002)
#: Sample rates of the synthetic recordings (Hz).
RATES_HZ = (25.0, 100.0, 200.0)
#: The low-pass (Winter's default) and none.
CUTOFFS_HZ = (DEFAULT_CUTOFF_HZ, 0.0)
#: The columns of a tabular recording (:func:`vpush_lib.human.loaders.read_table`) written here.
TABLE_COLUMNS = ("trial_id", "t", "com_x", "com_y", "com_z", "impulse_ns", "push_time_s", "direction_deg",
                 "left_foot_x", "left_foot_y", "left_foot_z", "right_foot_x", "right_foot_y", "right_foot_z")


def add_marker_noise(table: pd.DataFrame, noise_m: float, seed: int = 0) -> pd.DataFrame:
    """``table`` with white Gaussian noise of ``noise_m`` (m) on ``com_x``, ``com_y``, ``com_z``. The
    draws depend on ``seed`` alone, so that two levels differ by the scale of one noise."""
    out = table.copy()
    rng = np.random.default_rng([seed, 50])
    for col in ("com_x", "com_y", "com_z"):
        out[col] = out[col].to_numpy(dtype=float) + noise_m * rng.standard_normal(len(out))
    return out


def as_recording(trials: pd.DataFrame) -> pd.DataFrame:
    """The surviving trials of a trial table (:data:`vpush_lib.trials.rollouts.SCHEMA`: the policy's,
    the surrogate's) as a tabular recording (:data:`TABLE_COLUMNS`): positions only, so that the
    loaders make every derivative. A recording has no fall flag (the loaders read every trial as
    survived), so the fallen trials are left out here, as the decoder leaves them out of a trial table."""
    alive = trials.drop_duplicates("trial_id").set_index("trial_id")["survived"].astype(bool)
    return trials[trials["trial_id"].isin(alive.index[alive])][list(TABLE_COLUMNS)].reset_index(drop=True)


def read_recording(table: pd.DataFrame, cutoff_hz: float) -> pd.DataFrame:
    """A tabular recording (:data:`TABLE_COLUMNS`) written to a folder and read back by
    :func:`vpush_lib.human.loaders.load_recordings` at ``cutoff_hz`` (Hz; 0: raw differences): the
    trial table the decoder reads (trial ids renumbered from 0 in their order)."""
    from .loaders import load_recordings

    with tempfile.TemporaryDirectory(prefix="vpush-noise-") as folder:
        table.to_parquet(Path(folder) / "recordings.parquet")
        return load_recordings(folder, cutoff_hz=cutoff_hz)


def _continuous_height(df: pd.DataFrame, push_duration_s: float) -> pd.DataFrame:
    """The height of :func:`closed_loop_trials` between the push's onset and the start sample as a
    quintic ``z_f + dz0 (10 s^3 - 15 s^4 + 6 s^5)``, ``s`` the time's fraction of that span: at rest
    at both ends, where the generator jumps at the start sample."""
    out = df.copy()
    for _, g in out.groupby("trial_id"):
        t = g["t"].to_numpy()
        dt = float(np.median(np.diff(t)))
        t0 = float(g["push_time_s"].iloc[0])
        t1 = t0 + push_duration_s + dt  # the start sample, as vpush_lib.decoding.trial reads it
        k1 = int(np.argmin(np.abs(t - t1)))
        pre = g["com_z"].to_numpy()[t <= t0 + 1e-9][-1]
        s = np.clip((t - t0) / (t[k1] - t0), 0.0, 1.0)
        span = (t > t0 + 1e-9) & (t < t[k1] - 1e-9)
        z = g["com_z"].to_numpy().copy()
        z[span] = pre + (z[k1] - pre) * (10 * s[span] ** 3 - 15 * s[span] ** 4 + 6 * s[span] ** 5)
        out.loc[g.index, "com_z"] = z
    return out


def synthetic_recordings(n_trials: int, rate_hz: float, seed: int = 1, **kwargs) -> tuple[pd.DataFrame, pd.DataFrame]:
    """``(table, truth)``: :func:`closed_loop_trials` sampled at ``rate_hz`` without noise, as a tabular
    recording (:data:`TABLE_COLUMNS`; the height continuous over the push, :func:`_continuous_height`).
    ``kwargs`` go to the generator (e.g. ``v_max``)."""
    from ..decoding.validation.synthetic import closed_loop_trials

    dt = 1.0 / rate_hz
    df, truth = closed_loop_trials(n_trials, seed=seed, dt=dt, control_dt=min(0.02, dt), noise_m=0.0, **kwargs)
    df = _continuous_height(df, kwargs.get("push_duration_s", 0.1))
    return df[list(TABLE_COLUMNS)].reset_index(drop=True), truth


def synthetic_params(rate_hz: float) -> DecoderParams:
    """The decoder for :func:`synthetic_recordings` at ``rate_hz``: the generator's body, its control
    period 20 ms or the sample period where that is shorter."""
    return DecoderParams(control_dt=min(0.02, 1.0 / rate_hz))


def surrogate_recordings(n_trials: int, noise_m: float, seed: int = 0) -> pd.DataFrame:
    """The surrogate humans with marker noise ``noise_m`` (m) on x and z, as a tabular recording."""
    from .surrogate import HumanParams, surrogate_trials

    df, _ = surrogate_trials(n_trials, seed=seed, params=HumanParams(marker_noise_m=noise_m))
    return as_recording(df)


def _totals(table_ii: dict) -> dict:
    """``{"x": {"mean", "median", "n"}, "z": {...}}``: the cross-validated total of a Table II dict."""
    return {a: {"mean": table_ii[a]["total"]["cross_validated"]["mean"],
                "median": table_ii[a]["total"]["cross_validated"]["median"],
                "n": table_ii[a]["total"]["n"]} for a in AXES}


def decode_recordings(table: pd.DataFrame, cutoff_hz: float, params: DecoderParams | None = None, k: int = 5,
                      seed: int = 0) -> dict:
    """Decode a tabular recording through the loaders at ``cutoff_hz`` (Hz; 0: raw derivatives):
    ``{"x": {"mean", "median", "n"}, "z": {...}}`` of the cross-validated R^2 (Table II's total).
    ``params``: the decoder (default a person's, :func:`human_decoder_params`)."""
    from ..decoding.fit import decode_frame
    from .body import human_decoder_params

    df = read_recording(table, cutoff_hz)
    P = human_decoder_params(df) if params is None else params
    return _totals(decode_frame(df, k=k, seed=seed, params=P)["table"])


def policy_recordings(trials: pd.DataFrame, n_trials: int = 200, seed: int = 0) -> pd.DataFrame:
    """``n_trials`` of the surviving trials of the policy's trial table ``trials`` (all of them where
    fewer survived), drawn without replacement with ``seed`` and kept in their order, as a tabular
    recording without noise (:func:`as_recording`)."""
    rec = as_recording(trials)
    ids = np.sort(rec["trial_id"].unique())
    if n_trials < len(ids):
        ids = np.sort(np.random.default_rng([seed, 200]).choice(ids, size=n_trials, replace=False))
    return rec[rec["trial_id"].isin(ids)].reset_index(drop=True)


def policy_cells(trials: pd.DataFrame, params: DecoderParams, n_trials: int = 200, k: int = 5, seed: int = 0,
                 noise_levels_m=NOISE_LEVELS_M, cutoffs_hz=CUTOFFS_HZ, log=None, n_jobs: int = 1) -> dict:
    """The policy's part of the sweep: ``{"cells": [...], "recorded_derivatives": {...}, "n_trials",
    "trial_ids"}``. ``trials``: the policy's trial table (the simulator's, with its own derivative
    columns); :func:`policy_recordings` takes ``n_trials`` of its survivors, :func:`add_marker_noise`
    puts each level on their CoM (the same draws, scaled), and each cell is :func:`decode_recordings`
    with the robot's decoder ``params`` at each cut-off. ``recorded_derivatives``: the same trials
    decoded from the simulator's velocity and acceleration (no loader, no noise), Table II's reading.
    ``n_jobs``: local processes for the cells (:func:`decode_cells`; -1: all cores)."""
    from ..decoding.fit import decode_frame

    clean = policy_recordings(trials, n_trials, seed)
    ids = [int(i) for i in clean["trial_id"].unique()]
    first = clean.loc[clean["trial_id"] == ids[0], "t"].to_numpy()
    rate = round(1.0 / float(np.median(np.diff(first))), 3)
    truth = _totals(decode_frame(trials[trials["trial_id"].isin(ids)], k=k, seed=seed, params=params,
                                 n_jobs=n_jobs)["table"])
    if log:
        log(f"policy, recorded derivatives {truth}")
    cells, tasks = [], []
    for noise in noise_levels_m:
        table = add_marker_noise(clean, noise, seed)
        for cutoff in cutoffs_hz:
            cells.append(dict(rate_hz=rate, noise_m=noise, cutoff_hz=cutoff))
            tasks.append((table, cutoff, params))
    for cell, got in zip(cells, decode_cells(tasks, k, seed, n_jobs)):
        cell.update(got)
        if log:
            log(f"policy {cell}")
    return {"cells": cells, "recorded_derivatives": truth, "n_trials": len(ids), "trial_ids": ids}


def decode_cells(tasks: list[tuple], k: int = 5, seed: int = 0, n_jobs: int = 1) -> list[dict]:
    """:func:`decode_recordings` of each ``(table, cutoff_hz, params)`` task, in order: here
    (``n_jobs == 1``) or one task per local process at a time (joblib, loky; -1: all cores). Each
    cell is decoded alone, so the figures do not depend on ``n_jobs``."""
    if n_jobs == 1 or len(tasks) < 2:
        return [decode_recordings(table, cutoff, params, k, seed) for table, cutoff, params in tasks]
    from joblib import Parallel, delayed

    return list(Parallel(n_jobs=n_jobs, backend="loky")(delayed(decode_recordings)(table, cutoff, params, k, seed)
                                                       for table, cutoff, params in tasks))


def sweep(n_synthetic: int = 30, n_surrogate: int = 60, k: int = 5, seed: int = 0,
          noise_levels_m=NOISE_LEVELS_M, rates_hz=RATES_HZ, cutoffs_hz=CUTOFFS_HZ, log=None, n_jobs: int = 1) -> dict:
    """The study's cells of the first two sources: ``{"synthetic": [cell...], "surrogate": [cell...]}``,
    each cell the source's settings (``rate_hz``, ``noise_m``, ``cutoff_hz``) and
    :func:`decode_recordings`'s figures. The synthetic trials of one rate are the same at every noise
    level, and so are the noise draws (scaled); so are the surrogate's trials. The policy's cells:
    :func:`policy_cells`. ``n_jobs``: local processes for the cells (:func:`decode_cells`)."""
    out: dict[str, list] = {"synthetic": [], "surrogate": []}
    cells, tasks = [], []
    for rate in rates_hz:
        clean, _ = synthetic_recordings(n_synthetic, rate, seed=seed + 1)
        for noise in noise_levels_m:
            table = add_marker_noise(clean, noise, seed)
            for cutoff in cutoffs_hz:
                cells.append(("synthetic", dict(rate_hz=rate, noise_m=noise, cutoff_hz=cutoff)))
                tasks.append((table, cutoff, synthetic_params(rate)))
    for noise in noise_levels_m:
        table = surrogate_recordings(n_surrogate, noise, seed)
        for cutoff in cutoffs_hz:
            cells.append(("surrogate", dict(rate_hz=25.0, noise_m=noise, cutoff_hz=cutoff)))
            tasks.append((table, cutoff, None))
    for (source, cell), got in zip(cells, decode_cells(tasks, k, seed, n_jobs)):
        cell.update(got)
        out[source].append(cell)
        if log:
            log(f"{source} {cell}")
    return out


def write_sweep(path: str | os.PathLike, log=None, policy: dict | None = None, **kwargs) -> Path:
    """:func:`sweep` (``kwargs``) written atomically to ``path`` (JSON) with its provenance; ``policy``:
    :func:`policy_cells`'s result with ``"source"`` (the trial file) and ``"decoder"`` (its params as
    a dict) added, or ``None`` (the file says it was not run)."""
    import inspect

    from ..provenance import provenance, write_json

    settings = {**{k: v.default for k, v in inspect.signature(sweep).parameters.items() if k not in ("log", "n_jobs")},
                **{k: v for k, v in kwargs.items() if k != "n_jobs"}}  # how many processes ran it is not a setting
    cells = sweep(log=log, **kwargs)  # kwargs may carry n_jobs
    if policy is not None:
        settings["n_policy"] = policy["n_trials"]
    return write_json(path, provenance(
        settings, seed=settings["seed"], code="vpush_lib.human.noise_robustness.sweep",
        synthetic_source="closed_loop_trials (decoding.synthetic), the height continuous over the push; "
                         "decoded with DecoderParams(control_dt=min(0.02, 1/rate_hz))",
        surrogate_source="surrogate_trials (human.surrogate), HumanParams(marker_noise_m=noise_m); "
                         "decoded with human_decoder_params",
        scored_against="the recorded (noisy, unfiltered) positions; the filter gives only the start state's "
                       "velocity and acceleration",
        policy=policy if policy is not None else "not run (policy_cells: the results step noise_robustness runs it)",
        **cells))


def _main(argv=None) -> int:
    import argparse

    ap = argparse.ArgumentParser(prog="python -m vpush_lib.human.noise_robustness", description=__doc__.splitlines()[0])
    ap.add_argument("out", type=Path, help="JSON file to write (e.g. data/results/noise_robustness.json)")
    ap.add_argument("--n-synthetic", type=int, default=30, help="synthetic trials per rate")
    ap.add_argument("--n-surrogate", type=int, default=60, help="surrogate trials per noise level")
    ap.add_argument("--k", type=int, default=5, help="folds of the cross-validation")
    ap.add_argument("--seed", type=int, default=0)
    a = ap.parse_args(argv)
    print(write_sweep(a.out, log=lambda line: print(line, flush=True), n_synthetic=a.n_synthetic,
                      n_surrogate=a.n_surrogate, k=a.k, seed=a.seed))
    return 0


if __name__ == "__main__":
    sys.exit(_main())
