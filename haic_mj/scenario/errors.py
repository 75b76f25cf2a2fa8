"""Scenario errors: one line naming the file, the line, the key and what is allowed.

Everything that goes wrong with a scenario becomes a :class:`ScenarioError` whose
``str()`` is that line; the CLI prints it and exits with code 2. This module turns
pydantic's validation errors into that line: it drops the union tags pydantic puts in an
error's location, lists a model's keys for an unknown one, and finds the file line (or
the ``--set``) of a key. It imports nothing from the rest of the package at run time (the
schema it reads is passed in), so every other scenario module may import it.
"""

from __future__ import annotations

import typing
from dataclasses import astuple
from pathlib import Path
from typing import TYPE_CHECKING, Any

import annotated_types as at
from pydantic import BaseModel

from haic_mj.params import NUMBER_FOR_BOOL

if TYPE_CHECKING:
    from pydantic_core import ErrorDetails

    from haic_mj.scenario.schema import Schema


class ScenarioError(ValueError):
    """A scenario that cannot be run; ``str(err)`` is the one-line message for the user.

    Characters that are not printable (a newline in a key or a value) are written as
    escapes, so the message stays one line whatever the file holds.
    """

    def __init__(self, msg: str) -> None:
        super().__init__(one_line(msg))


def one_line(text: str) -> str:
    """``text`` with every non-printable character escaped (``\\n``, ``\\x00``)."""
    if text.isprintable():
        return text
    return "".join(c if c.isprintable() else repr(c)[1:-1] for c in text)


class LocatedError(Exception):
    """An error at a key of the validated mapping, before its file and line are known.

    Raised where the scenario is resolved (variants, capabilities); the loader, which
    knows the file and its line map, turns it into a :class:`ScenarioError`.
    """

    def __init__(self, loc: tuple, msg: str):
        super().__init__(msg)
        self.loc, self.msg = loc, msg


# ----------------------------------------------------------------------------- where


def fmt_key(loc: tuple) -> str:
    """A key location as a user reads it: ``controllers[0].params.eps``."""
    out = ""
    for part in loc:
        out += f"[{part}]" if isinstance(part, int) else (f".{part}" if out else str(part))
    return out or "(top level)"


def where(path: Path | str, line: int | None) -> str:
    """``file:line``, or just ``file`` when the line is unknown."""
    return f"{path}:{line}" if line else f"{path}"


def locate(lines: dict[tuple, Any], loc: tuple) -> tuple[Any, tuple]:
    """The line of the deepest existing prefix of ``loc`` (missing keys: their parent's).

    A line is an ``int`` (of the file being loaded) or ``(file, line)`` for a key that
    came from an ``extends:`` base.
    """
    for n in range(len(loc), -1, -1):
        if tuple(loc[:n]) in lines:
            return lines[tuple(loc[:n])], tuple(loc[:n])
    return None, ()


def source(path: Path, lines: dict[tuple, Any], loc: tuple, overrides) -> str:
    """``file:line`` of the bad key (its base file's for an ``extends:`` key), or the
    ``--set`` that put it there (grid keys, ``grid.sensor.sigma_n``, included)."""
    dotted = ".".join(str(p) for p in loc)
    for item in reversed(list(overrides)):
        key = item.partition("=")[0]
        if not loc or dotted == key or dotted.startswith(f"{key}.") or key.startswith(f"{dotted}."):
            return f"{path}: --set {item}"
    line, _ = locate(lines, loc)
    if isinstance(line, tuple):
        return where(*line)
    return where(path, line)


def strip_key(msg: str, loc: tuple) -> str:
    """Drop a leading ``key: `` from ``msg`` when the line names that key already."""
    if loc and isinstance(loc[-1], str) and msg.startswith(f"{loc[-1]}: "):
        return msg[len(loc[-1]) + 2 :]
    return msg


# --------------------------------------------------------------------------- pydantic


def clean_loc(loc: tuple, schema: Schema) -> tuple:
    """Drop pydantic's union-tag and function-validator entries from an error location."""
    out: list = []
    for i, part in enumerate(loc):
        if i > 0 and loc[i - 1] in schema.union_fields and isinstance(part, str):
            continue  # the tag ('arc', 'poses', 'unicycle', 'mujoco')
        if _is_dist_tag(loc, i, schema):
            continue  # a list of tagged unions: disturbances[0].kidnap.offset, suite ...[0]
        if isinstance(part, str) and "[" in part:
            continue  # 'function-after[...]' and similar
        out.append(part)
    return tuple(out)


def _is_dist_tag(loc: tuple, i: int, schema: Schema) -> bool:
    """Whether ``loc[i]`` is the tag pydantic puts after a disturbance list's index
    (``disturbances, 0, kidnap`` or ``suite, class, level, 0, kidnap``), not a key that is
    named like one (a friction patch's ``friction``)."""
    part = loc[i]
    if not (isinstance(part, str) and part in schema.dist_tags and i >= 2):
        return False
    if not isinstance(loc[i - 1], int):
        return False
    return loc[i - 2] == "disturbances" or (i == 4 and loc[0] == "suite")


