"""The scenario file's schema: its sections as pydantic models, built per file.

The fixed sections (starts, sensor, stop, metrics, record, report, the controller
entries) are plain models here. Plants and disturbances are open sets — built-ins, entry
points, dotted paths — so :class:`ScenarioModel` leaves them untyped and
:func:`schema_for` builds, for the components one file names, the model that holds their
parameter models in discriminated unions (:func:`typed_params` adds each one's ``type``
tag). Controller parameters are checked later, when the variants are resolved.

Numbers may be written as plain YAML numbers or as small arithmetic expressions in a
string (``"-sqrt(3)/2"``, ``"pi/2"``; :mod:`haic_mj.expr`), so poses are written as the
thesis writes them.

Imports from the package: the registry, :mod:`haic_mj.params` and
:mod:`haic_mj.scenario.errors`; never the loader or the variants.
"""

from __future__ import annotations

import functools
import math
import typing
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import (
    BaseModel,
    Field,
    ValidationError,
    ValidationInfo,
    create_model,
    field_validator,
    model_validator,
)
from pydantic_core import PydanticCustomError

from haic_mj import registry
from haic_mj.expr import parse_number
from haic_mj.params import Num, Pose
from haic_mj.params import StrictModel as _Strict
from haic_mj.registry import typed_params
from haic_mj.scenario.errors import LocatedError, ScenarioError
from haic_mj.scenario.frontier import Frontier, run_length
from haic_mj.scenario.limits import (
    DT_MAX,
    DT_MIN,
    MAX_CELLS,
    MAX_DEG,
    MAX_DESIGN_POINTS,
    MAX_DISTANCE,
    MAX_EVERY,
    MAX_GRID_VALUES,
    MAX_LAPS,
    MAX_NAME_BYTES,
    MAX_ONLY,
    MAX_POSES,
    MAX_REPEATS,
    MAX_SEED,
    MAX_TOLERANCE,
    MAX_VARIANCE,
    MIN_PHI_STEP_DEG,
)
from haic_mj.scenario.tasks import RandomStarts, disturbance_entries

# ---------------------------------------------------------------------------- sections


