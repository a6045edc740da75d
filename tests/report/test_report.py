"""The README's headline numbers are those of the result files, and the README stays a front door."""

import json
import re
import shutil
from pathlib import Path

import pytest

from vpush_lib.paths import MissingInputError
from vpush_lib.report import readme as report

ROOT = Path(__file__).resolve().parents[2]
README = ROOT / "README.md"


def _block_rows(text):
    block = report.current_block(text)
    return [line for line in block.splitlines() if line.startswith("| ") and not line.startswith("| what")]


def test_readme_numbers_are_the_result_files():
    """The README block is what the files give now (run `python -m vpush_lib.report.readme` after a rebuild)."""
    assert report.current_block(README.read_text()) == report.numbers_block(ROOT)
    assert not report.update_readme(README, ROOT, write=False)


def test_data_readme_lists_the_committed_trial_tables():
    """data/README.md's list of trial tables is what data/trials holds now (run `python -m vpush_lib.report.readme`)."""
    assert not report.update_data_readme(ROOT / "data" / "README.md", ROOT, write=False)
    block = report.trials_block(ROOT)
    for f in sorted((ROOT / "data" / "trials").glob("*.parquet")):
        assert f"`{f.name}`" in block


def test_readme_rows_quote_their_files():
    """Each number is checked against its file directly, not through headline_numbers."""
    rows = {r.split(" | ")[-1].strip(" |`"): r for r in _block_rows(README.read_text())}
    ev = json.loads((ROOT / report.EVALUATION).read_text())["max_impulse_ns"]
    ev_rows = [r for r in _block_rows(README.read_text()) if report.EVALUATION in r]
    for who, row in zip(("policy", "pd_baseline"), ev_rows):
        assert " / ".join(f"{ev[d][who]:.0f}" for d in report.FORCE_ORDER) in row
    wbc = json.loads((ROOT / report.WBC_EVAL).read_text())["max_impulse_ns"]
    assert " / ".join(f"{wbc[d]:.0f}" for d in report.FORCE_ORDER) in rows[report.WBC_EVAL]
    t2 = json.loads((ROOT / report.TABLE_II).read_text())  # the decoder's Table II
    tot = t2["paper_model"]
    for col in ("cross_validated", "null_constant_t_f"):
        assert f"{tot['x']['total'][col]['mean']:.2f} / {tot['z']['total'][col]['mean']:.2f}" in rows[report.TABLE_II]
    assert f"{t2['paper']['x']['total']:.2f} / {t2['paper']['z']['total']:.2f}" in rows[report.TABLE_II]
    second = json.loads((ROOT / report.SECOND_TABLE_II).read_text())["paper_model"]  # decoded beside it
    assert "; " + " / ".join(f"{second[a]['total']['cross_validated']['mean']:.2f}" for a in ("x", "z")) in rows[report.TABLE_II]
    assert report.TABLE_II_A0_FITTED not in rows  # the old fit's leaky table is no headline
    val = json.loads((ROOT / report.CONTROLLER_DECODING).read_text())
    for rung in ("rung_a", "rung_b"):
        tot = val[rung]["table"]
        cv = f"{tot['x']['total']['cross_validated']['mean']:.2f} / {tot['z']['total']['cross_validated']['mean']:.2f}"
        assert cv in rows[report.CONTROLLER_DECODING], rung
    cap = json.loads((ROOT / report.CAPTURABILITY).read_text())["bounds"]["step optimiser's limits"]
    assert f"{cap['forward']['2']:.0f} / {cap['backward']['2']:.0f}" in rows[report.CAPTURABILITY]


def test_readme_is_a_front_door():
    text = README.read_text()
    assert len(text.encode()) <= 4096
    assert len(_block_rows(text)) <= 6
    for cmd in ("make book", "make test", "make lab", "papermill", 'gym.make("vpush/ValkyriePush-v0"', "vpush decode"):
        assert cmd in text, cmd
    for link in re.findall(r"\]\(([^)]+)\)", text):
        assert (ROOT / link).exists(), f"README links to {link}, which does not exist"


def test_the_times_sentence_reads_the_timings_file_and_leaves_out_what_failed(tmp_path):
    assert report.times_block(tmp_path) == f"{report.TIMES_BEGIN}\n{report.TIMES_END}"  # nothing measured: nothing said
    (tmp_path / "bench" / "results").mkdir(parents=True)
    (tmp_path / report.TIMINGS).write_text(json.dumps({
        "machine": {"cores": 2}, "make_book_fresh_clone": {"rc": 0, "wall_min": 14.4},
        "make_book_FRESH": {"rc": 2, "wall_min": 3.0}, "make_test": {"rc": 0, "wall_min": 4.84},
        "reference_20_trials": {"wall_s": 26.2}}))
    text = report.times_block(tmp_path)
    assert "`make book` 14 min on a fresh clone" in text and "`make test` 4.8 min warm" in text
    assert "FRESH" not in text and "beside 26 s for 20 trials" in text and text.startswith(f"{report.TIMES_BEGIN}\nOn 2 cores")
    assert "<!-- times -->" in README.read_text()  # the README states them


