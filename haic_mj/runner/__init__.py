"""Running scenarios: the closed loop, batch planning, executors, results, replay.

What lives here:

* ``loop.py`` — :class:`ClosedLoop`, one batch of runs stepped period by period, one
  method per step of the data flow (goals, observe, act, health, record, judge, drive,
  end attempts); :func:`simulate_batch` runs one; the :class:`Observer` protocol;
* ``batches.py`` — :func:`plan_batches`: variants × runs into batches for the workers,
  and the work and memory budget of those batches (``check_budget``);
* ``executors.py`` — the :class:`~haic_mj.runner.executors.Executor` protocol, whose
  ``map`` is the only way batches run, the local one (this process or a process pool it
  owns) and :func:`run_scenario` (every batch, in memory);
* ``dask_executor.py`` — the same batches as tasks on a Dask cluster (optional: imports
  ``distributed`` only when opened);
* ``results.py`` — :class:`BatchResult`, :class:`ScenarioResults` and :func:`merge`
  (plain data, which ``record.py`` writes and reads without importing the loop);
* ``replay.py`` — :func:`replay`: runs simulated again with their series, for viewers;
* ``rng.py`` — :func:`run_rng`: each run's random streams, from seed and run index only.

What it may import: every component package (controllers, plants, sensors,
disturbances), ``metrics``, ``frames``, ``registry`` and the scenario types; never
``record``, ``report``, ``viz``, ``frontier`` or ``api`` (they import the runner; running
into a results directory is :func:`haic_mj.api.run_into`). The loop knows no component
by name: it reads their declared specs. The names below are imported from their modules
on first use, so importing ``haic_mj.runner.results`` does not import the loop.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING

from haic_mj.metrics import run_columns

if TYPE_CHECKING:
    from haic_mj.disturbances.base import Event
    from haic_mj.runner.batches import default_workers, plan_batches
    from haic_mj.runner.executors import run_scenario
    from haic_mj.runner.loop import ClosedLoop, Observer, make_plant, preflight, simulate_batch
    from haic_mj.runner.replay import replay
    from haic_mj.runner.results import BatchResult, ScenarioResults, merge
    from haic_mj.runner.rng import run_rng

#: Where each public name lives. Imported on first use, so that reading results
#: (``record.py`` needs only ``results``) does not import the loop and its components.
_HOME = {
    "Event": "haic_mj.disturbances.base",
    **dict.fromkeys(("default_workers", "plan_batches"), "haic_mj.runner.batches"),
    "run_scenario": "haic_mj.runner.executors",
    **dict.fromkeys(
        ("ClosedLoop", "Observer", "make_plant", "preflight", "simulate_batch"),
        "haic_mj.runner.loop",
    ),
    "replay": "haic_mj.runner.replay",
    **dict.fromkeys(("BatchResult", "ScenarioResults", "merge"), "haic_mj.runner.results"),
    "run_rng": "haic_mj.runner.rng",
}

__all__ = [
    "RUN_COLUMNS",
    "BatchResult",
    "ClosedLoop",
    "Event",
    "Observer",
    "ScenarioResults",
    "default_workers",
    "make_plant",
    "merge",
    "plan_batches",
    "preflight",
    "replay",
    "run_rng",
    "run_scenario",
    "simulate_batch",
]


def __getattr__(name: str):
    if name == "RUN_COLUMNS":
        # Every built-in component's declared columns: reading them imports the
        # components (CasADi, MuJoCo), so it is computed when asked for.
        return run_columns()
    home = _HOME.get(name)
    if home is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(home), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *__all__})
