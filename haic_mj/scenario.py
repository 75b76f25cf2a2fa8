"""Scenario files: YAML → a validated, frozen :class:`Scenario`.

This is the only module that knows the file format (DESIGN.md). Every error becomes a
:class:`ScenarioError` whose message is one line naming the file, the line, the key and
what is allowed — the CLI prints it and exits with code 2.

Numbers may be written as plain YAML numbers or as small arithmetic expressions in a
string, so the thesis' poses are written as the thesis writes them: ``"-sqrt(3)/2"``,
``"pi/2"``. Only numbers, ``pi``, ``sqrt``, ``+ - * / **`` and parentheses are accepted.
"""

from __future__ import annotations

import copy
import functools
import itertools
import typing
from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np
import yaml
from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    ValidationError,
    ValidationInfo,
    create_model,
    field_validator,
    model_validator,
)

from haic_mj import registry
from haic_mj.controllers.base import controller_params
from haic_mj.expr import parse_number
from haic_mj.params import Num, Pose
from haic_mj.params import StrictModel as _Strict

__all__ = ["Scenario", "ScenarioError", "Variant", "load_scenario", "parse_number"]

# ---------------------------------------------------------------------------- errors


class ScenarioError(ValueError):
    """A scenario that cannot be run; ``str(err)`` is the one-line message for the user."""


# ---------------------------------------------------------------------------- sections


class ArcStarts(_Strict):
    """Starts on an arc around the goal, z0 = [R cos φ, R sin φ, φ] (4-2)."""

    type: Literal["arc"]
    phi_from_deg: Num = 0.0
    phi_to_deg: Num = 180.0
    phi_step_deg: Num = Field(0.1, gt=0)
    radius: Num = Field(1.0, gt=0)
    every: int = Field(1, ge=1, description="keep every n-th start (a quick subsample)")

    @model_validator(mode="after")
    def _order(self) -> ArcStarts:
        if self.phi_to_deg < self.phi_from_deg:
            raise ValueError("phi_to_deg must be >= phi_from_deg")
        return self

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
    poses: list[Pose] = Field(min_length=1)

    def poses_array(self) -> np.ndarray:
        return np.asarray(self.poses, dtype=float)


Starts = Annotated[ArcStarts | PoseStarts, Field(discriminator="type")]


