"""A validated scenario and its variants: the grid points a scenario runs.

:func:`resolve_variants` expands each controller's grid × the scenario-wide grid × its
space-filling ``design`` (:func:`design_points`) × the disturbance suite into named
:class:`Variant` objects, building each controller's
parameters (so a bad one is reported at its key) and checking that the plant has every
capability a disturbance needs; :func:`check_names` refuses a name that could not be
part of a file name. :class:`Scenario` is what the runner, the recorder and
the viewers are given.

Imports from the package: the registry, :mod:`haic_mj.controllers.base` (the controller
parameter builder), :mod:`haic_mj.params` (its error, which names the key),
:mod:`haic_mj.scenario.schema` and :mod:`haic_mj.scenario.errors`.
The loader is imported only when a scenario is unpickled (it imports this module).
"""

from __future__ import annotations

import fnmatch
import functools
import itertools
import math
import typing
from pathlib import Path
from typing import Any

import numpy as np
from pydantic import BaseModel, ConfigDict, ValidationError
from scipy.stats import qmc

from haic_mj import registry
from haic_mj.params import ParamError
from haic_mj.registry import controller_params
from haic_mj.scenario.errors import LocatedError, describe, got
from haic_mj.scenario.frontier import check_templates
from haic_mj.scenario.limits import (
    MAX_NAME_BYTES,
    MAX_ROUND_SUFFIX_BYTES,
    NAME_RULE,
    bad_char,
    name_problem,
)
from haic_mj.scenario.schema import (
    DESIGN_DIGITS,
    GRID_SECTIONS,
    ArcStarts,
    ControllerEntry,
    ScenarioModel,
    Sensor,
    Stop,
)
from haic_mj.scenario.tasks import DrawnEntry, RandomStarts, disturbance_entries, entry_list

#: A grid point: ``((key, value), ...)`` in the grid's key order.
Point = tuple[tuple[str, Any], ...]


class Variant(BaseModel):
    """One point of the grid: a controller with its parameters, and the sections it changes."""

    model_config = ConfigDict(frozen=True, arbitrary_types_allowed=True)

    name: str
    controller: str
    controller_name: str  # label and controller grid point, without scenario-wide parts
    params: Any  # the controller's params model
    runs_every: int = 1
    disturbances: tuple = ()
    disturbance: str = ""
    level: str = ""
    plant: Any  # the plant's typed params model (``.type`` names the plant)
    sensor: Sensor
    stop: Stop
    #: The scenario-wide grid and design values: ``((key, value), ...)``, keys as written.
    point: Point = ()


class Scenario(BaseModel):
    """A validated scenario with its variants resolved."""

    model_config = ConfigDict(frozen=True, arbitrary_types_allowed=True)

    path: Path | None
    model: ScenarioModel
    variants: tuple[Variant, ...]
    #: The mapping that was validated: ``extends`` merged, ``--set`` applied. Written to
    #: a results directory as a self-contained scenario.yaml, so ``--resume`` rebuilds it.
    raw: dict = {}
    #: Disturbance entries that hold distributions, as written, by location
    #: (``("disturbances", j)``, ``("suite", class, level, j)``): drawn per run.
    drawn: dict = {}

    @property
    def name(self) -> str:
        return self.model.name or (self.path.stem if self.path else "scenario")

    @functools.cached_property
    def _starts(self) -> np.ndarray:
        s, repeats = self.model.starts, self.model.repeats
        if isinstance(s, RandomStarts):  # each run (seed) draws its own task
            return s.draw(self.model.seed, range(repeats), self.goal_sequence()[0])
        poses = s.poses() if isinstance(s, ArcStarts) else s.poses_array()
        return np.repeat(poses, repeats, axis=0)

    def start_poses(self) -> np.ndarray:
        """Global start pose of every run ``(R, 3)``: each start repeated ``repeats`` times,
        or with random starts each run's own draw around the first goal (scenario/tasks.py),
        which depends on the seed and the run alone: every variant starts run r alike."""
        return self._starts.copy()

    def variant_runs(self, variant: Variant) -> range:
        """The run indices a variant simulates (every ``runs_every``-th start × repeat)."""
        return range(0, len(self.start_poses()), variant.runs_every)

    def run_count(self) -> int:
        """How many runs the whole scenario simulates, over all variants."""
        return sum(len(self.variant_runs(v)) for v in self.variants)

    def goal_sequence(self) -> np.ndarray:
        """Global goal poses in the order they are driven ``(G, 3)``, laps unrolled."""
        return np.tile(np.asarray(self.model.goals, dtype=float), (self.model.laps, 1))

    def resolved(self) -> dict[str, Any]:
        """The scenario as resolved (defaults filled in), for summary.json; an entry drawn
        per run as written, with its distributions."""
        out = self.model.model_dump(mode="json")
        for loc, entry in self.drawn.items():
            entry_list(out, loc)[loc[-1]] = entry
        for key in ("design", "cells"):  # summary.json as before these keys existed
            if out[key] is None:
                del out[key]
        for key in self.model.design.keys if self.model.design else ():
            *where, field = _key_path(key)  # a design key is the design's, not its section's
            node = out
            for part in where:
                node = node[part]
            node.pop(field, None)
        return _type_first(out)


