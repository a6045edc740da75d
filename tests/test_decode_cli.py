"""`vpush decode` and the CLI: same numbers as the library, callables, bad input -> exit 2, no partial output."""

import json
from pathlib import Path

import pytest

from vpush_lib import cli
from vpush_lib.decode import DecodeConfig, decode
from vpush_lib.decoding import decoder
from vpush_lib.trials.rollouts import read_trials

SMALL = dict(n_trials=12, k=3, n_jobs=1, impulse_range_ns=(0.0, 60.0), max_impulse=False, duration_s=2.5)


POLICY = str(Path(__file__).resolve().parents[1] / "data" / "policy")


@pytest.fixture(scope="module")
def decoded_policy(tmp_path_factory, valkyrie_dir):
    out = tmp_path_factory.mktemp("d") / "policy"
    return decode(POLICY, out, DecodeConfig(**SMALL), progress=False)


def _z_f() -> float:
    """The height target vpush decode takes for POLICY: its standing CoM height (evaluation.json), else
    Valkyrie's nominal pose's."""
    from vpush_lib.learning.policy_facts import standing_com_height
    from vpush_lib.sim.stance import nominal_com_height

    z = standing_com_height(POLICY)
    return nominal_com_height() if z is None else z


def _same(a, b):
    """Two Table II dicts (nested dicts of numbers, None for an empty cell) agree to 1e-12."""
    if isinstance(a, dict):
        assert set(a) == set(b)
        for k in a:
            _same(a[k], b[k])
    elif a is None or b is None:
        assert a is None and b is None
    else:
        assert a == pytest.approx(b, abs=1e-12)


def test_decode_of_shipped_policy_matches_library(decoded_policy, valkyrie_dir):
    """vpush decode's Table II is the decoder's on the very trials it collected (one collection for
    the module), its report quotes it, and no file of the old a0-fitted fit is written."""
    trials = read_trials(decoded_policy / "trials.parquet")
    per = trials.groupby("trial_id")[["impulse_ns"]].first()
    assert len(per) == SMALL["n_trials"] and per["impulse_ns"].between(*SMALL["impulse_range_ns"]).all()
    params = decoder.DecoderParams(z_nominal_m=_z_f())  # the policy's standing height, as vpush decode takes it
    lib = decoder.decode_frame(trials, k=3, seed=0, params=params)
    new = json.loads((decoded_policy / "table_ii.json").read_text())  # Table II: the decoder
    _same(new["paper_model"], json.loads(json.dumps(lib["table"])))
    for name in ("report.md", "report.html", "fig9.html", "fig10.html", "strategy_mix.html", "fig9.png", "t_f_model.json",
                 "trials.parquet", "provenance.json", "fits.parquet", "cv.parquet", *decoder.RESULT_FILES):
        assert (decoded_policy / name).is_file(), name
    assert not (decoded_policy / "table_ii_a0_fitted.json").exists()
    report = (decoded_policy / "report.md").read_text()
    assert "Table II: mean R^2 of the decoded controller" in report
    total = lib["table"]["x"]["total"]
    assert f"{total['cross_validated']['mean']:.3f}" in report and f"{total['null_constant_t_f']['mean']:.3f}" in report
    assert set(new) >= {"paper", "paper_model", "oracle_x_f", "n_trials"} and new["n_trials"] == SMALL["n_trials"]
    assert "cross_validated" in new["paper_model"]["x"]["total"]
    assert "cross_validated" not in new["oracle_x_f"]["x"]["total"]
    cv = __import__("pandas").read_parquet(decoded_policy / "cv.parquet")
    gait_json = json.loads((decoded_policy / "gait.json").read_text())
    summary = gait_json["summary"]
    per_trial = trials.groupby("trial_id")["survived"].first()
    assert gait_json["n_trials"] == len(per_trial) == SMALL["n_trials"]
    assert gait_json["survived"] == pytest.approx(per_trial.mean())
    for axis in ("x", "z"):
        c = cv[cv.axis == axis]
        assert summary[axis.upper()]["trials"] == len(c)
        assert summary[axis.upper()]["CV R^2"] == pytest.approx(c["r2_cv"].mean(), abs=1e-12)


def test_vpush_fit_gives_the_decoders_table_ii(decoded_policy, tmp_path, capsys, valkyrie_dir):
    """`vpush fit` on a trial file prints and writes the decoder's Table II (the one vpush decode wrote)."""
    out = tmp_path / "fit"
    assert cli.main(["fit", str(decoded_policy / "trials.parquet"), "--k", "3", "--z-nominal", repr(_z_f()),
                     "--out", str(out)]) == 0
    printed = json.loads(capsys.readouterr().out)
    written = json.loads((out / "table_ii.json").read_text())["paper_model"]
    _same(printed, written)
    _same(written, json.loads((decoded_policy / "table_ii.json").read_text())["paper_model"])
    assert not (out / "table_ii_a0_fitted.json").exists()


#: The PD baseline and a callable only need to run end to end: 6 trials of 1.5 s, 3 folds.
TINY = dict(SMALL, n_trials=6, duration_s=1.5, png=False)  # the PNGs: test_decode_of_shipped_policy_matches_library


