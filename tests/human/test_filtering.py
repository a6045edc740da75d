"""The low-pass before differentiation (vpush_lib.human.filtering): what it passes and stops by its own
frequency response, what it buys the decoding of noisy recordings, that the scores stay against the
recorded positions, and that a cut-off out of range exits 2 and writes nothing."""

import json

import numpy as np
import pandas as pd
import pytest
from scipy.signal import sosfreqz

from vpush_lib import cli
from vpush_lib.decoding import decoder
from vpush_lib.errors import ParameterError, RecordingError
from vpush_lib.human import filtering, loaders
from vpush_lib.human import noise_robustness as nr

RATE = 100.0
NOISE = 0.001  # 1 mm, the VICON class the surrogate assumes


@pytest.fixture(scope="module")
def decodings():
    """Decodings of one set of synthetic minimum-jerk recordings at 100 Hz (the paper's closed loop),
    without and with 1 mm of white noise on the CoM, each computed when a test first asks for it."""
    clean, _ = nr.synthetic_recordings(20, RATE, seed=1)
    tables = {0.0: clean, NOISE: nr.add_marker_noise(clean, NOISE, seed=1)}
    done = {}

    def get(noise, cutoff):
        if (noise, cutoff) not in done:
            done[noise, cutoff] = nr.decode_recordings(tables[noise], cutoff, nr.synthetic_params(RATE))
        return done[noise, cutoff]

    return get


def test_filtered_decode_at_1mm_keeps_nine_tenths_of_the_noise_free_fit(decodings):
    clean = decodings(0.0, filtering.DEFAULT_CUTOFF_HZ)
    noisy = decodings(NOISE, filtering.DEFAULT_CUTOFF_HZ)
    assert clean["x"]["median"] > 0.8 and clean["x"]["n"] >= 15  # the noise-free decode fits: the ratio means something
    assert noisy["x"]["median"] >= 0.9 * clean["x"]["median"], (noisy, clean)


def test_unfiltered_decode_of_the_same_recordings_is_worse(decodings):
    filtered = decodings(NOISE, filtering.DEFAULT_CUTOFF_HZ)
    raw = decodings(NOISE, 0.0)
    assert raw["x"]["median"] <= filtered["x"]["median"] - 0.2, (raw, filtered)
    assert raw["x"]["mean"] < filtered["x"]["mean"]


