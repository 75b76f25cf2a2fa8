"""Scenario files: YAML → a validated, frozen :class:`Scenario`.

This package is the only code that knows the file format (``scenarios/README.md`` lists
every key). It is split by concern, each module importing only those before it:

* :mod:`~haic_mj.scenario.limits` — the bounds on scenario input (file size, YAML depth
  and alias expansion, dt, laps, repeats, noise levels ...), one constant each;
* :mod:`~haic_mj.scenario.errors` — :class:`ScenarioError` and the one-line messages
  (file, line, key, what is allowed) made from pydantic's errors;
* :mod:`~haic_mj.scenario.yaml_io` — reading a regular text file within the size bound,
  and YAML within the depth, alias and duplicate-key rules, with the line of every key;
* :mod:`~haic_mj.scenario.frontier` — the ``frontier:`` section: classes as disturbance
  templates with a ``$m`` magnitude, checked at both ends of their range;
* :mod:`~haic_mj.scenario.schema` — the sections as pydantic models, and the model built
  per file for the plants and disturbances it names (:func:`typed_params`);
* :mod:`~haic_mj.scenario.variants` — :class:`Scenario`, :class:`Variant` and
  :func:`resolve_variants` (grids, suite, controller parameters, capabilities);
* :mod:`~haic_mj.scenario.loader` — YAML reading, the line map, ``extends``, ``--set``
  (:func:`apply_override`), :func:`load_scenario` and :func:`from_mapping`.

What it may import from the rest of :mod:`haic_mj`: the leaves (:mod:`haic_mj.expr`,
:mod:`haic_mj.params`), the registry and :mod:`haic_mj.controllers.base`; never the
runner, the recorder or a viewer, which import it. Other code imports the names below
from :mod:`haic_mj.scenario`, not from its modules.
"""

from haic_mj.scenario.errors import ScenarioError
from haic_mj.scenario.loader import apply_override, from_mapping, load_scenario
from haic_mj.scenario.schema import ArcStarts, ScenarioModel, typed_params
from haic_mj.scenario.variants import Scenario, Variant

__all__ = [
    "ArcStarts",
    "Scenario",
    "ScenarioError",
    "ScenarioModel",
    "Variant",
    "apply_override",
    "from_mapping",
    "load_scenario",
    "typed_params",
]
