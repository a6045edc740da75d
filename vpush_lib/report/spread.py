"""How much the headline numbers move between trial collections: ``data/results/spread.json``.

On one machine a rebuild is exact (``tests/report/test_rebuild.py``). Across machines a chaotic
rollout may end otherwise from a float's last bit (numba and BLAS pick kernels for the host CPU), so
the committed numbers are one draw among those a reader may get. This module measures the draw's
spread the other way round: the policy's trials collected again with other seeds (other pushes,
as another machine's rounding would give other outcomes), each decoded as Table II is
(:func:`vpush_lib.report.results.decoder_tables`, the build this module drives), and per headline
number (:mod:`vpush_lib.experiments.spread`, which computes them) its mean, std, min and max over the seeds: Table II's cross-validated, null and in-sample means per axis, the decoded and
feasible shares, and the strategy labels' shares.

Each collection holds ``n_trials`` trials (400 by default, a fifth of Table II's 2000): the width of
the spread bounds that of a 2000-trial number from above (about ``sqrt(5)`` times wider). Its centre
is not the 2000-trial value for the cross-validated means: each fold's ``t_f`` law is then fitted on
320 trials, not 1600, and the mean R^2, which has no floor, falls with a worse law; the medians, the
label shares and the feasible shares do not depend on it. It is not part of ``make book`` (about 15
min on 2 cores): ``python -m vpush_lib.report.spread``.
"""

from __future__ import annotations

import json
import tempfile
from pathlib import Path
from typing import Any

from ..experiments.spread import AXES, headline, summarize

__all__ = ["SEEDS", "N_TRIALS", "seed_spread", "spread_frame", "spread_sentence", "policy_digest", "is_current"]

SEEDS = (1, 2, 3)
N_TRIALS = 400


def seed_spread(seeds: tuple[int, ...] = SEEDS, n_trials: int = N_TRIALS,
                out: str | Path | None = None, log=print) -> Path:
    """Collect ``n_trials`` trials of the shipped policy for each seed, decode each, and write the
    spread of :func:`headline` over the seeds into ``out`` (default ``data/results/spread.json``)."""
    from ..paths import resolve
    from ..provenance import provenance, write_json
    from . import results

    out = Path(out) if out is not None else resolve("data/results") / "spread.json"
    per_seed = {}
    for seed in seeds:
        with tempfile.TemporaryDirectory() as tmp:
            s = results.settings_for("full", n_trials=n_trials, seed=seed, off_com_trials=0, results_dir=tmp,
                                     clean_tree=False)
            results.decoder_tables(s)
            table = json.loads((Path(tmp) / "table_ii.json").read_text())
            feas = json.loads((Path(tmp) / "feasibility.json").read_text())
        per_seed[str(seed)] = headline(table, feas)  # the numbers: vpush_lib.experiments.spread
        if log:
            log(f"seed {seed}: " + ", ".join(f"{k} {v:.3f}" for k, v in per_seed[str(seed)].items()))
    summary = summarize(per_seed)
    return write_json(out, provenance({"seeds": list(seeds), "n_trials": n_trials, "policy": s.policy,
                                       "policy_digest": policy_digest(s.policy)}, seed=None,
                                      per_seed=per_seed, summary=summary))


def policy_digest(policy: str = "data/policy") -> str:
    """The digest of the policy in folder ``policy`` (:func:`vpush_lib.learning.policies.load`)."""
    from ..learning import policies
    from ..paths import resolve_policy

    return policies.load(resolve_policy(policy)).digest


def is_current(spread: dict[str, Any], policy: str = "data/policy") -> bool:
    """Whether ``spread`` (``spread.json``) was measured on the policy now in folder ``policy``: a spread
    of another policy (or one that predates the record) says nothing of the committed numbers."""
    return spread.get("params", {}).get("policy_digest") == policy_digest(policy)


def spread_frame(spread: dict[str, Any], committed: dict[str, float] | None = None):
    """Chapter V's table: per headline number, the spread over the seeds (mean, std, min, max) and,
    where given, the committed 2000-trial value beside it."""
    import pandas as pd

    rows = []
    for k, v in spread["summary"].items():
        row = {"number": k.replace("_", " "), "mean": v["mean"], "std": v["std"], "min": v["min"], "max": v["max"]}
        if committed is not None and k in committed:
            row["committed (2000 trials)"] = committed[k]
        rows.append(row)
    return pd.DataFrame(rows).set_index("number")


def spread_sentence(spread: dict[str, Any], committed: dict[str, float], paper: dict[str, dict[str, float]]) -> str:
    """Chapter V's reading of the spread: per axis, the range of the cross-validated mean and median
    over the seeds beside the committed value, whether the committed value lies in it, and whether
    every seed's value stays below the paper's total (``paper``: ``table_ii.json``'s ``paper``)."""
    parts, below = [], True
    for axis in AXES:
        for stat, label in (("cv", "mean"), ("cv_median", "median")):
            v = spread["summary"][f"table_ii_{axis}_{stat}"]
            c = committed[f"table_ii_{axis}_{stat}"]
            inside = "inside" if v["min"] <= c <= v["max"] else "outside"
            parts.append(f"{axis.upper()} cross-validated {label} {v['min']:.2f} to {v['max']:.2f} "
                         f"(committed {c:.2f}, {inside})")
            below &= v["max"] < paper[axis]["total"]
    step = spread["summary"]["label_share_step"]
    verdict = ("every seed's cross-validated mean and median stays below the paper's totals "
               f"({paper['x']['total']:.2f} / {paper['z']['total']:.2f}), so the negative result holds across "
               "the spread" if below else "some seed reaches the paper's totals: the comparison depends on the draw")
    return ("Over the seeds: " + "; ".join(parts) + f"; the step label's share {step['min']:.2f} to "
            f"{step['max']:.2f} (committed {committed['label_share_step']:.2f}). {verdict[0].upper()}{verdict[1:]}.")


if __name__ == "__main__":
    print(seed_spread())
