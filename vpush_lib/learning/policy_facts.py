"""What a policy's ``evaluation.json`` (:mod:`vpush_lib.learning.evaluate`) says that the study's
later steps reuse: its largest survived impulse per push direction, which matches the decoded trials
to the policy (issue 47), and its standing CoM height, the ``z_f`` of eq. (5) ("regulates the CoM
height to its nominal position").

Each reader returns ``None`` where the file or the entry is absent (an older evaluation), so that
the caller states its fallback; a malformed entry is an error naming the file.
"""

from __future__ import annotations

import json
from pathlib import Path

from ..errors import ParameterError
from ..sim.pushes import DIRECTIONS

__all__ = ["FORCE_ORDER", "evaluation", "max_impulse_by_direction", "standing_com_height"]

#: The four named push directions, by the force's heading: 0, 90, 180 and 270 deg
#: (:data:`vpush_lib.sim.pushes.DIRECTIONS`; ``direction_deg = 0`` pushes the robot forward, a push from behind).
FORCE_ORDER: tuple[str, ...] = tuple(sorted(DIRECTIONS, key=DIRECTIONS.get))


def evaluation(policy_dir: str | Path) -> dict | None:
    """The policy folder's ``evaluation.json``, or ``None`` when it has none."""
    path = Path(policy_dir) / "evaluation.json"
    if not path.is_file():
        return None
    return json.loads(path.read_text())


def max_impulse_by_direction(policy_dir: str | Path, of: str = "policy") -> tuple[float, float, float, float] | None:
    """The max impulse (N s) per direction in :data:`FORCE_ORDER` (``max_impulse_ns[d][of]``) of the
    policy (``of="policy"``) or of its PD hold, measured beside it (``of="pd_baseline"``), or ``None``
    without an evaluation."""
    if of not in ("policy", "pd_baseline"):
        raise ParameterError(f"max_impulse_by_direction: of={of!r}; allowed 'policy' or 'pd_baseline'")
    ev = evaluation(policy_dir)
    if ev is None or "max_impulse_ns" not in ev:
        return None
    try:
        values = tuple(float(ev["max_impulse_ns"][d][of]) for d in FORCE_ORDER)
    except (KeyError, TypeError, ValueError) as exc:
        raise ParameterError(f"{Path(policy_dir) / 'evaluation.json'}: max_impulse_ns needs a {of!r} value for "
                             f"each of {', '.join(FORCE_ORDER)} ({exc!r})") from exc
    if not all(v > 0.0 for v in values):
        raise ParameterError(f"{Path(policy_dir) / 'evaluation.json'}: max_impulse_ns must be > 0 N s in every "
                             f"direction, got {values}")
    return values  # type: ignore[return-value]


def standing_com_height(policy_dir: str | Path) -> float | None:
    """The policy's CoM height (m) over its unpushed stance (``quality.policy.quiet_stance.com_height_m``,
    :func:`vpush_lib.learning.quality.standing_height`), or ``None`` where the evaluation lacks it."""
    ev = evaluation(policy_dir)
    z = (((ev or {}).get("quality") or {}).get("policy") or {}).get("quiet_stance", {}).get("com_height_m")
    if z is None:
        return None
    z = float(z)
    if not 0.3 < z < 2.0:
        raise ParameterError(f"{Path(policy_dir) / 'evaluation.json'}: com_height_m={z!r} out of range: "
                             "allowed (0.3, 2.0) m")
    return z
