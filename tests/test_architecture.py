"""The package's structure, checked: no import cycle (not even through an import inside a
function), few imports inside functions, leaf modules, module sizes, folder docstrings,
and no reference to files outside the repository.

The import graph is read from the source with :mod:`ast`, without importing anything:

* a node is a module of :mod:`haic_mj` (a package is its ``__init__.py``);
* an edge ``a -> b`` is an import of ``b`` that runs when ``a`` is imported: a statement
  in ``a``'s module body or a class body, at any depth of ``if``/``try``/``with``, but not
  under ``if TYPE_CHECKING:`` (annotations only); with ``deferred`` also one inside a
  function or a lambda, which runs when it is called. A cycle is refused in both graphs:
  an import inside a function hides a cycle from ``import`` but not from the reader, who
  meets it at run time. Such imports are kept for what is slow to import and not always
  needed (the Rerun SDK, matplotlib, scipy.stats) and counted (:data:`MAX_DEFERRED`);
* ``from haic_mj.x import y`` is an edge to the module ``haic_mj.x.y`` when there is one,
  else to ``haic_mj.x``; relative imports are resolved the same way;
* a submodule does not get an edge to its parent package for being inside it (Python
  imports the parent first, but that is no cycle unless the parent imports the child and
  the child imports something from the parent explicitly — which is an edge here).

The leaves (``expr``, ``frames``, ``params``, ``signals``; docs/architecture.md) may be
imported by every module, so they import nothing of :mod:`haic_mj` but each other — not
even inside a function.
"""

from __future__ import annotations

import ast
import subprocess
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
PACKAGE = REPO / "haic_mj"
LEAVES = ("haic_mj.expr", "haic_mj.frames", "haic_mj.params", "haic_mj.signals")
#: A soft cap on a module's length: beyond it a module usually holds two concerns.
MAX_LINES = 600
#: The most imports inside functions, over the whole package.
MAX_DEFERRED = 15
#: Paths outside the repository that nothing in it may mention (spelled in pieces so that
#: this file does not mention them itself).
OUTSIDE = ("../" + "shared", "shared/" + "SPEC.md", "DESIGN" + ".md")


def _modules() -> dict[str, Path]:
    """Every module of the package by dotted name; a package is its ``__init__.py``."""
    out = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        parts = path.relative_to(REPO).with_suffix("").parts
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = path
    return out


MODULES = _modules()


def _is_type_checking(node: ast.If) -> bool:
    test = node.test
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING"
    )


def _import_nodes(tree: ast.AST, deferred: bool) -> list[ast.Import | ast.ImportFrom]:
    """The import statements of a module; with ``deferred``, those in functions too."""
    found: list[ast.Import | ast.ImportFrom] = []

    def walk(node: ast.AST) -> None:
        for child in ast.iter_child_nodes(node):
            if isinstance(child, ast.Import | ast.ImportFrom):
                found.append(child)
            elif isinstance(child, ast.FunctionDef | ast.AsyncFunctionDef | ast.Lambda):
                if deferred:
                    walk(child)
            elif isinstance(child, ast.If) and _is_type_checking(child):
                walk(ast.Module(body=child.orelse, type_ignores=[]))
            else:
                walk(child)

    walk(tree)
    return found


def _targets(module: str, node: ast.Import | ast.ImportFrom) -> set[str]:
    """The :mod:`haic_mj` modules one import statement imports."""
    if isinstance(node, ast.Import):
        names = [alias.name for alias in node.names]
        return {_deepest_module(n) for n in names if n.split(".")[0] == "haic_mj"}
    base = node.module or ""
    if node.level:
        is_pkg = MODULES[module].name == "__init__.py"
        anchor = module.split(".")[: len(module.split(".")) - node.level + is_pkg]
        base = ".".join([*anchor, *([base] if base else [])])
    if base.split(".")[0] != "haic_mj":
        return set()
    return {_deepest_module(f"{base}.{alias.name}") for alias in node.names}


def _deepest_module(name: str) -> str:
    """The longest prefix of a dotted name that is a module of the package."""
    parts = name.split(".")
    for n in range(len(parts), 0, -1):
        candidate = ".".join(parts[:n])
        if candidate in MODULES:
            return candidate
    raise AssertionError(f"{name!r} is not a module of haic_mj")


