"""The study's settings tree: the scale of a run, defined once (floor 0, beside :mod:`.origins`).

:class:`RunScale` holds what every stage that pushes, collects and decodes shares: how many trials,
over which impulses, on which links, how long, and in how many folds. Its two named instances are
the study's two builds:

* :data:`FULL`: the paper's (2000 pushes over 0-210 N s, Sec. III-A), cross-validated in 5 folds;
* :data:`SMALL`: the tests' and a quick book's (24 pushes over 0-100 N s, 3 folds), so that a policy
  that survives up to about 85 N s (the lab preset's) leaves a sample on both axes.

The defaults of :class:`~vpush_lib.trials.rollouts.CollectConfig`, of
:class:`~vpush_lib.decode.DecodeConfig` and of the book's
:class:`~vpush_lib.report.results.Settings`, and the parameter cells of the chapters that push the
policy, are read from :data:`FULL` (the small build's from :data:`SMALL`); no other module types them.
Every field carries its origin (:mod:`.origins`), and the book's protocol table reads them.
"""

from __future__ import annotations

from dataclasses import dataclass

from .origins import origins

__all__ = ["RunScale", "FULL", "SMALL", "SCALES"]


@origins(
    paper=("n_trials", "impulse_range_ns"),  # Sec. III-A: "disturbances ranging from 0Ns - 210Ns", Table II over 2000 trials
    study=("k", "sagittal_fraction", "pelvis_fraction", "duration_s"),  # k-fold (the paper names no k); where and how long
    run=("name", "seed"),
)
@dataclass(frozen=True)
class RunScale:
    """The scale of one build of the study (impulses in N s, times in s)."""

    name: str = "full"
    n_trials: int = 2000
    impulse_range_ns: tuple[float, float] = (0.0, 210.0)
    k: int = 5  # folds of the cross-validation
    seed: int = 0  # the push draws and the folds
    sagittal_fraction: float = 0.7  # pushes straight forward or backward (the rest: any horizontal direction)
    pelvis_fraction: float = 1.0  # pushes at the pelvis, close to the CoM (Sec. IV-A); the rest off it
    duration_s: float = 3.5  # one trial, from its start

    @property
    def impulse_min(self) -> float:
        return float(self.impulse_range_ns[0])

    @property
    def impulse_max(self) -> float:
        return float(self.impulse_range_ns[1])


#: The paper's scale.
FULL = RunScale()
#: The tests' and a quick book's.
SMALL = RunScale(name="small", n_trials=24, impulse_range_ns=(0.0, 100.0), k=3)
#: The builds by name.
SCALES = {s.name: s for s in (FULL, SMALL)}
