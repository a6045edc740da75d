"""Build the book: the library writes the result files, papermill executes every notebook with its
parameters (the notebooks only read those files and plot), Jupyter Book renders them.

    python book/build.py --settings full    # the paper's settings (make book)
    python book/build.py --settings small   # small settings, same book (make book-small, CI)

First ``vpush_lib.report.results.build_all`` (``vpush results``) (re)computes every file of
``data/results/`` (small settings: ``data/cache/results_small/``), a line per result, unless their
inputs are those of their last complete build on this checkout (``vpush_lib.report.inputs``: a stamp
in ``data/cache/``, so a fresh clone always computes them). An executed chapter is reused when the
notebook, its parameters and the library are unchanged (hash in ``book/chapters/.cache.json``), so
a rebuild after a text change takes seconds. Each step's line gives the time so far and the time
left, estimated from the last measured build of its kind (``vpush_lib.report.progress``:
``bench/results/timings.json``, the fresh clone's or ``FRESH=1``'s step times).
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import re
import shutil
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
BOOK = ROOT / "book"
CHAPTERS = BOOK / "chapters"
NOTEBOOKS = ROOT / "notebooks"

sys.path.insert(0, str(ROOT))
from vpush_lib.report.progress import TimeLeft  # noqa: E402 (the repository's own package)
from vpush_lib.report.results import SETTINGS as RESULT_SETTINGS  # noqa: E402
from vpush_lib.report.results import steps_to_run  # noqa: E402
from vpush_lib.trials.store import fresh  # noqa: E402


def chapter_parameters(r) -> dict[str, dict]:
    """Each chapter's papermill parameters for the result settings ``r``
    (:data:`vpush_lib.report.results.SETTINGS`): the small settings are defined there, once."""
    trials = dict(n_trials=r.n_trials, impulse_min=r.impulse_min, impulse_max=r.impulse_max, out_dir=r.out_dir)
    res = dict(results_dir=r.results_dir)
    return {
        "01_train": dict(train=True, timesteps=2048, train_out="data/cache/train_small") | res,
        "02_collect": trials | dict(settings=r.name),
        "03_tsne": trials | dict(max_points=r.max_points, perplexity=r.perplexity) | res,
        "04_mjmpc": trials | res,
        "05_fit_tables": trials | dict(settings=r.name, k=r.k, controller_trials=r.controller_trials,
                                       controller_impulse_max=r.controller_impulse_max) | res,
        "06_feasibility": trials | res,
        "07_wbc": dict(duration_s=2.0),  # the small settings evaluate no controller: data/results/wbc_eval.json
        "08_human": dict(n_trials=r.human_trials, k=r.human_k) | res,
        "09_discussion": {},  # reads data/results/ (the paper's settings): the small results lack wbc_eval.json
        "10_experiments": {},
    }


SETTINGS: dict[str, dict[str, dict]] = {
    "full": {},  # every notebook's own defaults are the paper's settings
    "small": chapter_parameters(RESULT_SETTINGS["small"]),
}


def _library_hash() -> str:
    h = hashlib.sha256()
    for f in sorted((ROOT / "vpush_lib").rglob("*")):
        if f.is_file() and f.suffix in (".py", ".csv", ".json"):
            h.update(f.read_bytes())
    for f in sorted((ROOT / "data" / "policy").rglob("*")):  # the shipped policy
        if f.is_file() and f.suffix in (".zip", ".pkl", ".json", ".csv"):
            h.update(f.read_bytes())
    for f in sorted((ROOT / "data" / "runs").rglob("*")):  # the run registry: records, logs, evaluations
        if f.is_file() and f.suffix in (".json", ".csv"):
            h.update(f.read_bytes())
    return h.hexdigest()


def execute(name: str, params: dict, cache: dict, lib_hash: str, force: bool = False,
            chapters: Path = CHAPTERS, progress: bool = False, clock=None) -> Path:
    """Execute ``notebooks/<name>.ipynb`` into ``<chapters>/<name>.ipynb`` (default ``book/chapters``,
    unless cached); a failing notebook raises and leaves no executed copy behind. A line per chapter
    with its time; with ``progress`` also papermill's bar over the cells and the notebook's output
    (its tqdm bars included) streamed to the terminal. ``clock``
    (:class:`vpush_lib.report.progress.TimeLeft`): told the chapter's time, or that it was reused."""
    import papermill as pm

    src = NOTEBOOKS / f"{name}.ipynb"
    out = Path(chapters) / f"{name}.ipynb"
    key = hashlib.sha256(src.read_bytes() + json.dumps(params, sort_keys=True).encode() + lib_hash.encode()).hexdigest()
    if not force and out.is_file() and cache.get(name) == key:
        print(f"  {name}: unchanged, reused", flush=True)
        if clock is not None:
            clock.skip([name])
        return out
    t0 = time.time()
    tmp = out.with_suffix(".tmp.ipynb")
    print(f"  {name}: executing ...", flush=True)
    # progress on the terminal: papermill's bar over the cells, and the notebook's stdout/stderr
    # streamed as it comes (stdout_file/stderr_file; log_output would print stderr twice, through
    # papermill's logger). Text tqdm bars arrive on stderr; widget bars (tqdm.auto with ipywidgets)
    # are display data and show only in the rendered chapter.
    pm.execute_notebook(str(src), str(tmp), parameters=params, cwd=str(ROOT), kernel_name="python3",
                        progress_bar=progress, log_output=False, stdout_file=sys.stdout if progress else None,
                        stderr_file=sys.stderr if progress else None)
    hide_injected_parameters(tmp)
    os.replace(tmp, out)
    cache[name] = key
    if clock is not None:
        clock.finished(name, time.time() - t0)
    print(f"  {name}: executed in {time.time() - t0:.0f} s", flush=True)
    return out


