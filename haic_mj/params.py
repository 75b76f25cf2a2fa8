"""Building blocks of parameter models, shared by the scenario schema and every component.

A component (controller, plant, disturbance) declares its parameters as one model —
a pydantic model, or for controllers a frozen dataclass — and the scenario loader
validates a file's values against it. This module gives those models their common
pieces: :data:`Num` (a finite number that may be written ``"pi/2"``), :data:`Pose`, the
strict base :class:`StrictModel`, and :func:`describe`, which lists a model's parameters
with defaults and units for ``haic-mj components``.

Units are declared where the parameter is: ``Field(..., json_schema_extra={"unit": "m"})``
on a pydantic field, ``field(default=..., metadata={"unit": "m/s"})`` on a dataclass
field; a description comes from ``Field(description=...)`` or the class docstring's
``Attributes:`` section.
"""

from __future__ import annotations

import dataclasses
import inspect
import re
import typing
from dataclasses import dataclass
from typing import Annotated, Any

from pydantic import (
    AfterValidator,
    AllowInfNan,
    BaseModel,
    BeforeValidator,
    ConfigDict,
    model_validator,
)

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


def check_range(name: str, value: Any, low: float, high: float, *, low_open: bool = False) -> None:
    """Refuse a parameter outside ``[low, high]`` (``(low, high]`` with ``low_open``).

    For the controllers' dataclass parameters, whose ``__post_init__`` calls it.

    Raises:
        ValueError: ``name: must be in [low, high], got value``.
    """
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name}: must be a number, got {value!r}") from None
    ok = (low < x if low_open else low <= x) and x <= high
    if not ok:
        bracket = "(" if low_open else "["
        raise ValueError(f"{name}: must be in {bracket}{low:g}, {high:g}], got {value!r}")


#: A finite number no larger than :data:`NUM_MAX`: inf, nan and 1e300 would only fail
#: later, mid-run.
Num = Annotated[float, BeforeValidator(parse_number), AllowInfNan(False), AfterValidator(_bounded)]
Pose = tuple[Num, Num, Num]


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


def describe(model: type) -> list[ParamInfo]:
    """The parameters of a pydantic model or a dataclass, in declaration order."""
    docs = _attribute_docs(model)
    out: list[ParamInfo] = []
    if isinstance(model, type) and issubclass(model, BaseModel):
        for name, f in model.model_fields.items():
            if name == "type":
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
    if dataclasses.is_dataclass(model):
        hints = typing.get_type_hints(model)
        for fld in dataclasses.fields(model):
            if fld.name == "T" or not fld.init:
                continue
            if fld.default is not dataclasses.MISSING:
                default = fld.default
            elif fld.default_factory is not dataclasses.MISSING:
                default = fld.default_factory()
            else:
                default = "(required)"
            out.append(
                ParamInfo(
                    fld.name,
                    _type_name(hints.get(fld.name, fld.type)),
                    default,
                    str(fld.metadata.get("unit", "")),
                    str(fld.metadata.get("doc", "")) or docs.get(fld.name, ""),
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
    for klass in reversed(getattr(cls, "__mro__", (cls,))):
        doc = inspect.getdoc(klass) or ""
        if "Attributes:" not in doc:
            continue
        section = doc.split("Attributes:", 1)[1]
        entries = re.finditer(r"^ {4}(\w+): (.+(?:\n {6,}.+)*)", section, flags=re.MULTILINE)
        for m in entries:
            text = " ".join(line.strip() for line in m.group(2).splitlines())
            out[m.group(1)] = text.split(". ", 1)[0].rstrip(".") + "."
    return out
