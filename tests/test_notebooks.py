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
