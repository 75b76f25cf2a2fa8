"""The geoms of a MuJoCo scene as plain data, so viewers can draw it without ``mujoco``.

:func:`geom_description` compiles a scene and reports each geom's shape, pose (in the
world or relative to the robot's ground frame), colour and mesh; :data:`GEOM_TYPE_NAMES`
names the geom types viewers get.
"""

from __future__ import annotations

from os import PathLike

import mujoco
import numpy as np

from haic_mj import constants as C
from haic_mj.frames import quat_yaw, yaw_quat
from haic_mj.plants.mujoco.model import quat_mul
from haic_mj.plants.mujoco.params import resolve_scene

#: MuJoCo geom type -> the name viewers get (anything else is reported as its enum name).
GEOM_TYPE_NAMES = {
    int(mujoco.mjtGeom.mjGEOM_PLANE): "plane",
    int(mujoco.mjtGeom.mjGEOM_SPHERE): "sphere",
    int(mujoco.mjtGeom.mjGEOM_CAPSULE): "capsule",
    int(mujoco.mjtGeom.mjGEOM_ELLIPSOID): "ellipsoid",
    int(mujoco.mjtGeom.mjGEOM_CYLINDER): "cylinder",
    int(mujoco.mjtGeom.mjGEOM_BOX): "box",
    int(mujoco.mjtGeom.mjGEOM_MESH): "mesh",
}


def geom_description(scene_path: str | PathLike[str] | None = None) -> list[dict]:
    """Every geom of a scene as plain data, so a viewer can draw it without ``mujoco``.

    The scene is compiled and put at its ``home`` keyframe (where it has one). Each geom
    is reported in one of two frames:

    * ``"world"`` for geoms fixed in the world (floor, arena tape, goal markers);
    * ``"robot"`` for geoms of the chassis and its descendants (wheels), relative to the
      chassis' ground frame: origin on the floor straight below the chassis origin
      (the axle midpoint), x forward, z up. Moving that frame to a pose ``(x, y, θ)``
      (translation ``(x, y, 0)``, yaw ``θ``) draws the robot where the plant says it is.
      Wheel spin is not represented: the wheels are drawn at their home angle.

    Args:
        scene_path: MJCF file; default ``models/cody/scene.xml`` (resolved like
            :func:`~haic_mj.plants.mujoco.params.resolve_scene`).

    Returns:
        One dict per geom, in model order: ``name`` (``""`` if unnamed), ``frame``
        (``"world"`` or ``"robot"``), ``type`` (``"box"``, ``"sphere"``, ``"cylinder"``,
        ``"capsule"``, ``"ellipsoid"``, ``"plane"``, ``"mesh"``), ``size`` (MuJoCo's
        half-sizes, 3 floats), ``pos`` (3 floats, m), ``quat`` (w, x, y, z), ``rgba``
        (4 floats in 0..1, the material's colour where the geom has one), ``group``
        (MuJoCo's visibility group: 2 visual, 3 collision in these models), and for meshes
        ``vertices`` ((n, 3) list, in the geom frame) and ``faces`` ((m, 3) list of ints).
    """
    path = resolve_scene(scene_path)
    m = mujoco.MjModel.from_xml_path(str(path))
    d = mujoco.MjData(m)
    if m.nkey and C.HOME_KEY in [m.key(i).name for i in range(m.nkey)]:
        mujoco.mj_resetDataKeyframe(m, d, m.key(C.HOME_KEY).id)
    mujoco.mj_forward(m, d)
    try:
        chassis = m.body(C.CHASSIS_BODY).id
    except KeyError:
        chassis = -1
    if chassis >= 0:
        # The ground frame below the chassis origin, with the chassis' yaw.
        c_pos = d.xpos[chassis].copy()
        c_pos[2] = 0.0
        yaw = float(quat_yaw(d.xquat[chassis]))
        inv = yaw_quat(-yaw)
    out = []
    for g in range(m.ngeom):
        body = int(m.geom_bodyid[g])
        robot = chassis >= 0 and int(m.body_rootid[body]) == int(m.body_rootid[chassis])
        quat = np.empty(4)
        mujoco.mju_mat2Quat(quat, d.geom_xmat[g])
        pos = d.geom_xpos[g].copy()
        if robot:
            rot = np.empty(9)
            mujoco.mju_quat2Mat(rot, inv)
            pos = rot.reshape(3, 3) @ (pos - c_pos)
            quat = quat_mul(inv, quat)
        mat = int(m.geom_matid[g])
        rgba = m.mat_rgba[mat] if mat >= 0 else m.geom_rgba[g]
        gtype = int(m.geom_type[g])
        item = {
            "name": m.geom(g).name,
            "frame": "robot" if robot else "world",
            "type": GEOM_TYPE_NAMES.get(gtype, mujoco.mjtGeom(gtype).name),
            "size": [float(v) for v in m.geom_size[g]],
            "pos": [float(v) for v in pos],
            "quat": [float(v) for v in quat],
            "rgba": [float(v) for v in rgba],
            "group": int(m.geom_group[g]),
        }
        if gtype == int(mujoco.mjtGeom.mjGEOM_MESH):
            mesh = int(m.geom_dataid[g])
            v0, nv = int(m.mesh_vertadr[mesh]), int(m.mesh_vertnum[mesh])
            f0, nf = int(m.mesh_faceadr[mesh]), int(m.mesh_facenum[mesh])
            item["vertices"] = m.mesh_vert[v0 : v0 + nv].tolist()
            item["faces"] = m.mesh_face[f0 : f0 + nf].tolist()
        out.append(item)
    return out
