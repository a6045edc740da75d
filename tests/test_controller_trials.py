"""Trials of the engineered controller: the rollouts schema, and the MJMPC fits its own CoM."""

import numpy as np
import pytest

from vpush_lib import fitting
from vpush_lib.controller_trials import collect_controller
from vpush_lib.rollouts import SCHEMA, CollectConfig, read_provenance, read_trials


@pytest.fixture(scope="module")
def trials(tmp_path_factory, valkyrie_dir):
    cfg = CollectConfig(n_trials=4, impulse_range_ns=(0.0, 60.0), grid=4, chunk_size=4, n_jobs=1, duration_s=2.5)
    out = tmp_path_factory.mktemp("ctrl")
    return collect_controller(cfg, out_dir=out, progress=False), cfg, out


def test_schema_and_outcomes(trials):
    path, cfg, _ = trials
    df = read_trials(path)
    assert list(df.columns) == SCHEMA  # no activation columns: the controller has no network
    per = df.groupby("trial_id").first()
    assert list(per["impulse_ns"]) == [0.0, 0.0, 60.0, 60.0] and per["survived"].all()
    assert df[[f"a_{i}" for i in range(11)]].isna().all().all()  # torques, not PD targets
    assert np.allclose(np.diff(df[df.trial_id == 0]["t"]), 0.04)  # 25 Hz rows
    prov = read_provenance(path)
    assert prov["policy"] == "engineered controller" and prov["controller"]["t_f"] > 0


def test_cached_by_configuration(trials):
    path, cfg, out = trials
    before = path.stat().st_mtime_ns
    assert collect_controller(cfg, out_dir=out, progress=False) == path and path.stat().st_mtime_ns == before


def test_mjmpc_fits_the_controller_it_is(trials):
    df = read_trials(trials[0])
    fits = fitting.per_trial_fits(df)
    pushed = fits[(fits.axis == "x") & fits.above_floor]
    assert len(pushed) == 2 and (pushed["r2_fit"] > 0.9).all()  # a 60 N s push, forward and back (a step)
