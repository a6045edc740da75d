"""Human push recovery (paper Sec. IV): C3D and tabular loaders of recorded human trials
(:mod:`.loaders`), the zero-lag low-pass they differentiate through (:mod:`.filtering`), the
labelled human surrogate (:mod:`.surrogate`), the body the decoder runs with on them
(:mod:`.body`) and what marker noise costs the decoding (:mod:`.noise_robustness`). Floor 6,
beside :mod:`vpush_lib.control`; it imports :mod:`vpush_lib.trials` and :mod:`vpush_lib.decoding`.
"""

from .._lazy import attach

#: Each public name and the module that defines it (imported on first use).
_NAMES = {
    "SEGMENTS": ".loaders", "MARKERS": ".loaders", "REQUIRED_COLUMNS": ".loaders",
    "FORCE_CHANNEL": ".loaders", "RecordingError": ".loaders", "segment_com": ".loaders",
    "read_table": ".loaders", "read_c3d": ".loaders", "impulse_from_force": ".loaders",
    "load_recordings": ".loaders", "write_c3d": ".loaders",
    "DEFAULT_CUTOFF_HZ": ".filtering", "MIN_CUTOFF_HZ": ".filtering", "check_cutoff": ".filtering",
    "lowpass": ".filtering", "derivatives": ".filtering",
    "SURROGATE_LABEL": ".surrogate", "HumanParams": ".surrogate",
    "simulate_trial": ".surrogate", "surrogate_trials": ".surrogate",
    "HUMAN_MASS_KG": ".body", "HUMAN_COM_HEIGHT_M": ".body", "human_decoder_params": ".body",
}
__all__ = sorted(_NAMES)
__getattr__, __dir__ = attach(__name__, _NAMES)
