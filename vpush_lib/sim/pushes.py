"""Impulse pushes: an impulse ``impulse_ns`` (N s) = force (N) x duration (s) on one link.

Directions are the direction of the *force* in the horizontal plane, in degrees from the world
+x axis (the robot faces +x at reset): 0 pushes the robot forward (a push from behind), 180 backward
(a push from the front), 90 to its left (a push from its right side), 270 to its right (from its left
side). :data:`DIRECTIONS` names the force's direction, :data:`PUSHED_FROM` where the pusher stands.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..errors import ParameterError
from ..origins import origins

__all__ = ["DIRECTIONS", "PUSHED_FROM", "PUSH_LINKS", "TRAINING_LINKS", "Push", "RandomPushSchedule"]

#: Named force directions (deg) used by the evaluation.
DIRECTIONS: dict[str, float] = {"forward": 0.0, "left": 90.0, "backward": 180.0, "right": 270.0}

#: Where the pusher stands for each named force direction of :data:`DIRECTIONS`: a forward force
#: (0 deg) is a push from behind, a backward one (180 deg) a push from the front.
PUSHED_FROM: dict[str, str] = {"forward": "from behind", "left": "from its right side",
                               "backward": "from the front", "right": "from its left side"}

#: Links a push may hit (names of the locked model; the upper body is merged into ``torso``).
PUSH_LINKS: tuple[str, ...] = (
    "pelvis", "torso",
    "leftHipPitchLink", "rightHipPitchLink",   # thighs
    "leftKneePitchLink", "rightKneePitchLink",  # shins
)


#: Links the training pushes hit by default, with their weights: the paper's pelvis and torso. Shins
#: and thighs are left out, so that the shin push of Fig. 5 stays a test of generalisation.
TRAINING_LINKS: dict[str, float] = {"pelvis": 0.7, "torso": 0.3}


@dataclass(frozen=True)
class Push:
    """One impulse push.

    Attributes:
        impulse_ns: impulse magnitude J (N s), >= 0.
        direction_deg: horizontal force direction (deg, 0 = +x, 90 = +y).
        link: name of the link that is pushed (one of :data:`PUSH_LINKS`).
        time_s: start of the push after reset (s), >= 0.
        duration_s: how long the constant force F = J / duration acts (s), > 0.
    """

    impulse_ns: float
    direction_deg: float = 0.0
    link: str = "pelvis"
    time_s: float = 0.5
    duration_s: float = 0.1

    def __post_init__(self) -> None:
        if not (math.isfinite(self.impulse_ns) and 0.0 <= self.impulse_ns <= 5000.0):
            raise ParameterError(f"Push.impulse_ns={self.impulse_ns!r} is out of range: allowed a finite number in [0, 5000] N s")
        if not math.isfinite(self.direction_deg):
            raise ParameterError(f"Push.direction_deg={self.direction_deg!r} is out of range: allowed any finite angle (deg)")
        if self.link not in PUSH_LINKS:
            raise ParameterError(f"Push.link={self.link!r} is not a pushed link: allowed one of {PUSH_LINKS}")
        if not (math.isfinite(self.time_s) and self.time_s >= 0.0):
            raise ParameterError(f"Push.time_s={self.time_s!r} is out of range: allowed a finite time >= 0 s")
        if not (math.isfinite(self.duration_s) and 0.0 < self.duration_s <= 1.0):
            raise ParameterError(f"Push.duration_s={self.duration_s!r} is out of range: allowed (0, 1] s")

    @property
    def force(self) -> np.ndarray:
        """World-frame force vector (N) while the push acts."""
        a = math.radians(self.direction_deg)
        f = self.impulse_ns / self.duration_s
        return np.array([f * math.cos(a), f * math.sin(a), 0.0])

    def active(self, t: float) -> bool:
        """Whether the push acts at time ``t`` (s), on the half-open interval [t0, t0 + duration)."""
        return self.time_s <= t + 1e-9 < self.time_s + self.duration_s


@origins(
    paper=("link_weights",),  # pelvis and torso (the paper's ref. [5]); 0.7 / 0.3 is the study's split
    study=("max_impulse_ns", "min_impulse_ns", "p_push", "time_range_s", "duration_s"),
    addition=("min_fraction", "direction_centres_deg", "direction_spread_deg"),
)
@dataclass
class RandomPushSchedule:
    """Training pushes: one push per episode with probability ``p_push``.

    Attributes:
        max_impulse_ns: upper end of the uniform impulse draw (the curriculum raises it).
        p_push: probability that an episode has a push at all (the rest teach a quiet stance).
        time_range_s: uniform range of the push start time.
        link_weights: probability of each link being hit (default :data:`TRAINING_LINKS`).
        min_fraction: the impulse is drawn from [max(min_impulse_ns, min_fraction * max_impulse_ns),
            max_impulse_ns], so that a curriculum can keep every push near its level.
        direction_centres_deg: force directions are drawn within ``direction_spread_deg`` of one of
            these (chosen at random); empty: uniform over the circle.
    """

    max_impulse_ns: float = 50.0
    min_impulse_ns: float = 0.0
    p_push: float = 0.85
    time_range_s: tuple[float, float] = (0.4, 1.2)
    duration_s: float = 0.1
    link_weights: dict[str, float] | None = field(default=None, metadata={
        "help": "comma list of links pushed, link or link=weight, equally likely when no weight is given "
                "(unset: pelvis 0.7, torso 0.3, as in the paper)", "flag": "push-links"})
    min_fraction: float = field(default=0.0, metadata={
        "help": "draw impulses from [fraction x level, level] (0: [0, level])", "flag": "push-min-fraction"})
    direction_centres_deg: tuple[float, ...] = field(default=(), metadata={
        "help": "comma list of force directions (deg, 0 = forward, 90 = left); none: all around",
        "flag": "push-directions"})
    direction_spread_deg: float = field(default=30.0, metadata={
        "help": "spread around each --push-directions entry (deg)", "flag": "push-spread"})

    def __post_init__(self) -> None:
        if not 0.0 <= self.min_fraction <= 1.0:
            raise ParameterError(f"RandomPushSchedule.min_fraction={self.min_fraction!r} is out of range: allowed [0, 1]")
        if not 0.0 <= self.direction_spread_deg <= 180.0:
            raise ParameterError(f"RandomPushSchedule.direction_spread_deg={self.direction_spread_deg!r} is out of range: allowed [0, 180] deg")
        if self.link_weights is not None and not set(self.link_weights) <= set(PUSH_LINKS):
            raise ParameterError(f"RandomPushSchedule.link_weights has keys {sorted(self.link_weights)}: allowed keys among {PUSH_LINKS}")

    def _direction(self, rng: np.random.Generator) -> float:
        if not self.direction_centres_deg:
            return float(rng.uniform(0.0, 360.0))
        centre = self.direction_centres_deg[int(rng.integers(len(self.direction_centres_deg)))]
        return float(centre + rng.uniform(-self.direction_spread_deg, self.direction_spread_deg)) % 360.0

    def sample(self, rng: np.random.Generator) -> list[Push]:
        """Draw the pushes of one episode."""
        if rng.random() >= self.p_push:
            return []
        weights = self.link_weights or TRAINING_LINKS
        links = list(weights)
        p = np.array([weights[k] for k in links], dtype=float)
        link = links[int(rng.choice(len(links), p=p / p.sum()))]
        lo = min(max(self.min_impulse_ns, self.min_fraction * self.max_impulse_ns), self.max_impulse_ns)
        return [Push(impulse_ns=float(rng.uniform(lo, self.max_impulse_ns)),
                     direction_deg=self._direction(rng), link=link,
                     time_s=float(rng.uniform(*self.time_range_s)), duration_s=self.duration_s)]
