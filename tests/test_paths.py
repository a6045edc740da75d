"""vpush_lib.paths: paths from the repository root, loud loaders, and the exact versions of the lock."""

import json
import re
import tomllib
from pathlib import Path

import pytest

from vpush_lib import paths

ROOT = Path(__file__).resolve().parents[1]


def test_root_is_the_repository():
    assert paths.ROOT == ROOT and (paths.ROOT / "pyproject.toml").is_file()


def test_relative_paths_resolve_against_the_root_not_the_cwd(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert paths.resolve("data/results") == ROOT / "data" / "results"
    assert paths.resolve(tmp_path / "x") == tmp_path / "x"  # absolute: unchanged
    assert paths.relative("data/results/table_ii.json") == "data/results/table_ii.json"
    assert paths.relative(tmp_path / "x") == str((tmp_path / "x").resolve())


def test_policy_specs_that_are_not_paths_stay(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert paths.resolve_policy("pd") == "pd" and paths.resolve_policy(None) is None
    assert paths.resolve_policy("tests.policies_for_tests:zero") == "tests.policies_for_tests:zero"
    assert paths.resolve_policy("data/policy") == str(ROOT / "data" / "policy")


def test_load_result_reads_the_file_from_any_cwd(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    f = ROOT / "data" / "results" / "table_ii.json"
    assert paths.load_result("data/results/table_ii.json") == json.loads(f.read_text())


@pytest.mark.parametrize("name, command", [
    ("data/no_such/table_ii.json", "make book"),  # a chapter's result
    ("data/no_such/table_ii.json", "vpush results --only " + paths.RESULT_STEPS["table_ii.json"]),
    ("data/no_such/second_policy/table_ii.json", "vpush results --only second_policy_tables"),  # not Table II's
    ("data/runs/zz/evaluation.json", "vpush evaluate data/runs/zz"),
    ("data/runs/zz/provenance.json", "vpush train --out data/runs/zz"),
    ("data/runs/zz/decode_400_gait.json", "vpush decode"),
])
def test_missing_file_raises_naming_it_and_its_command(name, command):
    with pytest.raises(paths.MissingInputError) as err:
        paths.load_result(name)
    assert isinstance(err.value, FileNotFoundError)
    assert Path(name).name in str(err.value) and command in str(err.value)


def test_lock_pins_exact_versions_without_cuda_wheels():
    pins = paths.read_lock()
    lines = [ln for ln in paths.LOCK.read_text().splitlines() if ln and not ln.startswith("#")]
    assert lines and all(re.fullmatch(r"[A-Za-z0-9_.\-\[\]]+==[^\s;]+", ln) for ln in lines), "name==version lines only"
    assert not [n for n in pins if n.startswith("nvidia-")]
    deps = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    torch_pin = next(d for d in deps["dependencies"] if d.startswith("torch=="))
    assert pins["torch"] == torch_pin.split("==", 1)[1]  # the CPU build's version, as pyproject pins it
    wanted = list(deps["dependencies"]) + [d for extra in ("book", "human") for d in deps["optional-dependencies"][extra]]
    wanted += [d for d in deps["optional-dependencies"]["dev"] if not d.startswith("vpush")]
    names = {re.sub(r"[-_.]+", "-", re.split(r"[<>=!~;\s\[]", d, maxsplit=1)[0]).lower() for d in wanted}
    names = {n for n in names if not (n == "kaleido" and "kaleido" not in pins)}
    assert not sorted(names - set(pins)), "pyproject dependencies missing from requirements.lock (make lock)"


def test_installed_versions_match_the_lock():
    """What `make` installs: every pin of requirements.lock, exactly (importlib.metadata)."""
    assert paths.lock_mismatches() == {}, "installed versions differ from requirements.lock"
    assert paths.installed_from_lock()


def test_a_lock_with_another_version_is_reported(tmp_path):
    from importlib.metadata import version

    lock = tmp_path / "requirements.lock"
    lock.write_text(f"# test\nnumpy=={version('numpy')}\nno-such-package==1.0\npytest==0.0.1\n")
    assert paths.lock_mismatches(lock) == {"no-such-package": ("1.0", None), "pytest": ("0.0.1", version("pytest"))}
    assert not paths.installed_from_lock(lock) and not paths.installed_from_lock(tmp_path / "absent.lock")


def test_make_and_conda_install_from_the_lock():
    """The Makefile's stamp depends on the lock (and the project's build: pyproject.toml, setup.py and
    the compiled PD's source) and installs it, then the project without deps; environment.yml
    installs the same lock."""
    make = (ROOT / "Makefile").read_text()
    assert re.search(r"^\$\(STAMP\): requirements\.lock pyproject\.toml setup\.py vpush_lib/sim/pdloop\.c$", make, re.M)
    assert "pip install -q -r requirements.lock" in make and "pip install -q --no-deps -e ." in make
    assert re.search(r"^\s+- -r requirements\.lock\b", (ROOT / "environment.yml").read_text(), re.M)
