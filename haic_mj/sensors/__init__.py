"""The pose observation model and its faults, between the plant's true pose and the frames.

* :mod:`~haic_mj.sensors.pose` — :class:`PoseSensor`, the thesis' sensor: the true pose
  plus white Gaussian noise (4-5);
* :mod:`~haic_mj.sensors.faults` — :class:`SensorFaults`, what a real sensor adds (noise,
  bias, outliers, dropouts holding the last frame, latency), configured by the ``sensor``
  disturbance :class:`SensorFault`;
* :mod:`~haic_mj.sensors.stream` — :class:`BlockStream`, the one per-run random block
  stream both draw from (:data:`BLOCK` periods at a time, so batching never changes a
  run's numbers).

The sensors import :mod:`haic_mj.frames`, :mod:`haic_mj.params` and the parameter base
class in :mod:`haic_mj.disturbances.base`; nothing here knows a plant or a controller.
"""

from haic_mj.sensors.faults import WIDTH, SensorFault, SensorFaultParams, SensorFaults
from haic_mj.sensors.pose import PoseSensor
from haic_mj.sensors.stream import BLOCK, BlockStream

__all__ = [
    "BLOCK",
    "WIDTH",
    "BlockStream",
    "PoseSensor",
    "SensorFault",
    "SensorFaultParams",
    "SensorFaults",
]
