"""Issue 47's trials and decoding matched to the policy: the max impulse per direction and the
standing height read from its evaluation, the trial configuration built from them, the noise floor
from its unpushed trials, and write_results using a given floor and reporting the survival share."""

import json

import numpy as np
import pytest

from vpush_lib.errors import ParameterError
from vpush_lib.learning import policy_facts
from vpush_lib.report import policy_basis
from vpush_lib.report.book_settings import matched_max_ns, policy_collect_config, settings_for

pytestmark = pytest.mark.quick


def _policy(tmp_path, max_ns=(50.0, 85.0, 105.0, 80.0), z=1.096, with_z=True):
    folder = tmp_path / "pol"
    folder.mkdir(parents=True)
    stance = {"lift_offs": 0, **({"com_height_m": z} if with_z else {})}
    ev = {"max_impulse_ns": {d: {"policy": v, "pd_baseline": 40.0} for d, v in zip(policy_facts.FORCE_ORDER, max_ns)},
          "quality": {"policy": {"quiet_stance": stance}}}
    (folder / "evaluation.json").write_text(json.dumps(ev))
    return folder


def test_the_evaluation_readers(tmp_path):
    folder = _policy(tmp_path)
    assert policy_facts.FORCE_ORDER == ("forward", "left", "backward", "right")
    assert policy_facts.max_impulse_by_direction(folder) == (50.0, 85.0, 105.0, 80.0)
    assert policy_facts.standing_com_height(folder) == pytest.approx(1.096)
    assert policy_facts.max_impulse_by_direction(tmp_path) is None  # no evaluation: the caller's fallback
    assert policy_facts.standing_com_height(_policy(tmp_path / "b", with_z=False)) is None
    with pytest.raises(ParameterError, match="com_height_m=.*allowed"):
        policy_facts.standing_com_height(_policy(tmp_path / "c", z=4.0))
    with pytest.raises(ParameterError, match="max_impulse_ns must be > 0"):
        policy_facts.max_impulse_by_direction(_policy(tmp_path / "d", max_ns=(50.0, 0.0, 10.0, 10.0)))
    assert policy_facts.max_impulse_by_direction(folder, of="pd_baseline") == (40.0,) * 4  # its PD hold's
    with pytest.raises(ParameterError, match="of='pd'.*allowed"):
        policy_facts.max_impulse_by_direction(folder, of="pd")


def test_the_policys_trials_are_matched_to_its_max_impulse(tmp_path):
    """Each direction's impulses reach 1.1 x the policy's max impulse there; margin 0 or no evaluation:
    the paper's fixed range, and then the pushes are the ones drawn before matching existed."""
    folder = _policy(tmp_path)
    s = settings_for("full", policy=str(folder))
    assert matched_max_ns(s) == pytest.approx((55.0, 93.5, 115.5, 88.0))
    cfg = policy_collect_config(s)
    assert cfg.impulse_max_by_direction_ns == matched_max_ns(s) and cfg.impulse_range_ns == (0.0, 115.5)
    assert cfg.n_trials == 2000 and cfg.pelvis_fraction == 1.0
    assert cfg.push_time_s == s.policy_settle_s and cfg.duration_s == pytest.approx(3.5 + s.policy_settle_s - 0.3)
    fixed = policy_collect_config(settings_for("full", policy=str(folder), matched_margin=0.0))
    assert fixed.impulse_max_by_direction_ns is None and fixed.impulse_range_ns == (0.0, 210.0)
    assert policy_collect_config(settings_for("full", policy=str(tmp_path))).impulse_max_by_direction_ns is None


