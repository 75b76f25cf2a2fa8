"""Lockstep physics for the MuJoCo plant: one control period of many runs, stepped in C.

:meth:`MujocoRobot.apply <haic_mj.plants.mujoco.robot.MujocoRobot.apply>` hands every
active run's ``MjModel``/``MjData`` to :class:`Lockstep`, which steps all of them through
the period in one call of a ``mujoco.batch.Batch`` and returns the state after every
substep, so the slip diagnostics are read from one array of the whole batch instead of
being sampled between Python calls of ``mj_step``.

Why it stays bitwise the plain ``mj_step`` loop of each run, at any thread count: a batch
simulation is its ``mjSTATE_INTEGRATION`` row — the full physics state, every user input
(controls, applied forces) and the solver's warm start (``mjSTATE_WARMSTART``). Each
period loads every run's row from its own data, steps the rows on the batch's threads
(each simulation on its own ``MjData``: the batch is persistent) and copies each
simulation's whole data back into the run's, warm start, contacts and warning counters
included. ``mujoco.rollout`` cannot do this with ``nthread`` > 0: it starts each run
from a given warm start but keeps the warm start it ends with only in a scratch data
shared by the runs of a thread, so the next period would start from the wrong one.
``tests/test_mujoco_lockstep.py`` checks the period against the plain loop, a run in any
batch and with 1 or 2 threads.

Like a rollout, the batch stops a run at its first MuJoCo warning of the period and pads
the rest of its output (each period's warning counters start from zero, as a rollout's
do); then the rest of that period is stepped one ``mj_step`` at a time, as before
lockstep, so a run with a warning goes on bitwise as it always did and still ends with
its reason.

With ``threads`` > 1 the batch's threads (the caller's among them) share the runs, all in
C; only the copies in and out of the rows run on the calling thread
(``benchmarks/mujoco_loop.py --threads-only`` measures what two threads gain).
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

    def qpos(self, states: np.ndarray) -> np.ndarray:
        """The ``qpos`` part of ``states`` (``(..., nstate)``)."""
        return states[..., 1 : 1 + self.nq]

    def qvel(self, states: np.ndarray) -> np.ndarray:
        """The ``qvel`` part of ``states`` (``(..., nstate)``)."""
        return states[..., 1 + self.nq : 1 + self.nq + self.nv]

    def step(
        self, models: list[mujoco.MjModel], datas: list[mujoco.MjData], nstep: int
    ) -> np.ndarray:
        """Step ``datas[j]`` (with ``models[j]``) ``nstep`` times, inputs held as set.

        Returns:
            ``(len(datas), nstep, nstate)``: the full physics state after every substep
            (time, qpos, qvel, ...). Each data is left after its last substep, with its
            positions and position and velocity sensors brought up to date (:func:`derive`).
        """
        n = len(datas)
        states = np.empty((n, nstep, self.nstate))
        if n == 0:
            return states
        b = self._sized(n)
        for j, (m, d) in enumerate(zip(models, datas, strict=True)):
            mujoco.mj_getState(m, d, b.state[j], _ROW)
            b.warning[j, :, 0] = d.warning.lastinfo  # numbers start from zero, as a rollout's
        b.warning[:n, :, 1] = 0
        b.set_models(list(models) + [self.model] * (b.nsim - n))
        b.rollout(nstep, record=(_STATE,), ids=None if n == b.nsim else np.arange(n),
                  out={_STATE: states})  # fmt: skip
        for j, (m, d) in enumerate(zip(models, datas, strict=True)):
            b.get_data(j, d)
            _finish(m, d, states[j])
        return states

    def close(self) -> None:
        """Stop the batch's threads (they also stop when the plant is dropped)."""
        self._batch = None

    def _sized(self, n: int) -> batch.Batch:
        """The batch, with room for ``n`` runs (made again only when a call needs more)."""
        if self._batch is None or self._batch.nsim < n:
            self._batch = batch.Batch(self.model, n, nthread=self.threads, persistent=True)
        return self._batch


def _finish(m: mujoco.MjModel, d: mujoco.MjData, out: np.ndarray) -> None:
    """After the batch: the rest of a period it stopped at a warning, stepped as a plain
    loop would, then the positions and sensors at the state reached (:func:`derive`)."""
    nstep = out.shape[0]
    times = out[:, 0]
    done = nstep if nstep < 2 or times[-1] != times[-2] else _steps_done(times)
    for t in range(done, nstep):
        mujoco.mj_step(m, d)
        mujoco.mj_getState(m, d, out[t], _STATE)
    derive(m, d)


def derive(m: mujoco.MjModel, d: mujoco.MjData) -> None:
    """What the plant reads after a period, brought up to date for the state reached:
    positions (body, geom and site poses) and the position and velocity sensors (the
    mocap pose, the wheel encoders). The same numbers ``mj_forward`` gives them, at a
    fraction of its cost: the collision and constraint solve it would add are redone by
    the next step anyway, and nothing here changes the state, inputs or warm start the step starts
    from. Acceleration-stage quantities (``qacc``, contact forces, acceleration
    sensors) are left as the last substep computed them."""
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
