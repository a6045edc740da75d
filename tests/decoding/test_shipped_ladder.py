"""The shipped validation ladder (``data/results/controller_decoding.json``, written by ``vpush results``)
meets issue 19's bars: a rebuild that loses them fails here, not silently in the book."""

import json
from pathlib import Path

import pytest

LADDER = Path(__file__).resolve().parents[2] / "data" / "results" / "controller_decoding.json"


@pytest.fixture(scope="module")
def ladder():
    return json.loads(LADDER.read_text())


def _cv(table, axis):
    return table[axis]["total"]["cross_validated"]["mean"]


def test_rung_a_recovers_the_known_closed_loop_and_its_law(ladder):
    """Rung (a): synthetic closed-loop MJMPC trials (receding replans, noise) decode to cross-validated
    R^2 >= 0.98 on both axes, from the measured start and from the known push; from the known push the
    t_f law comes back within 5 % (middle 80 % of the displacements)."""
    for rung in ("rung_a", "rung_a_x_start_push"):
        for axis in ("x", "z"):
            assert _cv(ladder[rung]["table"], axis) >= 0.98, (rung, axis)
    for axis in ("x", "z"):
        assert ladder["rung_a_x_start_push"]["t_f_law_relative_error"][axis]["max"] <= 0.05, axis


def test_rung_b_recovers_the_engineered_controller(ladder):
    """Rung (b): at least 300 trials of the engineered controller (step optimiser + MJMPC + QP in
    PyBullet) pushed on the pelvis decode to cross-validated R^2 >= 0.90 in x and in z, each beside its
    one-t_f null; the pushes off the CoM are decoded beside it with rung (b)'s law, and reported."""
    b = ladder["rung_b"]
    assert b["n_trials"] >= 300
    for axis in ("x", "z"):
        assert _cv(b["table"], axis) >= 0.90, axis
        assert b["table"][axis]["total"]["null_constant_t_f"]["mean"] is not None
    off = ladder["rung_b_off_com"]
    assert off["n_survived_decoded"] > 0 and "other_set_law" in off["table"]["x"]["total"]
    assert "pelvis" in off["tracking"]["by_link"] and len(off["tracking"]["by_link"]) > 1
