"""Scheduled disturbances: what the world does to a run, one module per disturbance.

The thesis ends on HAIC's weak spot — it "is not robust against large sudden value
changes" (5-2, 5-3) — and names the real-world causes on Cody: wheels that slip,
casters that jam, a drivetrain that ignores small inputs, and a pose sensor over Wi-Fi.
Each disturbance is one of those, configured in a scenario (``disturbances:`` for every
variant, or ``suite:`` for a matrix of classes × levels) with a start time ``at`` in
seconds of run time:

=========== ======= ==========================================================
type        plants  effect
=========== ======= ==========================================================
kidnap      both    the robot is picked up and put down: global offset + spread
push        MuJoCo  a force (or impulse) on the chassis, robot or world frame
goal_change both    the current attempt's goal moves to a new pose
friction    MuJoCo  floor friction scale, per-tyre friction, low-friction patches
drivetrain  MuJoCo  per-wheel breakaway torque (deadband), torque limit, weak wheel
caster      MuJoCo  a caster jams: its contact gets sliding friction
sensor      both    extra noise, bias, outliers, dropouts (hold last), latency
=========== ======= ==========================================================

What lives where:

* :mod:`~haic_mj.disturbances.base` — the contract: ``DisturbanceParams``, the base
  classes ``Disturbance`` and ``WorldDisturbance``, the latter's ``WorldContext``,
  ``Event``. It imports only :mod:`haic_mj.params`; a plugin imports it and nothing
  else from here.
* one module per world disturbance (``kidnap``, ``push``, ``goal_change``, ``friction``,
  ``drivetrain``, ``caster``): its ``Params`` model and its component class. They import
  ``base``, :mod:`haic_mj.params` and :mod:`haic_mj.frames`, never each other, a plant
  or a controller: a plant is reached only through ``ctx.plant``'s methods.
* :mod:`~haic_mj.disturbances.schedule` — ``DisturbanceSchedule``, which fires them
  through the registry, knowing none by name.
* The ``sensor`` disturbance belongs to the sensor: :mod:`haic_mj.sensors.faults`. Its
  names are importable from here too, imported on first use (the sensors import ``base``).

Import each name from its module; this front module holds no other name.

Randomness (kidnap spread, sensor outliers, dropouts) comes from each run's own
generator, so a run's disturbances do not depend on its batch or worker. Every
disturbance that fires is reported as an event (time, run, text).
"""

from __future__ import annotations

from typing import Any

#: Names that live in :mod:`haic_mj.sensors.faults`, kept importable from here.
_SENSOR_NAMES = ("SensorFault", "SensorFaultParams", "SensorFaults")


def __getattr__(name: str) -> Any:
    # Imported on first use: haic_mj.sensors imports base from this package.
    if name in _SENSOR_NAMES:
        from haic_mj.sensors import faults

        return getattr(faults, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
