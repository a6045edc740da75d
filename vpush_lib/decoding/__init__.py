"""Decoding the policy into a Minimum-Jerk MPC (paper Sec. III-A/B): the MJMPC of eq. (5)
(:mod:`.mjmpc`), the step optimiser (:mod:`.step_optimizer`), the paper's t_f fit, Fig. 9 and
Table II (:mod:`.fitting`), t-SNE of Fig. 7 (:mod:`.tsne`), gait summaries (:mod:`.gait`), the
study's decoder with its validation (:mod:`.decoder`), synthetic closed-loop trials
(:mod:`.synthetic`), the support polygon of a double stance (:mod:`.support`, compiled) and the inverted-pendulum feasibility of Fig. 10 (:mod:`.feasibility`,
Sec. III-C: it sits here, not in :mod:`vpush_lib.control`, because the decoder's validation
checks every decoded reference with it). Floor 5. The names ``fit_t_f``, ``per_trial_fits``,
``cross_validate``, ``table_ii`` and ``PAPER_TABLE_II`` exist in both :mod:`.fitting` (the
paper's fit) and :mod:`.decoder` (the study's): the package exports neither, import the module.
"""

from .._lazy import attach

#: Each public name and the module that defines it (imported on first use).
_NAMES = {
    "INF": ".mjmpc", "MJMPCInfeasible": ".mjmpc", "Bounds": ".mjmpc", "UNBOUNDED": ".mjmpc",
    "dynamics": ".mjmpc", "condensed": ".mjmpc", "receding_feedback": ".mjmpc", "horizon_steps": ".mjmpc",
    "Solution": ".mjmpc", "solve": ".mjmpc", "CvxpyMJMPC": ".mjmpc", "quintic": ".mjmpc",
    "closed_loop": ".mjmpc", "trajectory": ".mjmpc", "receding_trajectory": ".mjmpc",
    "GRAVITY": ".step_optimizer", "StepParams": ".step_optimizer", "StepPlan": ".step_optimizer",
    "dcm": ".step_optimizer", "inside_support": ".step_optimizer", "plan_step": ".step_optimizer",
    "AXES": ".fitting", "WINDOW_S": ".fitting", "MIN_DISPLACEMENT_M": ".fitting", "Segment": ".fitting",
    "initial_acceleration": ".fitting", "segments": ".fitting", "noise_floor": ".fitting", "used": ".fitting",
    "ACCEL_MODES": ".fitting", "HORIZONS": ".fitting", "check_horizon": ".fitting", "start_state": ".fitting",
    "fitted_trajectory": ".fitting", "simulate": ".fitting", "r2": ".fitting", "TfModel": ".fitting",
    "fit_tf_model": ".fitting", "fit_tf_model_or_none": ".fitting", "fit_dataset": ".fitting",
    "cached_fit": ".fitting",
    "Embedding": ".tsne", "neighbour_purity": ".tsne", "activation_columns": ".tsne", "embed": ".tsne",
    "TOUCHDOWN_BINS": ".gait", "contact_events": ".gait", "r2_by_touchdowns": ".gait",
    "action_high_frequency_share": ".gait", "high_frequency_share": ".gait", "view": ".gait",
    "survival": ".gait", "summarize": ".gait", "cop_at_bound": ".gait",
    "F_MAX": ".feasibility", "TAU_MAX": ".feasibility", "VALKYRIE_MASS": ".feasibility",
    "Wrench": ".feasibility", "required_wrench": ".feasibility",
    "X_STARTS": ".decoder", "X_F_SOURCES": ".decoder", "DecoderParams": ".decoder", "TrialStart": ".decoder",
    "Trial": ".decoder", "trials_from_frame": ".decoder", "start_displacement": ".decoder",
    "plan_x": ".decoder", "plan_x_many": ".decoder", "plan_z": ".decoder", "plan": ".decoder", "plan_many": ".decoder",
    "decode_frame": ".decoder", "write_decoding": ".decoder", "tf_models": ".decoder",
    "RESULT_FILES": ".decoder", "fig10_curves": ".decoder", "loss_split": ".decoder", "touchdown_split": ".decoder", "write_results": ".decoder", "write_validation": ".decoder",
    "synthetic_trials": ".synthetic", "closed_loop_trials": ".synthetic",
    "in_support": ".support", "project_support": ".support", "saturated_step": ".support",
}
__all__ = sorted(_NAMES)
__getattr__, __dir__ = attach(__name__, _NAMES)