def _type_first(node: Any) -> Any:
    """Put each component's ``type`` key first, where a reader looks for it."""
    if isinstance(node, list):
        return [_type_first(v) for v in node]
    if not isinstance(node, dict):
        return node
    out = {"type": node["type"]} if "type" in node else {}
    out.update({k: _type_first(v) for k, v in node.items() if k != "type"})
    return out


# ---------------------------------------------------------------------------- resolving


def resolve_variants(model: ScenarioModel, drawn: dict | None = None) -> list[Variant]:
    """Expand controller grids × the scenario grid × the suite into named variants.

    A variant is named by its grid point: ``haic eps=0.001 sigma_n=0.001``. Controller
    parameters are checked here by building the controller's params model, so
    an unknown name or an out-of-range value is reported at its key in the file.

    Raises:
        LocatedError: a bad controller parameter or grid value, or two variants that
            would have the same name.
    """
    _check_grid_overrides(model)
    entries = _entries(model, drawn or {})
    _check_design(model, entries[None])
    scenario_points = [g + d for g in _points(model.grid) for d in design_points(model)]
    suite = [(c, lv, entries[c, lv]) for c, lv in _cells(model)]
    variants: list[Variant] = []
    for ci, entry in enumerate(model.controllers):
        for point in _points(entry.grid):
            params = _controller_params(ci, entry, point, model.dt)
            ctrl_name = _name(entry.label or entry.type, point)
            _check_grid_name(ctrl_name, ("controllers", ci, "grid"))
            for sc_point in scenario_points:
                sections = _sections(model, sc_point)
                base = _design_disturbances(model, entries[None], sc_point)
                name = _name(ctrl_name, tuple((k.rsplit(".", 1)[-1], v) for k, v in sc_point))
                _check_grid_name(name, ("grid",))
                for cls, level, extra in suite or [("", "", ())]:
                    variants.append(
                        Variant(
                            name=f"{name} {cls}:{level}" if cls else name,
                            controller=entry.type,
                            controller_name=ctrl_name,
                            params=params,
                            runs_every=entry.runs_every,
                            disturbances=base + extra,
                            disturbance=cls,
                            level=level,
                            point=sc_point,
                            **sections,
                        )
                    )
    if model.design is not None:  # a design point's variants side by side: a run cut short
        order = {p: i for i, p in enumerate(scenario_points)}  # leaves whole points
        variants.sort(key=lambda v: order[v.point])
    _check_unique(variants)
    _check_primary(model, variants)
    return _only(model, variants)


def _entries(model: ScenarioModel, drawn: dict) -> dict:
    """Each place's disturbance entries (``None``: every variant's; ``(class, level)``: a
    suite cell's), a :class:`DrawnEntry` where the entry holds distributions.

    Raises:
        LocatedError: a distribution in a sensor fault (its faults are drawn from the run's
            own fault stream, period by period; a drawn parameter is for world disturbances).
    """

    def place(loc: tuple, d: Any) -> Any:
        if loc not in drawn:
            return d
        if registry.get("disturbances", d.type).stage != "world":
            raise LocatedError(
                loc,
                f"{d.type!r}: a distribution ({{uniform: ...}}, "
                "{normal: ...}) is for the parameters of a world disturbance",
            )
        return DrawnEntry(drawn[loc], d)

    out: dict = {None: tuple(place(("disturbances", j), d)
                             for j, d in enumerate(model.disturbances))}  # fmt: skip
    for c, levels in model.suite.items():
        for lv, ds in levels.items():
            out[c, lv] = tuple(place(("suite", c, lv, j), d) for j, d in enumerate(ds))
    return out


