"""vpush_lib.trials.store: a committed trial table is used only when its key matches, and a stale
or damaged one is never used."""

import os

import pandas as pd
import pytest

from vpush_lib.trials import rollouts, store
from vpush_lib.trials.rollouts import CollectConfig, write_parquet


def _table(folder, key, parts, n=50, **meta):
    df = pd.DataFrame({"trial_id": range(n), "t": [0.01 * i for i in range(n)]})
    path = folder / f"trials_{key}.parquet"
    write_parquet(df, path, {"cache_key": key, "n_rows": n, "params": {"n_trials": 5}, "wall_time_s": 60.0,
                             **parts, **meta})
    return path


PARTS = {"policy_digest": "p1", "code_digest": "c1", "settings": "s1"}


def test_a_table_whose_key_matches_is_reused_and_fresh_skips_it(tmp_path, monkeypatch):
    path = _table(tmp_path, "abc", PARTS)
    monkeypatch.delenv(store.FRESH_ENV, raising=False)
    assert store.reusable(tmp_path, "trials", "abc") == path
    assert store.reusable(tmp_path, "trials", "other") is None  # another key: collected anew
    monkeypatch.setenv(store.FRESH_ENV, "1")
    assert store.reusable(tmp_path, "trials", "abc") is None


def test_a_changed_code_digest_gives_another_key_so_the_committed_table_is_not_used(tmp_path, monkeypatch):
    monkeypatch.delenv(store.FRESH_ENV, raising=False)
    cfg = CollectConfig(n_trials=5)
    key = rollouts.cache_key("p1", cfg, {"sense_hz": 100.0})
    _table(tmp_path, key, rollouts.key_parts("p1", cfg, {"sense_hz": 100.0}))
    assert store.reusable(tmp_path, "trials", key) is not None
    monkeypatch.setattr(rollouts, "code_digest", lambda files: "changed code")  # the code that shapes a trial
    new_key = rollouts.cache_key("p1", cfg, {"sense_hz": 100.0})
    assert new_key != key and store.reusable(tmp_path, "trials", new_key) is None
    line = store.why_collect(tmp_path, "trials", rollouts.key_parts("p1", cfg, {"sense_hz": 100.0}), "data/policy", 2000)
    assert line.startswith("trials for data/policy: code digest changed, collecting 2000 trials, about ")
    assert line.endswith(f"{round(2000 * 60.0 / 5 / 60)} min")  # at the newest table's own rate


def test_a_fresh_build_collects_each_table_once(tmp_path, monkeypatch):
    """With VPUSH_FRESH=1 a table from before the build is collected anew, and one the build has
    collected (created since it began) is reused, also by the processes it starts (the chapters'
    kernels), which inherit the build's beginning through the variable."""
    import subprocess
    import sys
    from datetime import datetime, timedelta, timezone

    monkeypatch.setenv(store.FRESH_ENV, "1")
    since = store.fresh_since()
    assert abs(float(os.environ[store.FRESH_ENV]) - since) < 1e-6 and store.fresh_since() == since
    stamp = lambda dt: {"created_utc": (datetime.fromtimestamp(since, timezone.utc) + dt).isoformat(timespec="seconds")}  # noqa: E731
    old = _table(tmp_path, "old", PARTS, **stamp(timedelta(seconds=-5)))
    new = _table(tmp_path, "new", PARTS, **stamp(timedelta(seconds=30)))
    _table(tmp_path, "undated", PARTS)
    assert store.reusable(tmp_path, "trials", "old") is None and store.reusable(tmp_path, "trials", "undated") is None
    assert store.reusable(tmp_path, "trials", "new") == new
    child = subprocess.run([sys.executable, "-c", "from vpush_lib.trials import store; import sys; "
                            "print(store.reusable(sys.argv[1], 'trials', 'new'), store.reusable(sys.argv[1], 'trials', 'old'), "
                            "repr(store.fresh_since()))", str(tmp_path)], capture_output=True, text=True, check=True)
    assert child.stdout.split() == [str(new), "None", repr(since)]  # the build's beginning, not the child's
    assert old.is_file()  # reusable reads, it never removes


