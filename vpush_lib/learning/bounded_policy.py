"""The actor-critic of the lab preset: SB3's ``ActorCriticPolicy`` with its log std bounded.

The lab's TRPO (``lab_protocol.md``) starts the Gaussian policy's log std at ``log 2`` and keeps it
in ``[log 0.01, log 2]``. SB3 leaves the log std free; here the distribution uses

    log sigma = clamp(theta_logstd, lo, hi)

so the trust-region step may move the parameter, but the policy's noise stays within the bounds
(the gradient through the clamp is zero beyond them)."""

from __future__ import annotations

import math

from stable_baselines3.common.policies import ActorCriticPolicy

__all__ = ["LAB_LOG_STD_BOUNDS", "BoundedLogStdPolicy"]

#: The lab's bounds on the policy's log std, ``(log 0.01, log 2)``.
LAB_LOG_STD_BOUNDS = (math.log(0.01), math.log(2.0))


class BoundedLogStdPolicy(ActorCriticPolicy):
    """``ActorCriticPolicy`` whose diagonal Gaussian uses ``clamp(log_std, *log_std_bounds)``."""

    def __init__(self, *args, log_std_bounds: tuple[float, float] = LAB_LOG_STD_BOUNDS, **kwargs):
        self.log_std_bounds = (float(log_std_bounds[0]), float(log_std_bounds[1]))
        super().__init__(*args, **kwargs)

    def _get_action_dist_from_latent(self, latent_pi):
        mean_actions = self.action_net(latent_pi)
        lo, hi = self.log_std_bounds
        return self.action_dist.proba_distribution(mean_actions, self.log_std.clamp(lo, hi))

    def _get_constructor_parameters(self):
        data = super()._get_constructor_parameters()
        data["log_std_bounds"] = self.log_std_bounds
        return data