def _check_primary(model: ScenarioModel, variants: list[Variant]) -> None:
    """``report.primary`` names two different controllers of this scenario."""
    if model.report.primary is None:
        return
    labels = sorted({v.controller_name for v in variants})
    for j, name in enumerate(model.report.primary):
        if name not in labels:
            raise LocatedError(
                ("report", "primary", j),
                f"{name!r} is not a controller of this scenario (its labels: {', '.join(labels)}; "
                "without a primary comparison: report.primary=null)",
            )
    if model.report.primary[0] == model.report.primary[1]:
        raise LocatedError(("report", "primary"), "needs two different controllers")


def _cells(model: ScenarioModel) -> list[tuple[str, str]]:
    """The suite's ``(class, level)`` cells in its order, those ``cells:`` matches if given
    (so a scenario that extends a suite runs part of it); a pattern that matches no cell
    is an error, as a misspelt one would silently run nothing of what it meant."""
    every = [(c, lv) for c, levels in model.suite.items() for lv in levels]
    if model.cells is None:
        return every
    if not every:
        raise LocatedError(("cells",), "picks suite cells, and this scenario has no suite")
    names = [f"{c}:{lv}" for c, lv in every]
    for j, pattern in enumerate(model.cells):
        if not any(_matches(name, pattern) for name in names):
            raise LocatedError(("cells", j), f"{pattern!r} matches no suite cell (they are "
                                             f"{_listed(names)})")  # fmt: skip
    return [cell for cell, name in zip(every, names, strict=True)
            if any(_matches(name, p) for p in model.cells)]  # fmt: skip


def _matches(name: str, pattern: str) -> bool:
    """``name`` is ``pattern``, or matches it as a file-name pattern (case counts)."""
    return name == pattern or fnmatch.fnmatchcase(name, pattern)


def _listed(names: list[str], most: int = 6) -> str:
    """The first ``most`` of ``names``, comma-separated, and how many more."""
    more = f", ... ({len(names) - most} more)" if len(names) > most else ""
    return ", ".join(names[:most]) + more


def _only(model: ScenarioModel, variants: list[Variant]) -> list[Variant]:
    """The variants ``only:`` names, in their order here; a name that is none is an error."""
    if model.only is None:
        return variants
    names = {v.name for v in variants}
    bad = next((n for n in model.only if n not in names), None)
    if bad is not None:
        raise LocatedError(("only",), f"{bad!r} is not a variant of this scenario")
    keep = set(model.only)
    return [v for v in variants if v.name in keep]


def _check_grid_overrides(model: ScenarioModel) -> None:
    """A key a grid varies may not also be set where the grid would silently override it."""
    for ci, entry in enumerate(model.controllers):
        for key in entry.params:
            if key in entry.grid:
                raise LocatedError(
                    ("controllers", ci, "params", key),
                    f"also varied by this controller's grid ({key}: {entry.grid[key]}), which "
                    f"overrides it; set it in params or in grid, not both",
                )
    for key in model.grid:
        section, _, field = key.partition(".")
        sec = getattr(model, section, None)
        if isinstance(sec, BaseModel) and field in sec.model_fields_set:
            raise LocatedError(
                (section, field),
                f"also varied by the scenario's grid ({key}: {model.grid[key]}), which "
                f"overrides it; set it in {section} or in grid, not both",
            )


def _points(grid: dict[str, list[Any]]) -> list[Point]:
    """Every point of a grid, the last key varying fastest; ``[()]`` for no grid."""
    keys = list(grid)
    return [tuple(zip(keys, p, strict=True)) for p in itertools.product(*grid.values())]


def _name(label: str, point: Point) -> str:
    """``label key=value ...``, values as short as they read (``0.001``, not ``1e-03``)."""
    return " ".join([label, *(f"{k}={_fmt_value(v)}" for k, v in point)])


def _fmt_value(v: Any) -> str:
    if isinstance(v, float):
        return f"{v:g}"
    return str(v)


def _controller_params(ci: int, entry: ControllerEntry, point: Point, dt: float) -> Any:
    """The controller's params at one grid point; a bad one is located at its key."""
    values = {**entry.params, **dict(point)}
    try:
        return controller_params(entry.type, values, dt=dt)
    except ParamError as err:
        key = err.key if err.key in values else None  # a default, or several keys: the entry
        where = ("grid", key) if key in entry.grid else ("params", key) if key else ()
        raise LocatedError(("controllers", ci, *where), str(err)) from None


def _sections(model: ScenarioModel, point: Point) -> dict[str, Any]:
    """The plant, sensor and stop sections with a scenario-wide grid point applied."""
    sections = {"sensor": model.sensor, "stop": model.stop, "plant": model.plant}
    for key, value in point:
        sec, _, field = key.partition(".")
        if sec in sections:
            loc = ("grid", key) if key in model.grid else ("design", "keys", key)
            sections[sec] = _with(sections[sec], field, value, loc)
    return sections


