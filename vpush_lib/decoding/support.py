"""The support of a double stance and the point mass it bounds (numba).

Both soles are equal rectangles, axis-aligned (hip yaw is locked: the feet keep the start's
heading), of half sizes ``half = (X, Y)`` (m) about their centres ``a`` and ``b``. The centre of
pressure of both contact wrenches lies in the convex hull of the two rectangles: the sweep of one
rectangle along the segment ``c(s) = a + s (b - a)``, ``s`` in [0, 1]. A diagonal stance leaves
two corners of the rectangles' bounding box outside that hull.

* :func:`in_support`: whether a point is in the hull (:mod:`vpush_lib.sim.support`, compiled). Per axis, the ``s`` whose rectangle holds the
  point form an interval; the point is inside where both intervals and [0, 1] meet (exact).
* :func:`project_support`: the point of the hull nearest to a point: the nearest point of the
  rectangle about ``c(s*)``, ``s*`` minimising that distance, which is convex in ``s``
  (golden-section search to ``0.618^iters`` of the segment, then the better of it and both ends).
* :func:`saturated_step`: one control period of the linear inverted pendulum on that support, at
  the whole-body QP's rate: the CoM gets ``omega^2 (x - p)``, ``p`` the CoP in the support nearest
  to the one the plan's acceleration asks, ``x - a / omega^2``; the plan's acceleration follows its
  jerk unclipped (:func:`vpush_lib.decoding.decoder.saturated_step` documents the model).

Compiled on first use and cached next to the module (``cache=True``).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..sim.support import in_support as _in_support_py

__all__ = ["in_support", "project_support", "saturated_step", "GOLDEN_ITERS"]

#: Golden-section iterations of :func:`project_support`: 0.618^30 = 5e-7 of the segment.
GOLDEN_ITERS = 30


#: :func:`vpush_lib.sim.support.in_support`, compiled (one definition of the hull test).
in_support = njit(cache=True)(_in_support_py)


@njit(cache=True)
def _dist2(s, px, py, ax, ay, dx, dy, hx, hy):
    qx = px - ax - s * dx
    qy = py - ay - s * dy
    ex = qx - min(max(qx, -hx), hx)
    ey = qy - min(max(qy, -hy), hy)
    return ex * ex + ey * ey


@njit(cache=True)
def project_support(px, py, ax, ay, bx, by, hx, hy, iters):
    """The point ``(qx, qy)`` of the hull of :func:`in_support` nearest to ``(px, py)``."""
    dx, dy = bx - ax, by - ay
    g = (math.sqrt(5.0) - 1.0) / 2.0
    a, b = 0.0, 1.0
    c1, c2 = b - g * (b - a), a + g * (b - a)
    f1 = _dist2(c1, px, py, ax, ay, dx, dy, hx, hy)
    f2 = _dist2(c2, px, py, ax, ay, dx, dy, hx, hy)
    for _ in range(iters):
        if f1 <= f2:  # the minimum lies in [a, c2]
            b = c2
            c2, f2 = c1, f1
            c1 = b - g * (b - a)
            f1 = _dist2(c1, px, py, ax, ay, dx, dy, hx, hy)
        else:  # in [c1, b]
            a = c1
            c1, f1 = c2, f2
            c2 = a + g * (b - a)
            f2 = _dist2(c2, px, py, ax, ay, dx, dy, hx, hy)
    s = 0.5 * (a + b)
    f = _dist2(s, px, py, ax, ay, dx, dy, hx, hy)
    f0 = _dist2(0.0, px, py, ax, ay, dx, dy, hx, hy)
    if f0 < f:
        s, f = 0.0, f0
    f1 = _dist2(1.0, px, py, ax, ay, dx, dy, hx, hy)
    if f1 < f:
        s = 1.0
    cx, cy = ax + s * dx, ay + s * dy
    return cx + min(max(px - cx, -hx), hx), cy + min(max(py - cy, -hy), hy)


@njit(cache=True)
def saturated_step(S, jerk, ca, cb, half, n, d, w2, iters):
    """``S`` (m, 2, 3) one control period on: ``n`` substeps of ``d`` (s) each, the rows' supports
    about ``ca[k]``, ``cb[k]`` (m, 2) with half sizes ``half`` (2,); ``jerk`` (m, 2). In place."""
    hx, hy = half[0], half[1]
    am = np.empty(2)
    ar = np.empty(2)
    for k in range(S.shape[0]):
        ax, ay, bx, by = ca[k, 0], ca[k, 1], cb[k, 0], cb[k, 1]
        for _ in range(n):
            for i in range(2):
                am[i] = S[k, i, 2] + jerk[k, i] * (d / 2)
            px = S[k, 0, 0] - am[0] / w2
            py = S[k, 1, 0] - am[1] / w2
            inside = in_support(px, py, ax, ay, bx, by, hx, hy)
            if inside:
                ar[0], ar[1] = am[0], am[1]
            else:
                qx, qy = project_support(px, py, ax, ay, bx, by, hx, hy, iters)
                ar[0] = w2 * (S[k, 0, 0] - qx)
                ar[1] = w2 * (S[k, 1, 0] - qy)
            for i in range(2):
                x, v, a = S[k, i, 0], S[k, i, 1], S[k, i, 2]
                if inside:  # the triple integrator's exact step
                    x += v * d + a * (d * d / 2) + jerk[k, i] * (d ** 3 / 6)
                else:  # the ground's acceleration held over the substep
                    x += v * d + ar[i] * (d * d / 2)
                S[k, i, 0] = x
                S[k, i, 1] = v + ar[i] * d
                S[k, i, 2] = a + jerk[k, i] * d
