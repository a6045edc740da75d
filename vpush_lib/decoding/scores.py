"""What every decoding shares: the axes, the analysis window, the noise floor's base and R^2.

``x`` is the CoM displacement along the push from the pre-push pose (m), ``z`` the CoM height (m);
both are scored over :data:`WINDOW_S` from the first sample a full period after the push.
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import ParameterError

__all__ = ["AXES", "WINDOW_S", "MIN_DISPLACEMENT_M", "r2"]

AXES = ("x", "z")
#: Analysis window after the push (s): the recovery, as long as the paper's Fig. 10 panels.
WINDOW_S = 2.0
#: Smallest peak displacement (m) a trial needs on each axis to enter Table II
#: (:func:`vpush_lib.decoding.trial.noise_floor` never goes below it).
MIN_DISPLACEMENT_M = {"x": 0.01, "z": 0.002}


def r2(y: np.ndarray, y_hat: np.ndarray) -> float:
    """Coefficient of determination of ``y_hat`` for ``y``, ``1 - sum (y - y_hat)^2 / sum (y - mean y)^2``:
    ``sklearn.metrics.r2_score`` of one output (1 for a constant ``y`` met exactly, 0 for one missed;
    tested against it) without its input validation, which cost more than the sum (the decoder
    scores each trial's plans many times)."""
    y, y_hat = np.asarray(y, dtype=float), np.asarray(y_hat, dtype=float)
    if y.ndim != 1 or y.shape != y_hat.shape or len(y) < 2:
        raise ParameterError(f"r2 needs two 1-D arrays of one length >= 2, got shapes {y.shape} and {y_hat.shape}")
    res = float(((y - y_hat) ** 2).sum())
    tot = float(((y - y.mean()) ** 2).sum())
    if not (math.isfinite(res) and math.isfinite(tot)):
        raise ParameterError("r2: y and y_hat must be finite")
    if tot == 0.0:
        return 1.0 if res == 0.0 else 0.0
    return 1.0 - res / tot