class Sensor(_Strict):
    """Pose observation model (``sensors.py``).

    ``sigma_n`` is the thesis' variance on each of x, y, θ (4-5); ``sigma_xy`` and
    ``sigma_theta`` override it per dimension (a motion-capture system is far better in
    position than a thesis noise level, in m² and rad²).
    """

    sigma_n: Num = Field(0.0, ge=0, description="variance of white noise on x, y, θ (4-5)")
    sigma_xy: Num | None = Field(None, ge=0, description="variance on x and y, m²")
    sigma_theta: Num | None = Field(None, ge=0, description="variance on θ, rad²")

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
    by default for the thesis' reason: HAIC keeps a y offset that grows with ε.

    The attempt *reached* its goal when the rule (not the timeout) ended it; under
    ``duration``, when the tolerance held over the attempt's final ``hold`` seconds (so a
    run can be disturbed late and still be judged on where it ends up).
    """

    rule: Literal["converged", "duration", "tolerance"] = "converged"
    timeout: Num = Field(300.0, gt=0, le=1e5, description="seconds per goal attempt")
    x_tol: Num = Field(0.01, gt=0, description="m, tolerance rule")
    y_tol: Num | None = Field(None, gt=0, description="m, tolerance rule (off by default)")
    theta_tol: Num = Field(0.05, gt=0, description="rad, tolerance rule")
    v_tol: Num = Field(0.01, gt=0, description="m/s, tolerance rule")
    omega_tol: Num = Field(0.05, gt=0, description="rad/s, tolerance rule")
    hold: Num = Field(1.0, gt=0, description="s the tolerance must hold")

    @model_validator(mode="after")
    def _hold_fits(self) -> Stop:
        if self.hold > self.timeout:
            raise ValueError(f"hold ({self.hold} s) must not exceed timeout ({self.timeout} s)")
        return self


class Metrics(_Strict):
    """Metric settings (``metrics.py``)."""

    conv_tol: Num = Field(1e-3, gt=0, description="thesis' convergence bound (4-3)")
    conv_y_tol: Num | None = Field(
        None, gt=0, description="optional |y| bound added to the thesis rule, which omits y"
    )
    settle_theta: Num = Field(0.01, gt=0, description="|θ| bound for 'settled', rad")
    settle_window: Num = Field(20.0, gt=0, description="final seconds |θ| must stay bounded")


class Record(_Strict):
    """Which time series go to record.npz."""

    enabled: bool = True
    every: int = Field(1, ge=1, description="keep every n-th control period")


FigureSet = Literal["sweep", "noise", "timeseries", "arena", "compare", "robustness"]


class Report(_Strict):
    """Figure sets ``haic-mj report`` draws for this scenario."""

    figures: list[FigureSet] = Field(default_factory=list)


class ControllerEntry(_Strict):
    """One controller and its grid of variants."""

    type: str
    label: str | None = None
    params: dict[str, Any] = Field(default_factory=dict)
    grid: dict[str, list[Any]] = Field(default_factory=dict)
    runs_every: int = Field(
        1, ge=1, description="run only every n-th run (an expensive controller on a big sweep)"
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
            if not values:
                raise ValueError(f"grid {key!r} needs at least one value")
        return v


#: Sections a scenario-wide grid may vary (``plant``: the scenario's plant's own model).
GRID_SECTIONS: dict[str, Any] = {"sensor": Sensor, "stop": Stop, "plant": None}


class ScenarioModel(_Strict):
    """The whole file. See ``scenarios/README.md`` for every key."""

    name: str | None = None
    description: str
    #: The plant's parameters, validated by the plant's own model (:func:`typed_params`).
    plant: Any = None
    dt: Num = Field(0.1, gt=0, description="control period T, seconds")
    controllers: list[ControllerEntry] = Field(min_length=1)
    grid: dict[str, list[Any]] = Field(
        default_factory=dict, description="scenario-wide grid, keys 'sensor.<key>'"
    )
    starts: Starts
    goals: list[Pose] = Field(default_factory=lambda: [(0.0, 0.0, 0.0)], min_length=1)
    laps: int = Field(1, ge=1)
    repeats: int = Field(1, ge=1, description="runs per start, each with its own seed")
    seed: int = Field(0, ge=0)
    sensor: Sensor = Field(default_factory=Sensor)
    stop: Stop = Field(default_factory=Stop)
    metrics: Metrics = Field(default_factory=Metrics)
    record: Record = Field(default_factory=Record)
    report: Report = Field(default_factory=Report)
    disturbances: list[Any] = Field(default_factory=list)
    suite: dict[str, dict[str, list[Any]]] = Field(
        default_factory=dict, description="disturbance class -> level -> disturbances"
    )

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
            if not values:
                raise ValueError(f"grid {key!r} needs at least one value")
        return v


# ---------------------------------------------------------------------------- resolved


class Variant(BaseModel):
    """One point of the grid: a controller with its parameters, and the sections it changes."""

    model_config = ConfigDict(frozen=True, arbitrary_types_allowed=True)

    name: str
    controller: str
    controller_name: str  # label and controller grid point, without scenario-wide parts
    params: Any  # the controller's frozen params dataclass
    runs_every: int = 1
    disturbances: tuple = ()
    disturbance: str = ""
    level: str = ""
    plant: Any  # the plant's typed params model (``.type`` names the plant)
    sensor: Sensor
    stop: Stop


class Scenario(BaseModel):
    """A validated scenario with its variants resolved."""

    model_config = ConfigDict(frozen=True, arbitrary_types_allowed=True)

    path: Path | None
    model: ScenarioModel
    variants: tuple[Variant, ...]
    #: The mapping that was validated: ``extends`` merged, ``--set`` applied. Written to
    #: a results directory as a self-contained scenario.yaml, so ``--resume`` rebuilds it.
    raw: dict = {}

    def __reduce__(self):
        # The schema's component models are built per process (plugins, dotted paths), so
        # a scenario travels to a worker as its mapping and is validated again there.
        return (from_mapping, (self.raw, self.path))

    @property
    def name(self) -> str:
        return self.model.name or (self.path.stem if self.path else "scenario")

    def start_poses(self) -> np.ndarray:
        """Global start pose of every run ``(R, 3)``: each start repeated ``repeats`` times."""
        s = self.model.starts
        poses = s.poses() if isinstance(s, ArcStarts) else s.poses_array()
        return np.repeat(poses, self.model.repeats, axis=0)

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
        """The scenario as resolved (defaults filled in), for summary.json."""
        return _type_first(self.model.model_dump(mode="json"))


def _type_first(node: Any) -> Any:
    """Put each component's ``type`` key first, where a reader looks for it."""
    if isinstance(node, list):
        return [_type_first(v) for v in node]
    if not isinstance(node, dict):
        return node
    out = {"type": node["type"]} if "type" in node else {}
    out.update({k: _type_first(v) for k, v in node.items() if k != "type"})
    return out


