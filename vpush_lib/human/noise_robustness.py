"""How much white marker noise costs the recordings path, with and without the low-pass (:mod:`.filtering`).

Every decoding here goes through the loaders (:func:`vpush_lib.human.loaders.load_recordings`):
the CoM positions, with white Gaussian noise of ``noise_m`` (m, standard deviation, each axis),
are written as a tabular recording and read back, so that the velocity and acceleration the
decoder starts from are differences of noisy positions, filtered at ``cutoff_hz`` or not
(0), while each plan is scored against the noisy positions as recorded.

Two sources:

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

Each cell reports the cross-validated R^2 (k-fold over trials, Table II's ``total``), mean and
median, on X and Z. The shipped policy's trials with noise (the issue's third source) need a trial
table of the policy, which the repository does not hold: :func:`policy_cells` says how to add them.

Run as ``python -m vpush_lib.human.noise_robustness OUT.json`` (``--help`` for the sizes).
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

import numpy as np
import pandas as pd

from ..decoding.params import DecoderParams
from ..decoding.scores import AXES
from .filtering import DEFAULT_CUTOFF_HZ

__all__ = ["NOISE_LEVELS_M", "RATES_HZ", "CUTOFFS_HZ", "TABLE_COLUMNS", "add_marker_noise", "synthetic_recordings",
           "surrogate_recordings", "synthetic_params", "decode_recordings", "sweep", "policy_cells", "write_sweep"]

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
    return df[list(TABLE_COLUMNS)].reset_index(drop=True)


def decode_recordings(table: pd.DataFrame, cutoff_hz: float, params: DecoderParams | None = None, k: int = 5,
                      seed: int = 0) -> dict:
    """Decode a tabular recording through the loaders at ``cutoff_hz`` (Hz; 0: raw derivatives):
    ``{"x": {"mean", "median", "n"}, "z": {...}}`` of the cross-validated R^2 (Table II's total).
    ``params``: the decoder (default a person's, :func:`human_decoder_params`)."""
    from ..decoding.fit import decode_frame
    from .body import human_decoder_params
    from .loaders import load_recordings

    with tempfile.TemporaryDirectory(prefix="vpush-noise-") as folder:
        table.to_parquet(Path(folder) / "recordings.parquet")
        df = load_recordings(folder, cutoff_hz=cutoff_hz)
    P = human_decoder_params(df) if params is None else params
    table_ii = decode_frame(df, k=k, seed=seed, params=P)["table"]
    return {a: {"mean": table_ii[a]["total"]["cross_validated"]["mean"],
                "median": table_ii[a]["total"]["cross_validated"]["median"],
                "n": table_ii[a]["total"]["n"]} for a in AXES}


def policy_cells(*_args, **_kwargs):
    """TODO (issue 50, third source): 200 of the shipped policy's trials with the same noise on their
    CoM, decoded through the recordings path. No trial table of the policy is committed (``data/``
    holds its model, not its rollouts), and collecting 200 trials takes the simulator: collect them
    (``vpush collect data/policy``), write their CoM with :func:`add_marker_noise` as a recording
    and decode it with :func:`decode_recordings` and ``DecoderParams(z_nominal_m=...)``."""
    raise NotImplementedError("the policy's trials with marker noise: no committed trial table (see the docstring)")


def sweep(n_synthetic: int = 30, n_surrogate: int = 60, k: int = 5, seed: int = 0,
          noise_levels_m=NOISE_LEVELS_M, rates_hz=RATES_HZ, cutoffs_hz=CUTOFFS_HZ, log=None) -> dict:
    """The study's cells: ``{"synthetic": [cell...], "surrogate": [cell...]}``, each cell the source's
    settings (``rate_hz``, ``noise_m``, ``cutoff_hz``) and :func:`decode_recordings`'s figures. The
    synthetic trials of one rate are the same at every noise level, and so are the noise draws
    (scaled); so are the surrogate's trials."""
    out: dict[str, list] = {"synthetic": [], "surrogate": []}
    for rate in rates_hz:
        clean, _ = synthetic_recordings(n_synthetic, rate, seed=seed + 1)
        for noise in noise_levels_m:
            table = add_marker_noise(clean, noise, seed)
            for cutoff in cutoffs_hz:
                cell = dict(rate_hz=rate, noise_m=noise, cutoff_hz=cutoff,
                            **decode_recordings(table, cutoff, synthetic_params(rate), k, seed))
                out["synthetic"].append(cell)
                if log:
                    log(f"synthetic {cell}")
    for noise in noise_levels_m:
        table = surrogate_recordings(n_surrogate, noise, seed)
        for cutoff in cutoffs_hz:
            cell = dict(rate_hz=25.0, noise_m=noise, cutoff_hz=cutoff, **decode_recordings(table, cutoff, None, k, seed))
            out["surrogate"].append(cell)
            if log:
                log(f"surrogate {cell}")
    return out


def write_sweep(path: str | os.PathLike, log=None, **kwargs) -> Path:
    """:func:`sweep` (``kwargs``) written atomically to ``path`` (JSON) with its provenance."""
    import inspect

    from ..provenance import provenance, write_json

    settings = {**{k: v.default for k, v in inspect.signature(sweep).parameters.items() if k != "log"}, **kwargs}
    cells = sweep(log=log, **kwargs)
    return write_json(path, provenance(
        settings, seed=settings["seed"], code="vpush_lib.human.noise_robustness.sweep",
        synthetic_source="closed_loop_trials (decoding.synthetic), the height continuous over the push; "
                         "decoded with DecoderParams(control_dt=min(0.02, 1/rate_hz))",
        surrogate_source="surrogate_trials (human.surrogate), HumanParams(marker_noise_m=noise_m); "
                         "decoded with human_decoder_params",
        scored_against="the recorded (noisy, unfiltered) positions; the filter gives only the start state's "
                       "velocity and acceleration",
        policy="not run: no committed trial table of the policy (policy_cells)", **cells))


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
    raise SystemExit(_main())
