"""The gym environment of the study (paper Sec. II-A, eq. (4)): :mod:`.push_env` (the gym
environment: PD at 500 Hz on PyBullet, resets, pushes), :mod:`.observation` (the 47 channels and
their Butterworth filter), :mod:`.config` (its parameters), :mod:`.rewards` (reward (4) and
the study's added terms, labelled) and
:mod:`.reference_states` (the recorded states resets may start from; data only, recording them
is :mod:`vpush_lib.control.controller_trials`). Floor 2: imports from :mod:`vpush_lib.sim`.
"""

from .._lazy import attach

#: Each public name and the module that defines it (imported on first use).
_NAMES = {
    "ValkyriePushEnv": ".push_env", "EnvConfig": ".config", "RewardConfig": ".rewards", "Nominal": ".rewards", "reward": ".rewards",
    "OBS_LAYOUT": ".observation", "OBS_DIM": ".observation", "obs_slices": ".observation", "ButterworthFilter": ".observation", "make_env": ".push_env",
    "render_rgb": ".push_env", "PUSH_LINKS": ".push_env",
    "KEYS": ".reference_states", "WIDTHS": ".reference_states", "capture": ".reference_states",
    "restore": ".reference_states", "load": ".reference_states", "pick": ".reference_states",
}
__all__ = sorted(_NAMES)
__getattr__, __dir__ = attach(__name__, _NAMES)