def test_the_pd_holds_own_trials_are_matched_to_its_own_max_impulse(tmp_path, monkeypatch):
    """The discrimination rung's measured set: the PD hold of the policy's preset, pushed as the
    policy's trials are but up to 1.1 x the PD hold's own max impulse, on a seed of its own; none when
    the settings ask for none or the evaluation has no PD hold."""
    from types import SimpleNamespace

    from vpush_lib.learning import policies
    from vpush_lib.report import book_settings
    from vpush_lib.trials import rollouts

    folder, got = _policy(tmp_path), {}
    monkeypatch.setattr(policies, "load", lambda spec: SimpleNamespace(preset="lab"))
    monkeypatch.setattr(rollouts, "collect", lambda spec, cfg, **kw: got.update(spec=spec, cfg=cfg) or tmp_path / "t.parquet")
    s = settings_for("full", policy=str(folder))
    assert book_settings.pd_hold_trials_path(s) == tmp_path / "t.parquet"
    cfg, policy_cfg = got["cfg"], policy_collect_config(s)
    assert got["spec"] == "lab-pd" and cfg.n_trials == s.pd_hold_trials
    assert cfg.impulse_max_by_direction_ns == pytest.approx((44.0,) * 4) and cfg.impulse_range_ns == pytest.approx((0.0, 44.0))
    assert cfg.push_time_s == policy_cfg.push_time_s and cfg.duration_s == policy_cfg.duration_s
    assert cfg.seed not in (policy_cfg.seed, policy_cfg.seed + 2)  # not the policy's pushes, nor its quiet set's
    assert book_settings.pd_hold_trials_path(settings_for("full", policy=str(folder), pd_hold_trials=0)) is None
    assert book_settings.pd_hold_trials_path(settings_for("full", policy=str(tmp_path))) is None  # no evaluation


def test_z_f_is_the_standing_height_and_the_floor_comes_from_the_unpushed_trials(tmp_path, monkeypatch):
    """The basis: z_f the evaluation's standing height (else the nominal pose's); the floor the noise
    floor rule over the unpushed trials only, which a pushed table of the same policy does not set."""
    from vpush_lib.decoding.trial import noise_floor, trials_from_frame
    from vpush_lib.decoding.validation.synthetic import synthetic_trials

    quiet, _ = synthetic_trials(12, seed=3, noise_m=2e-3)
    quiet["impulse_ns"] = 0.0
    monkeypatch.setattr(policy_basis, "quiet_trials_path", lambda s: tmp_path / "quiet.parquet")
    monkeypatch.setattr("vpush_lib.trials.rollouts.read_trials", lambda p, **kw: quiet)
    folder = _policy(tmp_path)
    b = policy_basis.policy_basis(settings_for("full", policy=str(folder)))
    assert b.z_f_m == pytest.approx(1.096) and "standing CoM height" in b.z_f_source
    assert b.params().z_nominal_m == pytest.approx(1.096)
    by_hand = {}
    trials = trials_from_frame(quiet)
    for axis in ("x", "z"):
        peaks = [float(np.max(np.abs(tr.y(axis) - tr.y(axis)[0]))) for tr in trials]
        by_hand[axis] = 1.5 * float(np.quantile(peaks, 0.95))
    assert b.floor_m == noise_floor(quiet, quiet_ns=0.0)
    for axis in ("x", "z"):
        assert b.floor_m[axis] == pytest.approx(max(by_hand[axis], noise_floor(quiet.iloc[:0])[axis]))
    assert "12 of the policy's 20 unpushed trials" in b.floor_source
    no_z = policy_basis.policy_basis(settings_for("full", policy=str(_policy(tmp_path / "n", with_z=False))))
    from vpush_lib.sim.stance import nominal_com_height
    assert "nominal" in no_z.z_f_source and no_z.z_f_m == pytest.approx(nominal_com_height())
    monkeypatch.setattr(policy_basis, "quiet_trials_path", lambda s: None)
    assert policy_basis.policy_basis(settings_for("full", policy=str(folder))).floor_m is None


def test_write_results_uses_the_given_floor_and_reports_the_survival_share(tmp_path):
    from vpush_lib.decoding import decoder
    from vpush_lib.decoding.validation.reference_trials import reference_trials

    df, _ = reference_trials(12, reading="fixed_horizon", seed=7)
    fell = df["trial_id"].isin(df["trial_id"].unique()[:3])
    df.loc[fell, "survived"] = False
    floor = {"x": 0.031, "y": 0.002, "z": 0.004}
    res = decoder.write_results(df, tmp_path, {"trials": "reference"}, k=3, noise_floor_m=floor)
    t2 = json.loads((tmp_path / "table_ii.json").read_text())
    assert t2["noise_floor_m"] == floor and res["paper_model"]["noise_floor_m"] == floor
    assert t2["survived_share"] == pytest.approx(9 / 12)
    fits = res["paper_model"]["fits"]
    assert (fits["above_floor"] == (fits["peak_displacement"] >= fits["axis"].map(floor))).all()


