"""Chapter II's quality tables: how each evaluated policy balances, beside its PD hold
(``evaluation.json`` ``quality``, written by :func:`vpush_lib.learning.evaluate.quality_block`)."""

from __future__ import annotations

import json
from typing import Any

import pandas as pd

__all__ = ["targets_frame", "pushes_frame", "shipping_frame", "PAPER_READING"]


def _fmt(v: Any) -> str:
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return f"{v:.3g}"
    return str(v)


def targets_frame(evaluations: dict[str, dict[str, Any]]) -> pd.DataFrame:
    """One row per target of :data:`vpush_lib.learning.quality.TARGETS`; per evaluated policy
    (``{name: evaluation record}``) its value, whether it meets the target, and its PD hold's value."""
    from ..learning.quality import EVALUATION_TARGETS, TARGETS, evaluation_targets, targets

    rows = []
    holds = _pd_hold_columns(evaluations)
    for key, text in {**TARGETS, **EVALUATION_TARGETS}.items():
        row = {"target": text}
        for name, ev in evaluations.items():
            q = ev.get("quality")
            if q is None:
                continue
            if key in TARGETS:
                t, pd_t = q["targets"].get(key), targets(q["pd_hold"], q["pd_hold"]).get(key)
            else:
                t, pd_t = evaluation_targets(ev).get(key), evaluation_targets(ev, "pd_baseline").get(key)
            row[name] = "n/a" if t is None else f"{_fmt(t['value'])} ({'met' if t['met'] else 'missed'})"
            if holds[name]:
                row[holds[name]] = "n/a" if pd_t is None else _fmt(pd_t["value"])
        rows.append(row)
    return pd.DataFrame(rows).set_index("target")


def _pd_hold_columns(evaluations: dict[str, dict[str, Any]]) -> dict[str, str | None]:
    """Per evaluation with a quality block, the column of its PD hold (``"<name>: PD hold"``), or
    ``None`` where an earlier evaluation's PD hold is the same measurement (policies of one
    environment share their PD hold: shown once)."""
    seen, out = set(), {}
    for name, ev in evaluations.items():
        q = ev.get("quality")
        if q is None:
            continue
        key = json.dumps(q["pd_hold"], sort_keys=True, default=str)
        out[name] = None if key in seen else f"{name}: PD hold"
        seen.add(key)
    return out


def pushes_frame(evaluations: dict[str, dict[str, Any]]) -> pd.DataFrame:
    """Quiet stance and each quality push: lift-offs, sole travel (m), and at rest 3 s later (or
    fell), per evaluated policy and its PD hold."""
    rows: dict[str, dict[str, str]] = {}
    holds = _pd_hold_columns(evaluations)
    for name, ev in evaluations.items():
        q = ev.get("quality")
        if q is None:
            continue
        for who, block in ((name, q["policy"]), (holds[name], q["pd_hold"])):
            if who is None:
                continue
            s = block["quiet_stance"]
            rows.setdefault("unpushed, 10 s", {})[who] = (f"{s['lift_offs']} lift-offs, {s['sole_travel_m'] * 100:.1f} cm"
                                                          f" soles, {s['pelvis_travel_m'] * 100:.1f} cm pelvis")
            for v in block["pushes"].values():
                label = f"{v['impulse_ns']:.0f} N s {v['direction']}"
                if not v["survived"]:
                    rows.setdefault(label, {})[who] = "falls"
                else:
                    rest = "at rest" if v["at_rest"] else "moving"
                    rows.setdefault(label, {})[who] = (f"{v['lift_offs']} lift-offs, {v['sole_travel_m'] * 100:.1f} cm, "
                                                       f"{rest}")
    return pd.DataFrame.from_dict(rows, orient="index")


#: What the paper shows for each of issue 46's shipping targets (its figures and text; it quotes no
#: number for most of them).
PAPER_READING: dict[str, str] = {
    "quiet_lift_offs": "stands (Fig. 1: ankle strategy for small pushes)",
    "quiet_sole_travel_m": "feet flat unpushed (Fig. 1)",
    "quiet_pelvis_travel_m": "not reported",
    "noise_floor_m": "ankle strategy decoded, R^2 0.95 / 0.91 over all trials (Table II)",
    "small_pushes_no_lift": "ankle and hip strategies for small pushes (Fig. 1)",
    "steps_at_100ns": "steps for large pushes (Fig. 1); 3 steps back after 108 N s at the shin (Fig. 5)",
    "steps_grow_with_impulse": "ankle, hip, toe, then stepping as the push grows (Fig. 1, Fig. 7)",
    "flight_share": "no flight shown (Figs. 1, 5)",
    "max_impulse_sagittal": "comparable to state-of-the-art push recovery controllers (Sec. II, ref. [5])",
    "max_impulse_lateral": "comparable to state-of-the-art push recovery controllers (Sec. II, ref. [5])",
    "shin_push_stepping": "survived with 3 steps (Fig. 5)",
    "drop_lands": "lands (Sec. II)",
}


def shipping_frame(evaluations: dict[str, dict[str, Any]]) -> pd.DataFrame:
    """One row per target of :data:`vpush_lib.learning.quality.SHIPPING_TARGETS`: the paper's
    reading (:data:`PAPER_READING`), per evaluated policy (``{name: evaluation record}``, e.g. the
    shipped and the previous policy) its value and whether it meets the target, and the PD hold of
    the first evaluation (``"PD hold"``; its max-impulse ratios are 1 by definition)."""
    from ..learning.quality import SHIPPING_TARGETS, shipping_targets

    cols = {name: shipping_targets(ev) for name, ev in evaluations.items()}
    first = next(iter(evaluations.values()), None)
    hold = shipping_targets(first, "pd_baseline") if first is not None else {}
    rows = []
    for key, text in SHIPPING_TARGETS.items():
        row = {"target": text, "paper": PAPER_READING[key]}
        for name, t in cols.items():
            row[name] = f"{_fmt(t[key]['value'])} ({'met' if t[key]['met'] else 'missed'})" if key in t else "n/a"
        row["PD hold"] = _fmt(hold[key]["value"]) if key in hold else "n/a"
        rows.append(row)
    return pd.DataFrame(rows).set_index("target")
