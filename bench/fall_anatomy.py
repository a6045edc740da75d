"""How the lab policies' large pushes end (issue 46: why no policy steps forward), written to
``bench/results/fall_anatomy.json`` (atomically, with provenance).

    .venv/bin/python bench/fall_anatomy.py [--policies data/policy,lab-pd,...] [--impulses 60,80,100,120]

Each policy (a policy folder, or ``lab-pd``, the lab's PD hold) takes one pelvis push of each impulse
(N s) forward and backward (``direction_deg`` 0 and 180: a push from behind and from the front) at
:data:`vpush_lib.learning.quality.PUSH_TIME_S`, in its evaluation environment, watched 3 s
(:func:`vpush_lib.learning.quality.trace`); each episode is summarised by
:func:`vpush_lib.learning.quality.fall_anatomy`: lift-offs, when it fell, whether both feet were still
loaded at the fall, how far a loaded sole rose (a foot tipping onto its toe or heel), the CoM's travel.
Per policy and direction (``summary``): the falls, those with no lift-off and both feet loaded
(``no_step_falls``), the longest step along the push and when each fall's first lift-off came.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
OUT = ROOT / "bench" / "results" / "fall_anatomy.json"
POLICIES = ("data/runs/lab_offset_push1000_s0", "data/runs/lab_step_aimfwd_s0", "data/runs/lab_step_fwdedge_s0",
            "data/runs/lab_step_edge120_s0", "data/runs/lab_step_calm150_s0", "lab-pd")
DIRECTIONS = {"forward": 0.0, "backward": 180.0}


def main(argv: list[str] | None = None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--policies", default=",".join(POLICIES), help="comma list of policy folders or lab-pd")
    ap.add_argument("--impulses", default="60,80,100,120", help="comma list of impulses (N s)")
    args = ap.parse_args(argv)

    from vpush_lib.learning import policies, quality
    from vpush_lib.learning.evaluate import eval_env
    from vpush_lib.paths import relative, resolve_policy
    from vpush_lib.provenance import provenance, write_json
    from vpush_lib.sim.pushes import Push

    impulses = [float(v) for v in args.impulses.split(",")]
    out: dict = {}
    for spec in args.policies.split(","):
        name = spec if spec == "lab-pd" else relative(spec)
        pol = policies.load(spec if spec == "lab-pd" else resolve_policy(spec))
        env = eval_env(pol)
        rows = []
        try:
            for direction, deg in DIRECTIONS.items():
                for j in impulses:
                    push = Push(j, deg, "pelvis", quality.PUSH_TIME_S, quality.push_duration(env))
                    tr = quality.trace(pol, env, [push], quality.PUSH_TIME_S + 3.0)
                    rows.append({"impulse_ns": j, "direction": direction, **quality.fall_anatomy(tr, quality.PUSH_TIME_S, deg)})
                    print(name, rows[-1], flush=True)
        finally:
            env.close()
        by = {d: [r for r in rows if r["direction"] == d] for d in DIRECTIONS}
        out[name] = {"rows": rows, "summary": {d: {
            "falls": sum(r["fell"] for r in rs),
            "no_step_falls": sum(r["fell"] and r["lift_offs"] == 0 and r["both_loaded_at_end"] for r in rs),
            "longest_step_m": max((r["longest_step_m"] for r in rs), default=0.0),
            "first_lift_after_s_in_falls": [r["first_lift_after_s"] for r in rs if r["fell"]]} for d, rs in by.items()}}
    write_json(OUT, provenance({"policies": args.policies.split(","), "impulses_ns": impulses,
                                "push_time_s": quality.PUSH_TIME_S, "watch_s": 3.0}, seed=0, policies=out))
    print(OUT)
    return out


if __name__ == "__main__":
    main()
