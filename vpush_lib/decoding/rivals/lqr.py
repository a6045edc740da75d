"""LQR rival: the linear-quadratic regulator of the linear inverted pendulum, its centre of
pressure bounded by the feet, the weight ratio ``rho`` (-) of state to input cost its open
parameter.

Horizontal (``x``; world x and y alike, :mod:`.loop`): the linear inverted pendulum on the CoM
height ``z_c`` (the trial's pre-push height), ``omega = sqrt(g / z_c)``,

    x'' = omega^2 (x - p)       (p: the centre of pressure, m),

about the target ``x_f`` with ``e = x - x_f``, ``u = p - x_f``: ``s = (e, e')``,
``A = [[0, 1], [omega^2, 0]]``, ``B = [0, -omega^2]``, and the cost

    J = int rho (e^2 + e'^2 / omega^2) + u^2 dt      (both terms in m^2),

so ``u = -K s`` with ``K = B^T P``, ``P`` from the continuous algebraic Riccati equation
(:func:`lip_gain`, ``scipy.linalg.solve_continuous_are``). Its closed form: the symmetric root
locus ``(s^2 - omega^2)(s^2 - (1 + rho) omega^2) = 0`` puts the closed loop's poles at ``-omega``
and ``-q omega``, ``q = sqrt(1 + rho)``, and the law is a gain on the DCM error
``xi = e + e' / omega``:

    u = (1 + q) xi,     xi' = -q omega xi,     e' = omega (xi - e)

(a test keeps it equal to the Riccati solution). The CoP is clipped to the supporting soles'
interval per world axis, ``u in [lo, hi]``. The loop is stepped exactly: over a control period
in which no row is clipped and ``0`` lies in every interval, the DCM error only decays and stays
unclipped, so the linear solution holds for the whole period; otherwise in substeps of
:data:`~..model.QP_DT` (the whole-body QP's rate), each with its mode (linear, or the pendulum
under the bound ``u = c``: ``e <- cosh(w d) e + sinh(w d) / w e' + (1 - cosh(w d)) c``,
``e' <- w sinh(w d) (e - c) + cosh(w d) e'``) decided at its start.

Vertical (``z``): the point mass ``z'' = u`` (m/s^2) with the same weights in the same units,
``J = int rho (e^2 + e'^2 / omega^2) + (u / omega^2)^2 dt``, unbounded; closed form
``k_e = omega^2 sqrt(rho)``, ``k_v = omega sqrt(rho + 2 sqrt(rho))`` (:func:`vertical_gain`, the
Riccati solution), the closed loop ``s' = (A - B K) s`` stepped exactly (``scipy.linalg.expm``).

``rho`` spans decades: the law across trials is linear in ``log10 rho``.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.linalg import expm, solve_continuous_are

from ..model import QP_DT
from .loop import ClosedLoopRival

__all__ = ["LQR", "lip_gain", "vertical_gain", "lip_gain_closed_form", "vertical_gain_closed_form"]


def lip_gain(rho: float, omega: float) -> tuple[float, float]:
    """``K = (k_e, k_v)`` of the pendulum's LQR from the Riccati equation: ``u = -(k_e e + k_v e')`` (m)."""
    w2 = omega * omega
    A = np.array([[0.0, 1.0], [w2, 0.0]])
    B = np.array([[0.0], [-w2]])
    P = solve_continuous_are(A, B, rho * np.diag([1.0, 1.0 / w2]), np.eye(1))
    k = (B.T @ P).ravel()
    return float(k[0]), float(k[1])


def lip_gain_closed_form(rho: float, omega: float) -> tuple[float, float]:
    """:func:`lip_gain` in closed form, ``K = -(1 + q) (1, 1 / omega)``, ``q = sqrt(1 + rho)``."""
    q = math.sqrt(1.0 + rho)
    return -(1.0 + q), -(1.0 + q) / omega


def vertical_gain(rho: float, omega: float) -> tuple[float, float]:
    """``K`` of the vertical point mass's LQR from the Riccati equation: ``u = -(k_e e + k_v e')`` (m/s^2)."""
    w2 = omega * omega
    A = np.array([[0.0, 1.0], [0.0, 0.0]])
    B = np.array([[0.0], [1.0]])
    R = np.array([[1.0 / (w2 * w2)]])
    P = solve_continuous_are(A, B, rho * np.diag([1.0, 1.0 / w2]), R)
    k = np.linalg.solve(R, B.T @ P).ravel()
    return float(k[0]), float(k[1])


def vertical_gain_closed_form(rho: float, omega: float) -> tuple[float, float]:
    """:func:`vertical_gain` in closed form, ``(omega^2 sqrt(rho), omega sqrt(rho + 2 sqrt(rho)))``."""
    return omega * omega * math.sqrt(rho), omega * math.sqrt(rho + 2.0 * math.sqrt(rho))


class LQR(ClosedLoopRival):
    """The bounded LQR of the linear inverted pendulum (module docstring), ``rho`` in [1e-3, 1e4]."""

    name = "lqr"
    parameter = "rho"
    unit = "-"
    log_law = True

    @property
    def bounds(self) -> tuple[float, float]:
        return 1e-3, 1e4

    def _vertical_step(self, rho: np.ndarray, h: float, omega: float) -> np.ndarray:
        """``expm((A - B K) h)`` of the vertical closed loop per row (m x 2 x 2), the last one kept
        (a plan steps with one ``h`` and the same rows throughout)."""
        key = (rho.tobytes(), float(h), float(omega))
        memo = getattr(self, "_memo", None)
        if memo is None or memo[0] != key:
            k = np.array([vertical_gain_closed_form(float(r), omega) for r in rho])
            acl = np.zeros((len(rho), 2, 2))
            acl[:, 0, 1], acl[:, 1, 0], acl[:, 1, 1] = 1.0, -k[:, 0], -k[:, 1]
            memo = self._memo = (key, expm(acl * h))
        return memo[1]

    def advance(self, e, v, p, h, omega, lo=None, hi=None):
        rho = np.asarray(p, dtype=float)
        if lo is None:  # the height: the linear closed loop, exact
            M = self._vertical_step(rho, h, omega)
            return M[:, 0, :1] * e + M[:, 0, 1:] * v, M[:, 1, :1] * e + M[:, 1, 1:] * v
        q = np.sqrt(1.0 + rho)[:, None]
        g = 1.0 + q  # u = g xi

        def linear(e, v, d):  # xi decays at q omega, e follows it
            xi = e + v / omega
            ex, ew = np.exp(-q * omega * d), math.exp(-omega * d)
            e1 = e * ew + xi * (ex - ew) / (1.0 - q)  # q > 1 for rho > 0
            return e1, omega * (xi * ex - e1)

        xi = e + v / omega
        if not (np.any(g * xi < lo) or np.any(g * xi > hi)) and np.all(lo <= 0.0) and np.all(hi >= 0.0):
            return linear(e, v, h)
        n = max(1, int(round(h / QP_DT)))
        d = h / n
        ch, sh = math.cosh(omega * d), math.sinh(omega * d)
        for _ in range(n):
            raw = g * (e + v / omega)
            c = np.clip(raw, lo, hi)
            e_l, v_l = linear(e, v, d)
            e_c, v_c = ch * e + (sh / omega) * v + (1.0 - ch) * c, omega * sh * (e - c) + ch * v
            bound = c != raw
            e, v = np.where(bound, e_c, e_l), np.where(bound, v_c, v_l)
        return e, v
