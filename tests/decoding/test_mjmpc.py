"""MJMPC, eq. (5): quintic without bounds, boundary conditions, bounds, CVXPY = fast path, errors."""

import numpy as np
import pytest

from vpush_lib.decoding import mjmpc
from vpush_lib.decoding.mpc_loop import closed_loop, receding_trajectory

S0 = np.array([0.0, 0.5, 0.0])


def test_unbounded_equals_closed_form_quintic():
    for dt in (0.004, 0.002, 0.001):
        sol = mjmpc.solve(S0, 0.1, 1.0, dt)
        q = mjmpc.quintic(S0, [0.1, 0, 0], 1.0, sol.t)
        err = np.abs(sol.s - q).max(axis=0)
        # the ZOH's own error, O(dt^2): 5.1e-8 m and 2.8e-7 m/s at 1 ms here; the bounds are twice that,
        # so a wrong input matrix (B[0] = dt^3 / 2: 4.2e-7 m at 1 ms) fails
        assert err[0] < 1e-7 * (dt / 0.001) ** 2
        assert err[1] < 6e-7 * (dt / 0.001) ** 2


def test_boundary_conditions_hold():
    sol = mjmpc.solve([0.02, -0.3, 1.0], 0.25, 0.8, 0.02)
    np.testing.assert_allclose(sol.s[0], [0.02, -0.3, 1.0])
    np.testing.assert_allclose(sol.s[-1], [0.25, 0.0, 0.0], atol=1e-10)
    assert len(sol.u) == 40 and sol.t[-1] == pytest.approx(0.8)


BOUNDS = mjmpc.Bounds(x=(-1.0, 0.12), v=(-1.0, 0.6), a=(-3.0, 3.0), j=(-40.0, 40.0))


def test_bounds_hold_and_are_active():
    free = mjmpc.solve(S0, 0.1, 1.0, 0.02)
    assert free.s[:, 0].max() > 0.12  # the free solution overshoots the bound
    sol = mjmpc.solve(S0, 0.1, 1.0, 0.02, BOUNDS)
    assert sol.s[:, 0].max() <= 0.12 + 1e-7
    assert np.all(np.abs(sol.s[:, 2]) <= 3 + 1e-7) and np.all(np.abs(sol.u) <= 40 + 1e-7)
    np.testing.assert_allclose(sol.s[-1], [0.1, 0, 0], atol=1e-7)
    assert sol.cost > free.cost


@pytest.mark.parametrize("bounds", [mjmpc.UNBOUNDED, BOUNDS])
def test_cvxpy_reference_equals_fast_path(bounds):
    fast = mjmpc.solve(S0, 0.1, 1.0, 0.02, bounds)
    ref = mjmpc.CvxpyMJMPC(1.0, 0.02, bounds)
    slow = ref.solve(S0, 0.1)
    np.testing.assert_allclose(fast.u, slow.u, atol=1e-6)
    np.testing.assert_allclose(fast.s, slow.s, atol=1e-6)
    again = ref.solve([0.01, 0.2, 0.0], 0.05)  # parameters: compiled once, solved again
    np.testing.assert_allclose(again.s, mjmpc.solve([0.01, 0.2, 0.0], 0.05, 1.0, 0.02, bounds).s, atol=1e-6)


def test_closed_loop_reproduces_the_plan():
    plan = mjmpc.solve(S0, 0.1, 1.0, 0.02)
    cl = closed_loop(S0, 0.1, 1.0, 0.02, duration=1.4)
    np.testing.assert_allclose(cl[:51], plan.s, atol=1e-9)
    np.testing.assert_allclose(cl[51:], np.tile([0.1, 0, 0], (20, 1)), atol=1e-9)
    rec = closed_loop(S0, 0.1, 0.5, 0.02, duration=4.0, horizon="receding")
    assert abs(rec[-1, 0] - 0.1) < 1e-3  # the receding horizon converges to x_f


