"""Stepping terms of the lab preset's reward: a foot lift gated by the capture point, and a touch-down.

The lab's reward (:func:`vpush_lib.envs.lab.lab_reward`) asks for a still stance but says nothing
about when a step is right, and a policy trained on it stands like its PD hold and never steps fore
or aft. These two terms, both off by default (the lab has neither), say when. With ``c`` the CoM,
``v`` its velocity, ``h`` the nominal CoM height and ``omega = sqrt(g / h)``, the instantaneous
capture point is

    xi = c_xy + v_xy / omega                                                               (m)

and the *stance polygon* is the hull of both soles' rectangles (:func:`vpush_lib.sim.support.in_support`,
axis-aligned, half sizes ``SOLE_SIZE / 2``) at their current horizontal positions, shrunk by
``margin_m``: where both feet would stand if both were down. Per PD tick,

* **lift** (``lift_penalty``, reward per tick, > 0 is a cost): paid while a foot is off the ground
  (normal force <= ``contact_n``) and ``xi`` is inside the stance polygon, so lifting a foot costs
  nothing once the capture point has left it: a step is then what the pendulum needs;
* **touch-down** (``touchdown_bonus``, once per step): paid at the tick a swing foot lands after at
  least ``min_swing_s`` in the air, when ``xi`` had left the stance polygon during that swing (the
  step was needed) and is inside the new stance polygon at landing (the step captured it).

Like the lab's terms, the lift is averaged over the 20 ticks of an action; the touch-down is added
whole to the action it lands in. :class:`StepTracker` keeps the swing state between ticks.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..errors import ParameterError
from ..origins import origins
from ..sim.constants import GRAVITY
from ..sim.robot import SOLE_SIZE
from ..sim.support import in_support

__all__ = ["SteppingConfig", "capture_point", "in_stance_polygon", "StepTracker"]


@origins(addition=("lift_penalty", "touchdown_bonus", "margin_m", "min_swing_s", "contact_n"))
@dataclass
class SteppingConfig:
    """The stepping terms (module docstring): ``lift_penalty`` (reward per PD tick, >= 0; 0: off),
    ``touchdown_bonus`` (reward once per step, >= 0; 0: off), ``margin_m`` (m the stance polygon is
    shrunk by), ``min_swing_s`` (s a foot must be in the air for its landing to count),
    ``contact_n`` (N of normal force above which a foot touches)."""

    lift_penalty: float = 0.0
    touchdown_bonus: float = 0.0
    margin_m: float = 0.02
    min_swing_s: float = 0.1
    contact_n: float = 1.0

    @property
    def active(self) -> bool:
        return self.lift_penalty > 0.0 or self.touchdown_bonus > 0.0

    def validate(self) -> None:
        checks = [
            ("lift_penalty", 0.0 <= self.lift_penalty <= 100.0, "[0, 100] per tick"),
            ("touchdown_bonus", 0.0 <= self.touchdown_bonus <= 1000.0, "[0, 1000] per step"),
            ("margin_m", 0.0 <= self.margin_m < 0.08, "[0, 0.08) m (half the sole's width)"),
            ("min_swing_s", 0.0 <= self.min_swing_s <= 2.0, "[0, 2] s"),
            ("contact_n", 0.0 <= self.contact_n <= 1000.0, "[0, 1000] N"),
        ]
        for name, ok, allowed in checks:
            value = getattr(self, name)
            if not ok or not math.isfinite(value):
                raise ParameterError(f"SteppingConfig.{name}={value!r} is out of range: allowed {allowed}")


def capture_point(com, com_vel, com_height_m: float) -> tuple[float, float]:
    """``xi = c_xy + v_xy / omega``, ``omega = sqrt(g / com_height_m)`` (m; world frame)."""
    omega = math.sqrt(GRAVITY / com_height_m)
    return com[0] + com_vel[0] / omega, com[1] + com_vel[1] / omega


def in_stance_polygon(point, soles, margin_m: float) -> bool:
    """Whether ``point`` (x, y) is in the hull of both soles' rectangles (centres ``soles[0]``,
    ``soles[1]``; half sizes ``SOLE_SIZE / 2 - margin_m``)."""
    hx, hy = 0.5 * SOLE_SIZE[0] - margin_m, 0.5 * SOLE_SIZE[1] - margin_m
    (ax, ay), (bx, by) = soles[0][:2], soles[1][:2]
    return bool(in_support(point[0], point[1], ax, ay, bx, by, hx, hy))


class StepTracker:
    """The stepping terms tick by tick (module docstring), with each foot's swing state: how long it
    has been in the air and whether the capture point left the stance polygon meanwhile.

    :meth:`tick` returns ``(lift, touchdown)``: the tick's lift cost (to subtract, per tick) and its
    touch-down bonus (to add once); :attr:`steps` counts the rewarded touch-downs of the episode."""

    def __init__(self, cfg: SteppingConfig, com_height_m: float, pd_hz: float):
        cfg.validate()
        self.cfg, self.com_height_m, self.dt = cfg, float(com_height_m), 1.0 / float(pd_hz)
        self.reset()

    def reset(self) -> None:
        self.air_s = [0.0, 0.0]
        self.needed = [False, False]
        self.steps = 0

    def tick(self, com, com_vel, soles, forces) -> tuple[float, float]:
        cfg = self.cfg
        xi = capture_point(com, com_vel, self.com_height_m)
        inside = in_stance_polygon(xi, soles, cfg.margin_m)
        lift, bonus = 0.0, 0.0
        for i in (0, 1):
            if forces[i] > cfg.contact_n:  # on the ground: a landing ends a swing
                if self.air_s[i] >= cfg.min_swing_s and self.needed[i] and inside:
                    bonus += cfg.touchdown_bonus
                    self.steps += 1
                self.air_s[i], self.needed[i] = 0.0, False
            else:
                self.air_s[i] += self.dt
                self.needed[i] = self.needed[i] or not inside
                if inside:
                    lift = cfg.lift_penalty
        return lift, bonus