def _with(section: BaseModel, field: str, value: Any, loc: tuple, what: str = "") -> Any:
    """``section`` with ``field`` set to ``value``, validated by its own model."""
    try:
        return type(section).model_validate({**section.model_dump(), field: value})
    except (ValidationError, ValueError) as err:
        msg = describe(err.errors()[0]) if isinstance(err, ValidationError) else err
        raise LocatedError(loc, f"{what}{msg}") from None


# ---------------------------------------------------------------------------- the design


def design_points(model: ScenarioModel) -> list[Point]:
    """The points of the scenario's space-filling ``design`` (``[()]`` without one).

    ``scipy.stats.qmc`` draws ``points`` samples of the unit cube (a scrambled Sobol'
    sequence or a Latin hypercube, seeded by ``design.seed``: the same seed gives the
    same points bitwise), scaled to each key's ``[low, high]``; a value is rounded to
    :data:`~haic_mj.scenario.schema.DESIGN_DIGITS` significant digits, so the variant's
    name holds exactly the value run, and a key whose field is an integer to a whole number.
    """
    d = model.design
    if d is None:
        return [()]
    keys = list(d.keys)
    engine = qmc.Sobol if d.type == "sobol" else qmc.LatinHypercube
    unit = engine(len(keys), scramble=True, rng=d.seed).random(d.points)
    whole = [_is_integer(model, k) for k in keys]
    out = []
    for row in unit:
        values = (_design_value(u, d.keys[k], w) for u, k, w in zip(row, keys, whole, strict=True))
        out.append(tuple(zip(keys, values, strict=True)))
    return out


def _design_value(u: float, span: tuple[float, float], whole: bool) -> float | int:
    """``u`` in [0, 1) as a value of ``span``: rounded, and kept within it."""
    lo, hi = span
    x = lo * (1.0 - u) + hi * u  # no overflow for any finite ends
    if whole:
        return int(min(max(round(x), math.ceil(lo)), math.floor(hi)))
    return min(max(float(f"{x:.{DESIGN_DIGITS}g}"), lo), hi)


def _key_path(key: str) -> tuple[Any, ...]:
    """A design key as the path of its field: ``("plant", "x")``, ``("disturbances", 0, "x")``."""
    sec, _, rest = key.partition(".")
    if sec == "disturbances":
        j, _, field = rest.partition(".")
        return (sec, int(j) if j.isascii() and j.isdigit() else j, field)
    return (sec, rest)


def _is_integer(model: ScenarioModel, key: str) -> bool:
    """Whether the field a design key sets holds whole numbers only (rounded, then)."""
    *where, field = _key_path(key)
    section = model.disturbances[where[1]] if len(where) > 1 else getattr(model, where[0])
    annotation = type(section).model_fields[field].annotation
    args = typing.get_args(annotation) or (annotation,)
    return int in args and not any(a is float or typing.get_origin(a) is typing.Annotated
                                   for a in args)  # fmt: skip


def _check_design(model: ScenarioModel, entries: tuple) -> None:
    """Each design key names a field the design may set, set nowhere else, and its range's
    ends are values that field takes (so every point between them is).

    Raises:
        LocatedError: at ``design.keys.<key>``, one line: an unknown key, a key the grid
            or its section also sets, a drawn disturbance entry, or an end out of bounds.
    """
    if model.design is None:
        return
    for key, (lo, hi) in model.design.keys.items():
        loc = ("design", "keys", key)
        target = _design_target(model, entries, key, loc)
        field = _key_path(key)[-1]
        whole = _is_integer(model, key)
        for end, value in (("low", lo), ("high", hi)):
            value = round(value) if whole else value
            _with(target, field, value, loc, f"its {end} end {value:g}: ")


