"""``build_all(reuse=True)`` computes nothing when the inputs of the last complete build are unchanged,
and everything again when any input changed or a file is missing; ``inputs_digest`` follows the
settings and the policies' files."""

import shutil

from vpush_lib.report import inputs, results


def test_reuse_skips_an_unchanged_build_and_reruns_a_changed_one(fake_steps, monkeypatch, tmp_path):
    calls = fake_steps
    s = results.settings_for("small", results_dir=str(tmp_path / "results"), wbc=True)
    digest = {"value": "a"}
    monkeypatch.setattr(inputs, "inputs_digest", lambda _s: digest["value"])
    results.build_all(s, log=None, reuse=True)  # no stamp yet: computes
    assert calls == ["first", "second"]
    done = results.build_all(s, log=None, reuse=True)  # same inputs: reused
    assert calls == ["first", "second"] and done == {n: s.results / f"{n}.json" for n in ("first", "second")}
    results.build_all(s, log=None)  # without reuse: always computes
    assert len(calls) == 4
    digest["value"] = "b"  # an input changed
    results.build_all(s, log=None, reuse=True)
    assert len(calls) == 6
    (s.results / "second.json").unlink()  # a file is missing
    results.build_all(s, log=None, reuse=True)
    assert len(calls) == 8
    results.build_all(s, only=["first"], log=None, reuse=True)  # a partial build is never reused, nor stamped
    assert calls[-1] == "first" and len(calls) == 9
    results.build_all(s, log=None, reuse=True)
    assert len(calls) == 9


def test_the_inputs_digest_follows_the_settings_and_the_policy_files(tmp_path, monkeypatch):
    policy = tmp_path / "policy"
    policy.mkdir()
    (policy / "model.zip").write_bytes(b"weights")
    s = results.settings_for("small", policy=str(policy), second_policy=str(policy))
    d0 = inputs.inputs_digest(s)
    assert inputs.inputs_digest(s) == d0
    assert inputs.inputs_digest(results.settings_for(s, n_trials=s.n_trials + 1)) != d0
    (policy / "model.zip").write_bytes(b"other weights")
    assert inputs.inputs_digest(s) != d0
    shutil.rmtree(policy)
    policy.mkdir()
    (policy / "model.zip").write_bytes(b"weights")
    assert inputs.inputs_digest(s) == d0
    monkeypatch.setenv("VPUSH_VALKYRIE_DIR", str(tmp_path))
    assert inputs.inputs_digest(s) != d0


def test_an_unknown_step_is_named_with_the_known_ones(tmp_path):
    """``only`` naming no step stops with a ParameterError that lists the steps, on any settings."""
    import pytest

    from vpush_lib.errors import ParameterError

    s = results.settings_for("small", results_dir=str(tmp_path / "results"))
    assert not s.clean_tree
    with pytest.raises(ParameterError, match="unknown result 'no_such_step'.*tsne"):
        results.build_all(s, only=["no_such_step"], log=None)
    assert not (tmp_path / "results").exists()  # nothing written
