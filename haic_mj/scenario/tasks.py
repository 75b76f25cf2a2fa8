"""Task distributions: what a seed draws, so that seeds are replicates.

A robustness verdict over 20 seeds is evidence only when the 20 runs are different tasks:
if a seed moved nothing but 0.5 mm of sensor noise, 20 seeds would be 20 copies of one
trajectory, and their interval would be a statement about the noise. So a scenario may
declare where a run starts and how its disturbances act as distributions, and each run
draws its own task from them.

Syntax (every number may be an expression, and is bounded like any other):

* ``{uniform: [low, high]}`` — uniform on [low, high];
* ``{normal: [mean, std]}`` — normal, truncated at mean ± 4 std (clipped), so that its
  support is bounded and can be validated before anything runs.

Starts: ``starts: {type: random, around_goal: {distance: D, bearing: D, heading: D}}``
puts a run's start at ``distance`` from the (first) goal, in the direction ``bearing``
of the goal's frame, turned ``heading`` from the goal's heading; ``starts: {type:
random, box: {x: D, y: D, theta: D}}`` draws a global pose. Each field is a number or a
distribution.

Disturbance parameters: any number inside a disturbance entry (``at``, a push's
impulse, a patch's centre, a kidnap's offset, ...) may be a distribution. The entry is
validated twice before the run, with every distribution at the low end of its support
and at the high end: a component's ranges are intervals, so every draw between is valid.

Determinism and pairing: a run's draws come from its own generator, derived from the
scenario seed, the run index and what is drawn (the start, or disturbance entry j) only
(:func:`task_rng`). So a run draws the same task in every variant — controllers are
compared on the same tasks (common random numbers) — whatever the batch, worker or
executor it lands in, and adding a disturbance entry changes no start.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import dataclass
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import Field, PlainValidator, TypeAdapter, ValidationError, model_validator

from haic_mj.params import Num, StrictModel
from haic_mj.scenario.errors import LocatedError

#: The generator stream of task draws (runner/rng.py: 0 sensor noise, 1 world, 2 faults).
TASK_STREAM = 3
#: Where a normal distribution is truncated, in standard deviations.
NORMAL_TRUNCATION = 4.0
#: The keys that make a mapping a distribution.
KINDS = ("uniform", "normal")

#: Which part of a run's task a generator draws: the start, or disturbance entry j.
START_PART = 0


def task_rng(seed: int, run: int, part: int) -> np.random.Generator:
    """The generator of ``part`` of run ``run``'s task (:data:`START_PART`, or 1 + entry).

    Independent of variant, batch and worker: a function of (seed, run, part) alone.
    """
    key = (run, TASK_STREAM, part)
    return np.random.default_rng(np.random.SeedSequence(seed, spawn_key=key))


class Uniform(StrictModel):
    """Uniform on ``[low, high]``."""

    uniform: tuple[Num, Num]

    @model_validator(mode="after")
    def _ordered(self) -> Uniform:
        low, high = self.uniform
        if high < low:
            raise ValueError(f"uniform: [low, high] needs low <= high, got [{low:g}, {high:g}]")
        return self

    def support(self) -> tuple[float, float]:
        return self.uniform

    def draw(self, rng: np.random.Generator) -> float:
        low, high = self.uniform
        return float(low + (high - low) * rng.random())


class Normal(StrictModel):
    """Normal with ``[mean, std]``, clipped to mean ± :data:`NORMAL_TRUNCATION` std."""

    normal: tuple[Num, Num]

    @model_validator(mode="after")
    def _std(self) -> Normal:
        if self.normal[1] < 0:
            raise ValueError(f"normal: [mean, std] needs std >= 0, got {self.normal[1]:g}")
        return self

    def support(self) -> tuple[float, float]:
        mean, std = self.normal
        return mean - NORMAL_TRUNCATION * std, mean + NORMAL_TRUNCATION * std

    def draw(self, rng: np.random.Generator) -> float:
        mean, std = self.normal
        low, high = self.support()
        return float(np.clip(mean + std * rng.standard_normal(), low, high))


Distribution = Uniform | Normal
_NUMBER: TypeAdapter[float] = TypeAdapter(Num)


def _random(value: Any) -> float | Distribution:
    """A number, or a distribution spelt as one; one error line for either form."""
    try:
        if not isinstance(value, dict):
            return _NUMBER.validate_python(value)
        dist = as_distribution(value)
    except ValidationError as err:
        raise ValueError(err.errors()[0]["msg"].removeprefix("Value error, ")) from None
    if dist is None:
        raise ValueError(
            f"a distribution is {{uniform: [low, high]}} or {{normal: [mean, std]}}, got {value!r}"
        )
    return dist


#: A number, or a distribution a run draws it from.
Random = Annotated[Any, PlainValidator(_random)]


def _value(x: float | Distribution, rng: np.random.Generator) -> float:
    return float(x) if isinstance(x, int | float) else x.draw(rng)


class AroundGoal(StrictModel):
    """A start relative to the goal: polar position and heading, in the goal's frame."""

    distance: Random = Field(description="from the goal, m (>= 0)")
    bearing: Random = Field(0.0, description="direction from the goal, rad, goal frame")
    heading: Random = Field(0.0, description="start heading minus goal heading, rad")

    @model_validator(mode="after")
    def _nonnegative(self) -> AroundGoal:
        d = self.distance
        low = d if isinstance(d, int | float) else d.support()[0]
        if low < 0:
            raise ValueError(f"distance: must be >= 0 everywhere, got a low end of {low:g}")
        return self

    def draw(self, rng: np.random.Generator, goal: np.ndarray) -> np.ndarray:
        d, b, h = (_value(x, rng) for x in (self.distance, self.bearing, self.heading))
        gx, gy, gth = (float(g) for g in goal)
        c, s = np.cos(gth + b), np.sin(gth + b)
        return np.array([gx + d * c, gy + d * s, gth + h])


