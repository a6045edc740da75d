"""Trial collection: schema, provenance, failures recorded, identical data across backends."""

import hashlib

import numpy as np
import pandas as pd
import pytest

from vpush_lib.trials import rollouts
from vpush_lib.trials.rollouts import CollectConfig, collect, read_provenance, read_trials

SMALL = dict(n_trials=6, grid=2, chunk_size=2, impulse_range_ns=(0.0, 150.0), duration_s=1.2,
             push_time_s=0.2, activations_every=1)


def _content_hash(path) -> str:
    df = read_trials(path)
    return hashlib.sha256(pd.util.hash_pandas_object(df, index=False).values.tobytes()).hexdigest()


@pytest.fixture(scope="module")
def one_worker(tmp_path_factory, valkyrie_dir):
    out = tmp_path_factory.mktemp("trials1")
    return collect("pd", CollectConfig(n_jobs=1, **SMALL), out_dir=out, progress=False)


def test_schema_and_provenance(one_worker):
    df = read_trials(one_worker)
    assert list(df.columns[:len(rollouts.SCHEMA)]) == rollouts.SCHEMA
    assert df["trial_id"].nunique() == 6
    assert df.groupby("trial_id")["t"].apply(lambda t: np.all(np.diff(t) > 0)).all()
    prov = read_provenance(one_worker)
    assert prov["policy"] == "pd" and prov["seed"] == 0 and "git_revision" in prov
    assert prov["params"]["n_trials"] == 6
    statuses = set(df.groupby("trial_id")["status"].first())
    assert statuses <= {"ok", "fell", "diverged"}
    # a 150 N s push topples the PD baseline: recorded as a fall, not dropped
    big = df[df.impulse_ns == df.impulse_ns.max()]
    assert not big["survived"].iloc[0] and np.isfinite(big["fell_at_s"].iloc[0])


def test_cache_reuses_file(one_worker):
    again = collect("pd", CollectConfig(n_jobs=1, **SMALL), out_dir=one_worker.parent, progress=False)
    assert again == one_worker


def test_same_data_with_two_workers_and_dask(one_worker, tmp_path):
    two = collect("pd", CollectConfig(n_jobs=2, **SMALL), out_dir=tmp_path / "two", progress=False)
    from distributed import Client, LocalCluster

    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster, \
            Client(cluster) as client:
        dask = collect("pd", CollectConfig(n_jobs=1, **SMALL), out_dir=tmp_path / "dask", scheduler=client,
                       progress=False)
    h1, h2, h3 = _content_hash(one_worker), _content_hash(two), _content_hash(dask)
    assert h1 == h2 == h3


def test_bad_config_named():
    with pytest.raises(ValueError, match="n_trials"):
        CollectConfig(n_trials=0).validate()
    with pytest.raises(ValueError, match="impulse_range_ns"):
        CollectConfig(impulse_range_ns=(50.0, 10.0)).validate()


def test_callable_policy_and_failures_recorded(tmp_path, valkyrie_dir):
    path = collect("tests.policies_for_tests:broken", CollectConfig(n_jobs=1, **(SMALL | dict(n_trials=2))),
                   out_dir=tmp_path, progress=False)
    df = read_trials(path)
    assert df.groupby("trial_id")["status"].first().str.startswith("policy_error").all()


def test_the_trials_push_the_pelvis_and_the_off_com_set_pushes_elsewhere():
    """The study's trials push close to the CoM (Sec. IV-A), on the pelvis, where the decoded point
    mass is struck; the off-CoM set that is decoded beside them (``report.results``) pushes the
    torso, thighs and shins only, with impulses over the same range."""
    from vpush_lib.report.results import SETTINGS

    cfg = CollectConfig(n_trials=300)
    assert {p.link for p in rollouts.trial_pushes(cfg)} == {"pelvis"}
    off = rollouts.trial_pushes(cfg.off_com(SETTINGS["full"].off_com_trials))
    assert len(off) == SETTINGS["full"].off_com_trials and "pelvis" not in {p.link for p in off}
    assert {p.link for p in off} == set(rollouts.PUSH_LINKS) - {"pelvis"}
    assert 0.0 <= min(p.impulse_ns for p in off) and max(p.impulse_ns for p in off) <= cfg.impulse_range_ns[1]


def test_a_lab_preset_policy_is_collected_in_the_lab_environment(tmp_path, valkyrie_dir):
    """The lab preset's PD hold ('lab-pd') acts through the lab's low level: the trial file says so, and
    a 20 N s push it holds standing while its mid-range action (0) would crouch it down."""
    path = collect("lab-pd", CollectConfig(n_jobs=1, n_trials=2, grid=2, chunk_size=2, impulse_range_ns=(0.0, 20.0),
                                           duration_s=1.2, push_time_s=0.2), out_dir=tmp_path, progress=False)
    prov = read_provenance(path)
    assert prov["env_kwargs"]["preset"] == "lab" and prov["policy"] == "lab-pd"
    df = read_trials(path)
    assert df.groupby("trial_id")["survived"].first().all()
    assert float(df["com_z"].min()) > 0.95  # standing at its nominal height
    env = rollouts.trial_env(prov["env_kwargs"])
    try:
        assert type(env).__name__ == "LabPushEnv" and env.config.sim_hz == 1000.0
    finally:
        env.close()


def test_an_interrupted_collection_resumes_from_its_kept_chunks(one_worker, tmp_path, monkeypatch):
    """A collection stopped after its first chunk keeps that chunk; run again it reads it back, runs
    only the other chunks, and writes the table an uninterrupted collection writes; the kept chunks go."""
    cfg = CollectConfig(n_jobs=1, **SMALL)
    real, calls = rollouts.run_chunk, []

    def stop_after_one(*a):
        if calls:
            raise KeyboardInterrupt  # the machine went away
        calls.append(a[3])
        return real(*a)

    monkeypatch.setattr(rollouts, "run_chunk", stop_after_one)
    with pytest.raises(KeyboardInterrupt):
        collect("pd", cfg, out_dir=tmp_path, progress=False)
    kept = sorted((tmp_path / ".partial").rglob("chunk_*.parquet"))
    assert [p.name for p in kept] == ["chunk_0000000.parquet"] and not list(tmp_path.glob("trials_*.parquet"))
    ran = []
    monkeypatch.setattr(rollouts, "run_chunk", lambda *a: ran.append(a[3]) or real(*a))
    path = collect("pd", cfg, out_dir=tmp_path, progress=False)
    assert ran == [2, 4]  # the chunks of trials 2-3 and 4-5 only
    assert _content_hash(path) == _content_hash(one_worker)
    assert not (tmp_path / ".partial").exists() or not any((tmp_path / ".partial").iterdir())
