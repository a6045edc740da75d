"""The result files of chapter IV (human data): Table III and the noise-robustness sweep.

Both read human-like trials through the recordings path (:func:`vpush_lib.human.loaders.load_recordings`):
positions only, differentiated after the zero-lag low-pass of :mod:`vpush_lib.human.filtering`
(Winter's :data:`~vpush_lib.human.filtering.DEFAULT_CUTOFF_HZ`), and scored against the positions
as recorded. Table III keeps the unfiltered reading (raw differences) beside the filtered one, so
that chapter IV can say how much of the surrogate's shortfall against the paper the noise explains.

The steps ``table_iii`` and ``noise_robustness`` of :data:`vpush_lib.report.results.STEPS` call
:func:`table_iii` and :func:`write_noise_robustness`; this module imports nothing of
:mod:`vpush_lib.report.results` (which imports it), so its settings arrive as an argument.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

from ..human.filtering import DEFAULT_CUTOFF_HZ
from ..paths import relative, resolve
from ..trials.strategies import STRATEGIES

__all__ = ["PAPER_TABLE_III", "TABLE_III_CUTOFFS_HZ", "human_trials", "table_iii_frame", "shortfall", "table_iii",
           "write_noise_robustness"]

#: Table III of the paper (60 real human trials), mean R^2.
PAPER_TABLE_III = {"X": {"ankle": 0.76, "hip": 0.84, "toe": 0.95, "step": 0.89, "total": 0.86},
                   "Z": {"ankle": 0.95, "hip": 0.92, "toe": 0.86, "step": 0.59, "total": 0.83}}
#: Table III's readings: filtered at Winter's cut-off (the table), and raw differences (beside it).
TABLE_III_CUTOFFS_HZ = (DEFAULT_CUTOFF_HZ, 0.0)
_COLUMNS = (*STRATEGIES, "total")


def human_trials(human_data: str = "", n_trials: int = 60, seed: int = 0, cutoff_hz: float = DEFAULT_CUTOFF_HZ):
    """``(trials, label)``: the recordings of the folder ``human_data``, or the surrogate's surviving
    trials written as a recording and read back (:func:`vpush_lib.human.noise_robustness.read_recording`,
    ``status`` kept ``"surrogate"``); either way their derivatives are those of the positions
    low-passed at ``cutoff_hz`` (Hz; 0: raw differences)."""
    from ..human import loaders as human
    from ..human.noise_robustness import as_recording, read_recording
    from ..human.surrogate import SURROGATE_LABEL, surrogate_trials

    if human_data:
        return human.load_recordings(resolve(human_data), cutoff_hz=cutoff_hz), f"recordings from {resolve(human_data)}"
    df, _ = surrogate_trials(n_trials, seed=seed)
    return read_recording(as_recording(df), cutoff_hz).assign(status="surrogate"), SURROGATE_LABEL


def table_iii_frame(table: dict, column: str = "cross_validated"):
    """Table III's mean R^2 (axes by strategy) from a decoder's Table II dict (``table_iii.json``'s
    ``paper_model``, or ``res["table"]`` of :func:`vpush_lib.decoding.fit.decode_frame`), ``column``
    one of its R^2 columns (``cross_validated``, ``null_constant_t_f``, ``in_sample``, ...)."""
    import pandas as pd

    return pd.DataFrame({ax.upper(): {st: table[ax][st][column]["mean"] if column in table[ax][st] else None
                                      for st in _COLUMNS} for ax in ("x", "z")}).T


def shortfall(filtered: dict, unfiltered: dict, paper: dict = PAPER_TABLE_III) -> dict:
    """Per axis (``"X"``, ``"Z"``), the cross-validated total mean R^2 of the two readings
    (``ours`` of each: :func:`table_iii_frame` as a dict, strategy -> axis -> R^2) beside the paper's,
    each reading's shortfall (paper minus it) and ``closed``: the share of the unfiltered reading's
    shortfall that the filter closes, ``(filtered - unfiltered) / (paper - unfiltered)`` (``None``
    where the unfiltered reading is not short of the paper)."""
    out = {}
    for ax in ("X", "Z"):
        p, f, u = paper[ax]["total"], filtered["total"][ax], unfiltered["total"][ax]
        out[ax] = {"paper": p, "filtered": f, "unfiltered": u, "shortfall_filtered": p - f,
                   "shortfall_unfiltered": p - u, "closed": (f - u) / (p - u) if p > u else None}
    return out


def table_iii(s) -> Path:
    """``table_iii.json``: Table III on the human surrogate, read through the recordings path low-passed
    at :data:`~vpush_lib.human.filtering.DEFAULT_CUTOFF_HZ` and decoded by the study's decoder with a
    person's body (:func:`vpush_lib.human.body.human_decoder_params`): ``paper_model`` (``x_f`` from
    the step optimiser, cross-validated, beside the one-``t_f`` null) and ``oracle_x_f`` (``x_f`` the
    trial's recorded rest: held out in ``t_f`` only), ``ours`` the former's means; ``unfiltered`` the
    same from raw differences (cut-off 0); ``shortfall`` (:func:`shortfall`); the paper's beside.
    ``s``: a :class:`vpush_lib.report.results.Settings` (``human_trials``, ``human_k``, ``seed``)."""
    import pandas as pd

    from ..decoding import decoder
    from ..human import filtering
    from ..human.body import human_decoder_params
    from ..provenance import provenance, write_json

    readings, decoders = {}, {}
    for cutoff in TABLE_III_CUTOFFS_HZ:
        df, label = human_trials("", s.human_trials, s.seed, cutoff_hz=cutoff)
        variants = {"paper_model": human_decoder_params(df),
                    "oracle_x_f": human_decoder_params(df, x_f_source="oracle")}
        tables = {n: decoder.decode_frame(df, k=s.human_k, seed=s.seed, params=P)["table"] for n, P in variants.items()}
        readings[cutoff] = {"cutoff_hz": cutoff, "ours": table_iii_frame(tables["paper_model"]).to_dict(), **tables}
        decoders = {n: dataclasses.asdict(P) for n, P in variants.items()}
    filtered, raw = (readings[c] for c in TABLE_III_CUTOFFS_HZ)
    return write_json(s.results / "table_iii.json", provenance(
        {"k": s.human_k, "n_trials": s.human_trials, "cutoff_hz": DEFAULT_CUTOFF_HZ, "decoders": decoders},
        seed=s.seed, label=label,
        recordings_path=f"the surrogate's surviving trials written as a recording (positions only) and read by "
                        f"human.loaders.load_recordings: derivatives of the positions low-passed forwards and "
                        f"backwards (Butterworth, order {filtering.ORDER} each way; Winter 2009), scored against "
                        "the positions as recorded; 'unfiltered': cutoff_hz 0, raw differences",
        **filtered, unfiltered=raw, shortfall=shortfall(filtered["ours"], raw["ours"]),
        paper=pd.DataFrame(PAPER_TABLE_III).T.to_dict()))


def write_noise_robustness(s, trial_path: Path) -> Path:
    """``noise_robustness.json``: the sweep of :mod:`vpush_lib.human.noise_robustness` with the settings
    ``s`` (``noise_synthetic_trials``, ``noise_surrogate_trials``, ``noise_k``, ``seed``) and the
    policy's cells on ``s.noise_policy_trials`` of the trials in ``trial_path`` (the trial table of
    Table II), decoded with Table II's decoder (its ``z_f``: :func:`~.policy_basis.height_target`; the
    sweep sets its own floor)."""
    from ..human import noise_robustness as nr
    from ..trials.rollouts import read_trials
    from .policy_basis import height_target

    params = height_target(s).params()
    policy = nr.policy_cells(read_trials(trial_path), params, n_trials=s.noise_policy_trials, k=s.noise_k,
                             seed=s.seed, n_jobs=-1)  # the cells on every core
    policy = {"source": relative(trial_path), "decoder": dataclasses.asdict(params), **policy}
    return nr.write_sweep(s.results / "noise_robustness.json", policy=policy, n_synthetic=s.noise_synthetic_trials,
                          n_surrogate=s.noise_surrogate_trials, k=s.noise_k, seed=s.seed, n_jobs=-1)
