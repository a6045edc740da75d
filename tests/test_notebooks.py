"""The book: every notebook runs with small parameters, the book builds, pages render offline.

The notebooks execute into book/chapters (the same place `make book-small` puts them), then one
test renders the book from those executed copies, and one opens the pages in headless Chromium.
"""

import importlib.util
import os
import re
import shutil
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
spec = importlib.util.spec_from_file_location("book_build", ROOT / "book" / "build.py")
build = importlib.util.module_from_spec(spec)
spec.loader.exec_module(build)
NAMES = [p.stem for p in sorted((ROOT / "notebooks").glob("*.ipynb"))]
CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")


def test_every_chapter_is_in_the_toc():
    toc = (ROOT / "book" / "_toc.yml").read_text()
    assert NAMES and all(f"chapters/{n}" in toc for n in NAMES)


@pytest.mark.parametrize("name", NAMES)
def test_notebook_runs_with_small_settings(name, valkyrie_dir):
    build.CHAPTERS.mkdir(parents=True, exist_ok=True)
    out = build.execute(name, build.SETTINGS["small"].get(name, {}), {}, "test", force=True)
    import nbformat

    nb = nbformat.read(out, as_version=4)
    errors = [o for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", []) if o.get("output_type") == "error"]
    assert not errors


def test_human_notebook_runs_on_recordings_folder(tmp_path, valkyrie_dir):
    """Given a folder of C3D and tabular trials, chapter IV runs on them with no code change."""
    import numpy as np
    import papermill as pm

    from vpush_lib import human
    from vpush_lib.human_surrogate import surrogate_trials

    rec = tmp_path / "recordings"
    rec.mkdir()
    df, _ = surrogate_trials(10, seed=4)
    df[["trial_id", "t", "com_x", "com_z", "impulse_ns", "push_time_s"]].to_csv(rec / "lab.csv", index=False)
    n = 150
    t = np.arange(n) / 100.0
    sway = 0.05 * np.sin(np.pi * np.clip(t - 0.3, 0, 1))
    base = {"HEAD": (0, 0, 1.7), "LSHO": (0, .2, 1.45), "RSHO": (0, -.2, 1.45), "LELB": (0, .25, 1.15),
            "RELB": (0, -.25, 1.15), "LWRA": (0, .25, .9), "RWRA": (0, -.25, .9), "LHIP": (0, .1, .95),
            "RHIP": (0, -.1, .95), "LKNE": (0, .1, .5), "RKNE": (0, -.1, .5), "LANK": (0, .1, .08),
            "RANK": (0, -.1, .08), "LTOE": (.15, .1, .02), "RTOE": (.15, -.1, .02)}
    mk = {m: np.column_stack([np.full(n, v[0]) + sway, np.full(n, v[1]), np.full(n, v[2])]) for m, v in base.items()}
    ta = np.arange(n * 10) / 1000.0
    human.write_c3d(rec / "subject1.c3d", 100.0, mk, np.where((ta >= .3) & (ta < .4), 300.0, 0.0), 1000.0)
    out = tmp_path / "08.ipynb"
    pm.execute_notebook(str(ROOT / "notebooks" / "08_human.ipynb"), str(out), cwd=str(ROOT), kernel_name="python3",
                        progress_bar=False, parameters={"human_data": str(rec), "k": 3,
                                                        "results_dir": str(tmp_path / "results")})
    text = out.read_text()
    assert "recordings from" in text and "11 trials" in text


def test_invalid_parameter_fails_in_first_cell(tmp_path, valkyrie_dir):
    import papermill as pm

    with pytest.raises(pm.PapermillExecutionError) as err:
        pm.execute_notebook(str(ROOT / "notebooks" / "02_collect.ipynb"), str(tmp_path / "bad.ipynb"),
                            parameters={"n_trials": -5}, cwd=str(ROOT), kernel_name="python3", progress_bar=False)
    assert "n_trials" in str(err.value) and "allowed" in str(err.value)
    assert "check_params" in err.value.source  # the validating cell right after the parameters


def test_book_builds_from_executed_copies():
    missing = [n for n in NAMES if not (build.CHAPTERS / f"{n}.ipynb").is_file()]
    assert not missing, f"run the notebook tests first: {missing}"
    index = build.render()
    assert index.is_file()
    for n in NAMES:
        assert (index.parent / "chapters" / f"{n}.html").is_file()
    assert (index.parent / "_static" / "plotly.min.js").is_file()


def _dom(page: Path, profile: Path) -> str:
    cmd = [CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
           "--disable-component-update", "--disable-sync", "--no-first-run", f"--user-data-dir={profile}",
           "--virtual-time-budget=15000", "--dump-dom", page.as_uri()]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=120).stdout


def test_pages_draw_plots_and_math_in_chromium(tmp_path):
    if CHROMIUM is None:
        if os.environ.get("CI") == "true":
            pytest.fail("chromium is required in CI (.ci/run installs it)")
        pytest.skip("chromium is not installed: `apt-get install chromium` to run this check")
    html = ROOT / "book" / "_build" / "html"
    assert (html / "index.html").is_file(), "the book test must run first"
    checked = 0
    for n in NAMES:
        page = html / "chapters" / f"{n}.html"
        src = page.read_text()
        dom = _dom(page, tmp_path / n)
        n_plots = src.count('class="plotly-graph-div"')
        if n_plots:
            assert dom.count('class="main-svg"') >= n_plots, f"{n}: plotly did not draw"
            checked += 1
        if re.search(r'class="math', src):
            assert "mjx-container" in dom, f"{n}: MathJax did not render"
    assert checked >= 5
