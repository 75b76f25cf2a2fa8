"""The ``frontier:`` section: disturbance classes with one scalar magnitude, searched.

A class is a disturbance *template* in which the string ``$m`` stands for the magnitude
(``{type: friction, scale: $m}``; inside an expression too: ``noise: "$m**2"`` makes the
magnitude a standard deviation, ``impulse: [0, $m]`` a vector along a direction), the
``range`` the search may probe, and which way is ``worse``. :func:`substitute` makes the
disturbance of one magnitude; :func:`check_templates` validates each template at both
ends of its range (and of each distribution it draws from) against the disturbance's own
model and the plant's capabilities, so a bad template is refused when the file is loaded,
not in the middle of a search.

A class whose disturbance fires at a time (its template writes ``at``: a kidnap, a push)
may run only ``settle`` seconds past the latest time it can fire (:func:`run_length`);
the others act for the whole run and keep the scenario's ``stop.timeout``.

Imports from the package: the registry, :mod:`haic_mj.params`, the limits and errors, the
task draws' :func:`~haic_mj.scenario.tasks.at_ends`, and the search's ``LONGER``.
"""

from __future__ import annotations

from typing import Any, Literal

from pydantic import Field, ValidationError, field_validator, model_validator

from haic_mj import registry
from haic_mj.frontier.search import LONGER
from haic_mj.params import Num
from haic_mj.params import StrictModel as _Strict
from haic_mj.registry import typed_params
from haic_mj.scenario.errors import LocatedError, describe, got
from haic_mj.scenario.limits import (
    MAX_FRONTIER_CLASSES,
    MAX_FRONTIER_LEVELS,
    MAX_FRONTIER_PROBES,
    MAX_FRONTIER_SEEDS,
    MAX_FRONTIER_SETTLE,
)
from haic_mj.scenario.tasks import at_ends

#: The longest run a class may ask for, the longer check's included (``stop.timeout``'s bound).
MAX_RUN_S = 1e5

#: The placeholder a template writes for the magnitude.
PLACEHOLDER = "$m"


class FrontierClass(_Strict):
    """One disturbance class: a template with ``$m``, the range probed, the bad direction."""

    disturbance: dict[str, Any] = Field(description="a disturbance with $m for the magnitude")
    range: tuple[Num, Num] = Field(description="[lo, hi]: the magnitudes the search may probe")
    worse: Literal["increasing", "decreasing"] = "increasing"
    integer: bool = Field(False, description="whole magnitudes only (latency in periods)")
    log: bool = Field(False, description="bisect in log(magnitude) (a range over decades)")
    settle: Num | None = Field(
        None, gt=0, le=MAX_FRONTIER_SETTLE,
        description="seconds the run goes on after the disturbance's latest firing time "
        "(default: the section's settle); needs a disturbance that writes `at`",
    )  # fmt: skip

    @field_validator("disturbance")
    @classmethod
    def _has_placeholder(cls, v: dict[str, Any]) -> dict[str, Any]:
        if "type" not in v:
            raise ValueError("needs a 'type' (a disturbance name)")
        if not isinstance(v["type"], str):
            raise ValueError(f"type: must be a disturbance name, got {got(v['type'])}")
        if not _mentions(v):
            raise ValueError(f"must contain the magnitude placeholder {PLACEHOLDER!r} somewhere")
        return v

    @model_validator(mode="after")
    def _range(self) -> FrontierClass:
        lo, hi = self.range
        if not lo < hi:
            raise ValueError(f"range: lo must be < hi, got [{lo:g}, {hi:g}]")
        if self.log and lo <= 0:
            raise ValueError(f"range: log: true needs lo > 0, got {lo:g}")
        if self.integer and (lo != int(lo) or hi != int(hi) or hi - lo < 1):
            raise ValueError(f"range: integer: true needs whole ends, got [{lo:g}, {hi:g}]")
        if self.settle is not None and "at" not in self.disturbance:
            raise ValueError(
                "settle: needs a disturbance that fires at a time (give it `at`); one that "
                "acts for the whole run keeps stop.timeout"
            )
        return self


class Frontier(_Strict):
    """The search: per class and controller, where success falls below each level."""

    classes: dict[str, FrontierClass] = Field(min_length=1, max_length=MAX_FRONTIER_CLASSES)
    seeds_per_probe: int = Field(8, ge=1, le=MAX_FRONTIER_SEEDS)
    levels: list[float] = Field(
        default_factory=lambda: [0.95, 0.5], min_length=1, max_length=MAX_FRONTIER_LEVELS
    )
    max_probes: int = Field(8, ge=2, le=MAX_FRONTIER_PROBES)
    scan: int = Field(
        2, ge=2, le=MAX_FRONTIER_PROBES,
        description="points of a coarse scan of each range before bisecting, ends included "
        "(2: the ends only; 6 or more see a response that is not monotone)",
    )  # fmt: skip
    tolerance: Num = Field(
        0.05, gt=0, lt=1, description="stop when a bracket is narrower than this part of the range"
    )
    max_seeds: int = Field(
        32, ge=1, le=MAX_FRONTIER_SEEDS,
        description="most seeds a bracket end is topped up to while its Wilson 95 % interval "
        "still holds the level",
    )  # fmt: skip
    settle: Num | None = Field(
        None, gt=0, le=MAX_FRONTIER_SETTLE,
        description="seconds each run goes on after its class's disturbance last can fire "
        "(classes whose disturbance writes `at`; None: the scenario's stop.timeout)",
    )  # fmt: skip

    @field_validator("levels")
    @classmethod
    def _levels(cls, v: list[float]) -> list[float]:
        if any(not 0 < x < 1 for x in v) or len(set(v)) != len(v):
            raise ValueError(f"levels must be distinct success rates in (0, 1), got {v}")
        return sorted(v, reverse=True)

    @model_validator(mode="after")
    def _scan_fits(self) -> Frontier:
        if self.scan > self.max_probes:
            raise ValueError(f"scan ({self.scan}) must not exceed max_probes ({self.max_probes})")
        if self.max_seeds < self.seeds_per_probe:
            raise ValueError(f"max_seeds ({self.max_seeds}) must not be below seeds_per_probe "
                             f"({self.seeds_per_probe})")  # fmt: skip
        return self

    def settle_of(self, name: str) -> float | None:
        """The settling time of class ``name``: its own, else the section's for a class
        whose disturbance fires at a time; None: the run keeps ``stop.timeout``."""
        c = self.classes[name]
        if c.settle is not None:
            return float(c.settle)
        return float(self.settle) if self.settle is not None and "at" in c.disturbance else None

    @field_validator("classes")
    @classmethod
    def _names(cls, v: dict[str, FrontierClass]) -> dict[str, FrontierClass]:
        bad = next((n for n in v if not n.replace("_", "").isalnum()), None)
        if bad is not None:
            raise ValueError(f"class name {bad!r}: letters, digits and _ only (it names files)")
        return v