class ArcStarts(_Strict):
    """Starts on an arc around the goal, z0 = [R cos φ, R sin φ, φ] (4-2)."""

    type: Literal["arc"]
    phi_from_deg: Num = Field(0.0, ge=-MAX_DEG, le=MAX_DEG)
    phi_to_deg: Num = Field(180.0, ge=-MAX_DEG, le=MAX_DEG)
    phi_step_deg: Num = Field(0.1, ge=MIN_PHI_STEP_DEG, le=MAX_DEG)
    radius: Num = Field(1.0, gt=0, le=MAX_DISTANCE)
    every: int = Field(
        1, ge=1, le=MAX_EVERY, description="keep every n-th start (a quick subsample)"
    )

    @model_validator(mode="after")
    def _order(self) -> ArcStarts:
        if self.phi_to_deg < self.phi_from_deg:
            raise ValueError("phi_to_deg must be >= phi_from_deg")
        return self

    def count(self) -> int:
        """How many starts, without making them (a typo of phi_step_deg may ask for 1e30)."""
        span = (self.phi_to_deg - self.phi_from_deg) / self.phi_step_deg
        n = round(span) + 1 if math.isfinite(span) and span < 1e30 else 10**30
        return -(-n // self.every)

    def poses(self) -> np.ndarray:
        # Integer grid so that 0.0, 0.1, ..., 180.0 are exactly the thesis' values.
        n = round((self.phi_to_deg - self.phi_from_deg) / self.phi_step_deg)
        phi_deg = self.phi_from_deg + self.phi_step_deg * np.arange(n + 1)
        phi = np.deg2rad(phi_deg[:: self.every])
        r = self.radius
        return np.stack([r * np.cos(phi), r * np.sin(phi), phi], axis=1)


class PoseStarts(_Strict):
    """An explicit list of global start poses."""

    type: Literal["poses"]
    poses: list[Pose] = Field(min_length=1, max_length=MAX_POSES)

    def count(self) -> int:
        return len(self.poses)

    def poses_array(self) -> np.ndarray:
        return np.asarray(self.poses, dtype=float)


Starts = Annotated[ArcStarts | PoseStarts | RandomStarts, Field(discriminator="type")]


class Sensor(_Strict):
    """Pose observation model (``haic_mj/sensors``).

    ``sigma_n`` is the thesis' variance on each of x, y, θ (4-5); ``sigma_xy`` and
    ``sigma_theta`` override it per dimension (a motion-capture system is far better in
    position than a thesis noise level, in m² and rad²).
    """

    sigma_n: Num = Field(
        0.0, ge=0, le=MAX_VARIANCE, description="variance of white noise on x, y, θ (4-5)"
    )
    sigma_xy: Num | None = Field(None, ge=0, le=MAX_VARIANCE, description="variance on x and y, m²")
    sigma_theta: Num | None = Field(None, ge=0, le=MAX_VARIANCE, description="variance on θ, rad²")

    def variances(self) -> tuple[float, float, float]:
        xy = self.sigma_n if self.sigma_xy is None else self.sigma_xy
        th = self.sigma_n if self.sigma_theta is None else self.sigma_theta
        return (xy, xy, th)


class Stop(_Strict):
    """When a goal attempt ends.

    ``converged``: at the thesis' convergence step N (4-3), or at ``timeout``;
    ``duration``: always after ``timeout`` seconds (convergence is still reported);
    ``tolerance``: once |x| < ``x_tol``, |θ| < ``theta_tol``, |v| < ``v_tol`` and
    |ω| < ``omega_tol`` (and |y| < ``y_tol`` if set) have held for ``hold`` seconds, or
    at ``timeout``. That is how a robot is sent on to its next goal: the thesis' 1e-3
    rule is far below motion-capture noise and the drivetrain's deadband. y is left out
    by default for the thesis' reason: HAIC keeps a y offset that grows with ε. With
    ``rho_tol`` set, the position error √(x² + y²) < ``rho_tol`` takes the place of the x
    and y bounds, so the rule judges the whole pose; runs.csv's ``reached_thesis_rule``
    keeps the y-free verdict beside it.

    The attempt *reached* its goal when the rule (not the timeout) ended it; under
    ``duration``, when the tolerance held over the attempt's final ``hold`` seconds (so a
    run can be disturbed late and still be judged on where it ends up).
    """

    rule: Literal["converged", "duration", "tolerance"] = "converged"
    timeout: Num = Field(300.0, gt=0, le=1e5, description="seconds per goal attempt")
    x_tol: Num = Field(0.01, gt=0, le=MAX_TOLERANCE, description="m, tolerance rule")
    y_tol: Num | None = Field(
        None, gt=0, le=MAX_TOLERANCE, description="m, tolerance rule (off by default)"
    )
    rho_tol: Num | None = Field(
        None, gt=0, le=MAX_TOLERANCE,
        description="m, position error bound: replaces x_tol and y_tol when set",
    )  # fmt: skip
    theta_tol: Num = Field(0.05, gt=0, le=MAX_TOLERANCE, description="rad, tolerance rule")
    v_tol: Num = Field(0.01, gt=0, le=MAX_TOLERANCE, description="m/s, tolerance rule")
    omega_tol: Num = Field(0.05, gt=0, le=MAX_TOLERANCE, description="rad/s, tolerance rule")
    hold: Num = Field(1.0, gt=0, description="s the tolerance must hold")

    @model_validator(mode="after")
    def _hold_fits(self) -> Stop:
        if self.hold > self.timeout:
            raise ValueError(f"hold ({self.hold} s) must not exceed timeout ({self.timeout} s)")
        return self


class Metrics(_Strict):
    """Metric settings (``metrics.py``)."""

    conv_tol: Num = Field(
        1e-3, gt=0, le=MAX_TOLERANCE, description="thesis' convergence bound (4-3)"
    )
    conv_y_tol: Num | None = Field(
        None,
        gt=0,
        le=MAX_TOLERANCE,
        description="optional |y| bound added to the thesis rule, which omits y",
    )
    settle_theta: Num = Field(
        0.01, gt=0, le=MAX_TOLERANCE, description="|θ| bound for 'settled', rad"
    )
    settle_window: Num = Field(20.0, gt=0, description="final seconds |θ| must stay bounded")


class Record(_Strict):
    """Which time series go to record.npz."""

    enabled: bool = True
    every: int = Field(1, ge=1, le=MAX_EVERY, description="keep every n-th control period")


FigureSet = Literal[
    "sweep",
    "noise",
    "timeseries",
    "arena",
    "compare",
    "robustness",
    "calibration",
    "frontier",
    "numerics",
    "thesis",
]


class Report(_Strict):
    """Figure sets ``haic-mj report`` draws for this scenario."""

    figures: list[FigureSet] = Field(default_factory=list)
    primary: list[str] | None = Field(
        None,
        min_length=2,
        max_length=2,
        description="[challenger, baseline]: two controller labels, the comparison declared "
        "before the run, whose paired effect sizes the report gives with intervals",
    )


class ControllerEntry(_Strict):
    """One controller and its grid of variants."""

    type: str
    label: str | None = None
    params: dict[str, Any] = Field(default_factory=dict)
    grid: dict[str, list[Any]] = Field(default_factory=dict)
    runs_every: int = Field(
        1,
        ge=1,
        le=MAX_EVERY,
        description="run only every n-th run (an expensive controller on a big sweep)",
    )

    @field_validator("type")
    @classmethod
    def _known(cls, v: str) -> str:
        registry.get("controllers", v)  # ComponentError is a ValueError: reported at `type`
        return v

    @field_validator("grid")
    @classmethod
    def _nonempty(cls, v: dict[str, list[Any]]) -> dict[str, list[Any]]:
        for key, values in v.items():
            _check_grid_values(key, values)
        return v


def _check_grid_values(key: str, values: list[Any]) -> None:
    if not values:
        raise ValueError(f"grid {key!r} needs at least one value")
    if len(values) > MAX_GRID_VALUES:
        raise ValueError(
            f"grid {key!r} has {len(values)} values; at most {MAX_GRID_VALUES} allowed"
        )


#: Significant digits a design value is rounded to: a variant's name holds it exactly.
DESIGN_DIGITS = 4


class Design(_Strict):
    """A space-filling design over scenario-wide keys (``scipy.stats.qmc``): ``points``
    variants, each key's values spread over its ``[low, high]`` range.

    ``sobol``: a scrambled Sobol' sequence (``points`` a power of 2, its balance
    property); ``lhs``: a Latin hypercube (every key's range cut into ``points`` strata,
    one value in each). ``seed`` fixes the scrambling, so a seed gives the same variants
    bitwise. Keys are ``plant.<key>``, ``sensor.<key>``, ``stop.<key>`` (as ``grid``) and
    ``disturbances.<j>.<key>``, a key of the scenario's j-th disturbance entry; checked
    against each key's own bounds where the variants are resolved.
    """

    type: Literal["sobol", "lhs"]
    points: int = Field(ge=1, le=MAX_DESIGN_POINTS)
    seed: int = Field(0, ge=0, le=2**32 - 1)
    keys: dict[str, tuple[Num, Num]] = Field(min_length=1, max_length=32)

    @field_validator("keys")
    @classmethod
    def _ranges(cls, v: dict[str, tuple[float, float]]) -> dict[str, tuple[float, float]]:
        for key, (lo, hi) in v.items():
            if not lo <= hi:
                raise ValueError(f"design key {key!r}: range [{lo:g}, {hi:g}] needs low <= high")
        return v

    @model_validator(mode="after")
    def _balanced(self) -> Design:
        if self.type == "sobol" and self.points & (self.points - 1):
            below = 1 << (self.points.bit_length() - 1)
            raise ValueError(
                f"a sobol design needs a power of 2 points (got {self.points}; "
                f"{below} or {2 * below}), or type: lhs"
            )
        return self


#: Sections a scenario-wide grid may vary (``plant``: the scenario's plant's own model).
GRID_SECTIONS: dict[str, Any] = {"sensor": Sensor, "stop": Stop, "plant": None}


class ScenarioModel(_Strict):
    """The whole file. See ``scenarios/README.md`` for every key."""

    name: str | None = None
    description: str
    #: The plant's parameters, validated by the plant's own model (:func:`typed_params`).
    plant: Any = None
    dt: Num = Field(0.1, ge=DT_MIN, le=DT_MAX, description="control period T, seconds")
    controllers: list[ControllerEntry] = Field(min_length=1)
    grid: dict[str, list[Any]] = Field(
        default_factory=dict, description="scenario-wide grid, keys 'sensor.<key>'"
    )
    starts: Starts
    goals: list[Pose] = Field(
        default_factory=lambda: [(0.0, 0.0, 0.0)], min_length=1, max_length=MAX_POSES
    )
    laps: int = Field(1, ge=1, le=MAX_LAPS)
    repeats: int = Field(
        1, ge=1, le=MAX_REPEATS, description="runs per start, each with its own seed"
    )
    seed: int = Field(0, ge=0, le=MAX_SEED)
    sensor: Sensor = Field(default_factory=Sensor)
    stop: Stop = Field(default_factory=Stop)
    metrics: Metrics = Field(default_factory=Metrics)
    record: Record = Field(default_factory=Record)
    report: Report = Field(default_factory=Report)
    disturbances: list[Any] = Field(default_factory=list)
    suite: dict[str, dict[str, list[Any]]] = Field(
        default_factory=dict, description="disturbance class -> level -> disturbances"
    )
    cells: list[Annotated[str, Field(max_length=2 * MAX_NAME_BYTES + 1)]] | None = Field(
        None,
        min_length=1,
        max_length=MAX_CELLS,
        description='run only the suite cells these "class:level" patterns match '
        "(* and ? as in file names), in the suite's order",
    )
    frontier: Frontier | None = Field(
        None, description="search, per class and controller, where success falls below levels"
    )
    design: Design | None = Field(
        None, description="space-filling design over scenario-wide keys; crossed with grid"
    )
    only: list[str] | None = Field(
        None,
        min_length=1,
        max_length=MAX_ONLY,
        description="run only the variants of these names (a frontier round writes it)",
    )

    @model_validator(mode="after")
    def _frontier_alone(self) -> ScenarioModel:
        if self.frontier is not None and (self.suite or self.only or self.cells):
            raise ValueError("frontier: builds its own suite and only; leave those and cells out")
        if self.frontier is not None and self.design is not None:
            raise ValueError("frontier: and design: both make the variants; use one")
        return self

    @model_validator(mode="after")
    def _can_settle(self) -> ScenarioModel:
        """A ``settle_window`` the file sets, other than the default, that no duration run
        is longer than. (A resolved scenario, summary.json's, writes the default out: the
        report rebuilds it, so the default is never refused, only said by the caller.)"""
        problem = self.settle_problem()
        default = type(self.metrics).model_fields["settle_window"].default
        chosen = "settle_window" in self.metrics.model_fields_set
        if problem is not None and chosen and self.metrics.settle_window != default:
            raise _error_at(("metrics", "settle_window"), problem)
        return self

    def settle_problem(self) -> str | None:
        """Why a ``duration`` run of this scenario can never be *settled* (|θ| bounded
        over its final ``metrics.settle_window``): it is no longer than the window; None
        when every run can be. The default window (20 s) is longer than many short test
        runs, so only a window the file sets is refused (:meth:`_can_settle`)."""
        window = self.metrics.settle_window
        if "duration" not in self.grid.get("stop.rule", [self.stop.rule]):
            return None
        short = min(self._run_lengths(), default=math.inf)
        if short > window:
            return None
        return (
            f"a duration run of {short:g} s can never be 'settled': metrics.settle_window "
            f"({window:g} s) must be shorter than the run"
        )

    def _run_lengths(self) -> list[float]:
        """Each run length of the scenario, s."""
        fr = self.frontier
        if fr is not None:
            runs = [_frontier_run(fr, name, self.stop.timeout) for name in fr.classes]
            return [r for r in runs if r is not None]
        out = []
        for value in self.grid.get("stop.timeout", [self.stop.timeout]):
            try:  # a bad grid value is refused where the variants are resolved
                out.append(float(parse_number(value)))
            except (TypeError, ValueError):
                continue
        return out

    def check_workers(self) -> None:
        """Refuse, before worker processes start, a run they could not do: the main
        script unguarded, or a component registered in this process only
        (:func:`haic_mj.registry.spawn_problem`).

        Raises:
            ScenarioError: one line with the fix.
        """
        suite = [d for levels in self.suite.values() for ds in levels.values() for d in ds]
        entries = [*self.disturbances, *suite]
        problem = registry.spawn_problem([
            ("plants", self.plant.type),
            *(("controllers", c.type) for c in self.controllers),
            *(("disturbances", d.type) for d in entries),
        ])  # fmt: skip
        if problem is not None:
            raise ScenarioError(problem)

    @field_validator("grid")
    @classmethod
    def _grid_keys(cls, v: dict[str, list[Any]], info: ValidationInfo) -> dict[str, list[Any]]:
        plant = info.data.get("plant")
        sections = {**GRID_SECTIONS, "plant": type(plant) if plant is not None else None}
        fields = {s: [f for f in m.model_fields if f != "type"] if m else []
                  for s, m in sections.items()}  # fmt: skip
        for key, values in v.items():
            section, _, field = key.partition(".")
            if field not in fields.get(section, []):
                allowed = [f"{s}.{f}" for s, fs in fields.items() for f in fs]
                raise ValueError(f"unknown grid key {key!r}; allowed: {', '.join(allowed)}")
            _check_grid_values(key, values)
        return v


def _error_at(loc: tuple, msg: str) -> ValidationError:
    """A validation error at ``loc``: a rule across sections is checked by a model
    validator, whose own errors pydantic puts at the top level."""
    err = PydanticCustomError("value_error", "{msg}", {"msg": msg})
    return ValidationError.from_exception_data("ScenarioModel", [
        {"type": err, "loc": loc, "input": None},
    ])  # fmt: skip


def _frontier_run(frontier: Frontier, name: str, timeout: float) -> float | None:
    """The run length of frontier class ``name``; None for a template that does not
    validate, which :func:`~haic_mj.scenario.frontier.check_templates` reports at its key."""
    try:
        return run_length(frontier, name, timeout)[0]
    except ValueError:
        return None


class Schema:
    """The scenario model for the components one file names, and what its errors need.

    Plants and disturbances are open sets (built-ins, entry points, dotted paths), so the
    schema is built per file from the ``type`` values it holds. Every disturbance name is a
    member of the union, so an item with a ``type`` that is not a name is told what exists;
    only the ``used`` ones are imported, the others stand in as their tag alone
    (:func:`_tag_only`), so a plugin that does not import breaks only the files that name it.
    """

    #: Discriminated-union fields: pydantic puts the tag value after them in error locations.
    union_fields = frozenset({"plant", "starts", "disturbances"})

    def __init__(self, plants: tuple[str, ...], dists: tuple[str, ...], used: frozenset[str]):
        plant_models = tuple(typed_params("plants", n) for n in plants)
        dist_models = tuple(
            typed_params("disturbances", n) if n in used else _tag_only(n) for n in dists
        )
        # Unions of the models this file names, built at run time (values, not aliases).
        P: Any = Annotated[typing.Union[plant_models], Field(discriminator="type")]  # noqa: UP007
        D: Any = Annotated[typing.Union[dist_models], Field(discriminator="type")]  # noqa: UP007
        default = typed_params("plants", "unicycle")
        self.model: type[ScenarioModel] = create_model(
            "ScenarioModel",
            __base__=ScenarioModel,
            plant=(P, Field(default_factory=lambda: default(type="unicycle"))),
            disturbances=(list[D], Field(default_factory=list)),
            suite=(
                dict[str, dict[str, list[D]]],
                Field(default_factory=dict, description="disturbance class -> level -> list"),
            ),
        )
        starts = {typing.get_args(m.model_fields["type"].annotation)[0]: m
                  for m in typing.get_args(typing.get_args(Starts)[0])}  # fmt: skip
        #: Every tagged model: union tags in error locations, to list a model's keys.
        self.tagged: dict[str, type[BaseModel]] = {
            **starts,
            **dict(zip(plants, plant_models, strict=True)),
            **{n: m for n, m in zip(dists, dist_models, strict=True) if n in used},
        }
        self.dist_tags = set(dists)


@functools.cache
def _tag_only(name: str) -> type[BaseModel]:
    """A union member for a disturbance a file does not name: its tag, and no import.

    Never chosen: :func:`schema_for` resolves every text ``type`` of a file's entries, so
    a tag that matches is among the used ones; it only lists the name in the message for
    an entry whose ``type`` is not text.
    """
    tag: Any = Literal[name]
    return create_model("UnusedDisturbance", type=(tag, ...))


def schema_for(raw: dict) -> Schema:
    """The schema for the components ``raw`` names; an unknown one fails at its key.

    Raises:
        LocatedError: at a ``type`` that names no component, does not import, or names a
            class that does not meet its kind's contract.
    """
    plants, dists = ["unicycle"], list(registry.names("disturbances"))  # names: no import
    used: set[str] = set()
    for kind, loc, name in _component_types(raw):
        try:
            typed_params(kind, name)
        except registry.ComponentError as err:
            raise LocatedError(loc, str(err)) from None
        names = plants if kind == "plants" else dists
        if name not in names:
            names.append(name)
        if kind == "disturbances":
            used.add(name)
    return _cached_schema(tuple(plants), tuple(dists), frozenset(used))


@functools.cache
def _cached_schema(plants: tuple[str, ...], dists: tuple[str, ...], used: frozenset[str]) -> Schema:
    return Schema(plants, dists, used)


def _component_types(raw: dict) -> list[tuple[registry.Kind, tuple, str]]:
    """Every ``(kind, location of its type key, name)`` a scenario mapping names."""
    out: list[tuple[registry.Kind, tuple, str]] = []
    plant = raw.get("plant")
    if isinstance(plant, dict) and isinstance(plant.get("type"), str):
        out.append(("plants", ("plant", "type"), plant["type"]))
    for loc, d in disturbance_entries(raw):
        if isinstance(d, dict) and isinstance(d.get("type"), str):
            out.append(("disturbances", (*loc, "type"), d["type"]))
    return out
