"""The time left of a build (``make book``): each step's line ends with an estimate.

The estimate is read from the step times of the last measured build of the same kind on this
machine, in ``bench/results/timings.json`` (:data:`TIMINGS`, written by ``bench/timings.py``): the
fresh clone's ``make book`` (the committed trials decoded), or ``make book FRESH=1`` (every trial
collected anew). The expected times of the steps still to run are scaled by how long the steps
done so far took against their expected times, so that a slower or faster machine reads right
after its first steps:

    left = (sum_done actual / sum_done expected) * sum_todo expected      (s)

(the ratio 1 until 30 s of expected work is done; a step the measurement lacks counts the median
of the measured ones). Without a measurement no estimate is given. A step's name is a result step
of :data:`vpush_lib.report.results.STEPS`, a notebook's name, or ``render``.
"""

from __future__ import annotations

import json
import re
import statistics
from collections.abc import Iterable, Mapping
from pathlib import Path

from ..paths import ROOT

__all__ = ["TIMINGS", "TimeLeft", "step_times", "format_left"]

#: The measured wall times (``bench/timings.py``), relative to the repository's root.
TIMINGS = "bench/results/timings.json"

#: A line of the build's log that closes a step: ``  <name>: ... in <seconds> s``.
_STEP_LINE = re.compile(r"^\s+(?P<name>[A-Za-z0-9_]+): .* in (?P<s>\d+(?:\.\d+)?) s$")
#: A chapter reused from the cache: it took no time.
_REUSED_LINE = re.compile(r"^\s+(?P<name>[A-Za-z0-9_]+): unchanged, reused$")


def step_times(lines: Iterable[str]) -> dict[str, float]:
    """``{step: seconds}`` of a build's log: each line ``  <name>: ... in <s> s`` (a result step, a
    chapter executed, the render), a chapter ``unchanged, reused`` at 0 s."""
    out: dict[str, float] = {}
    for line in lines:
        line = line.rstrip("\n")
        if m := _STEP_LINE.match(line):
            out[m["name"]] = float(m["s"])
        elif m := _REUSED_LINE.match(line):
            out[m["name"]] = 0.0
    return out


def format_left(seconds: float) -> str:
    """``"about 12 min left"``, ``"about 40 s left"``, ``"under 10 s left"``."""
    if seconds < 10:
        return "under 10 s left"
    if seconds < 90:
        return f"about {10 * round(seconds / 10):.0f} s left"
    return f"about {seconds / 60:.0f} min left"


class TimeLeft:
    """The estimate of the module docstring over the steps ``plan`` (names, in order), from the
    expected step times ``expected`` (s; empty: no estimate)."""

    def __init__(self, plan: Iterable[str], expected: Mapping[str, float] | None = None):
        self.plan = list(plan)
        self.expected = {k: float(v) for k, v in (expected or {}).items()}
        self.done: dict[str, float] = {}

    @classmethod
    def measured(cls, plan: Iterable[str], fresh: bool, root: str | Path = ROOT) -> TimeLeft:
        """:class:`TimeLeft` over ``plan`` with the step times of the last measured ``make book``
        (``fresh``: ``make book FRESH=1``) in :data:`TIMINGS` under ``root``; none where it has none."""
        path = Path(root) / TIMINGS
        try:
            entry = json.loads(path.read_text()).get("make_book_FRESH" if fresh else "make_book_fresh_clone") or {}
        except (OSError, ValueError):
            entry = {}
        return cls(plan, entry.get("steps_s") if entry.get("rc") == 0 else None)

    def skip(self, names: Iterable[str]) -> None:
        """Take ``names`` out of the plan (reused: they take no time and say nothing of the machine)."""
        gone = set(names)
        self.plan = [n for n in self.plan if n not in gone]

    def finished(self, name: str, seconds: float) -> None:
        """Step ``name`` took ``seconds`` (s)."""
        self.done[name] = float(seconds)

    def left_s(self) -> float | None:
        """Seconds left for the steps of the plan not yet finished; ``None`` without a measurement."""
        known = [self.expected[n] for n in self.plan if n in self.expected]
        if not known:
            return None
        fill = statistics.median(known)
        expect = lambda n: self.expected.get(n, fill)  # noqa: E731
        done_expected = sum(expect(n) for n in self.done if n in self.plan)
        done_actual = sum(s for n, s in self.done.items() if n in self.plan)
        scale = done_actual / done_expected if done_expected >= 30.0 and done_actual > 0 else 1.0
        return scale * sum(expect(n) for n in self.plan if n not in self.done)

    def text(self) -> str:
        """``", about 12 min left"``, or ``""`` without a measurement."""
        s = self.left_s()
        return "" if s is None else f", {format_left(s)}"
