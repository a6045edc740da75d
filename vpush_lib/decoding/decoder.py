"""The study's decoder, one import: the decoded controller of Sec. III-B fitted to recorded trials
with ``t_f`` its only open parameter, cross-validated, and written out.

The pieces, one concept each (data flows down the list):

* :mod:`.params`: :class:`DecoderParams`, the fixed settings;
* :mod:`.interface`: :class:`Decoder`, the one interface (fit a trial's open parameter, plan a
  trial, the law's feature); :mod:`.mjmpc_decoder`: the paper's MJMPC behind it (:class:`MJMPC`,
  :class:`MJMPCArrivalTime`, :class:`OracleXf`); :mod:`.registry`: the decoders by name, the
  rivals of :mod:`.rivals` among them;
* :mod:`.trial`: :class:`TrialStart` / :class:`Trial` from a trial table, the push window, the
  start displacement (the ``t_f`` law's abscissa) and the noise floor;
* :mod:`.model`: the closed-loop MJMPC (eq. (5)) with the step optimiser's ``x_f``, run on a trial;
* :mod:`.fit`: in-sample ``t_f``, k-fold cross-validation against the one-``t_f`` null, Table II;
* :mod:`.outputs`: the result files (Table II, Fig. 9's laws, feasibility, Fig. 10);
* :mod:`.diagnostics`: where a decoding loses R^2;
* the validation ladder is :mod:`vpush_lib.decoding.validation` (rungs (a), (b) and the discrimination rung).

This module re-exports their public names, so ``from vpush_lib.decoding import decoder`` reaches
them all.
"""

from __future__ import annotations

from .diagnostics import link_split, loss_split, slip_split, sole_travel, touchdown_split
from .fit import (
    OTHER_SET_LAW,
    check_held_out,
    cross_validate,
    decode_frame,
    decode_other_set,
    fit_t_f,
    per_trial_fits,
    sst_by_trial,
    table_ii,
)
from .interface import Decoder
from .mjmpc_decoder import MJMPC, MJMPCArrivalTime, OracleXf
from .model import (
    QP_DT,
    plan,
    plan_many,
    plan_x,
    plan_x_many,
    plan_z,
    push_step,
    recorded_rest,
    remaining_steps,
    saturated_step,
)
from .outputs import (
    PAPER_TABLE_II,
    RESULT_FILES,
    feasibility,
    fig10_curves,
    median_trial,
    paths_and_wrenches,
    rivals_block,
    tf_models,
    write_decoding,
    write_results,
)
from .params import READINGS, X_F_SOURCES, X_STARTS, DecoderParams
from .scores import AXES, WINDOW_S, pooled_r2, r2, r2_readings, readings
from .tf_law import TfModel, fit_tf_model
from .trial import (
    Trial,
    TrialStart,
    decision_margin,
    noise_floor,
    push_window,
    sample_ratio,
    start_displacement,
    trials_from_frame,
)

__all__ = ["DecoderParams", "X_STARTS", "X_F_SOURCES", "READINGS", "AXES", "WINDOW_S", "r2",
           "readings", "r2_readings", "pooled_r2", "Decoder", "MJMPC", "MJMPCArrivalTime", "OracleXf",
           "check_held_out", "sst_by_trial", "TfModel",
           "fit_tf_model", "TrialStart", "Trial", "trials_from_frame", "start_displacement", "sample_ratio",
           "push_window", "decision_margin", "noise_floor", "push_step", "QP_DT", "saturated_step", "remaining_steps", "plan_x_many",
           "plan_x", "plan_z", "plan", "plan_many", "recorded_rest", "fit_t_f", "per_trial_fits", "cross_validate",
           "OTHER_SET_LAW", "table_ii", "decode_frame", "decode_other_set", "write_decoding", "paths_and_wrenches",
           "feasibility", "fig10_curves", "median_trial", "tf_models", "PAPER_TABLE_II", "RESULT_FILES", "write_results", "rivals_block",
           "loss_split", "touchdown_split", "sole_travel", "slip_split", "link_split"]