# ---------------------------------------------------------------------------- loading


def _line_map(text: str) -> dict[tuple, int]:
    """Map every key path of the YAML document to its 1-based line (keys and list items)."""
    lines: dict[tuple, int] = {}

    def walk(node: yaml.Node, path: tuple) -> None:
        lines[path] = node.start_mark.line + 1
        if isinstance(node, yaml.MappingNode):
            for key, value in node.value:
                sub = (*path, key.value)
                walk(value, sub)
                lines[sub] = key.start_mark.line + 1
        elif isinstance(node, yaml.SequenceNode):
            for i, item in enumerate(node.value):
                walk(item, (*path, i))

    root = yaml.compose(text)
    if root is not None:
        walk(root, ())
    return lines


def _locate(lines: dict[tuple, int], loc: tuple) -> tuple[int | None, tuple]:
    """The line of the deepest existing prefix of ``loc`` (missing keys: their parent's)."""
    for n in range(len(loc), -1, -1):
        if tuple(loc[:n]) in lines:
            return lines[tuple(loc[:n])], tuple(loc[:n])
    return None, ()


def _fmt_key(loc: tuple) -> str:
    out = ""
    for part in loc:
        out += f"[{part}]" if isinstance(part, int) else (f".{part}" if out else str(part))
    return out or "(top level)"


def _where(path: Path | str, line: int | None) -> str:
    return f"{path}:{line}" if line else f"{path}"


@functools.cache
def typed_params(kind: registry.Kind, name: str) -> type[BaseModel]:
    """A component's parameter model with its ``type: name`` tag, as the schema holds it.

    The component declares its parameters without the tag (``Kidnap.Params``); the
    scenario's discriminated unions need it, so it is added here, once per name.

    Raises:
        ComponentError: unknown name, an import error, or a broken contract.
    """
    base = registry.get(kind, name).Params
    return create_model(
        base.__name__, __base__=base, __module__=base.__module__, type=(Literal[name], ...)
    )


class _Schema:
    """The scenario model for the components one file names, and what its errors need.

    Plants and disturbances are open sets (built-ins, entry points, dotted paths), so the
    schema is built per file from the ``type`` values it holds; every built-in
    disturbance is always a member, so a list item without a ``type`` is told what exists.
    """

    def __init__(self, plants: tuple[str, ...], dists: tuple[str, ...]):
        plant_models = tuple(typed_params("plants", n) for n in plants)
        dist_models = tuple(typed_params("disturbances", n) for n in dists)
        P = Annotated[typing.Union[plant_models], Field(discriminator="type")]  # noqa: UP007
        D = Annotated[typing.Union[dist_models], Field(discriminator="type")]  # noqa: UP007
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
            **dict(zip(dists, dist_models, strict=True)),
        }
        self.dist_tags = set(dists)


