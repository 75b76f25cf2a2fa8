"""Lockstep physics for the MuJoCo plant: one control period of many runs, stepped in C.

:meth:`MujocoRobot.apply <haic_mj.plants.mujoco.robot.MujocoRobot.apply>` hands every
active run's ``MjModel``/``MjData`` to :class:`Lockstep`, which steps all of them through
the period in one call of a ``mujoco.batch.Batch`` and returns the state after every
substep, so the slip diagnostics are read from one array of the whole batch instead of
being sampled between Python calls of ``mj_step``.

Why it stays bitwise the plain ``mj_step`` loop of each run, at any thread count: a batch
simulation is its ``mjSTATE_INTEGRATION`` row — the full physics state, every user input
(controls, applied forces) and the solver's warm start (``mjSTATE_WARMSTART``) — and
``mj_step`` reads nothing else. Each period loads every run's row from its own data,
steps the rows on the batch's threads and loads each row back into the run's data, warm
start and warning counters included. Simulation ``i`` is run ``i`` and the batch is
persistent (an ``MjData`` per simulation), so the rest of the last substep's data
(contacts, constraint forces), which only ``contacts()`` reads, is fetched on demand
(:meth:`Lockstep.solved`) instead of copied every period. ``mujoco.rollout`` cannot do
this with ``nthread`` > 0: it starts each run from a given warm start, but the one a run
ends with stays in a scratch data shared by the runs of a thread, so the next period
would start from the wrong one. ``tests/test_mujoco_lockstep.py`` checks the period
against the plain loop, warm start and contacts included, a run in any batch, and 1 and
2 threads.

Like a rollout, the batch stops a run at its first MuJoCo warning of the period and pads
the rest of its output (each period's warning counters start from zero, as a rollout's
do); the rest of that period is then stepped on, a call per further warning, as the plain
loop goes on, so a run with a warning goes on bitwise as it always did and still ends
with its reason.

With ``threads`` > 1 the batch's threads (the caller's among them) share the runs, all in
C; only the copies in and out of the rows run on the calling thread. The runner uses this
only with a live viewer: otherwise it cuts a batch into parts on threads, each part's
plant on one thread, which also overlaps the loop's Python with physics
(:func:`haic_mj.runner.loop.simulate_batch`; ``benchmarks/mujoco_loop.py --threads-only``
measures both).
"""

from __future__ import annotations

import mujoco
import numpy as np
from mujoco import batch

_STATE = int(mujoco.mjtState.mjSTATE_FULLPHYSICS)
_ROW = int(mujoco.mjtState.mjSTATE_INTEGRATION)  # state, inputs and warm start


