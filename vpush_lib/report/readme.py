"""The study's headline numbers, read from its result files, and the README block that shows them.

``python -m vpush_lib.report.readme`` rewrites the block of ``README.md`` between the lines
``<!-- numbers -->`` and ``<!-- /numbers -->`` from the committed files (``data/policy/evaluation.json``
and ``data/results/*.json``), and the block of ``data/README.md`` between ``<!-- trials -->`` and
``<!-- /trials -->`` from the committed trial tables (``data/trials/``, :func:`trials_block`);
``--check`` only reports whether the blocks are current (exit status 1 if not).
``tests/report/test_report.py`` fails when a README number differs from its file.

Impulses are in N s and listed by the direction of the *force* (:data:`vpush_lib.sim.pushes.DIRECTIONS`):
a forward force is a push from behind, a backward one a push from the front.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path
from typing import Any

from ..errors import ParameterError
from ..learning.policy_facts import FORCE_ORDER
from ..paths import ROOT, SECOND_DIR, load_result

__all__ = ["FORCE_ORDER", "EVALUATION", "WBC_EVAL", "CAPTURABILITY", "TABLE_II", "TABLE_II_A0_FITTED", "SECOND_TABLE_II",
           "CONTROLLER_DECODING", "impulses", "headline_numbers", "numbers_block", "current_block", "update_readme",
           "compare_max_impulse", "trials_block", "update_data_readme", "times_block", "main"]

"""The order in which per-direction impulses are listed (force directions)."""

BEGIN, END = "<!-- numbers -->", "<!-- /numbers -->"
"""The lines that delimit the generated block in README.md."""
TRIALS_BEGIN, TRIALS_END = "<!-- trials -->", "<!-- /trials -->"
"""The lines that delimit the generated list of trial tables in data/README.md."""
DATA_README = ROOT / "data" / "README.md"
TIMES_BEGIN, TIMES_END = "<!-- times -->", "<!-- /times -->"
"""The lines that delimit the generated sentence of wall times in README.md."""
TIMINGS = "bench/results/timings.json"

EVALUATION = "data/policy/evaluation.json"
WBC_EVAL = "data/results/wbc_eval.json"
CAPTURABILITY = "data/results/capturability.json"
TABLE_II = "data/results/table_ii.json"
TABLE_II_A0_FITTED = "data/results/table_ii_a0_fitted.json"
#: The second policy's Table II (:func:`vpush_lib.report.results.second_policy_tables`).
SECOND_TABLE_II = f"data/results/{SECOND_DIR}/table_ii.json"
CONTROLLER_DECODING = "data/results/controller_decoding.json"


def impulses(by_direction: dict[str, float]) -> str:
    """``"90 / 80 / 160 / 95"``: the impulses (N s) of ``by_direction`` in :data:`FORCE_ORDER`,
    rounded to whole N s."""
    return " / ".join(f"{by_direction[d]:.0f}" for d in FORCE_ORDER)


def _load(root: str | os.PathLike, rel: str) -> Any:
    return load_result(Path(root) / rel)


def headline_numbers(root: str | os.PathLike = ROOT) -> list[dict[str, str]]:
    """The headline numbers of the study, each ``{"what", "ours", "paper", "file"}`` (``file``
    relative to ``root``), read from the result files under ``root``: max impulse of the learned
    policy, the PD baseline and the engineered controller (N s, force forward / left / backward /
    right), the linear inverted pendulum's bound, Table II (the decoder, cross-validated, beside the
    constant-t_f null, ``table_ii.json``) and the decoder's validation (``controller_decoding.json``).
    The old a0-fitted table (``table_ii_a0_fitted.json``, :data:`TABLE_II_A0_FITTED`) is the documented
    negative of chapter III-B and not a headline.
    A missing file raises :class:`vpush_lib.paths.MissingInputError` naming it."""
    ev, wbc = _load(root, EVALUATION), _load(root, WBC_EVAL)
    cap, t2, val = _load(root, CAPTURABILITY), _load(root, TABLE_II), _load(root, CONTROLLER_DECODING)
    second_file = Path(root) / SECOND_TABLE_II
    second = _load(root, SECOND_TABLE_II) if second_file.is_file() else None  # decoded beside it, when built
    mi = ev["max_impulse_ns"]
    lim = cap["bounds"]["step optimiser's limits"]
    n_last = str(cap["params"]["n_steps"][-1])  # the most steps computed (the side bound saturates)
    side = min(lim[d][n_last] for d in ("left", "right"))
    sep = cap["models"]["step optimiser's limits"]["separation_max_m"]
    def cv_null(table: dict) -> str:
        tot = {a: table[a]["total"] for a in ("x", "z")}
        cv = " / ".join(f"{tot[a]['cross_validated']['mean']:.2f}" for a in ("x", "z"))
        null = " / ".join(f"{tot[a]['null_constant_t_f']['mean']:.2f}" for a in ("x", "z"))
        return f"{cv} ({null})"

    return [
        {"what": "max impulse, learned policy (N s; force forward / left / backward / right)",
         "ours": impulses({d: mi[d]["policy"] for d in FORCE_ORDER}), "paper": "up to 210", "file": EVALUATION},
        {"what": "same, PD holding the pose", "ours": impulses({d: mi[d]["pd_baseline"] for d in FORCE_ORDER}),
         "paper": "n/a", "file": EVALUATION},
        {"what": "same, engineered controller (MJMPC + QP)", "ours": impulses(wbc["max_impulse_ns"]),
         "paper": "not run", "file": WBC_EVAL},
        {"what": f"pendulum bound (N s): fore / aft, 2 steps; sides, feet <= {sep:.2f} m apart",
         "ours": f"{lim['forward']['2']:.0f} / {lim['backward']['2']:.0f}; {side:.0f}", "paper": "n/a",
         "file": CAPTURABILITY},
        {"what": "Table II, cross-validated R^2 X / Z (null: one t_f); the study-env policy's",
         "ours": cv_null(t2["paper_model"]) + (f"; {cv_null(second['paper_model'])}" if second else ""),
         "paper": f"{t2['paper']['x']['total']:.2f} / {t2['paper']['z']['total']:.2f}", "file": TABLE_II},
        {"what": "the decoder's validation, CV R^2 X / Z (null): synthetic MJMPC; engineered controller",
         "ours": f"{cv_null(val['rung_a']['table'])}; {cv_null(val['rung_b']['table'])}", "paper": "n/a",
         "file": CONTROLLER_DECODING},
    ]


def numbers_block(root: str | os.PathLike = ROOT) -> str:
    """The Markdown table of :func:`headline_numbers`, between the :data:`BEGIN` and :data:`END` lines."""
    rows = ["| what | this study | paper | file |", "|---|---|---|---|"]
    rows += [f"| {r['what']} | {r['ours']} | {r['paper']} | `{r['file']}` |" for r in headline_numbers(root)]
    return "\n".join([BEGIN, *rows, END])


def current_block(text: str, name: str = "README.md", begin: str = BEGIN, end: str = END) -> str:
    """The block of ``text`` from the ``begin`` line to the ``end`` line, both included;
    :class:`ParameterError` naming ``name`` if either marker is missing or they are out of order."""
    i, j = text.find(begin), text.find(end)
    if i < 0 or j < i:
        raise ParameterError(f"{name}: no block between {begin!r} and {end!r}")
    return text[i:j + len(end)]


def _replace_block(path: Path, begin: str, end: str, new: str, write: bool) -> bool:
    text = path.read_text()
    old = current_block(text, str(path), begin, end)
    if old != new and write:
        path.write_text(text.replace(old, new))
    return old != new


def trials_block(root: str | os.PathLike = ROOT) -> str:
    """The Markdown list of the trial tables under ``root/data/trials`` (:func:`vpush_lib.trials.store.catalogue`):
    per file what produced it, its role, trials and largest impulse, rows, size and the collection's
    time, between the :data:`TRIALS_BEGIN` and :data:`TRIALS_END` lines."""
    from ..trials.store import catalogue

    folder = Path(root) / "data" / "trials"
    tables = catalogue(folder) if folder.is_dir() else []
    rows = ["| file | produced by | role | trials | largest impulse (N s) | rows | MB | collected in (min) |",
            "|---|---|---|---|---|---|---|---|"]
    for t in tables:
        top = t["impulse_max_ns"]
        top = " / ".join(f"{v:.0f}" for v in top) if isinstance(top, list) else "" if top is None else f"{top:.0f}"
        wall = "" if t["wall_time_s"] is None else f"{t['wall_time_s'] / 60:.0f}"
        rows.append(f"| `{t['file']}` | {t['source']} | {t['role']} | {t['n_trials']} | {top} | {t['rows']} | "
                    f"{t['bytes'] / 1e6:.1f} | {wall} |")
    total = sum(t["bytes"] for t in tables) / 1e6
    rows.append(f"\n{len(tables)} tables, {total:.1f} MB in all.")
    return "\n".join([TRIALS_BEGIN, *rows, TRIALS_END])


def update_data_readme(readme: str | os.PathLike = DATA_README, root: str | os.PathLike = ROOT,
                       write: bool = True) -> bool:
    """Replace the trials block of ``readme`` (``data/README.md``) by :func:`trials_block` of ``root``;
    returns whether it changed (with ``write=False`` nothing is written: a check)."""
    return _replace_block(Path(readme), TRIALS_BEGIN, TRIALS_END, trials_block(root), write)


def times_block(root: str | os.PathLike = ROOT) -> str:
    """One sentence of the wall times measured on this machine (``bench/results/timings.json``,
    ``bench/timings.py``): ``make book`` on a fresh clone and with ``FRESH=1``, ``make test`` warm,
    and the 20-trial yardstick; a part not measured is left out. Between the :data:`TIMES_BEGIN`
    and :data:`TIMES_END` lines."""
    path = Path(root) / TIMINGS
    t = load_result(path) if path.is_file() else {}
    said = []
    if (e := t.get("make_book_fresh_clone")) and e.get("rc") == 0:
        said.append(f"`make book` {e['wall_min']:.0f} min on a fresh clone (venv included)")
    if (e := t.get("make_book_FRESH")) and e.get("rc") == 0:
        said.append(f"{e['wall_min']:.0f} min with `FRESH=1`")
    if (e := t.get("make_test")) and e.get("rc") == 0:
        said.append(f"`make test` {e['wall_min']:.1f} min warm")
    if e := t.get("reference_20_trials"):
        said.append(f"beside {e['wall_s']:.0f} s for 20 trials")
    cores = (t.get("machine") or {}).get("cores")
    text = (f"On {cores} cores: " + "; ".join(said) + f" (`{TIMINGS}`).") if said else ""
    return "\n".join([TIMES_BEGIN, text, TIMES_END]) if text else f"{TIMES_BEGIN}\n{TIMES_END}"


def update_readme(readme: str | os.PathLike = ROOT / "README.md", root: str | os.PathLike = ROOT,
                  write: bool = True) -> bool:
    """Replace the numbers block of ``readme`` by :func:`numbers_block` of ``root``, and its times
    block, where it has one, by :func:`times_block`; returns whether either changed (with
    ``write=False`` nothing is written: a check)."""
    changed = _replace_block(Path(readme), BEGIN, END, numbers_block(root), write)
    text = Path(readme).read_text()
    if TIMES_BEGIN in text:
        changed = _replace_block(Path(readme), TIMES_BEGIN, TIMES_END, times_block(root), write) or changed
    return changed


def compare_max_impulse(a: dict[str, float], b: dict[str, float], name_b: str) -> str:
    """How the max impulses ``a`` compare with ``b`` (both N s by force direction), over the
    directions of :data:`FORCE_ORDER` present in both, grouped by outcome, e.g. ``"more than PD
    forward (95 against 45 N s) and backward (75 against 30 N s); less to the right (80 against
    85 N s)"``; equal values read "as much as"."""
    where = {"forward": "forward", "backward": "backward", "left": "to the left", "right": "to the right"}
    groups: dict[str, list[str]] = {"more than": [], "as much as": [], "less than": []}
    for d in (d for d in FORCE_ORDER if d in a and d in b):
        rel = "more than" if a[d] > b[d] else "less than" if a[d] < b[d] else "as much as"
        groups[rel].append(f"{where[d]} ({a[d]:.0f} against {b[d]:.0f} N s)")
    out = []
    for rel, items in groups.items():
        if items:
            listed = items[0] if len(items) == 1 else ", ".join(items[:-1]) + " and " + items[-1]
            out.append(f"{rel} {name_b} {listed}" if not out else f"{rel.removesuffix(' than')} {listed}")
    return "; ".join(out)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description="Rewrite the numbers block of README.md from the result files.")
    ap.add_argument("--readme", default=str(ROOT / "README.md"))
    ap.add_argument("--data-readme", default=str(DATA_README))
    ap.add_argument("--check", action="store_true", help="only check; exit status 1 if a block is stale")
    args = ap.parse_args(argv)
    stale = [name for name, changed in ((args.readme, update_readme(args.readme, write=not args.check)),
                                        (args.data_readme, update_data_readme(args.data_readme, write=not args.check)))
             if changed]
    if args.check and stale:
        print(f"{', '.join(stale)}: a generated block differs from its files; run python -m vpush_lib.report.readme")
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