def test_trajectory_rests_after_t_f():
    tr = mjmpc.trajectory(S0, 0.1, 0.5, 0.04, 30)
    assert tr.shape == (30, 3) and np.allclose(tr[13:], [0.1, 0, 0])


@pytest.mark.parametrize("args, match", [
    (dict(t_f=0.0), "t_f"), (dict(t_f=-1.0), "t_f"), (dict(t_f=0.001), "shorter than one step"),
    (dict(s0=[np.nan, 0, 0]), "not finite"), (dict(dt=0.0), "dt"),
])
def test_bad_input_is_rejected(args, match):
    kw = dict(s0=S0, x_f=0.1, t_f=1.0, dt=0.02) | args
    with pytest.raises(ValueError, match=match):
        mjmpc.solve(**kw)


def test_infeasible_bounds_name_bound_and_state():
    with pytest.raises(mjmpc.MJMPCInfeasible, match="initial state s0 velocity"):
        mjmpc.solve([0, 2.0, 0], 0.1, 1.0, 0.02, BOUNDS)
    with pytest.raises(mjmpc.MJMPCInfeasible, match="final state s_f position"):
        mjmpc.solve(S0, 0.5, 1.0, 0.02, BOUNDS)
    tight = mjmpc.Bounds(j=(-1.0, 1.0))
    with pytest.raises(mjmpc.MJMPCInfeasible, match="no minimum-jerk trajectory"):
        mjmpc.solve(S0, 0.1, 0.3, 0.02, tight)
    with pytest.raises(ValueError, match="Bounds.x"):
        mjmpc.Bounds(x=(1.0, -1.0))


def test_receding_closed_form_equals_the_re_solved_closed_loop():
    s0 = [0.02, 0.4, -1.0]
    closed_form = receding_trajectory(s0, 0.05, 0.6, 0.04, 60)
    re_solved = closed_loop(s0, 0.05, 0.6, 0.04, 59 * 0.04, horizon="receding")
    np.testing.assert_allclose(closed_form, re_solved, atol=1e-12)
    np.testing.assert_allclose(closed_form[-1], [0.05, 0.0, 0.0], atol=1e-4)  # rests at x_f
    with pytest.raises(ValueError, match="t_f"):
        receding_trajectory(s0, 0.05, 0.0, 0.04, 10)


def _count_calls(monkeypatch, name: str) -> dict:
    """Count the calls of ``mjmpc.<name>`` (still called) in the returned ``{"calls": n}``."""
    calls, real = {"calls": 0}, getattr(mjmpc, name)

    def counting(*a, **k):
        calls["calls"] += 1
        return real(*a, **k)

    monkeypatch.setattr(mjmpc, name, counting)
    return calls


def _exact_first_jerk(s, x_f, n, dt, bounds):
    """Eq. (5) with position bounds, solved by DAQP cold with a 1e-12 primal tolerance (its default,
    1e-6, lets a plan cross the bound by ~1e-7 and bind a neighbouring step): the reference."""
    import daqp

    Phi, Gamma = mjmpc.condensed(n, dt)
    L, F = Gamma[0::3][:-1], Phi[0::3][:-1] @ s  # positions s_1..s_{N-1}; s_N is the terminal state
    d = np.array([x_f, 0.0, 0.0]) - Phi[-3:] @ s
    A = np.vstack([L, Gamma[-3:]])
    lo = np.concatenate([bounds.x[0] - F, d])
    hi = np.concatenate([bounds.x[1] - F, d])
    sense = np.zeros(len(lo), dtype=np.int32)
    sense[-3:] = 5  # equalities
    u, _, flag, _ = daqp.solve(np.eye(n) * dt, np.zeros(n), A, hi, lo, sense, primal_tol=1e-12)
    assert flag >= 1
    return float(u[0])


