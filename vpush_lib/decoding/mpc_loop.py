"""The MJMPC of eq. (5) as model-predictive control on the point mass: re-solved at every control
step from the current state, the plan's end fixed (``horizon="shrinking"``: it arrives at ``t_f``
after the start) or ``t_f`` ahead of now (``horizon="receding"``).

Without a disturbance the shrinking loop is its first plan (the tail of the unique optimum is the
optimum of the remaining horizon), so it runs one solve. The receding loop without bounds is a
time-invariant linear map (:func:`receding_trajectory`, closed form); with bounds on the position
alone (the decoded height) it runs that map up to each state whose plan would break a bound, and
solves those steps exactly by a small active set (:class:`_PositionBoundedQP`): the decoder's fits
evaluate thousands of such loops. States ``s = [x, xdot, xddot]`` (m, m/s, m/s^2), times in s.
"""

from __future__ import annotations

from collections.abc import Callable
from functools import lru_cache

import numpy as np

from ..errors import ParameterError
from . import mjmpc
from .mjmpc import INF, UNBOUNDED, Bounds, check_state, condensed, dynamics, gram_inverse, horizon_steps, min_norm_gain

__all__ = ["closed_loop", "receding_trajectory", "SquaredErrorBudget"]


def closed_loop(s0, x_f: float, t_f: float, dt: float, duration: float, bounds: Bounds = UNBOUNDED,
                horizon: str = "shrinking", control_dt: float | None = None,
                give_up: Callable[[np.ndarray, int], bool] | None = None) -> np.ndarray | None:
    """Closed-loop MJMPC on the point mass: re-solve every ``control_dt`` from the current state and
    apply the first jerk. Returns the states (M+1 x 3) at ``t = 0, dt, ..., duration``.

    ``horizon="shrinking"``: the plan ends at ``t_f`` after the start, and the state is held at
    ``x_f`` afterwards. ``horizon="receding"``: each plan ends ``t_f`` ahead of now.

    ``give_up(states, k)``: consulted by the receding loop with position bounds (the decoded height)
    once rows ``0..k`` of ``states`` are final; where it returns ``True`` the loop stops and returns
    ``None`` (a least-squares search that already knows this plan cannot be its best,
    :class:`SquaredErrorBudget`). The other loops run to the end.
    """
    if horizon not in ("shrinking", "receding"):
        raise ParameterError(f"horizon must be 'shrinking' or 'receding', got {horizon!r}")
    control_dt = dt if control_dt is None else control_dt
    m = int(round(duration / dt))
    if m < 1:
        raise ParameterError(f"duration={duration} s is shorter than one step dt={dt} s")
    n_tf = horizon_steps(t_f, dt)
    A, B = dynamics(dt)
    out = np.zeros((m + 1, 3))
    s = check_state("initial state s0", s0, bounds)
    out[0] = s
    every = max(1, int(round(control_dt / dt)))
    if (horizon == "receding" and every == 1 and n_tf >= 3 and bounds.active
            and bounds.v == bounds.a == bounds.j == (-INF, INF)):
        return _receding_position_bounded(s, x_f, n_tf, dt, m, bounds, give_up)
    if horizon == "shrinking" and every == 1:
        return _shrinking_rollout(s, x_f, n_tf, dt, m, bounds)
    u_plan: np.ndarray | None = None
    j = 0
    for k in range(m):
        remaining = n_tf - k if horizon == "shrinking" else n_tf
        if remaining <= 0:
            u = 0.0
            s = np.array([x_f, 0.0, 0.0]) if k == n_tf else s
        else:
            if (k % every == 0 and remaining >= 3) or u_plan is None or j >= len(u_plan):
                u_plan = mjmpc.solve(s, x_f, remaining * dt, dt, bounds, warm=False).u  # history-free: the same bits whatever ran before
                j = 0
            u = u_plan[j]
            j += 1
        s = A @ s + B * u
        out[k + 1] = s
    return out


