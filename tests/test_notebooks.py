"""The book: every notebook runs with small parameters, the book builds, pages render offline.

The notebooks execute into a temporary folder of this test session, each once, through the session
fixture ``run_chapter``; the fixture ``built_book`` renders the book from those fresh copies into
another temporary folder (executing any chapter not yet run, so that every book test also runs on its
own), and one test opens those pages in headless Chromium. Chapters give the same results whatever
the working directory, and a missing input stops a chapter naming the file.
"""

import importlib.util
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


@pytest.fixture(scope="session")
def small_results(valkyrie_dir) -> Path:
    """The result files of the small settings, written by the library (``vpush results --settings
    small``) into ``data/cache/results_small``, as ``book/build.py`` does before the chapters run;
    reused when their inputs are those of their last build on this checkout (``build_all(reuse=True)``,
    :func:`vpush_lib.report.inputs.inputs_digest`: a fresh clone, as in CI, computes them)."""
    from vpush_lib.report import results

    results.build_all("small", log=None, reuse=True)
    return results.SETTINGS["small"].results


@pytest.fixture(scope="session")
def session_chapters(tmp_path_factory) -> Path:
    """Where this session's notebook tests put their executed chapters."""
    return tmp_path_factory.mktemp("chapters")


def _outputs(nb) -> list[str]:
    """Every code cell's outputs as text: streams, errors, and each mime type of a result or
    display, except plotly figures (their div ids are random)."""
    texts = []
    for c in nb.cells:
        for o in c.get("outputs", []) if c.cell_type == "code" else []:
            if o.get("output_type") == "stream":
                texts.append(o.get("text", ""))
            elif o.get("output_type") == "error":
                texts.append("\n".join(o.get("traceback", [])))
            for mime, value in sorted(o.get("data", {}).items()):
                text = value if isinstance(value, str) else "".join(value) if isinstance(value, list) else str(value)
                if "plotly" not in text and "widget" not in mime:
                    texts.append(f"{mime}: {text}")
    return texts


def test_every_cell_has_an_id():
    """nbformat 4.5 cells carry ids (a cell without one warns now and fails in later nbformat)."""
    import json

    missing = [f"{n}[{i}]" for n in NAMES for i, c in enumerate(json.loads((ROOT / "notebooks" / f"{n}.ipynb").read_text())["cells"])
               if "id" not in c]
    assert not missing, f"cells without an id: {missing}"


def test_every_chapter_is_in_the_toc():
    toc = (ROOT / "book" / "_toc.yml").read_text()
    assert NAMES and all(f"chapters/{n}" in toc for n in NAMES)


def test_trial_chapters_read_the_trials_of_the_results_settings():
    """A chapter that pushes the policy (its parameters name ``n_trials`` and ``out_dir``) runs, in the
    small settings, on the very trials the small results were built from: each trial-shaping parameter
    it has (policy, n_trials, impulse range, seed, out_dir) is the results' setting; with the full
    settings its own default is the paper's, the full results' setting. The scale is typed nowhere
    but vpush_lib.settings: each cell reads n_trials, the impulse range, the seed and k from it."""
    import ast

    import nbformat

    from vpush_lib.report.results import SETTINGS as RS

    shaping = ("settings", "policy", "n_trials", "impulse_min", "impulse_max", "seed", "out_dir")
    attr = {"settings": "name"}  # the chapter's ``settings`` names the results' settings
    checked = 0
    for n in NAMES:
        nb = nbformat.read(ROOT / "notebooks" / f"{n}.ipynb", as_version=4)
        cell = next(c for c in nb.cells if "parameters" in c.metadata.get("tags", []))
        names = {t.id for node in ast.parse(cell.source).body if isinstance(node, ast.Assign)
                 for t in node.targets if isinstance(t, ast.Name)}
        space: dict = {}
        exec(cell.source, space)  # the cell reads the scale from vpush_lib.settings
        defaults = {k: space[k] for k in names}
        if not {"n_trials", "out_dir"} <= set(defaults):
            continue
        checked += 1
        for node in ast.parse(cell.source).body:  # the scale's numbers are read, never typed
            if isinstance(node, ast.Assign) and any(getattr(t, "id", "") in ("n_trials", "impulse_min", "impulse_max", "k")
                                                    for t in node.targets):
                assert not isinstance(node.value, ast.Constant), f"{n}: {ast.unparse(node)} types the scale"
        for name in shaping:
            if name in defaults:
                small = {**defaults, **build.SETTINGS["small"].get(n, {})}[name]
                assert small == getattr(RS["small"], attr.get(name, name)), f"{n}: {name} = {small!r} in the small settings"
                assert defaults[name] == getattr(RS["full"], attr.get(name, name)), f"{n}: {name} = {defaults[name]!r} by default"
    assert checked >= 5


#: What the tests change of the small settings: chapter I trains 256 steps (one TRPO update, enough to
#: exercise the training cells) and renders no snapshots (the snapshot cell is tested by make book-small).
TEST_OVERRIDES = {"01_train": dict(timesteps=256, snapshots=False)}


