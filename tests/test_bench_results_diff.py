"""bench/results_diff.py: provenance aside, a moved number is found with its path and both values."""

import importlib.util
import json
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
spec = importlib.util.spec_from_file_location("results_diff", ROOT / "bench" / "results_diff.py")
rd = importlib.util.module_from_spec(spec)
spec.loader.exec_module(rd)


def _write(folder: Path, name: str, doc: dict) -> None:
    (folder / name).parent.mkdir(parents=True, exist_ok=True)
    (folder / name).write_text(json.dumps(doc))


def test_provenance_is_ignored_and_a_moved_number_is_named(tmp_path):
    old, new = tmp_path / "old", tmp_path / "new"
    base = {"params": {"n": 2000}, "ours": {"X": [0.5, float("nan")]}, "k": "a"}
    _write(old, "t.json", {**base, "created_utc": "2026-01-01", "git_revision": "a", "machine": {"cores": 2}})
    _write(new, "t.json", {**base, "created_utc": "2026-12-25", "git_revision": "b", "machine": {"cores": 16}})
    _write(old, "sub/u.json", {"ours": {"X": [0.5, 0.7]}, "gone": 1})
    _write(new, "sub/u.json", {"ours": {"X": [0.5, 0.8]}, "added": 2})
    _write(new, "only_new.json", {"a": 1})
    d = rd.diff_dirs(old, new)
    assert d["identical"] == ["t.json"]  # provenance differs, NaN equals NaN
    u = d["files"]["sub/u.json"]
    assert u["moved"] == [{"path": "ours.X[1]", "old": 0.7, "new": 0.8}]
    assert u["only_old"] == ["gone"] and u["only_new"] == ["added"]
    assert d["files"]["only_new.json"] == {"identical": False, "missing_in": "old"}
    assert sorted(d["differ"]) == ["only_new.json", "sub/u.json"]


def test_the_cli_writes_its_file_and_refuses_a_missing_folder(tmp_path, capsys):
    (tmp_path / "a").mkdir()
    out = tmp_path / "diff.json"
    assert rd.main([str(tmp_path / "a"), str(tmp_path / "a"), "--out", str(out)]) == 0
    assert json.loads(out.read_text())["n_files"] == 0
    with pytest.raises(SystemExit) as e:
        rd.main([str(tmp_path / "a"), str(tmp_path / "nope"), "--out", str(tmp_path / "x.json")])
    assert e.value.code == 2
    assert "new:" in capsys.readouterr().err and not (tmp_path / "x.json").exists()
