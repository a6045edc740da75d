"""Learning and judging the black-box policy (paper Sec. II-B/C): TRPO training with its curriculum
and resume (:mod:`.trpo`; its configuration :mod:`.train_config`), the presets as objects (:mod:`.presets`), the policy interface and loaders (:mod:`.policies`), push-recovery
evaluation (:mod:`.evaluate`) and the registry of training runs (:mod:`.registry`). Floor 3.
"""

from .._lazy import attach

#: Each public name and the module that defines it (imported on first use).
_NAMES = {
    "Policy": ".policies", "PDHold": ".policies", "CallablePolicy": ".policies", "SB3Policy": ".policies",
    "load": ".policies", "eval_env_kwargs": ".policies",
    "run_episode": ".evaluate", "survives": ".evaluate", "survival_curve": ".evaluate",
    "max_impulse": ".evaluate", "scan_max": ".evaluate", "NOISE_LEVELS": ".evaluate",
    "filtered_noise_gain": ".evaluate", "obs_noise_sweep": ".evaluate", "absorbed_up_to": ".evaluate",
    "obs_noise_comparison": ".evaluate", "noise_diagnosis": ".evaluate",
    "evaluate_policy_folder": ".evaluate", "add_obs_noise": ".evaluate",
    "MODEL_FILE": ".trpo", "NORM_FILE": ".trpo", "STATE_FILE": ".trpo", "LOG_FILE": ".trpo",
    "PROV_FILE": ".trpo", "RESUME_FILE": ".trpo", "RUN_FILE": ".trpo", "TrainConfig": ".train_config",
    "env_config_for_training": ".train_config", "preset_config": ".train_config", "lab_train_config": ".train_config",
    "Preset": ".presets", "PRESETS": ".presets", "get_preset": ".presets", "env_seed": ".trpo", "make_vec_env": ".trpo",
    "save_resume_state": ".trpo", "load_resume_state": ".trpo", "save_checkpoint": ".trpo",
    "RESUME_FIXED": ".trpo", "check_resume_config": ".trpo", "load_for_resume": ".trpo",
    "joint_log_std": ".trpo", "init_from_policy": ".trpo", "write_run_record": ".trpo", "train": ".trpo",
    "load_policy": ".trpo",
    "REQUIRED": ".registry", "COLUMNS": ".registry", "read_run": ".registry", "load_runs": ".registry",
}
__all__ = sorted(_NAMES)
__getattr__, __dir__ = attach(__name__, _NAMES)