@pytest.mark.parametrize("freq, passes", [(1.0, True), (2.0, True), (15.0, False), (25.0, False)])
def test_a_sine_below_the_cutoff_passes_and_one_above_is_stopped(freq, passes):
    fs, cutoff = RATE, filtering.DEFAULT_CUTOFF_HZ
    _, h = sosfreqz(filtering.design(cutoff, fs), worN=[freq, cutoff], fs=fs)
    expected, at_cutoff = np.abs(h) ** 2  # forwards and backwards: the square of one pass
    assert at_cutoff == pytest.approx(0.5, abs=1e-9)  # -6 dB at the cut-off, zero phase
    t = np.arange(int(20 * fs)) / fs
    y = filtering.lowpass(np.sin(2 * np.pi * freq * t), fs, cutoff)
    mid = slice(len(t) // 4, 3 * len(t) // 4)  # away from the ends' padding
    basis = np.column_stack([np.sin(2 * np.pi * freq * t[mid]), np.cos(2 * np.pi * freq * t[mid])])
    (a_sin, a_cos), *_ = np.linalg.lstsq(basis, y[mid], rcond=None)
    assert np.hypot(a_sin, a_cos) == pytest.approx(expected, abs=2e-3)  # the filter's own figure
    assert abs(a_cos) < 2e-3  # no phase lag
    assert filtering.gain(freq, fs, cutoff)[0] == pytest.approx(expected, rel=1e-12)
    if passes:
        assert expected > 0.98
    else:
        assert expected < 0.03


def test_scores_stay_against_the_recorded_positions(tmp_path):
    clean, _ = nr.synthetic_recordings(3, RATE, seed=2)
    noisy = nr.add_marker_noise(clean, NOISE, seed=2)
    noisy.to_parquet(tmp_path / "r.parquet")
    filtered = loaders.load_recordings(tmp_path, cutoff_hz=6.0)
    raw = loaders.load_recordings(tmp_path, cutoff_hz=0.0)
    for col in ("com_x", "com_y", "com_z"):
        np.testing.assert_array_equal(filtered[col].to_numpy(), noisy[col].to_numpy())  # as recorded
    g = noisy[noisy.trial_id == 0]
    np.testing.assert_allclose(raw.loc[raw.trial_id == 0, "com_vx"], np.gradient(g["com_x"], g["t"]))
    # the filter takes out most of the 0.07 m/s of difference noise
    dv = filtered["com_vx"] - raw["com_vx"]
    assert float(np.std(dv)) > 0.03
    trial = decoder.trials_from_frame(filtered)[0]
    tr_raw = decoder.trials_from_frame(raw)[0]
    np.testing.assert_array_equal(trial.x, tr_raw.x)  # the scorer's y: the recorded displacement
    np.testing.assert_array_equal(trial.z, tr_raw.z)
    assert trial.start.v0[0] != tr_raw.start.v0[0]  # only the start state differs


def test_cutoff_range_and_uniform_sampling(tmp_path):
    assert filtering.check_cutoff(None) == 0.0 and filtering.cutoff_arg("none") == 0.0
    assert filtering.cutoff_arg("0") == 0.0 and filtering.cutoff_arg("8") == 8.0
    for bad in (0.3, -1.0, 50.0, 60.0):
        with pytest.raises(ParameterError, match=r"cutoff_hz=.*allowed 0 or none.*0\.5 Hz.*50 Hz"):
            filtering.check_cutoff(bad, RATE)
    t = np.r_[np.arange(20) * 0.01, 0.2 + np.arange(20) * 0.02]  # 100 Hz, then 50 Hz
    pd.DataFrame({"trial_id": 0, "t": t, "com_x": 0.01 * t, "com_z": 1.0, "impulse_ns": 5.0,
                  "push_time_s": 0.1}).to_csv(tmp_path / "f.csv", index=False)
    with pytest.raises(RecordingError, match="f.csv: trial 0: samples not uniformly spaced"):
        loaders.read_table(tmp_path / "f.csv", cutoff_hz=6.0)
    assert len(loaders.read_table(tmp_path / "f.csv", cutoff_hz=0.0)) == len(t)  # raw differences need no one rate


@pytest.mark.parametrize("cutoff", ["50", "60", "0.3", "-2"])
def test_a_bad_cutoff_exits_2_and_writes_nothing(tmp_path, capsys, cutoff):
    rec = tmp_path / "rec"
    rec.mkdir()
    nr.synthetic_recordings(4, RATE, seed=3)[0].to_csv(rec / "trials.csv", index=False)
    out = tmp_path / "out"
    assert cli.main(["decode", "--trials", str(rec), "--out", str(out), f"--cutoff-hz={cutoff}", "--k", "3",
                     "--no-png", "--n-jobs", "1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "cutoff_hz" in err[0] and "0.5 Hz" in err[0], err
    assert not out.exists() and sorted(p.name for p in tmp_path.iterdir()) == ["rec"]


def test_the_cutoff_is_recorded_in_the_decode_output(tmp_path):
    from vpush_lib.human.surrogate import surrogate_trials

    df, _ = surrogate_trials(12, seed=3)
    rec = tmp_path / "rec"
    rec.mkdir()
    df[["trial_id", "t", "com_x", "com_z", "impulse_ns", "push_time_s"]].to_csv(rec / "trials.csv", index=False)
    out = tmp_path / "h"
    assert cli.main(["decode", "--trials", str(rec), "--out", str(out), "--cutoff-hz", "none", "--k", "3",
                     "--no-png", "--n-jobs", "1"]) == 0
    assert json.loads((out / "provenance.json").read_text())["params"]["cutoff_hz"] == 0.0
    assert json.loads((out / "table_ii.json").read_text())["cutoff_hz"] == 0.0
    args = cli.parser().parse_args(["decode", "--out", "d", "--trials", "r", "--cutoff-hz", "8"])
    assert cli.decode_options().build(args).cutoff_hz == 8.0


def test_the_sweep_is_written_atomically_with_its_cells(tmp_path):
    path = nr.write_sweep(tmp_path / "noise.json", n_synthetic=10, n_surrogate=10, k=3,
                          noise_levels_m=(0.0, NOISE), rates_hz=(25.0,))
    rec = json.loads(path.read_text())
    assert sorted(p.name for p in tmp_path.iterdir()) == ["noise.json"]  # no temporary file left
    assert rec["params"]["rates_hz"] == [25.0] and "git_revision" in rec
    for source in ("synthetic", "surrogate"):
        cells = rec[source]
        assert {(c["noise_m"], c["cutoff_hz"]) for c in cells} == {(n, c) for n in (0.0, NOISE) for c in (6.0, 0.0)}
        assert all(set(c["x"]) == {"mean", "median", "n"} for c in cells)
    assert rec["policy"].startswith("not run")  # the policy's cells: the results step (tests/human/test_noise_robustness.py)
