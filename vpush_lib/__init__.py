"""vpush: decoding a learned Valkyrie push-recovery policy (Yuan et al., IEEE RAM 2020)."""

from gymnasium.envs.registration import register, registry

__version__ = "0.1.0"
ENV_ID = "vpush/ValkyriePush-v0"

if ENV_ID not in registry:
    register(id=ENV_ID, entry_point="vpush_lib.env:make_env")
