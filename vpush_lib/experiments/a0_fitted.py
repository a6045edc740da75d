"""The a0-fitted fit: a documented negative, kept only behind ``data/results/table_ii_a0_fitted.json``.

**Not the decoder** (:mod:`.decoder` is). Its "cross-validation" fits each held-out trial's start
acceleration and plans to that trial's own recorded rest, so it reads the trial it scores
(``tests/decoding/test_decoder.py::test_a0_fitted_cross_validation_leaks``); the study reports it
to show what that leak is worth, never as Table II. What it does:

Per trial and axis, from the end of the push on:

* ``x``: the horizontal CoM displacement along the push direction (m) - the sagittal axis for
  front/back pushes; ``z``: the CoM height (m).
* The MJMPC starts one sample after the push from the recorded position and velocity. The start
  acceleration cannot be read off 25 Hz samples: the one-sample difference holds the ankle's sharp
  reaction as the push ends (e.g. -1.4 m/s^2 where the CoM then keeps moving out for 0.4 s). It
  is estimated with ``t_f`` by least squares (``accel="fit"``, the default; the MJMPC trajectory
  is linear in it), as an initial state is in system identification. ``accel="slope"`` takes the
  slope of a line through the first 0.12 s of recorded velocity, ``accel="measured"`` the
  one-sample difference; chapter III-B compares the three.
* The MJMPC ends at rest at ``x_f``: the recorded final position (the mean of the last 0.2 s), where
  the policy brought the CoM to rest - a step location for stepping trials, and for ``z`` a rest
  height that can differ from the pre-push one by millimetres (``z_target="pre_push"`` uses that).
* ``t_f`` minimises the squared error between the MJMPC trajectory and the recording, over the grid
  ``t_f = N dt`` (``dt`` = the 25 Hz sample period).
* ``horizon="shrinking"`` (the default, eq. (5) as stated) plans to rest at the fixed time ``t_f``;
  ``horizon="receding"`` re-plans ``t_f`` ahead at every step, a time-invariant closed loop that
  comes to rest exponentially (:func:`vpush_lib.decoding.mpc_loop.receding_trajectory`): the scheme of the
  engineered controller, so the fit of its own trials must recover its horizon.

Fitted, folded and scored by :mod:`vpush_lib.decoding.fit`, as every decoder is
(:class:`A0FittedDecoder`, :func:`decode`): the noise floor, the strategy labels, the k-fold laws
fitted on the training folds only, the null and the three readings of R^2 are the decoder's. The
held-out trial's ``t_f`` comes from the law over its start displacement; its plan then fits that
trial's start acceleration and ends at that trial's recorded rest, which is why the column is
named :data:`HELD_OUT` and not cross-validated. Before it moved onto :mod:`~vpush_lib.decoding.fit`
(issue 49) this module had a fit, a cross-validation and a Table II of its own, whose law read the
peak displacement, the outcome, as well.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from ..decoding import mjmpc
from ..decoding.fit import decode_frame
from ..decoding.interface import Decoder
from ..decoding.mpc_loop import receding_trajectory
from ..decoding.params import DecoderParams
from ..decoding.scores import r2
from ..decoding.trial import Trial
from ..errors import ParameterError

__all__ = ["Segment", "initial_acceleration", "segment", "ACCEL_MODES", "HORIZONS", "check_horizon",
           "start_state", "fitted_trajectory", "simulate", "fit_t_f", "A0FittedDecoder", "HELD_OUT", "decode"]

@dataclass
class Segment:
    """One trial's post-push signal on one axis: samples ``y`` (m) every ``dt`` (s), start state ``s0``
    ``[y, ydot, yddot]`` and rest target ``y_f``."""

    trial_id: int
    axis: str
    y: np.ndarray
    dt: float
    s0: np.ndarray
    y_f: float
    a_slope: float = float("nan")

    @property
    def displacement(self) -> float:
        """Peak displacement from the start (m), the abscissa of Fig. 9."""
        return float(np.max(np.abs(self.y - self.y[0])))


def initial_acceleration(v: np.ndarray, dt: float, accel_window_s: float = 0.12) -> float:
    """Slope (m/s^2) of the least-squares line through the first ``accel_window_s`` of the velocity
    samples ``v`` (m/s) taken every ``dt`` (s); at least two samples."""
    n = min(len(v), max(2, int(round(accel_window_s / dt)) + 1))
    return float(np.polyfit(np.arange(n) * dt, np.asarray(v[:n], dtype=float), 1)[0])


ACCEL_MODES = ("fit", "slope", "measured")
#: How the MJMPC's plan ends (see :func:`vpush_lib.decoding.mpc_loop.closed_loop`): at the fixed time ``t_f`` after the push
#: (``"shrinking"``, eq. (5) as the paper states it), or always ``t_f`` ahead (``"receding"``, the
#: engineered controller's scheme; then ``t_f`` is a horizon and the CoM comes to rest exponentially).
HORIZONS = ("shrinking", "receding")


def check_horizon(horizon: str) -> str:
    """``horizon`` if it is one of :data:`HORIZONS`, else ``ValueError`` naming the allowed values."""
    if horizon not in HORIZONS:
        raise ParameterError(f"horizon must be one of {HORIZONS}, got {horizon!r}")
    return horizon


def _plan(s0: np.ndarray, y_f: float, t_f: float, dt: float, n: int, horizon: str,
          bounds: mjmpc.Bounds = mjmpc.UNBOUNDED) -> np.ndarray:
    """MJMPC states (n x 3) from ``s0`` to rest at ``y_f`` for ``horizon`` (see :data:`HORIZONS`)."""
    if horizon == "shrinking":
        return mjmpc.trajectory(s0, y_f, t_f, dt, n, bounds)
    check_horizon(horizon)
    if bounds.active:
        raise ParameterError("horizon='receding' is fitted without bounds (bounds must be mjmpc.UNBOUNDED)")
    return receding_trajectory(s0, y_f, t_f, dt, n)


def start_state(seg: Segment, t_f: float, accel: str = "fit", horizon: str = "shrinking") -> np.ndarray:
    """The MJMPC's start state ``[y, ydot, yddot]`` for final time ``t_f``: recorded position and
    velocity, and the acceleration of ``accel`` (see the module docstring). With ``"fit"`` the
    acceleration minimises the squared error: the unbounded trajectory is ``base + a0 g``."""
    if accel not in ACCEL_MODES:
        raise ParameterError(f"accel must be one of {ACCEL_MODES}, got {accel!r}")
    s0 = np.array(seg.s0, dtype=float)
    if accel == "slope":
        s0[2] = seg.a_slope
    elif accel == "fit":
        s0[2] = 0.0
        n = len(seg.y)
        base = _plan(s0, seg.y_f, t_f, seg.dt, n, horizon)[:, 0]
        g = _plan(np.array([0.0, 0.0, 1.0]), 0.0, t_f, seg.dt, n, horizon)[:, 0]
        gg = float(g @ g)
        s0[2] = float(g @ (seg.y - base)) / gg if gg > 0 else 0.0
    return s0


def fitted_trajectory(seg: Segment, t_f: float, accel: str = "fit",
                      bounds: mjmpc.Bounds = mjmpc.UNBOUNDED, horizon: str = "shrinking") -> np.ndarray:
    """MJMPC position/velocity/acceleration (n x 3) at the segment's sample times."""
    return _plan(start_state(seg, t_f, accel, horizon), seg.y_f, t_f, seg.dt, len(seg.y), horizon, bounds)


