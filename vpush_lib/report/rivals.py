"""Chapter 05's "MJMPC against rivals": Table II's ``rivals`` block (``table_ii.json``, written by
:func:`vpush_lib.decoding.outputs.rivals_block`) as a table, one row per model and axis, one column
per strategy, each cell the cross-validated R^2 in the three readings ``pooled / median / mean``."""

from __future__ import annotations

from typing import Any

import pandas as pd

__all__ = ["rivals_frame"]

STRATEGY_COLUMNS = ("ankle", "hip", "toe", "step", "total")


def _cell(c: dict[str, Any] | None) -> str:
    if not c or not c.get("n"):
        return "-"
    return " / ".join("-" if c.get(r) is None else f"{c[r]:.2f}" for r in ("pooled", "median", "mean")) + f" (n={c['n']})"


def rivals_frame(table_ii: dict[str, Any]) -> pd.DataFrame | None:
    """The rivals block of a Table II record as a frame (index: model, axis; columns: strategies),
    the best model by pooled R^2 of each axis and strategy marked with ``*``; ``None`` where the
    record has no rivals block (decoded with the MJMPC alone)."""
    block = table_ii.get("rivals")
    if not block:
        return None
    rows = {}
    for name in block["models"]:
        cv = block["cross_validated"].get(name)
        for axis in ("x", "z"):
            row = {}
            for s in STRATEGY_COLUMNS:
                text = _cell(None if cv is None else cv[axis].get(s))
                best = (block.get("best_pooled") or {}).get(axis, {}).get(s)
                row[s] = text + (" *" if best == name and text != "-" else "")
            rows[(name, axis.upper())] = row
    frame = pd.DataFrame.from_dict(rows, orient="index")
    frame.index = pd.MultiIndex.from_tuples(frame.index, names=["model", "axis"])
    return frame
