"""The MJMPC's rivals (decoding/rivals/): each recovers its own parameter from trials an independent
generator made of its kind (decoding/rival_trials.py), the comparison names the controller that
made a set, the held-out rule holds for them, and `vpush decode --models` checks its names."""

import json
import math

import numpy as np
import pandas as pd
import pytest

from vpush_lib import cli
from vpush_lib.decoding import decoder, registry
from vpush_lib.decoding import fit as fit_module
from vpush_lib.decoding.rivals import lqr
from vpush_lib.decoding.trial import noise_floor, trials_from_frame
from vpush_lib.decoding.validation import discrimination
from vpush_lib.decoding.validation.reference_trials import reference_trials
from vpush_lib.decoding.validation.rival_trials import PARAMETERS, rival_trials
from vpush_lib.errors import DecodingError, ParameterError


def _relative_errors(kind: str, noise_m: float, n: int = 16) -> list[float]:
    """|fitted - true| / true of every (trial, axis) above the noise floor of ``n`` trials of ``kind``."""
    df, truth = rival_trials(n, kind=kind, seed=2, noise_m=noise_m)
    floor, dec, p = noise_floor(df), registry.decoder(kind), PARAMETERS[kind]
    true = truth.set_index("trial_id")
    rel = []
    for tr in trials_from_frame(df):
        for axis in ("x", "z"):
            y = tr.y(axis)
            if np.max(np.abs(y - y[0])) >= floor[axis]:
                want = float(true.loc[tr.start.trial_id, f"{p}_{axis}"])
                rel.append(abs(dec.fit(tr, axis)[0] - want) / want)
    return rel


@pytest.mark.parametrize("kind", ["pd", "lqr", "first_order"])
def test_each_rival_recovers_its_parameter_within_5_percent(kind):
    """On its own kind's trials (float32 recordings, no noise) every trial's fit is within 5 % of
    its true parameter on both axes; with 0.1 mm noise the median is."""
    exact = _relative_errors(kind, 0.0)
    assert len(exact) >= 20 and max(exact) <= 0.05, (kind, max(exact))
    assert float(np.median(_relative_errors(kind, 1e-4))) <= 0.05


def test_the_lqr_closed_forms_are_the_riccati_solutions():
    """The LIP's gain (1 + q)(1, 1/omega) on the DCM error and the height's (omega^2 sqrt(rho),
    omega sqrt(rho + 2 sqrt(rho))) equal scipy's CARE solutions."""
    for rho in (1e-3, 0.3, 4.0, 300.0):
        for omega in (2.9, 3.3):
            np.testing.assert_allclose(lqr.lip_gain_closed_form(rho, omega), lqr.lip_gain(rho, omega), rtol=1e-9)
            np.testing.assert_allclose(lqr.vertical_gain_closed_form(rho, omega), lqr.vertical_gain(rho, omega),
                                       rtol=1e-9)


def _pooled(got: dict, name: str, axis: str) -> float:
    return got["models"][name][axis]["cross_validated"]["pooled"]


def test_the_mjmpc_beats_every_rival_on_minimum_jerk_trials():
    """Minimum-jerk trials of the independent generator: the MJMPC's pooled cross-validated R^2
    is above every rival's on both axes (and it is the winner)."""
    df, _ = reference_trials(24, reading="fixed_horizon", seed=5)
    got = discrimination.score_models(df, k=4)
    for axis in ("x", "z"):
        assert got["winner"][axis] == "mjmpc"
        assert all(_pooled(got, "mjmpc", axis) > _pooled(got, r, axis) for r in ("pd", "lqr", "first_order"))


def test_the_pd_wins_on_pd_trials():
    """Critically damped PD trials: the PD has the highest pooled cross-validated R^2 on both axes."""
    df, _ = rival_trials(24, kind="pd", seed=5)
    got = discrimination.score_models(df, k=4)
    for axis in ("x", "z"):
        assert got["winner"][axis] == "pd"
        assert all(_pooled(got, "pd", axis) > _pooled(got, r, axis) for r in ("mjmpc", "lqr", "first_order"))


@pytest.fixture(scope="module")
def pd_decoded():
    df, _ = rival_trials(24, kind="pd", seed=6)
    return df, decoder.decode_frame(df, k=4, decoder=registry.decoder("pd"))


