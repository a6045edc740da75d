"""One decoder interface: a model of the recovery with one open parameter per trial and axis.

A decoder explains a trial's recorded CoM path on one axis (``x``: m along the push from the
pre-push pose; ``z``: the CoM height, m; :mod:`.trial`) from what is known at the start sample,
with one open parameter ``p`` per trial and axis: the MJMPC's ``t_f`` (s, :mod:`.mjmpc_decoder`),
the rivals' natural frequency ``omega_n`` (rad/s), weight ratio ``rho`` (-) or time constant
``tau`` (s) (:mod:`.rivals`). Three operations:

* :meth:`Decoder.fit`: the in-sample least squares on one trial,
  ``p* = argmin_{p in bounds} sum_k (y_k - y_hat_k(p))^2``, and its R^2;
* :meth:`Decoder.plan_many`: the model's path ``y_hat(p)`` (n samples at the trial's rate) for
  each ``p``; nothing of the recording after the start sample enters it (but the oracle ``x_f``'s
  rest, which is why that variant is never called cross-validated);
* :meth:`Decoder.feature`: the abscissa ``d`` (m) of the parameter's law across trials, known at
  the start sample (the start displacement, :func:`~.trial.start_displacement`).

The law across trials (:mod:`.fit` fits it on the training folds only) is Fig. 9's piecewise-linear
law (:mod:`.tf_law`) of ``g(p)`` over ``d``, with ``g`` the identity, or ``log10`` for a parameter
that spans decades (:attr:`Decoder.log_law`), clipped to ``g(bounds)``; a held-out trial's
parameter is ``snap(g^-1(law(d)))`` (:meth:`Decoder.predict`).
"""

from __future__ import annotations

import abc
import math

import numpy as np

from .params import DecoderParams
from .scores import r2
from .tf_law import TfModel
from .trial import Trial, TrialStart, decision_margin, start_displacement

__all__ = ["Decoder", "log_grid_fit"]


class Decoder(abc.ABC):
    """A decoder with one open parameter per trial and axis (module docstring).

    Class attributes: ``name`` (the registry's key, :mod:`.registry`), ``parameter`` (the column of
    the parameter in the fits and held-out rows, e.g. ``"t_f"``, with ``"<parameter>_cv"`` and
    ``"<parameter>_null"``), ``unit`` (its unit) and ``log_law`` (the law is fitted on
    ``log10 p``). ``params``: the fixed settings the decoder shares with the MJMPC
    (:class:`~.params.DecoderParams`: control period, step optimiser, height target)."""

    name: str = ""
    parameter: str = ""
    unit: str = ""
    log_law: bool = False

    def __init__(self, params: DecoderParams = DecoderParams()):
        self.params = params

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.params!r})"

    @property
    @abc.abstractmethod
    def bounds(self) -> tuple[float, float]:
        """``(lo, hi)``: the range the in-sample search and the law's predictions stay in (``unit``)."""

    @abc.abstractmethod
    def fit(self, trial: Trial, axis: str) -> tuple[float, float]:
        """``(p, R^2)``: the in-sample least-squares parameter of ``trial`` on ``axis`` and the R^2
        (:func:`~.scores.r2`) of its plan."""

    @abc.abstractmethod
    def plan_many(self, trial: Trial, axis: str, values) -> np.ndarray:
        """The model's path on ``axis`` (m; rows: one per parameter value in ``values``, ``trial.start.n``
        samples at the trial's rate from the start sample on)."""

    def plan(self, trial: Trial, axis: str, value: float) -> np.ndarray:
        """:meth:`plan_many` of one value (n samples, m)."""
        return self.plan_many(trial, axis, [value])[0]

    def feature(self, start: TrialStart, axis: str) -> float:
        """The law's abscissa (m): the start displacement (:func:`~.trial.start_displacement`)."""
        return start_displacement(start, axis, self.params)

    def decidable(self, start: TrialStart, axis: str) -> bool:
        """Whether a trial can train the law: with the measured start and the step optimiser's
        ``x_f``, a trial whose DCM passed the step threshold closer than
        ``params.decision_resolution_m`` during the push is undecidable in ``x``
        (:func:`~.trial.decision_margin`). The same rule for every decoder, so that all of them
        are trained and scored on the same trials."""
        p = self.params
        if axis == "x" and p.x_start == "measured" and p.x_f_source == "step_optimiser":
            return decision_margin(start, p) >= p.decision_resolution_m
        return True

    def to_law(self, values) -> np.ndarray:
        """``g(p)``: the space the law is fitted in (``log10`` with :attr:`log_law`)."""
        v = np.asarray(values, dtype=float)
        return np.log10(v) if self.log_law else v

    def from_law(self, y) -> np.ndarray:
        """``g^-1``: a law's value back to the parameter."""
        y = np.asarray(y, dtype=float)
        return 10.0 ** y if self.log_law else y

    def law_range(self) -> tuple[float, float]:
        """``g(bounds)``: the range a law's predictions are clipped to."""
        lo, hi = self.bounds
        return (math.log10(lo), math.log10(hi)) if self.log_law else (lo, hi)

    def full_law(self, law: TfModel) -> TfModel:
        """The law fitted on all kept trials (Fig. 9's), clipped to :meth:`law_range`."""
        law.t_range = self.law_range()
        return law

    def snap(self, value: float) -> float:
        """A predicted parameter as the model runs it (the identity; the MJMPC rounds ``t_f``)."""
        return float(value)

    def predict(self, law: TfModel, d: float) -> float:
        """A held-out trial's parameter: ``snap(g^-1(law(d)))`` at its feature ``d`` (m)."""
        return self.snap(float(self.from_law(law.predict(d))))

    def at_upper_bound(self, values) -> np.ndarray:
        """Which in-sample parameters lie at the search's upper end (censored fits)."""
        return np.asarray(values, dtype=float) >= self.bounds[1] * (1.0 - 1e-9)

    def held_out_name(self) -> str:
        """The name of the held-out column of its Table II (``"cross_validated"``)."""
        return "cross_validated"


