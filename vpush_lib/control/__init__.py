"""The engineered controller (paper Sec. III-C): the whole-body QP of eqs. (6)-(7) (:mod:`.wbc`),
the controller chaining step optimiser, MJMPC and QP (:mod:`.controller`), its push trials and
the recording of reference states (:mod:`.controller_trials`) and capturability bounds
(:mod:`.capturability`). Floor 6.
"""

from .._lazy import attach

#: Each public name and the module that defines it (imported on first use).
_NAMES = {
    "FEET": ".wbc", "WBCInfeasible": ".wbc", "WBCParams": ".wbc", "State": ".wbc", "Reference": ".wbc",
    "WholeBodyController": ".wbc",
    "ControllerParams": ".controller", "EngineeredController": ".controller", "max_impulse": ".controller",
    "evaluate_controller": ".controller",
    "run_controller_trial": ".controller_trials", "run_controller_chunk": ".controller_trials",
    "collect_controller": ".controller_trials", "decoder_params": ".controller_trials",
    "reference_trial": ".controller_trials", "loss_sources": ".controller_trials", "RecordConfig": ".controller_trials",
    "record_reference_states": ".controller_trials",
    "DIRECTIONS": ".capturability", "CaptureModel": ".capturability",
    "max_impulse_ns": ".capturability", "bounds_table": ".capturability", "from_env": ".capturability",
}
__all__ = sorted(_NAMES)
__getattr__, __dir__ = attach(__name__, _NAMES)
