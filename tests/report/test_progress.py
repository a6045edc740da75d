"""vpush_lib.report.progress: the build's time left, from the step times of the last measured
build scaled by the steps done; and build_all's step lines that carry it."""

import json

import pytest

from vpush_lib.report import progress, results

LOG = """\
the result files (full settings) in data/results
  [1/2] tsne (full settings, 0 s so far)
trials for data/policy: a fresh build (VPUSH_FRESH=1), collecting 2000 trials, about 14 min
    tsne: data/results/tsne.json in 734 s
  [2/2] fig1 (full settings, 734 s so far, about 1 min left)
    fig1: data/results/fig1.json in 1 s
results: 735 s
[1/2] 00_protocol (735 s so far)
  00_protocol: executing ...
  00_protocol: executed in 4 s
  01_train: unchanged, reused
  render: the html in 51 s
book: book/_build/html/index.html (790 s)
"""


def test_step_times_reads_each_step_of_a_build_log():
    assert progress.step_times(LOG.splitlines()) == {"tsne": 734.0, "fig1": 1.0, "00_protocol": 4.0,
                                                     "01_train": 0.0, "render": 51.0}


def test_the_time_left_scales_the_measured_steps_by_the_pace_so_far():
    clock = progress.TimeLeft(["a", "b", "c", "new"], {"a": 100.0, "b": 100.0, "c": 200.0})
    assert clock.left_s() == pytest.approx(100 + 100 + 200 + 100)  # a step not measured counts the median
    clock.finished("a", 200.0)  # twice as slow as measured
    assert clock.left_s() == pytest.approx(2 * (100 + 200 + 100))
    clock.skip(["c"])  # reused
    assert clock.left_s() == pytest.approx(2 * (100 + 100))
    assert clock.text() == ", about 7 min left"
    short = progress.TimeLeft(["a", "b"], {"a": 10.0, "b": 50.0})
    short.finished("a", 1000.0)  # under 30 s of measured work done: the pace is not yet read
    assert short.left_s() == pytest.approx(50.0) and short.text() == ", about 50 s left"
    assert progress.TimeLeft(["a"], {}).text() == "" and progress.TimeLeft(["a"]).left_s() is None


def test_the_measurement_is_the_last_build_of_its_kind(tmp_path):
    (tmp_path / "bench" / "results").mkdir(parents=True)
    path = tmp_path / progress.TIMINGS
    path.write_text(json.dumps({"make_book_fresh_clone": {"rc": 0, "steps_s": {"a": 60.0}},
                                "make_book_FRESH": {"rc": 2, "steps_s": {"a": 600.0}}}))
    assert progress.TimeLeft.measured(["a"], fresh=False, root=tmp_path).left_s() == 60.0
    assert progress.TimeLeft.measured(["a"], fresh=True, root=tmp_path).left_s() is None  # a failed build says nothing
    path.write_text("{not json")
    assert progress.TimeLeft.measured(["a"], fresh=False, root=tmp_path).left_s() is None


def test_each_step_line_of_build_all_gives_the_time_left(fake_steps, tmp_path):
    s = results.settings_for("small", results_dir=str(tmp_path / "results"), wbc=True)
    lines = []
    clock = progress.TimeLeft(["first", "second", "00_protocol"], {"first": 600.0, "second": 120.0, "00_protocol": 60.0})
    results.build_all(s, log=lines.append, clock=clock)
    assert lines[0].startswith("[1/2] first (small settings, 0 s so far, about 13 min left)")
    assert lines[2].startswith("[2/2] second") and lines[2].endswith("under 10 s left)")  # at the pace of the first
    assert set(clock.done) == {"first", "second"}  # the chapters still to come stay in the plan
    assert results.steps_to_run(s) == ["first", "second"] and results.steps_to_run(s, ["second.json"]) == ["second"]
