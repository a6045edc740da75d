"""On one machine a rebuild is exact: the small-settings results built twice from nothing, each into a
folder of its own (trials collected again), are the same numbers."""

import json

import pandas as pd

from vpush_lib.report import results
from vpush_lib.trials.rollouts import read_trials

VOLATILE = {"created_utc", "wall_time_s", "wall_s"}


def _normalised(obj, root: str):
    if isinstance(obj, dict):
        return {k: _normalised(v, root) for k, v in obj.items() if k not in VOLATILE}
    if isinstance(obj, list):
        return [_normalised(v, root) for v in obj]
    if isinstance(obj, str):
        return obj.replace(root, "<run>")
    return obj


def test_the_small_results_rebuild_exactly(tmp_path, valkyrie_dir):
    built = []
    for run in ("a", "b"):
        s = results.settings_for("small", n_trials=6, off_com_trials=0,
                                 out_dir=str(tmp_path / run / "trials"), results_dir=str(tmp_path / run / "results"))
        results.build_all(s, only=["decoder_tables"], log=None)
        files = {f.name: _normalised(json.loads(f.read_text()), str(tmp_path / run))
                 for f in sorted((tmp_path / run / "results").glob("*.json"))}
        trials = sorted((tmp_path / run / "trials").glob("trials_*.parquet"))
        built.append((files, trials))
    (files_a, trials_a), (files_b, trials_b) = built
    assert set(files_a) == {"table_ii.json", "tf_models.json", "feasibility.json", "fig10.json"}
    assert [t.name for t in trials_a] == [t.name for t in trials_b] and trials_a
    for ta, tb in zip(trials_a, trials_b):
        pd.testing.assert_frame_equal(read_trials(ta), read_trials(tb), check_exact=True)
    for name in files_a:
        assert files_a[name] == files_b[name], name
