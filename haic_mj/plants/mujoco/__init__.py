"""The MuJoCo plant (thesis chapter 5): one object, :class:`MujocoRobot`, split by concern.

* :mod:`~haic_mj.plants.mujoco.params`: its scenario parameters and the scene lookup;
* :mod:`~haic_mj.plants.mujoco.model`: the compiled model and the facts read from it
  (:class:`~haic_mj.plants.mujoco.model.ModelFacts`), and how parameters and
  disturbances write its arrays;
* :mod:`~haic_mj.plants.mujoco.stepping`: a period of the whole batch in lockstep;
* :mod:`~haic_mj.plants.mujoco.diagnostics`: the declared diagnostics, and slip and wheel
  speeds from sampled velocities;
* :mod:`~haic_mj.plants.mujoco.geoms`: ``geom_description``, the scene for viewers;
* :mod:`~haic_mj.plants.mujoco.robot`: the plant itself.

Only this package imports ``mujoco``. It imports the leaves, :mod:`haic_mj.constants`,
:mod:`haic_mj.data` (the shipped models) and :mod:`haic_mj.plants.base`; never a
controller, the runner or a scenario.
"""

from haic_mj.plants.mujoco.params import MujocoParams
from haic_mj.plants.mujoco.robot import MujocoRobot

__all__ = ["MujocoParams", "MujocoRobot"]