@pytest.fixture(scope="session")
def run_chapter(valkyrie_dir, small_results, session_chapters):
    """``run_chapter(name)``: the chapter executed on the small settings in this session, once (an
    error is kept and raised again to every test that asks for the chapter)."""
    done: dict[str, Path | BaseException] = {}

    def run(name: str) -> Path:
        if name not in done:
            params = dict(build.SETTINGS["small"].get(name, {}), **TEST_OVERRIDES.get(name, {}))
            try:
                done[name] = build.execute(name, params, {}, "test", force=True, chapters=session_chapters)
            except Exception as err:  # noqa: BLE001 - kept for the tests that need this chapter
                done[name] = err
        if isinstance(done[name], BaseException):
            raise done[name]
        return done[name]

    return run


@pytest.fixture(scope="session")
def built_book(run_chapter, tmp_path_factory, session_chapters) -> Path:
    """The book's HTML folder, rendered in this session from the chapters executed in it."""
    failed = []
    for n in NAMES:
        try:
            run_chapter(n)
        except Exception as err:  # noqa: BLE001 - named below
            failed.append(f"{n} ({type(err).__name__})")
    assert not failed, f"notebooks that failed in this test session: {failed}"
    book = build.book_copy(tmp_path_factory.mktemp("book") / "book", session_chapters)
    return build.render(book).parent