def _design_target(model: ScenarioModel, entries: tuple, key: str, loc: tuple) -> BaseModel:
    """The section or disturbance entry a design key sets; refused where it may not."""
    path = _key_path(key)
    if path[0] == "disturbances":
        j = path[1]
        if not isinstance(j, int) or j >= len(entries):
            have = f"it has {len(entries)}"
            raise LocatedError(loc, f"{key!r}: disturbances has no entry {j} ({have}); "
                               "write disturbances.<j>.<key>")  # fmt: skip
        target = entries[j]
        if isinstance(target, DrawnEntry):
            raise LocatedError(loc, f"{key!r}: disturbance {j} is drawn per run; a design "
                               "sets a fixed value")  # fmt: skip
    else:
        target = getattr(model, path[0]) if path[0] in GRID_SECTIONS else None
    fields = [f for f in type(target).model_fields if f != "type"] if target is not None else []
    if len(path) < 2 or path[-1] not in fields:
        sections = ", ".join(f"{s}.<key>" for s in GRID_SECTIONS)
        raise LocatedError(loc, f"unknown design key {key!r}; allowed: {sections}, "
                           "disturbances.<j>.<key>")  # fmt: skip
    if key in model.grid:
        raise LocatedError(loc, f"{key!r} is also varied by the scenario's grid; vary it in one")
    if path[-1] in target.model_fields_set:
        where = ".".join(str(p) for p in path[:-1])
        raise LocatedError(loc, f"also set in {where} ({path[-1]}: "
                           f"{getattr(target, path[-1])!r}), which the design overrides; "
                           f"set it in {where} or in design, not both")  # fmt: skip
    return target


def _design_disturbances(model: ScenarioModel, entries: tuple, point: Point) -> tuple:
    """Every variant's disturbance entries with a design point's ``disturbances.<j>.<key>``."""
    out = list(entries)
    for key, value in point:
        path = _key_path(key)
        if path[0] == "disturbances":
            out[path[1]] = _with(out[path[1]], path[2], value, ("design", "keys", key))
    return tuple(out)


def _check_unique(variants: list[Variant]) -> None:
    names = [v.name for v in variants]
    dup = next((n for n in names if names.count(n) > 1), None)
    if dup:
        raise LocatedError(("controllers",), f"two variants are both named {dup!r}; give a label")


def check_names(model: ScenarioModel) -> None:
    """Every name a scenario file gives that becomes part of a file name obeys
    :data:`~haic_mj.scenario.limits.NAME_RULE`: the scenario's ``name`` (its results
    directory), each ``label``, suite class and level, and frontier class (variant
    names, hence figure names and record.npz keys).

    Raises:
        LocatedError: at the first name that does not, saying what is wrong with it.
    """
    # a search names each round's scenario after its own, with a suffix
    room = MAX_NAME_BYTES - (MAX_ROUND_SUFFIX_BYTES if model.frontier is not None else 0)
    names: list[tuple[tuple, str | None, int]] = [(("name",), model.name, room)]
    names += [(("controllers", i, "label"), c.label, MAX_NAME_BYTES)
              for i, c in enumerate(model.controllers)]  # fmt: skip
    for cls, levels in model.suite.items():
        names += [(("suite", cls), cls, MAX_NAME_BYTES)]
        names += [(("suite", cls, lv), lv, MAX_NAME_BYTES) for lv in levels]
    classes = model.frontier.classes if model.frontier is not None else {}
    names += [(("frontier", "classes", c), c, MAX_NAME_BYTES) for c in classes]
    for loc, name, limit in names:
        problem = None if name is None else name_problem(name, limit)
        if problem is not None:
            rule = NAME_RULE.replace(str(MAX_NAME_BYTES), str(limit))
            raise LocatedError(loc, f"{problem} (got {got(name)}); allowed: {rule}")


def _check_grid_name(name: str, loc: tuple) -> None:
    """A variant's name holds its grid values as written: no separator or control
    character may come in through one (``eps: ["1/2"]``), as record.npz keys and figure
    names are made of it."""
    bad = bad_char(name)
    if bad is not None:
        raise LocatedError(
            loc,
            f"variant {got(name)}: a grid value holds {bad!r}, and a "
            "variant's name becomes part of file names; write it as a number",
        )


def check_capabilities(model: ScenarioModel) -> None:
    """Each disturbance's ``requires`` must be among the plant's ``capabilities``.

    Raises:
        LocatedError: at the first disturbance's ``type`` whose need the plant lacks,
            naming both.
    """
    plant_type = model.plant.type
    check_templates(model.frontier, plant_type)
    has = registry.get("plants", plant_type).capabilities
    sections = {"disturbances": model.disturbances, "suite": model.suite}
    for loc, d in disturbance_entries(sections):
        missing = sorted(registry.get("disturbances", d.type).requires - has)
        if missing:
            raise LocatedError(
                (*loc, "type"),
                f"{d.type!r} needs the plant capability {', '.join(map(repr, missing))}, which "
                f"plant {plant_type!r} lacks (it has: {', '.join(sorted(has)) or 'none'})",
            )
