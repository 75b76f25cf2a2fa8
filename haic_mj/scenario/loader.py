"""Reading a scenario: YAML text → mapping → validated :class:`Scenario`.

:func:`load_scenario` reads the file, keeps a map of every key's line (so an error can
name it), merges ``extends: base.yaml``, applies the ``--set key=value`` overrides and
hands the mapping to :func:`from_mapping`, which validates it against the schema for the
components it names and resolves its variants. A mapping from Python code enters at
:func:`from_mapping` directly.

Imports from the package: :mod:`haic_mj.scenario.errors`, :mod:`haic_mj.scenario.schema`
and :mod:`haic_mj.scenario.variants`; nothing imports this module at load time.
"""

from __future__ import annotations

import copy
from pathlib import Path
from typing import Any

import yaml
from pydantic import ValidationError

from haic_mj.scenario.errors import (
    LocatedError,
    ScenarioError,
    clean_loc,
    fmt_key,
    pydantic_message,
    source,
    strip_key,
    where,
)
from haic_mj.scenario.schema import ScenarioModel, Schema, schema_for
from haic_mj.scenario.variants import Scenario, check_capabilities, resolve_variants

Overrides = list[str] | tuple[str, ...]


def load_scenario(path: str | Path, overrides: Overrides = ()) -> Scenario:
    """Read, override (``--set key=value``), validate and resolve a scenario file.

    Raises:
        ScenarioError: with a one-line message naming file, line, key and what is allowed.
    """
    path = Path(path)
    text = _read(path)
    raw, lines = _parse(path, text)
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
    overrides: Overrides = (),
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

    def error(loc: tuple, msg: str) -> ScenarioError:
        return ScenarioError(f"{source(where_path, lines, loc, overrides)}: {fmt_key(loc)}: {msg}")

    schema = schema_for(raw, lambda loc: source(where_path, lines, loc, overrides))
    model = _validate(schema, raw, error)
    try:
        check_capabilities(model)
        variants = resolve_variants(model)
    except LocatedError as err:
        raise error(err.loc, strip_key(err.msg, err.loc)) from None
    return Scenario(
        path=Path(path) if path is not None else None,
        model=model,
        variants=tuple(variants),
        raw=raw,
    )


def _validate(schema: Schema, raw: dict, error) -> ScenarioModel:
    """The mapping as the schema's model; the first pydantic error, located, if it fails."""
    try:
        return schema.model.model_validate(raw)
    except ValidationError as exc:
        err = exc.errors()[0]
        loc = clean_loc(tuple(err["loc"]), schema)
        raise error(loc, pydantic_message(err, loc, tuple(err["loc"]), schema)) from None


# ------------------------------------------------------------------------------- YAML


def _read(path: Path) -> str:
    try:
        return path.read_text()
    except FileNotFoundError:
        raise ScenarioError(f"{path}: no such scenario file") from None
    except (IsADirectoryError, PermissionError, UnicodeDecodeError) as err:
        raise ScenarioError(
            f"{path}: cannot read scenario file ({err.__class__.__name__})"
        ) from None


def _parse(path: Path, text: str) -> tuple[dict, dict[tuple, int]]:
    """The file's top-level mapping and the line of every key in it."""
    try:
        raw = yaml.safe_load(text)
        lines = line_map(text)
    except yaml.YAMLError as err:
        mark = getattr(err, "problem_mark", None)
        line = mark.line + 1 if mark else None
        problem = getattr(err, "problem", None) or str(err).splitlines()[0]
        raise ScenarioError(f"{where(path, line)}: malformed YAML: {problem}") from None
    if raw is None:
        raise ScenarioError(f"{path}: empty scenario file; expected a mapping with at least "
                            f"'description', 'controllers' and 'starts'")  # fmt: skip
    if not isinstance(raw, dict):
        raise ScenarioError(
            f"{where(path, 1)}: top level must be a mapping of keys, got {type(raw).__name__}"
        )
    return raw, lines


def line_map(text: str) -> dict[tuple, int]:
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


def _extend(path: Path, raw: dict, lines: dict, seen: tuple) -> dict:
    """Resolve ``extends: base.yaml``: this file's keys deep-merged over the base's.

    Mappings merge key by key; anything else (lists included) replaces the base value.
    The path is relative to the extending file.
    """
    base_name = raw.pop("extends", None)
    if base_name is None:
        return raw
    at = where(path, lines.get(("extends",)))
    if not isinstance(base_name, str):
        raise ScenarioError(f"{at}: extends: must be the path of another scenario file")
    base_path = (path.parent / base_name).resolve()
    if base_path in seen:
        raise ScenarioError(f"{at}: extends: {base_name} extends this file again (a cycle)")
    try:
        base_text = base_path.read_text()
        base = yaml.safe_load(base_text)
    except (OSError, yaml.YAMLError) as err:
        raise ScenarioError(
            f"{at}: extends: cannot read {base_name} ({err.__class__.__name__})"
        ) from None
    if not isinstance(base, dict):
        raise ScenarioError(f"{at}: extends: {base_name} is not a scenario mapping")
    base = _extend(base_path, base, line_map(base_text), (*seen, base_path))
    return _deep_merge(base, raw)


def _deep_merge(base: dict, over: dict) -> dict:
    out = dict(base)
    for key, value in over.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = _deep_merge(out[key], value)
        else:
            out[key] = value
    return out


# ------------------------------------------------------------------------------ --set


def apply_override(raw: dict, item: str) -> None:
    """Apply one ``--set key.path=value`` (value parsed as YAML) to the raw mapping.

    List items are addressed by index: ``controllers.0.grid.eps=[0.05]``.

    Raises:
        ScenarioError: no ``=``, a value that is not YAML, or a path through something
            that is not a mapping or a list.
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
