"""Property: a shipped scenario mutated at random is either a valid scenario or refused
with a :class:`ScenarioError` — never another exception, and through the CLI never a
traceback (issue 13).

Mutations act on the parsed mapping (delete, duplicate or retype a key, swap two values,
a huge, infinite or NaN number, wrong nesting) or on the text (a line duplicated, which is
a duplicate key, or cut short). Most examples run :func:`load_scenario` in-process; a few
go through the CLI.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import hypothesis
import pytest
import yaml
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from haic_mj.api import shipped_scenarios
from haic_mj.scenario import ScenarioError, load_scenario
from tests.conftest import run_cli

SHIPPED = {p.name: p.read_text() for p in shipped_scenarios()}

WEIRD = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(min_value=-(10**30), max_value=10**30),
    st.sampled_from([math.inf, -math.inf, math.nan, 1e300, -1e300, 1e-300, 0.0, -0.0]),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=12),
    st.sampled_from(["pi/2", "sqrt(-1)", "1/0", "9**9**9", "", "~", "[1,", "{a: 1}", "²"]),
    st.lists(st.integers(-3, 3), max_size=4),
    st.dictionaries(st.sampled_from(["type", "a", "sigma_n", "eps"]), st.integers(), max_size=2),
)


def _paths(node: Any, prefix: tuple = ()) -> list[tuple]:
    """Every key path in a nested mapping/list (the root excluded)."""
    out = []
    items = (
        node.items()
        if isinstance(node, dict)
        else enumerate(node)
        if isinstance(node, list)
        else ()
    )
    for k, v in items:
        out.append((*prefix, k))
        out += _paths(v, (*prefix, k))
    return out


def _get(node: Any, path: tuple) -> Any:
    for p in path:
        node = node[p]
    return node


def _mutate(raw: dict, data: st.DataObject) -> dict:
    for _ in range(data.draw(st.integers(1, 3), label="mutations")):
        paths = _paths(raw)
        if not paths:
            break
        path = data.draw(st.sampled_from(paths), label="path")
        parent, key = _get(raw, path[:-1]), path[-1]
        kind = data.draw(
            st.sampled_from(["delete", "retype", "swap", "wrap_list", "wrap_dict", "rename"]),
            label="kind",
        )
        if kind == "delete":
            del parent[key]
        elif kind == "retype":
            parent[key] = data.draw(WEIRD, label="value")
        elif kind == "swap":
            other = data.draw(st.sampled_from(paths), label="other")
            n = min(len(path), len(other))
            if path[:n] == other[:n]:  # one holds the other: swapping would make a cycle
                continue
            try:
                a, b = _get(raw, path), _get(raw, other)
                parent[key] = b
                _get(raw, other[:-1])[other[-1]] = a
            except (KeyError, IndexError, TypeError):
                pass
        elif kind == "wrap_list":
            parent[key] = [parent[key]]
        elif kind == "wrap_dict":
            parent[key] = {"x": parent[key]}
        elif kind == "rename" and isinstance(parent, dict):
            parent[data.draw(st.text(min_size=1, max_size=8), label="name")] = parent.pop(key)
    return raw


def _text_mutate(text: str, data: st.DataObject) -> str:
    lines = text.splitlines()
    kind = data.draw(st.sampled_from(["none", "dup_line", "truncate"]), label="text")
    if kind == "dup_line" and lines:
        i = data.draw(st.integers(0, len(lines) - 1), label="line")
        lines.insert(i, lines[i])
    elif kind == "truncate":
        return text[: data.draw(st.integers(0, len(text)), label="cut")]
    return "\n".join(lines) + "\n"


def _mutant(data: st.DataObject) -> str:
    name = data.draw(st.sampled_from(sorted(SHIPPED)), label="scenario")
    raw = yaml.safe_load(SHIPPED[name])
    raw = _mutate(raw, data)
    text = yaml.safe_dump(raw, allow_unicode=True, sort_keys=False)
    return _text_mutate(text, data)


def _load(tmp: Path, text: str) -> str | None:
    """Load ``text`` as a scenario file; the error line, or None when it is valid."""
    path = tmp / "mutant.yaml"
    path.write_text(text)
    try:
        load_scenario(path)
    except ScenarioError as err:
        msg = str(err)
        assert "\n" not in msg.strip(), msg
        return msg
    return None


@settings(
    max_examples=150,
    deadline=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)
@given(data=st.data())
def test_mutated_shipped_scenario_is_valid_or_a_scenario_error(data, tmp_path):
    _load(tmp_path, _mutant(data))  # any other exception fails the test


@pytest.mark.parametrize("seed", range(6))
def test_mutated_scenario_through_the_cli_never_prints_a_traceback(seed, tmp_path):
    """A few invalid mutants run through the CLI: exit 2, one line, no traceback."""
    found: list[str] = []

    @hypothesis.seed(seed)
    @settings(max_examples=20, deadline=None, database=None)
    @given(data=st.data())
    def find(data):
        text = _mutant(data)
        msg = _load(tmp_path, text)
        assume(msg is not None)
        found.append(text)

    find()
    assert found
    text = found[-1]
    path = tmp_path / "mutant.yaml"
    path.write_text(text)
    proc = run_cli("run", str(path), "--out", str(tmp_path / "r"), "--quiet", "--workers", "1")
    assert proc.returncode == 2, proc.stderr[-2000:]
    assert "Traceback" not in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1, proc.stderr[-2000:]
    assert not (tmp_path / "r").exists()