def _component_types(raw: dict) -> list[tuple[registry.Kind, tuple, str]]:
    """Every ``(kind, location of its type key, name)`` a scenario mapping names."""
    out: list[tuple[registry.Kind, tuple, str]] = []
    plant = raw.get("plant")
    if isinstance(plant, dict) and isinstance(plant.get("type"), str):
        out.append(("plants", ("plant", "type"), plant["type"]))
    places: list[tuple[tuple, Any]] = []
    if isinstance(raw.get("disturbances"), list):
        places += [(("disturbances", i), d) for i, d in enumerate(raw["disturbances"])]
    suite = raw.get("suite")
    if isinstance(suite, dict):
        for c, levels in suite.items():
            for lv, ds in levels.items() if isinstance(levels, dict) else ():
                if isinstance(ds, list):
                    places += [(("suite", c, lv, i), d) for i, d in enumerate(ds)]
    for loc, d in places:
        if isinstance(d, dict) and isinstance(d.get("type"), str):
            out.append(("disturbances", (*loc, "type"), d["type"]))
    return out


def _schema_for(raw: dict, where) -> _Schema:
    """Resolve every component the mapping names; an unknown one fails at its line."""
    plants, dists = ["unicycle"], list(registry.names("disturbances"))
    for kind, loc, name in _component_types(raw):
        try:
            typed_params(kind, name)
        except registry.ComponentError as err:
            raise ScenarioError(f"{where(loc)}: {_fmt_key(loc)}: {err}") from None
        names = plants if kind == "plants" else dists
        if name not in names:
            names.append(name)
    return _cached_schema(tuple(plants), tuple(dists))


@functools.cache
def _cached_schema(plants: tuple[str, ...], dists: tuple[str, ...]) -> _Schema:
    return _Schema(plants, dists)


#: Discriminated-union fields: pydantic puts the tag value after them in error locations.
_UNION_FIELDS = {"plant", "starts", "disturbances"}


def _clean_loc(loc: tuple, schema: _Schema) -> tuple:
    """Drop pydantic's union-tag and function-validator entries from an error location."""
    out: list = []
    for i, part in enumerate(loc):
        if i > 0 and loc[i - 1] in _UNION_FIELDS and isinstance(part, str):
            continue  # the tag ('arc', 'poses', 'unicycle', 'mujoco')
        if isinstance(part, str) and part in schema.dist_tags and isinstance(loc[i - 1], int):
            continue  # a list of tagged unions: disturbances[0].kidnap.offset, suite ...[0]
        if isinstance(part, str) and "[" in part:
            continue  # 'function-after[...]' and similar
        out.append(part)
    return tuple(out)


def _submodel(loc: tuple, schema: _Schema) -> type[BaseModel] | None:
    """The pydantic model that holds the key at ``loc`` (to list its allowed keys)."""
    model: Any = schema.model
    for part in loc[:-1]:
        if isinstance(part, int):
            continue
        field = model.model_fields.get(part) if isinstance(model, type) else None
        if field is None:
            return None
        model = _model_in(field.annotation)
        if model is None:
            return None
    return model


def _model_in(annotation: Any) -> type[BaseModel] | None:
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return annotation
    for arg in typing.get_args(annotation):
        found = _model_in(arg)
        if found is not None:
            return found
    return None


def _tagged_model(raw_loc: tuple, schema: _Schema) -> type[BaseModel] | None:
    """The union member an error is in, from the tag pydantic put in its location."""
    for part in reversed(raw_loc[:-1]):
        if isinstance(part, str) and part in schema.tagged:
            return schema.tagged[part]
    return None


def _keys(model: type[BaseModel]) -> list[str]:
    """A model's keys as a user writes them: ``type`` first."""
    keys = list(model.model_fields)
    return ["type", *(k for k in keys if k != "type")] if "type" in keys else keys


def _pydantic_message(err: dict, loc: tuple, raw_loc: tuple, schema: _Schema) -> str:
    msg = err["msg"]
    for prefix in ("Value error, ", "Assertion failed, "):
        msg = msg.removeprefix(prefix)
    if loc and isinstance(loc[-1], str) and msg.startswith(f"{loc[-1]}: "):
        msg = msg[len(loc[-1]) + 2 :]
    if err["type"] == "extra_forbidden":
        model = _tagged_model(raw_loc, schema) or _submodel(loc, schema)
        allowed = f"; allowed: {', '.join(_keys(model))}" if model else ""
        return f"unknown key{allowed}"
    if err["type"] in ("missing", "too_short", "too_long") and loc and isinstance(loc[-1], int):
        return "a pose needs exactly 3 numbers [x, y, theta]"
    if err["type"] == "missing":
        return "required key is missing"
    if err["type"] == "union_tag_invalid":
        return f"unknown type {err.get('input', {}).get('type')!r}; allowed: " + (
            msg.split("expected tags: ", 1)[-1].rstrip(")")
        )
    if err["type"] == "union_tag_not_found":
        return "needs a 'type' key; " + msg.split("expected tags: ", 1)[-1].rstrip(")")
    return msg


