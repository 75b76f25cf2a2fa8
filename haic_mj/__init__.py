"""haic-mj: a testbed for Hierarchical Active Inference Control of nonholonomic robots.

Controllers and plants never import each other; they meet only in :mod:`haic_mj.runner`
(docs/architecture.md). The controller equations as implemented are in
docs/equations.md; how to add a controller, plant or disturbance of your own is in
docs/extending.md.

The Python API (:mod:`haic_mj.api`) is re-exported here::

    import haic_mj

    scenario = haic_mj.load("thesis_noise", ["repeats=2"])
    results = haic_mj.run(scenario, out="results/noise")
    results.series(results.variants[0], "pose")  # (runs, samples, 3)

The names are imported on first use, so ``import haic_mj`` stays cheap and no module of
the package depends on the API. At import time this module imports only the standard
library and the leaf :mod:`haic_mj.data`, whose data paths (:data:`SCENARIO_DIR`,
:data:`MODEL_DIR`, :data:`DATA_DIR`) it re-exports; modules of the package import those
from :mod:`haic_mj.data` itself.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from haic_mj.data import DATA_DIR, MODEL_DIR, SCENARIO_DIR
from haic_mj.version import __version__

_API = ("load", "run", "read", "Results")

if TYPE_CHECKING:  # pragma: no cover
    from haic_mj.api import Results, load, read, run


def __getattr__(name: str) -> Any:
    if name in _API:
        from haic_mj import api

        return getattr(api, name)
    raise AttributeError(f"module 'haic_mj' has no attribute {name!r}")


__all__ = ["DATA_DIR", "MODEL_DIR", "SCENARIO_DIR", "Results", "__version__", "load", "read", "run"]
