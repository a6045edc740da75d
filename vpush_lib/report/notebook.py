"""Helpers for the book's notebooks: parameter checks that fail in the first cell, by name."""

from __future__ import annotations

import math

from ..errors import ParameterError

__all__ = ["check_params"]


def check_params(**params: tuple) -> None:
    """``check_params(n_trials=(n_trials, 1, 100000))``: raise ``ValueError`` naming the first
    parameter outside its closed range ``[lo, hi]`` (``None`` for an open end)."""
    for name, (value, lo, hi) in params.items():
        ok = isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)
        ok = ok and (lo is None or value >= lo) and (hi is None or value <= hi)
        if not ok:
            lo_s = "-inf" if lo is None else lo
            hi_s = "inf" if hi is None else hi
            raise ParameterError(f"parameter {name}={value!r} is out of range: allowed [{lo_s}, {hi_s}]")
