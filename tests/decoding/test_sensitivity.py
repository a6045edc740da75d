"""Table II's sensitivity and where x is lost (vpush_lib.experiments.sensitivity), on the independent
generator's trials whose answers are known."""

import dataclasses

import pytest

from vpush_lib.decoding import decoder
from vpush_lib.decoding.validation.reference_trials import reference_trials
from vpush_lib.experiments import sensitivity as sens

#: A search that ends early, so that some kept fits lie at its end (the later ends refit those axes).
SHORT = decoder.DecoderParams(t_f_grid=(0.12, 0.8, 0.08))


@pytest.fixture(scope="module")
def trials():
    return reference_trials(40, reading="fixed_horizon", seed=2)


@pytest.fixture(scope="module")
def table(trials):
    df, _ = trials
    return sens.sensitivity(df, SHORT, k=4, floors_x_m=(0.0, 0.03), t_f_ends_s=(3.0,))


def test_each_variant_changes_one_choice(trials, table):
    df, _ = trials
    rows = {(r["variant"], r["axis"]): r for r in table["rows"]}
    base = decoder.decode_frame(df, k=4, params=SHORT)
    assert rows["as decoded", "x"]["n"] == base["table"]["x"]["total"]["n"]
    assert rows["as decoded", "x"]["cross_validated_mean"] == pytest.approx(
        base["table"]["x"]["total"]["cross_validated"]["mean"], abs=1e-12)
    # a lower floor scores more trials in x (the unpushed ones too), a higher one fewer
    assert rows["noise floor in x 0.00 m", "x"]["n"] > rows["as decoded", "x"]["n"] > rows["noise floor in x 0.03 m", "x"]["n"]
    # the other reading is the decoder run with it
    other = decoder.decode_frame(df, k=4, params=dataclasses.replace(SHORT, reading="arrival_time"))
    for axis in ("x", "z"):
        assert rows["reading arrival_time", axis]["cross_validated_median"] == pytest.approx(
            other["table"][axis]["total"]["cross_validated"]["median"], abs=1e-12)
    # a later end of the t_f search refits the axes with kept fits at the end, each as the whole decoding with it
    censored = [a for a in ("x", "z") if base["table"][a]["in_sample_at_t_f_max"] > 0]
    assert table["t_f_end_axes"] == censored and censored
    assert {a for (v, a) in rows if v == "t_f search to 3.0 s"} == set(censored)
    longer = decoder.decode_frame(df, k=4, params=dataclasses.replace(SHORT, t_f_grid=(0.12, 3.0, 0.08)))
    for axis in censored:
        for col in ("in_sample_mean", "cross_validated_mean", "null_constant_t_f_median"):
            assert rows["t_f search to 3.0 s", axis][col] == longer["table"][axis]["total"][
                col.rsplit("_", 1)[0]][col.rsplit("_", 1)[1]]
    assert table["reading"] == "fixed_horizon" and table["t_f_end_s"] == 0.8


def test_x_f_error_is_small_where_no_step_is_due(trials):
    """The generator's trials come to rest on the pre-push pose with no step: the step optimiser's
    x_f (the support's centre plus the pre-push offset) is where they rest, to the noise."""
    df, _ = trials
    err = sens.x_f_error(decoder.decode_frame(df, k=4))
    assert err["total"]["n"] > 10
    assert err["total"]["abs_error_median_m"] < 0.002 and err["total"]["share_within_tol"] == 1.0


def test_where_x_is_lost_splits_the_difference():
    cell = lambda m: {"mean": m, "median": m, "std": 0.0}  # noqa: E731
    paper = {"x": {"total": {"n": 10, "in_sample": cell(0.9), "cross_validated": cell(0.2)}}}
    oracle = {"x": {"total": {"n": 10, "in_sample": cell(0.95), "held_out_t_f_oracle_x_f": cell(0.8)}}}
    got = sens.where_x_is_lost(paper, oracle)["mean"]
    assert got["loss_to_t_f"] == pytest.approx(-0.15) and got["loss_to_x_f"] == pytest.approx(-0.6)
    assert got["oracle_in_sample"] + got["loss_to_t_f"] + got["loss_to_x_f"] == pytest.approx(got["paper_cross_validated"])


def test_the_pre_push_height_variant_is_the_decoder_without_a_nominal_height(trials, table):
    """Where the decoding plans the height to a nominal one, one variant plans it to the trial's own
    standing height before the push (DecoderParams(z_nominal_m=None)): that decoding's Z, row for row;
    a decoding without a nominal height has no such variant."""
    df, _ = trials
    assert not [r for r in table["rows"] if r["variant"] == sens.Z_F_PRE_PUSH]
    pre = df[df["t"] < df["push_time_s"]].groupby("trial_id")["com_z"].mean().median()
    params = decoder.DecoderParams(z_nominal_m=float(pre) + 0.005)  # a nominal height 5 mm off the stance
    rows = {(r["variant"], r["axis"]): r for r in
            sens.sensitivity(df, params, k=4, floors_x_m=(), t_f_ends_s=())["rows"]}
    own = decoder.decode_frame(df, k=4, params=decoder.DecoderParams())["table"]["z"]["total"]
    row = rows[sens.Z_F_PRE_PUSH, "z"]
    assert row["n"] == own["n"] and row["cross_validated_mean"] == pytest.approx(own["cross_validated"]["mean"], abs=1e-12)
    assert (sens.Z_F_PRE_PUSH, "x") not in rows
    assert row["cross_validated_median"] > rows["as decoded", "z"]["cross_validated_median"]  # the stance, not 5 mm off


def test_a_later_search_end_refits_no_axis_without_fits_at_the_end(trials):
    """With the search to 2.4 s no kept fit of these trials lies at its end: a later end refits
    neither axis, and the table has no row of it."""
    df, _ = trials
    got = sens.sensitivity(df, decoder.DecoderParams(), k=4, floors_x_m=(), t_f_ends_s=(3.0,))
    assert got["t_f_end_axes"] == [] and not [r for r in got["rows"] if r["variant"].startswith("t_f search")]
    assert {r["variant"] for r in got["rows"]} == {"as decoded", "reading arrival_time"}
