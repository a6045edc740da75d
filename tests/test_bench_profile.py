"""bench/profile_results.py: each py-spy sample goes to the first group on its stack, once."""

import importlib.util
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
spec = importlib.util.spec_from_file_location("profile_results", ROOT / "bench" / "profile_results.py")
profile = importlib.util.module_from_spec(spec)
spec.loader.exec_module(profile)


def test_samples_go_to_the_first_group_on_their_stack(tmp_path):
    raw = tmp_path / "r.raw"
    raw.write_text("\n".join([
        "main (a.py:1);run_controller_trial (c.py:2);LabPushEnv.step (lab.py:3) 100",  # controller first
        "main (a.py:1);run_trial (r.py:9);LabPushEnv.step (lab.py:3) 50",
        "main (a.py:1);fit_t_f (vpush_lib/decoding/fit.py:5) 25",  # a folder
        "main (a.py:1);embedding_size (x.py:1) 5",  # not the function embed
    ]) + "\n")
    log = tmp_path / "b.log"
    log.write_text("  tsne: data/results/tsne.json in 12 s\n  fig1: data/results/fig1.json in 3 s\n")
    out = profile.summarise(raw, log, rate=50.0)
    g = out["core_s_by_group"]
    assert out["core_s_total"] == 180 / 50
    assert g["engineered controller trials (500 Hz WBC)"] == 2.0
    assert g["policy trials, lab environment (1 kHz physics)"] == 1.0
    assert g["decoding: other (closed loops, rungs, outputs)"] == 0.5
    assert g["other"] == 0.1 and sum(g.values()) == out["core_s_total"]
    assert out["step_wall_s"] == {"tsne": 12, "fig1": 3} and out["wall_s_sum_of_steps"] == 15
