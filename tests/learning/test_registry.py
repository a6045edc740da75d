"""The run registry: every folder of data/runs has a run.json, and load_runs tables them."""

import json
from pathlib import Path

import pandas as pd
import pytest

from vpush_lib.learning.registry import COLUMNS, REQUIRED, load_runs, read_run
from vpush_lib.report.readme import FORCE_ORDER

ROOT = Path(__file__).resolve().parents[2]


def _record(rid, parent=None):
    return {"id": rid, "purpose": "p", "verdict": "v", "parent": parent,
            "commands": [{"at_timesteps": 0, "argv": ["vpush", "train", "--out", f"data/runs/{rid}"]}],
            "revisions": [{"at_timesteps": 0, "revision": "abc"}]}


def test_every_run_folder_has_a_record_and_the_registry_lists_it():
    folders = sorted(p for p in (ROOT / "data" / "runs").iterdir() if p.is_dir())
    assert folders and not [p.name for p in folders if not (p / "run.json").is_file()]
    loose = [p.name for p in (ROOT / "data" / "runs").iterdir() if p.is_file()]
    assert loose == ["index.json"], f"loose files in data/runs: {loose}"
    assert not (ROOT / "data" / "policy" / "alternatives").exists(), "runs live in data/runs now"
    df = load_runs(ROOT)
    assert list(df.columns) == list(COLUMNS) and df["id"].is_unique
    from vpush_lib.learning.registry import shipped_id

    shipped_whole = (ROOT / "data" / "runs" / shipped_id(ROOT) / "run.json").is_file()
    assert set(df["folder"]) == {f"data/runs/{p.name}" for p in folders} | (set() if shipped_whole else {"data/policy"})
    for parent in df["parent"].dropna():  # parents by id, each a registered run
        assert parent in set(df["id"]), f"parent {parent} is no run id"
    for row in df.itertuples():
        log = ROOT / row.folder / "training_log.csv"
        assert (not pd.isna(row.training_log)) == log.is_file()


def test_verdicts_quote_their_evaluation_files():
    """A verdict that cites evaluation.json carries that file's max impulses (force forward / left /
    backward / right), and one that cites decode_<n>_table_ii.json carries its X and Z."""
    for row in load_runs(ROOT).itertuples():
        folder = ROOT / row.folder
        ev = folder / "evaluation.json"
        if "evaluation.json" in row.verdict:
            mi = json.loads(ev.read_text())["policy"]["max_impulse_ns"]
            assert " / ".join(f"{mi[d]:.0f}" for d in FORCE_ORDER) in row.verdict, row.id
        for f in folder.glob("decode_*_table_ii.json"):
            if f.name in row.verdict:
                t = json.loads(f.read_text())["table"]
                assert f"X {t['x']['total']:.2f} / Z {t['z']['total']:.2f}" in row.verdict, (row.id, f.name)


def test_load_runs_reads_records_and_training_state(tmp_path):
    for rid, parent in (("one", None), ("two", "data/runs/one")):
        d = tmp_path / "data" / "runs" / rid
        d.mkdir(parents=True)
        (d / "run.json").write_text(json.dumps(_record(rid, parent)))
    (tmp_path / "data" / "runs" / "one" / "train_state.json").write_text(json.dumps({"timesteps": 1000, "wall_s": 7200.0}))
    (tmp_path / "data" / "runs" / "one" / "training_log.csv").write_text("timesteps\n0\n")
    df = load_runs(tmp_path).set_index("id")
    assert list(df.index) == ["one", "two"]
    assert df.loc["one", "timesteps"] == 1000 and df.loc["one", "wall_h"] == pytest.approx(2.0)
    assert df.loc["one", "training_log"] == "data/runs/one/training_log.csv" and pd.isna(df.loc["two", "training_log"])
    assert df.loc["two", "parent"] == "data/runs/one" and df.loc["two", "command"] == "vpush train --out data/runs/two"
    assert df.loc["one", "revision"] == "abc" and df.loc["one", "segments"] == 1
    assert load_runs(tmp_path / "nowhere").empty


@pytest.mark.parametrize("key", REQUIRED)
def test_a_record_missing_a_key_is_named(tmp_path, key):
    rec = _record("bad")
    del rec[key]
    f = tmp_path / "run.json"
    f.write_text(json.dumps(rec))
    with pytest.raises(ValueError, match=key) as err:
        read_run(f)
    assert str(f) in str(err.value)


def test_duplicate_ids_are_refused_naming_both_files(tmp_path):
    for folder in ("a", "b"):
        d = tmp_path / "data" / "runs" / folder
        d.mkdir(parents=True)
        (d / "run.json").write_text(json.dumps(_record("same")))
    with pytest.raises(ValueError, match="same") as err:
        load_runs(tmp_path)
    assert "runs/a/run.json" in str(err.value) and "runs/b/run.json" in str(err.value)


def test_a_run_shipped_whole_is_one_row_marked_shipped(tmp_path):
    """data/policy/run.json copied whole from a run (registry.ship of a run at its end) is that run's
    row, marked shipped, not a duplicate id; a different record under that id is still refused."""
    from vpush_lib.learning import registry

    for rid, parent in (("one", None), ("two", "one")):
        d = tmp_path / "data" / "runs" / rid
        d.mkdir(parents=True)
        (d / "run.json").write_text(json.dumps(_record(rid, parent)))
    policy = tmp_path / "data" / "policy"
    policy.mkdir(parents=True)
    (policy / "run.json").write_text(json.dumps(_record("two", "one")))
    rows = {r["id"]: r for r in registry.run_index(tmp_path)}
    assert sorted(rows) == ["one", "two"] and rows["two"]["folder"] == "data/runs/two"
    assert rows["two"]["shipped"] == "shipped" and rows["one"]["shipped"] == "no"
    (policy / "run.json").write_text(json.dumps(_record("two", None)))
    with pytest.raises(ValueError, match="different records"):
        load_runs(tmp_path)
    (policy / "run.json").write_text(json.dumps(_record("two_at_5k", "two")))  # a checkpoint: a row of its own
    rows = {r["id"]: r for r in registry.run_index(tmp_path)}
    assert rows["two_at_5k"]["folder"] == "data/policy" and rows["two_at_5k"]["shipped"] == "shipped"
    assert rows["two"]["shipped"] == "parent of the shipped checkpoint"


def test_the_committed_run_index_is_the_registry():
    """data/runs/index.json is what registry.run_index makes of the run records: every run with its
    alias, parent id, revision, purpose, verdict and whether it is shipped (regenerate it with
    registry.write_index after editing a run.json)."""
    from vpush_lib.learning import registry

    committed = json.loads((ROOT / registry.INDEX).read_text())["runs"]
    assert committed == json.loads(json.dumps(registry.run_index(ROOT)))
    ids = {r["id"] for r in committed}
    assert all(r["parent"] is None or r["parent"] in ids for r in committed)
    assert [r["shipped"] for r in committed].count("shipped") == 1


def test_an_unknown_parent_id_is_refused(tmp_path):
    from vpush_lib.learning import registry

    d = tmp_path / "data" / "runs" / "one"
    d.mkdir(parents=True)
    (d / "run.json").write_text(json.dumps(_record("one", "nobody")))
    with pytest.raises(ValueError, match="nobody"):
        registry.run_index(tmp_path)
