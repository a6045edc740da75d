"""Chapter IV's result steps (vpush_lib.report.human_steps): Table III read through the recordings
path with the low-pass, the raw reading beside it, and the noise sweep with the policy's cells on
the trials the results build decodes for Table II."""

import functools
import json

import numpy as np
import pytest

from vpush_lib.decoding.fit import decode_frame
from vpush_lib.human.body import human_decoder_params
from vpush_lib.human.filtering import DEFAULT_CUTOFF_HZ
from vpush_lib.human.surrogate import surrogate_trials
from vpush_lib.report import human_steps, policy_basis, results


def _total(table):
    return {a: table[a]["total"]["cross_validated"]["mean"] for a in ("x", "z")}


@pytest.fixture(scope="module")
def small_table_iii(tmp_path_factory):
    """``(settings, table_iii.json)`` of the small settings on 12 surrogate trials, in a folder of its own."""
    s = results.settings_for("small", results_dir=str(tmp_path_factory.mktemp("results")), human_trials=12, human_k=3)
    return s, json.loads(results.RESULTS["table_iii.json"](s).read_text())


def test_table_iii_reads_the_surrogate_filtered_and_keeps_the_raw_reading(small_table_iii):
    s, rec = small_table_iii
    assert rec["params"]["cutoff_hz"] == rec["cutoff_hz"] == DEFAULT_CUTOFF_HZ > 0
    assert rec["unfiltered"]["cutoff_hz"] == 0.0
    # the table: the loaders' reading at the default cut-off, decoded with a person's body
    df, label = human_steps.human_trials("", 12, s.seed, cutoff_hz=DEFAULT_CUTOFF_HZ)
    assert label == rec["label"] and (df["status"] == "surrogate").all()
    filtered = _total(decode_frame(df, k=3, seed=s.seed, params=human_decoder_params(df))["table"])
    assert _total(rec["paper_model"]) == pytest.approx(filtered)
    # beside it: the surrogate as it was decoded before the filter (its own raw differences)
    raw_df, _ = surrogate_trials(12, seed=s.seed)
    raw = _total(decode_frame(raw_df, k=3, seed=s.seed, params=human_decoder_params(raw_df))["table"])
    assert _total(rec["unfiltered"]["paper_model"]) == pytest.approx(raw)
    assert filtered != pytest.approx(raw)  # the filter changed the start states the decoder read
    for ax in ("X", "Z"):
        sf = rec["shortfall"][ax]
        assert sf["filtered"] == rec["ours"]["total"][ax] and sf["unfiltered"] == rec["unfiltered"]["ours"]["total"][ax]
        assert sf["paper"] == rec["paper"]["total"][ax]
        assert sf["closed"] == pytest.approx((sf["filtered"] - sf["unfiltered"]) / sf["shortfall_unfiltered"])


def test_noise_robustness_step_decodes_the_table_ii_trials(tmp_path, monkeypatch, valkyrie_dir):
    from vpush_lib.decoding.validation.synthetic import closed_loop_trials
    from vpush_lib.human import noise_robustness as nr
    from vpush_lib.sim.stance import nominal_com_height

    trial_file = tmp_path / "trials_test.parquet"
    closed_loop_trials(3, seed=1, noise_m=0.0)[0].to_parquet(trial_file)
    s = results.settings_for("small", results_dir=str(tmp_path / "results"))
    asked = {}

    def cells(trials, params, n_trials, k, seed, n_jobs):
        asked.update(n=trials["trial_id"].nunique(), params=params, n_trials=n_trials, k=k, seed=seed, n_jobs=n_jobs)
        return {"cells": [], "recorded_derivatives": {}, "n_trials": 3, "trial_ids": [0, 1, 2]}

    @functools.wraps(nr.sweep)  # its signature: write_sweep records the sweep's defaults
    def sweep(log=None, **kw):
        asked["sweep"] = kw
        return {"synthetic": [], "surrogate": []}

    monkeypatch.setattr(results, "policy_trials", lambda settings: trial_file if settings is s else None)
    monkeypatch.setattr(nr, "policy_cells", cells)
    monkeypatch.setattr(nr, "sweep", sweep)
    assert results.RESULTS["noise_robustness.json"] is results.noise_robustness
    rec = json.loads(results.noise_robustness(s).read_text())
    assert asked["n"] == 3 and asked["n_trials"] == s.noise_policy_trials and asked["k"] == s.noise_k
    z_f = policy_basis.height_target(s).z_f_m  # Table II's: the policy's standing height (else the nominal pose's)
    assert asked["params"].z_nominal_m == pytest.approx(z_f) and z_f != pytest.approx(nominal_com_height(), abs=1e-4)
    assert asked["sweep"] == dict(n_synthetic=s.noise_synthetic_trials, n_surrogate=s.noise_surrogate_trials,
                                  k=s.noise_k, seed=s.seed, n_jobs=-1)  # the cells on every core
    assert asked["n_jobs"] == -1 and "n_jobs" not in rec["params"]  # how many processes ran it is not a setting
    assert rec["policy"]["source"].endswith("trials_test.parquet") and rec["params"]["n_policy"] == 3
    assert rec["params"]["n_synthetic"] == s.noise_synthetic_trials
    assert np.isclose(rec["policy"]["decoder"]["z_nominal_m"], z_f)


