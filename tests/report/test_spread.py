"""vpush_lib.report.spread: the headline numbers of one decoding, and their spread over seeds."""

import json

import pytest

from vpush_lib.experiments.spread import headline, summarize
from vpush_lib.paths import ROOT
from vpush_lib.report import spread


def _files():
    res = ROOT / "data" / "results"
    return json.loads((res / "table_ii.json").read_text()), json.loads((res / "feasibility.json").read_text())


def test_the_headline_numbers_are_read_from_table_ii_and_feasibility():
    table, feas = _files()
    h = headline(table, feas)
    assert h["table_ii_x_cv"] == table["paper_model"]["x"]["total"]["cross_validated"]["mean"]
    assert h["table_ii_z_null"] == table["paper_model"]["z"]["total"]["null_constant_t_f"]["mean"]
    labels = table["strategy_labels"]["trials"]
    assert h["label_share_step"] == pytest.approx(labels["step"] / sum(labels.values()))
    assert sum(h[f"label_share_{s}"] for s in ("ankle", "hip", "toe", "step")) == pytest.approx(1.0)
    assert 0.0 <= h["feasible_share_plans"] <= 1.0 and h["n_decoded"] == table["n_survived_decoded"]


def test_the_spread_table_puts_the_committed_value_beside_the_seeds():
    table, feas = _files()
    h = headline(table, feas)
    fake = {"summary": {k: {"mean": v, "std": 0.1, "min": v - 0.2, "max": v + 0.2} for k, v in h.items()}}
    df = spread.spread_frame(fake, committed=h)
    assert list(df.columns) == ["mean", "std", "min", "max", "committed (2000 trials)"]
    assert df.loc["table ii x cv", "committed (2000 trials)"] == h["table_ii_x_cv"]


def test_the_spread_sentence_says_inside_or_outside_and_against_the_paper():
    table, feas = _files()
    h = headline(table, feas)
    around = {"summary": {k: {"mean": v, "std": 0.0, "min": v - 0.01, "max": v + 0.01} for k, v in h.items()}}
    text = spread.spread_sentence(around, h, table["paper"])
    assert text.count("inside") == 4 and "outside" not in text
    high = {"summary": {k: {"mean": 2.0, "std": 0.0, "min": 1.5, "max": 2.5} for k in h}}
    text = spread.spread_sentence(high, h, table["paper"])
    assert "outside" in text and "depends on the draw" in text


def test_a_spread_of_another_policy_is_not_current(valkyrie_dir):
    """spread.json names the policy it measured (its digest); chapter V reads it only while that is the
    shipped policy's, and a record without the digest (older than the check) is not current."""
    digest = spread.policy_digest("data/policy")
    assert spread.is_current({"params": {"policy_digest": digest}})
    assert not spread.is_current({"params": {"policy_digest": "another"}})
    assert not spread.is_current({"params": {"seeds": [1, 2, 3]}})
    assert spread.is_current({"params": {"policy_digest": spread.policy_digest("data/runs/protocol_s500_516k")}},
                             policy="data/runs/protocol_s500_516k")


def test_the_summary_is_mean_sample_std_min_and_max_over_the_seeds():
    from vpush_lib.errors import ParameterError

    out = summarize({"1": {"a": 1.0}, "2": {"a": 2.0}, "3": {"a": 6.0}})
    assert out["a"] == {"mean": 3.0, "std": pytest.approx(2.6457513, rel=1e-6), "min": 1.0, "max": 6.0}
    assert summarize({"1": {"a": 4.0}})["a"]["std"] == 0.0
    with pytest.raises(ParameterError, match="per_seed"):
        summarize({})
