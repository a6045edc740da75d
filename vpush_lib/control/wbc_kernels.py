"""Compiled assembly of the whole-body QP of :mod:`.wbc` (numba), one call per 500 Hz tick.

:func:`assemble` fills the preallocated task stack ``W qdd ~ r``, the Hessian ``H = W^T W + eps I``
and gradient ``f = -W^T r`` of eq. (6), the rows of eq. (7) ``[M, -J_c^T]`` with their bounds, and
each contact foot's wrench cone rotated into the world-aligned frame, in place. It does what
:meth:`.wbc.WholeBodyController.build` did in numpy, operation for operation, so the QP is the same
to rounding (tests/control/test_wbc.py compares it with the numpy expressions). :func:`finish` is
the solver check ``max(lo - [x; A x], [x; A x] - hi)`` and the torques of eq. (7). The buffers live
in one flat workspace (:func:`layout`). :func:`log3` is ``pinocchio.log3`` (rotation -> axis x
angle, rad) for the orientation tasks. :func:`gather`, :func:`grow` and :func:`hold` keep the
working set of rows that :meth:`.wbc.WholeBodyController.solve` hands DAQP; :func:`kkt` solves the
QP with that set held at its bounds (the small KKT system), which DAQP then only has to confirm
when it fails.

Compiled on first use and cached next to the module (``cache=True``).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = ["GAINS", "layout", "assemble", "finish", "log3", "gather", "grow", "hold", "kkt"]

#: The order of the scalar gains and weights in :func:`assemble`'s ``g`` (``WBCParams`` names).
GAINS = ("w_posture", "kp_posture", "kd_posture", "w_com", "kp_com", "kd_com", "w_contact", "w_swing",
         "kp_swing", "kd_swing", "w_torso", "kp_torso", "kd_torso", "eps", "w_com_z", "limit_horizon", "limit_acc")


@njit(cache=True)
def log3(R, out):
    """``out`` = the rotation vector (rad) of the rotation matrix ``R``: ``theta * axis``, as
    ``pinocchio.log3``: ``theta = acos((tr R - 1) / 2)``, ``axis`` from the skew part
    ``(R - R^T) / (2 sin theta)``; near 0 the first-order ``vee((R - R^T) / 2)``; near pi from the
    diagonal."""
    tr = R[0, 0] + R[1, 1] + R[2, 2]
    c = (tr - 1.0) / 2.0
    if c > 1.0:
        c = 1.0
    elif c < -1.0:
        c = -1.0
    theta = math.acos(c)
    wx, wy, wz = R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]
    if theta < 1e-4:
        k = 0.5 + theta * theta / 12.0  # theta / (2 sin theta) to second order
    elif theta < math.pi - 1e-3:
        k = theta / (2.0 * math.sin(theta))
    else:  # near pi: |axis_i| from the diagonal, signs from the skew part
        ax = math.sqrt(max(0.0, (R[0, 0] - c) / (1.0 - c)))
        ay = math.sqrt(max(0.0, (R[1, 1] - c) / (1.0 - c)))
        az = math.sqrt(max(0.0, (R[2, 2] - c) / (1.0 - c)))
        out[0] = theta * (ax if wx >= 0 else -ax)
        out[1] = theta * (ay if wy >= 0 else -ay)
        out[2] = theta * (az if wz >= 0 else -az)
        return out
    out[0], out[1], out[2] = k * wx, k * wy, k * wz
    return out


@njit(cache=True)
def _task(W, r, k, J, row0, n, drift, a_des, w, nv):
    """Rows ``k:k+n`` of the stack: ``W = w J[row0:row0+n]``, ``r = w (a_des - drift[row0:row0+n])``."""
    for i in range(n):
        for j in range(nv):
            W[k + i, j] = J[row0 + i, j] * w
        r[k + i] = (a_des[i] - drift[row0 + i]) * w
    return k + n


def layout(nv: int, nc: int) -> tuple[dict[str, tuple[int, tuple[int, ...]]], int, dict[str, tuple[int, tuple[int, ...]]], int]:
    """Where each buffer lies in the flat workspace ``ws`` and each constant in ``cs`` of
    :func:`assemble`: ``(ws offsets, ws size, cs offsets, cs size)``, each entry ``name: (offset,
    shape)``, for ``nv`` velocities and ``nc`` cone rows per foot. One flat array each, because a
    compiled call costs about 0.1 us per array argument."""
    n_post, n_x = nv - 6, nv + 12
    n_w, n_rows = n_post + 24, nv + 2 * nc + n_post
    ws, cs, o = {}, {}, 0
    for name, shape in (("W", (n_w, nv)), ("r", (n_w,)), ("H", (n_x, n_x)), ("f", (n_x,)), ("A", (n_rows, n_x)),
                        ("lo", (n_x + n_rows,)), ("hi", (n_x + n_rows,)), ("z", (n_x + n_rows,))):
        ws[name] = (o, shape)
        o += int(np.prod(shape))
    n_ws, o = o, 0
    for name, shape in (("cone_fz", (nc, 6)), ("q_nom", (n_post,)), ("tau_max", (n_post,)), ("q_lo", (n_post,)),
                        ("q_hi", (n_post,)), ("g", (len(GAINS),))):
        cs[name] = (o, shape)
        o += int(np.prod(shape))
    return ws, n_ws, cs, o


@njit(cache=True)
def _views(ws, cs, nv):
    """The buffers of :func:`layout` as views of ``ws`` and ``cs`` (same order, same offsets)."""
    n_post, n_x = nv - 6, nv + 12
    n_g = 17
    nc = (cs.shape[0] - 4 * n_post - n_g) // 6
    n_w, n_rows = n_post + 24, nv + 2 * nc + n_post
    o = 0
    W = ws[o:o + n_w * nv].reshape((n_w, nv))
    o += n_w * nv
    r = ws[o:o + n_w]
    o += n_w
    H = ws[o:o + n_x * n_x].reshape((n_x, n_x))
    o += n_x * n_x
    f = ws[o:o + n_x]
    o += n_x
    A = ws[o:o + n_rows * n_x].reshape((n_rows, n_x))
    o += n_rows * n_x
    lo = ws[o:o + n_x + n_rows]
    o += n_x + n_rows
    hi = ws[o:o + n_x + n_rows]
    o += n_x + n_rows
    z = ws[o:o + n_x + n_rows]
    cone_fz = cs[0:nc * 6].reshape((nc, 6))
    q_nom = cs[nc * 6:nc * 6 + n_post]
    tau_max = cs[nc * 6 + n_post:nc * 6 + 2 * n_post]
    g = cs[nc * 6 + 4 * n_post:nc * 6 + 4 * n_post + n_g]
    return W, r, H, f, A, lo, hi, z, cone_fz, q_nom, tau_max, g


@njit(cache=True)
def _limits(cs, nv):
    """The joint position limits ``(q_lo, q_hi)`` (rad, pinocchio's joint order) of :func:`layout`'s ``cs``."""
    n_post = nv - 6
    nc = (cs.shape[0] - 4 * n_post - 17) // 6
    o = nc * 6 + 2 * n_post
    return cs[o:o + n_post], cs[o + n_post:o + 2 * n_post]


@njit(cache=True)
def assemble(ws, cs, q, v, com_ref, com_vel_ref, com_acc_ref, J_com, com_drift, com, com_vel, M, h,
             J_l, d_l, R_l, J_r, d_r, R_r, J_t, d_t, R_t, torso_vel, contact_l, contact_r,
             swing, sw_pos, sw_vel, sw_acc, sw_p, sw_R, sw_v):
    """Fill the QP of eqs. (6)-(7) in ``x = [qdd, lambda]`` in place (see ``WholeBodyController.build``).

    ``ws``, ``cs``: the flat workspace and constants of :func:`layout` (the buffers ``W, r, H, f,
    A, lo, hi`` and ``cone_fz``, ``q_nom``, ``tau_max``, ``g``: the gains and weights in
    :data:`GAINS` order). ``contact_l``/``contact_r``: 1 if that
    foot is in contact (its zero-acceleration task and cone rows), else 0; ``swing``: -1 (none),
    0 (left) or 1 (right), with the swing references ``sw_pos``, ``sw_vel``, ``sw_acc`` (m, m/s,
    m/s^2) and the sole's measured position ``sw_p``, rotation ``sw_R`` and velocity ``sw_v``
    ([linear; angular]). The contact-set-dependent simple bounds and empty cone rows are set by
    the caller. Returns the number of task rows."""
    nv = M.shape[0]
    W, r, H, f, A, lo, hi, _, cone_fz, q_nom, tau_max, g = _views(ws, cs, nv)
    n_x = H.shape[0]
    n_post = nv - 6
    w_post, kp_post, kd_post = g[0], g[1], g[2]
    # posture: qdd_j = K_p (q_nom - q) - K_d qdot (the rows of W are fixed)
    for j in range(n_post):
        r[j] = w_post * (kp_post * (q_nom[j] - q[7 + j]) - kd_post * v[6 + j])
    k = n_post
    a = np.empty(6)
    for i in range(3):
        a[i] = com_acc_ref[i] + g[4] * (com_ref[i] - com[i]) + g[5] * (com_vel_ref[i] - com_vel[i])
    k = _task(W, r, k, J_com, 0, 2, com_drift, a, g[3], nv)  # horizontal CoM, w_com
    k = _task(W, r, k, J_com, 2, 1, com_drift, a[2:3], g[14], nv)  # height, w_com_z
    zero = np.zeros(6)
    if contact_l:
        k = _task(W, r, k, J_l, 0, 6, d_l, zero, g[6], nv)
    if contact_r:
        k = _task(W, r, k, J_r, 0, 6, d_r, zero, g[6], nv)
    rot = np.empty(3)
    if swing >= 0:
        J_s, d_s = (J_l, d_l) if swing == 0 else (J_r, d_r)
        log3(sw_R, rot)
        for i in range(3):
            a[i] = sw_acc[i] + g[8] * (sw_pos[i] - sw_p[i]) + g[9] * (sw_vel[i] - sw_v[i])
            a[3 + i] = g[8] * (-rot[i]) - g[9] * sw_v[3 + i]
        k = _task(W, r, k, J_s, 0, 6, d_s, a, g[7], nv)
    log3(R_t, rot)
    for i in range(3):
        a[i] = g[11] * (-rot[i]) - g[12] * torso_vel[i]
    k = _task(W, r, k, J_t, 3, 3, d_t, a, g[10], nv)
    # H = eps I + W^T W (qdd block), f = -W^T r
    eps = g[13]
    for i in range(n_x):
        for j in range(n_x):
            H[i, j] = 0.0
        H[i, i] = eps
    for i in range(nv):
        s = 0.0
        for m in range(k):
            s += r[m] * W[m, i]
        f[i] = -s
        for j in range(i, nv):
            s = 0.0
            for m in range(k):
                s += W[m, i] * W[m, j]
            H[i, j] += s
            if j != i:
                H[j, i] += s
    # (7): [M, -J_c^T]; floating-base rows equal -h, actuated rows within the torque limits
    for i in range(nv):
        for j in range(nv):
            A[i, j] = M[i, j]
        for j in range(6):
            A[i, nv + j] = -J_l[j, i]
            A[i, nv + 6 + j] = -J_r[j, i]
    for i in range(6):
        lo[n_x + i] = -h[i]
        hi[n_x + i] = -h[i]
    for j in range(n_post):
        lo[n_x + 6 + j] = -tau_max[j] - h[6 + j]
        hi[n_x + 6 + j] = tau_max[j] - h[6 + j]
    # the joint limits as acceleration bounds (rows e_j^T x after the cones; set in WholeBodyController):
    # q + qdot T + qdd T^2 / 2 within [q_lo, q_hi] over the horizon T, the bounds clipped to +-limit_acc
    q_lo, q_hi = _limits(cs, nv)
    T, cap = g[15], g[16]
    r_lim = n_x + A.shape[0] - n_post
    for j in range(n_post):
        if T > 0.0:
            drift = q[7 + j] + v[6 + j] * T
            lo[r_lim + j] = min(max(2.0 * (q_lo[j] - drift) / (T * T), -cap), cap)
            hi[r_lim + j] = min(max(2.0 * (q_hi[j] - drift) / (T * T), -cap), cap)
        else:  # limit_horizon 0: no joint limits (the QP before them)
            lo[r_lim + j], hi[r_lim + j] = -1e9, 1e9
    # the contact feet's cones: C [R^T 0; 0 R^T] (world -> sole)
    nc = cone_fz.shape[0]
    for foot in range(2):
        if (contact_l if foot == 0 else contact_r) == 0:
            continue
        R = R_l if foot == 0 else R_r
        r0, c0 = nv + foot * nc, nv + 6 * foot
        for i in range(nc):
            for blk in range(2):
                for j in range(3):
                    s = 0.0
                    for m in range(3):
                        s += cone_fz[i, 3 * blk + m] * R[j, m]  # (C_blk R^T)[i, j] = sum_m C[i, m] R[j, m]
                    A[r0 + i, c0 + 3 * blk + j] = s
    return k


@njit(cache=True)
def finish(ws, cs, x, h, act):
    """After the solve: ``z = [x; A x]`` (in place in ``ws``), the largest constraint violation
    ``max(lo - z, z - hi)``, and the joint torques (N m) in ``act`` order, ``tau = (z[n_x + 6:] +
    h[6:])[act]`` (eq. (7)'s actuated rows). Returns ``(violation, tau)``."""
    nv = h.shape[0]
    _, _, _, _, A, lo, hi, z, _, _, _, _ = _views(ws, cs, nv)
    n_x = x.shape[0]
    worst = -np.inf
    for i in range(n_x):
        z[i] = x[i]
    for i in range(A.shape[0]):
        s = 0.0
        for j in range(n_x):
            s += A[i, j] * x[j]
        z[n_x + i] = s
    for i in range(z.shape[0]):
        d = lo[i] - z[i]
        if d > worst:
            worst = d
        d = z[i] - hi[i]
        if d > worst:
            worst = d
    tau = np.empty(act.shape[0])
    for i in range(act.shape[0]):
        tau[i] = z[n_x + 6 + act[i]] + h[6 + act[i]]
    return worst, tau


@njit(cache=True)
def gather(ws, cs, nv, mask, n_simple, sense, A_s, lo_s, hi_s, sense_s):
    """Copy into ``A_s``, ``lo_s``, ``hi_s``, ``sense_s`` DAQP's problem on the rows of ``A`` where
    ``mask`` is true: the first ``n_simple`` entries of the bounds and ``sense`` are the simple
    bounds on ``x`` (0 or ``n_x``), then one entry per kept row. Returns the number of rows kept."""
    _, _, _, _, A, lo, hi, _, _, _, _, _ = _views(ws, cs, nv)
    n_x = A.shape[1]
    for i in range(n_simple):
        lo_s[i], hi_s[i], sense_s[i] = lo[i], hi[i], sense[i]
    k = 0
    for i in range(A.shape[0]):
        if mask[i]:
            for j in range(n_x):
                A_s[k, j] = A[i, j]
            lo_s[n_simple + k], hi_s[n_simple + k], sense_s[n_simple + k] = lo[n_x + i], hi[n_x + i], sense[n_x + i]
            k += 1
    return k


@njit(cache=True)
def grow(ws, cs, nv, mask, side, tol):
    """After :func:`finish`: add to ``mask`` every row of ``A`` that ``z = [x; A x]`` violates by more
    than ``tol``, with ``side`` the bound it broke (-1 lower, +1 upper, 0 an equality); returns how
    many were added (rows already in ``mask`` do not count)."""
    _, _, _, _, A, lo, hi, z, _, _, _, _ = _views(ws, cs, nv)
    n_x = A.shape[1]
    added = 0
    for i in range(A.shape[0]):
        if mask[i]:
            continue
        below, above = lo[n_x + i] - z[n_x + i] > tol, z[n_x + i] - hi[n_x + i] > tol
        if below or above:
            mask[i] = True
            side[i] = 0 if lo[n_x + i] == hi[n_x + i] else (-1 if below else 1)
            added += 1
    return added


@njit(cache=True)
def hold(ws, cs, nv, mask, side, lam, n_simple, n_eq):
    """The next working set, after :func:`finish`: of the rows in ``mask`` (``lam``: DAQP's
    multipliers, the simple bounds' ``n_simple`` first, then one per kept row in order), keep the
    first ``n_eq`` (the equalities) and those whose multiplier is not zero (the rows that bound the
    optimum), with ``side`` the bound each lies nearer to at the optimum (-1 lower, +1 upper)."""
    _, _, _, _, A, lo, hi, z, _, _, _, _ = _views(ws, cs, nv)
    n_x = A.shape[1]
    k = n_simple
    for i in range(mask.shape[0]):
        if mask[i]:
            if i < n_eq:
                side[i] = 0
            else:
                mask[i] = lam[k] != 0.0
                side[i] = -1 if abs(z[n_x + i] - lo[n_x + i]) <= abs(hi[n_x + i] - z[n_x + i]) else 1
            k += 1


@njit(cache=True)
def _cholesky(M, n, rel_tol):
    """``M[:n, :n] = L L^T`` in place: its lower triangle becomes ``L`` (the upper is not read).
    False when a pivot is not above ``rel_tol (1 + |M_jj|)``: not positive definite enough."""
    for j in range(n):
        d = M[j, j]
        for p in range(j):
            d -= M[j, p] * M[j, p]
        if d <= rel_tol * (1.0 + abs(M[j, j])):
            return False
        d = math.sqrt(d)
        M[j, j] = d
        for i in range(j + 1, n):
            v = M[i, j]
            for p in range(j):
                v -= M[i, p] * M[j, p]
            M[i, j] = v / d
    return True


@njit(cache=True)
def _forward(L, n, v):
    """``v[:n] = L^-1 v[:n]`` in place, ``L`` lower triangular (:func:`_cholesky`)."""
    for i in range(n):
        w = v[i]
        for p in range(i):
            w -= L[i, p] * v[p]
        v[i] = w / L[i, i]


@njit(cache=True)
def _backward(L, n, v):
    """``v[:n] = L^-T v[:n]`` in place, ``L`` lower triangular (:func:`_cholesky`)."""
    for i in range(n - 1, -1, -1):
        w = v[i]
        for p in range(i + 1, n):
            w -= L[p, i] * v[p]
        v[i] = w / L[i, i]


@njit(cache=True)
def kkt(ws, cs, nv, mask, side, swing, x, lam, dual_tol, max_drops):
    """The optimum of the QP of :func:`assemble` with the rows of ``A`` in ``mask`` held at the bound
    ``side`` names (0: ``lo = hi``; -1: ``lo``; +1: ``hi``) and, when ``swing >= 0``, that foot's
    wrench at zero (its simple bounds), the other rows ignored:

        H x + f + A_W^T lam = 0,  A_W x = b_W   =>   lam = -(A_W H^-1 A_W^T)^-1 (b_W + A_W H^-1 f)

    by the Cholesky factors of ``H`` and of the Schur complement. A held inequality whose multiplier
    has the wrong sign (below ``-dual_tol`` times the largest) leaves ``mask`` and the system is solved
    again, at most ``max_drops`` times. Fills ``x`` and ``lam`` (per row of ``A``, 0 outside the set);
    returns 1 when every held inequality's multiplier has its sign (then ``x`` is the QP's optimum if
    it also satisfies the rows left out: :func:`finish`, :func:`grow`), 0 when the set is dependent or
    does not settle (the caller falls back to DAQP)."""
    _, _, H, f, A, lo, hi, _, _, _, _, _ = _views(ws, cs, nv)
    n_x, n_rows = H.shape[0], A.shape[0]
    L = H.copy()
    if not _cholesky(L, n_x, 0.0):  # H = L L^T
        return 0
    g = f.copy()
    _forward(L, n_x, g)  # L^-1 f
    n_sw = 6 if swing >= 0 else 0
    k_max = n_rows + n_sw
    Y = np.empty((k_max, n_x))  # row j: L^-1 a_j
    b = np.empty(k_max)
    rows = np.empty(k_max, dtype=np.int64)  # the row of A, or -1 - (variable) for a swing bound
    S = np.empty((k_max, k_max))
    mu = np.empty(k_max)
    for _ in range(max_drops + 1):
        k = 0
        for i in range(n_rows):
            if mask[i]:
                rows[k] = i
                b[k] = hi[n_x + i] if side[i] > 0 else lo[n_x + i]
                Y[k, :] = A[i, :]
                _forward(L, n_x, Y[k])
                k += 1
        for j in range(n_sw):
            var = nv + 6 * swing + j
            rows[k] = -1 - var
            b[k] = 0.0
            Y[k, :] = 0.0
            Y[k, var] = 1.0
            _forward(L, n_x, Y[k])
            k += 1
        for i in range(k):  # S = Y Y^T and rhs = b + Y g, then S = R R^T in place
            v = b[i]
            for c in range(n_x):
                v += Y[i, c] * g[c]
            mu[i] = v
            for j in range(i + 1):
                v = 0.0
                for c in range(n_x):
                    v += Y[i, c] * Y[j, c]
                S[i, j] = v
        if not _cholesky(S, k, 1e-12):
            return 0  # dependent rows: leave it to DAQP
        _forward(S, k, mu)  # mu = -S^-1 rhs
        _backward(S, k, mu)
        for i in range(k):
            mu[i] = -mu[i]
        big, worst, at = 0.0, 0.0, -1
        for i in range(k):
            if abs(mu[i]) > big:
                big = abs(mu[i])
        for i in range(k):
            r = rows[i]
            if r >= 0 and side[r] != 0 and side[r] * mu[i] < worst:
                worst, at = side[r] * mu[i], r
        if at >= 0 and worst < -dual_tol * big:
            mask[at] = False
            continue
        w = np.empty(n_x)  # x = -L^-T (g + Y^T mu)
        for c in range(n_x):
            v = g[c]
            for i in range(k):
                v += Y[i, c] * mu[i]
            w[c] = v
        _backward(L, n_x, w)  # L^T w' = w in place, then x = -w'
        for c in range(n_x):
            x[c] = -w[c]
        for j in range(n_sw):  # held at zero: exactly, not to the rounding of the Schur complement
            x[nv + 6 * swing + j] = 0.0
        for i in range(n_rows):
            lam[i] = 0.0
        for i in range(k):
            if rows[i] >= 0:
                lam[rows[i]] = mu[i]
        return 1
    return 0
