"""protocol_table(): every row has its sources, and the values of a policy's training record are read from it."""

import json
import shutil

from vpush_lib.paths import ROOT
from vpush_lib.report.protocol import COLUMNS, REFERENCE, protocol_result, protocol_table


def test_every_row_has_a_source_and_deviations_a_reason():
    t = protocol_table(ROOT / "data" / "policy")
    assert list(t.columns) == COLUMNS and list(t["item"]) == list(REFERENCE)
    assert (t["source"].str.len() > 0).all() and (t["cited"].str.len() > 0).all()
    assert (t.loc[t["deviation"], "reason"].str.len() > 0).all()
    assert protocol_result(t).startswith(f"{len(t)} rows, {int(t['deviation'].sum())} deviations")


def test_values_are_read_from_the_provenance(tmp_path):
    folder = tmp_path / "p"
    shutil.copytree(ROOT / "data" / "policy", folder, ignore=shutil.ignore_patterns("*.zip", "*.pkl", "*.csv"))
    prov = json.loads((folder / "provenance.json").read_text())
    prov["params"].update(gamma=0.9, n_steps=1024, target_kl=0.003)
    prov["params"]["env"] = {"sense_hz": 250.0, "episode_s": 7.0, "obs_noise_std": 0.02, "drop_prob": 0.1}
    prov["params"]["pushes"] = {"link_weights": {"pelvis": 1.0}}
    prov["params"]["reward"] = {"w_dcm": 0.5}
    prov["params"]["init_from"] = None  # a run of its own: the chain is this folder
    (folder / "provenance.json").write_text(json.dumps(prov))
    state = json.loads((folder / "train_state.json").read_text())
    state.pop("init_from", None)
    (folder / "train_state.json").write_text(json.dumps(state))
    t = protocol_table(folder).set_index("item")["this study"]
    assert t["sensing rate"] == "250 Hz" and t["episode length"] == "7 s"
    assert t["observation noise in training"] == "std 0.02" and t["drop starts in training"] == "10% of episodes"
    assert t["gamma, GAE lambda"].startswith("0.9,") and t["steps per update"] == "1024" and t["KL limit"] == "0.003"
    assert t["training push links"] == "pelvis 1" and t["reward: capture point (w_dcm)"] == "0.5"
    assert t["controller-derived starts"] == "none"
    hours = prov["wall_time_s"] / 3600
    assert t["training time"].startswith(f"{hours:.2f} h, {prov['total_timesteps']:,} policy steps")
    dev = protocol_table(folder).set_index("item")["deviation"]
    assert not dev["KL limit"] and dev["steps per update"] and dev["sensing rate"]
