"""The policy's part of the noise sweep (vpush_lib.human.noise_robustness.policy_cells): its trials
are the surviving ones of the trial table it is given, written as a recording with the noise asked
for on their CoM only, and decoded through the loaders at each cut-off."""

import numpy as np
import pytest

from vpush_lib.decoding.params import DecoderParams
from vpush_lib.decoding.validation.synthetic import closed_loop_trials
from vpush_lib.human import noise_robustness as nr


@pytest.fixture(scope="module")
def trials():
    """A stand-in for the policy's trial table: closed-loop trials at 25 Hz in the trial schema
    (exact derivative columns, as the simulator records them), one of them marked fallen."""
    df, _ = closed_loop_trials(9, seed=4, noise_m=0.0)
    return df.assign(survived=df["survived"] & (df["trial_id"] != 2))


def test_policy_recordings_take_survivors_without_noise(trials):
    rec = nr.policy_recordings(trials, n_trials=5, seed=0)
    ids = rec["trial_id"].unique()
    assert len(ids) == 5 and 2 not in ids and list(ids) == sorted(ids)
    assert list(rec.columns) == list(nr.TABLE_COLUMNS)
    g = trials.set_index(["trial_id", "t"]).loc[list(zip(rec["trial_id"], rec["t"]))]
    np.testing.assert_array_equal(rec["com_x"].to_numpy(), g["com_x"].to_numpy())
    assert set(nr.policy_recordings(trials, n_trials=50)["trial_id"]) == set(range(9)) - {2}  # all survivors


def test_policy_cells_put_the_asked_noise_on_the_com(trials, monkeypatch):
    seen = []

    def fake(table, cutoff_hz, params, k, seed):
        seen.append((table, cutoff_hz, params, k))
        return {"x": {"mean": 0.0, "median": 0.0, "n": 1}, "z": {"mean": 0.0, "median": 0.0, "n": 1}}

    monkeypatch.setattr(nr, "decode_recordings", fake)
    P = DecoderParams(z_nominal_m=1.05)
    levels = (0.0, 0.001, 0.002)
    out = nr.policy_cells(trials, P, n_trials=6, k=3, noise_levels_m=levels, cutoffs_hz=(6.0, 0.0))
    assert [(c["noise_m"], c["cutoff_hz"]) for c in out["cells"]] == [(n, c) for n in levels for c in (6.0, 0.0)]
    assert [s[1] for s in seen] == [6.0, 0.0] * 3 and all(s[2] is P and s[3] == 3 for s in seen)
    clean = nr.policy_recordings(trials, n_trials=6)
    assert out["n_trials"] == 6 and out["trial_ids"] == [int(i) for i in clean["trial_id"].unique()]
    for (table, *_), noise in zip(seen[::2], levels):
        for col in ("com_x", "com_y", "com_z"):
            d = table[col].to_numpy() - clean[col].to_numpy()
            assert np.std(d) == pytest.approx(noise, rel=0.15, abs=1e-12), (col, noise)
        for col in ("t", "left_foot_x", "right_foot_y", "impulse_ns", "push_time_s", "direction_deg"):
            np.testing.assert_array_equal(table[col].to_numpy(), clean[col].to_numpy())


def test_policy_cells_decode_through_the_loaders(trials):
    out = nr.policy_cells(trials, DecoderParams(z_nominal_m=1.05), n_trials=6, k=3, noise_levels_m=(0.0, 0.002),
                          cutoffs_hz=(6.0, 0.0))
    cells = {(c["noise_m"], c["cutoff_hz"]): c for c in out["cells"]}
    assert set(out["recorded_derivatives"]) == {"x", "z"}
    assert all(c["x"]["n"] >= 1 and np.isfinite(c["x"]["median"]) for c in cells.values())
    # 2 mm of noise differenced raw at 25 Hz costs x's fit; the noise-free recording does not
    assert cells[0.002, 0.0]["x"]["median"] < cells[0.0, 0.0]["x"]["median"]


def test_the_cells_are_the_same_on_two_processes(trials):
    """decode_cells on two local processes gives each cell's figures exactly as one process does, in
    the order asked (the book's sweep runs on every core)."""
    table = nr.policy_recordings(trials, n_trials=6)
    tasks = [(nr.add_marker_noise(table, noise, 0), cutoff, DecoderParams(z_nominal_m=1.05))
             for noise in (0.0, 0.002) for cutoff in (6.0, 0.0)]
    one = nr.decode_cells(tasks, k=3, n_jobs=1)
    assert nr.decode_cells(tasks, k=3, n_jobs=2) == one
    assert one[3]["x"]["median"] != one[0]["x"]["median"]  # the cells differ: the order is checked
