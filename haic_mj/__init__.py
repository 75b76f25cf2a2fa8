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
library; every module of the package may import it (for :data:`__version__` and the
shipped data folders :data:`SCENARIO_DIR`, :data:`MODEL_DIR`).
"""

from __future__ import annotations

import atexit
import contextlib
from importlib.resources import as_file, files
from pathlib import Path
from typing import TYPE_CHECKING, Any

__version__ = "0.1.0"


def _shipped_folder(name: str) -> Path:
    """A data folder shipped inside the package, as a real path for its whole lifetime.

    MuJoCo and ``glob`` need a real path; ``as_file`` gives one (the folder itself for an
    ordinary install), kept open until the interpreter exits.
    """
    return _DATA_FILES.enter_context(as_file(files("haic_mj.data") / name))


_DATA_FILES = contextlib.ExitStack()
atexit.register(_DATA_FILES.close)

#: The shipped scenario files (``scenarios/`` of the repository), one YAML each.
SCENARIO_DIR: Path = _shipped_folder("scenarios")
#: The shipped MuJoCo models (``models/`` of the repository), one folder per robot.
MODEL_DIR: Path = _shipped_folder("models")
#: The folder that holds ``models/`` and ``scenarios/`` (a path relative to the
#: repository root, such as ``models/cody/scene.xml``, resolves against it).
DATA_DIR: Path = MODEL_DIR.parent

_API = ("load", "run", "read", "Results")

if TYPE_CHECKING:  # pragma: no cover
    from haic_mj.api import Results, load, read, run


def __getattr__(name: str) -> Any:
    if name in _API:
        from haic_mj import api

        return getattr(api, name)
    raise AttributeError(f"module 'haic_mj' has no attribute {name!r}")


__all__ = ["DATA_DIR", "MODEL_DIR", "SCENARIO_DIR", "Results", "__version__", "load", "read", "run"]
