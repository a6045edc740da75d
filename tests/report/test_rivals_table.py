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


def test_the_null_stands_beside_the_rivals():
    t2 = {"rivals": {"models": ["mjmpc"], "cross_validated": {"mjmpc": {"x": _cells(0.9), "z": _cells(0.5)}}},
          "paper_model": {a: {s: {"n": 4, "null_constant_t_f": {"pooled": 0.3, "median": 0.2, "mean": 0.1}}
                              for s in ("ankle", "hip", "toe", "step", "total")} for a in ("x", "z")}}
    df = rivals_frame(t2)
    assert df.loc[("null: mjmpc, one t_f", "X"), "toe"] == "0.30 / 0.20 / 0.10 (n=4)"


def test_the_finding_names_where_minimum_jerk_wins_loses_and_is_not_read():
    from vpush_lib.report.rivals import rivals_finding

    mj, pd_, lqr = _cells(0.9), _cells(0.7), _cells(0.2)
    for c in (mj, pd_, lqr):
        c["hip"]["n"] = 80
        c["ankle"]["n"] = 60
        c["toe"]["n"] = 12
        c["total"]["n"] = 200
    pd_["hip"]["pooled"] = 0.95  # PD beats the MJMPC on hip
    t2 = {"rivals": {"models": ["mjmpc", "pd", "lqr"], "cross_validated": {
        "mjmpc": {"x": mj, "z": mj}, "pd": {"x": pd_, "z": pd_}, "lqr": {"x": lqr, "z": lqr}}}}
    text = rivals_finding(t2, min_n=50)
    assert "better than every rival" in text and "X ankle (0.90 against pd 0.70)" in text
    assert "at least as well on X hip (0.90 against pd 0.95)" in text
    assert "fewer than 50 decoded trials are not read: X toe (n=12)" in text and "X total (n" not in text
    assert rivals_finding({"paper_model": {}}) is None


def test_the_discrimination_finding_says_when_a_pair_cannot_be_told_apart():
    from vpush_lib.report.rivals import discrimination_finding

    rung = {"all_met": False, "sets": {
        "minimum_jerk": {"winner": {"x": "mjmpc", "z": "mjmpc"}, "made_by": "mjmpc", "expected": "mjmpc wins", "met": True},
        "pd": {"winner": {"x": "mjmpc", "z": "pd"}, "made_by": "pd", "expected": "mjmpc does not win", "met": False}}}
    text = discrimination_finding(rung)
    assert "pd trials (made by pd, expected: mjmpc does not win): won by X mjmpc, Z pd - not as expected" in text
    assert "cannot tell the pair apart" in text and discrimination_finding(None) is None
    # won as expected, but on X by a margin whose bootstrap interval holds 0: said so
    gap = {"x": {"versus": "lqr", "gap": -0.013, "ci95": [-0.05, 0.02], "n": 145, "told_apart": False},
           "z": {"versus": "lqr", "gap": -0.44, "ci95": [-0.7, -0.2], "n": 145, "told_apart": True}}
    held = {"all_met": True, "sets": {"pd_hold": {"winner": {"x": "lqr", "z": "lqr"}, "made_by": "the PD hold",
                                                  "expected": "mjmpc does not win", "met": True, "mjmpc_gap": gap}}}
    text = discrimination_finding(held)
    assert "X -0.01 (95 % -0.05 to +0.02), Z -0.44 (95 % -0.70 to -0.20)" in text
    assert "cannot be told apart, on pd hold X (MJMPC and lqr)" in text and "pd hold Z" not in text
    gap["x"].update(ci95=[-0.03, -0.001], told_apart=True)
    assert "tells these controllers apart" in discrimination_finding(held)
