"""protocol_summary(): what a policy's whole chain of runs was trained under (issue 20's check)."""

import json
import subprocess

from vpush_lib.learning.registry import PROTOCOL_LINKS_REVISION, protocol_summary
from vpush_lib.paths import ROOT


def _prov(folder, rev, timesteps, wall_s, env=None, init_from=None, pushes=None):
    folder.mkdir(parents=True)
    (folder / "provenance.json").write_text(json.dumps({
        "git_revisions": [{"at_timesteps": 0, "revision": rev}], "total_timesteps": timesteps, "wall_time_s": wall_s,
        "params": {"env": env or {}, "init_from": init_from, "pushes": pushes or {}}}))


def test_the_chain_is_followed_and_summed(tmp_path):
    old = subprocess.run(["git", "-C", str(ROOT), "rev-parse", PROTOCOL_LINKS_REVISION + "~1"], capture_output=True,
                         text=True, check=True).stdout.strip()
    _prov(tmp_path / "parent", PROTOCOL_LINKS_REVISION, 3_000_000, 7200.0)
    _prov(tmp_path / "child", PROTOCOL_LINKS_REVISION, 1_000_000, 3600.0, env={"obs_noise_std": 0.01},
          init_from=str(tmp_path / "parent"))
    s = protocol_summary(tmp_path / "child")
    assert [c["timesteps"] for c in s["chain"]] == [1_000_000, 3_000_000]
    assert s["total_timesteps"] == 4_000_000 and abs(s["total_training_h"] - 3.0) < 1e-12
    assert s["push_links"] == ["pelvis", "torso"] and not s["controller_derived_starts"] and not s["drop_starts"]
    assert s["chain"][0]["obs_noise_std"] == 0.01
    # an older revision's default pushed the legs too: unknown unless the weights are recorded
    _prov(tmp_path / "legacy", old, 10, 1.0, env={"reference_prob": 0.3, "reference_states": "r.npz"})
    legacy = protocol_summary(tmp_path / "legacy")
    assert legacy["push_links"] is None and legacy["controller_derived_starts"]
    _prov(tmp_path / "explicit", old, 10, 1.0, pushes={"link_weights": {"pelvis": 1.0}})
    assert protocol_summary(tmp_path / "explicit")["push_links"] == ["pelvis"]


def test_ship_archives_the_old_policy_and_records_the_protocol(tmp_path):
    import pytest

    from vpush_lib.learning.registry import SHIP_FILES, ship

    run = tmp_path / "run"
    _prov(run, PROTOCOL_LINKS_REVISION, 5, 10.0)
    for f in SHIP_FILES:
        if f != "provenance.json":
            (run / f).write_text(f)
    policy = tmp_path / "policy"
    policy.mkdir()
    (policy / "model.zip").write_text("old")
    with pytest.raises(FileExistsError, match="archive"):
        ship(run, policy, policy)
    (run / "evaluation.json").unlink()
    with pytest.raises(FileNotFoundError, match="evaluation.json"):
        ship(run, policy, tmp_path / "archive")
    (run / "evaluation.json").write_text("{}")
    summary = ship(run, policy, tmp_path / "archive")
    assert (tmp_path / "archive" / "model.zip").read_text() == "old" and (policy / "model.zip").read_text() == "model.zip"
    prov = json.loads((policy / "provenance.json").read_text())
    assert prov["protocol"] == summary and prov["total_timesteps"] == 5  # the record itself unchanged


def test_a_parent_copied_under_another_name_is_found_through_the_run_record(tmp_path, monkeypatch):
    """A child trained from a copy of its parent (init_from names a folder that is gone) is followed
    to the parent its run.json names, as the registry keeps it (``data/runs/<id>``)."""
    from vpush_lib.learning import registry

    monkeypatch.setattr(registry, "ROOT", tmp_path)
    _prov(tmp_path / "data" / "runs" / "parent", PROTOCOL_LINKS_REVISION, 3_000_000, 7200.0)
    _prov(tmp_path / "child", PROTOCOL_LINKS_REVISION, 1_000_000, 3600.0, init_from="/gone/copy_of_parent")
    import pytest

    with pytest.raises(FileNotFoundError, match="copy_of_parent"):
        protocol_summary(tmp_path / "child")
    (tmp_path / "child" / "run.json").write_text(json.dumps({"parent": "data/runs/parent"}))
    s = protocol_summary(tmp_path / "child")
    assert s["total_timesteps"] == 4_000_000 and s["chain"][1]["folder"].endswith("parent")


def test_a_child_of_a_policy_shipped_then_replaced_is_followed_to_its_own_parent(tmp_path, monkeypatch):
    """A child recorded with init_from ``data/policy`` started from the run shipped then; once another
    run is shipped there, the chain follows the parent its run.json names, not the folder's new run."""
    from vpush_lib.learning import registry

    monkeypatch.setattr(registry, "ROOT", tmp_path)
    runs = tmp_path / "data" / "runs"
    for rid, steps in (("before", 3_000_000), ("now", 7)):
        _prov(runs / rid, PROTOCOL_LINKS_REVISION, steps, 3600.0)
        (runs / rid / "run.json").write_text(json.dumps({"id": rid}))
    _prov(tmp_path / "data" / "policy", PROTOCOL_LINKS_REVISION, 7, 3600.0)  # "now" shipped whole
    (tmp_path / "data" / "policy" / "run.json").write_text(json.dumps({"id": "now"}))
    _prov(tmp_path / "child", PROTOCOL_LINKS_REVISION, 1_000_000, 3600.0, init_from="data/policy")
    (tmp_path / "child" / "run.json").write_text(json.dumps({"id": "child", "parent": "before"}))
    s = protocol_summary(tmp_path / "child")
    assert [c["folder"].rsplit("/", 1)[-1] for c in s["chain"]] == ["child", "before"]
    assert s["total_timesteps"] == 4_000_000
