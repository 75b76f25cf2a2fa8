"""Names in the Cody MuJoCo model, in one place (mujoco_playground's ``*_constants.py``).

Code reads every MuJoCo object by these names, never by index, so the model can gain or
reorder bodies, geoms and sensors without breaking the plant, the viewer or the tests.
The model lives in ``models/cody`` (``cody.xml``: the robot; ``scene.xml``: the arena,
floor and goal markers), which ships inside the package: the paths below are resource
paths under :data:`haic_mj.data.MODEL_DIR`, real files in a checkout and in a wheel
alike. Its ``README.md`` says where every number comes from.

This module imports no ``mujoco``: only the MuJoCo plant (:mod:`haic_mj.plants.mujoco`) does.
"""

from __future__ import annotations

from haic_mj.data import MODEL_DIR

# --- files -------------------------------------------------------------------------------
CODY_DIR = MODEL_DIR / "cody"
#: The robot alone (compiles by itself: no floor, so it falls).
CODY_XML = CODY_DIR / "cody.xml"
#: Robot + floor + 3 m x 3 m arena + goal markers: what the plant loads by default.
CODY_SCENE_XML = CODY_DIR / "scene.xml"

# --- bodies ------------------------------------------------------------------------------
#: The chassis; its frame origin is the midpoint of the wheel axle (the unicycle point).
CHASSIS_BODY = "chassis"
LEFT_WHEEL_BODY = "left_wheel"
RIGHT_WHEEL_BODY = "right_wheel"

# --- joints (MuJoCo keeps one namespace per object type, so these may share names) ------
#: Free joint of the chassis: qpos = [x, y, z, qw, qx, qy, qz], qvel = [v_world, ω_local].
ROOT_JOINT = "root"
LEFT_WHEEL_JOINT = "left_wheel"
RIGHT_WHEEL_JOINT = "right_wheel"

# --- actuators: velocity servos, ctrl = wheel speed in rad/s, positive drives forward -----
LEFT_WHEEL_ACTUATOR = "left_wheel"
RIGHT_WHEEL_ACTUATOR = "right_wheel"

# --- geoms -------------------------------------------------------------------------------
FLOOR_GEOM = "floor"
CHASSIS_GEOM = "chassis"
LEFT_TIRE_GEOM = "left_tire"
RIGHT_TIRE_GEOM = "right_tire"
FRONT_CASTER_GEOM = "front_caster"
REAR_CASTER_GEOM = "rear_caster"
#: Visual goal markers of thesis (5-1): ``goal_{k}_disc``, ``goal_{k}_shaft``, ``goal_{k}_head``.
GOAL_MARKER_PREFIX = "goal_"

# --- sites and sensors -------------------------------------------------------------------
#: Motion-capture pivot on the chassis, straight above the axle midpoint.
MOCAP_SITE = "mocap"
#: ``framepos`` of the mocap site (world x, y, z in m).
MOCAP_POS_SENSOR = "mocap_pos"
#: ``framequat`` of the mocap site (world orientation, w x y z).
MOCAP_QUAT_SENSOR = "mocap_quat"
#: ``jointvel`` of each wheel (rad/s), the encoders.
LEFT_WHEEL_VEL_SENSOR = "left_wheel_vel"
RIGHT_WHEEL_VEL_SENSOR = "right_wheel_vel"

# --- keyframes and cameras ---------------------------------------------------------------
HOME_KEY = "home"
OVERVIEW_CAMERA = "overview"
CLOSEUP_CAMERA = "closeup"