def _mentions(node: Any) -> bool:
    if isinstance(node, str):
        return PLACEHOLDER in node
    if isinstance(node, dict):
        return any(_mentions(v) for v in node.values())
    if isinstance(node, list | tuple):
        return any(_mentions(v) for v in node)
    return False


def substitute(node: Any, m: float | int) -> Any:
    """``node`` with the magnitude ``m`` in place of ``$m``.

    A string that is just ``$m`` becomes the number itself; a longer string becomes the
    expression with ``m`` written in (``"$m**2"`` → ``"0.003**2"``), which the
    disturbance's number fields evaluate.
    """
    if isinstance(node, str):
        if node.strip() == PLACEHOLDER:
            return m
        return node.replace(PLACEHOLDER, f"({m!r})") if PLACEHOLDER in node else node
    if isinstance(node, dict):
        return {k: substitute(v, m) for k, v in node.items()}
    if isinstance(node, list | tuple):
        return [substitute(v, m) for v in node]
    return node


def _entries(fc: FrontierClass) -> list[tuple[float | int, dict]]:
    """The class's disturbance at both ends of its range, each with every distribution it
    draws from at its low end and at its high end: ``(magnitude, entry)``."""
    out = []
    for m in fc.range:
        value = int(m) if fc.integer else float(m)
        out += [(value, e) for e in at_ends(substitute(fc.disturbance, value))]
    return out


def latest_at(fc: FrontierClass) -> float:
    """The latest time the class's disturbance can fire, over its range and its draws."""
    model = typed_params("disturbances", fc.disturbance["type"])
    return max(float(model.model_validate(e).model_dump()["at"]) for _, e in _entries(fc))


def run_length(frontier: Frontier, name: str, timeout: float) -> tuple[float, float]:
    """How long class ``name``'s runs last, and how long the time-limit check's do.

    A class with a settling time: its disturbance's latest firing time plus the settling
    time, and plus :data:`LONGER` times it; any other: ``timeout`` and :data:`LONGER` times
    it. Rounded to 6 significant digits (they name the round's variants).
    """
    settle = frontier.settle_of(name)
    if settle is None:
        run, longer = float(timeout), LONGER * float(timeout)
    else:
        at = latest_at(frontier.classes[name])
        run, longer = at + settle, at + LONGER * settle
    return float(f"{run:.6g}"), float(f"{longer:.6g}")


def check_templates(frontier: Frontier | None, plant_type: str) -> None:
    """Each template, at both ends of its range and of its draws, is a valid disturbance
    the plant supports; a settling time keeps the longest run within ``stop.timeout``'s
    bound.

    Raises:
        LocatedError: at the class's ``disturbance`` (or its ``type``, or the ``settle``
            that makes its runs too long), naming the problem.
    """
    if frontier is None:
        return
    has = registry.get("plants", plant_type).capabilities
    for name, fc in frontier.classes.items():
        loc = ("frontier", "classes", name, "disturbance")
        kind = fc.disturbance["type"]
        try:
            model = typed_params("disturbances", kind)
        except registry.ComponentError as err:
            raise LocatedError((*loc, "type"), str(err)) from None
        for m in fc.range:
            value = int(m) if fc.integer else float(m)
            try:
                for entry in at_ends(substitute(fc.disturbance, value)):
                    model.model_validate(entry)
            except ValidationError as err:  # a bad parameter, or a malformed distribution
                e = err.errors()[0]
                key = ".".join(str(p) for p in e["loc"])
                key += ": " if key else ""  # a malformed distribution's error has no key
                raise LocatedError(loc, f"at $m = {value!r}: {key}{describe(e)}") from None
        missing = sorted(registry.get("disturbances", kind).requires - has)
        if missing:
            raise LocatedError(
                (*loc, "type"),
                f"{kind!r} needs the plant capability {', '.join(map(repr, missing))}, which "
                f"plant {plant_type!r} lacks",
            )
        _check_settle(frontier, name)


def _check_settle(frontier: Frontier, name: str) -> None:
    settle = frontier.settle_of(name)
    if settle is None:
        return
    at = latest_at(frontier.classes[name])
    if at + LONGER * settle > MAX_RUN_S:
        where = ("frontier", "classes", name, "settle")
        raise LocatedError(
            where if frontier.classes[name].settle is not None else ("frontier", "settle"),
            f"class {name!r}: its disturbance fires up to {at:g} s, so the time-limit check's "
            f"runs ({at:g} + {LONGER:g} x {settle:g} s) exceed {MAX_RUN_S:g} s",
        )