def load_scenario(path: str | Path, overrides: list[str] | tuple[str, ...] = ()) -> Scenario:
    """Read, override (``--set key=value``), validate and resolve a scenario file.

    Raises:
        ScenarioError: with a one-line message naming file, line, key and what is allowed.
    """
    path = Path(path)
    try:
        text = path.read_text()
    except FileNotFoundError:
        raise ScenarioError(f"{path}: no such scenario file") from None
    except (IsADirectoryError, PermissionError, UnicodeDecodeError) as err:
        raise ScenarioError(
            f"{path}: cannot read scenario file ({err.__class__.__name__})"
        ) from None
    try:
        raw = yaml.safe_load(text)
        lines = _line_map(text)
    except yaml.YAMLError as err:
        mark = getattr(err, "problem_mark", None)
        line = mark.line + 1 if mark else None
        problem = getattr(err, "problem", None) or str(err).splitlines()[0]
        raise ScenarioError(f"{_where(path, line)}: malformed YAML: {problem}") from None
    if raw is None:
        raise ScenarioError(f"{path}: empty scenario file; expected a mapping with at least "
                            f"'description', 'controllers' and 'starts'")  # fmt: skip
    if not isinstance(raw, dict):
        raise ScenarioError(
            f"{_where(path, 1)}: top level must be a mapping of keys, got {type(raw).__name__}"
        )
    raw = _extend(path, raw, lines, seen=(path.resolve(),))
    for item in overrides:
        apply_override(raw, item)
    if raw.get("name") is None:
        raw["name"] = path.stem
    return from_mapping(raw, path, lines, overrides)


def from_mapping(
    raw: dict,
    path: str | Path | None = None,
    lines: dict[tuple, int] | None = None,
    overrides: list[str] | tuple[str, ...] = (),
) -> Scenario:
    """Validate and resolve a scenario given as a mapping (``extends`` already merged).

    ``path`` and ``lines`` only serve the error messages (and ``extends`` is not read
    here); a mapping from Python code has neither, so its errors name ``<mapping>``.

    Raises:
        ScenarioError: one line naming the key and what is allowed.
    """
    where_path = Path(path) if path is not None else Path("<mapping>")
    lines = lines or {}
    raw = copy.deepcopy(raw)
    schema = _schema_for(raw, lambda loc: _source(where_path, lines, loc, overrides))
    try:
        model = schema.model.model_validate(raw)
    except ValidationError as exc:
        err = exc.errors()[0]
        loc = _clean_loc(tuple(err["loc"]), schema)
        where = _source(where_path, lines, loc, overrides)
        msg = _pydantic_message(err, loc, tuple(err["loc"]), schema)
        raise ScenarioError(f"{where}: {_fmt_key(loc)}: {msg}") from None
    try:
        _check_capabilities(model)
        variants = resolve_variants(model)
    except _VariantError as err:
        msg = err.msg
        if err.loc and isinstance(err.loc[-1], str) and msg.startswith(f"{err.loc[-1]}: "):
            msg = msg[len(err.loc[-1]) + 2 :]
        where = _source(where_path, lines, err.loc, overrides)
        raise ScenarioError(f"{where}: {_fmt_key(err.loc)}: {msg}") from None
    return Scenario(
        path=Path(path) if path is not None else None,
        model=model,
        variants=tuple(variants),
        raw=raw,
    )


