"""What the 3D view draws, as plain data: the plant's scene geoms turned into shapes.

A plant class that can describe its scene has a classmethod ``scene_geoms(params)``
returning one dict per geom (the format of
:func:`haic_mj.plants.mujoco_geoms.geom_description`: ``name``, ``frame`` ``"world"`` or
``"robot"``, ``type``, ``size``, ``pos``, ``quat`` (w, x, y, z), ``rgba``, ``group``, and
``vertices``/``faces`` for meshes). A plant without it (the ideal unicycle) is drawn as a
box with a heading arrow. This module turns geoms into :class:`Shape` records that
:mod:`haic_mj.viz.scene` hands to Rerun; it imports neither ``rerun`` nor the plant's
simulator, so it is tested without either.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from haic_mj import registry
from haic_mj.constants import GOAL_MARKER_PREFIX
from haic_mj.frames import quat_matrix, xyzw
from haic_mj.viz import slug

#: Height (m) of lines drawn on the floor (trajectories, the arena border), so that the
#: floor does not hide them.
Z_LINE = 0.003
#: MuJoCo's visibility group of collision copies of visual geoms: never drawn.
COLLISION_GROUP = 3


@dataclass(frozen=True)
class Shape:
    """One solid to draw, in the frame its geom was described in.

    Attributes:
        name: entity-path part (the geom's name as a slug, else ``geom_<i>``).
        kind: ``box``, ``ellipsoid``, ``cylinder``, ``capsule`` or ``mesh``.
        centre: position (m); for a capsule its start point (Rerun's capsule runs from
            its origin along its +z axis, MuJoCo's is centred).
        quat: orientation (x, y, z, w), Rerun's order.
        colour: RGBA, 0..255.
        half_sizes: box and ellipsoid half-sizes (m).
        length: cylinder and capsule length (m).
        radius: cylinder and capsule radius (m).
        vertices: mesh vertices, already placed (m).
        faces: mesh triangles (vertex indices).
    """

    name: str
    kind: str
    centre: np.ndarray
    quat: np.ndarray
    colour: np.ndarray
    half_sizes: np.ndarray | None = None
    length: float | None = None
    radius: float | None = None
    vertices: np.ndarray | None = None
    faces: np.ndarray | None = None


def scene_geoms(plant: Any) -> tuple[list[dict] | None, str | None]:
    """The geoms of a variant's plant section, asked of the plant class.

    Args:
        plant: a variant's plant section (typed params with a ``type`` tag).

    Returns:
        ``(geoms, None)`` for a plant that describes its scene, ``(None, None)`` for one
        whose ``scene_geoms`` is the base's (None), and ``(None, note)`` when describing
        the scene fails: the recording then draws the robot as a box and an arrow, and
        says why.
    """
    try:
        return registry.get("plants", plant.type).scene_geoms(plant), None
    except (ImportError, OSError, ValueError) as err:
        return None, f"rerun: scene geoms left out, robots drawn as boxes ({err})"


def _rgba8(rgba: Any) -> np.ndarray:
    return np.clip(np.round(np.asarray(rgba, dtype=float) * 255), 0, 255).astype(np.uint8)


def shape(g: dict, name: str) -> Shape | None:
    """The :class:`Shape` of one geom, or None for planes (the view's grid) and unknowns."""
    size, pos = np.asarray(g["size"], dtype=float), np.asarray(g["pos"], dtype=float)
    base: dict[str, Any] = {"name": name, "quat": xyzw(g["quat"]), "colour": _rgba8(g["rgba"])}
    kind = g["type"]
    if kind == "box":
        return Shape(kind="box", centre=pos, half_sizes=size, **base)
    if kind in ("sphere", "ellipsoid"):
        half = np.full(3, size[0]) if kind == "sphere" else size
        return Shape(kind="ellipsoid", centre=pos, half_sizes=half, **base)
    if kind == "cylinder":  # MuJoCo: radius, half-length along the local z axis, centred
        return Shape(kind="cylinder", centre=pos, length=2 * size[1], radius=size[0], **base)
    if kind == "capsule":
        axis = quat_matrix(g["quat"]) @ np.array([0.0, 0.0, 1.0])
        start = pos - size[1] * axis
        return Shape(kind="capsule", centre=start, length=2 * size[1], radius=size[0], **base)
    if kind == "mesh" and g.get("vertices"):
        verts = np.asarray(g["vertices"], dtype=float) @ quat_matrix(g["quat"]).T + pos
        faces = np.asarray(g["faces"])
        return Shape(kind="mesh", centre=pos, vertices=verts, faces=faces, **base)
    return None


def shapes(geoms: list[dict] | None, frame: str) -> list[Shape]:
    """The drawable shapes among ``geoms`` described in ``frame`` (``world`` or ``robot``).

    Collision copies (:data:`COLLISION_GROUP`) are left out: the visual geoms show the same.
    So are the model's own goal markers (thesis 5-1): a recording draws the scenario's
    goals, which need not be the model's.
    """
    out = []
    for i, g in enumerate(geoms or ()):
        marker = str(g["name"] or "").startswith(GOAL_MARKER_PREFIX)
        if g["frame"] != frame or g["group"] == COLLISION_GROUP or marker:
            continue
        s = shape(g, slug(g["name"]) if g["name"] else f"geom_{i}")
        if s is not None:
            out.append(s)
    return out


def reach(geoms: list[dict] | None) -> list[np.ndarray]:
    """Corner points ``(x, y)`` (absolute values, m) of the world geoms, for the view's extent."""
    pts = []
    for g in geoms or ():
        if g["frame"] == "world" and g["type"] != "plane" and g["group"] != COLLISION_GROUP:
            half = g["size"][:2] if g["type"] == "box" else [g["size"][0]] * 2
            pts.append(np.abs(np.asarray(g["pos"][:2])) + np.abs(half))
    return pts
