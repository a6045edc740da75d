"""The study's wall times on this machine, as the README states them (issue 48), in
``bench/results/timings.json``:

* ``reference_20_trials``: 20 of the shipped policy's trials collected in one process, the yardstick
  that tells a slow machine from a slow suite or book;
* ``make_test``: ``make test`` with a warm ``.venv`` (``CI=true``, as ``.ci/run``), and whether the
  small settings' results (which the chapters' tests read) were cached in ``data/cache`` at its start;
* ``make_book_fresh_clone``: ``make book`` in a fresh ``git clone`` of this checkout beside
  ``../shared``, venv included: it decodes the committed trial tables (``data/trials``). Its
  ``data/results`` is compared with this checkout's, provenance aside (``bench/results_diff.py``);
* ``make_book_FRESH``: ``make book FRESH=1`` in that clone: every trial table collected anew, its
  ``data/cache`` emptied first (the venv kept where it is there); its
  ``data/results`` compared with this checkout's as well (``bench/results/results_diff_FRESH.json``).

    python bench/timings.py [--only reference_20_trials,make_test,...] [--clone DIR] [--steps-from-logs]

A ``make book`` entry keeps its step times (``steps_s``, from its log), from which the next build
estimates its time left (``vpush_lib.report.progress``). Each part rewrites its own entry and keeps
the others; each entry records the load average when it started (a busy machine reads slow). The clone goes to ``--clone`` (default a sibling of this
checkout, ``../vpush_clone``, so that it finds ``../shared``) and is removed first when it exists.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from vpush_lib.provenance import git_revision, provenance, write_json  # noqa: E402
from vpush_lib.report.progress import step_times  # noqa: E402

OUT = ROOT / "bench" / "results" / "timings.json"
PARTS = ("reference_20_trials", "make_test", "make_book_fresh_clone", "make_book_FRESH")


def _run(cmd: list[str], cwd: Path, log: Path, env: dict[str, str] | None = None) -> dict:
    """Run ``cmd`` in ``cwd`` with its output in ``log``; its wall time, exit status and last lines."""
    load = os.getloadavg()[0]
    t = time.time()
    with open(log, "w") as f:
        rc = subprocess.call(cmd, cwd=cwd, stdout=f, stderr=subprocess.STDOUT, env={**os.environ, **(env or {})})
    wall = time.time() - t
    lines = log.read_text(errors="replace").splitlines()
    tail = [_local(line, cwd) for line in lines[-6:]]
    steps = step_times(lines)  # a build's step times: the next build's estimate of the time left
    return {"command": " ".join(cmd), "cwd": os.path.relpath(cwd, ROOT), "wall_s": round(wall, 1),
            "wall_min": round(wall / 60, 1), "rc": rc, "load_avg_1min_at_start": round(load, 2),
            "log": os.path.relpath(log, ROOT), "tail": tail, **({"steps_s": steps} if steps else {})}


def _local(line: str, cwd: Path) -> str:
    """``line`` with this machine's folders named relative to the checkout (a committed file carries no
    absolute path: tests/test_committed_paths.py)."""
    return line.replace(str(cwd), os.path.relpath(cwd, ROOT)).replace(str(ROOT), ".")


def _compare(clone: Path, name: str, note: str) -> dict:
    """``clone``'s ``data/results`` against this checkout's, provenance aside (``bench/results_diff.py``,
    written to ``bench/results/<name>``): how many files are identical, and which differ."""
    diff = ROOT / "bench" / "results" / name
    subprocess.check_call([sys.executable, str(ROOT / "bench" / "results_diff.py"), str(ROOT / "data" / "results"),
                           str(clone / "data" / "results"), "--out", str(diff), "--note", note])
    d = json.loads(diff.read_text())
    return {"results_identical": f"{d['n_identical']} of {d['n_files']}", "results_differ": d["differ"]}


def _small_results_cached() -> bool:
    """Whether the small settings' result files, which the chapters' tests read, are reused from the
    last build (``build_all(reuse=True)``: unchanged inputs, ``data/cache``); without them the suite
    first computes them, as on a fresh clone."""
    from vpush_lib.report import inputs
    from vpush_lib.report.results import settings_for

    s = settings_for("small")
    return inputs.reusable(s, inputs.inputs_digest(s)) is not None


def reference_20_trials() -> dict:
    """20 trials of ``data/policy`` in one process, the cache off."""
    import tempfile
    from dataclasses import replace

    from vpush_lib.report.book_settings import policy_collect_config, settings_for
    from vpush_lib.trials.rollouts import collect

    cfg = replace(policy_collect_config(settings_for("full")), n_trials=20, grid=0, n_jobs=1)
    load = os.getloadavg()[0]
    with tempfile.TemporaryDirectory() as d:
        t = time.time()
        collect("data/policy", cfg, d, use_cache=False, progress=False)
        wall = time.time() - t
    return {"what": "20 trials of data/policy, one process (vpush_lib.trials.rollouts.collect, n_jobs=1)",
            "wall_s": round(wall, 1), "s_per_trial": round(wall / 20, 2), "load_avg_1min_at_start": round(load, 2)}


def fresh_clone(clone: Path) -> Path:
    if clone.exists():
        shutil.rmtree(clone)
    subprocess.check_call(["git", "clone", "-q", str(ROOT), str(clone)])
    return clone


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", default=",".join(PARTS), help=f"comma-separated parts of {PARTS}")
    ap.add_argument("--clone", type=Path, default=ROOT.parent / "vpush_clone")
    ap.add_argument("--steps-from-logs", action="store_true",
                    help="run nothing: refresh the make book entries' step times (steps_s) from their logs")
    a = ap.parse_args(argv)
    parts = [p for p in a.only.split(",") if p]
    if bad := [p for p in parts if p not in PARTS]:
        ap.error(f"--only: unknown part(s) {bad}; known: {', '.join(PARTS)}")
    old = json.loads(OUT.read_text()) if OUT.is_file() else {}
    entries = {k: old[k] for k in PARTS if k in old}
    logs = ROOT / "data" / "cache" / "timings_logs"  # whole logs stay here (not committed); the file keeps tails
    logs.mkdir(parents=True, exist_ok=True)
    if a.steps_from_logs:
        for part in ("make_book_fresh_clone", "make_book_FRESH"):
            if part in entries and (log := ROOT / entries[part]["log"]).is_file():
                entries[part]["steps_s"] = step_times(log.read_text(errors="replace").splitlines())
        parts = []
    for part in parts:
        print(f"timing {part} ...", flush=True)
        if part == "reference_20_trials":
            entries[part] = reference_20_trials()
        elif part == "make_test":
            cached = _small_results_cached()
            entries[part] = {**_run(["make", "test"], ROOT, logs / "make_test.log", {"CI": "true"}),
                             "small_results_cached_at_start": cached}
        elif part == "make_book_fresh_clone":
            clone = fresh_clone(a.clone)
            entries[part] = {**_run(["make", "book"], clone, logs / "make_book_fresh_clone.log"),
                             "clone_of": git_revision(clone), "venv_included": True}
            if entries[part]["rc"] == 0:
                entries[part].update(_compare(clone, "results_diff_fresh_clone.json",
                                              "committed data/results against a fresh clone's make book"))
        elif part == "make_book_FRESH":
            warm = (a.clone / ".venv").is_dir()
            clone = a.clone if warm else fresh_clone(a.clone)
            shutil.rmtree(clone / "data" / "cache", ignore_errors=True)  # no decode of the last build reused
            entries[part] = {**_run(["make", "book", "FRESH=1"], clone, logs / "make_book_FRESH.log"),
                             "clone_of": git_revision(clone), "venv_included": not warm}
            if entries[part]["rc"] == 0:  # every trial recollected: the same numbers where collection is deterministic
                entries[part].update(_compare(clone, "results_diff_FRESH.json",
                                              "committed data/results against make book FRESH=1 (every trial recollected)"))
        print(f"  {part}: {json.dumps(entries[part])[:300]}", flush=True)
        write_json(OUT, {**provenance({"parts": list(entries)}), **entries})
    if a.steps_from_logs:
        write_json(OUT, {**provenance({"parts": list(entries)}), **entries})
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