def test_a_rivals_held_out_trial_does_not_enter_its_own_law(pd_decoded):
    """Scrambling a held-out trial's recording (which changes its in-sample omega_n) leaves its
    cross-validated omega_n, null and plan unchanged: its fold's law is fitted on the other folds."""
    df, res = pd_decoded
    trials, dec = res["trials"], res["decoder"]
    rng = np.random.default_rng(0)
    victim = next(t for t in trials if t.start.trial_id in set(res["cv"]["trial_id"]))
    scrambled = [decoder.Trial(t.start, rng.permutation(t.x), rng.permutation(t.z)) if t is victim else t
                 for t in trials]
    fits2 = fit_module.per_trial_fits(scrambled, df, decoder=dec, thresholds=res["fits"].attrs["thresholds"],
                                      floor=res["fits"].attrs["noise_floor_m"])
    fits2["above_floor"], fits2["kept"] = res["fits"]["above_floor"].to_numpy(), res["fits"]["kept"].to_numpy()
    fits2["strategy"] = res["fits"]["strategy"].to_numpy()
    mine = fits2["trial_id"] == victim.start.trial_id
    assert not np.allclose(fits2.loc[mine, "omega_n"], res["fits"].loc[mine, "omega_n"])  # its own fit moved
    cv1, _ = decoder.cross_validate(trials, res["fits"], k=4, decoder=dec)
    cv2, _ = decoder.cross_validate(scrambled, fits2, k=4, decoder=dec)
    cols = ["omega_n_cv", "omega_n_null"]
    a = cv1[cv1.trial_id == victim.start.trial_id].set_index("axis")[cols]
    b = cv2[cv2.trial_id == victim.start.trial_id].set_index("axis")[cols]
    assert len(a) >= 1
    pd.testing.assert_frame_equal(a, b)
    for axis in a.index:
        y1 = dec.plan(victim, axis, float(a.loc[axis, "omega_n_cv"]))
        y2 = dec.plan(scrambled[trials.index(victim)], axis, float(b.loc[axis, "omega_n_cv"]))
        np.testing.assert_array_equal(y1, y2)


def test_a_law_fitted_with_the_held_out_fold_is_refused(pd_decoded, monkeypatch):
    """The held-out rule's check: training rows that hold a held-out trial raise; and cross_validate
    hands it every fold's training and held-out trials, which never meet."""
    with pytest.raises(DecodingError, match="held-out"):
        fit_module.check_held_out([1, 2, 3], [3, 4])
    seen = []
    real = fit_module.check_held_out
    monkeypatch.setattr(fit_module, "check_held_out", lambda a, b: (seen.append((set(a), set(b))), real(a, b))[1])
    _, res = pd_decoded
    cv, _ = decoder.cross_validate(res["trials"], res["fits"], k=4, decoder=res["decoder"])
    assert len(seen) == 8 and all(not (a & b) for a, b in seen)  # 4 folds x 2 axes
    assert set(cv["trial_id"]) <= set().union(*(b for _, b in seen))


