"""Where each configuration value comes from: the paper, the authors' lab, this study, or the run.

Every field of the configuration dataclasses (:class:`~vpush_lib.envs.config.EnvConfig`,
:class:`~vpush_lib.envs.rewards.RewardConfig`, :class:`~vpush_lib.sim.pushes.RandomPushSchedule`,
:class:`~vpush_lib.learning.trpo.TrainConfig`) has one origin, declared at the head of its class
with :func:`origins`, which also stores it in the field's metadata (``metadata["origin"]``):

* ``"paper"``: the value is stated in Yuan et al. 2020 (the section is in the protocol table);
* ``"lab"``: the paper is silent and the value is the authors' lab's (``lab_protocol.md``);
* ``"study"``: this study's value for a quantity of the paper's method that the paper leaves open
  (or where it deviates: the protocol table, ``vpush_lib.report.protocol``, gives each deviation its
  reason);
* ``"addition"``: a quantity the paper's method does not have, the study's own (a reward term, a
  curriculum, a training device), off by default where it can be;
* ``"run"``: how a run is computed (seeds, processes, checkpoints, paths, instrumentation, a push
  the caller gives), not what it computes.

The lab's own environment is configured apart, by :class:`vpush_lib.envs.lab.LabConfig` (every
value there is the lab's, quoted row by row in its docstring).
"""

from __future__ import annotations

import dataclasses
from types import MappingProxyType
from typing import Callable

from .errors import ParameterError

__all__ = ["ORIGINS", "origins", "origin_of", "by_origin"]

#: The origins a configuration value can have, in the order the book lists them.
ORIGINS: tuple[str, ...] = ("paper", "lab", "study", "addition", "run")


def origins(**groups: tuple[str, ...]) -> Callable[[type], type]:
    """Class decorator over a dataclass: ``@origins(paper=(...), study=(...), run=(...))`` names the
    origin of every field (keys from :data:`ORIGINS`). Each field must be named exactly once, so
    that a new field without an origin fails at import."""
    unknown = set(groups) - set(ORIGINS)
    if unknown:
        raise ParameterError(f"origins: unknown origin {sorted(unknown)}: allowed {ORIGINS}")

    def decorate(cls: type) -> type:
        names = [f.name for f in dataclasses.fields(cls)]
        given = [n for group in groups.values() for n in group]
        twice = sorted({n for n in given if given.count(n) > 1})
        missing, extra = sorted(set(names) - set(given)), sorted(set(given) - set(names))
        if twice or missing or extra:
            raise ParameterError(f"origins of {cls.__name__}: every field exactly once (fields without an origin: "
                                 f"{missing}; names that are no field: {extra}; named twice: {twice})")
        for f in dataclasses.fields(cls):
            origin = next(o for o, group in groups.items() if f.name in group)
            f.metadata = MappingProxyType({**f.metadata, "origin": origin})
        return cls

    return decorate


def origin_of(cls: type, name: str) -> str:
    """The origin (one of :data:`ORIGINS`) of field ``name`` of the configuration class ``cls``."""
    for f in dataclasses.fields(cls):
        if f.name == name:
            if "origin" not in f.metadata:
                raise ParameterError(f"{cls.__name__}.{name} has no origin: declare it with vpush_lib.origins.origins")
            return f.metadata["origin"]
    raise ParameterError(f"{cls.__name__} has no field {name!r}: allowed {[f.name for f in dataclasses.fields(cls)]}")


def by_origin(cls: type) -> dict[str, list[str]]:
    """``{origin: [field names, in declaration order]}`` of ``cls``, every origin of :data:`ORIGINS`."""
    out: dict[str, list[str]] = {o: [] for o in ORIGINS}
    for f in dataclasses.fields(cls):
        out[origin_of(cls, f.name)].append(f.name)
    return out
