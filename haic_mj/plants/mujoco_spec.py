"""What the MuJoCo plant declares, without importing ``mujoco``.

Its scenario parameters (:class:`MujocoParams`), its diagnostics and their runs.csv
columns (:data:`MUJOCO_DIAGNOSTICS`), its panels and capabilities, the sampling constants
of its diagnostics, and where a scene file is looked up (:func:`resolve_scene`). The plant
itself is :class:`haic_mj.plants.mujoco_robot.MujocoRobot`; keeping these declarations
apart lets schema, documentation and results code read them without loading MuJoCo.
"""

from __future__ import annotations

from os import PathLike
from pathlib import Path

from pydantic import Field, field_validator

from haic_mj import DATA_DIR, MODEL_DIR
from haic_mj import constants as C
from haic_mj.params import FRICTION_MAX, Num, StrictModel
from haic_mj.plants.mujoco_drivetrain import per_wheel
from haic_mj.signals import Panel, Reduction, SignalSpec

#: Below this rim speed (m/s) the longitudinal slip ratio is reported as 0: at a few mm/s
#: the ratio 1 − ground/rim measures the servo's and tyre's compliance, not slip (a wheel
#: starting from rest read 1.8 at 2.5 mm/s).
RIM_SPEED_EPS = 1e-2
#: Simulated time (s) the robot rests at the home keyframe to find its height on the floor.
SETTLE_TIME = 0.5
#: The most threads one plant may step its runs with.
THREADS_MAX = 64
#: Relative tolerance on ``T / timestep`` being a whole number.
PERIOD_RTOL = 1e-9
#: Largest wheel breakaway torque (N·m) or viscous loss (N·m·s/rad): 10x the stall torque.
TORQUE_MAX = 10.0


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
        description="threads stepping a batch's runs at once (results do not depend on it)",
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


def _diag(name: str, unit: str, group: str, label: str, doc: str, *reduce: Reduction):
    return SignalSpec(name, (), unit, group=group, labels=(label,), reduce=reduce, doc=doc)


#: The diagnostics of :attr:`MujocoRobot.diagnostics` and their runs.csv columns: mean and
#: peak slip per wheel, peak lateral slip speed per attempt. Listed in runs.csv's column
#: order (each wheel's mean, then its peak), which differs from the dict's key order
#: (:data:`DIAGNOSTIC_KEYS`).
MUJOCO_DIAGNOSTICS: tuple[SignalSpec, ...] = (
    _diag("slip_left", "", "slip", "slip_left", "mean longitudinal slip ratio, left",
          Reduction("slip_left_mean", "mean")),
    _diag("slip_left_peak", "", "plant", "slip_left_peak", "largest |slip| of the left wheel",
          Reduction("slip_left_peak", "peak")),
    _diag("slip_right", "", "slip", "slip_right", "mean longitudinal slip ratio, right",
          Reduction("slip_right_mean", "mean")),
    _diag("slip_right_peak", "", "plant", "slip_right_peak", "largest |slip|, right wheel",
          Reduction("slip_right_peak", "peak")),
    _diag("lateral_slip", "m/s", "slip", "lateral_slip", "mean sideways speed of the axle"),
    _diag("lateral_slip_peak", "m/s", "plant", "lateral_slip_peak", "largest sideways speed",
          Reduction("lateral_slip_peak", "peak")),
    _diag("wheel_speed_left", "rad/s", "wheels", "left", "mean wheel joint speed, left"),
    _diag("wheel_speed_right", "rad/s", "wheels", "right", "mean wheel joint speed, right"),
    _diag("saturated", "", "plant", "saturated", "1 if a wheel command was clipped"),
    _diag("warnings", "", "plant", "warnings", "MuJoCo warnings since reset"),
)  # fmt: skip

#: The keys of :attr:`MujocoRobot.diagnostics` in the dict's order (recorded series follow it).
DIAGNOSTIC_KEYS: tuple[str, ...] = (
    "slip_left",
    "slip_right",
    "slip_left_peak",
    "slip_right_peak",
    "lateral_slip",
    "lateral_slip_peak",
    "wheel_speed_left",
    "wheel_speed_right",
    "saturated",
    "warnings",
)

#: The viewer panels of the plant's diagnostics (their ``group``).
MUJOCO_PANELS: tuple[Panel, ...] = (
    Panel("wheels", "wheel speeds (rad/s) — MuJoCo"),
    Panel("slip", "wheel and lateral slip — MuJoCo"),
    Panel("plant", "other plant diagnostics — MuJoCo"),
)

#: What disturbances may ask of the plant (:data:`haic_mj.plants.base.CAPABILITIES`);
#: implemented by :class:`haic_mj.plants.mujoco_capabilities.MujocoCapabilities`.
MUJOCO_CAPABILITIES: frozenset[str] = frozenset({"push", "friction", "drivetrain", "caster"})


def resolve_scene(scene: str | PathLike[str] | None) -> Path:
    """The scene file to load (see ``MujocoRobot``); FileNotFoundError if there is none.

    A relative path is looked up from the working directory first, then in the models
    shipped with the package, so ``models/cody/scene.xml`` (as written from the
    repository root) and ``cody/scene.xml`` both work from anywhere.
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
