"""How long the decode of N trials takes with each registered decoder (issue 47: 2000 trials with all
four models in <= 10 min on this machine), written to bench/results/decode_models.json (atomically).

    .venv/bin/python bench/decode_models.py [N] [--trials FILE] [--n-jobs J]

Each model of :data:`vpush_lib.decoding.registry.MODELS` runs :func:`vpush_lib.decoding.fit.decode_frame`
(in-sample fit per trial and axis, k = 5 folds, held-out scores) on the same N trials: the first N
of the trial file ``FILE`` (a Parquet of :data:`vpush_lib.trials.rollouts.SCHEMA`), or without it
N trials of the paper's closed loop with steps (:func:`vpush_lib.decoding.validation.synthetic.closed_loop_trials`).
Wall seconds per model, their sum, and the sum scaled to 2000 trials (linear in the trials decoded).
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
OUT = ROOT / "bench" / "results" / "decode_models.json"


def main(argv: list[str] | None = None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("n", type=int, nargs="?", default=100, help="trials to decode")
    ap.add_argument("--trials", type=Path, default=None, help="trial Parquet file (default: synthetic closed loop)")
    ap.add_argument("--n-jobs", type=int, default=-1, help="local worker processes (-1: all cores)")
    args = ap.parse_args(argv)

    from vpush_lib.decoding import decoder, registry
    from vpush_lib.provenance import provenance, write_json

    if args.trials is None:
        from vpush_lib.decoding.validation.synthetic import closed_loop_trials

        df, _ = closed_loop_trials(args.n, seed=1)
        source = f"closed_loop_trials({args.n}, seed=1)"
    else:
        from vpush_lib.trials.rollouts import read_trials

        df = read_trials(args.trials)
        df = df[df["trial_id"].isin(sorted(df["trial_id"].unique())[:args.n])]
        source = str(args.trials)
    walls, decoded = {}, {}
    for name in registry.MODELS:
        t = time.perf_counter()
        res = decoder.decode_frame(df, k=5, n_jobs=args.n_jobs, decoder=registry.decoder(name))
        walls[name] = time.perf_counter() - t
        decoded[name] = len(res["trials"])
        print(f"{name}: {walls[name]:.1f} s for {decoded[name]} decoded trials", flush=True)
    wall = sum(walls.values())
    n = int(df["trial_id"].nunique())
    result = {"n_trials": n, "n_decoded": decoded, "source": source, "n_jobs": args.n_jobs, "cores": os.cpu_count(),
              "wall_s_by_model": walls, "wall_s": wall, "wall_s_2000_trials_scaled": wall * 2000 / max(1, n),
              "target_wall_s_2000_trials": 600}
    write_json(OUT, provenance({"n": args.n, "trials": source, "n_jobs": args.n_jobs}, seed=1, **result))
    print(OUT, f"{wall:.1f} s, scaled to 2000 trials {result['wall_s_2000_trials_scaled']:.0f} s")
    return result


if __name__ == "__main__":
    main()