def simulate(seg: Segment, t_f: float, bounds: mjmpc.Bounds = mjmpc.UNBOUNDED, accel: str = "fit",
             horizon: str = "shrinking") -> np.ndarray:
    """MJMPC positions at the segment's sample times for final time (or horizon) ``t_f``."""
    return fitted_trajectory(seg, t_f, accel, bounds, horizon)[:, 0]


def fit_t_f(seg: Segment, t_range: tuple[float, float] = (0.12, 4.0),
            bounds: mjmpc.Bounds = mjmpc.UNBOUNDED, accel: str = "fit",
            horizon: str = "shrinking") -> tuple[float, float]:
    """Least-squares ``t_f`` on the grid ``N dt`` within ``t_range``; returns ``(t_f, R^2)``."""
    n_lo = max(3, int(np.ceil(t_range[0] / seg.dt)))
    n_hi = max(n_lo, int(np.floor(t_range[1] / seg.dt)))
    best, best_sse = n_lo, np.inf
    for n in range(n_lo, n_hi + 1):
        try:
            sse = float(np.sum((simulate(seg, n * seg.dt, bounds, accel, horizon) - seg.y) ** 2))
        except mjmpc.MJMPCInfeasible:
            continue
        if sse < best_sse:
            best, best_sse = n, sse
    t_f = best * seg.dt
    return t_f, r2(seg.y, simulate(seg, t_f, bounds, accel, horizon))


