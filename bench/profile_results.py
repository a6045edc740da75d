"""Where the CPU of a results build goes: a py-spy profile of ``vpush results`` summarised as JSON.

    pip install py-spy                         # into any environment: not in the lock
    py-spy record --subprocesses -r 50 -f raw -o results.raw -- .venv/bin/python -m vpush_lib results --settings full > results.log
    .venv/bin/python bench/profile_results.py results.raw results.log REV   # -> bench/results/results_profile.json

``REV`` is the revision the profiled build ran at (default: this checkout's).

Every sample (all processes: the build and its joblib workers) goes to the first group whose frame
is on its stack (:data:`GROUPS`, in order), else to ``other``; core-seconds are samples / rate.
Beside them, each step's wall time from the build's log (``  <step>: <file> in <n> s``).
"""

from __future__ import annotations

import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

#: (group, function name on the stack, or a folder of its file when it ends with ``/``), first match wins.
GROUPS = (
    ("engineered controller trials (500 Hz WBC)", "run_controller_trial"),
    ("engineered controller, other episodes (max impulse, replays)", "EngineeredController.episode"),
    ("policy trials, lab environment (1 kHz physics)", "LabPushEnv.step"),
    ("policy trials, study environment", "ValkyriePushEnv.step"),
    ("policy trials, other (reset, frames)", "run_trial"),
    ("t-SNE", "embed"),
    ("a0-fitted decoding (documented negative)", "A0FittedDecoder"),
    ("decoding: in-sample t_f fits", "_fit_rows"),
    ("decoding: held-out scores", "_score_held_out"),
    ("decoding: other (closed loops, rungs, outputs)", "decoding/"),
)


def summarise(raw: Path, log: Path | None, rate: float = 50.0) -> dict:
    groups = {name: 0 for name, _ in GROUPS} | {"other": 0}
    total = 0
    for line in raw.read_text().splitlines():
        stack, _, n = line.rpartition(" ")
        if not stack or not n.isdigit():
            continue
        total += int(n)
        name = next((g for g, frame in GROUPS if (frame if frame.endswith("/") else f"{frame} (") in stack), "other")
        groups[name] += int(n)
    steps = {}
    if log is not None:
        for m in re.finditer(r"^\s+(\w+): \S+ in (\d+) s$", log.read_text(), re.M):
            steps[m.group(1)] = int(m.group(2))
    return {"sample_rate_hz": rate, "core_s_total": total / rate,
            "core_s_by_group": {g: v / rate for g, v in sorted(groups.items(), key=lambda kv: -kv[1])},
            "step_wall_s": steps, "wall_s_sum_of_steps": sum(steps.values())}


def main(argv: list[str]) -> int:
    from vpush_lib.provenance import provenance, write_json

    if len(argv) not in (1, 2, 3):
        print(__doc__)
        return 2
    raw, log = Path(argv[0]), Path(argv[1]) if len(argv) > 1 else None
    out = ROOT / "bench" / "results" / "results_profile.json"
    write_json(out, provenance({"raw": raw.name, "log": log.name if log else None}, seed=0,
                               revision=argv[2] if len(argv) > 2 else None, **summarise(raw, log)))
    print(out.read_text())
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
