"""The search itself: from the results so far to the next magnitudes (and seeds) to probe.

Pure logic on ``{magnitude: (successes, trials)}``, one search per (controller, class);
it imports nothing that runs a simulation (only :mod:`haic_mj.stats`, a leaf, for the
Wilson interval), so it is tested on synthetic success curves.

Positions along the range are *severities* u in [0, 1] (0 the mild end, 1 the worse end;
in log magnitude for a ``log`` class), so a ``worse: decreasing`` class (floor friction,
wheel gain) is searched exactly like an increasing one. For a level L, the *bracket* is
the first probe, from the mild end, whose point rate is below L (``fail``), and the probe
just milder than it (``pass``, whose rate is >= L by construction). A level is

* ``open`` while its bracket is wider than the tolerance: its midpoint is probed next;
* ``found`` once the bracket is narrower than ``tolerance`` (a fraction of the range), or
  for a whole-number class once no whole number lies inside it;
* ``above`` when even the worse end of the range passes (the frontier lies beyond it);
* ``below`` when the mild end already fails;
* ``max_probes`` when the probe budget ran out with the bracket still wide.

Success need not fall monotonically with the magnitude (a kidnap far enough away can land
the robot where it recovers). So the search first *scans* the range on a coarse grid
(:attr:`Axis.scan` points, the ends included; :data:`MIN_SCAN` or more where a scenario
asks for the scan, 2 for the ends only) and only then bisects. Because the bracket is
the *first* failure from the mild side, a lucky pass beyond a failure cannot move the
frontier outwards; a scan point that passes beyond the first failure marks the level
``non_monotone`` (and the class is non-monotone where any of its levels is).

Two checks guard a bracket once it is settled:

* *seeds* (:func:`top_up`): a bracket end whose Wilson interval still holds the level is
  run on more seeds (doubled, up to :data:`SEED_CAP`) before the bracket is bisected
  further, since 8/8 cannot tell 70 % from 95 %; the extra results may move the
  bracket, which the search then follows (:func:`next_round`);
* *time* (:func:`time_limited`): each bracket end re-run with :data:`LONGER` times the run
  length; where the verdict changes, the frontier measures the run length, not the
  controller, and is reported as time-limited.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

from haic_mj.stats import wilson

#: Significant digits a probed magnitude is rounded to (so it prints as it is).
DIGITS = 6
#: The fewest scan points that detect a non-monotone response (issue: at least 6).
MIN_SCAN = 6
#: The most seeds a bracket end is topped up to.
SEED_CAP = 32
#: The run length a bracket end is re-run with, as a multiple of the search's.
LONGER = 1.5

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
    #: points of the coarse scan before bisecting, both ends included (2: the ends only)
    scan: int = 2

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
    #: a scan point beyond the first failure passes again: the response is not monotone
    #: (bisection points are left out: near the frontier, a pass there may be noise)
    non_monotone: bool = False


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
    grid = scan_grid(axis)
    wavy = any(rate(counts[m]) >= level for m in ms[fail + 1 :] if m in grid)
    if fail == 0:
        return Bracket(level, "below", ms[0], None, None, wavy)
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
    return Bracket(level, status, b, a, estimate, wavy)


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


def scan_grid(axis: Axis) -> list[float]:
    """The coarse scan: ``axis.scan`` magnitudes evenly spaced in severity, mild end first
    (rounded as probed, so a whole-number class may have fewer)."""
    mild, worse = axis.ends()
    inner = [axis.rounded(axis.magnitude(i / (axis.scan - 1))) for i in range(1, axis.scan - 1)]
    return list(dict.fromkeys([mild, *inner, worse]))


def next_probes(axis: Axis, counts: Counts, levels: list[float]) -> list[float]:
    """The magnitudes to probe next (none: every level is settled).

    First the scan grid (with ``scan = 2``, the two ends of the range); then the midpoint
    of every open level's bracket, each once, mildest first, within the probe budget.
    """
    grid = [m for m in scan_grid(axis) if m not in counts]
    if grid:
        return grid[: axis.max_probes - len(counts)]
    todo: list[float] = []
    for level in levels:
        b = bracket(axis, counts, level)
        if b.status == "open" and b.m_pass is not None and b.m_fail is not None:
            mid = _midpoint(axis, b.m_pass, b.m_fail)
            if mid not in counts and mid not in todo:
                todo.append(mid)
    todo.sort(key=axis.severity)
    return todo[: max(0, axis.max_probes - len(counts))]


def top_up(
    axis: Axis, counts: Counts, levels: list[float], cap: int = SEED_CAP
) -> dict[float, int]:
    """Extra seeds for the bracket ends whose Wilson interval still holds their level.

    Each such end gets as many seeds again as it has (8, 16, 32 ...), up to ``cap`` in
    all. The answer maps a magnitude to the seeds to add (runs n .. n + extra - 1 of its
    probe), mildest first. Empty: every end's interval excludes its level, or the end is
    at the cap.
    """
    extra: dict[float, int] = {}
    for level in levels:
        for m in _ends(bracket(axis, counts, level)):
            n = counts[m][1]
            if seeds_verdict(counts[m], level, cap) == "undecided":
                extra[m] = min(n, cap - n)
    return {m: extra[m] for m in sorted(extra, key=axis.severity)}


def _ends(b: Bracket) -> list[float]:
    return [m for m in (b.m_pass, b.m_fail) if m is not None]


def next_round(
    axis: Axis, counts: Counts, levels: list[float], seeds: int, cap: int = SEED_CAP
) -> dict[float, int]:
    """The next round as ``{magnitude: seeds to add}`` (empty: the search is finished).

    First the scan grid, ``seeds`` each. Then, per level, its bracket ends' top-up
    (:func:`top_up`) where their seeds cannot yet tell the level apart, and otherwise its
    bisection (:func:`next_probes`, ``seeds`` each): a bracket is narrowed only from ends
    that are decided, or at the cap, since bisecting towards an undecided end bisects
    noise. A top-up may move a bracket, which the bisection then follows. Every
    magnitude's seeds are bounded by ``cap`` and the magnitudes by the probe budget, so
    the search ends.
    """
    if not all(m in counts for m in scan_grid(axis)):  # the scan (within the budget)
        return dict.fromkeys(next_probes(axis, counts, levels), seeds)
    extra = top_up(axis, counts, levels, cap)
    decided = [lv for lv in levels if not set(_ends(bracket(axis, counts, lv))) & set(extra)]
    todo = {**dict.fromkeys(next_probes(axis, counts, decided), seeds), **extra}
    return {m: todo[m] for m in sorted(todo, key=axis.severity)}


def passes(c: tuple[int, int], level: float) -> bool:
    """A probe's verdict at ``level``: its point rate is at or above it."""
    return rate(c) >= level