def test_pushed_after_moves_the_push_and_keeps_the_window():
    from vpush_lib.trials.rollouts import CollectConfig

    c = CollectConfig()
    later = c.pushed_after(1.5)
    assert (later.push_time_s, later.duration_s) == (1.5, pytest.approx(c.duration_s + 1.2))
    assert later.duration_s - later.push_time_s == pytest.approx(c.duration_s - c.push_time_s)
    assert c.pushed_after(0.1) == c  # already later: unchanged
    with pytest.raises(ParameterError, match="settle_s=.*allowed"):
        c.pushed_after(-1.0)


def test_chapter_05_states_the_trials_and_the_basis_or_that_the_file_predates_them():
    from vpush_lib.report.fit_tables import basis_text

    old = {"n_trials": 10, "impulse_range_ns": [0.0, 210.0], "noise_floor_m": {"x": 0.046, "z": 0.002}}
    assert "before the trials were matched" in basis_text(old) and "0 to 210 N s" in basis_text(old)
    new = {**old, "survived_share": 0.9, "noise_floor_m": {"x": 0.01, "z": 0.002},
           "basis": {"z_f_m": 1.0961, "z_f_source": "its standing height", "noise_floor_source": "its quiet trials"},
           "trial_range": {"rule": "matched", "impulse_max_by_direction_ns":
                           {"forward": 55.0, "left": 93.5, "backward": 115.5, "right": 88.0}}}
    text = basis_text(new)
    assert "up to 55 / 94 / 116 / 88 N s (force forward / left / backward / right)" in text
    assert "90 % survived" in text and "z_f = 1.096 m, its standing height" in text
    assert "(x 1.0 cm, z 0.2 cm) is its quiet trials" in text


def test_chapter_05_gives_the_three_readings_and_which_the_papers_likely_is():
    from vpush_lib.report.fit_tables import readings_text

    def tot(mean, median, pooled=None):
        cv = {"mean": mean, "std": 1.0, "median": median, **({} if pooled is None else {"pooled": pooled})}
        return {"total": {"cross_validated": cv}}

    t2 = {"paper": {"x": {"total": 0.95}, "z": {"total": 0.91}},
          "paper_model": {"x": tot(-2.371, 0.412, 0.655), "z": tot(-16.4, -0.03, 0.5)}}
    text = readings_text(t2)
    assert "0.95 / 0.91 is most likely the mean of per-trial R^2" in text
    assert "mean -2.37 / -16.40, median 0.41 / -0.03, pooled 0.66 / 0.50." in text
    t2["paper_model"] = {"x": tot(-2.0, 0.4), "z": tot(-1.0, 0.1)}  # decoded before the pooled reading
    assert "pooled - / -" in readings_text(t2) and "decoded before it was recorded" in readings_text(t2)


def test_chapter_05_sets_each_policy_decoded_beside_table_ii_beside_the_shipped_one():
    """beside_section: a row per policy and axis (the shipped one first), a sentence per policy and each
    one's own Table II; a policy not built (None) is left out, and with none built the section is empty."""
    import copy

    from vpush_lib.paths import ROOT, load_result
    from vpush_lib.report.fit_tables import BESIDE, beside_section

    t2 = load_result(ROOT / "data/results/table_ii.json")
    second = load_result(ROOT / "data/results" / BESIDE["second"] / "table_ii.json")
    assert beside_section(t2, {"second": None, "previous": None}, 5) == []
    one = beside_section(t2, {"second": second, "previous": None}, 5)
    assert len(one) == 3 and [k[0].split(":")[0] for k in one[0][0].index][::2] == ["shipped", "second"]
    previous = copy.deepcopy(second)
    previous["policy"] = "data/runs/earlier"
    two = beside_section(t2, {"second": second, "previous": previous}, 5)
    assert len(two) == 4 and [k[0].split(":")[0] for k in two[0][0].index][::2] == ["shipped", "second", "previous"]
    assert "the previous policy, data/runs/earlier" in two[1] and two[3][1].startswith("The previous policy: ")
    assert f"{previous['n_survived_decoded']} pushes it survives" in two[1]