@pytest.mark.parametrize("name", NAMES)
def test_notebook_runs_with_small_settings(name, run_chapter):
    out = run_chapter(name)
    import nbformat

    nb = nbformat.read(out, as_version=4)
    errors = [o for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", []) if o.get("output_type") == "error"]
    assert not errors
    assert not [t for t in _outputs(nb) if "TqdmWarning" in t], "tqdm fell back to text: is ipywidgets installed?"
    assert not [t for t in _outputs(nb) if "Warning" in t], "a warning in the outputs"


@pytest.mark.parametrize("name, result", [("08_human", "table_iii.json"), ("09_discussion", None)])
def test_chapter_gives_the_same_results_from_any_folder(name, result, tmp_path, run_chapter, small_results):
    """Run from the root (as the book does: this session's run of the chapter), from notebooks/ (as
    Jupyter does) and from an unrelated folder: the same outputs, and the chapter writes nothing (the
    result file it reads from the small settings' relative results folder, resolved against the
    root, is unchanged)."""
    import nbformat
    import papermill as pm

    params = dict(build.SETTINGS["small"].get(name, {}))
    assert name not in TEST_OVERRIDES  # the session's run used these very parameters
    root = run_chapter(name)
    written = small_results / result if result else None
    before = written.read_bytes() if written else None
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    runs = {"root": {"outputs": _outputs(nbformat.read(root, as_version=4))}}
    for label, cwd in (("notebooks", ROOT / "notebooks"), ("elsewhere", elsewhere)):
        out = tmp_path / f"{label}.ipynb"
        pm.execute_notebook(str(ROOT / "notebooks" / f"{name}.ipynb"), str(out), parameters=params, cwd=str(cwd),
                            kernel_name="python3", progress_bar=False)
        runs[label] = {"outputs": _outputs(nbformat.read(out, as_version=4))}
        if written is not None:
            assert written.read_bytes() == before, f"{label}: the chapter rewrote {written}"
    assert runs["root"]["outputs"], "the chapter displayed nothing"
    assert runs["notebooks"] == runs["root"]
    assert runs["elsewhere"] == runs["root"]
    assert not (ROOT / "notebooks" / "data").exists() and not any(elsewhere.iterdir())


#: What a notebook cell must not do: write into a results folder (the library does, `vpush results`).
WRITES = re.compile(r"write_json|write_results|write_validation|\.to_json\(|\.to_csv\(|\.to_parquet\(|"
                    r"write_text\(|evaluate_controller\(|open\([^)]*['\"][wa]['\"]")


@pytest.mark.parametrize("name", NAMES)
def test_no_notebook_writes_results(name):
    """The chapters only read data/results/ (and the trials): no cell calls a writer of result files."""
    import nbformat

    nb = nbformat.read(ROOT / "notebooks" / f"{name}.ipynb", as_version=4)
    code = [re.sub(r"(?m)#.*$", "", c.source) for c in nb.cells if c.cell_type == "code"]  # comments may name writers
    bad = [src for src in code if WRITES.search(src) or ("results" in src and "mkdir" in src)]
    assert not bad, f"{name} writes results in a cell: {bad[0][:300]}"


#: Result files registered before the shipped data/results/ holds them: the next `vpush results --settings
#: full` writes them (fig10.json: issue 19). Empty this once they are committed; the test fails if one is shipped.
NOT_YET_SHIPPED: set[str] = set()


def test_every_result_file_has_its_library_function():
    from vpush_lib.paths import RESULT_CHAPTERS, RESULT_STEPS
    from vpush_lib.report import results

    assert set(results.RESULTS) == set(RESULT_CHAPTERS) == set(RESULT_STEPS)
    assert all(results.RESULTS[f].__name__ == RESULT_STEPS[f] for f in results.RESULTS)
    assert set(results.ORDER) == {f.__name__ for f in results.RESULTS.values()}
    shipped = {p.relative_to(ROOT / "data" / "results").as_posix() for p in (ROOT / "data" / "results").rglob("*.json")}
    assert set(results.RESULTS) - NOT_YET_SHIPPED <= shipped
    assert not NOT_YET_SHIPPED & shipped, "shipped now: remove it from NOT_YET_SHIPPED"
    assert not {"decoder_table_ii.json", "decoder_validation.json"} & shipped  # renamed: table_ii, controller_decoding


def test_missing_input_stops_the_chapter_naming_file_and_command(tmp_path, valkyrie_dir):
    """Chapter V on an empty results folder: the error names table_ii.json and `make book`."""
    import papermill as pm

    from vpush_lib.paths import RESULT_CHAPTERS, RESULT_STEPS

    with pytest.raises(pm.PapermillExecutionError) as err:
        pm.execute_notebook(str(ROOT / "notebooks" / "09_discussion.ipynb"), str(tmp_path / "09.ipynb"),
                            parameters={"results_dir": str(tmp_path / "empty")}, cwd=str(ROOT),
                            kernel_name="python3", progress_bar=False)
    assert err.value.ename == "MissingInputError"
    assert "table_ii.json" in err.value.evalue and "make book" in err.value.evalue
    assert f"vpush results --only {RESULT_STEPS['table_ii.json']}" in err.value.evalue
    assert RESULT_CHAPTERS["table_ii.json"] in err.value.evalue


def test_human_notebook_runs_on_recordings_folder(tmp_path, valkyrie_dir):
    """Given a folder of C3D and tabular trials, chapter IV runs on them with no code change."""
    import numpy as np
    import papermill as pm

    from vpush_lib.human import loaders as human
    from vpush_lib.human.surrogate import surrogate_trials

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


def test_book_builds_from_executed_copies(built_book):
    """The book renders from the chapters executed in this session (never an older copy on disk)."""
    assert (built_book / "index.html").is_file()
    for n in NAMES:
        page = built_book / "chapters" / f"{n}.html"
        assert page.is_file()
    assert (built_book / "_static" / "plotly.min.js").is_file()


#: The paper's diagrams drawn with graphviz, and the chapter that shows each.
DIAGRAMS = {"Fig. 4": "01_train", "Fig. 6": "05_fit_tables", "Fig. 8": "04_mjmpc", "Fig. 11": "07_wbc"}


def test_built_pages_show_no_code_of_parameters_nor_warnings_and_draw_the_diagrams(built_book):
    """What the reader sees: no warning in any cell output, no parameter check outside a hidden input
    (check_params cells are removed), and the four diagrams of the paper drawn (svg or graphviz img)."""
    html = built_book
    for n in NAMES:
        src = (html / "chapters" / f"{n}.html").read_text()
        assert not re.search(r"\w*Warning\b", src), f"{n}: a warning in the page"
        assert "check_params" not in src, f"{n}: the parameter check is visible"
        assert "injected-parameters" not in src, f"{n}: papermill's parameters are shown"
        assert "pybullet build time" not in src, f"{n}: pybullet's import banner is shown"
    for fig, n in DIAGRAMS.items():
        src = (html / "chapters" / f"{n}.html").read_text()
        assert fig in src and re.search(r'<(svg|object|img)[^>]*(graphviz|svg)', src), f"{n}: {fig} is not drawn"


def _dom(page: Path, profile: Path) -> str:
    cmd = [CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
           "--disable-component-update", "--disable-sync", "--no-first-run", f"--user-data-dir={profile}",
           "--virtual-time-budget=15000", "--dump-dom", page.as_uri()]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=120).stdout


def test_pages_draw_plots_and_math_in_chromium(tmp_path, built_book):
    if CHROMIUM is None:
        pytest.fail("chromium is missing: `make test` installs Debian's chromium (as root), or `apt-get install chromium`")
    from concurrent.futures import ThreadPoolExecutor

    html = built_book
    pages = {n: html / "chapters" / f"{n}.html" for n in NAMES}
    wanted = {n: (p.read_text().count('class="plotly-graph-div"'), bool(re.search(r'class="math', p.read_text())))
              for n, p in pages.items()}
    drawn = [n for n, (plots, math) in wanted.items() if plots or math]  # a page with neither has nothing to draw
    with ThreadPoolExecutor(2) as pool:  # two browsers at once, each with a profile of its own
        doms = dict(zip(drawn, pool.map(lambda n: _dom(pages[n], tmp_path / f"profile_{n}"), drawn)))
    checked = 0
    for n in drawn:
        n_plots, math = wanted[n]
        if n_plots:
            assert doms[n].count('class="main-svg"') >= n_plots, f"{n}: plotly did not draw"
            checked += 1
        if math:
            assert "mjx-container" in doms[n], f"{n}: MathJax did not render"
    assert checked >= 5
