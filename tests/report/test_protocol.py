"""protocol_table(): every row has its sources, and the values of a policy's training record are read from it."""

import json
import shutil

from vpush_lib.paths import ROOT
from vpush_lib.report.protocol import COLUMNS, REFERENCE, protocol_result, protocol_table, study_policy


def test_every_row_has_a_source_and_deviations_a_reason():
    t = protocol_table()
    assert list(t.columns) == COLUMNS and list(t["item"]) == list(REFERENCE)
    assert (t["source"].str.len() > 0).all() and (t["cited"].str.len() > 0).all()
    assert (t.loc[t["deviation"], "reason"].str.len() > 0).all()
    assert protocol_result(t).startswith(f"{len(t)} rows, {int(t['deviation'].sum())} deviations")


def test_the_study_column_reads_a_study_environment_policy(tmp_path):
    """study_policy(): the shipped policy where it was trained in the study's environment, else the
    second policy; protocol_table refuses a lab-preset policy, naming the parameter."""
    import pytest

    from vpush_lib.errors import ParameterError
    from vpush_lib.report.results import SETTINGS

    def preset(folder):
        return json.loads((folder / "provenance.json").read_text())["params"].get("preset") or "study"

    found = study_policy()
    assert preset(found) == "study"
    shipped = ROOT / "data" / "policy"
    assert found == (shipped if preset(shipped) == "study" else ROOT / SETTINGS["full"].second_policy)
    lab = tmp_path / "lab"
    lab.mkdir()
    (lab / "provenance.json").write_text(json.dumps({"params": {"preset": "lab"}}))
    assert study_policy(lab) == ROOT / SETTINGS["full"].second_policy
    with pytest.raises(ParameterError, match="policy_dir=.*study's environment"):
        protocol_table(lab)


def test_values_are_read_from_the_provenance(tmp_path):
    folder = tmp_path / "p"
    shutil.copytree(study_policy(), folder, ignore=shutil.ignore_patterns("*.zip", "*.pkl", "*.csv"))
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


def test_policy_targets_read_the_evaluation(tmp_path):
    """policy_targets(): one row per target of issue 20 that its files allow, each met exactly when
    the measured value says so (here a quiet stance moved to travel 4 cm, then 6 cm)."""
    from vpush_lib.report.protocol import policy_targets

    folder = tmp_path / "p"
    folder.mkdir()
    ev = json.loads((study_policy() / "evaluation.json").read_text())
    for travel, met in ((0.04, True), (0.06, False)):
        ev["policy"]["quiet_stance_10s"]["travel_m"] = {"left_foot": 0.01, "right_foot": travel, "pelvis": 0.02}
        (folder / "evaluation.json").write_text(json.dumps(ev))
        t = policy_targets(folder, ROOT / "data" / "results").set_index("target")
        assert bool(t.loc["quiet stance, 10 s: feet and pelvis each travel < 5 cm", "met"]) is met
    assert len(t) == 10 and set(t["file"]) == {"evaluation.json", "z_gait.json", "table_ii.json"}
    mi = ev["max_impulse_ns"]["forward"]
    assert bool(t.loc["max impulse forward >= 150 N s and >= 2x the PD hold", "met"]) is (
        mi["policy"] >= 150 and mi["policy"] >= 2 * mi["pd_baseline"])
    assert len(policy_targets(folder, tmp_path / "none")) == 8  # without the result files: the evaluation's rows
    ev["policy"]["drop_0p55m"] = None  # a lab-preset evaluation before its drop was run: that row left out
    (folder / "evaluation.json").write_text(json.dumps(ev))
    rows = policy_targets(folder, tmp_path / "none")
    assert len(rows) == 7 and "the 0.55 m drop survived" not in set(rows["target"])


def test_the_lab_preset_column_covers_every_row_the_lab_states():
    from vpush_lib.report.protocol import LAB_PRESET_DEVIATIONS

    t = protocol_table().set_index("item")
    stated = t[(t["lab"] != "-") & ~t.index.str.startswith("engineered") & ~t.index.isin(
        ["trial push links", "whole-body QP constraints", "training time"])]
    assert (stated["lab preset"] != "-").all(), list(stated.index[stated["lab preset"] == "-"])
    assert set(LAB_PRESET_DEVIATIONS) <= set(t.index)
    assert all(t.loc[k, "lab preset's deviation from the lab"] for k in LAB_PRESET_DEVIATIONS)
    assert t.loc["KL limit", "lab preset"] == t.loc["KL limit", "lab"] == "0.003"
    assert t.loc["episode length", "lab preset"] == t.loc["episode length", "lab"] == "16 s"


