"""Building blocks of parameter models, shared by the scenario schema and every component.

A component (controller, plant, disturbance) declares its parameters as one pydantic
model, and the scenario loader validates a file's values against it. This module gives
those models their common pieces: :data:`Num` (a finite number that may be written
``"pi/2"``), :data:`Pose`, the strict base :class:`StrictModel`, and :func:`describe`,
which lists a model's parameters with defaults and units for ``haic-mj components``.

A controller's parameters derive from :class:`ControllerParams`. Its field types
(:data:`Real`, :data:`Flag`) and rules (:func:`rule`, :func:`in_range`) declare each
range once, on the field, in the words a scenario error shows; a bad value is a
:class:`ParamError`, which carries the key as data.

Units are declared where the parameter is: ``Field(..., json_schema_extra={"unit": "m"})``;
a description comes from ``Field(description=...)`` or the class docstring's
``Attributes:`` section.
"""

from __future__ import annotations

import inspect
import re
import typing
from collections.abc import Callable
from dataclasses import dataclass
from typing import Annotated, Any

from pydantic import (
    AfterValidator,
    AllowInfNan,
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Field,
    ValidationError,
    ValidationInfo,
    model_validator,
)
from pydantic.json_schema import JsonDict

from haic_mj.expr import parse_number

# Bounds on parameter values (the README's "Bad input" lists them). Each is far beyond any
# physical value of its kind, and keeps an absurd one (1e300, a typo of an exponent) from
# reaching a simulation, where it would only overflow or hang mid-run.

#: Largest magnitude of any number in a scenario, in its SI unit.
NUM_MAX = 1e6
#: Largest controller gain or learning rate (κ_μ, κ_u, κ_r, polar's k), 1/s.
GAIN_MAX = 1e4
#: Largest precision (a diagonal entry of Π), or MPC cost weight.
PRECISION_MAX = 1e8
#: Largest threshold of a switch or a solver (HAIC's ε, m/s; MPC's tol).
THRESHOLD_MAX = 100.0
#: Largest speed limit, m/s or rad/s.
SPEED_MAX = 100.0
#: Largest friction coefficient (sliding friction of a floor, a patch, a caster).
FRICTION_MAX = 10.0
#: Largest force (N), impulse (N·s) or torque (N·m) a disturbance applies.
FORCE_MAX = 1e4
#: Largest noise variance a sensor fault adds, m² or rad² (1 m, 1 rad standard deviation).
NOISE_MAX = 1.0


def _bounded(value: float) -> float:
    if not -NUM_MAX <= value <= NUM_MAX:
        raise ValueError(f"{value:g} is out of range; allowed: -{NUM_MAX:g} to {NUM_MAX:g}")
    return value


#: A finite number no larger than :data:`NUM_MAX`: inf, nan and 1e300 would only fail
#: later, mid-run.
Num = Annotated[float, BeforeValidator(parse_number), AllowInfNan(False), AfterValidator(_bounded)]
Pose = tuple[Num, Num, Num]
#: The unit of a :data:`Pose` parameter (an offset, a goal, a bias), as ``Field`` declares it.
POSE_UNIT: JsonDict = {"unit": "m, m, rad"}


class StrictModel(BaseModel):
    """Frozen, and unknown keys are an error (a typo is never silently ignored).

    Numbers and booleans are kept apart: pydantic's lax mode would read YAML's ``true``
    as the number 1 (``timeout: true`` ran 1 s attempts) and ``1`` as ``true``.
    """

    model_config = ConfigDict(extra="forbid", frozen=True, strict=False)

    @model_validator(mode="before")
    @classmethod
    def _numbers_are_not_booleans(cls, data: Any) -> Any:
        """A bool given for a number (or a number for a bool) is handed on as text, so the
        field's own validation refuses it at its key, saying what it allows."""
        if not isinstance(data, dict):
            return data
        fixed = dict(data)
        for key, value in data.items():
            field = cls.model_fields.get(key) if isinstance(key, str) else None
            if field is None:
                continue
            annotation = field.annotation
            takes_bool = _mentions(annotation, bool) or _mentions(annotation, Any)
            if isinstance(value, bool) and not takes_bool:
                fixed[key] = str(value).lower()
            elif (
                _only_bool(annotation)
                and isinstance(value, int | float)
                and not isinstance(value, bool)
            ):
                fixed[key] = f"{NUMBER_FOR_BOOL}{value!r}"
        return fixed


#: How a number given for a bool is handed on to pydantic: as text, so that it is refused
#: (lax mode would take ``1`` as ``true``); error lines show the number again
#: (``scenario.errors.got``).
NUMBER_FOR_BOOL = "the number "


def _mentions(annotation: Any, kind: Any) -> bool:
    """Whether ``kind`` appears anywhere in ``annotation`` (unions, Annotated, tuples)."""
    if annotation is kind:
        return True
    return any(_mentions(a, kind) for a in typing.get_args(annotation))


def _only_bool(annotation: Any) -> bool:
    """``bool`` or ``bool | None``: a field that takes nothing but true and false."""
    args = [a for a in typing.get_args(annotation) if a is not type(None)]
    return annotation is bool or (bool(args) and all(a is bool for a in args))


@dataclass(frozen=True)
class ParamInfo:
    """One parameter of a component, as ``haic-mj components`` prints it."""

    name: str
    type: str
    default: Any
    unit: str
    doc: str


