"""The human body the decoder is run with on human data (Table III): the same decoded controller as
Valkyrie's (:mod:`vpush_lib.decoding.decoder`), with a person's mass, CoM height and feet.

Figures of a 75 kg adult with the CoM 1.0 m above the ground (Winter 2009, Table 4.1 proportions,
as the surrogate's :class:`vpush_lib.human.surrogate.HumanParams`): a foot 0.20 m long and 0.10 m
wide (half sizes 0.10 / 0.05 m), 1 cm of CoP margin, and Hof's (2008) step timing (0.25-0.6 s). A
recording without foot positions (the loaders then put both soles at the origin) decodes with
both feet together, as the sagittal surrogate stands.
"""

from __future__ import annotations

import dataclasses

from ..decoding.params import DecoderParams
from ..decoding.step_optimizer import StepParams

__all__ = ["HUMAN_MASS_KG", "HUMAN_COM_HEIGHT_M", "human_decoder_params"]

HUMAN_MASS_KG = 75.0
HUMAN_COM_HEIGHT_M = 1.0


def human_decoder_params(**overrides) -> DecoderParams:
    """:class:`DecoderParams` for a person (the module docstring's figures); ``z_f`` is each trial's
    pre-push height (``z_nominal_m=None``: a person has no nominal pose of the robot's). ``overrides``
    go to ``DecoderParams``."""
    step = StepParams(com_height=HUMAN_COM_HEIGHT_M, foot_half_length=0.10, foot_half_width=0.05, margin=0.01,
                      step_max=(0.8, 0.4), width_min=0.0, t_min=0.25, t_max=0.6, t_nom=0.35)
    kw = dict(mass_kg=HUMAN_MASS_KG, step=step, z_nominal_m=None, z_bounds=(0.7, 1.2))
    kw.update(overrides)
    return dataclasses.replace(DecoderParams(), **kw)