def test_the_position_bounded_receding_loop_takes_the_exact_jerks_of_a_re_solve_every_step(monkeypatch):
    """closed_loop(horizon="receding") with bounds on the position only: the states of re-solving eq. (5)
    exactly at every step (to 1e-9 m), on states whose plans overshoot the bound over many steps (the
    decoded height of a hopping policy: the QP steps), and that do not. The active-set steps converge
    alone: the general solver (with DAQP) is never called."""
    rng = np.random.default_rng(3)
    bounds = mjmpc.Bounds(x=(0.85, 1.2))
    dt, steps, qp_steps = 0.02, 100, 0
    A, B = mjmpc.dynamics(dt)
    real_solve = mjmpc.solve
    general = _count_calls(monkeypatch, "solve")
    for case in range(18):
        if case >= 16:  # two starts of the shipped policy's height after a push (trials 644, 764, rounded)
            s0, t_f = [np.array([1.0918, 0.3107, 4.6539]), np.array([1.092, 0.2823, 3.5157])][case - 16], [1.5, 2.0][case - 16]
        elif case % 2:  # starts high and rising, long horizons: runs of the free plan above 1.2 m
            s0 = np.array([rng.uniform(1.1, 1.18), rng.uniform(0.2, 0.6), rng.uniform(-2.0, 2.0)])
            t_f = float(rng.choice([1.6, 2.0, 2.4]))
        else:
            s0 = np.array([rng.uniform(1.0, 1.15), rng.uniform(-0.3, 0.6), rng.uniform(-2.0, 2.0)])
            t_f = float(rng.choice([0.3, 0.8, 1.6, 2.4]))
        n = mjmpc.horizon_steps(t_f, dt)
        fast = closed_loop(s0, 1.05, t_f, dt, steps * dt, bounds, horizon="receding")
        s, exact = s0.copy(), [s0.copy()]
        for _ in range(steps):
            free = real_solve(s, 1.05, t_f, dt)  # unbounded: the closed form
            binds = free.s[:, 0].max() > 1.2 + 1e-9 or free.s[:, 0].min() < 0.85 - 1e-9
            qp_steps += binds
            u = _exact_first_jerk(s, 1.05, n, dt, bounds) if binds else free.u[0]
            s = A @ s + B * u
            exact.append(s)
        np.testing.assert_allclose(fast, np.array(exact), atol=1e-9)
    assert qp_steps > 100  # many plans bind
    assert general["calls"] == 0


def test_the_shrinking_loop_is_the_re_solved_loop():
    """closed_loop(horizon="shrinking"), one plan rolled out, gives the states of re-solving eq. (5)
    at every step to the same final time (to 1e-9 m), with position bounds that bind (a height that
    overshoots its bound) and without, for horizons shorter and longer than the run."""
    rng = np.random.default_rng(5)
    dt, steps = 0.02, 90
    A, B = mjmpc.dynamics(dt)
    binding = 0
    for case in range(12):
        bounds = mjmpc.Bounds(x=(0.85, 1.2)) if case % 3 else mjmpc.UNBOUNDED
        if case % 2:  # high and rising: the free plan runs above 1.2 m
            s0 = np.array([rng.uniform(1.1, 1.18), rng.uniform(0.2, 0.6), rng.uniform(-2.0, 2.0)])
        else:
            s0 = np.array([rng.uniform(1.0, 1.15), rng.uniform(-0.3, 0.6), rng.uniform(-2.0, 2.0)])
        t_f = float(rng.choice([0.3, 0.8, 1.6, 2.4]))
        n = mjmpc.horizon_steps(t_f, dt)
        fast = closed_loop(s0, 1.05, t_f, dt, steps * dt, bounds, horizon="shrinking")
        s, exact, plan, j = s0.copy(), [s0.copy()], None, 0
        for k in range(steps):
            remaining = n - k
            if remaining <= 0:
                u, s = 0.0, (np.array([1.05, 0.0, 0.0]) if k == n else s)
            else:
                if remaining >= 3 or plan is None:
                    sol = mjmpc.solve(s, 1.05, remaining * dt, dt, bounds, warm=False)
                    plan, j = sol.u, 0
                    binding += k == 0 and sol.active_set is not None and bool(np.any(sol.active_set))
                u, j = plan[j], j + 1
            s = A @ s + B * u
            exact.append(s)
        np.testing.assert_allclose(fast, np.array(exact), atol=1e-9)
    assert binding >= 2  # some plans press on the bound


