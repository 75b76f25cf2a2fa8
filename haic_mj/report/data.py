"""What the report reads from a results directory, beyond runs.csv and summary.json.

The report never guesses a controller's kind or its parameters from a variant's name:
it rebuilds the scenario that summary.json holds as resolved, so each variant's
controller type and frozen parameters are at hand (:func:`scenario_variants`), and asks
the controller's class what it declares (:func:`counter_columns`).
"""

from __future__ import annotations

import copy
import math
from pathlib import Path
from typing import Any

from haic_mj.metrics import component_columns
from haic_mj.reader import read_table
from haic_mj.registry import ComponentError, controller_class
from haic_mj.scenario import ScenarioError, from_mapping
from haic_mj.scenario.limits import safe_name


def fmt(v: Any, spec: str = ".3g") -> str:
    """``v`` formatted with ``spec``; ``-`` for a missing value (None or NaN)."""
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "-"
    return format(v, spec)


def by_variant(rows: list[dict]) -> dict[str, list[dict]]:
    """runs.csv rows grouped by variant, in the order the variants first appear."""
    out: dict[str, list[dict]] = {}
    for r in rows:
        out.setdefault(r["variant"], []).append(r)
    return out


def read_timing(path: Path) -> dict[str, dict]:
    """timing.csv as ``{variant: row}`` (text cells); empty when the file is missing."""
    if not (Path(path) / "timing.csv").exists():
        return {}
    return {r["variant"]: r for r in read_table(path, "timing.csv", ("variant",))}


def scenario_variants(summary: dict, path: Path | None = None) -> dict[str, Any]:
    """The scenario's variants by name, rebuilt from ``summary["resolved"]``.

    Each :class:`~haic_mj.scenario.Variant` carries its controller ``type`` and its
    frozen parameters (``variant.params.eps`` where the controller has an ε). A
    directory written by an older haic-mj whose scenario no longer validates gives an
    empty mapping: the report then leaves out only the lines that need parameters.
    """
    resolved = copy.deepcopy(summary.get("resolved"))
    if not resolved:
        return {}
    # `resolved` lists every field of a section, so a key the scenario-wide grid varies
    # is there too, which a scenario may not do ("set it in plant or in grid, not both").
    for key in resolved.get("grid") or {}:
        section, _, name = key.partition(".")
        if isinstance(resolved.get(section), dict):
            resolved[section].pop(name, None)
    where = Path(path) / "summary.json" if path is not None else None
    try:
        scenario = from_mapping(resolved, path=where)
    except ScenarioError:
        return {}
    return {v.name: v for v in scenario.variants}


def param(variant: Any, name: str, default: Any = None) -> Any:
    """The controller parameter ``name`` of ``variant``; ``default`` where it has none.

    Read from the parameters' fields as data, so a line about HAIC's ε is left out for a
    controller without one; ``variant`` None (a scenario that no longer validates) has none.
    """
    return vars(variant.params).get(name, default) if variant is not None else default


def counter_columns(controller: str) -> tuple[str, ...]:
    """The per-attempt counter columns (runs.csv) that controller type ``controller`` declares.

    A counter signal (``SignalSpec.kind == "counter"``, such as MPC's failed solves)
    becomes a runs.csv column of the same name. An unresolvable type (a plugin that is
    not installed here) declares none.
    """
    try:
        cls = controller_class(controller)
    except ComponentError:
        return ()
    return tuple(component_columns("controllers", cls))


def slug(name: str) -> str:
    """A variant's name as part of a figure's file name (within the length a name may be)."""
    return safe_name("".join(c if c.isalnum() or c in "=.-" else "_" for c in name))