def time_limited(b: Bracket, counts: Counts, longer: Counts) -> list[float]:
    """The bracket ends whose verdict changes when run :data:`LONGER` times as long.

    ``longer`` holds the results of the same seeds with the longer run; an end missing
    there is not judged. Non-empty: the level is time-limited (the frontier measures the
    run length, not the controller's robustness).
    """
    return [m for m in _ends(b) if m in longer
            and passes(counts[m], b.level) != passes(longer[m], b.level)]  # fmt: skip


def brackets(axis: Axis, counts: Counts, levels: list[float]) -> list[Bracket]:
    """Every level's bracket (for the final table)."""
    return [bracket(axis, counts, level) for level in levels]


def bracket_ends(axis: Axis, counts: Counts, levels: list[float]) -> list[float]:
    """Every magnitude that ends some level's bracket, mildest first (each once): what the
    time-limit check runs again."""
    ends = {m for b in brackets(axis, counts, levels) for m in _ends(b)}
    return sorted(ends, key=axis.severity)


def seeds_verdict(c: tuple[int, int], level: float, cap: int) -> str:
    """Why a bracket end's seeds stopped: ``excluded`` (its Wilson 95 % interval excludes
    the level), ``cap`` (it holds the level at the seed cap) or ``undecided`` (neither:
    the probe budget ended the search first)."""
    lo, hi = wilson(*c) or (0.0, 1.0)
    if not lo <= level <= hi:
        return "excluded"
    return "cap" if c[1] >= cap else "undecided"