def describe(model: type[BaseModel]) -> list[ParamInfo]:
    """The parameters of a model, in declaration order (without ``type`` and ``T``, which
    a scenario sets elsewhere)."""
    docs = _attribute_docs(model)
    out: list[ParamInfo] = []
    for name, f in model.model_fields.items():
        if name in ("type", "T"):
            continue
        extra = f.json_schema_extra if isinstance(f.json_schema_extra, dict) else {}
        default: Any = None if f.is_required() else f.get_default(call_default_factory=True)
        out.append(
            ParamInfo(
                name,
                _type_name(f.annotation),
                "(required)" if f.is_required() else default,
                str(extra.get("unit", "")),
                f.description or docs.get(name, ""),
            )
        )
    return out


def _type_name(hint: Any) -> str:
    if hint is float:
        return "float"
    if isinstance(hint, type):
        return hint.__name__
    text = str(hint).replace("typing.", "")
    return re.sub(r"Annotated\[float, [^\]]*\]", "float", text)


def _attribute_docs(cls: type) -> dict[str, str]:
    """``name -> first sentence`` from the ``Attributes:`` sections of ``cls`` and its bases.

    An entry may continue on more deeply indented lines; the first sentence ends at the
    first ". " (or the entry's end).
    """
    out: dict[str, str] = {}
    for klass in reversed(cls.__mro__):
        doc = inspect.getdoc(klass) or ""
        if "Attributes:" not in doc:
            continue
        section = doc.split("Attributes:", 1)[1]
        entries = re.finditer(r"^ {4}(\w+): (.+(?:\n {6,}.+)*)", section, flags=re.MULTILINE)
        for m in entries:
            text = " ".join(line.strip() for line in m.group(2).splitlines())
            out[m.group(1)] = text.split(". ", 1)[0].rstrip(".") + "."
    return out


# ------------------------------------------------------------------------- controllers


class ParamError(ValueError):
    """A bad component parameter: ``key`` (None when no one key is to blame) and ``msg``.

    ``str(err)`` is ``key: msg``; the scenario loader reads the key from ``err.key`` to
    point at its line.
    """

    def __init__(self, key: str | None, msg: str) -> None:
        super().__init__(f"{key}: {msg}" if key else msg)
        self.key, self.msg = key, msg

    def __reduce__(self) -> tuple[type[ParamError], tuple[str | None, str]]:
        return ParamError, (self.key, self.msg)  # it may come back from a worker process

    @classmethod
    def first(cls, err: ValidationError, model: type[BaseModel]) -> ParamError:
        """The first problem pydantic found (an unknown key before a bad value), worded as
        a scenario error line says it."""
        errors = err.errors()
        extra = sorted(str(e["loc"][0]) for e in errors if e["type"] == "extra_forbidden")
        if extra:
            allowed = ", ".join(sorted(set(model.model_fields) - {"T"}))
            return cls(extra[0], f"unknown parameter; allowed: {allowed}")
        e = errors[0]
        key = str(e["loc"][0]) if e["loc"] else None
        if e["type"] == "value_error":
            return cls(key, e["msg"].removeprefix("Value error, "))
        return cls(key, f"{e['msg']} (got {e['input']!r})")


def parse_numbers(value: Any) -> Any:
    """:func:`~haic_mj.expr.parse_number`, element by element in a list (a list where one
    number goes is then refused as the list of numbers it is)."""
    return [parse_number(v) for v in value] if isinstance(value, list) else parse_number(value)


def _flag(value: Any) -> bool:
    if not isinstance(value, bool):  # pydantic's lax mode would read 1 as true
        raise ValueError(f"must be true or false, got {value!r}")
    return value


#: A controller's number: may be written ``"pi/2"``; its range is a :func:`rule` or
#: :func:`in_range` of its own (inf and nan are refused there, in its words).
Real = Annotated[float, BeforeValidator(parse_numbers)]
#: A controller's switch: ``true`` or ``false`` and nothing else.
Flag = Annotated[bool, BeforeValidator(_flag)]


def rule(test: Callable[[Any], bool], message: str) -> AfterValidator:
    """A check of a field's value: ``message`` (formatted with the field's ``name`` and
    ``value``) when ``test(value)`` is false. Declared on the field, in its ``Annotated``."""

    def run(value: Any, info: ValidationInfo) -> Any:
        if not test(value):
            raise ValueError(message.format(name=info.field_name, value=value))
        return value

    return AfterValidator(run)


def in_range(low: float, high: float, *, low_open: bool = False) -> AfterValidator:
    """The value lies in ``[low, high]`` (``(low, high]`` with ``low_open``)."""
    bracket = "(" if low_open else "["
    return rule(
        lambda x: (low < x if low_open else low <= x) and x <= high,
        f"must be in {bracket}{low:g}, {high:g}], got {{value!r}}",
    )


class ControllerParams(StrictModel):
    """Base of every controller's parameters: the control period ``T`` and strictness.

    ``T`` is the scenario's ``dt`` (:func:`haic_mj.registry.controller_params`
    sets it; a scenario may not). Numbers and booleans are kept apart by the field types
    (:data:`Real`, :data:`Flag`) in the controllers' own words, so the base's conversion
    to text is not needed here.

    Attributes:
        T: control period in seconds (forward-Euler step of beliefs and input).
    """

    T: Annotated[Real, rule(lambda x: x > 0, "must be > 0, got {value!r}")] = Field(
        0.1, json_schema_extra={"unit": "s"}
    )

    @model_validator(mode="before")
    @classmethod
    def _numbers_are_not_booleans(cls, data: Any) -> Any:
        return data  # Real and Flag refuse a bool for a number and a number for a bool