def test_why_collect_names_the_settings_or_the_policy(tmp_path, monkeypatch):
    monkeypatch.delenv(store.FRESH_ENV, raising=False)
    assert "no table for this policy" in store.why_collect(tmp_path, "trials", PARTS, "x", 10)
    _table(tmp_path, "abc", PARTS)
    assert "settings changed" in store.why_collect(tmp_path, "trials", {**PARTS, "settings": "s2"}, "x", 10)
    assert "the policy changed" in store.why_collect(tmp_path, "trials", {**PARTS, "policy_digest": "p2"}, "x", 10)
    monkeypatch.setenv(store.FRESH_ENV, "1")
    assert "a fresh build" in store.why_collect(tmp_path, "trials", PARTS, "x", 10)


def test_why_collect_compares_the_table_of_the_same_settings(tmp_path, monkeypatch):
    """Of a policy's tables of several settings (a pelvis set and an off-CoM set), the one with the
    same settings says what changed, and its rate gives the time, even when another is newer."""
    monkeypatch.delenv(store.FRESH_ENV, raising=False)
    _table(tmp_path, "pelvis", PARTS, wall_time_s=600.0)  # 120 s per trial
    newer = _table(tmp_path, "off_com", {**PARTS, "settings": "s2"})
    os.utime(newer, (newer.stat().st_mtime + 10, newer.stat().st_mtime + 10))
    line = store.why_collect(tmp_path, "trials", {**PARTS, "code_digest": "c2"}, "x", 10)
    assert line == "trials for x: code digest changed, collecting 10 trials, about 20 min"
    assert "settings changed" in store.why_collect(tmp_path, "trials", {**PARTS, "settings": "s3"}, "x", 10)
    monkeypatch.setenv(store.FRESH_ENV, "1")  # a fresh build times itself by the table it recollects
    assert store.why_collect(tmp_path, "trials", PARTS, "x", 10) == ("trials for x: a fresh build (VPUSH_FRESH=1), "
                                                                     "collecting 10 trials, about 20 min")


def test_a_truncated_table_is_an_error_that_names_the_file(tmp_path, monkeypatch):
    monkeypatch.delenv(store.FRESH_ENV, raising=False)
    path = _table(tmp_path, "abc", PARTS, n=2000)
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])
    with pytest.raises(store.TrialTableError, match=str(path)):
        store.reusable(tmp_path, "trials", "abc")


def test_a_table_that_is_not_what_its_name_says_is_an_error(tmp_path, monkeypatch):
    monkeypatch.delenv(store.FRESH_ENV, raising=False)
    path = _table(tmp_path, "abc", PARTS)
    os.replace(path, tmp_path / "trials_xyz.parquet")  # renamed: its provenance still says abc
    with pytest.raises(store.TrialTableError, match="records key 'abc'"):
        store.reusable(tmp_path, "trials", "xyz")
    _table(tmp_path, "short", PARTS, n=10, n_rows=20)  # fewer rows than recorded
    with pytest.raises(store.TrialTableError, match="holds 10 rows"):
        store.reusable(tmp_path, "trials", "short")


def test_prune_removes_the_tables_no_result_uses(tmp_path):
    old, new = _table(tmp_path, "old", PARTS), _table(tmp_path, "new", PARTS)
    (tmp_path / "notes.txt").write_text("kept")
    assert store.prune(tmp_path, [new]) == [old]
    assert new.is_file() and not old.is_file() and (tmp_path / "notes.txt").is_file()


def test_one_chunk_runs_in_the_calling_process():
    seen = []
    frames = rollouts.joblib_frames(lambda x: os.getpid() + 0 * x, [(1,)], 2, lambda i, r: seen.append((i, r)))
    assert frames == [os.getpid()] and seen == [(0, os.getpid())]


