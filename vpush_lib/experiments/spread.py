"""The headline numbers of one decoding and their spread over trial collections (``spread.json``;
:mod:`vpush_lib.report.spread` collects and decodes the seeds through the results build, and
presents them).

:func:`headline`: Table II's total means per axis (cross-validated, null, in-sample) and the
cross-validated median, the decoded count, the feasible shares of the plans and of the recordings,
and each strategy label's share. :func:`summarize`: per number its mean, sample std (ddof 1; 0 for
one seed), min and max over the seeds.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..errors import ParameterError

__all__ = ["AXES", "headline", "summarize"]

AXES = ("x", "z")


def headline(table_ii: dict[str, Any], feasibility: dict[str, Any]) -> dict[str, float]:
    """The headline numbers of one decoding: Table II's total means per axis (cross-validated, null,
    in-sample), the share of survived trials decoded, the share of MJMPC plans feasible, and each
    strategy label's share of the labelled trials."""
    out: dict[str, float] = {}
    for axis in AXES:
        t = table_ii["paper_model"][axis]["total"]
        out[f"table_ii_{axis}_cv"] = float(t["cross_validated"]["mean"])
        out[f"table_ii_{axis}_null"] = float(t["null_constant_t_f"]["mean"])
        out[f"table_ii_{axis}_in_sample"] = float(t["in_sample"]["mean"])
        out[f"table_ii_{axis}_cv_median"] = float(t["cross_validated"]["median"])
    labels = table_ii["strategy_labels"]["trials"]
    total = sum(labels.values())
    for name in ("ankle", "hip", "toe", "step"):
        out[f"label_share_{name}"] = labels.get(name, 0) / total if total else float("nan")
    out["n_decoded"] = float(table_ii["n_survived_decoded"])
    out["feasible_share_plans"] = float(feasibility["paper_model"]["mjmpc"]["total"]["share_feasible"])
    out["feasible_share_recordings"] = float(feasibility["paper_model"]["policy"]["total"]["share_feasible"])
    return out


def summarize(per_seed: dict[str, dict[str, float]]) -> dict[str, dict[str, float]]:
    """Per number of :func:`headline`, its ``mean``, ``std`` (ddof 1; 0 for one seed), ``min`` and
    ``max`` over the seeds of ``per_seed`` (seed -> headline)."""
    if not per_seed:
        raise ParameterError("per_seed is empty: allowed one seed or more")
    summary = {}
    for k in next(iter(per_seed.values())):
        v = np.array([per_seed[s][k] for s in per_seed], dtype=float)
        summary[k] = {"mean": float(v.mean()), "std": float(v.std(ddof=1)) if len(v) > 1 else 0.0,
                      "min": float(v.min()), "max": float(v.max())}
    return summary
