"""N-step capturability: the largest pelvis impulse any controller can stop with N steps.

A bound from the linear inverted pendulum (LIP) of height ``z_0`` (Koolen et al., "Capturability-based
analysis and control of legged locomotion, Part 1", IJRR 2012), to read the max impulses of the
evaluation against (issue 3: 210 N s fore and aft, 150 N s from the sides). Along one horizontal axis
the divergent component of motion (capture point) ``xi = c + cdot / omega``, ``omega = sqrt(g / z_0)``,
obeys ``xi' = omega (xi - p)`` for a CoP ``p`` inside the support. An impulse ``J`` (N s) on the
standing robot of mass ``m`` starts it at ``xi_0 = c_0 + J / (m omega)``. Every choice is made in the
robot's favour, so the bound is optimistic:

* the CoP sits on the sole edge nearest the push at all times, and shifts to the new support the
  instant a foot lands (no double-support time, no swing-foot dynamics, no height change);
* each step takes ``step_time_s``: ``xi <- e + (xi - e) exp(omega T)`` about that edge ``e``;
* each landing puts the sole as far as the limits allow; the robot is captured at the first landing
  (or at once, ``N = 0``: the ankle strategy) where ``xi`` lies within the outer sole edge.

Fore and aft, every step advances the support by ``step_length_m``. To the side the legs cannot
cross: the foot on the push side steps out to ``separation_max_m`` from the other (while the robot
stands on the far foot, whose edge lies on the wrong side of the CoM), then the far foot closes in to
``separation_min_m``, and so on, so only every other step gains ground.

Since ``xi`` after ``k`` steps is affine in ``xi_0`` with slope ``exp(k omega T)``, each landing gives
a largest capturable ``xi_0`` in closed form; the bound is the largest of those up to ``N``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..decoding.step_optimizer import StepParams
from ..errors import ParameterError
from ..sim.constants import GRAVITY
from ..sim.robot import ACTUATED_JOINTS, SOLE_SIZE

__all__ = ["DIRECTIONS", "CaptureModel", "max_impulse_ns", "bounds_table", "from_env"]

DIRECTIONS = ("forward", "backward", "left", "right")


@dataclass(frozen=True)
class CaptureModel:
    """The robot as a point-mass LIP with sole and step limits; SI units.

    Attributes:
        mass_kg: total mass. com_height_m: ``z_0``. step_time_s: time from lift-off to landing.
        stance_width_m: lateral distance between the sole centres standing.
        com_offset_m: the CoM's x from the sole centres' line standing (forward positive).
        sole_front_m, sole_back_m, sole_side_m: sole edges from its centre.
        step_length_m: most a step moves the support fore or aft (sole centre to sole centre).
        separation_max_m, separation_min_m: widest and narrowest lateral sole-centre distance.
    """

    mass_kg: float
    com_height_m: float
    step_time_s: float
    stance_width_m: float
    com_offset_m: float
    sole_front_m: float
    sole_back_m: float
    sole_side_m: float
    step_length_m: float
    separation_max_m: float
    separation_min_m: float

    def validate(self) -> None:
        """Raise ``ValueError`` naming the first bad attribute and its allowed range."""
        for name in ("mass_kg", "com_height_m", "step_time_s", "stance_width_m", "sole_front_m", "sole_back_m",
                     "sole_side_m", "step_length_m", "separation_max_m", "separation_min_m"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ParameterError(f"CaptureModel.{name}={v!r} is out of range: allowed a finite number > 0")
        if not math.isfinite(self.com_offset_m):
            raise ParameterError(f"CaptureModel.com_offset_m={self.com_offset_m!r} must be finite")
        if not self.separation_min_m <= self.stance_width_m <= self.separation_max_m:
            raise ParameterError(f"CaptureModel.stance_width_m={self.stance_width_m!r} is out of range: allowed "
                             f"[separation_min_m={self.separation_min_m}, separation_max_m={self.separation_max_m}] m")

    @property
    def omega(self) -> float:
        """LIP eigenfrequency ``sqrt(g / z_0)`` (1/s)."""
        return math.sqrt(GRAVITY / self.com_height_m)


def _landings(model: CaptureModel, direction: str, n_steps: int):
    """``(stance edge during each step, outer edge after each landing)`` along the push, with the CoM
    at the origin standing and positions measured in the push's direction (m)."""
    if direction in ("forward", "backward"):
        edge = model.sole_front_m if direction == "forward" else model.sole_back_m
        s0 = -model.com_offset_m if direction == "forward" else model.com_offset_m  # sole line from the CoM
        return [(s0 + k * model.step_length_m + edge, s0 + (k + 1) * model.step_length_m + edge)
                for k in range(n_steps)], s0 + edge
    near, far = model.stance_width_m / 2, -model.stance_width_m / 2
    out = []
    for k in range(n_steps):
        if k % 2 == 0:  # stand on the far foot, the near one steps out
            stance, near = far + model.sole_side_m, far + model.separation_max_m
        else:  # stand on the near foot, the far one closes in
            stance, far = near + model.sole_side_m, near - model.separation_min_m
        out.append((stance, near + model.sole_side_m))
    return out, model.stance_width_m / 2 + model.sole_side_m