def test_a_new_table_supersedes_the_same_policys_and_roles_old_one(tmp_path):
    old = _table(tmp_path, "old", PARTS, policy="data/policy", role="pelvis")
    off = _table(tmp_path, "off", PARTS, policy="data/policy", role="off_com")
    other = _table(tmp_path, "other", PARTS, policy="data/runs/x", role="pelvis")
    new = _table(tmp_path, "new", {**PARTS, "code_digest": "c2"}, policy="data/policy", role="pelvis")
    assert store.supersede(tmp_path, "trials", new) == [old]
    assert new.is_file() and off.is_file() and other.is_file() and not old.is_file()
    law = _table(tmp_path, "law", PARTS, policy="data/policy", role="pelvis", controller={"t_f_law": [0.4, 4.0]})
    assert store.supersede(tmp_path, "trials", law) == []  # another controller: another source
    here = _table(tmp_path, "here", {**PARTS, "code_digest": "c3"}, policy="/" + "home/a/vpush/data/policy/model.zip",
                  role="pelvis")
    there = _table(tmp_path, "there", {**PARTS, "code_digest": "c4"}, policy="/" + "srv/b/vpush/data/policy/model.zip",
                   role="pelvis")
    assert store.supersede(tmp_path, "trials", there) == [here]  # the same data/policy/model.zip, another checkout


def test_the_unpushed_trials_have_a_role_of_their_own():
    """The noise floor's unpushed trials beside the decoded pushes of the same policy: neither
    supersedes the other (a shared role removed the pushed table when the unpushed one was written)."""
    from dataclasses import replace

    from vpush_lib.trials.rollouts import CollectConfig

    c = CollectConfig()
    assert c.role == "pelvis" and c.off_com(10).role == "off_com"
    assert replace(c, impulse_range_ns=(0.0, 0.0), grid=0).role == "unpushed"
    assert replace(c, impulse_max_by_direction_ns=(50.0, 60.0, 70.0, 80.0)).role == "pelvis"


def test_the_catalogue_says_what_each_table_is_and_refuses_a_damaged_one(tmp_path):
    _table(tmp_path, "abc", PARTS, n=50, policy="/" + "home/someone/vpush/data/policy/model.zip", role="pelvis",
           params={"n_trials": 5, "impulse_range_ns": [0.0, 210.0], "impulse_max_by_direction_ns": [55.0, 93.5, 71.5, 88.0]})
    _table(tmp_path, "def", PARTS, n=7, role="unpushed", params={"n_trials": 2, "impulse_range_ns": [0.0, 0.0]})
    (tmp_path / "notes.parquet").write_bytes(b"not a table of any kind")  # not named <kind>_<key>: not listed
    rows = store.catalogue(tmp_path)
    assert [r["file"] for r in rows] == ["trials_abc.parquet", "trials_def.parquet"]
    a, b = rows
    assert (a["source"], a["role"], a["n_trials"], a["rows"]) == ("data/policy/model.zip", "pelvis", 5, 50)
    assert a["impulse_max_ns"] == [55.0, 93.5, 71.5, 88.0]  # matched per direction
    assert b["impulse_max_ns"] == 0.0 and b["rows"] == 7 and b["wall_time_s"] == 60.0
    assert a["bytes"] == (tmp_path / "trials_abc.parquet").stat().st_size
    path = tmp_path / "trials_def.parquet"
    renamed = path.rename(tmp_path / "trials_xyz.parquet")  # whole, but not the table its name says
    with pytest.raises(store.TrialTableError, match=str(renamed)):
        store.catalogue(tmp_path)
    renamed.rename(path)
    path.write_bytes(path.read_bytes()[:100])  # truncated
    with pytest.raises(store.TrialTableError, match=str(path)):
        store.catalogue(tmp_path)