class Lockstep:
    """Steps the runs of a batch through one control period (see the module docstring).

    Args:
        model: the shared model (all per-run copies have its sizes).
        threads: threads that step runs at once, the calling thread included (1: it alone).
    """

    def __init__(self, model: mujoco.MjModel, threads: int = 1) -> None:
        self.model = model
        self.nstate = mujoco.mj_stateSize(model, _STATE)
        self.nq, self.nv = model.nq, model.nv
        self.threads = max(1, int(threads))
        self._batch: batch.Batch | None = None  # made at the first period, grown as needed
        self._models: list[mujoco.MjModel] = []  # each simulation's model, as last stepped
        self._solved = mujoco.MjData(model)  # a simulation's whole data, for solved()
        self._held: list[mujoco.MjData] = []  # the data each simulation last stepped
        self._rows: list[np.ndarray] = []
        self.counts = np.zeros((0, mujoco.mjtWarning.mjNWARNING.value), dtype=np.int64)

    def qpos(self, states: np.ndarray) -> np.ndarray:
        """The ``qpos`` part of ``states`` (``(..., nstate)``)."""
        return states[..., 1 : 1 + self.nq]

    def qvel(self, states: np.ndarray) -> np.ndarray:
        """The ``qvel`` part of ``states`` (``(..., nstate)``)."""
        return states[..., 1 + self.nq : 1 + self.nq + self.nv]

    def step(
        self,
        models: list[mujoco.MjModel],
        datas: list[mujoco.MjData],
        nstep: int,
        sims: np.ndarray | None = None,
    ) -> np.ndarray:
        """Step ``datas[j]`` (with ``models[j]``) ``nstep`` times, inputs held as set.

        ``sims`` (sorted, default ``0, 1, ...``) are the batch's simulations the runs use;
        the plant passes each run's index, so that :meth:`solved` finds a run's last solve.

        Returns:
            ``(len(datas), nstep, nstate)``: the full physics state after every substep
            (time, qpos, qvel, ...). Each data is left after its last substep, with its
            positions and position and velocity sensors brought up to date (:func:`derive`),
            and its warning counters those of this period, also in :attr:`counts`
            (``(len(datas), mjNWARNING)``), so the plant reads them in one array.
        """
        n = len(datas)
        states = np.empty((n, nstep, self.nstate))
        if n == 0:
            self.counts = self.counts[:0]
            return states
        sims = np.arange(n, dtype=np.int32) if sims is None else np.asarray(sims, np.int32)
        b = self._sized(int(sims[-1]) + 1)
        rows, warnings = self._rows, [d.warning for d in datas]
        for s, m, d in zip(sims.tolist(), models, datas, strict=True):
            mujoco.mj_getState(m, d, rows[s], _ROW)
            self._models[s], self._held[s] = m, d
        before = np.array([w.number for w in warnings])
        b.warning[sims, :, 0] = [w.lastinfo for w in warnings]
        b.warning[sims, :, 1] = 0  # each period counts from zero, as a rollout does
        b.set_models(self._models)
        b.rollout(nstep, record=(_STATE,), ids=None if n == b.nsim else sims,
                  out={_STATE: states})  # fmt: skip
        for j in np.flatnonzero(b.warning[sims, :, 1].any(axis=1)):  # stopped at a warning
            self._finish(b, int(sims[j]), states[j])
        for s, m, d in zip(sims.tolist(), models, datas, strict=True):
            mujoco.mj_setState(m, d, rows[s], _ROW)
            derive(m, d)
        after = b.warning[sims]
        for j in np.flatnonzero(after[:, :, 1].any(axis=1) | before.any(axis=1)):
            warnings[j].lastinfo[:], warnings[j].number[:] = after[j, :, 0], after[j, :, 1]
        self.counts = after[:, :, 1].astype(np.int64)
        return states

    def solved(self, sim: int, d: mujoco.MjData) -> mujoco.MjData:
        """Simulation ``sim``'s whole data after the last substep it took — contacts,
        constraint forces — if it last stepped ``d`` and ``d`` has not moved since (else
        ``d``): the period copies only each run's state back, this the rest on demand."""
        if sim >= len(self._held) or self._held[sim] is not d:
            return d
        assert self._batch is not None
        full = self._solved
        self._batch.get_data(sim, full)
        moved = full.time != d.time or not np.array_equal(full.qpos, d.qpos)
        return d if moved or not np.array_equal(full.qvel, d.qvel) else full

    def close(self) -> None:
        """Stop the batch's threads (they also stop when the plant is dropped)."""
        self._batch, self._rows, self._models, self._held = None, [], [], []

    def _sized(self, nsim: int) -> batch.Batch:
        """The batch, with room for ``nsim`` simulations (made again only when needed)."""
        if self._batch is None or self._batch.nsim < nsim:
            self._batch = batch.Batch(self.model, nsim, nthread=self.threads, persistent=True)
            self._rows = list(self._batch.state)  # each simulation's row, a view
            self._models, self._held = [self.model] * nsim, [self._solved] * nsim  # none yet
        return self._batch

    @staticmethod
    def _finish(b: batch.Batch, sim: int, out: np.ndarray) -> None:
        """The rest of a period the batch stopped at a warning, stepped on as a plain loop
        would: a call per further warning, each taking at least the step that warned."""
        nstep = out.shape[0]
        done = nstep if nstep < 2 or out[-1, 0] != out[-2, 0] else _steps_done(out[:, 0])
        while done < nstep:
            rest = b.rollout(nstep - done, record=(_STATE,), ids=[sim])[_STATE][0]
            took = _steps_done(rest[:, 0])
            out[done : done + took] = rest[:took]
            done += took


def derive(m: mujoco.MjModel, d: mujoco.MjData) -> None:
    """What the plant reads after a period, brought up to date for the state reached:
    positions (body, geom and site poses) and the position and velocity sensors (the
    mocap pose, the wheel encoders). The same numbers ``mj_forward`` gives them, at a
    fraction of its cost: the collision and constraint solve it would add are redone by
    the next step anyway, and nothing here changes the state, inputs or warm start the step starts
    from. Acceleration-stage quantities of the last substep (``qacc``, contacts and their
    forces, acceleration sensors) stay in the batch: :meth:`Lockstep.solved`."""
    mujoco.mj_kinematics(m, d)
    mujoco.mj_comPos(m, d)
    mujoco.mj_sensorPos(m, d)
    mujoco.mj_comVel(m, d)
    mujoco.mj_sensorVel(m, d)


def _steps_done(times: np.ndarray) -> int:
    """Substeps the batch took: after a warning it pads its output with copies of the
    last state, so time repeats exactly (a real substep always moves it, even MuJoCo's
    reset after a bad acceleration)."""
    stalled = np.flatnonzero(times[1:] == times[:-1])
    return int(stalled[0]) + 1 if stalled.size else len(times)
