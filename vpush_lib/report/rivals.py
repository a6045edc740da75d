"""Chapter 05's "MJMPC against rivals": Table II's ``rivals`` block (``table_ii.json``, written by
:func:`vpush_lib.decoding.outputs.rivals_block`) as a table, one row per model and axis, one column
per strategy, each cell the cross-validated R^2 in the three readings ``pooled / median / mean``
(:func:`rivals_frame`); the finding it supports, per axis and strategy (:func:`rivals_finding`),
and the discrimination rung's outcome (:func:`discrimination_finding`). Every number in a sentence
is read from the record."""

from __future__ import annotations

from typing import Any

import pandas as pd

__all__ = ["rivals_frame", "rivals_finding", "discrimination_finding", "MIN_DECODED"]

STRATEGY_COLUMNS = ("ankle", "hip", "toe", "step", "total")
#: A cell with fewer decoded trials is reported, not read as a finding (issue 47: "below 50 decoded trials").
MIN_DECODED = 50


def _cell(c: dict[str, Any] | None) -> str:
    if not c or not c.get("n"):
        return "-"
    return " / ".join("-" if c.get(r) is None else f"{c[r]:.2f}" for r in ("pooled", "median", "mean")) + f" (n={c['n']})"


def rivals_frame(table_ii: dict[str, Any]) -> pd.DataFrame | None:
    """The rivals block of a Table II record as a frame (index: model, axis; columns: strategies),
    the best model by pooled R^2 of each axis and strategy marked with ``*``, and the null (the MJMPC
    with one constant t_f) in the last rows; ``None`` where the record has no rivals block (decoded
    with the MJMPC alone)."""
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
    pm = table_ii.get("paper_model")
    if pm:  # the null beside them: the MJMPC with one constant t_f (the training folds' median)
        for axis in ("x", "z"):
            rows[("null: mjmpc, one t_f", axis.upper())] = {
                s: _cell({"n": pm[axis][s]["n"], **(pm[axis][s].get("null_constant_t_f") or {})}) for s in STRATEGY_COLUMNS}
    frame = pd.DataFrame.from_dict(rows, orient="index")
    frame.index = pd.MultiIndex.from_tuples(frame.index, names=["model", "axis"])
    return frame


def rivals_finding(table_ii: dict[str, Any], min_n: int = MIN_DECODED) -> str | None:
    """Where minimum jerk explains the policy better than every rival, by the pooled cross-validated
    R^2 (the margin over the best rival), where a rival does better (which, by how much), and which
    cells hold fewer than ``min_n`` decoded trials; ``None`` without a rivals block."""
    block = table_ii.get("rivals")
    if not block or block["cross_validated"].get("mjmpc") is None:
        return None
    cv = block["cross_validated"]
    rivals = [m for m in block["models"] if m != "mjmpc" and cv.get(m) is not None]
    wins, losses, thin = [], [], []
    for axis in ("x", "z"):
        for s in STRATEGY_COLUMNS:
            mj = cv["mjmpc"][axis].get(s) or {}
            n = mj.get("n") or 0
            if n < min_n or mj.get("pooled") is None:
                thin.append(f"{axis.upper()} {s} (n={n})")
                continue
            others = {m: cv[m][axis][s]["pooled"] for m in rivals if cv[m][axis].get(s, {}).get("pooled") is not None}
            if not others:
                continue
            best = max(others, key=others.get)
            margin = mj["pooled"] - others[best]
            where = f"{axis.upper()} {s} ({mj['pooled']:.2f} against {best} {others[best]:.2f})"
            (wins if margin > 0 else losses).append(where)
    parts = []
    if wins:
        parts.append("Minimum jerk explains the policy better than every rival, by the pooled cross-validated R^2, on "
                     + "; ".join(wins))
    if losses:
        parts.append("a rival explains it at least as well on " + "; ".join(losses))
    if thin:
        parts.append(f"cells with fewer than {min_n} decoded trials are not read: " + ", ".join(thin))
    text = ". ".join(p[0].upper() + p[1:] for p in parts) + "."
    return text


def discrimination_finding(rung: dict[str, Any] | None) -> str | None:
    """The discrimination rung's outcome (``controller_decoding.json``'s ``rung_discrimination``): per
    set, the winner of each axis against what was expected, the MJMPC's pooled R^2 against its best
    rival with the bootstrap interval (``mjmpc_gap``, where the file has it), and which pairs it cannot
    tell apart: a set not won as expected, or an interval that holds 0."""
    if not rung:
        return None
    lines, ties = [], []
    for name, s in rung["sets"].items():
        label = name.replace("_", " ")
        won = ", ".join(f"{a.upper()} {s['winner'][a]}" for a in ("x", "z"))
        gaps = []
        for a, g in (s.get("mjmpc_gap") or {}).items():
            if g.get("gap") is None:
                continue
            gaps.append(f"{a.upper()} {g['gap']:+.2f} (95 % {g['ci95'][0]:+.2f} to {g['ci95'][1]:+.2f})")
            if not g["told_apart"]:
                ties.append(f"{label} {a.upper()} (MJMPC and {g['versus']})")
        gap_text = f"; the MJMPC's pooled R^2 less its best rival's: {', '.join(gaps)}" if gaps else ""
        lines.append(f"{label} trials (made by {s['made_by']}, expected: {s['expected']}): won by "
                     f"{won}{'' if s['met'] else ' - not as expected'}{gap_text}")
    verdict = ("every set was won as expected" if rung.get("all_met")
               else "some set was not won as expected: on those trials the comparison cannot tell the pair apart")
    if ties:
        verdict += "; the bootstrap interval holds 0, so the pair cannot be told apart, on " + ", ".join(ties)
    elif rung.get("all_met"):
        verdict += ", each by a margin whose bootstrap interval excludes 0, so the comparison tells these controllers apart"
    return "Discrimination rung: " + "; ".join(lines) + f". {verdict[0].upper()}{verdict[1:]}."
