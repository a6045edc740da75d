"""Chapter V's sentences (vpush_lib.report.discussion) quote the result files."""

import copy
import json
from pathlib import Path

from vpush_lib.report import discussion

ROOT = Path(__file__).resolve().parents[2]


def test_departure_quotes_table_ii_and_its_censored_fits():
    """departure() states Table II's means and, where fits sit at the end of the t_f search, how many
    (table_ii.json's in_sample_at_t_f_max); without any, no such clause."""
    t2 = json.loads((ROOT / "data/results/table_ii.json").read_text())
    pm = t2["paper_model"]
    text = discussion.departure(t2)
    assert f"X in-sample {pm['x']['total']['in_sample']['mean']:.2f}" in text
    at = pm["x"]["in_sample_at_t_f_max"]
    t_max = t2["params"]["decoders"]["paper_model"]["t_f_grid"][1]
    if at:
        assert f"{at} of the {pm['x']['total']['n']} fits in X" in text and f"t_f = {t_max:g} s" in text
    none = copy.deepcopy(t2)
    for a in ("x", "z"):
        none["paper_model"][a]["in_sample_at_t_f_max"] = 0
    assert "slower than any plan searched" not in discussion.departure(none)
    none["paper_model"]["z"]["in_sample_at_t_f_max"] = 7
    assert "7 of the" in discussion.departure(none) and "fits in Z" in discussion.departure(none)


def test_the_second_policy_bullet_reads_both_tables_and_says_which_way_they_point():
    """The stamping question: the policy with fewer lift-offs in quiet stance is the one judged, whichever
    is shipped; its negative R^2 says the shortfall is not the stamping's alone, an R^2 above 0 says
    stamping was part of it. Numbers come from the files."""
    from vpush_lib.report.discussion import second_policy_bullet

    def table(cv, null, policy):
        return {"paper_model": {a: {"total": {"cross_validated": {"mean": cv}, "null_constant_t_f": {"mean": null}}}
                                for a in ("x", "z")}, "n_trials": 40, "n_survived_decoded": 30, "policy": policy,
                "environment": "lab" if policy == "calm" else "study", "paper": {"x": {"total": 0.95}, "z": {"total": 0.91}}}

    def r2s(t, col):
        return " / ".join(f"{t[a]['total'][col]['mean']:.2f}" for a in ("x", "z"))

    calm, stamps = {"lift_offs": 0, "sole_travel_m": 0.003}, {"lift_offs": 3, "sole_travel_m": 0.175}
    stamper = table(-0.9, -2.0, "stamper")
    bad = second_policy_bullet(table(-1.5, -2.5, "calm"), stamper, r2s, stance=calm, second_stance=stamps)
    assert "-1.50 / -1.50" in bad and "not the stamping's alone" in bad and "0.95 / 0.91" in bad
    assert "beats the constant on X and Z" in bad and "0 lift-offs and 0.3 cm" in bad and "3 lift-offs and 17.5 cm" in bad
    assert bad.index("`calm (lab preset)`") < bad.index("`stamper (study environment)`")  # the calm one is judged first
    good = second_policy_bullet(stamper, table(0.6, 0.2, "calm"), r2s, stance=stamps, second_stance=calm)
    assert "part of what the model could not follow" in good and "not the stamping's alone" not in good
    assert "the second policy, `calm (lab preset)`" in good
    worse = second_policy_bullet(stamper, table(-3.0, -1.0, "calm"), r2s, stance=stamps, second_stance=calm)
    assert "beats the constant on neither axis" in worse  # the calm policy's -3.0 < -1.0, not the stamper's


def test_the_previous_policy_bullet_gives_each_policys_totals_and_the_change_between_them():
    """The policy shipped before: each one's span, survivors and totals, and the change of the
    cross-validated mean from the previous policy to the shipped one, per axis, from the files."""
    from vpush_lib.report.discussion import previous_policy_bullet

    def table(cv_x, cv_z, policy, top):
        return {"paper_model": {a: {"total": {"cross_validated": {"mean": cv}, "null_constant_t_f": {"mean": -0.1}}}
                                for a, cv in (("x", cv_x), ("z", cv_z))}, "n_trials": 40, "n_survived_decoded": 30,
                "policy": policy, "environment": "lab", "impulse_range_ns": [0.0, top],
                "trial_range": {"impulse_max_by_direction_ns": {"forward": top, "left": 90.0, "backward": 70.0,
                                                                "right": 90.0}}}

    def r2s(t, col):
        return " / ".join("-" if t[a]["total"][col]["mean"] is None else f"{t[a]['total'][col]['mean']:.2f}"
                          for a in ("x", "z"))

    text = previous_policy_bullet(table(0.30, -0.20, "stepper", 150.0), table(0.10, 0.05, "stander", 55.0), r2s)
    assert "`stepper (lab preset)`" in text and "`stander (lab preset)`" in text
    assert text.index("stepper") < text.index("stander")  # the shipped one first
    assert "0.30 / -0.20" in text and "0.10 / 0.05" in text and "150 / 90 / 70 / 90 N s" in text
    assert "+0.20 on X and -0.25 on Z, the median by - and -" in text  # the tables here carry no median
    assert "changes by - on X" in previous_policy_bullet(table(None, 0.0, "a", 1.0), table(0.1, 0.0, "b", 1.0), r2s)
    new, old = table(0.30, -0.20, "stepper", 150.0), table(0.10, 0.05, "stander", 55.0)
    for t, (mx, mz) in ((new, (0.5, 0.4)), (old, (0.2, 0.6))):
        t["paper_model"]["x"]["total"]["cross_validated"]["median"] = mx
        t["paper_model"]["z"]["total"]["cross_validated"]["median"] = mz
    assert "the median by +0.30 and -0.20" in previous_policy_bullet(new, old, r2s)


def test_the_where_lost_bullet_reads_the_pre_push_height_variant():
    """Chapter V's 'where lost' bullet quotes the z_f-before-the-push variant of sensitivity.json when
    it is there: how much of Z's median the height target accounts for, and whether the plan then beats
    the trial's mean; without the row, no such clause."""
    from vpush_lib.experiments.sensitivity import Z_F_PRE_PUSH

    sens = json.loads((ROOT / "data/results/sensitivity.json").read_text())
    rows = [r for r in sens["sensitivity"]["rows"] if r["variant"] != Z_F_PRE_PUSH]
    sens["sensitivity"]["rows"] = rows
    assert "standing height before the push" not in discussion.where_lost_bullet(sens)
    base = next(r for r in rows if r["variant"] == "as decoded" and r["axis"] == "z")
    base["cross_validated_median"] = -1.0  # Z lost as decoded
    for median, verdict in ((0.4, "accounts for +1.40 of the median; with it the plan beats the trial's mean"),
                            (-0.03, "accounts for +0.97 of the median; even with it the plan does no better")):
        sens["sensitivity"]["rows"] = rows + [{**base, "variant": Z_F_PRE_PUSH, "cross_validated_median": median}]
        text = discussion.where_lost_bullet(sens)
        assert f"Z's cross-validated median is {median:.2f}" in text and verdict in text
