"""The gym environment of the study (paper Sec. II-A, eq. (4)): :mod:`.push_env` (the 47-channel
observation, Butterworth filter, PD at 500 Hz on PyBullet, resets), :mod:`.rewards` (reward (4) and
the study's added terms, labelled) and
:mod:`.reference_states` (the recorded states resets may start from; data only, recording them
is :mod:`vpush_lib.control.controller_trials`). Floor 2: imports from :mod:`vpush_lib.sim`.
"""

from .._lazy import attach

#: Each public name and the module that defines it (imported on first use).
_NAMES = {
    "ValkyriePushEnv": ".push_env", "EnvConfig": ".push_env", "RewardConfig": ".rewards", "Nominal": ".rewards", "reward": ".rewards",
    "OBS_LAYOUT": ".push_env", "OBS_DIM": ".push_env", "obs_slices": ".push_env", "make_env": ".push_env",
    "render_rgb": ".push_env", "PUSH_LINKS": ".push_env",
    "KEYS": ".reference_states", "WIDTHS": ".reference_states", "capture": ".reference_states",
    "restore": ".reference_states", "load": ".reference_states", "pick": ".reference_states",
}
__all__ = sorted(_NAMES)
__getattr__, __dir__ = attach(__name__, _NAMES)