#: Lines a library prints from C at import (pybullet's banner): not the chapter's output.
BANNERS = ("pybullet build time:",)


def hide_injected_parameters(path: Path) -> None:
    """Tag papermill's injected-parameters cell ``remove-cell``: the reader sees no parameter code;
    drop :data:`BANNERS` lines from stream outputs (and a stream left empty by that)."""
    nb = json.loads(Path(path).read_text())
    changed = False
    for c in nb["cells"]:
        tags = c.get("metadata", {}).get("tags", [])
        if "injected-parameters" in tags and "remove-cell" not in tags:
            c["metadata"]["tags"] = [*tags, "remove-cell"]
            changed = True
        outs = []
        for o in c.get("outputs", []):
            if o.get("output_type") == "stream":
                text = o["text"] if isinstance(o["text"], str) else "".join(o["text"])
                kept = "".join(ln for ln in text.splitlines(keepends=True) if not ln.startswith(BANNERS))
                if kept != text:
                    changed = True
                    if not kept:
                        continue
                    o = {**o, "text": kept}
            outs.append(o)
        if "outputs" in c:
            c["outputs"] = outs
    if changed:
        Path(path).write_text(json.dumps(nb, indent=1, ensure_ascii=False) + "\n")


def results(settings: str, force: bool = False, only: list[str] | None = None, clock=None) -> None:
    """Compute the result files with the library (``vpush_lib.report.results.build_all``), a line per
    result with the time left (``clock``, the whole book's); reused (unless ``force``) when their inputs (:func:`vpush_lib.report.inputs.inputs_digest`:
    the library, the policies, the lock and the settings) are those of their last complete build on
    this checkout and every file is there."""
    from vpush_lib.report import results as res

    t0 = time.time()
    print(f"the result files ({settings} settings) in {res.settings_for(settings).results}", flush=True)
    res.build_all(settings, only=only, log=lambda line: print(f"  {line}", flush=True), reuse=not force, clock=clock)
    print(f"results: {time.time() - t0:.0f} s", flush=True)


