"""Trials matched to what a policy survives: impulses drawn up to each direction's own maximum."""

import pytest

from vpush_lib.errors import ParameterError
from vpush_lib.trials import rollouts
from vpush_lib.trials.rollouts import CollectConfig, direction_max_ns, trial_pushes


def test_the_direction_maximum_is_interpolated_in_the_angle():
    by_dir = (100.0, 60.0, 80.0, 40.0)  # force forward, left, backward, right
    assert direction_max_ns(by_dir, 0.0) == 100.0 and direction_max_ns(by_dir, 180.0) == 80.0
    assert direction_max_ns(by_dir, 45.0) == pytest.approx(80.0)  # half way forward -> left
    assert direction_max_ns(by_dir, 315.0) == pytest.approx(70.0)  # half way right -> forward
    assert direction_max_ns(by_dir, 360.0 + 90.0) == 60.0


def test_each_push_stays_below_its_directions_maximum_from_the_same_random_numbers():
    by_dir = (100.0, 60.0, 80.0, 40.0)
    cfg = CollectConfig(n_trials=400, grid=10, impulse_max_by_direction_ns=by_dir)
    pushes = trial_pushes(cfg)
    assert all(p.impulse_ns <= direction_max_ns(by_dir, p.direction_deg) + 1e-9 for p in pushes)
    fwd = [p.impulse_ns for p in pushes if p.direction_deg == 0.0]
    assert max(fwd) > 0.95 * 100.0  # the range is used to its top
    same = CollectConfig(n_trials=400, grid=10)
    flat = CollectConfig(n_trials=400, grid=10, impulse_max_by_direction_ns=(same.impulse_range_ns[1],) * 4)
    assert trial_pushes(flat) == trial_pushes(same)  # one maximum everywhere: the unmatched draw, to the bit
    assert [p.direction_deg for p in pushes] == [p.direction_deg for p in trial_pushes(same)]


def test_a_bad_range_names_the_parameter_and_the_default_key_is_unchanged():
    with pytest.raises(ParameterError, match="impulse_max_by_direction_ns"):
        trial_pushes(CollectConfig(impulse_max_by_direction_ns=(100.0, 60.0, 80.0)))
    with pytest.raises(ParameterError, match="impulse_max_by_direction_ns"):
        trial_pushes(CollectConfig(impulse_max_by_direction_ns=(100.0, 60.0, 80.0, 0.0)))
    assert "impulse_max_by_direction_ns" not in rollouts.key_settings(CollectConfig())
    assert rollouts.cache_key("p", CollectConfig(), {}) != rollouts.cache_key(
        "p", CollectConfig(impulse_max_by_direction_ns=(100.0, 60.0, 80.0, 40.0)), {})
