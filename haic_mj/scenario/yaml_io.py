"""Reading a scenario file's YAML within bounds, and the line of every key.

:func:`read_text` reads a regular text file no larger than
:data:`~haic_mj.scenario.limits.MAX_FILE_BYTES` (not a directory, a FIFO, ``/dev/zero``
or binary data). :func:`parse` checks the document's nesting depth on the event stream
(before anything recursive runs), composes it, checks its size with aliases expanded and
its duplicate keys on the node graph — all before a Python object is built — and returns
the mapping with its line map.

Imports from the package: :mod:`haic_mj.scenario.errors` and
:mod:`haic_mj.scenario.limits`.
"""

from __future__ import annotations

import os
import stat
from pathlib import Path
from typing import Any

import yaml

from haic_mj.scenario.errors import ScenarioError, where
from haic_mj.scenario.limits import MAX_FILE_BYTES, MAX_YAML_DEPTH, MAX_YAML_NODES


class FileProblem(Exception):
    """Why a file cannot be read as a scenario, in words (the caller names the file)."""


def read_text(path: Path) -> str:
    """The text of a regular UTF-8 text file of at most ``MAX_FILE_BYTES``.

    Raises:
        FileNotFoundError: no such file.
        FileProblem: anything else that makes it no scenario text.
    """
    try:
        st = os.stat(path)
        if stat.S_ISDIR(st.st_mode):
            raise FileProblem("it is a directory, not a scenario file")
        if not stat.S_ISREG(st.st_mode):
            raise FileProblem("it is not a regular file (a device, FIFO or socket)")
        if st.st_size > MAX_FILE_BYTES:
            raise FileProblem(f"it is {st.st_size} bytes; at most {MAX_FILE_BYTES} are allowed")
        with open(path, "rb") as f:
            data = f.read(MAX_FILE_BYTES + 1)
    except FileNotFoundError:
        raise
    except OSError as err:
        raise FileProblem(f"cannot read it ({err.strerror or err.__class__.__name__})") from None
    if len(data) > MAX_FILE_BYTES:
        raise FileProblem(f"it is over {MAX_FILE_BYTES} bytes, the most allowed")
    if b"\x00" in data:
        raise FileProblem("it is binary data, not YAML text")
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError:
        raise FileProblem("it is not UTF-8 text") from None


def parse(path: Path, text: str) -> tuple[dict, dict[tuple, int]]:
    """The file's top-level mapping and the line of every key in it.

    Raises:
        ScenarioError: malformed YAML, a document nested deeper than ``MAX_YAML_DEPTH``
            or larger than ``MAX_YAML_NODES`` with its aliases expanded, a duplicate key
            (naming both lines), or a top level that is not a mapping.
    """
    raw, root = load_checked(str(path), text)
    if raw is None or root is None:
        raise ScenarioError(f"{path}: empty scenario file; expected a mapping with at least "
                            f"'description', 'controllers' and 'starts'")  # fmt: skip
    if not isinstance(raw, dict):
        raise ScenarioError(
            f"{where(path, 1)}: top level must be a mapping of keys, got {type(raw).__name__}"
        )
    return raw, _lines(root)


def load_checked(label: str, text: str) -> tuple[Any, yaml.Node | None]:
    """One YAML document within the bounds, and its node graph; ``label`` starts errors.

    Raises:
        ScenarioError: as :func:`parse` (the top level may be anything here).
    """
    try:
        _check_depth(label, text)
        loader = yaml.SafeLoader(text)
        try:
            root = loader.get_single_node()
            if root is None:
                return None, None
            _check_graph(label, root)
            return loader.construct_document(root), root
        finally:
            loader.dispose()
    except yaml.YAMLError as err:
        mark = getattr(err, "problem_mark", None)
        line = mark.line + 1 if mark else None
        problem = getattr(err, "problem", None) or str(err).splitlines()[0]
        raise ScenarioError(f"{_at(label, line)}: malformed YAML: {problem}") from None
    except RecursionError:  # the bounds above should have caught it; never a traceback
        raise ScenarioError(f"{label}: nested too deeply") from None


