"""Compiled assembly of the whole-body QP of :mod:`.wbc` (numba), one call per 500 Hz tick.

:func:`assemble` fills the preallocated task stack ``W qdd ~ r``, the Hessian ``H = W^T W + eps I``
and gradient ``f = -W^T r`` of eq. (6), the rows of eq. (7) ``[M, -J_c^T]`` with their bounds, and
each contact foot's wrench cone rotated into the world-aligned frame, in place. It does what
:meth:`.wbc.WholeBodyController.build` did in numpy, operation for operation, so the QP is the same
to rounding (tests/control/test_wbc.py compares it with the numpy expressions). :func:`finish` is
the solver check ``max(lo - [x; A x], [x; A x] - hi)`` and the torques of eq. (7). The buffers live
in one flat workspace (:func:`layout`). :func:`log3` is ``pinocchio.log3`` (rotation -> axis x
angle, rad) for the orientation tasks.

Compiled on first use and cached next to the module (``cache=True``).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = ["GAINS", "layout", "assemble", "finish", "log3"]

#: The order of the scalar gains and weights in :func:`assemble`'s ``g`` (``WBCParams`` names).
GAINS = ("w_posture", "kp_posture", "kd_posture", "w_com", "kp_com", "kd_com", "w_contact", "w_swing",
         "kp_swing", "kd_swing", "w_torso", "kp_torso", "kd_torso", "eps")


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
    n_w, n_rows = n_post + 24, nv + 2 * nc
    ws, cs, o = {}, {}, 0
    for name, shape in (("W", (n_w, nv)), ("r", (n_w,)), ("H", (n_x, n_x)), ("f", (n_x,)), ("A", (n_rows, n_x)),
                        ("lo", (n_x + n_rows,)), ("hi", (n_x + n_rows,)), ("z", (n_x + n_rows,))):
        ws[name] = (o, shape)
        o += int(np.prod(shape))
    n_ws, o = o, 0
    for name, shape in (("cone_fz", (nc, 6)), ("q_nom", (n_post,)), ("tau_max", (n_post,)), ("g", (len(GAINS),))):
        cs[name] = (o, shape)
        o += int(np.prod(shape))
    return ws, n_ws, cs, o


@njit(cache=True)
def _views(ws, cs, nv):
    """The buffers of :func:`layout` as views of ``ws`` and ``cs`` (same order, same offsets)."""
    n_post, n_x = nv - 6, nv + 12
    n_g = 14
    nc = (cs.shape[0] - 2 * n_post - n_g) // 6
    n_w, n_rows = n_post + 24, nv + 2 * nc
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
    g = cs[nc * 6 + 2 * n_post:nc * 6 + 2 * n_post + n_g]
    return W, r, H, f, A, lo, hi, z, cone_fz, q_nom, tau_max, g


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
    k = _task(W, r, k, J_com, 0, 3, com_drift, a, g[3], nv)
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
