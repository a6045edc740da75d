"""Pushes and the random training schedule: draws stay inside the band, sectors and links asked for."""

import numpy as np
import pytest

from vpush_lib.sim.pushes import PUSH_LINKS, Push, RandomPushSchedule


def _draws(schedule, n=400, seed=0):
    rng = np.random.default_rng(seed)
    return [p for _ in range(n) for p in schedule.sample(rng)]


def test_default_schedule_covers_the_circle_and_the_range():
    pushes = _draws(RandomPushSchedule(max_impulse_ns=100.0, p_push=1.0))
    j = np.array([p.impulse_ns for p in pushes])
    d = np.array([p.direction_deg for p in pushes])
    assert j.min() < 10.0 and j.max() > 90.0 and j.max() <= 100.0
    assert np.histogram(d, bins=4, range=(0, 360))[0].min() > 60  # every quadrant
    assert {p.link for p in pushes} <= set(PUSH_LINKS) and any(p.link == "pelvis" for p in pushes)


def test_band_sectors_and_links():
    sched = RandomPushSchedule(max_impulse_ns=100.0, p_push=1.0, min_fraction=0.6,
                               direction_centres_deg=(0.0, 180.0), direction_spread_deg=30.0,
                               link_weights={"pelvis": 1.0, "torso": 1.0})
    pushes = _draws(sched)
    j = np.array([p.impulse_ns for p in pushes])
    assert j.min() >= 60.0 and j.max() <= 100.0
    d = np.array([p.direction_deg for p in pushes])
    off = np.minimum(np.abs((d + 180.0) % 360.0 - 180.0), np.abs(d - 180.0))  # from 0 or from 180
    assert off.max() <= 30.0 + 1e-9
    assert (np.abs(d - 180.0) <= 30.0).mean() == pytest.approx(0.5, abs=0.1)  # both sectors used
    assert {p.link for p in pushes} == {"pelvis", "torso"}
    sched.max_impulse_ns = 200.0  # the curriculum moves the band with its level
    assert min(p.impulse_ns for p in _draws(sched, 100)) >= 120.0


@pytest.mark.parametrize("kwargs, match", [
    (dict(min_fraction=1.5), "min_fraction"), (dict(direction_spread_deg=200.0), "direction_spread_deg"),
    (dict(link_weights={"nose": 1.0}), "link_weights"),
])
def test_bad_schedule_is_named(kwargs, match):
    with pytest.raises(ValueError, match=match):
        RandomPushSchedule(**kwargs)


def test_push_force_is_impulse_over_duration():
    p = Push(50.0, 90.0, "torso", 0.3, 0.1)
    assert np.allclose(p.force, [0.0, 500.0, 0.0], atol=1e-9)
    assert p.active(0.3) and p.active(0.39) and not p.active(0.4)


def test_default_training_pushes_hit_pelvis_and_torso_only():
    """The paper's protocol: the shin push of Fig. 5 is never seen in training."""
    from vpush_lib.sim.pushes import TRAINING_LINKS

    sched = RandomPushSchedule(max_impulse_ns=100.0, p_push=1.0)
    rng = np.random.default_rng(0)
    links = {sched.sample(rng)[0].link for _ in range(2000)}
    assert links == set(TRAINING_LINKS) == {"pelvis", "torso"}


def test_direction_convention_is_the_force_direction():
    """0 deg is a force along +x (pushes the robot forward: a push from behind), 180 deg along -x (a
    push from the front), 90 deg along +y (to the robot's left: a push from its right side)."""
    from vpush_lib.sim.pushes import DIRECTIONS, PUSHED_FROM

    unit = {name: Push(10.0, deg).force / np.linalg.norm(Push(10.0, deg).force) for name, deg in DIRECTIONS.items()}
    assert np.allclose(Push(60.0, direction_deg=0.0).force / 600.0, [1.0, 0.0, 0.0], atol=1e-12)
    assert np.allclose(unit["forward"], [1, 0, 0], atol=1e-12) and np.allclose(unit["backward"], [-1, 0, 0], atol=1e-12)
    assert np.allclose(unit["left"], [0, 1, 0], atol=1e-12) and np.allclose(unit["right"], [0, -1, 0], atol=1e-12)
    assert PUSHED_FROM["forward"] == "from behind" and PUSHED_FROM["backward"] == "from the front"
    assert set(PUSHED_FROM) == set(DIRECTIONS)


def test_zero_degree_pelvis_push_moves_the_com_forward(env_factory):
    """A 60 N s pelvis push at 0 deg (from behind), then a few policy steps of zero action: the CoM
    has moved along +x, and more along x than along y."""
    env = env_factory(sense_hz=100.0, pushes=[Push(60.0, direction_deg=0.0, link="pelvis", time_s=0.04)])
    _, info0 = env.reset(seed=0)
    for _ in range(5):
        _, _, _, _, info = env.step(np.zeros(11))
    dx, dy = np.asarray(info["com"][:2]) - np.asarray(info0["com"][:2])
    assert dx > 0.0 and abs(dy) < abs(dx)
    assert info["com_vel"][0] > 0.0
