"""Provenance records and atomic files."""

import json

import numpy as np
import pytest

from vpush_lib.provenance import atomic_path, params_hash, provenance, to_jsonable, write_json


def test_provenance_fields():
    p = provenance({"a": np.float32(1.5), "b": (1, 2)}, seed=3, extra=np.arange(2))
    assert p["seed"] == 3 and p["params"] == {"a": 1.5, "b": [1, 2]} and p["extra"] == [0, 1]
    assert "numpy" in p["versions"] and p["machine"]["cores"] >= 1 and p["git_revision"]
    json.dumps(p)


def test_atomic_write_leaves_nothing_on_failure(tmp_path):
    target = tmp_path / "out.json"
    with pytest.raises(RuntimeError):
        with atomic_path(target) as tmp:
            tmp.write_text("half")
            raise RuntimeError("interrupted")
    assert not target.exists() and not list(tmp_path.iterdir())
    write_json(target, {"x": np.int64(2)})
    assert json.loads(target.read_text()) == {"x": 2} and oct(target.stat().st_mode)[-3:] == "644"


def test_params_hash_is_stable_and_sensitive():
    assert params_hash({"a": 1, "b": 2}) == params_hash({"b": 2, "a": 1})
    assert params_hash({"a": 1}) != params_hash({"a": 2})
    assert to_jsonable({"t": (np.bool_(True),)}) == {"t": [True]}


def test_non_finite_numbers_are_written_as_null(tmp_path):
    import json

    import numpy as np

    from vpush_lib.provenance import write_json

    path = write_json(tmp_path / "r.json", {"a": float("nan"), "b": np.float32("inf"), "c": [1.5, np.nan]})
    text = path.read_text()
    assert "NaN" not in text and "Infinity" not in text
    assert json.loads(text) == {"a": None, "b": None, "c": [1.5, None]}


def test_provenance_says_whether_the_versions_are_the_locks():
    from vpush_lib.paths import installed_from_lock
    from vpush_lib.provenance import provenance

    rec = provenance({}, seed=0)
    assert rec["installed_from_lock"] is installed_from_lock()


def test_load_pickle_reads_pickles_from_the_flat_layout():
    """Pickles made before the subpackages name classes by the old modules (vpush_lib.pushes)."""
    import io
    import pickle

    from vpush_lib.provenance import MOVED_MODULES, load_pickle
    from vpush_lib.sim.pushes import Push

    push = Push(impulse_ns=40.0)
    old = pickle.dumps(push, protocol=0).replace(b"vpush_lib.sim.pushes", b"vpush_lib.pushes")
    assert b"vpush_lib.pushes\n" in old
    assert load_pickle(io.BytesIO(old)) == push
    assert MOVED_MODULES["vpush_lib.env"] == "vpush_lib.envs.push_env"


def test_the_code_digest_follows_the_sources(tmp_path):
    from vpush_lib.provenance import code_digest

    (tmp_path / "sim").mkdir()
    (tmp_path / "sim" / "a.py").write_text("x = 1\n")
    (tmp_path / "b.py").write_text("y = 2\n")
    d0 = code_digest(("sim", "b.py"), root=tmp_path)
    assert d0 == code_digest(("b.py", "sim"), root=tmp_path)
    (tmp_path / "sim" / "notes.txt").write_text("not code")
    assert code_digest(("sim", "b.py"), root=tmp_path) == d0
    (tmp_path / "sim" / "a.py").write_text("x = 2\n")
    assert code_digest(("sim", "b.py"), root=tmp_path) != d0
    with pytest.raises(FileNotFoundError, match="nothing"):
        code_digest(("nothing",), root=tmp_path)


def test_every_cache_key_holds_the_code_that_made_it(monkeypatch):
    from vpush_lib import provenance
    from vpush_lib.trials import rollouts
    from vpush_lib.trials.rollouts import CollectConfig

    for parts in (provenance.TRIAL_CODE, provenance.CONTROLLER_CODE, provenance.FIT_CODE):
        assert len(provenance.code_digest(parts)) == 16  # every named source exists
    k0 = rollouts.cache_key("p", CollectConfig(), {})
    monkeypatch.setattr(rollouts, "code_digest", lambda parts: "another tree")
    assert rollouts.cache_key("p", CollectConfig(), {}) != k0


def test_committed_results_come_from_a_clean_tree():
    import json

    from vpush_lib.paths import ROOT

    files = sorted((ROOT / "data" / "results").glob("*.json"))
    assert files
    dirty = [f.name for f in files if json.loads(f.read_text()).get("git_revision", "").endswith("-dirty")]
    assert not dirty, f"result files built from a modified tree: {dirty} (rebuild with vpush results on a clean tree)"


def test_full_results_refuse_a_modified_tree(monkeypatch):
    from vpush_lib import provenance
    from vpush_lib.errors import ParameterError
    from vpush_lib.report import results

    monkeypatch.setattr(provenance, "git_revision", lambda root=None: "abc-dirty")
    with pytest.raises(ParameterError, match="clean tree"):
        results.build_all("full", only=["tf_models"], log=None)


def test_rewriting_a_result_file_leaves_the_revision_clean(tmp_path):
    """A build writes data/results file by file, and may collect a trial table anew and remove the
    one it supersedes: the files it rewrote or removed do not make the code dirty; any other tracked
    change does."""
    import subprocess

    from vpush_lib.provenance import git_revision

    def git(*args):
        subprocess.run(["git", *args], cwd=tmp_path, check=True, capture_output=True)

    git("init", "-q")
    (tmp_path / "data" / "results").mkdir(parents=True)
    (tmp_path / "data" / "results" / "r.json").write_text("{}\n")
    (tmp_path / "data" / "trials").mkdir()
    (tmp_path / "data" / "trials" / "trials_old.parquet").write_bytes(b"PAR1")
    (tmp_path / "code.py").write_text("x = 1\n")
    git("add", ".")
    git("-c", "user.name=t", "-c", "user.email=t@t", "commit", "-qm", "init")
    assert not git_revision(tmp_path).endswith("-dirty")
    (tmp_path / "data" / "results" / "r.json").write_text('{"a": 1}\n')
    (tmp_path / "data" / "trials" / "trials_old.parquet").unlink()  # superseded by a new table
    (tmp_path / "data" / "trials" / "trials_new.parquet").write_bytes(b"PAR1")
    assert not git_revision(tmp_path).endswith("-dirty")
    (tmp_path / "code.py").write_text("x = 2\n")
    assert git_revision(tmp_path).endswith("-dirty")
