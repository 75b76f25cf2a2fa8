"""Plants: the ideal unicycle (thesis chapter 4) and the MuJoCo robot (chapter 5).

Each plant derives from :class:`~haic_mj.plants.base.Plant` and declares its parameters,
capabilities and diagnostics. The MuJoCo robot is the package :mod:`haic_mj.plants.mujoco`
(its docstring lists the modules). Plant modules may import the leaves
(:mod:`haic_mj.signals`, :mod:`haic_mj.params`, :mod:`haic_mj.expr`, :mod:`haic_mj.data`),
:mod:`haic_mj.frames`, :mod:`haic_mj.constants` and each other; never a controller, the
scenario loader or the runner (controllers and plants meet only in the runner).
"""