def _extend(path: Path, raw: dict, lines: dict, seen: tuple) -> dict:
    """Resolve ``extends: base.yaml``: this file's keys deep-merged over the base's.

    Mappings merge key by key; anything else (lists included) replaces the base value.
    The path is relative to the extending file.
    """
    base_name = raw.pop("extends", None)
    if base_name is None:
        return raw
    where = _where(path, lines.get(("extends",)))
    if not isinstance(base_name, str):
        raise ScenarioError(f"{where}: extends: must be the path of another scenario file")
    base_path = (path.parent / base_name).resolve()
    if base_path in seen:
        raise ScenarioError(f"{where}: extends: {base_name} extends this file again (a cycle)")
    try:
        base_text = base_path.read_text()
        base = yaml.safe_load(base_text)
    except (OSError, yaml.YAMLError) as err:
        raise ScenarioError(
            f"{where}: extends: cannot read {base_name} ({err.__class__.__name__})"
        ) from None
    if not isinstance(base, dict):
        raise ScenarioError(f"{where}: extends: {base_name} is not a scenario mapping")
    base = _extend(base_path, base, _line_map(base_text), (*seen, base_path))
    return _deep_merge(base, raw)


def _deep_merge(base: dict, over: dict) -> dict:
    out = dict(base)
    for key, value in over.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = _deep_merge(out[key], value)
        else:
            out[key] = value
    return out


def _source(path: Path, lines: dict[tuple, int], loc: tuple, overrides) -> str:
    """``file:line`` of the bad key, or the ``--set`` that put it there."""
    for item in reversed(list(overrides)):
        key = tuple(int(p) if p.isdigit() else p for p in item.partition("=")[0].split("."))
        if tuple(loc[: len(key)]) == key or tuple(key[: len(loc)]) == tuple(loc):
            return f"{path}: --set {item}"
    line, _ = _locate(lines, loc)
    return _where(path, line)


def apply_override(raw: dict, item: str) -> None:
    """Apply one ``--set key.path=value`` (value parsed as YAML) to the raw mapping.

    List items are addressed by index: ``controllers.0.grid.eps=[0.05]``.
    """
    key, sep, value = item.partition("=")
    if not sep or not key:
        raise ScenarioError(f"--set {item!r}: expected key=value, e.g. stop.timeout=50")
    try:
        parsed = yaml.safe_load(value)
    except yaml.YAMLError:
        raise ScenarioError(f"--set {item!r}: the value is not valid YAML") from None
    parts = _split_key(raw, key.split("."))
    node: Any = raw
    for i, part in enumerate(parts[:-1]):
        nxt = _child(node, part)
        if nxt is None:
            nxt = {}
            _assign(node, part, nxt, item)
        node = nxt
        if not isinstance(node, dict | list):
            raise ScenarioError(f"--set {item!r}: {'.'.join(parts[: i + 1])} is not a mapping")
    _assign(node, parts[-1], parsed, item)


def _split_key(raw: Any, parts: list[str]) -> list[str]:
    """Group dotted parts into keys, preferring the longest key that exists.

    So ``grid.plant.wheel_frictionloss`` addresses the grid key ``plant.wheel_frictionloss``
    (everything after ``grid`` is one key, existing or new).
    """
    out: list[str] = []
    node, i = raw, 0
    while i < len(parts):
        j = len(parts)
        if isinstance(node, dict):
            while j > i + 1 and ".".join(parts[i:j]) not in node:
                j -= 1
        else:
            j = i + 1
        key = ".".join(parts[i:j])
        out.append(key)
        if key == "grid" and j < len(parts):  # grid keys are dotted paths themselves
            return [*out, ".".join(parts[j:])]
        node = _child(node, key) if isinstance(node, dict | list) else None
        i = j
    return out


def _child(node: Any, part: str) -> Any:
    if isinstance(node, list):
        return node[int(part)] if part.isdigit() and int(part) < len(node) else None
    return node.get(part)


def _assign(node: Any, part: str, value: Any, item: str) -> None:
    if isinstance(node, list):
        if not (part.isdigit() and int(part) < len(node)):
            raise ScenarioError(f"--set {item!r}: {part!r} is not an index of that list")
        node[int(part)] = value
    else:
        node[part] = value


# ---------------------------------------------------------------------------- variants


class _VariantError(Exception):
    def __init__(self, loc: tuple, msg: str):
        super().__init__(msg)
        self.loc, self.msg = loc, msg