def _shrinking_rollout(s: np.ndarray, x_f: float, n: int, dt: float, m: int, bounds: Bounds) -> np.ndarray:
    """:func:`closed_loop` with the shrinking horizon, re-solved every step: the plan of the first
    step, rolled out. Re-solving eq. (5) from the state the plan itself reaches, to the same final
    time, gives the rest of that plan (the QP is strictly convex with the same bounds at every step,
    so the optimum is unique, and the tail of an optimum is optimal for the remaining horizon: the
    principle of optimality); without a disturbance the re-solves change nothing but rounding
    (``tests/decoding/test_mjmpc.py`` re-solves every step and compares to 1e-9). One solve, not one
    per step of every horizon length (each length its own condensed QP)."""
    A, B = dynamics(dt)
    out = np.zeros((m + 1, 3))
    out[0] = s
    u_plan = mjmpc.solve(s, x_f, n * dt, dt, bounds, warm=False).u
    for k in range(m):
        if k < n:
            s = A @ s + B * u_plan[k]
        elif k == n:
            s = A @ np.array([x_f, 0.0, 0.0])  # held at rest from t_f on, as the re-solving loop does
        else:
            s = A @ s
        out[k + 1] = s
    return out


def _receding_position_bounded(s: np.ndarray, x_f: float, n: int, dt: float, m: int, bounds: Bounds,
                               give_up: Callable[[np.ndarray, int], bool] | None = None) -> np.ndarray | None:
    """:func:`closed_loop` re-solved every step with its plan ``n`` steps ahead and bounds on the
    position only. Where the unbounded plan from the current state keeps them (its positions are
    linear in the state, :func:`_receding_position_maps`) its first jerk is the optimum, and the closed
    loop is the linear map of :func:`receding_trajectory`: it is run :data:`_AHEAD` steps at a time,
    up to the first state whose plan breaks a bound. There :class:`_PositionBoundedQP` finds the
    bounded optimum, from the last step's binding rows shifted by one step (the plan moved on by one),
    and :func:`solve`, cold, where its steps fail. The optimum is unique, so the states are those of
    re-solving eq. (5) exactly at every step (``tests/decoding/test_mjmpc.py``), and none depends on an
    earlier call. ``give_up``: as :func:`closed_loop`'s, asked after each run of the unbounded map and
    each bounded step."""
    A, B = dynamics(dt)
    K, Phi_N, L_s, L_f = _receding_position_maps(n, dt)
    qp = _position_bounded(n, dt)
    lo, hi = bounds.x[0] - _PositionBoundedQP.tol, bounds.x[1] + _PositionBoundedQP.tol  # _within's tolerance
    sf = np.array([x_f, 0.0, 0.0])
    out = np.zeros((m + 1, 3))
    out[0] = s
    guess = None  # the last step's binding rows (plan steps) and whether each is the upper bound
    k = 0
    while k < m:
        if guess is None:  # the unbounded closed loop, _AHEAD steps at once, up to a state whose plan breaks a bound
            powers, rest = _receding_maps(n, dt, _AHEAD + 1)
            j_max = min(_AHEAD, m - k)
            ahead = powers[:j_max + 1] @ s + rest[:j_max + 1] * x_f
            plans = ahead[:j_max] @ L_s.T + L_f * x_f  # each state's plan positions (j_max x N)
            breaks = (plans.min(axis=1) < lo) | (plans.max(axis=1) > hi)
            j = int(np.argmax(breaks)) if breaks.any() else j_max
            out[k + 1:k + j + 1] = ahead[1:j + 1]
            k, s = k + j, ahead[j]
            if give_up is not None and give_up(out, k):
                return None
            if j == j_max:
                continue
            pos = plans[j]
        else:
            pos = L_s @ s + L_f * x_f
            if pos.min() >= lo and pos.max() <= hi:
                guess = None
                continue
            keep = guess[0] >= 1
            guess = (guess[0][keep] - 1, guess[1][keep])
        got = qp.first_jerk(s, sf, bounds.x, pos, guess)
        if got is None:
            u, guess = mjmpc.solve(s, x_f, n * dt, dt, bounds, warm=False).u[0], None
        else:
            u, guess = got[0], got[1:]
        s = A @ s + B * u
        k += 1
        out[k] = s
        if give_up is not None and give_up(out, k):
            return None
    return out