def log_grid_fit(dec: Decoder, trial: Trial, axis: str, coarse: int = 33, fine: int = 17) -> tuple[float, float]:
    """:meth:`Decoder.fit` by search in ``log p``: ``coarse`` values log-spaced over ``bounds`` planned
    at once, then ``fine`` values between the best one's neighbours, then the vertex of the parabola
    through the best fine value and its neighbours (in ``log p``) where it lowers the SSE. Returns
    ``(p, R^2)``. With the defaults the fine grid's step is a factor ``(hi / lo)^(1/256)`` (1.8 % of
    ``p`` for bounds two decades apart, 6.5 % for seven), and the vertex refines below it."""
    y = trial.y(axis)
    lo, hi = dec.bounds

    def sse(values):
        rows = dec.plan_many(trial, axis, values)
        return rows, np.sum((rows - y[None]) ** 2, axis=1)

    g = np.geomspace(lo, hi, coarse)
    _, s = sse(g)
    i = int(np.argmin(s))
    f = np.geomspace(g[max(0, i - 1)], g[min(len(g) - 1, i + 1)], fine)
    rows, s = sse(f)
    j = int(np.argmin(s))
    best, best_row, best_sse = float(f[j]), rows[j], float(s[j])
    if 0 < j < len(f) - 1:
        u = np.log(f[j - 1:j + 2])
        den = (u[0] - u[1]) * (u[0] - u[2]) * (u[1] - u[2])
        a = (u[2] * (s[j] - s[j - 1]) + u[1] * (s[j - 1] - s[j + 1]) + u[0] * (s[j + 1] - s[j])) / den
        b = (u[2] ** 2 * (s[j - 1] - s[j]) + u[1] ** 2 * (s[j + 1] - s[j - 1]) + u[0] ** 2 * (s[j] - s[j + 1])) / den
        if a > 0:
            v = float(np.exp(np.clip(-b / (2 * a), u[0], u[2])))
            (row,), (sv,) = sse([v])
            if sv < best_sse:
                best, best_row = v, row
    return best, r2(y, best_row)