class Box(StrictModel):
    """A global start pose, each coordinate a number or a distribution."""

    x: Random
    y: Random
    theta: Random = 0.0

    def draw(self, rng: np.random.Generator, goal: np.ndarray) -> np.ndarray:
        return np.array([_value(v, rng) for v in (self.x, self.y, self.theta)])


class RandomStarts(StrictModel):
    """Each run draws its start: around the first goal, or in a global box."""

    type: Literal["random"]
    around_goal: AroundGoal | None = None
    box: Box | None = None

    @model_validator(mode="after")
    def _one(self) -> RandomStarts:
        if (self.around_goal is None) == (self.box is None):
            raise ValueError("a random start needs exactly one of 'around_goal' or 'box'")
        return self

    def count(self) -> int:
        """One start, which each run (seed) draws anew."""
        return 1

    def draw(self, seed: int, runs: range | np.ndarray, goal: np.ndarray) -> np.ndarray:
        """The ``(len(runs), 3)`` start poses of ``runs``, each from its own generator."""
        how = self.around_goal if self.around_goal is not None else self.box
        assert how is not None
        poses = [how.draw(task_rng(seed, int(r), START_PART), goal) for r in runs]
        return np.array(poses, dtype=float).reshape(-1, 3)


# ------------------------------------------------------------- distributions in raw entries


def as_distribution(value: Any) -> Distribution | None:
    """The distribution ``value`` spells (a one-key mapping ``uniform``/``normal``), or None.

    Raises:
        pydantic.ValidationError: a distribution key with a malformed value.
    """
    if not (isinstance(value, dict) and len(value) == 1 and next(iter(value)) in KINDS):
        return None
    return (Uniform if "uniform" in value else Normal).model_validate(value)


def has_distributions(raw: Any) -> bool:
    """Whether any number inside ``raw`` (a YAML mapping or list) is a distribution."""
    return _map(raw, lambda d: d) is not raw


def at_ends(raw: Any) -> tuple[Any, Any]:
    """``raw`` with every distribution at the low end of its support, and at the high end."""
    return _map(raw, lambda d: d.support()[0]), _map(raw, lambda d: d.support()[1])


def drawn(raw: Any, rng: np.random.Generator) -> Any:
    """``raw`` with every distribution replaced by a draw, in the entry's own order."""
    return _map(raw, lambda d: d.draw(rng))