def _check_depth(path: str, text: str) -> None:
    """Nesting depth from the event stream (PyYAML's composer recurses per level)."""
    depth = 0
    for event in yaml.parse(text, Loader=yaml.SafeLoader):
        if isinstance(event, yaml.CollectionStartEvent):
            depth += 1
            if depth > MAX_YAML_DEPTH:
                raise ScenarioError(
                    f"{_at(path, event.start_mark.line + 1)}: nested more than "
                    f"{MAX_YAML_DEPTH} mappings or lists deep; at most {MAX_YAML_DEPTH} allowed"
                )
        elif isinstance(event, yaml.CollectionEndEvent):
            depth -= 1


def _check_graph(path: str, root: yaml.Node) -> None:
    """Size with aliases expanded, depth through aliases, duplicate keys; no recursion
    deeper than ``MAX_YAML_DEPTH`` (each node is visited once, its expanded size kept)."""
    size: dict[int, int] = {}
    height: dict[int, int] = {}
    open_: set[int] = set()

    def visit(node: yaml.Node) -> None:
        key = id(node)
        if key in size:
            return
        if key in open_:
            raise ScenarioError(
                f"{_at(path, node.start_mark.line + 1)}: an alias refers to the node that "
                f"holds it (a recursive anchor); not allowed"
            )
        open_.add(key)
        children: list[yaml.Node] = []
        if isinstance(node, yaml.MappingNode):
            _check_duplicates(path, node)
            for k, v in node.value:
                children += [k, v]
        elif isinstance(node, yaml.SequenceNode):
            children = list(node.value)
        for child in children:
            visit(child)
        open_.discard(key)
        size[key] = 1 + sum(size[id(c)] for c in children)
        height[key] = 1 + max((height[id(c)] for c in children), default=0)
        at = _at(path, node.start_mark.line + 1)
        if size[key] > MAX_YAML_NODES:
            raise ScenarioError(
                f"{at}: {size[key]} YAML nodes once aliases are expanded; at most "
                f"{MAX_YAML_NODES} allowed"
            )
        if height[key] > MAX_YAML_DEPTH + 1:
            raise ScenarioError(
                f"{at}: nested more than {MAX_YAML_DEPTH} mappings or lists deep (aliases "
                f"expanded); at most {MAX_YAML_DEPTH} allowed"
            )

    visit(root)


def _check_duplicates(path: str, node: yaml.MappingNode) -> None:
    seen: dict[tuple[str, str], int] = {}
    for k, _ in node.value:
        if not isinstance(k, yaml.ScalarNode) or k.tag == "tag:yaml.org,2002:merge":
            continue
        ident = (k.tag, k.value)
        line = k.start_mark.line + 1
        if ident in seen:
            raise ScenarioError(
                f"{_at(path, line)}: {k.value}: duplicate key (lines {seen[ident]} and "
                f"{line}); each key may appear once in a mapping"
            )
        seen[ident] = line


def _lines(root: yaml.Node) -> dict[tuple, int]:
    """Map every key path of the document to its 1-based line (keys and list items)."""
    lines: dict[tuple, int] = {}
    stack: list[tuple[yaml.Node, tuple]] = [(root, ())]
    while stack:
        node, loc = stack.pop()
        lines.setdefault(loc, node.start_mark.line + 1)
        if isinstance(node, yaml.MappingNode):
            for key, value in node.value:
                sub = (*loc, key.value)
                lines[sub] = key.start_mark.line + 1
                stack.append((value, sub))
        elif isinstance(node, yaml.SequenceNode):
            stack += [(item, (*loc, i)) for i, item in enumerate(node.value)]
    return lines


def _at(label: str, line: int | None) -> str:
    """``file:line``; a ``--set`` value has no line of a file."""
    return label if label.startswith("--set") else where(label, line)