def max_impulse_ns(model: CaptureModel, direction: str, n_steps: int) -> float:
    """Largest impulse (N s) on the standing robot, pushed towards ``direction`` (one of
    :data:`DIRECTIONS`), that the LIP can capture with at most ``n_steps`` steps (module docstring).
    ``n_steps = 0`` is the ankle strategy alone: ``J = m omega (e - c_0)`` for the sole edge ``e``."""
    model.validate()
    if direction not in DIRECTIONS:
        raise ParameterError(f"direction={direction!r} is not one of {DIRECTIONS}")
    if not (isinstance(n_steps, int) and 0 <= n_steps <= 1000):
        raise ParameterError(f"n_steps={n_steps!r} is out of range: allowed an integer in [0, 1000]")
    steps, edge0 = _landings(model, direction, n_steps)
    growth = math.exp(model.omega * model.step_time_s)
    best = edge0  # largest capturable xi_0 so far (m from the CoM)
    a, b = 0.0, 1.0  # xi_k = a + b xi_0
    for stance, outer in steps:
        a, b = stance + (a - stance) * growth, b * growth
        best = max(best, (outer - a) / b)
    return max(0.0, model.mass_kg * model.omega * best)


def bounds_table(model: CaptureModel, n_steps: tuple[int, ...] = (0, 1, 2, 4, 50)) -> dict[str, dict[int, float]]:
    """:func:`max_impulse_ns` for every direction and each step count in ``n_steps``."""
    return {d: {n: max_impulse_ns(model, d, n) for n in n_steps} for d in DIRECTIONS}


def from_env(env, step=None, kinematic_reach: bool = False) -> CaptureModel:
    """The :class:`CaptureModel` of a reset :class:`vpush_lib.envs.push_env.ValkyriePushEnv` standing: its mass,
    CoM and soles, with the step limits of the step optimiser (``step``, a
    :class:`vpush_lib.decoding.step_optimizer.StepParams`; its defaults if ``None``). With ``kinematic_reach``
    the widest stance is instead the most the leg's hip roll allows: the far sole where it stands and
    the near leg, hip to sole as long as standing, swung out to its hip-roll limit with the pelvis
    level (its height loss ignored, in the robot's favour)."""
    step = StepParams() if step is None else step
    m = env.measure()
    (lx, ly, lz), (rx, ry, _) = m["soles"].tolist()
    width = abs(ly - ry)
    separation_max = step.step_max[1]
    if kinematic_reach:
        hip = env.sim.link_position("leftHipRollLink")
        roll_max = float(env.sim.upper[ACTUATED_JOINTS.index("leftHipRoll")])
        separation_max = (hip[1] - ry) + (hip[2] - lz) * math.sin(roll_max)
    half_length, half_width = (float(v) / 2 for v in SOLE_SIZE)
    return CaptureModel(mass_kg=float(env.sim.mass), com_height_m=float(env.nominal_com_height),
                        step_time_s=step.t_min, stance_width_m=width,
                        com_offset_m=float(m["com"][0]) - 0.5 * (lx + rx),
                        sole_front_m=half_length, sole_back_m=half_length, sole_side_m=half_width,
                        step_length_m=step.step_max[0], separation_max_m=max(separation_max, width),
                        separation_min_m=min(step.width_min, width))
