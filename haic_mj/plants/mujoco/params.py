"""The MuJoCo plant's scenario parameters, validated at their keys, and its scene lookup.

:class:`MujocoParams` is the ``plant: {type: mujoco}`` section: the scene, the floor
friction, an ideal drive or not, the stepping threads, and the drivetrain, tyre and
caster keys of the calibration study. The thesis names the disturbances its model lacks
(5-1, 5-2): wheels that "do not move when small amounts of control input are applied"
(a breakaway torque and viscous loss in the gearbox, possibly unequal left and right),
wheels that lose grip (three rubber bands per 3D-printed wheel: the tyre friction) and
omni rollers blocked by dirt (caster resistance); ``scenarios/thesis_calibration.yaml``
(docs/calibration.md) grids over them. :mod:`~haic_mj.plants.mujoco.model` writes them
into the compiled model; a key left at ``None`` leaves the model as compiled, so the
default model is bitwise unchanged.

:func:`per_wheel` validates one per-wheel key (a number for both sides or a
``[left, right]`` pair), so a bad value is reported at its key; :func:`resolve_scene`
says where a scene file is looked up.
"""

from __future__ import annotations

from os import PathLike
from pathlib import Path
from typing import Any, Literal

from pydantic import Field, field_validator

from haic_mj import constants as C
from haic_mj.data import DATA_DIR, MODEL_DIR
from haic_mj.params import FRICTION_MAX, Num, StrictModel

#: The most threads one plant may step its runs with.
THREADS_MAX = 64
#: Largest wheel breakaway torque (N·m) or viscous loss (N·m·s/rad): 10x the stall torque.
TORQUE_MAX = 10.0
#: Longest time constant (s) of the wheel servos' command lag: 10 control periods.
SERVO_TAU_MAX = 1.0
#: Coarsest wheel-speed command step (rad/s): a tenth of the servos' 20 rad/s range.
RESOLUTION_MAX = 2.0
#: Longest physics timestep (s): the control period, 0.1 s, must be a whole number of them.
TIMESTEP_MAX = 0.1
#: MuJoCo's integrators by their MJCF names (``<option integrator=...>``).
Integrator = Literal["Euler", "RK4", "implicit", "implicitfast"]


def per_wheel(value: Any, low: float, high: float, *, low_open: bool = False):
    """``value`` (``None``, a number or a ``(first, second)`` pair, as validated) with each
    number in ``[low, high]`` (``(low, high]`` with ``low_open``).

    Raises:
        ValueError: one line saying what is allowed (the scenario loader adds the key).
    """
    for x in value if isinstance(value, tuple) else () if value is None else (value,):
        if not ((low < x if low_open else low <= x) and x <= high):
            bracket = "(" if low_open else "["
            raise ValueError(f"must be in {bracket}{low:g}, {high:g}], got {x!r}")
    return value


class MujocoParams(StrictModel):
    """The MuJoCo Cody model of chapter 5 (scenario ``plant: {type: mujoco}``)."""

    scene: str | None = Field(None, description="MJCF scene; default models/cody/scene.xml")
    floor_friction: Num | None = Field(
        None, gt=0, le=FRICTION_MAX, description="floor (= tyre) friction"
    )
    drivetrain_resistance: bool = True
    wheel_frictionloss: Num | tuple[Num, Num] | None = Field(
        None,
        description="wheel breakaway torque N·m, both or [left, right] (model default 0.05)",
        json_schema_extra={"unit": "N·m"},
    )
    threads: int = Field(
        1,
        ge=1,
        le=THREADS_MAX,
        description="threads stepping a batch: its runs in that many parts, each on its own "
        "thread (with a live viewer: its physics shared); results do not depend on it",
    )
    wheel_damping: Num | tuple[Num, Num] | None = Field(
        None,
        description="wheel viscous loss N·m·s/rad, both or [left, right] (model 0.005)",
        json_schema_extra={"unit": "N·m·s/rad"},
    )
    wheel_imbalance: Num | None = Field(
        None,
        gt=-1,
        lt=1,
        description="a: left wheel's breakaway torque and damping x(1-a), right's x(1+a)",
    )
    tire_friction: Num | tuple[Num, Num] | None = Field(
        None, description="tyre sliding friction, both or [left, right]; default the floor's"
    )
    caster_friction: Num | tuple[Num, Num] | None = Field(
        None, description="caster sliding friction, both or [front, rear]; 0 rolls freely"
    )
    wheel_servo_tau: Num | None = Field(
        None,
        gt=0,
        le=SERVO_TAU_MAX,
        description="time constant of a first-order lag between a wheel-speed command and "
        "the servo's setpoint; default none (the setpoint follows at once)",
        json_schema_extra={"unit": "s"},
    )
    timestep: Num | None = Field(
        None,
        gt=0,
        le=TIMESTEP_MAX,
        description="physics timestep; default the MJCF's 0.002 (it must divide dt)",
        json_schema_extra={"unit": "s"},
    )
    integrator: Integrator | None = Field(
        None, description="MuJoCo integrator; default the MJCF's implicitfast"
    )
    solver_iterations: int | None = Field(
        None, ge=1, le=1000, description="constraint solver's iterations; default the MJCF's"
    )
    solver_tolerance: Num | None = Field(
        None, ge=0, le=1e-2, description="constraint solver's tolerance; default the MJCF's"
    )
    wheel_speed_resolution: Num | None = Field(
        None,
        gt=0,
        le=RESOLUTION_MAX,
        description="step of the wheel-speed commands (rounded to it); default exact",
        json_schema_extra={"unit": "rad/s"},
    )

    @field_validator("wheel_frictionloss", "wheel_damping")
    @classmethod
    def _resistance(cls, value):
        return per_wheel(value, 0.0, TORQUE_MAX)

    @field_validator("tire_friction")
    @classmethod
    def _tyres(cls, value):
        return per_wheel(value, 0.0, FRICTION_MAX, low_open=True)

    @field_validator("caster_friction")
    @classmethod
    def _casters(cls, value):
        return per_wheel(value, 0.0, FRICTION_MAX)


def resolve_scene(scene: str | PathLike[str] | None) -> Path:
    """The scene file to load; FileNotFoundError if there is none.

    ``None`` is ``models/cody/scene.xml``. A relative path is looked up from the working
    directory first, then in the models shipped with the package, so
    ``models/cody/scene.xml`` (as written from the repository root) and
    ``cody/scene.xml`` both work from anywhere.
    """
    if scene is None:
        return C.CODY_SCENE_XML
    path = Path(scene)
    if not path.is_absolute() and not path.exists():
        shipped = [base / path for base in (DATA_DIR, MODEL_DIR) if (base / path).is_file()]
        path = shipped[0] if shipped else path
    if not path.is_file():
        raise FileNotFoundError(
            f"MuJoCo scene {str(scene)!r} not found (nor among the shipped models)"
        )
    return path
