"""Number expressions in scenario files: ``"-sqrt(3)/2"``, ``"pi/2"``.

The thesis writes its poses this way, so scenarios may too. Only numbers, ``pi``, ``e``,
``sqrt``, ``cos``, ``sin``, ``radians``, ``+ - * / **`` and parentheses are accepted: the
string is parsed into a Python AST and evaluated node by node, never with ``eval``.

A leaf module: it imports nothing from ``haic_mj``, so every other module may import it.
"""

from __future__ import annotations

import ast
import math
import operator
from typing import Any

_BINOPS = {
    ast.Add: operator.add,
    ast.Sub: operator.sub,
    ast.Mult: operator.mul,
    ast.Div: operator.truediv,
    ast.Pow: operator.pow,
}
#: Longest expression string, characters, and most AST nodes in one (``"-sqrt(3)/2"`` has 7):
#: a 200 000-term expression is refused before it is parsed.
MAX_EXPR_CHARS = 200
MAX_EXPR_NODES = 100

_NAMES = {"pi": math.pi, "e": math.e}
_FUNCS = {"sqrt": math.sqrt, "cos": math.cos, "sin": math.sin, "radians": math.radians}


def _eval_expr(node: ast.AST) -> float:
    if isinstance(node, ast.Constant) and isinstance(node.value, int | float):
        return float(node.value)
    if isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.USub | ast.UAdd):
        val = _eval_expr(node.operand)
        return -val if isinstance(node.op, ast.USub) else val
    if isinstance(node, ast.BinOp) and type(node.op) in _BINOPS:
        return _BINOPS[type(node.op)](_eval_expr(node.left), _eval_expr(node.right))
    if isinstance(node, ast.Name) and node.id in _NAMES:
        return _NAMES[node.id]
    if (
        isinstance(node, ast.Call)
        and isinstance(node.func, ast.Name)
        and node.func.id in _FUNCS
        and len(node.args) == 1
        and not node.keywords
    ):
        return _FUNCS[node.func.id](_eval_expr(node.args[0]))
    raise ValueError("not an arithmetic expression")


def parse_number(value: Any) -> Any:
    """Turn ``"-sqrt(3)/2"`` into a float; leave everything else to the caller's validation.

    Raises:
        ValueError: for a string that is not such an expression, or a bool (YAML's
            ``true`` would otherwise pass as the number 1).
    """
    if isinstance(value, bool):
        raise ValueError(f"a number, not {str(value).lower()}")
    if isinstance(value, str):
        if len(value) > MAX_EXPR_CHARS:
            raise ValueError(
                f"an expression of at most {MAX_EXPR_CHARS} characters (got {len(value)})"
            )
        try:
            tree = ast.parse(value.strip(), mode="eval")
            if sum(1 for _ in ast.walk(tree)) > MAX_EXPR_NODES:
                raise ValueError(f"an expression of at most {MAX_EXPR_NODES} terms")
            result = _eval_expr(tree.body)
            if not isinstance(result, float):  # (-8) ** (1/3) is complex
                raise ValueError("not a real number")
            return result
        except (SyntaxError, ValueError, ZeroDivisionError, OverflowError, MemoryError,
                RecursionError) as err:  # fmt: skip
            raise ValueError(
                f"a number or an expression of numbers, pi, sqrt(), + - * / ** (got {value!r})"
            ) from err
    return value