@pytest.mark.parametrize("spec", ["pd", "tests.policies_for_tests:hold"])
def test_decode_pd_baseline_and_callable_policy(tmp_path, valkyrie_dir, spec):
    out = decode(spec, tmp_path / "d", DecodeConfig(**TINY), progress=False)
    assert json.loads((out / "provenance.json").read_text())["policy"] == spec
    assert (out / "report.md").is_file()
    per = read_trials(out / "trials.parquet").groupby("trial_id").size()
    assert len(per) == TINY["n_trials"]


def test_decode_recorded_trials(tmp_path):
    from vpush_lib.human.surrogate import surrogate_trials

    df, _ = surrogate_trials(12, seed=3)
    rec = tmp_path / "rec"
    rec.mkdir()
    df[["trial_id", "t", "com_x", "com_z", "impulse_ns", "push_time_s"]].to_csv(rec / "trials.csv", index=False)
    assert cli.main(["decode", "--trials", str(rec), "--out", str(tmp_path / "h"), "--k", "3", "--no-png", "--n-jobs", "1"]) == 0
    assert not list((tmp_path / "h").glob("*.png")) and (tmp_path / "h" / "fig9.html").is_file()
    assert not (tmp_path / "h" / "gait.json").exists()  # recordings hold no foot contacts: nothing to count
    assert (tmp_path / "h" / "report.md").is_file()


@pytest.mark.parametrize("args, needle", [
    (["decode", "{tmp}/not_a_model.zip"], "not a loadable"),
    (["decode", "pd", "--env-id", "Nope-v9"], "does not exist"),
    (["decode", "--trials", "{tmp}/badtrials"], "missing columns"),
    (["decode", "pd", "--k", "1"], "k=1"),
])
def test_bad_input_exit_2_no_output(tmp_path, capsys, args, needle, valkyrie_dir):
    (tmp_path / "not_a_model.zip").write_bytes(b"garbage")
    (tmp_path / "badtrials").mkdir()
    (tmp_path / "badtrials" / "x.csv").write_text("a,b\n1,2\n")
    out = tmp_path / "out"
    argv = [a.replace("{tmp}", str(tmp_path)) for a in args] + ["--out", str(out), "--n-trials", "6"]
    assert cli.main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and needle in err[0]
    assert not out.exists() and not list(tmp_path.glob(".out.partial*"))


def test_help_documents_units(capsys):
    with pytest.raises(SystemExit):
        cli.main(["collect", "--help"])
    text = capsys.readouterr().out
    assert "N s" in text and "--scheduler" in text


def test_collect_engineered_controller(tmp_path, valkyrie_dir):
    import pandas as pd

    out = tmp_path / "ctrl"
    assert cli.main(["collect", "engineered", "--out", str(out), "--n-trials", "2", "--impulse-max", "30",
                     "--n-jobs", "1"]) == 0
    (path,) = out.glob("controller_trials_*.parquet")
    assert pd.read_parquet(path, columns=["trial_id"])["trial_id"].nunique() == 2
    assert cli.main(["collect", "engineered", "--out", str(out), "--n-trials", "2", "--scheduler", "tcp://x:1"]) == 2


def test_train_reward_options_reach_the_config(tmp_path, monkeypatch):
    from vpush_lib.learning import trpo

    seen = {}
    monkeypatch.setattr(trpo, "train", lambda cfg, out, resume=False, **kw: seen.update(cfg=cfg, out=out, **kw))
    assert cli.main(["train", "--out", str(tmp_path / "r"), "--w-feet", "0", "--feet-gate", "0.3",
                     "--w-dcm", "0.3", "--c-flight", "0.5", "--w-smooth", "0.1", "--k-rate", "2", "--k-rise", "4"]) == 0
    assert seen["cfg"].reward == {"feet_gate_mps": 0.3, "w_dcm": 0.3, "w_feet": 0.0, "c_flight": 0.5, "w_smooth": 0.1,
                                  "k_rate": 2.0, "k_rise": 4.0}
    seen.clear()
    assert cli.main(["train", "--out", str(tmp_path / "r"), "--action-filter-hz", "4"]) == 0
    assert seen["cfg"].env["action_filter_hz"] == 4.0  # kept in the provenance, so evaluation applies it too
    seen.clear()
    assert cli.main(["train", "--out", str(tmp_path / "r"), "--max-flight-s", "0"]) == 0
    assert seen["cfg"].env["max_flight_s"] == 0.0
    seen.clear()
    assert cli.main(["train", "--out", str(tmp_path / "r"), "--drop-prob", "0.1", "--drop-max-m", "0.6"]) == 0
    assert (seen["cfg"].env["drop_prob"], seen["cfg"].env["drop_max_m"]) == (0.1, 0.6)
    seen.clear()
    assert cli.main(["train", "--out", str(tmp_path / "r"), "--obs-noise", "0.01", "--use-sde",
                     "--purpose", "why"]) == 0
    assert seen["cfg"].env["obs_noise_std"] == 0.01 and seen["cfg"].use_sde and seen["purpose"] == "why"
    seen.clear()
    assert cli.main(["train", "--out", str(tmp_path / "r")]) == 0
    assert seen["cfg"].reward == {}  # unset options keep the environment's defaults
