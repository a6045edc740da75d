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

import numpy as np

from ..decoding.params import DecoderParams
from ..decoding.step_optimizer import StepParams
from ..errors import ParameterError

__all__ = ["HUMAN_MASS_KG", "HUMAN_COM_HEIGHT_M", "human_decoder_params"]

HUMAN_MASS_KG = 75.0
HUMAN_COM_HEIGHT_M = 1.0


def human_decoder_params(df=None, **overrides) -> DecoderParams:
    """:class:`DecoderParams` for a person (the module docstring's figures); ``z_f`` is each trial's
    pre-push height (``z_nominal_m=None``: a person has no nominal pose of the robot's). With ``df``
    (the recordings' trial table) the control period is 20 ms where it divides every trial's sample
    period, else the shortest sample period (a folder with 100 Hz recordings: 10 ms), which must
    divide the others; the model is discrete at its control period. ``overrides`` go to
    ``DecoderParams``."""
    if df is not None and "control_dt" not in overrides and len(df):
        dts = [float(np.median(np.diff(np.sort(g["t"].to_numpy())))) for _, g in df.groupby("trial_id") if len(g) > 1]

        def divides(h):
            return all(abs(d / h - round(d / h)) <= 1e-3 and round(d / h) >= 1 for d in dts)

        if dts and not divides(0.02):
            if not divides(min(dts)):
                raise ParameterError(f"recordings sampled at periods {sorted(set(round(d, 6) for d in dts))} s: "
                                     "allowed periods that are all multiples of the shortest (resample them)")
            overrides["control_dt"] = min(dts)
    step = StepParams(com_height=HUMAN_COM_HEIGHT_M, foot_half_length=0.10, foot_half_width=0.05, margin=0.01,
                      step_max=(0.8, 0.4), width_min=0.0, t_min=0.25, t_max=0.6, t_nom=0.35)
    kw = dict(mass_kg=HUMAN_MASS_KG, step=step, z_nominal_m=None, z_bounds=(0.7, 1.2))
    kw.update(overrides)
    return dataclasses.replace(DecoderParams(), **kw)
