"""The one line that ends each chapter: its result, formatted from its result file (never typed).

:data:`RESULT_LINES` maps each chapter to the function that writes its line, ``(get, policy_dir,
trials) -> str`` with ``get(name)`` reading a result file; :func:`result_line` is what the
notebooks call. ``tests/report/test_prose_numbers.py`` checks the lines against their files.
"""

from __future__ import annotations

from pathlib import Path
from typing import Callable

from ..errors import ParameterError
from ..paths import load_result, relative, require, resolve

__all__ = ["RESULT_LINES", "result_line"]


def _fmt_ns(m: dict) -> str:
    return " / ".join(f"{m[d]:.0f}" for d in ("forward", "left", "backward", "right") if d in m)


def _line_01_train(get, policy_dir, trials) -> str:
    c = get("capturability.json")
    pol, lim = c["measured"]["policy"], c["bounds"]["step optimiser's limits"]
    return (f"**Result.** The shipped policy withstands {_fmt_ns(pol)} N s (force forward / left / backward / "
            f"right; `capturability.json`); with two steps the LIP allows {lim['forward']['2']:.0f} / "
            f"{lim['backward']['2']:.0f} N s fore and aft.")


def _line_02_collect(get, policy_dir, trials) -> str:
    import pandas as pd

    p = require(trials)
    t = pd.read_parquet(p, columns=["trial_id", "survived"]).groupby("trial_id")["survived"].first()
    return (f"**Result.** {len(t)} trials over the push range, {t.mean():.0%} of them survived "
            f"(`{relative(p)}`).")


def _line_03_tsne(get, policy_dir, trials) -> str:
    t = get("tsne.json")
    pur = ", ".join(f"{k} {v['lift']:.1f}" for k, v in t["neighbour_purity_k10"].items())
    return (f"**Result.** Silhouette of the strategy labels {t['silhouette_embedding']:.2f} in the embedding, "
            f"{t['silhouette_activations']:.2f} in the activations; neighbour lift {pur} (`tsne.json`).")


def _line_04_mjmpc(get, policy_dir, trials) -> str:
    t = get("table_ii.json")["paper_model"]
    ins = {a: t[a]["total"]["in_sample"]["mean"] for a in ("x", "z")}
    return (f"**Result.** With $t_f$ fitted to each trial (in-sample, its only parameter), the paper's closed-loop "
            f"MJMPC follows the policy's CoM with mean R^2 X {ins['x']:.2f} / Z {ins['z']:.2f} (`table_ii.json`).")


def _line_05_fit_tables(get, policy_dir, trials) -> str:
    t = get("table_ii.json")
    pm = t["paper_model"]
    cv = {a: pm[a]["total"]["cross_validated"]["mean"] for a in ("x", "z")}
    null = {a: pm[a]["total"]["null_constant_t_f"]["mean"] for a in ("x", "z")}
    return (f"**Result.** Table II: decoded with the paper's model, cross-validated R^2 X {cv['x']:.2f} / "
            f"Z {cv['z']:.2f} (one constant t_f: {null['x']:.2f} / {null['z']:.2f}) against the paper's "
            f"{t['paper']['x']['total']:.2f} / {t['paper']['z']['total']:.2f} (`table_ii.json`).")


def _line_06_feasibility(get, policy_dir, trials) -> str:
    f = get("feasibility.json")["paper_model"]
    return (f"**Result.** {f['mjmpc']['total'].get('share_feasible', float('nan')):.0%} of the decoded plans and "
            f"{f['policy']['total'].get('share_feasible', float('nan')):.0%} of the policy's motions stay within "
            f"{f['limits']['f_max_n']:.0f} N and {f['limits']['tau_max_nm']:.0f} N m (`feasibility.json`).")


def _line_07_wbc(get, policy_dir, trials) -> str:
    w = get("wbc_eval.json")
    return (f"**Result.** The engineered controller withstands {_fmt_ns(w['max_impulse_ns'])} N s (force forward / "
            f"left / backward / right) and {'survives' if w['shin_push_108ns']['survived'] else 'falls after'} "
            f"the 108 N s shin push (`wbc_eval.json`).")


def _line_08_human(get, policy_dir, trials) -> str:
    t = get("table_iii.json")
    raw = t["unfiltered"]["ours"]["total"]
    return (f"**Result.** Table III on the {t['label'].split(':')[0].strip()}, low-passed at {t['cutoff_hz']:g} Hz: "
            f"mean R^2 X {t['ours']['total']['X']:.2f} / Z {t['ours']['total']['Z']:.2f} (raw differences X "
            f"{raw['X']:.2f} / Z {raw['Z']:.2f}), the paper's {t['paper']['total']['X']:.2f} / "
            f"{t['paper']['total']['Z']:.2f} (`table_iii.json`).")


def _line_09_discussion(get, policy_dir, trials) -> str:
    t, w = get("table_ii.json"), get("wbc_eval.json")
    ev = load_result(Path(resolve(policy_dir)) / "evaluation.json")
    pol = {d: v["policy"] for d, v in ev["max_impulse_ns"].items()}
    cv = {a: t["paper_model"][a]["total"]["cross_validated"]["mean"] for a in ("x", "z")}
    return (f"**Result.** Policy {_fmt_ns(pol)} N s, engineered controller {_fmt_ns(w['max_impulse_ns'])} N s; "
            f"decoded Table II X {cv['x']:.2f} / Z {cv['z']:.2f} against the paper's "
            f"{t['paper']['x']['total']:.2f} / {t['paper']['z']['total']:.2f}.")


#: The function that writes each chapter's closing result line (:func:`result_line`): ``(get, policy_dir,
#: trials) -> str``, ``get(name)`` reading a result file.
RESULT_LINES: dict[str, Callable] = {
    "01_train": _line_01_train,
    "02_collect": _line_02_collect,
    "03_tsne": _line_03_tsne,
    "04_mjmpc": _line_04_mjmpc,
    "05_fit_tables": _line_05_fit_tables,
    "06_feasibility": _line_06_feasibility,
    "07_wbc": _line_07_wbc,
    "08_human": _line_08_human,
    "09_discussion": _line_09_discussion,
}


def result_line(chapter: str, results_dir="data/results", policy_dir="data/policy", trials=None) -> str:
    """The one line (Markdown) that ends chapter ``chapter``: its result, formatted from its result
    file (``trials``: the chapter's trial file, for chapter 02)."""
    if chapter not in RESULT_LINES:
        raise ParameterError(f"chapter={chapter!r} has no result line: allowed {', '.join(RESULT_LINES)}")
    r = Path(resolve(results_dir))
    return RESULT_LINES[chapter](lambda name: load_result(r / name), policy_dir, trials)
