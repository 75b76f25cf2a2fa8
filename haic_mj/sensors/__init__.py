"""The pose observation model and its faults, between the plant's true pose and the frames.

* :mod:`~haic_mj.sensors.pose` — ``PoseSensor``, the thesis' sensor: the true pose
  plus white Gaussian noise (4-5);
* :mod:`~haic_mj.sensors.faults` — ``SensorFaults``, what a real sensor adds (noise,
  bias, outliers, dropouts holding the last frame, latency), configured by the ``sensor``
  disturbance ``SensorFault``;
* :mod:`~haic_mj.sensors.stream` — ``BlockStream``, the one per-run random block
  stream both draw from (``BLOCK`` periods at a time, so batching never changes a
  run's numbers).

The sensors import :mod:`haic_mj.frames`, :mod:`haic_mj.params` and the base
classes in :mod:`haic_mj.disturbances.base`; nothing here knows a plant or a controller.
Import each name from its module.
"""
