"""Plants: the ideal unicycle (thesis chapter 4) and the MuJoCo robot (chapter 5).

Each plant declares its parameters, capabilities and diagnostics. The MuJoCo robot is
split by concern over the ``mujoco_*`` modules (declarations in ``mujoco_spec``, the plant
in ``mujoco_robot``, whose docstring lists the others); only ``mujoco_robot`` and
``mujoco_geoms`` import ``mujoco``. Plant modules may import the leaves
(:mod:`haic_mj.signals`, :mod:`haic_mj.params`, :mod:`haic_mj.expr`), :mod:`haic_mj.frames`,
:mod:`haic_mj.constants` and each other; never a controller, the scenario loader or the
runner (controllers and plants meet only in the runner).
"""
