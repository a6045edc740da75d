"""Rung (c) of the decoder's validation, as committed (``data/results/controller_law.json``): the
engineered controller with a known t_f law, decoded with the reading it implements, gives the law's
t_f back within 10 % at the median (in-sample), its cross-validated R^2 beats the one-t_f null, and
the law spans 0.4-1.2 s over at least 200 pushes (issue 37); the kept trials start above the noise
floor, where the law already gives about 0.5 s. The file is rebuilt by ``vpush results --only
controller_law``; the controller's latch itself is tested in tests/control/test_controller.py."""

import json
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def test_the_committed_rung_c_meets_its_thresholds():
    law = json.loads((ROOT / "data" / "results" / "controller_law.json").read_text())
    assert law["params"]["n_trials"] >= 200
    own = law["fixed_horizon"]  # the engineered controller plans with a fixed horizon
    a, b = law["params"]["controller"]["t_f_law"]
    lo, hi = law["params"]["controller"]["t_f_range"]
    assert lo <= 0.4 and hi >= 1.2 and a <= 0.4  # the law's own span
    assert own["true_t_f_s"]["min"] <= 0.55 and own["true_t_f_s"]["max"] >= 1.15 and own["true_t_f_s"]["n"] >= 100
    assert own["in_sample_t_f_relative_error_median"] <= 0.10
    x = own["table"]["x"]["total"]
    assert x["cross_validated"]["mean"] > x["null_constant_t_f"]["mean"]
    assert x["cross_validated"]["median"] > x["null_constant_t_f"]["median"]
