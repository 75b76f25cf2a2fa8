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
import copyreg
import os
from pathlib import Path
from typing import Any

from pydantic import ValidationError

from haic_mj.data import SCENARIO_DIR
from haic_mj.scenario.errors import (
    LocatedError,
    ScenarioError,
    clean_loc,
    fmt_key,
    got,
    pydantic_message,
    source,
    strip_key,
    where,
)
from haic_mj.scenario.limits import MAX_EXTENDS, MAX_SET_CHARS, safe_name
from haic_mj.scenario.schema import ScenarioModel, Schema, schema_for
from haic_mj.scenario.tasks import at_one_end, drawn_entries
from haic_mj.scenario.variants import Scenario, check_capabilities, check_names, resolve_variants
from haic_mj.scenario.yaml_io import FileProblem, load_checked, parse, read_text

Overrides = list[str] | tuple[str, ...]


def _reduce(scenario: Scenario) -> tuple:
    """How a scenario is pickled: the schema's component models are built per process
    (plugins, dotted paths), so it travels to a worker as its mapping and is validated
    again there. Registered here, where every scenario is made, so that the scenario
    module need not import the loader back."""
    return (from_mapping, (scenario.raw, scenario.path))


copyreg.pickle(Scenario, _reduce)


def load_scenario(path: str | Path, overrides: Overrides = ()) -> Scenario:
    """Read, override (``--set key=value``), validate and resolve a scenario file.

    Raises:
        ScenarioError: with a one-line message naming file, line, key and what is allowed.
    """
    path = Path(path)
    text = _read(path)
    raw, lines = parse(path, text)
    raw = _extend(path, raw, lines, seen=(path.resolve(),))
    for item in overrides:
        apply_override(raw, item)
    if raw.get("name") is None:  # a file's name may be anything: made safe, not refused
        raw["name"] = safe_name(path.stem)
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

    try:
        schema = schema_for(raw)
        drawn = drawn_entries(raw)
    except LocatedError as err:
        raise error(err.loc, err.msg) from None
    if drawn:  # every draw lies between the ends, and a component's ranges are intervals
        _validate(schema, at_one_end(raw, drawn, 1), error)
        model = _validate(schema, at_one_end(raw, drawn, 0), error)
    else:
        model = _validate(schema, raw, error)
    try:
        check_names(model)
        check_capabilities(model)
        variants = resolve_variants(model, drawn)
    except LocatedError as err:
        raise error(err.loc, strip_key(err.msg, err.loc)) from None
    return Scenario(
        path=Path(path) if path is not None else None,
        model=model,
        variants=tuple(variants),
        raw=raw,
        drawn=drawn,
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

#: Where a key was written: a line of the file being loaded, or ``(base file, line)`` for a
#: key that came from an ``extends:`` base.
Lines = dict[tuple, "int | tuple[Path, int]"]


def _read(path: Path) -> str:
    try:
        return read_text(path)
    except FileNotFoundError:
        raise ScenarioError(f"{path}: no such scenario file") from None
    except FileProblem as err:
        raise ScenarioError(f"{path}: cannot be read as a scenario: {err}") from None


def _extend(path: Path, raw: dict, lines: dict, seen: tuple) -> dict:
    """Resolve ``extends: base.yaml``: this file's keys deep-merged over the base's.

    Mappings merge key by key; anything else (lists included) replaces the base value.
    The path is relative to the extending file; when no such file exists there, a
    shipped scenario of that name (``thesis_arena`` or ``thesis_arena.yaml``) is used.
    The base's keys keep their own file and line in ``lines`` (updated in place).
    """
    base_name = raw.pop("extends", None)
    if base_name is None:
        return raw
    at = where(path, lines.get(("extends",)))  # a key of this file: its line is a number
    if not isinstance(base_name, str) or not base_name.strip():
        raise ScenarioError(
            f"{at}: extends: must be the path of another scenario file (got {got(base_name)})"
        )
    if len(seen) > MAX_EXTENDS:
        raise ScenarioError(f"{at}: extends: more than {MAX_EXTENDS} files deep")
    base_path = _base_path(path, base_name)
    if base_path in seen:
        raise ScenarioError(f"{at}: extends: {base_name} extends this file again (a cycle)")
    try:
        base_text = read_text(base_path)
    except FileNotFoundError:
        raise ScenarioError(
            f"{at}: extends: {base_name}: no such file (tried {base_path}) and no shipped "
            f"scenario of that name"
        ) from None
    except FileProblem as err:
        raise ScenarioError(f"{at}: extends: {base_name} ({base_path}): {err}") from None
    base, base_lines = parse(base_path, base_text)
    base = _extend(base_path, base, base_lines, (*seen, base_path))
    merged = _deep_merge(base, raw)
    for loc, line in base_lines.items():
        if loc and loc[0] != "extends" and _from_base(raw, loc):
            lines[loc] = line if isinstance(line, tuple) else (base_path, line)
    return merged


def _base_path(path: Path, base_name: str) -> Path:
    """The ``extends:`` target beside the extending file, else a shipped scenario."""
    beside = (path.parent / base_name).resolve()
    if beside.exists() or "/" in base_name or os.sep in base_name:
        return beside
    stem = base_name[: -len(".yaml")] if base_name.endswith(".yaml") else base_name
    shipped = SCENARIO_DIR / f"{stem}.yaml"
    return shipped.resolve() if shipped.is_file() else beside


def _from_base(raw: dict, loc: tuple) -> bool:
    """True when the merged value at ``loc`` is the base's (the extending file did not
    set it, nor replace a list or value above it)."""
    node: Any = raw
    for part in loc:
        if not isinstance(node, dict):
            return False
        if part not in node:
            return True
        node = node[part]
    return False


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
        ScenarioError: no ``=``, a value that is not YAML (or too large, as a file's),
            or a path through something that is not a mapping or a list.
    """
    key, sep, value = item.partition("=")
    if not sep or not key:
        raise ScenarioError(f"--set {item!r}: expected key=value, e.g. stop.timeout=50")
    if len(item) > MAX_SET_CHARS:
        raise ScenarioError(f"--set {item[:40]!r}...: {len(item)} characters; at most "
                            f"{MAX_SET_CHARS} allowed")  # fmt: skip
    parts = key.split(".")
    if any(not p for p in parts):
        raise ScenarioError(f"--set {item!r}: {key!r} has an empty part; write a.b.c=value")
    label = repr(item) if len(item) <= 80 else repr(item[:60]) + "..."
    parsed, _ = load_checked(f"--set {label}", value)
    parts = _split_key(raw, parts)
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


def _index(part: str) -> int | None:
    """``part`` as a list index: ASCII digits only (``int('²')`` fails, ``'٣'`` is 3)."""
    return int(part) if part.isascii() and part.isdigit() else None


#: Mappings whose keys are dotted paths themselves (``grid: {plant.timestep: ...}``).
DOTTED_KEYS = (["grid"], ["design", "keys"])


def _split_key(raw: Any, parts: list[str]) -> list[str]:
    """Group dotted parts into keys, preferring the longest key that exists.

    So ``grid.plant.wheel_frictionloss`` addresses the grid key ``plant.wheel_frictionloss``
    (everything after ``grid``, or after ``design.keys``, is one key, existing or new).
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
        if any(out[-len(m) :] == m for m in DOTTED_KEYS) and j < len(parts):
            return [*out, ".".join(parts[j:])]
        node = _child(node, key) if isinstance(node, dict | list) else None
        i = j
    return out


def _child(node: Any, part: str) -> Any:
    if isinstance(node, list):
        index = _index(part)
        return node[index] if index is not None and index < len(node) else None
    return node.get(part)


def _assign(node: Any, part: str, value: Any, item: str) -> None:
    if isinstance(node, list):
        index = _index(part)
        if index is None or index >= len(node):
            raise ScenarioError(
                f"--set {item!r}: {part!r} is not an index of that list (0 to {len(node) - 1})"
            )
        node[index] = value
    else:
        node[part] = value
