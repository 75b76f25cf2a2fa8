"""The schedule that fires a variant's world disturbances on a batch, period by period.

It knows no disturbance by name: each scenario entry's component class comes from the
registry by its ``type``, and the schedule only calls the hooks of
:class:`~haic_mj.disturbances.base.WorldDisturbance` — in each period first ``tick`` of
every disturbance fired earlier (in entry order), then ``fire`` of every entry that is
due (in entry order). Entries of stage ``"sensor"`` are left to the sensor
(:class:`~haic_mj.sensors.faults.SensorFaults`).

This module imports :mod:`haic_mj.registry` and :mod:`haic_mj.disturbances.base`.
"""

from __future__ import annotations

import numpy as np

from haic_mj import registry
from haic_mj.disturbances.base import AT_TOL, WorldContext, WorldDisturbance


class DisturbanceSchedule:
    """Fires the world disturbances of one variant on a batch of runs.

    Args:
        specs: the variant's world disturbance entries: validated ``Params`` with their
            ``type``, or a list of them, one per batch row (an entry drawn per run), which
            becomes one disturbance per row, acting on that row alone.
        rngs: one generator per batch row: that run's world stream.
        dt: the control period in seconds.
    """

    def __init__(self, specs: list, rngs: list[np.random.Generator], dt: float):
        self.rngs = rngs
        self.dt = dt
        self._pending: list[tuple[float, WorldDisturbance, np.ndarray | None]] = []
        for spec in specs:
            s = spec[0] if isinstance(spec, list) else spec
            cls = registry.get("disturbances", s.type)
            if cls.stage != "world":
                continue
            if not issubclass(cls, WorldDisturbance):
                raise registry.ComponentError(
                    f"disturbance {s.type!r}: a world disturbance needs a method "
                    f"fire(ctx, idx); derive it from haic_mj.disturbances.base.WorldDisturbance"
                )
            if isinstance(spec, list):  # drawn per run: row i's own parameters
                self._pending += [(p.at, cls(p, dt), np.array([i])) for i, p in enumerate(spec)]
            else:
                self._pending.append((s.at, cls(s, dt), None))
        self._fired: list[WorldDisturbance] = []

    def before_period(self, k: int, plant, goal: np.ndarray, active: np.ndarray):
        """Apply what is due at period ``k``; returns ``(new_goal_or_None, events)``.

        ``goal`` is the ``(B, 3)`` global goal of each run's current attempt; when a
        disturbance moved some rows, a copy with the changed rows is returned (the runner
        tells the controller, as it does for a sequence's next goal). ``events`` are
        ``(row, text)`` pairs in the order things happened.
        """
        t = k * self.dt
        due = [(n, c, rows) for n, (at, c, rows) in enumerate(self._pending) if not t + AT_TOL < at]
        if not due and not self._fired:
            return None, []
        ctx = WorldContext(k, t, self.dt, plant, np.array(goal, dtype=float), self.rngs)
        for c in self._fired:
            c.tick(ctx)
        idx = np.flatnonzero(active)
        for _, c, rows in due:
            c.fire(ctx, idx if rows is None else np.intersect1d(idx, rows))
        self._fired += [c for _, c, _ in due]
        for n, _, _ in reversed(due):
            del self._pending[n]
        moved = ctx.goal.tobytes() != np.asarray(goal, dtype=float).tobytes()
        return (ctx.goal if moved else None), ctx.events