def import_graph(deferred: bool = False) -> dict[str, set[str]]:
    """``module -> modules it imports`` (see the module docstring for what counts)."""
    graph = {}
    for module, path in MODULES.items():
        tree = ast.parse(path.read_text(), filename=str(path))
        edges = set().union(*(_targets(module, n) for n in _import_nodes(tree, deferred)))
        graph[module] = edges - {module}
    return graph


def find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One cycle of the graph as ``[a, b, ..., a]``, or None (an iterative DFS)."""
    done: set[str] = set()
    for root in sorted(graph):
        if root in done:
            continue
        path, stack = [root], [iter(sorted(graph[root]))]
        while stack:
            nxt = next(stack[-1], None)
            if nxt is None:  # every import of path[-1] explored: no cycle through it
                done.add(path.pop())
                stack.pop()
            elif nxt in path:
                return [*path[path.index(nxt) :], nxt]
            elif nxt not in done:
                path.append(nxt)
                stack.append(iter(sorted(graph.get(nxt, ()))))
    return None


def test_the_cycle_finder_finds_cycles():
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": set()}) is None
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert find_cycle({"a": {"b", "c"}, "b": {"c"}, "c": {"d"}, "d": {"b"}}) == [
        "b", "c", "d", "b"
    ]  # fmt: skip
    assert find_cycle({"a": {"a"}}) == ["a", "a"]


def test_the_graph_sees_the_imports_that_run_at_import_time():
    graph = import_graph()
    assert "haic_mj.registry" in graph["haic_mj.scenario.schema"]
    # The CLI imports the Rerun viewer code inside the command that streams: no edge at
    # import time, an edge counting functions.
    assert "haic_mj.viz.live" not in graph["haic_mj.cli"]
    assert "haic_mj.viz.live" in import_graph(deferred=True)["haic_mj.cli"]
    # errors.py reads the schema's type only under TYPE_CHECKING.
    assert "haic_mj.scenario.schema" not in graph["haic_mj.scenario.errors"]


@pytest.mark.parametrize("deferred", [False, True], ids=["at import", "counting functions"])
def test_no_import_cycle_in_haic_mj(deferred):
    cycle = find_cycle(import_graph(deferred))
    assert cycle is None, "import cycle: " + " -> ".join(cycle or [])


def test_few_imports_inside_functions():
    found = {}
    for module, path in MODULES.items():
        tree = ast.parse(path.read_text(), filename=str(path))
        n = len(_import_nodes(tree, deferred=True)) - len(_import_nodes(tree, deferred=False))
        if n:
            found[module] = n
    assert sum(found.values()) <= MAX_DEFERRED, f"imports inside functions: {found}"


@pytest.mark.parametrize("leaf", LEAVES)
def test_leaf_modules_import_nothing_of_haic_mj_but_leaves(leaf):
    imported = import_graph(deferred=True)[leaf]
    assert imported <= set(LEAVES), f"{leaf} imports {sorted(imported - set(LEAVES))}"


def test_no_module_longer_than_the_soft_cap():
    lengths = {m: len(p.read_text().splitlines()) for m, p in MODULES.items()}
    offenders = {m: n for m, n in sorted(lengths.items()) if n > MAX_LINES}
    assert not offenders, f"modules over {MAX_LINES} lines: {offenders}"


@pytest.mark.parametrize(
    "package", sorted(m for m, p in MODULES.items() if p.name == "__init__.py")
)
def test_each_package_says_what_lives_there_and_what_it_may_import(package):
    doc = ast.get_docstring(ast.parse(MODULES[package].read_text()))
    assert doc, f"{package}/__init__.py has no docstring"
    assert len(doc.strip().splitlines()) > 1, f"{package}: a one-line docstring says too little"
    assert "import" in doc, f"{package}: the docstring does not say what it may import"


def _tracked_files() -> list[Path]:
    try:
        out = subprocess.run(
            ["git", "ls-files", "-z"], cwd=REPO, capture_output=True, check=True, text=True
        ).stdout
    except (OSError, subprocess.CalledProcessError):
        pytest.skip("not a git checkout")
    return [REPO / name for name in out.split("\0") if name]


def test_nothing_refers_to_files_outside_the_repository():
    found = []
    for path in _tracked_files():
        try:
            text = path.read_text()
        except (OSError, UnicodeDecodeError):
            continue  # a binary file (a mesh, an image)
        for n, line in enumerate(text.splitlines(), 1):
            found += [f"{path.relative_to(REPO)}:{n}: {s}" for s in OUTSIDE if s in line]
    assert not found, "references to files outside the repository:\n" + "\n".join(found)