def _fmt_value(v: Any) -> str:
    if isinstance(v, float):
        return f"{v:g}"
    return str(v)


def _check_capabilities(model: ScenarioModel) -> None:
    """Each disturbance's ``requires`` must be among the plant's ``capabilities``."""
    plant_type = model.plant.type
    has = registry.get("plants", plant_type).capabilities
    places = [(("disturbances", i), d) for i, d in enumerate(model.disturbances)]
    places += [(("suite", c, lv, i), d) for c, levels in model.suite.items()
               for lv, ds in levels.items() for i, d in enumerate(ds)]  # fmt: skip
    for loc, d in places:
        missing = sorted(registry.get("disturbances", d.type).requires - has)
        if missing:
            raise _VariantError(
                (*loc, "type"),
                f"{d.type!r} needs the plant capability {', '.join(map(repr, missing))}, which "
                f"plant {plant_type!r} lacks (it has: {', '.join(sorted(has)) or 'none'})",
            )


def resolve_variants(model: ScenarioModel) -> list[Variant]:
    """Expand controller grids × the scenario grid into named variants.

    A variant is named by its grid point: ``haic eps=0.001 sigma_n=0.001``. Controller
    parameters are checked here by building the controller's frozen params dataclass, so
    an unknown name or an out-of-range value is reported at its line in the file.
    """
    sc_keys = list(model.grid)
    sc_points = list(itertools.product(*(model.grid[k] for k in sc_keys)))
    suite = [(c, lv, ds) for c, levels in model.suite.items() for lv, ds in levels.items()]
    suite = suite or [("", "", [])]
    variants: list[Variant] = []
    for ci, entry in enumerate(model.controllers):
        keys = list(entry.grid)
        for point in itertools.product(*(entry.grid[k] for k in keys)):
            values = {**entry.params, **dict(zip(keys, point, strict=True))}
            try:
                params = controller_params(entry.type, values, dt=model.dt)
            except (TypeError, ValueError) as err:
                bad = _bad_key(str(err), values)
                where = ("grid", bad) if bad in entry.grid else ("params", bad) if bad else ()
                raise _VariantError(("controllers", ci, *where), str(err)) from None
            for sp in sc_points:
                sections = {"sensor": model.sensor, "stop": model.stop, "plant": model.plant}
                for key, value in zip(sc_keys, sp, strict=True):
                    sec, _, field = key.partition(".")
                    try:
                        sections[sec] = type(sections[sec]).model_validate(
                            {**sections[sec].model_dump(), field: value}
                        )
                    except (ValidationError, ValueError) as err:
                        msg = err.errors()[0]["msg"] if isinstance(err, ValidationError) else err
                        raise _VariantError(("grid", key), str(msg)) from None
                label = entry.label or entry.type
                ctrl_parts = [label] + [
                    f"{k}={_fmt_value(v)}" for k, v in zip(keys, point, strict=True)
                ]
                parts = ctrl_parts + [
                    f"{k.rsplit('.', 1)[-1]}={_fmt_value(v)}"
                    for k, v in zip(sc_keys, sp, strict=True)
                ]
                for cls, level, extra in suite:
                    variants.append(
                        Variant(
                            name=" ".join(parts + ([f"{cls}:{level}"] if cls else [])),
                            controller=entry.type,
                            controller_name=" ".join(ctrl_parts),
                            params=params,
                            runs_every=entry.runs_every,
                            disturbances=tuple(model.disturbances) + tuple(extra),
                            disturbance=cls,
                            level=level,
                            plant=sections["plant"],
                            sensor=sections["sensor"],
                            stop=sections["stop"],
                        )
                    )
    names = [v.name for v in variants]
    dup = next((n for n in names if names.count(n) > 1), None)
    if dup:
        raise _VariantError(("controllers",), f"two variants are both named {dup!r}; give a label")
    return variants


def _bad_key(msg: str, values: dict) -> str | None:
    """The parameter an error message is about (messages start with ``name:`` or quote it)."""
    head = msg.split(":", 1)[0].strip()
    if head in values:
        return head
    for key in values:
        if f"'{key}'" in msg or f".{key} " in msg:
            return key
    return None
