"""vpush: decoding a learned Valkyrie push-recovery policy (Yuan et al., IEEE RAM 2020).

The package is organised by the paper's stages, in floors (a package imports only from its own floor
and the floors below; ``tests/test_layering.py`` checks it):

0. ``provenance``, ``paths``, ``errors`` (this folder)
1. :mod:`vpush_lib.sim` (Sec. II, Table I)
2. :mod:`vpush_lib.envs` (Sec. II-A)
3. :mod:`vpush_lib.learning` (Sec. II-B/C)
4. :mod:`vpush_lib.trials` (Sec. III-A data)
5. :mod:`vpush_lib.decoding` (Sec. III-A/B)
6. :mod:`vpush_lib.control` (Sec. III-C), :mod:`vpush_lib.human` (Sec. IV)
7. :mod:`vpush_lib.report` (the book)
8. ``decode`` (``vpush decode``), ``cli`` (``vpush``), ``cli_options`` (options from configuration fields)

The names below are imported on first use, so that ``import vpush_lib`` stays light.
"""

from gymnasium.envs.registration import register, registry

from ._lazy import attach
from .errors import (
    DecodingError,
    EmptyResultError,
    InputError,
    MissingInputError,
    MJMPCInfeasible,
    OutputExistsError,
    ParameterError,
    RecordingError,
    ResumeMismatchError,
    RobotDescriptionNotFound,
    StepInfeasible,
    VpushError,
    WBCInfeasible,
)

__version__ = "0.1.0"
ENV_ID = "vpush/ValkyriePush-v0"

if ENV_ID not in registry:
    register(id=ENV_ID, entry_point="vpush_lib.envs.push_env:make_env")

#: The public API and where each name lives (imported on first use).
_NAMES = {
    "ValkyriePushEnv": ".envs.push_env", "EnvConfig": ".envs.push_env", "RewardConfig": ".envs.rewards",
    "make_env": ".envs.push_env", "Push": ".sim.pushes",
    "TrainConfig": ".learning.trpo", "train": ".learning.trpo",
    "Policy": ".learning.policies", "load_policy": ".learning.policies:load",
    "evaluate_policy_folder": ".learning.evaluate",
    "CollectConfig": ".trials.rollouts", "collect": ".trials.rollouts", "read_trials": ".trials.rollouts",
    "DecoderParams": ".decoding.decoder", "decode_frame": ".decoding.decoder",
    "DecodeConfig": ".decode", "decode_policy": ".decode:decode",
}
__all__ = ["__version__", "ENV_ID", "VpushError", "ParameterError", "MissingInputError", "RobotDescriptionNotFound",
           "ResumeMismatchError", "DecodingError", "MJMPCInfeasible", "WBCInfeasible", "StepInfeasible", "RecordingError",
           "InputError", "OutputExistsError", "EmptyResultError", *_NAMES]
__getattr__, __dir__ = attach(__name__, _NAMES)