# ---------------------------------------------------------------- the fit as a decoder
def segment(trial: Trial, axis: str, rest_window_s: float = 0.2, accel_window_s: float = 0.12) -> Segment:
    """The :class:`Segment` of a decoder's :class:`~vpush_lib.decoding.trial.Trial` on ``axis``: its
    recorded path from the start sample, the start state ``[y, ydot, yddot]`` recorded there (the
    one-sample acceleration), ``a_slope`` the slope of the velocity (the path's central difference)
    over ``accel_window_s``, and ``y_f`` the mean of the path's last ``rest_window_s``: the trial's
    own recorded rest."""
    st = trial.start
    y = np.asarray(trial.y(axis), dtype=float)
    if axis == "x":
        s0 = np.array([y[0], float(st.v0 @ st.u), float(st.a0 @ st.u)])
    else:
        s0 = np.array(st.s0_z, dtype=float)
    v = np.gradient(y, st.dt)
    v[0] = s0[1]
    n_rest = max(1, int(round(rest_window_s / st.dt)))
    return Segment(st.trial_id, axis, y, st.dt, s0, float(np.mean(y[-n_rest:])),
                   initial_acceleration(v, st.dt, accel_window_s))


class A0FittedDecoder(Decoder):
    """The old fit behind the :class:`~vpush_lib.decoding.interface.Decoder` interface, so that
    :mod:`vpush_lib.decoding.fit` fits, folds and scores it as it does every decoder (module
    docstring). Its plan for ``t_f`` reads the trial it plans: the start acceleration of ``accel``
    (``"fit"``: least squares for that ``t_f``) and the recorded rest as the target. Its held-out
    column is therefore named ``held_out_t_f_own_rest`` and never ``cross_validated``. The law's
    abscissa is the decoder's start displacement (the old peak displacement read the outcome as
    well). Every trial can train the law (no step-threshold rule)."""

    name = "a0_fitted"
    parameter = "t_f"
    unit = "s"

    def __init__(self, params: DecoderParams = DecoderParams(), accel: str = "fit", horizon: str = "shrinking",
                 t_range: tuple[float, float] = (0.12, 4.0)):
        if accel not in ACCEL_MODES:
            raise ParameterError(f"accel must be one of {ACCEL_MODES}, got {accel!r}")
        super().__init__(params)
        self.accel, self.horizon, self.t_range = accel, check_horizon(horizon), tuple(t_range)

    def __repr__(self) -> str:  # the cache key of its decodings (vpush_lib.report.results.decoded)
        return f"A0FittedDecoder({self.params!r}, accel={self.accel!r}, horizon={self.horizon!r}, t_range={self.t_range!r})"

    @property
    def bounds(self) -> tuple[float, float]:
        return self.t_range

    def fit(self, trial: Trial, axis: str) -> tuple[float, float]:
        return fit_t_f(segment(trial, axis), self.t_range, accel=self.accel, horizon=self.horizon)

    def plan_many(self, trial: Trial, axis: str, values) -> np.ndarray:
        seg = segment(trial, axis)
        return np.array([simulate(seg, float(t), accel=self.accel, horizon=self.horizon) for t in values])

    def decidable(self, start, axis: str) -> bool:
        return True

    def held_out_name(self) -> str:
        return HELD_OUT


#: The held-out column of its Table II: the law's t_f held out, the plan reading the trial's own rest.
HELD_OUT = "held_out_t_f_own_rest"


def decode(df: pd.DataFrame, k: int = 5, seed: int = 0, accel: str = "fit", horizon: str = "shrinking",
           floor: dict[str, float] | None = None, n_jobs: int = 1, params: DecoderParams = DecoderParams()) -> dict:
    """:func:`vpush_lib.decoding.fit.decode_frame` of ``df`` with :class:`A0FittedDecoder` (``accel``,
    ``horizon``): the per-trial fits, the k-fold laws fitted on the training folds, Table II with its
    held-out column :data:`HELD_OUT`, the noise floor (``floor``, else calibrated on ``df``)."""
    return decode_frame(df, k=k, seed=seed, params=params, n_jobs=n_jobs, floor=floor,
                        decoder=A0FittedDecoder(params, accel=accel, horizon=horizon))
