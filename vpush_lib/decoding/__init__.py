"""Decoding the policy into a Minimum-Jerk MPC (paper Sec. III-A/B). Floor 5.

The MJMPC of eq. (5) (:mod:`.mjmpc`; run as MPC, :mod:`.mpc_loop`) and the step optimiser (:mod:`.step_optimizer`); the study's
decoder (:mod:`.decoder`, one import over :mod:`.params`, :mod:`.interface` (the one decoder
interface; the MJMPC behind it, :mod:`.mjmpc_decoder`; its rivals, :mod:`.rivals`, by name in
:mod:`.registry`), :mod:`.trial`, :mod:`.model`, :mod:`.fit`, :mod:`.outputs`, :mod:`.diagnostics`)
with what every decoding shares (:mod:`.scores`, Fig. 9's law :mod:`.tf_law`); t-SNE of Fig. 7
(:mod:`.tsne`); gait summaries (:mod:`.gait`); the support polygon of a double stance
(:mod:`.support`, compiled) and the inverted-pendulum feasibility of Fig. 10 (:mod:`.feasibility`,
Sec. III-C: here, not in :mod:`vpush_lib.control`, because the decoder's validation checks every
decoded reference with it).

The validation ladder, trials whose answer is known, built by code the decoder does not share, is
the subpackage :mod:`.validation` (synthetic closed-loop trials, reference trials, the rivals'
trials, the discrimination rung, the ladder's file). The studies and documented negatives built on
the decoder are in :mod:`vpush_lib.experiments`, a floor above.
"""

from .._lazy import attach

#: Each public name and the module that defines it (imported on first use).
_NAMES = {
    "INF": ".mjmpc", "MJMPCInfeasible": ".mjmpc", "Bounds": ".mjmpc", "UNBOUNDED": ".mjmpc",
    "dynamics": ".mjmpc", "condensed": ".mjmpc", "receding_feedback": ".mjmpc", "horizon_steps": ".mjmpc",
    "Solution": ".mjmpc", "solve": ".mjmpc", "CvxpyMJMPC": ".mjmpc", "quintic": ".mjmpc",
    "closed_loop": ".mpc_loop", "trajectory": ".mjmpc", "receding_trajectory": ".mpc_loop",
    "StepParams": ".step_optimizer", "StepPlan": ".step_optimizer",
    "dcm": ".step_optimizer", "inside_support": ".step_optimizer", "plan_step": ".step_optimizer",
    "AXES": ".scores", "WINDOW_S": ".scores", "MIN_DISPLACEMENT_M": ".scores", "r2": ".scores",
    "readings": ".scores", "r2_readings": ".scores", "pooled_r2": ".scores",
    "Decoder": ".interface", "MJMPC": ".mjmpc_decoder", "MJMPCArrivalTime": ".mjmpc_decoder",
    "OracleXf": ".mjmpc_decoder", "MODELS": ".registry", "check_models": ".registry", "decoders": ".registry",
    "rivals_block": ".outputs",
    "TfModel": ".tf_law", "fit_tf_model": ".tf_law", "fit_tf_model_or_none": ".tf_law",
    "Embedding": ".tsne", "neighbour_purity": ".tsne", "activation_columns": ".tsne", "embed": ".tsne",
    "TOUCHDOWN_BINS": ".gait", "contact_events": ".gait", "r2_by_touchdowns": ".gait",
    "action_high_frequency_share": ".gait", "high_frequency_share": ".gait", "view": ".gait",
    "survival": ".gait", "summarize": ".gait", "cop_at_bound": ".gait",
    "F_MAX": ".feasibility", "TAU_MAX": ".feasibility",
    "Wrench": ".feasibility", "required_wrench": ".feasibility",
    "X_STARTS": ".params", "X_F_SOURCES": ".params", "DecoderParams": ".params",
    "TrialStart": ".trial", "Trial": ".trial", "trials_from_frame": ".trial", "start_displacement": ".trial",
    "noise_floor": ".trial", "FLOOR_MARGIN": ".trial", "FLOOR_QUANTILE": ".trial", "push_window": ".trial",
    "plan_x": ".model", "plan_x_many": ".model", "plan_z": ".model", "plan": ".model", "plan_many": ".model",
    "decode_frame": ".fit", "decode_other_set": ".fit",
    "write_decoding": ".outputs", "tf_models": ".outputs", "RESULT_FILES": ".outputs", "fig10_curves": ".outputs",
    "write_results": ".outputs", "loss_split": ".diagnostics", "touchdown_split": ".diagnostics",
    "in_support": ".support", "project_support": ".support", "saturated_step": ".support",
}
__all__ = sorted(_NAMES)
__getattr__, __dir__ = attach(__name__, _NAMES)
