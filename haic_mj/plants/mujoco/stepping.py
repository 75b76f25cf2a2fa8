"""Lockstep physics for the MuJoCo plant: one control period of many runs, stepped in C.

:meth:`MujocoRobot.apply <haic_mj.plants.mujoco.robot.MujocoRobot.apply>` hands every
active run's ``MjModel``/``MjData`` to :class:`Lockstep`, which steps each run through the
period with ``mujoco.rollout`` and returns the state after every substep, so the slip
diagnostics are read from one array of the whole batch instead of being sampled between
Python calls of ``mj_step``.

Why one rollout per run, on the run's own ``MjData``: a rollout restarts from the
``mjSTATE_FULLPHYSICS`` state, which leaves out the solver's warm start; handing it the
run's own data, with its warm start as ``initial_warmstart`` and every user input
(``mjSTATE_USER``: controls, applied forces) as the control, steps exactly the
``mj_step`` sequence of a plain loop and leaves the data where that loop would, warm start
included — bitwise, checked by ``tests/test_mujoco_lockstep.py``. A pooled rollout
(``nthread`` > 0) steps runs on scratch data and would lose that warm start.

A rollout stops at a run's first MuJoCo warning and pads the rest of its output; then
the rest of that period is stepped one ``mj_step`` at a time, as before lockstep, so a run
with a warning goes on bitwise as it always did and still ends with its reason.

With ``threads`` > 1 the runs are shared among Python threads; MuJoCo releases the GIL
while it steps, so two cores step two runs at once (``benchmarks/mujoco_loop.py``).
"""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor

import mujoco
import numpy as np
from mujoco import rollout

_STATE = int(mujoco.mjtState.mjSTATE_FULLPHYSICS)
_INPUTS = int(mujoco.mjtState.mjSTATE_USER)


class Lockstep:
    """Steps the runs of a batch through one control period (see the module docstring).

    Args:
        model: the shared model (all per-run copies have its sizes).
        threads: Python threads that step runs at once (1: the calling thread only).
    """

    def __init__(self, model: mujoco.MjModel, threads: int = 1) -> None:
        self.nstate = mujoco.mj_stateSize(model, _STATE)
        self.ninput = mujoco.mj_stateSize(model, _INPUTS)
        self.nq, self.nv = model.nq, model.nv
        self.threads = max(1, int(threads))
        self._pool = ThreadPoolExecutor(self.threads) if self.threads > 1 else None
        self._scratch = [_Scratch(self) for _ in range(self.threads)]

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
        states = np.empty((len(datas), nstep, self.nstate))

        def share(t: int) -> None:  # thread t steps runs t, t + threads, ...
            for j in range(t, len(datas), self.threads):
                self._scratch[t].period(models[j], datas[j], states[j : j + 1])

        if self._pool is None:
            share(0)
        else:
            list(self._pool.map(share, range(self.threads)))
        return states

    def close(self) -> None:
        """Stop the threads (the plant does this when it is reset or dropped)."""
        if self._pool is not None:
            self._pool.shutdown(wait=True)
            self._pool = None


class _Scratch:
    """One thread's rollout and input arrays, reused every period (no allocation per run)."""

    def __init__(self, lock: Lockstep) -> None:
        self.roll = rollout.Rollout(nthread=0)
        self.start = np.empty((1, lock.nstate))
        self.warm = np.empty((1, lock.nv))
        self.inputs = np.empty((1, 0, lock.ninput))

    def period(self, m: mujoco.MjModel, d: mujoco.MjData, out: np.ndarray) -> None:
        """One run's period: a rollout on its own data, then the rest after a warning."""
        nstep = out.shape[1]
        if self.inputs.shape[1] != nstep:
            self.inputs = np.empty((1, nstep, self.inputs.shape[2]))
        mujoco.mj_getState(m, d, self.start[0], _STATE)
        mujoco.mj_getState(m, d, self.inputs[0, 0], _INPUTS)
        self.inputs[0, 1:] = self.inputs[0, 0]  # held over the period
        self.warm[0] = d.qacc_warmstart
        self.roll.rollout(
            [m], [d], self.start, self.inputs, control_spec=_INPUTS, skip_checks=True,
            nstep=nstep, initial_warmstart=self.warm, state=out, sensordata=None,
        )  # fmt: skip
        times = out[0, :, 0]
        done = nstep if nstep < 2 or times[-1] != times[-2] else _steps_done(times)
        for t in range(done, nstep):  # stopped at a warning: go on as a plain loop would
            mujoco.mj_step(m, d)
            mujoco.mj_getState(m, d, out[0, t], _STATE)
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
    """Substeps a rollout took: after a warning it pads its output with copies of the
    last state, so time repeats exactly (a real substep always moves it, even MuJoCo's
    reset after a bad acceleration)."""
    stalled = np.flatnonzero(times[1:] == times[:-1])
    return int(stalled[0]) + 1 if stalled.size else len(times)
