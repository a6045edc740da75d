"""The support polygon of two soles (pure Python; :mod:`vpush_lib.decoding.support` compiles it).

Both soles are equal rectangles, axis-aligned (hip yaw is locked: the feet keep the start's
heading), of half sizes ``(hx, hy)`` (m) about their centres ``a`` and ``b``. Their convex hull is
the sweep of one rectangle along the segment ``c(s) = a + s (b - a)``, ``s`` in [0, 1]: per axis,
the ``s`` whose rectangle holds a point form an interval, and the point is inside the hull where
both intervals and [0, 1] meet (exact). ``a = b`` gives one sole's rectangle.
"""

from __future__ import annotations

__all__ = ["in_support"]


def in_support(px, py, ax, ay, bx, by, hx, hy):
    """Whether ``(px, py)`` lies in the hull of the rectangles ``[-hx, hx] x [-hy, hy]`` about
    ``(ax, ay)`` and ``(bx, by)``."""
    lo, hi = 0.0, 1.0
    for i in range(2):
        if i == 0:
            d, q, h = bx - ax, px - ax, hx
        else:
            d, q, h = by - ay, py - ay, hy
        if abs(d) > 1e-12:
            s1, s2 = (q - h) / d, (q + h) / d
            lo = max(lo, min(s1, s2))
            hi = min(hi, max(s1, s2))
        elif abs(q) > h:
            return False
    return lo <= hi
