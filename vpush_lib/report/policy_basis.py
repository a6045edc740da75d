"""What Table II's decoding of a policy takes from the policy itself (issue 47), read once per build:

- ``z_f``, eq. (5)'s height target: the paper's MJMPC "regulates the CoM height to its nominal
  position", read here as the policy's own standing CoM height over 10 s unpushed
  (:func:`vpush_lib.learning.policy_facts.standing_com_height`); Valkyrie's nominal pose's CoM
  height (:func:`vpush_lib.sim.stance.nominal_com_height`) where the evaluation lacks it;
- the noise floor, per axis: :func:`vpush_lib.decoding.trial.noise_floor` over the policy's own
  unpushed trials in Table II's window (:func:`~.book_settings.quiet_trials_path`), so that the
  floor is the policy's stance and not its response to small pushes; the pushes of at most 5 N s
  among Table II's trials where ``quiet_trials`` is 0.

Every decoding of the policy's trials (Table II, its rivals, the sensitivity, the gait summary)
uses the same :class:`PolicyBasis`, and ``table_ii.json`` records it (:meth:`PolicyBasis.record`).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from pathlib import Path

from ..paths import relative, resolve_policy
from .book_settings import Settings, quiet_trials_path

__all__ = ["PolicyBasis", "height_target", "policy_basis"]


@dataclass(frozen=True)
class PolicyBasis:
    """``z_f_m`` (m) and the noise floor ``floor_m`` (m per axis; ``None``: calibrated on each table's
    pushes of at most 5 N s), each with the sentence saying where it comes from."""

    z_f_m: float
    z_f_source: str
    floor_m: dict[str, float] | None = None
    floor_source: str = "the pushes of at most 5 N s among the decoded trials"
    quiet_trials: str | None = field(default=None)

    def params(self, **kw):
        """The paper model's :class:`~vpush_lib.decoding.params.DecoderParams` with this ``z_f``
        (``kw``: other fields, e.g. ``reading`` or ``x_f_source``)."""
        from ..decoding.params import DecoderParams

        return DecoderParams(z_nominal_m=self.z_f_m, **kw)

    def record(self) -> dict:
        """The basis as ``table_ii.json`` states it."""
        return {"z_f_m": self.z_f_m, "z_f_source": self.z_f_source, "noise_floor_source": self.floor_source,
                "quiet_trials": self.quiet_trials}


def height_target(s: Settings) -> PolicyBasis:
    """The :class:`PolicyBasis` of ``s.policy`` with its ``z_f`` alone (the floor left to each table):
    what a decoding that sets its own floor needs (reads the evaluation, collects nothing)."""
    from ..learning.policy_facts import standing_com_height
    from ..sim.stance import nominal_com_height

    folder = Path(resolve_policy(s.policy))
    z = standing_com_height(folder)
    if z is not None:
        return PolicyBasis(z_f_m=z, z_f_source=f"the policy's standing CoM height ({relative(folder / 'evaluation.json')}, "
                           "quality.policy.quiet_stance.com_height_m)")
    return PolicyBasis(z_f_m=nominal_com_height(), z_f_source="Valkyrie's nominal pose's CoM height (the policy's "
                       "evaluation has no standing height)")


def policy_basis(s: Settings) -> PolicyBasis:
    """The :class:`PolicyBasis` of ``s.policy``: :func:`height_target`'s ``z_f`` and the noise floor
    from its unpushed trials (collected once, reused)."""
    from ..decoding.trial import FLOOR_MARGIN, FLOOR_QUANTILE, noise_floor
    from ..trials.rollouts import read_trials

    basis = height_target(s)
    quiet = quiet_trials_path(s)
    if quiet is None:
        return basis
    df = read_trials(quiet)
    n_ok = int(df.groupby("trial_id")["survived"].all().sum())
    return replace(basis, floor_m=noise_floor(df, quiet_ns=0.0), quiet_trials=relative(quiet),
                   floor_source=f"{FLOOR_MARGIN:g} x the {FLOOR_QUANTILE:.0%} quantile of the peak displacement "
                                f"over {n_ok} of the policy's {s.quiet_trials} unpushed trials in the same window")
