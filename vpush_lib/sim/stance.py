"""The nominal stance: Valkyrie's nominal pose standing on the ground (:func:`stand`), and the
CoM height of that stance (:func:`nominal_com_height`), the paper's ``z_f`` for a model of
Valkyrie, measured once per description folder and cached. SI units."""

from __future__ import annotations

import functools

from .robot import nominal_joint_vector
from .world import ValkyrieSim

__all__ = ["stand", "nominal_com_height"]


def stand(sim: ValkyrieSim, q, height_m: float = 0.0) -> float:
    """Pose ``sim`` in the joint angles ``q`` (rad) with its lowest sole ``height_m`` above the
    ground, level and at the origin; returns the base height (m) at which the soles touch it."""
    sim.set_pose(q, [0, 0, 1.2])
    z0 = 1.2 - float(sim.sole_positions()[:, 2].min())
    sim.set_pose(q, [0.0, 0.0, z0 + height_m])
    return z0


@functools.lru_cache(maxsize=4)
def nominal_com_height(valkyrie_dir: str | None = None) -> float:
    """The nominal pose's CoM height (m) standing on the ground: the paper's ``z_f`` for a model
    of Valkyrie (the environments' ``nominal_com_height``, to the bit). Measured once per
    description folder (``None``: the one :func:`~.robot.find_valkyrie_dir` finds) and cached."""
    sim = ValkyrieSim(valkyrie_dir)
    try:
        stand(sim, nominal_joint_vector())
        return float(sim.readings(sim.grab()).com[2])
    finally:
        sim.close()
