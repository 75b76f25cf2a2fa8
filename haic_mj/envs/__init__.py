"""Gymnasium environments on Cody: ``haic_mj/CodyPose-v0``, single and vectorised.

Importing this package registers the id with Gymnasium (the optional extra
``pip install "haic-mj[gym]"``), so ``gymnasium.make("haic_mj/CodyPose-v0")`` works
after ``import haic_mj.envs``, and ``gymnasium.make("haic_mj.envs:haic_mj/CodyPose-v0")``
without it (Gymnasium 1.x imports the module before the colon; it has no entry-point
discovery any more). ``gymnasium.make_vec`` gives :class:`CodyPoseVectorEnv`, one
lockstep batch of the runner, not N copies of the single env. docs/gymnasium.md has the
observation, action, reward and seeds.

:mod:`~haic_mj.envs.cody` holds both. It imports gymnasium, :mod:`haic_mj.api` (loading
a scenario), the runner's closed loop, the metrics' stage cost and the ``policy``
controller (the agent acts through it); nothing imports it back.
"""

from __future__ import annotations

try:
    from gymnasium.envs.registration import register
except ImportError as err:  # the extra is missing: one line that says which
    raise ImportError('haic_mj.envs needs gymnasium: pip install "haic-mj[gym]"') from err

from haic_mj.envs.cody import ENV_ID, CodyPoseEnv, CodyPoseVectorEnv

register(
    id=ENV_ID,
    entry_point="haic_mj.envs.cody:CodyPoseEnv",
    vector_entry_point="haic_mj.envs.cody:CodyPoseVectorEnv",
)

__all__ = ["ENV_ID", "CodyPoseEnv", "CodyPoseVectorEnv"]