class SquaredErrorBudget:
    """A ``give_up`` for :func:`closed_loop` in a least-squares search (branch and bound): the running sum
    of ``(position - y_i)^2`` (m^2) over the recording's samples ``y`` (every ``ratio``-th state) that
    are final; it gives up once the sum exceeds ``budget`` (m^2), the best plan's so far. A plan's sum
    over a prefix of the samples is at most its whole sum, so a plan given up on is worse than that
    best, and the search's least-squares point is the one it would find without giving up. The
    comparison leaves a relative margin of 1e-9 for the order of the summation."""

    def __init__(self, y: np.ndarray, ratio: int, budget: float):
        self.y = np.asarray(y, dtype=float)
        self.ratio = int(ratio)
        self.limit = float(budget) * (1.0 + 1e-9) + 1e-300
        self.sum = 0.0
        self.done = 0  # samples summed

    def __call__(self, states: np.ndarray, k: int) -> bool:
        upto = min(len(self.y), k // self.ratio + 1)
        if upto > self.done:
            d = states[self.done * self.ratio:(upto - 1) * self.ratio + 1:self.ratio, 0] - self.y[self.done:upto]
            self.sum += float(d @ d)
            self.done = upto
        return self.sum > self.limit


#: Steps of the unbounded closed loop that :func:`_receding_position_bounded` runs at once.
_AHEAD = 32


def _violated_peaks(p: np.ndarray, lo: float, hi: float) -> tuple[np.ndarray, np.ndarray]:
    """The most violating row of each run of consecutive rows of ``p`` above ``hi`` or below ``lo``
    (sorted rows, and whether each is above)."""
    peaks = []  # (row, above); a row is above or below, never both
    for above, excess in ((True, p - hi), (False, lo - p)):
        r = np.flatnonzero(excess > 0)
        if len(r):
            a = 0
            for b in (*(np.flatnonzero(r[1:] - r[:-1] > 1) + 1).tolist(), len(r)):  # runs r[a:b]
                run = r[a:b]
                peaks.append((int(run[excess[run].argmax()]), above))
                a = b
    peaks.sort()
    return np.array([q[0] for q in peaks], dtype=np.intp), np.array([q[1] for q in peaks], dtype=bool)


class _PositionBoundedQP:
    """Eq. (5) over ``N`` steps with bounds on the position alone: ``min 1/2 dt |u|^2`` subject to
    ``lo <= p = L u + F s0 <= hi`` (``L``, ``F``: the position rows of ``Gamma``, ``Phi``) and the
    terminal state ``T u = s_f - Phi_N s0``.

    A guessed active set ``I`` (rows held at the bound they bind) gives the KKT point of
    ``C = [L_I; T]``: ``u = C^T y`` with ``C C^T y = b``; it is the optimum (strictly convex) when
    every ``p`` keeps its bounds and the multipliers have the right signs (``y <= 0`` at an upper
    bound, ``>= 0`` at a lower one). Otherwise a primal-dual step: drop the row whose multiplier is
    most wrong, or, if none is, add the worst row of each run of violated rows. Adding a whole run at
    once would make ``C C^T`` all but singular: consecutive positions of a triple integrator are
    nearly dependent, and the optimum binds one or two of them. Per set, only ``u_0`` (the row of
    ``C^T Q`` for the first jerk), the positions and the multipliers are needed; they are cached."""

    tol = 1e-9
    iterations = 30

    def __init__(self, n: int, dt: float):
        Phi, Gamma = condensed(n, dt)
        self.n = n
        self.L = np.ascontiguousarray(Gamma[0::3])
        self.F = np.ascontiguousarray(Phi[0::3])
        self.T = np.ascontiguousarray(Gamma[-3:])
        self.Phi_N = np.ascontiguousarray(Phi[-3:])
        self.sets: dict[bytes, tuple | None] = {}

    def factor(self, rows: np.ndarray):
        """``(row of C^T Q for u_0, L C^T Q, the multiplier rows of Q, F_I)`` of the set, or ``None``
        when its rows are (nearly) dependent."""
        key = rows.tobytes()
        got = self.sets.get(key, False)
        if got is not False:
            return got
        C = np.vstack([self.L[rows], self.T])
        Q = gram_inverse(C)
        if Q is None:
            got = None
        else:
            P = C.T @ Q
            got = (P[0].copy(), self.L @ P, Q[:len(rows)].copy(), self.F[rows].copy())
        if len(self.sets) < 4096:
            self.sets[key] = got
        return got

    def first_jerk(self, s0: np.ndarray, sf: np.ndarray, x_bounds: tuple[float, float], p_free: np.ndarray,
                   guess: tuple[np.ndarray, np.ndarray] | None):
        """``(u_0, rows, upper)`` of the bounded optimum from ``s0``, or ``None`` if the active-set steps
        fail. ``p_free``: the unbounded plan's positions; ``guess``: a starting active set."""
        x_lo, x_hi = x_bounds
        lo, hi = x_lo - self.tol, x_hi + self.tol
        rows, upper = guess if guess is not None else _violated_peaks(p_free, lo, hi)
        p_s0 = self.F @ s0
        term = sf - self.Phi_N @ s0
        for _ in range(self.iterations):
            if len(rows) + 3 > self.n:
                return None
            fac = self.factor(rows)
            if fac is None:
                return None
            u0_row, LP, Qm, F_I = fac
            rhs = np.concatenate([np.where(upper, x_hi, x_lo) - F_I @ s0, term])
            p = LP @ rhs + p_s0
            wrong = (Qm @ rhs) * np.where(upper, 1.0, -1.0)
            if len(rows) and wrong.max() > 1e-12:
                keep = np.arange(len(rows)) != int(np.argmax(wrong))
                rows, upper = rows[keep], upper[keep]
            elif p.max() > hi or p.min() < lo:
                add, add_upper = _violated_peaks(p, lo, hi)
                rows, upper = np.concatenate([rows, add]), np.concatenate([upper, add_upper])
                order = np.argsort(rows, kind="stable")
                rows, upper = rows[order], upper[order]
            else:
                return float(u0_row @ rhs), rows, upper
        return None


@lru_cache(maxsize=128)
def _position_bounded(n: int, dt: float) -> _PositionBoundedQP:
    return _PositionBoundedQP(n, dt)


@lru_cache(maxsize=256)
def _receding_position_maps(n: int, dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``(K, Phi_N, L_s, L_f)``: the minimum-norm gain, the terminal rows of ``Phi`` and the unbounded
    plan's positions ``L_s s + L_f x_f`` (N) from state ``s`` to rest at ``x_f`` in ``N`` steps."""
    Phi, Gamma = condensed(n, dt)
    K = min_norm_gain(n, dt)
    GK = Gamma @ K
    L_s = (Phi - GK @ Phi[-3:])[0::3].copy()
    L_f = GK[0::3, 0].copy()
    for a in (L_s, L_f):
        a.setflags(write=False)
    return K, Phi[-3:].copy(), L_s, L_f


def receding_trajectory(s0, x_f: float, t_f: float, dt: float, n_samples: int) -> np.ndarray:
    """Unbounded MJMPC re-solved every ``dt`` with its plan ending ``t_f`` ahead of now
    (``closed_loop(horizon="receding")`` without bounds, in closed form): states (n_samples x 3)
    at ``0, dt, ...``.

    Without bounds the first jerk of the plan is linear in the state, ``u = K_0 (s_f - Phi_N s)``
    (:func:`min_norm_gain`), so the closed loop is the time-invariant affine map
    ``s' = (A - B K_0 Phi_N) s + B K_0 s_f``: in continuous time the third-order system
    ``dddx = -(60 (x - x_f) / t_f^3 + 36 xdot / t_f^2 + 9 xddot / t_f)``, which comes to rest at
    ``x_f`` exponentially instead of at a fixed time.
    """
    n = horizon_steps(t_f, dt)
    if n_samples < 1:
        raise ParameterError(f"n_samples must be >= 1, got {n_samples}")
    s = check_state("initial state s0", s0, UNBOUNDED)
    powers, rest = _receding_maps(n, dt, int(n_samples))
    return powers @ s + rest * x_f


@lru_cache(maxsize=512)
def _receding_maps(n: int, dt: float, n_samples: int) -> tuple[np.ndarray, np.ndarray]:
    """``(M^k, sum_{i<k} M^i c)`` for ``k < n_samples`` (shapes n_samples x 3 x 3 and n_samples x 3),
    the closed loop of :func:`receding_trajectory` for ``x_f = 1``."""
    A, B = dynamics(dt)
    k0 = min_norm_gain(n, dt)[0]
    M = A - np.outer(B, k0 @ condensed(n, dt)[0][-3:])
    c = B * float(k0[0])
    powers = np.empty((n_samples, 3, 3))
    rest = np.zeros((n_samples, 3))
    powers[0] = np.eye(3)
    for k in range(1, n_samples):
        powers[k] = M @ powers[k - 1]
        rest[k] = M @ rest[k - 1] + c
    powers.setflags(write=False)
    rest.setflags(write=False)
    return powers, rest