def _map(raw: Any, fn: Callable[[Distribution], Any]) -> Any:
    """``raw`` with ``fn(d)`` for each distribution ``d``, depth first, in key order.

    Returns ``raw`` itself (the same object) when it holds no distribution.
    """
    dist = as_distribution(raw)
    if dist is not None:
        return fn(dist)
    if isinstance(raw, dict):
        out = {k: _map(v, fn) for k, v in raw.items()}
        return raw if all(out[k] is raw[k] for k in raw) else out
    if isinstance(raw, list | tuple):
        items = [_map(v, fn) for v in raw]
        return raw if all(a is b for a, b in zip(items, raw, strict=True)) else type(raw)(items)
    return raw


# ------------------------------------------------------------- disturbance entries drawn per run

#: Where disturbance entry j of a variant draws from: part ``FIRST_ENTRY_PART + j``.
FIRST_ENTRY_PART = 1


def disturbance_entries(raw: dict) -> Iterator[tuple[tuple, Any]]:
    """Every disturbance entry of a raw scenario with its location: ``("disturbances", j)``
    and ``("suite", class, level, j)``; malformed sections are left to the schema."""
    entries = raw.get("disturbances")
    if isinstance(entries, list):
        yield from ((("disturbances", j), e) for j, e in enumerate(entries))
    suite = raw.get("suite")
    for cls, levels in suite.items() if isinstance(suite, dict) else ():
        for level, entries in levels.items() if isinstance(levels, dict) else ():
            if isinstance(entries, list):
                yield from ((("suite", cls, level, j), e) for j, e in enumerate(entries))


def entry_list(tree: dict, loc: tuple) -> list:
    """The list in a scenario mapping (raw or dumped) that holds the entry at ``loc``."""
    return tree["disturbances"] if loc[0] == "disturbances" else tree["suite"][loc[1]][loc[2]]


def drawn_entries(raw: dict) -> dict[tuple, dict]:
    """The disturbance entries of ``raw`` that hold a distribution, by location.

    Raises:
        LocatedError: at an entry with a malformed distribution (``{uniform: [2, 1]}``).
    """
    out = {}
    for loc, entry in disturbance_entries(raw):
        try:
            if isinstance(entry, dict) and has_distributions(entry):
                out[loc] = entry
        except ValidationError as err:
            raise LocatedError(loc, err.errors()[0]["msg"].removeprefix("Value error, ")) from None
    return out


def at_one_end(raw: dict, entries: dict[tuple, dict], end: int) -> dict:
    """``raw`` with the distributions of ``entries`` at the low (0) or high (1) end."""
    out = dict(raw)
    given = raw.get("disturbances")
    out["disturbances"] = list(given) if isinstance(given, list) else given
    # Copied only where shaped as the schema wants (a class of levels, a level a list);
    # anything else stays as written, for the schema to refuse at its own key.
    suite = raw.get("suite")
    out["suite"] = suite if not isinstance(suite, dict) else {
        c: levels if not isinstance(levels, dict) else {
            lv: list(ds) if isinstance(ds, list) else ds for lv, ds in levels.items()}
        for c, levels in suite.items()}  # fmt: skip
    for loc, entry in entries.items():
        entry_list(out, loc)[loc[-1]] = at_ends(entry)[end]
    if "disturbances" not in raw:
        del out["disturbances"]
    if "suite" not in raw:
        del out["suite"]
    return out


@dataclass(frozen=True)
class DrawnEntry:
    """A disturbance entry that holds distributions: validated at both ends of each before
    anything runs, and drawn anew for every run of every batch (:meth:`for_runs`).

    Attributes:
        raw: the entry as written, distributions included.
        low: the entry validated with every distribution at its low end: its ``type`` and
            the parameter model a draw is validated with.
    """

    raw: dict
    low: Any

    @property
    def type(self) -> str:
        return self.low.type

    def for_runs(self, seed: int, runs: np.ndarray, part: int) -> list[Any]:
        """The entry's parameters drawn for each run: from (seed, run, part) alone."""
        model = type(self.low)
        return [model.model_validate(drawn(self.raw, task_rng(seed, int(r), part))) for r in runs]
