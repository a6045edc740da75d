"""A zero-lag low-pass of recorded positions before they are differentiated.

Differencing amplifies noise: white marker noise of standard deviation ``sigma`` (m) sampled every
``h`` s gives central-difference velocities with noise ``sigma / (sqrt(2) h)`` (m/s) and second
differences with ``sqrt(6) sigma / (4 h^2)`` (m/s^2, ``np.gradient`` twice). At 100 Hz, 1 mm of
marker noise is 0.07 m/s of velocity noise and 6 m/s^2 of acceleration noise, and the decoder
starts its plan from that velocity and acceleration (:class:`vpush_lib.decoding.trial.TrialStart`).

The filter is a Butterworth low-pass of order :data:`ORDER` (``scipy.signal.butter(..., output="sos")``),
run forwards and backwards (``scipy.signal.sosfiltfilt``): no phase lag, and the magnitude response
is the square of one pass's,

    |H_ff(f)| = |H(f)|^2 = 1 / (1 + (f / f_c)^(2 N)),

an effective order ``2 N`` = 4 whose gain at the cut-off ``f_c`` is 1/2 (-6 dB), not 1/sqrt(2).

The default cut-off, :data:`DEFAULT_CUTOFF_HZ` = 6 Hz, is Winter's for whole-body and gait
kinematics: Winter (2009), *Biomechanics and Motor Control of Human Movement*, 4th ed., Wiley
(its residual analysis of walking marker data puts the cut-off near 6 Hz, and its filter is this
one: a second-order Butterworth run forwards and backwards, fourth order and zero lag). Its gain is 1/2 at 6 Hz
and below 0.02 at 16 Hz.

Only the derivatives are made from the filtered positions: the positions themselves stay as
recorded, so that a decoding is scored against the recording and the filter cannot flatter R^2.
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import ParameterError

__all__ = ["DEFAULT_CUTOFF_HZ", "MIN_CUTOFF_HZ", "ORDER", "cutoff_arg", "check_cutoff", "sample_rate", "design",
           "lowpass", "gain", "derivatives"]

#: Winter (2009): the cut-off of whole-body and gait marker data (Hz).
DEFAULT_CUTOFF_HZ = 6.0
#: The lowest cut-off allowed (Hz): below it the filter takes out the recovery itself (about 1 Hz
#: for a push recovery of 0.5-1.5 s).
MIN_CUTOFF_HZ = 0.5
#: Order of one pass (the forward-backward filter's is twice this).
ORDER = 2


def cutoff_arg(text: str) -> float:
    """Parse a command-line cut-off: a number of Hz, or ``none`` / ``off`` (0: no filter)."""
    if text.strip().lower() in ("none", "off"):
        return 0.0
    return float(text)


cutoff_arg.__name__ = "cut-off in Hz or 'none'"


def check_cutoff(cutoff_hz: float | None, fs: float | None = None) -> float:
    """``cutoff_hz`` as a float (``None``, 0: no filter, returned as 0), or ``ParameterError`` naming
    ``cutoff_hz`` and the allowed range: 0, or from :data:`MIN_CUTOFF_HZ` to below half the sample
    rate ``fs`` (Hz; the range's upper end is left open when ``fs`` is not known yet)."""
    c = 0.0 if cutoff_hz is None else float(cutoff_hz)
    top = "" if fs is None else f" and below half the sample rate, {fs / 2:g} Hz"
    if c == 0.0:
        return 0.0
    if not math.isfinite(c) or c < MIN_CUTOFF_HZ or (fs is not None and c >= fs / 2):
        raise ParameterError(f"cutoff_hz={c:g} Hz out of range: allowed 0 or none (no filter), or at least "
                             f"{MIN_CUTOFF_HZ:g} Hz{top}" + ("" if fs is None else f" (the recording's {fs:g} Hz)"))
    return c


def sample_rate(t: np.ndarray, tol: float = 1e-3) -> float:
    """The sample rate (Hz) of uniformly spaced times ``t`` (s), or ``ParameterError`` when a period
    differs from the median one by more than ``tol`` of it (a digital filter needs one rate)."""
    dt = np.diff(np.asarray(t, dtype=float))
    h = float(np.median(dt))
    if h <= 0 or np.max(np.abs(dt - h)) > tol * h:
        raise ParameterError(f"samples not uniformly spaced (periods {dt.min():.6g} to {dt.max():.6g} s): "
                             "resample the recording, or use cutoff_hz=0 (no filter)")
    return 1.0 / h


def design(cutoff_hz: float, fs: float, order: int = ORDER) -> np.ndarray:
    """Second-order sections of the Butterworth low-pass of one pass (``cutoff_hz`` checked against ``fs``)."""
    from scipy.signal import butter

    return butter(order, check_cutoff(cutoff_hz, fs), btype="low", fs=fs, output="sos")


def lowpass(x: np.ndarray, fs: float, cutoff_hz: float, order: int = ORDER) -> np.ndarray:
    """``x`` (samples along axis 0, at ``fs`` Hz) low-passed forwards and backwards at ``cutoff_hz``;
    ``x`` itself for a cut-off of 0. The ends are padded by odd reflection (scipy's default), which
    continues the end values and slopes, by at most ``len(x) - 1`` samples."""
    x = np.asarray(x, dtype=float)
    if check_cutoff(cutoff_hz, fs) == 0.0:
        return x.copy()
    from scipy.signal import sosfiltfilt

    sos = design(cutoff_hz, fs, order)
    pad = min(3 * (2 * len(sos) + 1), x.shape[0] - 1)
    return sosfiltfilt(sos, x, axis=0, padlen=pad)


def gain(freqs_hz, fs: float, cutoff_hz: float, order: int = ORDER) -> np.ndarray:
    """The forward-backward filter's magnitude response at ``freqs_hz``: ``|H(f)|^2`` of one pass,
    from ``scipy.signal.sosfreqz`` (1 everywhere for a cut-off of 0)."""
    f = np.atleast_1d(np.asarray(freqs_hz, dtype=float))
    if check_cutoff(cutoff_hz, fs) == 0.0:
        return np.ones_like(f)
    from scipy.signal import sosfreqz

    _, h = sosfreqz(design(cutoff_hz, fs, order), worN=f, fs=fs)
    return np.abs(h) ** 2


def derivatives(t: np.ndarray, x: np.ndarray, cutoff_hz: float) -> tuple[np.ndarray, np.ndarray]:
    """``(v, a)``: central differences (``np.gradient``) of ``x`` (samples along axis 0, at times
    ``t``, s) once and twice, of ``x`` low-passed at ``cutoff_hz`` (:func:`lowpass`; 0: of ``x`` as
    recorded). A column with a non-finite value is differenced as recorded."""
    t = np.asarray(t, dtype=float)
    x = np.asarray(x, dtype=float)
    if check_cutoff(cutoff_hz) > 0.0:
        fs = sample_rate(t)
        ok = np.all(np.isfinite(x), axis=0)
        xf = x.copy()
        if np.any(ok):
            if x.ndim == 1:
                xf = lowpass(x, fs, cutoff_hz)
            else:
                xf[:, ok] = lowpass(x[:, ok], fs, cutoff_hz)
        x = xf
    v = np.gradient(x, t, axis=0)
    return v, np.gradient(v, t, axis=0)
