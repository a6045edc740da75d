"""Fig. 9's law of ``t_f`` over a displacement: piecewise linear (one hinge) or quadratic.

``t_f = c_0 + c_1 d + c_2 max(d - d_k, 0)`` (s) with ``d`` in m and the hinge ``d_k`` chosen
among the 10-90 % quantiles of ``d`` by least squares, or ``t_f = c_0 d^2 + c_1 d + c_2``;
predictions are clipped to ``t_range`` (s).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import ParameterError

__all__ = ["TfModel", "fit_tf_model", "fit_tf_model_or_none"]


@dataclass
class TfModel:
    """``t_f = f(d)`` for displacement ``d`` (m): ``kind`` 'quadratic' or 'piecewise' (hinge at ``knot``)."""

    kind: str
    coef: np.ndarray
    knot: float = 0.0
    t_range: tuple[float, float] = (0.12, 4.0)

    def predict(self, d) -> np.ndarray:
        d = np.asarray(d, dtype=float)
        if self.kind == "quadratic":
            t = np.polyval(self.coef, d)
        else:
            t = self.coef[0] + self.coef[1] * d + self.coef[2] * np.maximum(d - self.knot, 0.0)
        return np.clip(t, *self.t_range)


def fit_tf_model(d: np.ndarray, t_f: np.ndarray, kind: str = "piecewise") -> TfModel:
    """Least-squares fit of Fig. 9's quadratic or piecewise-linear model of ``t_f`` (s) over ``d`` (m)."""
    d = np.asarray(d, dtype=float)
    t_f = np.asarray(t_f, dtype=float)
    if len(d) < 3:
        raise ParameterError(f"fit_tf_model needs at least 3 trials (d, t_f), got {len(d)}")
    if kind == "quadratic":
        return TfModel("quadratic", np.polyfit(d, t_f, 2))
    if kind != "piecewise":
        raise ParameterError(f"kind={kind!r}: allowed 'quadratic' or 'piecewise'")
    best = None
    for knot in np.quantile(d, np.linspace(0.1, 0.9, 17)):
        X = np.column_stack([np.ones_like(d), d, np.maximum(d - knot, 0.0)])
        coef, *_ = np.linalg.lstsq(X, t_f, rcond=None)
        sse = float(np.sum((X @ coef - t_f) ** 2))
        if best is None or sse < best[0]:
            best = (sse, coef, float(knot))
    return TfModel("piecewise", best[1], best[2])


def fit_tf_model_or_none(d, t_f, kind: str = "piecewise") -> TfModel | None:
    """:func:`fit_tf_model`, or ``None`` when fewer than 3 trials are above the noise floor."""
    return fit_tf_model(d, t_f, kind) if len(d) >= 3 else None
