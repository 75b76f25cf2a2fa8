"""The bisection itself: from the results so far to the next magnitudes to probe.

Pure logic on ``{magnitude: (successes, trials)}``, one search per (controller, class);
it imports nothing that runs a simulation, so it is tested on synthetic success curves.

The model (docs/frontiers.md): success falls as the disturbance gets worse. Positions
along the range are *severities* u in [0, 1] (0 the mild end, 1 the worse end; in log
magnitude for a ``log`` class), so a ``worse: decreasing`` class (floor friction, wheel
gain) is searched exactly like an increasing one. For a level L, the *bracket* is the
first probe, from the mild end, whose point rate is below L (``fail``), and the probe
just milder than it (``pass``, whose rate is >= L by construction). A level is

* ``open`` while its bracket is wider than the tolerance: its midpoint is probed next;
* ``found`` once the bracket is narrower than ``tolerance`` (a fraction of the range), or
  for a whole-number class once no whole number lies inside it;
* ``above`` when even the worse end of the range passes (the frontier lies beyond it);
* ``below`` when the mild end already fails;
* ``max_probes`` when the probe budget ran out with the bracket still wide.

Because the bracket is the *first* failure from the mild side, a non-monotone curve
(a lucky pass beyond a failure) cannot move the frontier outwards: the estimate is the
conservative one.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

#: Significant digits a probed magnitude is rounded to (so it prints as it is).
DIGITS = 6

Status = Literal["open", "found", "above", "below", "max_probes"]
Counts = dict[float, tuple[int, int]]


@dataclass(frozen=True)
class Axis:
    """One class's search settings (from the ``frontier:`` section)."""

    lo: float
    hi: float
    worse: Literal["increasing", "decreasing"] = "increasing"
    integer: bool = False
    log: bool = False
    tolerance: float = 0.05
    max_probes: int = 8

    def severity(self, m: float) -> float:
        """Position of ``m`` in the range: 0 the mild end, 1 the worse end."""
        if self.log:
            u = (math.log(m) - math.log(self.lo)) / (math.log(self.hi) - math.log(self.lo))
        else:
            u = (m - self.lo) / (self.hi - self.lo)
        return u if self.worse == "increasing" else 1.0 - u

    def magnitude(self, u: float) -> float:
        """The magnitude at severity ``u`` (not rounded)."""
        x = u if self.worse == "increasing" else 1.0 - u
        if self.log:
            return math.exp(math.log(self.lo) + x * (math.log(self.hi) - math.log(self.lo)))
        return self.lo + x * (self.hi - self.lo)

    def ends(self) -> tuple[float, float]:
        """The mild end and the worse end of the range."""
        mild, worse = (self.lo, self.hi) if self.worse == "increasing" else (self.hi, self.lo)
        return self.rounded(mild), self.rounded(worse)

    def rounded(self, m: float) -> float:
        """``m`` as it is probed: a whole number, or to :data:`DIGITS` significant digits."""
        return float(round(m)) if self.integer else float(f"{m:.{DIGITS}g}")


@dataclass(frozen=True)
class Bracket:
    """Where one level stands: its bracket, its status, and what it estimates."""

    level: float
    status: Status
    #: the mildest magnitude probed whose rate is below the level (None: none fails)
    m_fail: float | None
    #: the magnitude probed just milder than ``m_fail`` (None: the mild end fails)
    m_pass: float | None
    #: the level crossing, interpolated linearly in severity between the bracket's rates
    estimate: float | None


def rate(c: tuple[int, int]) -> float:
    return c[0] / c[1]


def ordered(axis: Axis, counts: Counts) -> list[float]:
    """Probed magnitudes from the mild end to the worse end."""
    return sorted(counts, key=axis.severity)


def bracket(axis: Axis, counts: Counts, level: float) -> Bracket:
    """The bracket of ``level`` given the results so far (both range ends probed)."""
    ms = ordered(axis, counts)
    fail = next((i for i, m in enumerate(ms) if rate(counts[m]) < level), None)
    if fail is None:
        return Bracket(level, "above", None, ms[-1], None)
    if fail == 0:
        return Bracket(level, "below", ms[0], None, None)
    a, b = ms[fail - 1], ms[fail]
    ra, rb = rate(counts[a]), rate(counts[b])
    ua, ub = axis.severity(a), axis.severity(b)
    estimate = axis.magnitude(ua + (ra - level) / (ra - rb) * (ub - ua))
    if _narrow(axis, a, b):
        status: Status = "found"
    elif len(counts) >= axis.max_probes:
        status = "max_probes"
    else:
        status = "open"
    return Bracket(level, status, b, a, estimate)


def _narrow(axis: Axis, a: float, b: float) -> bool:
    if axis.integer and abs(b - a) <= 1:
        return True
    return abs(axis.severity(b) - axis.severity(a)) <= axis.tolerance or _midpoint(axis, a, b) in (
        a,
        b,
    )


def _midpoint(axis: Axis, a: float, b: float) -> float:
    """The bisection point of a bracket, as probed (rounded)."""
    return axis.rounded(axis.magnitude((axis.severity(a) + axis.severity(b)) / 2))


def next_probes(axis: Axis, counts: Counts, levels: list[float]) -> list[float]:
    """The magnitudes to probe next (none: every level is settled).

    First the two ends of the range; then the midpoint of every open level's bracket,
    each once, mildest first, within the probe budget.
    """
    ends = [m for m in axis.ends() if m not in counts]
    if ends:
        return ends[: axis.max_probes - len(counts)]
    todo: list[float] = []
    for level in levels:
        b = bracket(axis, counts, level)
        if b.status == "open" and b.m_pass is not None and b.m_fail is not None:
            mid = _midpoint(axis, b.m_pass, b.m_fail)
            if mid not in counts and mid not in todo:
                todo.append(mid)
    todo.sort(key=axis.severity)
    return todo[: max(0, axis.max_probes - len(counts))]


def brackets(axis: Axis, counts: Counts, levels: list[float]) -> list[Bracket]:
    """Every level's bracket (for the final table)."""
    return [bracket(axis, counts, level) for level in levels]