def describe(err: ErrorDetails) -> str:
    """One pydantic error's message, with what the file holds when the value has the
    wrong type: ``Input should be a valid number (got [1])``.

    Pydantic says what a key allows but not what it got, and a user who wrote ``[1]``
    where a number goes needs to see both to find the mistake. Every place that turns a
    pydantic error into a scenario error words it through here, so no path forgets it.
    """
    msg = err["msg"]
    for prefix in ("Value error, ", "Assertion failed, "):
        msg = msg.removeprefix(prefix)
    if _wrong_type(err["type"]) and "(got " not in msg:
        msg += f" (got {got(err.get('input'))})"
    return msg


def got(value: Any) -> str:
    """A value as the file wrote it: its ``repr``, cut short when it is long.

    ``params.StrictModel`` hands a number given for a bool on as text
    (:data:`~haic_mj.params.NUMBER_FOR_BOOL`, so that pydantic refuses it); that is shown
    as the number the file holds.
    """
    if isinstance(value, str) and value.startswith(NUMBER_FOR_BOOL):
        return value.removeprefix(NUMBER_FOR_BOOL)
    text = repr(value)
    return text if len(text) <= _GOT_CHARS else text[: _GOT_CHARS - 3] + "..."


_GOT_CHARS = 60  # a whole section given where a number goes stays a readable line


def _wrong_type(kind: str) -> bool:
    """Whether a pydantic error type says the value has the wrong type or form (``float_type``,
    ``int_parsing``, ``int_from_float``, ``literal_error``), not a wrong number or key."""
    return kind.endswith(("_type", "_parsing")) or kind in _TYPE_ERRORS


_TYPE_ERRORS = ("int_from_float", "literal_error", "enum", "is_instance_of")


def pydantic_message(err: ErrorDetails, loc: tuple, raw_loc: tuple, schema: Schema) -> str:
    """What is wrong, in words, for one pydantic error at the cleaned location ``loc``."""
    msg = strip_key(describe(err), loc)
    # The model that holds the key: the union member it is in, else the schema's model.
    model = _tagged_model(raw_loc, schema) or _descend(schema.model, loc[:-1])
    if err["type"] == "extra_forbidden":
        allowed = f"; allowed: {', '.join(_keys(model))}" if model else ""
        return f"unknown key{allowed}"
    if err["type"] in ("missing", "too_short", "too_long") and loc and isinstance(loc[-1], int):
        return "a pose needs exactly 3 numbers [x, y, theta]"
    if err["type"] in _BOUND_ERRORS:
        bounds = _bounds(model, loc[-1]) if model and loc and isinstance(loc[-1], str) else None
        value = f" (got {got(err.get('input'))})"
        return f"{msg}; allowed: {bounds}{value}" if bounds else f"{msg}{value}"
    if err["type"] == "missing":
        return "required key is missing"
    if err["type"] == "union_tag_invalid":
        return f"unknown type {err.get('input', {}).get('type')!r}; allowed: " + (
            msg.split("expected tags: ", 1)[-1].rstrip(")")
        )
    if err["type"] == "union_tag_not_found":
        return "needs a 'type' key; " + msg.split("expected tags: ", 1)[-1].rstrip(")")
    return msg


_BOUND_ERRORS = ("greater_than", "greater_than_equal", "less_than", "less_than_equal")


def _bounds(model: type[BaseModel], name: str) -> str | None:
    """A field's allowed range from its ``Field(ge=, le=, ...)``: ``0.0001 to 1``."""
    field = model.model_fields.get(name)
    if field is None:
        return None
    parts = []
    for kind, op in _BOUND_OPS:  # the low end first
        found = [astuple(m)[0] for m in field.metadata if isinstance(m, kind)]
        parts += [f"{op} {found[-1]:g}"] if found else []
    return " and ".join(parts) or None


_BOUND_OPS = ((at.Ge, ">="), (at.Gt, ">"), (at.Le, "<="), (at.Lt, "<"))


def _descend(model: type[BaseModel] | None, parts: tuple) -> type[BaseModel] | None:
    """The model that ``parts`` (keys, list indices) lead to from ``model``."""
    for part in parts:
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
    """The first pydantic model in a field's annotation (``X | None``, ``list[X]`` ...)."""
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return annotation
    for arg in typing.get_args(annotation):
        found = _model_in(arg)
        if found is not None:
            return found
    return None


def _tagged_model(raw_loc: tuple, schema: Schema) -> type[BaseModel] | None:
    """The union member an error is in, from the tag pydantic put in its location.

    A tag follows a union field (``plant``, ``starts``) or a list index (disturbances); a
    key merely named like a tag (the ``sensor`` section, not the ``sensor`` disturbance)
    is not one.
    """
    for i in range(len(raw_loc) - 2, 0, -1):
        part = raw_loc[i]
        if not (isinstance(part, str) and part in schema.tagged):
            continue
        if raw_loc[i - 1] in schema.union_fields or _is_dist_tag(raw_loc, i, schema):
            return _descend(schema.tagged[part], raw_loc[i + 1 : -1])
    return None


def _keys(model: type[BaseModel]) -> list[str]:
    """A model's keys as a user writes them: ``type`` first."""
    keys = list(model.model_fields)
    return ["type", *(k for k in keys if k != "type")] if "type" in keys else keys