def test_the_lab_column_names_the_runs_with_wider_pushes(tmp_path):
    """A lab-preset run whose pushes differ from the lab's is named with its force std; a study run
    or a lab run on the lab's pushes is not."""
    from vpush_lib.report.protocol_lab import _wider_push_runs

    for name, params in (("lab_wide", {"preset": "lab", "env": {"push_force_std_n": 1000.0}}),
                         ("lab_same", {"preset": "lab", "env": {"push_force_std_n": 300.0}}),
                         ("study", {"preset": "study", "env": {"push_force_std_n": 900.0}})):
        (tmp_path / name).mkdir()
        (tmp_path / name / "provenance.json").write_text(json.dumps({"params": params}))
    text = _wider_push_runs(300.0, 0.04, tmp_path)
    assert "lab_wide |N(0, 1000 N)|" in text and "lab_same" not in text and "study" not in text
    assert "10 N s on average" in text  # 300 N sqrt(2/pi) 40 ms
    assert _wider_push_runs(300.0, 0.04, tmp_path / "lab_same") == ""


def test_the_lab_column_names_the_mixture_and_stepping_runs_with_their_aim(tmp_path):
    """A lab run on the mixture sampler is named with its halves, and its aim when its large pushes are
    aimed; a run with the stepping terms is named with them; a study run is named by neither."""
    from vpush_lib.report.protocol_lab import _mixture_runs, _stepping_runs

    mix = {"push_sampler": "mixture", "push_small_ns": [10, 50], "push_large_ns": [60, 150],
           "stepping": {"lift_penalty": 2.0, "touchdown_bonus": 10.0}}
    for name, params in (("plain", {"preset": "lab", "env": mix}),
                         ("aimed", {"preset": "lab", "env": {**mix, "push_large_aim_share": 0.5,
                                                              "push_large_aim_deg": [-45, 45]}}),
                         ("study", {"preset": "study", "env": mix})):
        (tmp_path / name).mkdir()
        (tmp_path / name / "provenance.json").write_text(json.dumps({"params": params}))
    text = _mixture_runs(tmp_path)
    assert "plain 10-50 / 60-150 N s" in text and "study" not in text
    assert "aimed 10-50 / 60-150 N s, 50 % of the large aimed at -45 to 45 deg" in text
    assert "aimed (lift 2 per tick, touch-down 10)" in _stepping_runs(tmp_path)
    assert _mixture_runs(tmp_path / "none") == "" == _stepping_runs(tmp_path / "none")


def test_the_lab_column_names_the_runs_with_another_no_contact_cost(tmp_path):
    """A lab run whose no-contact cost per tick differs from the lab's is named with it; a lab run at the
    lab's cost, one without a reward block and a study run are not."""
    from vpush_lib.envs.lab import LabConfig
    from vpush_lib.report.protocol_lab import _contact_runs

    lab = LabConfig().reward.no_contact
    for name, params in (("calm", {"preset": "lab", "env": {"reward": {"no_contact": -5.0}}}),
                         ("same", {"preset": "lab", "env": {"reward": {"no_contact": lab}}}),
                         ("bare", {"preset": "lab", "env": {}}),
                         ("study", {"preset": "study", "env": {"reward": {"no_contact": -5.0}}})):
        (tmp_path / name).mkdir()
        (tmp_path / name / "provenance.json").write_text(json.dumps({"params": params}))
    assert _contact_runs(lab, tmp_path) == "; with no foot down -5 in run calm"
    assert _contact_runs(lab, tmp_path / "none") == ""


def test_the_recordings_low_pass_has_its_row(monkeypatch):
    """The low-pass of human recordings (vpush_lib.human.filtering): a row with this study's value read
    from the filter's constants, its citation (Winter 2009) and its reason."""
    from vpush_lib.human import filtering

    item = "recordings' low-pass (human data)"
    row = protocol_table().set_index("item").loc[item]
    assert f"cut-off {filtering.DEFAULT_CUTOFF_HZ:g} Hz" in row["this study"]
    assert f"order {filtering.ORDER}" in row["this study"]
    assert "Winter (2009)" in row["cited"] and row["deviation"] and row["reason"].startswith("origin study")
    monkeypatch.setattr(filtering, "DEFAULT_CUTOFF_HZ", 8.5)
    assert "cut-off 8.5 Hz" in protocol_table().set_index("item").loc[item, "this study"]
