"""The data haic-mj ships, and the paths to it: the MuJoCo models, the scenario files.

``models/`` and ``scenarios/`` are top-level folders of the repository; this package
holds them as the symbolic links ``models`` and ``scenarios``, so one lookup —
``importlib.resources.files("haic_mj.data")`` — finds them in a source checkout, an
editable install and a built wheel alike (building the wheel copies the linked files
into it). ``starter.yaml`` is the commented scenario ``haic-mj init`` writes.

Code reads the shipped files through :data:`MODEL_DIR`, :data:`SCENARIO_DIR` and
:data:`DATA_DIR`, never through the repository's path. This module is a leaf: it imports
only the standard library, so every module of the package may import it.
"""

from __future__ import annotations

import atexit
import contextlib
from importlib.resources import as_file, files
from pathlib import Path

__all__ = ["DATA_DIR", "MODEL_DIR", "SCENARIO_DIR"]


def _shipped_folder(name: str) -> Path:
    """A data folder shipped inside the package, as a real path for its whole lifetime.

    MuJoCo and ``glob`` need a real path; ``as_file`` gives one (the folder itself for an
    ordinary install), kept open until the interpreter exits.
    """
    return _DATA_FILES.enter_context(as_file(files(__name__) / name))


_DATA_FILES = contextlib.ExitStack()
atexit.register(_DATA_FILES.close)

#: The shipped scenario files (``scenarios/`` of the repository), one YAML each.
SCENARIO_DIR: Path = _shipped_folder("scenarios")
#: The shipped MuJoCo models (``models/`` of the repository), one folder per robot.
MODEL_DIR: Path = _shipped_folder("models")
#: The folder that holds ``models/``, ``scenarios/`` and ``starter.yaml`` (a path relative
#: to the repository root, such as ``models/cody/scene.xml``, resolves against it).
DATA_DIR: Path = MODEL_DIR.parent
