"""vpush_lib.report.rivals: chapter 05's table of the MJMPC against its rivals."""

from vpush_lib.report.rivals import rivals_frame


def _cells(pooled):
    return {s: {"n": 4, "pooled": pooled, "median": pooled - 0.1, "mean": pooled - 0.2}
            for s in ("ankle", "hip", "toe", "step", "total")}


def test_each_model_and_axis_is_a_row_with_the_three_readings_and_the_best_marked():
    t2 = {"rivals": {"models": ["mjmpc", "pd"], "cross_validated": {
        "mjmpc": {"x": _cells(0.9), "z": _cells(0.5)}, "pd": {"x": _cells(0.7), "z": _cells(0.6)}},
        "best_pooled": {"x": {s: "mjmpc" for s in ("ankle", "hip", "toe", "step", "total")},
                        "z": {s: "pd" for s in ("ankle", "hip", "toe", "step", "total")}}}}
    df = rivals_frame(t2)
    assert list(df.index) == [("mjmpc", "X"), ("mjmpc", "Z"), ("pd", "X"), ("pd", "Z")]
    assert df.loc[("mjmpc", "X"), "ankle"] == "0.90 / 0.80 / 0.70 (n=4) *"
    assert df.loc[("pd", "X"), "total"] == "0.70 / 0.60 / 0.50 (n=4)"
    assert df.loc[("pd", "Z"), "hip"].endswith("*")


def test_a_table_decoded_with_the_mjmpc_alone_has_no_rivals_table():
    assert rivals_frame({"paper_model": {}}) is None
