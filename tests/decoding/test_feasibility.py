"""Inverted-pendulum feasibility: static balance, known accelerations, limits."""

import numpy as np
import pytest

from vpush_lib.decoding import feasibility, mjmpc


def test_static_pendulum_needs_weight_and_no_torque():
    w = feasibility.required_wrench(np.zeros(3), np.ones(3), np.zeros(3), np.zeros(3), mass=100.0)
    np.testing.assert_allclose(w.force, 981.0)
    np.testing.assert_allclose(w.torque, 0.0, atol=1e-9)


def test_leaning_and_accelerating():
    # CoM 0.1 m ahead of the pivot, at rest: gravity torque -m g x
    w = feasibility.required_wrench([0.1], [1.0], [0.0], [0.0], mass=100.0)
    assert w.torque[0] == pytest.approx(-981.0 * 0.1)
    # upright, accelerating forward at 1 m/s^2: torque m a z
    w = feasibility.required_wrench([0.0], [1.0], [1.0], [0.0], mass=100.0)
    assert w.torque[0] == pytest.approx(100.0)


def test_mjmpc_reference_is_feasible_and_limits_detect():
    tr = mjmpc.trajectory([0.0, 0.6, 0.0], 0.1, 0.8, 0.01, 120)
    w = feasibility.required_wrench(tr[:, 0], np.full(120, 1.05), tr[:, 2], np.zeros(120))
    assert w.feasible()
    assert not w.feasible(f_max=1000.0)
    assert 0 < w.margins()["force"] < 1


def test_bad_input():
    with pytest.raises(ValueError, match="one shape"):
        feasibility.required_wrench([0, 0], [1], [0], [0])
    with pytest.raises(ValueError, match="above the pivot"):
        feasibility.required_wrench([0], [-1], [0], [0])


def test_a_pulling_kick_force_is_infeasible():
    """A CoM accelerating downwards faster than gravity needs the leg to pull: F < 0, infeasible
    however small |F| is. (az = -2 g at rest over the pivot: F = m (az + g) = -m g.)"""
    w = feasibility.required_wrench(np.zeros(3), np.full(3, 1.0), np.zeros(3), np.full(3, -2 * 9.81))
    assert np.all(w.force < 0) and abs(w.force[0]) < 2500.0
    assert not w.feasible()