def render(book: Path = BOOK) -> Path:
    """Jupyter Book 1 render of the executed chapters in ``<book>/chapters``, warnings as errors,
    into ``<book>/_build/html``; returns its ``index.html``."""
    static = Path(book) / "_static"
    static.mkdir(exist_ok=True)
    import plotly

    shutil.copy(Path(plotly.__file__).parent / "package_data" / "plotly.min.js", static / "plotly.min.js")
    jb = Path(sys.executable).with_name("jupyter-book")
    cmd = [str(jb), "build", str(book), "--warningiserror", "--keep-going", "--quiet"]
    subprocess.run(cmd, check=True, cwd=ROOT)
    index = Path(book) / "_build" / "html" / "index.html"
    check_offline(index.parent)
    return index


def book_copy(dest: Path, chapters: Path) -> Path:
    """A copy of the book's sources (configuration, pages, ``_static``; not ``_build``, ``chapters``
    nor this script) in ``dest``, with the executed notebooks of ``chapters`` as its chapters."""
    skip = {"_build", "chapters", "build.py", "__pycache__"}
    dest.mkdir(parents=True, exist_ok=True)
    for p in BOOK.iterdir():
        if p.name not in skip:
            (shutil.copytree if p.is_dir() else shutil.copy)(p, dest / p.name)
    shutil.copytree(chapters, dest / "chapters", ignore=shutil.ignore_patterns(".*", "*.tmp.ipynb"))
    return dest


def check_offline(html_dir: Path) -> None:
    """Fail if any page loads a script or stylesheet from the network."""
    bad = re.compile(r"<(script|link)[^>]+(src|href)=\"(https?:)?//", re.I)
    offenders = [str(p.relative_to(html_dir)) for p in html_dir.rglob("*.html") if bad.search(p.read_text(errors="ignore"))]
    if offenders:
        raise SystemExit(f"pages load remote scripts or styles: {offenders[:5]}")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--settings", choices=sorted(SETTINGS), default="full")
    ap.add_argument("--only", nargs="*", default=None, help="execute only these notebooks (names without .ipynb)")
    ap.add_argument("--no-render", action="store_true", help="execute, do not render")
    ap.add_argument("--force", action="store_true", help="re-execute even when cached")
    ap.add_argument("--quiet", action="store_true", help="a line per chapter only (no cell bar, no notebook output)")
    ap.add_argument("--no-results", action="store_true", help="do not recompute the result files first")
    args = ap.parse_args(argv)
    CHAPTERS.mkdir(parents=True, exist_ok=True)
    cache_file = CHAPTERS / ".cache.json"
    cache = json.loads(cache_file.read_text()) if cache_file.is_file() else {}
    lib_hash = _library_hash() + args.settings
    names = [p.stem for p in sorted(NOTEBOOKS.glob("*.ipynb"))]
    t0 = time.time()
    todo = [n for n in names if args.only is None or n in args.only]
    clock = TimeLeft.measured(([] if args.no_results else steps_to_run(args.settings)) + todo
                              + ([] if args.no_render else ["render"]), fresh=fresh())
    if not args.no_results:
        results(args.settings, args.force, clock=clock)
    print(f"executing {len(todo)} notebooks ({args.settings} settings)", flush=True)
    for i, name in enumerate(todo, 1):
        print(f"[{i}/{len(todo)}] {name} ({time.time() - t0:.0f} s so far{clock.text()})", flush=True)
        execute(name, SETTINGS[args.settings].get(name, {}), cache, lib_hash, args.force, progress=not args.quiet,
                clock=clock)
        cache_file.write_text(json.dumps(cache, indent=1))
    if not args.no_render:
        t1 = time.time()
        print(f"rendering the book ({t1 - t0:.0f} s so far{clock.text()})", flush=True)
        index = render()
        print(f"  render: the html in {time.time() - t1:.0f} s", flush=True)
        print(f"book: {index} ({time.time() - t0:.0f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
