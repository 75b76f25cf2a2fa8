"""Controllers behind one contract (:mod:`haic_mj.controllers.base`).

One module per controller: AIC, HAIC (and its robust variant; ``haic_single`` is HAIC
for one robot on Python floats), MPC (the paper's, and ``mpc_deployable`` built on it) and
the polar pose controller. They may import the leaves (:mod:`haic_mj.signals`,
:mod:`haic_mj.params`, :mod:`haic_mj.expr`), :mod:`haic_mj.frames`,
:mod:`haic_mj.controllers.base` and a controller they build on (HAIC on AIC, the
deployable MPC on MPC); never a plant, the scenario loader or the runner (controllers and
plants meet only in the runner).
"""
