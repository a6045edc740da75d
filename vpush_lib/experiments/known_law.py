"""Rung (c) of the validation ladder: the engineered controller run with a known ``t_f`` law,
``t_f = a + b d`` (:attr:`vpush_lib.control.controller.ControllerParams.t_f_law`), and its decoding
scored against that law.

The controller latches its ``t_f`` once, at the trial's recorded start sample, from the capture
offset there: ``d = |(c_0 - o) . u| + |v_0 . u| / omega`` (m), ``omega = sqrt(g / z_f)``, with ``c_0``
the CoM, ``o`` the trial's origin, ``u`` the push direction and ``v_0`` the CoM velocity, and
``t_f`` clipped to the controller's ``t_f_range`` (s). :func:`true_t_f` gives that truth per trial,
:func:`score` the decoding's in-sample and cross-validated ``t_f`` against it.
"""

from __future__ import annotations

import math

import numpy as np

from ..control.controller import ControllerParams
from ..sim.constants import GRAVITY

__all__ = ["true_t_f", "score"]


def true_t_f(start, cp: ControllerParams) -> float:
    """The ``t_f`` (s) the controller ``cp`` latched at the recorded start sample ``start``
    (:class:`vpush_lib.decoding.trial.TrialStart`)."""
    omega = math.sqrt(GRAVITY / start.z_f)
    d = abs(float((start.c0 - start.origin) @ start.u)) + abs(float(start.v0 @ start.u)) / omega
    return float(np.clip(cp.t_f_law[0] + cp.t_f_law[1] * d, *cp.t_f_range))


def score(res: dict, cp: ControllerParams) -> dict:
    """A decoding ``res`` (:func:`vpush_lib.decoding.fit.decode_frame`) of the controller ``cp``'s trials
    against its law, on x: Table II, the span of the true ``t_f`` over the kept trials, and the
    median relative error of the in-sample and of the cross-validated ``t_f`` (``None`` without trials)."""
    truth = {tr.start.trial_id: true_t_f(tr.start, cp) for tr in res["trials"]}
    fits = res["fits"][res["fits"]["kept"] & (res["fits"]["axis"] == "x")]
    cv = res["cv"][res["cv"]["axis"] == "x"]

    def rel_median(got, ids):
        errs = [abs(g - truth[int(i)]) / truth[int(i)] for g, i in zip(got, ids)]
        return float(np.median(errs)) if errs else None

    t_true = [truth[int(i)] for i in fits["trial_id"]]
    return {"table": res["table"],
            "true_t_f_s": {"min": float(np.min(t_true)) if t_true else None,
                           "max": float(np.max(t_true)) if t_true else None, "n": len(t_true)},
            "in_sample_t_f_relative_error_median": rel_median(fits["t_f"], fits["trial_id"]),
            "cross_validated_t_f_relative_error_median": rel_median(cv["t_f_cv"], cv["trial_id"])}
