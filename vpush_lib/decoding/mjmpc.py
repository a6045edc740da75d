"""Minimum-Jerk Model-Predictive Control of a point-mass CoM, eq. (5) of the paper.

Per axis (sagittal ``x`` or vertical ``z``) the CoM is a triple integrator, ``d^3x/dt^3 = u``. With
the jerk held constant over each step of length ``dt`` (zero-order hold), the state
``s = [x, xdot, xddot]`` evolves as ``s_{k+1} = A s_k + B u_k`` with

    A = [[1, dt, dt^2/2], [0, 1, dt], [0, 0, 1]],   B = [dt^3/6, dt^2/2, dt].

Eq. (5), discretised over ``N = round(t_f / dt)`` steps:

    min_u  1/2 sum_k u_k^2 dt
    s.t.   s_0 = s_init,  s_N = s_f = [x_f, 0, 0],
           [x_min, v_min, a_min] <= s_k <= [x_max, v_max, a_max],  |u_k| <= j_max.

Two solvers return the same solution (tested to 1e-6):

* :class:`CvxpyMJMPC`: the readable CVXPY formulation, compiled once with parameters;
* :func:`solve` (the fast path): the condensed QP in ``u`` alone (``s = Phi s_0 + Gamma u``). The
  minimum-norm solution of the terminal equality is tried first, a closed form; if it breaks a
  bound, the dense active-set solver DAQP solves the QP, warm-started from the last active set.

:mod:`vpush_lib.decoding.mpc_loop` runs it as MPC (re-solved at every control step).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from ..errors import MJMPCInfeasible, ParameterError

__all__ = ["INF", "MJMPCInfeasible", "Bounds", "UNBOUNDED", "dynamics", "condensed", "receding_feedback",
           "horizon_steps", "check_state", "min_norm_gain", "gram_inverse", "Solution", "solve", "CvxpyMJMPC", "quintic",
           "trajectory"]

INF = 1e9


@dataclass(frozen=True)
class Bounds:
    """Box bounds of eq. (5) on position (m), velocity (m/s), acceleration (m/s^2) and jerk (m/s^3)."""

    x: tuple[float, float] = (-INF, INF)
    v: tuple[float, float] = (-INF, INF)
    a: tuple[float, float] = (-INF, INF)
    j: tuple[float, float] = (-INF, INF)

    def __post_init__(self) -> None:
        for name in ("x", "v", "a", "j"):
            lo, hi = getattr(self, name)
            if not (lo <= hi) or math.isnan(lo) or math.isnan(hi):
                raise ParameterError(f"Bounds.{name}=({lo}, {hi}): lower bound must be <= upper bound")
        active = any(abs(b) < INF for name in ("x", "v", "a", "j") for b in getattr(self, name))
        object.__setattr__(self, "_active", active)
        object.__setattr__(self, "_lo", (self.x[0], self.v[0], self.a[0]))
        object.__setattr__(self, "_hi", (self.x[1], self.v[1], self.a[1]))

    def lower(self) -> np.ndarray:
        return np.array([self.x[0], self.v[0], self.a[0]])

    def upper(self) -> np.ndarray:
        return np.array([self.x[1], self.v[1], self.a[1]])

    @property
    def active(self) -> bool:
        """Whether any bound is finite."""
        return self._active


UNBOUNDED = Bounds()
_STATE = ("position", "velocity", "acceleration")


def dynamics(dt: float) -> tuple[np.ndarray, np.ndarray]:
    """ZOH triple integrator ``(A, B)`` for step ``dt`` (s)."""
    A = np.array([[1.0, dt, dt * dt / 2], [0.0, 1.0, dt], [0.0, 0.0, 1.0]])
    B = np.array([dt ** 3 / 6, dt * dt / 2, dt])
    return A, B


@lru_cache(maxsize=256)
def condensed(n: int, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """``(Phi, Gamma)`` with the stacked states ``s_1..s_N = Phi s_0 + Gamma u`` (shapes 3N x 3, 3N x N)."""
    A, B = dynamics(dt)
    Phi = np.zeros((3 * n, 3))
    Gamma = np.zeros((3 * n, n))
    Ak = np.eye(3)
    AkB = [B]
    for k in range(n):
        Ak = A @ Ak
        Phi[3 * k:3 * k + 3] = Ak
        if k > 0:
            AkB.append(A @ AkB[-1])
    for k in range(n):  # s_{k+1} = sum_{i<=k} A^{k-i} B u_i
        for i in range(k + 1):
            Gamma[3 * k:3 * k + 3, i] = AkB[k - i]
    Phi.setflags(write=False)
    Gamma.setflags(write=False)
    return Phi, Gamma


@lru_cache(maxsize=256)
def min_norm_gain(n: int, dt: float) -> np.ndarray:
    """``K`` (N x 3) with ``u = K (s_f - Phi_N s0)``: the minimum-norm jerk meeting the terminal state."""
    G = condensed(n, dt)[1][-3:]
    K = G.T @ np.linalg.inv(G @ G.T) if n >= 3 else np.linalg.pinv(G)
    K.setflags(write=False)
    return K


def receding_feedback(t_f: float, dt: float) -> tuple[np.ndarray, float]:
    """``(k, k_f)`` with the first jerk of the unbounded plan to rest at ``x_f`` within ``t_f``,
    ``u = k_f x_f - k . s``: the receding-horizon MJMPC as a linear state feedback (jerk in m/s^3
    for ``s = [x, xdot, xddot]``). ``k_f = k[0]``: at rest on the target the jerk is zero."""
    n = horizon_steps(t_f, dt)
    k0 = min_norm_gain(n, dt)[0]
    k = k0 @ condensed(n, dt)[0][-3:]
    return k, float(k0[0])


def horizon_steps(t_f: float, dt: float) -> int:
    """``N = round(t_f / dt)``, validated (at least one step)."""
    if not (math.isfinite(t_f) and t_f > 0):
        raise ParameterError(f"t_f must be a finite time > 0 s, got {t_f!r}")
    if not (math.isfinite(dt) and dt > 0):
        raise ParameterError(f"dt must be a finite time step > 0 s, got {dt!r}")
    n = int(round(t_f / dt))
    if n < 1:
        raise ParameterError(f"horizon t_f={t_f} s is shorter than one step dt={dt} s")
    return n


def check_state(name: str, s: np.ndarray, bounds: Bounds) -> np.ndarray:
    s = np.asarray(s, dtype=float).reshape(-1)
    if s.shape != (3,):
        raise ParameterError(f"{name} must be [position, velocity, acceleration], got shape {s.shape}")
    if not (math.isfinite(s[0]) and math.isfinite(s[1]) and math.isfinite(s[2])):
        raise ParameterError(f"{name}={s.tolist()} is not finite")
    if not bounds.active:
        return s
    lo, hi = bounds._lo, bounds._hi
    for i in range(3):
        if not (lo[i] - 1e-6 <= s[i] <= hi[i] + 1e-6):
            raise MJMPCInfeasible(f"{name} {_STATE[i]}={s[i]:.6g} is outside its bound [{lo[i]:.6g}, {hi[i]:.6g}]")
    return s


@dataclass
class Solution:
    """An MJMPC plan: jerk ``u`` (N), states ``s`` (N+1 x 3) at times ``t`` (N+1), cost ``J``."""

    u: np.ndarray
    s: np.ndarray
    t: np.ndarray
    cost: float
    active_set: np.ndarray | None = None


class _Warm:
    """Last active set per problem size, for DAQP warm starts."""

    sense: dict[tuple[int, float], np.ndarray] = {}


class _BoundedQP:
    """The bounded QP of one ``(N, dt, bounds)``, prebuilt: the rows ``R u + F s0`` (4N: the jerks
    ``u_0..u_{N-1}``, then the states ``s_1..s_N``, 3 rows each, the last 3 the terminal equality),
    their bounds with the tolerance folded in, and the small KKT factorisation of each active set met.

    For an active set (binding rows at the bound they bind, plus the terminal rows) ``C u = b`` with
    ``H = dt I``: ``u = C^T y``, ``C C^T y = b``, multipliers ``lambda = -dt y``; an upper bound needs
    ``y <= 0``, a lower one ``y >= 0``. ``P = C^T (C C^T)^-1`` and ``Q = (C C^T)^-1`` depend on the set
    alone, so a warm start costs two products."""

    tol = 1e-9

    def __init__(self, n: int, dt: float, b: Bounds):
        Phi, Gamma = condensed(n, dt)
        self.n = n
        self.R = np.vstack([np.eye(n), Gamma])
        self.F = np.vstack([np.zeros((n, 3)), Phi])
        lo = np.concatenate([np.full(n, b.j[0], dtype=float), np.tile(b.lower(), n)]).astype(float)
        hi = np.concatenate([np.full(n, b.j[1], dtype=float), np.tile(b.upper(), n)]).astype(float)
        lo[-3:], hi[-3:] = -np.inf, np.inf  # the terminal rows: equalities, checked on their own
        self.lo, self.hi = lo, hi
        self.lo_t, self.hi_t = lo - self.tol, hi + self.tol
        self.term = np.arange(4 * n - 3, 4 * n)
        self.sets: dict[bytes, tuple | None] = {}
        self.last: tuple | None = None  # the active set of the last solution

    def factor(self, idx: np.ndarray, upper: np.ndarray):
        key = idx.tobytes() + upper.tobytes()
        got = self.sets.get(key, False)
        if got is not False:
            return got
        rows = np.concatenate([idx, self.term])
        C = self.R[rows]
        Q = gram_inverse(C)
        if Q is None:
            got = None  # rows (nearly) dependent: DAQP decides
        else:
            got = (idx, upper, C.T @ Q, Q, self.F[rows], np.where(upper, self.hi[idx], self.lo[idx]),
                   np.where(upper, 1.0, -1.0), len(idx))
        if len(self.sets) < 512:
            self.sets[key] = got
        return got

    def try_set(self, fac, s0: np.ndarray, sf: np.ndarray):
        """``(u, w, ok, wrong)``: the KKT point of the set ``fac``, the rows ``w = R u + F s0``,
        whether it is the optimum, and which of its bounds have multipliers of the wrong sign."""
        idx, upper, P, Q, F_act, bvals, sgn, k = fac
        rhs = np.concatenate([bvals, sf])
        rhs -= F_act @ s0
        u = P @ rhs
        w = self.R @ u
        w += self.F @ s0
        wrong = (Q[:k] @ rhs) * sgn > 1e-12 if k else None
        ok = (not (w < self.lo_t).any() and not (w > self.hi_t).any() and (k == 0 or not wrong.any())
              and float(np.abs(w[-3:] - sf).max()) <= self.tol)
        return u, w, ok, wrong

    def solve(self, u_free: np.ndarray, s0: np.ndarray, sf: np.ndarray, warm: bool, iterations: int = 8):
        """The optimum ``(u, w, active rows)`` from the last active set (``warm``) or the rows the free
        optimum ``u_free`` breaks, refined by primal-dual active-set steps; ``None`` if that fails."""
        if warm and self.last is not None:
            fac = self.last
        else:
            w = self.R @ u_free + self.F @ s0
            up, dn = w > self.hi_t, w < self.lo_t
            idx = np.flatnonzero(up | dn)
            fac = self.factor(idx, up[idx])
        for _ in range(iterations):
            if fac is None:
                return None
            u, w, ok, wrong = self.try_set(fac, s0, sf)
            if ok:
                self.last = fac
                return u, w, fac[0]
            idx, upper = fac[0], fac[1]
            keep = ~wrong if wrong is not None else np.ones(0, dtype=bool)
            up, dn = w > self.hi_t, w < self.lo_t
            bad = np.flatnonzero(up | dn)
            idx_new = np.concatenate([idx[keep], bad])
            upper_new = np.concatenate([upper[keep], up[bad]])
            order = np.argsort(idx_new, kind="stable")
            if len(idx_new) + 3 > self.n:  # more rows than unknowns: leave it to DAQP
                return None
            fac = self.factor(idx_new[order], upper_new[order])
        return None


def gram_inverse(C: np.ndarray) -> np.ndarray | None:
    """``(C C^T)^-1`` of an active set's rows ``C``, or ``None`` where they are (nearly) dependent: no
    inverse, or one that gives back the identity worse than 1e-8."""
    G = C @ C.T
    try:
        Q = np.linalg.inv(G)
    except np.linalg.LinAlgError:
        return None
    if not np.all(np.isfinite(Q)) or np.abs(G @ Q - np.eye(len(G))).max() > 1e-8:
        return None
    return Q


@lru_cache(maxsize=64)
def _bounded(n: int, dt: float, bounds: Bounds) -> _BoundedQP:
    return _BoundedQP(n, dt, bounds)


def solve(s0, x_f: float, t_f: float, dt: float, bounds: Bounds = UNBOUNDED, warm: bool = True,
          s_f=None) -> Solution:
    """Fast path of eq. (5): condensed QP in the jerk sequence.

    Without bounds, or when the unconstrained optimum keeps them, the minimum-norm jerk meeting the
    terminal state is the solution (a closed form). With bounds, the rows that bind are guessed (the
    last active set of this horizon, step and bounds when ``warm``, tried first; else the rows the
    free optimum breaks) and refined by a few primal-dual active-set steps on the small KKT system of
    those rows alone (:class:`_BoundedQP`): a guess that is primal feasible with multipliers of the
    right signs is the optimum (the QP is strictly convex). When the guess fails, DAQP solves the
    full QP (warm-started from the last active set).

    Args:
        s0: initial ``[x0, xdot0, xddot0]``. x_f: final position (final velocity and
        acceleration are 0 unless ``s_f`` gives all three). t_f: final time (s). dt: step (s).
    Raises:
        ValueError: ``t_f <= 0``, horizon shorter than one step, non-finite state.
        MJMPCInfeasible: a state outside its bound, or no trajectory within the bounds.
    """
    n = horizon_steps(t_f, dt)
    s0 = check_state("initial state s0", s0, bounds)
    sf = check_state("final state s_f", [x_f, 0.0, 0.0] if s_f is None else s_f, bounds)
    Phi, Gamma = condensed(n, dt)
    qp = _bounded(n, dt, bounds) if bounds.active and n >= 3 else None
    if qp is not None and warm and qp.last is not None and qp.last[-1] > 0:
        # the last solution had binding rows: try its active set first (two products)
        u, w, ok, _ = qp.try_set(qp.last, s0, sf)
        if ok:
            return _solution(n, dt, s0, u, w[n:], qp.last[0])
    # terminal equality: Gamma_N u = s_f - Phi_N s0
    # minimum-norm u, the unconstrained optimum (least squares when N < 3 cannot reach s_f exactly)
    u = min_norm_gain(n, dt) @ (sf - Phi[-3:] @ s0)
    states = np.empty((n + 1, 3))
    states[0] = s0
    states[1:] = (Phi @ s0 + Gamma @ u).reshape(n, 3)
    active = None
    if bounds.active and not _within(states[1:], u, bounds):
        got = qp.solve(u, s0, sf, warm) if qp is not None else None
        if got is not None:
            return _solution(n, dt, s0, got[0], got[1][n:], got[2])
        u, active = _solve_qp(n, dt, s0, sf, Phi, Gamma, bounds, warm)
        states[1:] = (Phi @ s0 + Gamma @ u).reshape(n, 3)
    elif qp is not None:
        qp.last = None
    return Solution(u=u, s=states, t=_times(n, dt), cost=0.5 * float(u @ u) * dt, active_set=active)


def _solution(n: int, dt: float, s0: np.ndarray, u: np.ndarray, w_states: np.ndarray, idx: np.ndarray) -> Solution:
    """A bounded solution from the active-set path: ``w_states`` the stacked ``s_1..s_N``."""
    states = np.empty((n + 1, 3))
    states[0] = s0
    states[1:] = w_states.reshape(n, 3)
    sense = np.zeros(4 * n, dtype=np.int32)
    sense[idx] = 1
    return Solution(u=u, s=states, t=_times(n, dt), cost=0.5 * float(u @ u) * dt, active_set=sense)


@lru_cache(maxsize=256)
def _times(n: int, dt: float) -> np.ndarray:
    t = np.arange(n + 1) * dt
    t.setflags(write=False)
    return t


def _within(s: np.ndarray, u: np.ndarray, b: Bounds, tol: float = 1e-9) -> bool:
    return bool(np.all(s >= b.lower() - tol) and np.all(s <= b.upper() + tol)
                and np.all(u >= b.j[0] - tol) and np.all(u <= b.j[1] + tol))


def _solve_qp(n, dt, s0, sf, Phi, Gamma, b: Bounds, warm: bool):
    import daqp

    free = Phi[:-3] @ s0
    lo = np.tile(b.lower(), n - 1) - free
    hi = np.tile(b.upper(), n - 1) - free
    d = sf - Phi[-3:] @ s0
    A = np.vstack([Gamma[:-3], Gamma[-3:]])
    bl = np.concatenate([np.full(n, b.j[0]), lo, d])
    bu = np.concatenate([np.full(n, b.j[1]), hi, d])
    bl = np.maximum(bl, -INF)
    bu = np.minimum(bu, INF)
    key = (n, dt)
    sense = np.zeros(len(bl), dtype=np.int32)
    sense[-3:] = 5
    if warm and key in _Warm.sense and len(_Warm.sense[key]) == len(sense):
        sense = _Warm.sense[key].copy()
        sense[-3:] = 5
    H = np.eye(n) * dt
    x, _, flag, info = daqp.solve(H, np.zeros(n), A, bu, bl, sense)
    if flag < 1:
        raise MJMPCInfeasible(
            f"no minimum-jerk trajectory reaches x_f={sf[0]:.4g} m in t_f={n * dt:.4g} s from "
            f"state {np.round(s0, 4).tolist()} within the bounds {b} (DAQP exit flag {flag})")
    lam = np.asarray(info["lam"])
    new_sense = np.zeros(len(bl), dtype=np.int32)
    new_sense[np.abs(lam) > 1e-12] = 1
    _Warm.sense[key] = new_sense
    u = np.asarray(x)
    if n >= 3:  # the small-KKT guess of the next solve: DAQP's binding rows at the bound they bind
        qp = _bounded(n, dt, b)
        act = np.flatnonzero(new_sense[:-3])
        z = A @ u
        qp.last = qp.factor(act, np.abs(z[act - n] - bu[act]) <= np.abs(z[act - n] - bl[act]) if len(act) else
                            np.zeros(0, dtype=bool))
    return u, new_sense


class CvxpyMJMPC:
    """Eq. (5) in CVXPY, the readable reference; compiled once, ``s0`` and ``x_f`` are parameters."""

    def __init__(self, t_f: float, dt: float, bounds: Bounds = UNBOUNDED):
        import cvxpy as cp

        n = horizon_steps(t_f, dt)
        A, B = dynamics(dt)
        self.n, self.dt, self.bounds = n, dt, bounds
        self.s0 = cp.Parameter(3, name="s0")
        self.sf = cp.Parameter(3, name="s_f")
        self.u = cp.Variable(n, name="jerk")
        self.s = cp.Variable((n + 1, 3), name="state")
        cons = [self.s[0] == self.s0, self.s[n] == self.sf]
        cons += [self.s[k + 1] == A @ self.s[k] + B * self.u[k] for k in range(n)]
        lo, hi = bounds.lower(), bounds.upper()
        for i in range(3):
            if lo[i] > -INF:
                cons.append(self.s[1:n, i] >= lo[i])
            if hi[i] < INF:
                cons.append(self.s[1:n, i] <= hi[i])
        if bounds.j[0] > -INF:
            cons.append(self.u >= bounds.j[0])
        if bounds.j[1] < INF:
            cons.append(self.u <= bounds.j[1])
        self.problem = cp.Problem(cp.Minimize(0.5 * dt * cp.sum_squares(self.u)), cons)

    def solve(self, s0, x_f: float, s_f=None) -> Solution:
        """Solve for one initial state and target; raises :class:`MJMPCInfeasible` if infeasible."""
        import cvxpy as cp

        self.s0.value = check_state("initial state s0", s0, self.bounds)
        self.sf.value = check_state("final state s_f", [x_f, 0.0, 0.0] if s_f is None else s_f, self.bounds)
        self.problem.solve(solver=cp.CLARABEL, tol_gap_abs=1e-12, tol_gap_rel=1e-12, tol_feas=1e-12)
        if self.problem.status not in ("optimal", "optimal_inaccurate"):
            raise MJMPCInfeasible(f"CVXPY status {self.problem.status} for s0={self.s0.value.tolist()}, "
                                  f"x_f={x_f}, bounds {self.bounds}")
        return Solution(u=np.asarray(self.u.value), s=np.asarray(self.s.value),
                        t=np.arange(self.n + 1) * self.dt, cost=float(self.problem.value))


def quintic(s0, s_f, t_f: float, t: np.ndarray) -> np.ndarray:
    """Closed-form minimum-jerk trajectory (the quintic of Flash & Hogan 1985) through the boundary
    states ``s0`` and ``s_f`` at ``t = 0`` and ``t = t_f``; returns position, velocity, acceleration (len(t) x 3)."""
    x0, v0, a0 = s0
    x1, v1, a1 = s_f
    T = t_f
    M = np.array([[T ** 3, T ** 4, T ** 5], [3 * T ** 2, 4 * T ** 3, 5 * T ** 4], [6 * T, 12 * T ** 2, 20 * T ** 3]])
    rhs = np.array([x1 - (x0 + v0 * T + a0 * T ** 2 / 2), v1 - (v0 + a0 * T), a1 - a0])
    c3, c4, c5 = np.linalg.solve(M, rhs)
    t = np.asarray(t, dtype=float)
    x = x0 + v0 * t + a0 / 2 * t ** 2 + c3 * t ** 3 + c4 * t ** 4 + c5 * t ** 5
    v = v0 + a0 * t + 3 * c3 * t ** 2 + 4 * c4 * t ** 3 + 5 * c5 * t ** 4
    a = a0 + 6 * c3 * t + 12 * c4 * t ** 2 + 20 * c5 * t ** 3
    return np.stack([x, v, a], axis=1)


def trajectory(s0, x_f: float, t_f: float, dt: float, n_samples: int, bounds: Bounds = UNBOUNDED) -> np.ndarray:
    """The MJMPC position/velocity/acceleration at ``n_samples`` times ``0, dt, ...``: the plan until
    ``t_f``, then rest at ``x_f``. Without disturbances this equals :func:`closed_loop` with the
    shrinking horizon (Bellman's principle), at the cost of one solve."""
    sol = solve(s0, x_f, t_f, dt, bounds)
    if n_samples <= len(sol.s):
        return sol.s[:n_samples]
    rest = np.tile([x_f, 0.0, 0.0], (n_samples - len(sol.s), 1))
    return np.vstack([sol.s, rest])
