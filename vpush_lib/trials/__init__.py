"""Push trials as data (paper Sec. III-A): recording a policy's trials into the Parquet schema
(:mod:`.rollouts`, joblib/Dask) and labelling each trial's recovery strategy (:mod:`.strategies`).
Floor 4. The synthetic trials are in :mod:`vpush_lib.decoding.validation.synthetic`: they are planned by the
MJMPC, so they sit on the decoding floor.
"""

from .._lazy import attach

#: Each public name and the module that defines it (imported on first use).
_NAMES = {
    "TRIAL_COLUMNS": ".rollouts", "STEP_COLUMNS": ".rollouts", "SCHEMA": ".rollouts",
    "CollectConfig": ".rollouts", "trial_pushes": ".rollouts", "run_trial": ".rollouts",
    "step_row": ".rollouts", "run_chunk": ".rollouts", "trial_frame": ".rollouts", "cache_key": ".rollouts",
    "collect": ".rollouts", "joblib_frames": ".rollouts", "write_parquet": ".rollouts",
    "read_trials": ".rollouts", "read_provenance": ".rollouts", "key_parts": ".rollouts",
    "TrialTableError": ".store", "check_table": ".store", "reusable": ".store", "why_collect": ".store",
    "prune": ".store", "FRESH_ENV": ".store",
    "STRATEGIES": ".strategies", "PRECEDENCE": ".strategies", "COLORS": ".strategies",
    "Thresholds": ".strategies", "calibrate": ".strategies", "label_steps": ".strategies",
    "label_trials": ".strategies",
}
__all__ = sorted(_NAMES)
__getattr__, __dir__ = attach(__name__, _NAMES)
