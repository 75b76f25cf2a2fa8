"""An out-of-tree plugin package for haic-mj: a controller and a disturbance.

Installed, it registers by entry point (see its ``pyproject.toml``)

* the controller ``aicardi`` — :class:`haic_mj_examples.aicardi.Aicardi`, the Lyapunov
  pose controller of Aicardi et al. (1995);
* the disturbance ``wind`` — :class:`haic_mj_examples.wind.Wind`, a constant force on
  the chassis.

Nothing under ``haic_mj/`` names either: a scenario says ``type: aicardi`` or
``type: wind`` and the registry finds them. Without installing, a scenario may name them
by dotted path (``haic_mj_examples.aicardi:Aicardi``) when this folder is on
``sys.path``.
"""

__version__ = "0.1.0"