def test_models_with_an_unknown_name_exit_2_and_write_nothing(tmp_path, capsys):
    out = tmp_path / "out"
    assert cli.main(["decode", "pd", "--models", "mjmpc,nope", "--out", str(out), "--n-trials", "6"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "nope" in err[0] and "mjmpc, pd, lqr, first_order" in err[0]
    assert not out.exists() and not list(tmp_path.iterdir())
    args = cli.parser().parse_args(["decode", "--out", "d", "--models", "mjmpc,lqr"])
    assert cli.decode_options().build(args).models == ("mjmpc", "lqr")


def test_table_ii_gets_the_rivals_block_only_with_a_rival(tmp_path):
    """write_results with a rival: table_ii.json's "rivals" holds each model's cross-validated R^2
    in three readings per axis and strategy, the MJMPC's the paper model's; with the MJMPC alone
    there is no such block."""
    df, _ = reference_trials(16, reading="fixed_horizon", seed=7)
    decoder.write_results(df, tmp_path / "a", {"trials": "reference"}, k=3, models=("mjmpc", "first_order"))
    decoder.write_results(df, tmp_path / "b", {"trials": "reference"}, k=3)
    a = json.loads((tmp_path / "a" / "table_ii.json").read_text())
    assert "rivals" not in json.loads((tmp_path / "b" / "table_ii.json").read_text())
    block = a["rivals"]
    assert block["models"] == ["mjmpc", "first_order"]
    assert block["parameters"]["first_order"] == {"parameter": "tau", "unit": "s", "law_in_log10": False}
    for axis in ("x", "z"):
        mj = block["cross_validated"]["mjmpc"][axis]["total"]
        assert {k: mj[k] for k in ("mean", "std", "median", "pooled")} == {
            k: a["paper_model"][axis]["total"]["cross_validated"][k] for k in ("mean", "std", "median", "pooled")}
        fo = block["cross_validated"]["first_order"][axis]["total"]
        assert fo["n"] == mj["n"] and all(math.isfinite(fo[k]) for k in ("mean", "std", "median", "pooled"))
        best = max(("mjmpc", "first_order"), key=lambda m: block["cross_validated"][m][axis]["total"]["pooled"])
        assert block["best_pooled"][axis]["total"] == best


def test_the_discrimination_rung_records_who_won_and_whether_it_should():
    """The rung of controller_decoding.json on its LQR set (the other two: the tests above): every
    model's pooled cross-validated R^2, the winner per axis, and its outcome: the MJMPC loses the
    LQR-LIP controller's trials on both axes."""
    rung = discrimination.discrimination_rung(16, seed=3, k=4, sets=("lqr",))
    assert set(rung["sets"]) == {"lqr"} and rung["sets"]["lqr"]["expected"] == "mjmpc does not win"
    for name, s in rung["sets"].items():
        assert set(s["models"]) == set(registry.MODELS)
        for axis in ("x", "z"):
            pooled = {m: v[axis]["cross_validated"]["pooled"] for m, v in s["models"].items()}
            assert s["winner"][axis] == max(pooled, key=pooled.get)
            assert s["mjmpc_wins"][axis] == (s["winner"][axis] == "mjmpc")
            gap, rivals = s["mjmpc_gap"][axis], {m: v for m, v in pooled.items() if m != "mjmpc"}
            assert gap["versus"] == max(rivals, key=rivals.get)  # the MJMPC against its best rival,
            assert gap["gap"] == pytest.approx(pooled["mjmpc"] - rivals[gap["versus"]])  # as the table pools
            assert s["told_apart"][axis] == gap["told_apart"]
        assert s["met"], (name, s["winner"])
    assert rung["all_met"]


def test_a_measured_set_is_scored_beside_the_synthetic_ones():
    """A measured set (PD-return trials standing in for the PD hold's own): scored by every model,
    its source and trial count kept, no decoder named as its truth, the MJMPC expected to lose it
    (and losing it); an unknown measured set is refused, naming the known ones."""
    df, _ = rival_trials(16, kind="pd", seed=4, noise_m=1e-4)
    rung = discrimination.discrimination_rung(16, seed=3, k=4, sets=(), measured={"pd_hold": (df, "stand-in")})
    s = rung["sets"]["pd_hold"]
    assert set(rung["sets"]) == {"pd_hold"} and set(s["models"]) == set(registry.MODELS)
    assert s["source"] == "stand-in" and s["n_trials"] == 16 and s["made_by"] == discrimination.MEASURED["pd_hold"]
    assert s["true_model_wins"] is None and s["expected"] == "mjmpc does not win"
    assert s["mjmpc_wins"] == {a: s["winner"][a] == "mjmpc" for a in ("x", "z")}
    assert s["met"] and not any(s["mjmpc_wins"].values()) and rung["all_met"]
    with pytest.raises(ParameterError, match="unknown; allowed: \\['pd_hold'\\]"):
        discrimination.discrimination_rung(16, sets=(), measured={"pd_holds": (df, "")})


def test_the_ladder_file_holds_the_discrimination_rung(tmp_path, monkeypatch):
    """write_validation puts the rung into controller_decoding.json (here a stand-in for the rung,
    which the test above runs), with its trial count and the ladder's folds."""
    from vpush_lib.decoding.validation import ladder as validation
    from vpush_lib.decoding.validation.synthetic import closed_loop_trials

    monkeypatch.setattr(validation, "discrimination_rung", lambda n, **kw: {"n_trials": n, "k": kw["k"]})
    df, _ = closed_loop_trials(12, seed=3)
    validation.write_validation(df, tmp_path / "v.json", decoder.DecoderParams(), k=3, n_synthetic=12, n_reference=6,
                             n_discrimination=9)
    assert json.loads((tmp_path / "v.json").read_text())["rung_discrimination"] == {"n_trials": 9, "k": 3}


def test_the_pooled_gap_is_a_paired_bootstrap_over_the_common_trials():
    """pooled_gap by hand on a 3-trial frame: two decodings' held-out R^2 and the trials' SST give
    gap = (sum SSE_b - sum SSE_a) / sum SST; identical decodings have a zero interval (not told apart),
    and one decoding far ahead on every trial is told apart."""
    df, _ = rival_trials(3, kind="pd", seed=4, noise_m=1e-4)
    trials = trials_from_frame(df)
    ids = [tr.start.trial_id for tr in trials]

    def res(r2s):
        return {"trials": trials, "cv": pd.DataFrame({"trial_id": ids, "axis": "x", "r2_cv": r2s})}

    sst = fit_module.sst_by_trial(trials)
    w = np.array([sst[(i, "x")] for i in ids])
    a, b = np.array([0.9, 0.5, 0.8]), np.array([0.7, 0.6, 0.1])
    got = discrimination.pooled_gap(res(a), res(b), "x")
    assert got["n"] == 3 and got["gap"] == pytest.approx(((1 - b) * w).sum() / w.sum() - ((1 - a) * w).sum() / w.sum())
    assert got["ci95"][0] <= got["gap"] <= got["ci95"][1]
    same = discrimination.pooled_gap(res(a), res(a), "x")
    assert same["gap"] == 0.0 and same["ci95"] == [0.0, 0.0] and not same["told_apart"]
    assert discrimination.pooled_gap(res(a), res(a - 0.5), "x")["told_apart"]
    assert discrimination.pooled_gap(res(a), res(b), "z") == {"gap": None, "ci95": None, "n": 0, "told_apart": False}