def _fake_sweep(low_filtered_x: float) -> dict:
    """A sweep file's shape with chosen figures: synthetic at 25 and 100 Hz, the surrogate, the policy."""
    def cell(rate, noise, cutoff, x, z=0.5):
        return {"rate_hz": rate, "noise_m": noise, "cutoff_hz": cutoff, "x": {"mean": x - 0.1, "median": x, "n": 9},
                "z": {"mean": z - 0.1, "median": z, "n": 9}}

    syn = [cell(25.0, n, c, low_filtered_x if (c and n) else 0.83) for n in (0.0, 0.001) for c in (6.0, 0.0)]
    syn += [cell(100.0, n, c, 0.91 if c else (0.9 if n == 0 else -1.14)) for n in (0.0, 0.001) for c in (6.0, 0.0)]
    sur = [cell(25.0, n, c, 0.3 if c else 0.1) for n in (0.0, 0.001) for c in (6.0, 0.0)]
    pol = {"cells": [cell(25.0, n, c, 0.4 if c else 0.2) for n in (0.0, 0.001) for c in (6.0, 0.0)], "n_trials": 7,
           "source": "data/trials/t.parquet", "recorded_derivatives": {"x": {"median": 0.77}, "z": {"median": 0.66}}}
    return {"params": {"cutoffs_hz": [6.0, 0.0], "noise_levels_m": [0.0, 0.001]}, "synthetic": syn, "surrogate": sur,
            "policy": pol}


def test_the_chapter_sentences_read_the_sweep():
    from vpush_lib.report import human_notes

    worse = human_notes.sweep_findings(_fake_sweep(0.61))
    assert "**At 25 Hz the filter lowers X.**" in worse and "1 mm: 0.61 against 0.83" in worse
    assert "from 0.90 (noise-free) to -1.14" in worse and "median is 0.91" in worse
    assert "policy's 7 trials" in worse and "X median 0.77, Z 0.66" in worse
    assert "positions alone lose 0.37 of X's median" in worse  # 0.77 against the better noise-free 0.40
    fake = _fake_sweep(0.88)
    fake["policy"]["recorded_derivatives"]["x"]["median"] = 0.45
    better = human_notes.sweep_findings(fake)
    assert "lowers X." not in better and "lowers X's median at none" in better
    assert "positions alone lose" not in better
    frame = human_notes.sweep_frame(_fake_sweep(0.61))
    assert frame.loc[("synthetic", "25 Hz", "1 mm"), ("X median", "6 Hz")] == 0.61


def test_the_table_iii_comparison_reads_both_readings(small_table_iii):
    from vpush_lib.report import human_notes

    _, rec = small_table_iii
    frame, text = human_notes.table_iii_comparison(rec["paper_model"], rec["unfiltered"]["paper_model"],
                                                   rec["cutoff_hz"], _fake_sweep(0.6))
    sf = rec["shortfall"]
    assert list(frame.iloc[:, 0]) == [sf["X"]["filtered"], sf["Z"]["filtered"]]
    assert list(frame.iloc[:, 1]) == [sf["X"]["unfiltered"], sf["Z"]["unfiltered"]]
    assert f"X {sf['X']['filtered']:.2f} / Z {sf['Z']['filtered']:.2f}" in text
    assert f"left: {sf['X']['shortfall_filtered']:.2f} in X" in text
    assert "without any marker noise scores X 0.20 low-passed and 0.00 raw" in text  # the fake sweep's means