def test_update_readme_rewrites_only_the_block(tmp_path):
    readme = tmp_path / "README.md"
    readme.write_text(f"intro\n{report.BEGIN}\n| old | 1 |\n{report.END}\nend\n")
    assert report.update_readme(readme, ROOT)
    text = readme.read_text()
    assert text.startswith("intro\n") and text.endswith("end\n") and "| old | 1 |" not in text
    assert report.current_block(text) == report.numbers_block(ROOT)
    assert not report.update_readme(readme, ROOT)  # now current
    assert report.main(["--readme", str(readme), "--check"]) == 0


def test_stale_or_unmarked_readme_is_named(tmp_path):
    readme = tmp_path / "README.md"
    readme.write_text("no markers\n")
    with pytest.raises(ValueError, match="README.md"):
        report.update_readme(readme, ROOT)
    readme.write_text(f"{report.BEGIN}\n| stale |\n{report.END}\n")
    assert report.main(["--readme", str(readme), "--check"]) == 1
    assert "| stale |" in readme.read_text()  # a check writes nothing


def test_a_missing_result_file_is_named(tmp_path):
    (tmp_path / "data" / "policy").mkdir(parents=True)
    shutil.copy(ROOT / report.EVALUATION, tmp_path / report.EVALUATION)
    with pytest.raises(MissingInputError, match="wbc_eval.json"):
        report.headline_numbers(tmp_path)


def test_compare_max_impulse_groups_by_outcome():
    """Read from the files: where the engineered controller withstands less than PD, the sentence says so."""
    ev = json.loads((ROOT / report.EVALUATION).read_text())["max_impulse_ns"]
    pd_hold = {d: v["pd_baseline"] for d, v in ev.items()}
    wbc = json.loads((ROOT / report.WBC_EVAL).read_text())["max_impulse_ns"]
    text = report.compare_max_impulse(wbc, pd_hold, "PD")
    where = {"forward": "forward", "backward": "backward", "left": "to the left", "right": "to the right"}
    less = [d for d in report.FORCE_ORDER if wbc[d] < pd_hold[d]]
    more = [d for d in report.FORCE_ORDER if wbc[d] > pd_hold[d]]
    for d in less:
        assert f"less {where[d]} ({wbc[d]:.0f} against {pd_hold[d]:.0f} N s)" in text or \
            f"less than PD {where[d]} ({wbc[d]:.0f} against {pd_hold[d]:.0f} N s)" in text
    for d in more:
        assert f"{where[d]} ({wbc[d]:.0f} against {pd_hold[d]:.0f} N s)" in text.split("less")[0]
    assert report.compare_max_impulse({"left": 2.0}, {"left": 3.0}, "PD") == "less than PD to the left (2 against 3 N s)"
    assert report.compare_max_impulse({"forward": 1.0, "left": 2.0}, {"forward": 1.0, "left": 3.0}, "PD") == \
        "as much as PD forward (1 against 1 N s); less to the left (2 against 3 N s)"


def test_table_ii_records_its_strategy_labels():
    """table_ii.json carries the label thresholds (calibrate) and the label count over all its trials."""
    t2 = json.loads((ROOT / "data" / "results" / "table_ii.json").read_text())
    labels = t2["strategy_labels"]
    assert sum(labels["trials"].values()) == t2["n_trials"]
    assert set(labels["trials"]) <= {"ankle", "hip", "toe", "step"}
    assert labels["thresholds"]["step_displacement"] >= 0.08


@pytest.mark.parametrize("step, policy, n, folder", [
    ("second_policy_tables", "second_policy", "second_trials", "SECOND_DIR"),
    ("previous_policy_tables", "previous_policy", "previous_trials", "PREVIOUS_DIR")])
def test_each_policy_beside_table_ii_is_pushed_as_table_ii_in_its_own_folder(monkeypatch, tmp_path, step, policy, n, folder):
    """second_policy_tables and previous_policy_tables decode their policy with Table II's seed and impulse
    range, its own count of trials and no off-CoM set, into its own folder of the results folder; 0 trials
    skip it."""
    from vpush_lib.report import results

    seen = {}
    monkeypatch.setattr(results, "decoder_tables", lambda sub: seen.setdefault("s", sub) and None)
    s = results.settings_for("small", results_dir=str(tmp_path), **{n: 5})
    getattr(results, step)(s)
    sub = seen["s"]
    assert sub.policy == getattr(s, policy) != s.policy and sub.n_trials == 5 and sub.off_com_trials == 0
    assert (sub.seed, sub.impulse_min, sub.impulse_max) == (s.seed, s.impulse_min, s.impulse_max)
    assert sub.results == s.results / getattr(results, folder) and sub.results.is_dir()
    assert getattr(results, step)(results.settings_for("small", **{n: 0})) is None
    assert 0 < getattr(results.SETTINGS["full"], n) <= results.SETTINGS["full"].n_trials
    assert step in results.ORDER and f"{getattr(results, folder)}/table_ii.json" in results.RESULTS
