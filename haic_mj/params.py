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

from pydantic import AllowInfNan, BaseModel, BeforeValidator, ConfigDict

from haic_mj.expr import parse_number

#: A finite number: inf and nan would only fail later, mid-run.
Num = Annotated[float, BeforeValidator(parse_number), AllowInfNan(False)]
Pose = tuple[Num, Num, Num]


class StrictModel(BaseModel):
    """Frozen, and unknown keys are an error (a typo is never silently ignored)."""

    model_config = ConfigDict(extra="forbid", frozen=True, strict=False)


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
