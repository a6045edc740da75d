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