def test_active_set_path_equals_cvxpy_on_random_bounded_cases(monkeypatch):
    """The small-KKT active-set path (warm from the last active set, or refined from the rows the free
    optimum breaks) and its DAQP fallback give CVXPY's solution to 1e-6 on random bounded problems
    (velocity and position bounds just inside the free optimum, several horizons, solved in an
    interleaved order; cases with the jerk near its bound, all but infeasible, left out); most binding
    cases never reach DAQP."""
    calls = _count_calls(monkeypatch, "_solve_qp")
    rng = np.random.default_rng(22)
    refs, binding = {}, 0
    for _ in range(30):
        n, dt = int(rng.choice([20, 35, 50])), 0.02
        s0 = np.array([rng.uniform(-0.05, 0.05), rng.uniform(0.0, 0.3), rng.uniform(-1, 1)])
        x_f = float(rng.uniform(0.05, 0.3))
        peak = mjmpc.solve(s0, x_f, n * dt, dt).s.max(axis=0)  # bounds just inside the free optimum
        x_max = round(max(x_f + 0.01, float(rng.uniform(0.9, 1.05)) * peak[0]), 2)
        v_max = round(max(s0[1] + 0.02, float(rng.uniform(0.75, 1.05)) * peak[1]), 2)
        b = mjmpc.Bounds(x=(-1.0, x_max), v=(-1.0, v_max), a=(-3.0, 3.0), j=(-40.0, 40.0))
        ref = refs.setdefault((n, b), mjmpc.CvxpyMJMPC(n * dt, dt, b))
        try:
            slow = ref.solve(s0, x_f)
        except mjmpc.MJMPCInfeasible:
            continue
        if np.abs(slow.u).max() > 0.9 * 40.0:  # all but infeasible: DAQP alone is off by 1e-2
            continue
        u_scale = max(1.0, float(np.abs(slow.u).max()))  # jerks of 15 m/s^3 on a chattering plateau: 1e-6 relative
        free = mjmpc.solve(s0, x_f, n * dt, dt)
        binding += not (np.all((b.lower() - 1e-9 <= free.s) & (free.s <= b.upper() + 1e-9))
                        and np.all((b.j[0] - 1e-9 <= free.u) & (free.u <= b.j[1] + 1e-9)))
        for warm in (True, False, True):
            fast = mjmpc.solve(s0, x_f, n * dt, dt, b, warm=warm)
            np.testing.assert_allclose(fast.s, slow.s, rtol=0, atol=1e-6)
            np.testing.assert_allclose(fast.u, slow.u, rtol=0, atol=1e-6 * u_scale)
    assert binding >= 10 and calls["calls"] < 0.5 * 3 * binding  # 3 solves per case


def test_a_wrong_active_set_guess_falls_back_to_the_optimum():
    """A warm guess that is not the optimum (primal infeasible or multipliers of the wrong sign) is
    rejected: the solution is still CVXPY's."""
    b = mjmpc.Bounds(v=(-1.0, 0.45))
    s0 = np.zeros(3)
    ref = mjmpc.CvxpyMJMPC(1.0, 0.02, b).solve(s0, 0.3)
    qp = mjmpc._bounded(50, 0.02, b)
    for rows in ([100], list(range(99, 150, 3))):  # one velocity row; all of them
        qp.last = qp.factor(np.array(rows), np.ones(len(rows), dtype=bool))
        sol = mjmpc.solve(s0, 0.3, 1.0, 0.02, b)
        np.testing.assert_allclose(sol.s, ref.s, atol=1e-6)
        assert sol.s[:, 1].max() <= 0.45 + 1e-9
