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


def test_the_preset_bullet_reads_both_tables_and_says_which_way_they_point():
    """The stamping question: negative R^2 for the preset's policy says the shortfall is not the
    stamping's alone; a preset R^2 above 0 says stamping was part of it. Numbers come from the files."""
    from vpush_lib.report.discussion import preset_bullet

    def table(cv, null):
        return {a: {"total": {"cross_validated": {"mean": cv}, "null_constant_t_f": {"mean": null}}} for a in ("x", "z")}

    def r2s(t, col):
        return " / ".join(f"{t[a]['total'][col]['mean']:.2f}" for a in ("x", "z"))

    t2 = {"paper_model": table(-0.9, -2.0), "paper": {"x": {"total": 0.95}, "z": {"total": 0.91}}}
    bad = preset_bullet({"paper_model": table(-1.5, -2.5), "n_trials": 40, "n_survived_decoded": 30, "policy": "p"}, t2, r2s)
    assert "-1.50 / -1.50" in bad and "not the stamping's alone" in bad and "0.95 / 0.91" in bad
    assert "beats the constant on X and Z" in bad
    good = preset_bullet({"paper_model": table(0.6, 0.2), "n_trials": 40, "n_survived_decoded": 30, "policy": "p"}, t2, r2s)
    assert "part of what the model could not follow" in good and "not the stamping's alone" not in good
