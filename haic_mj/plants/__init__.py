"""Plants: the ideal unicycle (thesis chapter 4) and the MuJoCo robot (chapter 5).

Each plant declares its parameters, capabilities and diagnostics. They may import the
leaves (:mod:`haic_mj.signals`, :mod:`haic_mj.params`, :mod:`haic_mj.expr`),
:mod:`haic_mj.frames` and :mod:`haic_mj.constants`; never a controller, the scenario
loader or the runner (controllers and plants meet only in the runner).
"""
