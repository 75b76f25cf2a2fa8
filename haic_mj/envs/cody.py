"""``haic_mj/CodyPose-v0``: one episode is one haic-mj run of the ``policy`` controller.

The environment does not re-implement the testbed: an episode is the runner's closed
loop (:class:`~haic_mj.runner.loop.ClosedLoop`) of one run of a scenario whose only
controller is ``policy`` (:mod:`haic_mj.controllers.policy`), with the agent as the
policy. Each control period is split where the controller acts: ``reset`` and the end
of ``step`` are the period's first half (goals, world disturbances, the pose sensor and
its faults: the observation), ``step(action)`` the rest (the policy controller's clip,
health, the stop rule, the plant, the end of goal attempts). So the plant, the sensor,
the disturbances, the task draws and the stop rule are those of a haic-mj run, bitwise.

* observation: (L1) of the policy controller, ``(x, y, cos θ, sin θ)`` of the observed
  pose in the current goal's frame, float64;
* action: ``(v, ω)`` in the robot's limits (L2), clipped to them as the controller does;
* reward: ``−c[k]``, the thesis' stage cost (4-3) ``c[k] = x² + y² + θ²/π² + v² + ω²`` of
  the true goal-frame pose at period k and the input applied over it (after the clip),
  unscaled, per period: an episode's return is ``−Σ c[k]``, J (4-4) summed to its end;
* terminated: the run ended before its timeout (the scenario's stop rule held on its last
  goal, or the run failed its health check: a non-finite input or a sick plant);
  truncated: it ended at the timeout of its last goal attempt (``stop.timeout``; with
  the ``duration`` rule, every run). ``info["reached"]`` at the end is the scenario's own
  verdict: every goal attempt of the run reached;
* seeds: ``reset(seed=s)`` is run ``s`` of the scenario at its own ``seed`` key: the start
  and disturbance draws (:mod:`haic_mj.scenario.tasks`) and the sensor streams
  (:mod:`haic_mj.runner.rng`) of ``haic-mj run``'s run s. ``reset()`` without a seed
  draws the run index from the env's ``np_random``.

:class:`CodyPoseVectorEnv` steps ``num_envs`` runs as one lockstep batch (one
:class:`~haic_mj.plants.mujoco.MujocoRobot` with a ``MjData`` per run), with
Gymnasium's next-step autoreset: a sub-environment that ended is reset at the next
``step`` (its action ignored), into a batch of its own for that episode, so every run is
bitwise the run of the single env with the same seed.
"""

from __future__ import annotations

import functools
from collections.abc import Mapping, Sequence
from typing import Any

import gymnasium
import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from haic_mj import api
from haic_mj.controllers.base import Observation, checked_pose
from haic_mj.controllers.policy import ACTION_HIGH, ACTION_LOW, OBS_DIM, observation
from haic_mj.frames import to_goal_frame
from haic_mj.metrics import stage_cost
from haic_mj.runner.loop import ClosedLoop
from haic_mj.scenario import Scenario, ScenarioError
from haic_mj.scenario.tasks import RandomStarts
from haic_mj.scenario.yaml_io import parse, read_text

ENV_ID = "haic_mj/CodyPose-v0"
#: Run indices ``reset()`` draws from when it is given no seed.
RUNS = 2**31
#: (L1): x, y unbounded (a kidnap or a far start), cos θ and sin θ in [-1, 1].
OBSERVATION_SPACE = spaces.Box(
    np.array([-np.inf, -np.inf, -1.0, -1.0]), np.array([np.inf, np.inf, 1.0, 1.0]), dtype=np.float64
)
ACTION_SPACE = spaces.Box(ACTION_LOW, ACTION_HIGH, dtype=np.float64)


# ------------------------------------------------------------------ the scenario of an env


def _raw(source: str | Mapping[str, Any] | Scenario) -> dict:
    """The scenario's mapping as written (``extends`` merged), before any validation."""
    if isinstance(source, Scenario):
        return dict(source.raw)
    if isinstance(source, Mapping):
        return dict(source)
    path = api.scenario_path(source)
    try:
        raw = parse(path, read_text(path))[0]
    except Exception:  # unreadable: load() below says why, in its one line
        raw = {"extends": None}
    return dict(api.load(path).raw) if "extends" in raw else raw


@functools.lru_cache(maxsize=16)
def _cached(source: str, plant: str | None, disturbance: str, level: str,
            overrides: tuple[str, ...]) -> Scenario:  # fmt: skip
    return task_scenario(source, plant, disturbance, level, overrides)


def task_scenario(
    source: str | Mapping[str, Any] | Scenario = "robustness",
    plant: str | None = None,
    disturbance: str = "nominal",
    level: str = "none",
    overrides: Sequence[str] = (),
) -> Scenario:
    """The scenario an env runs: ``source`` with the agent as its only controller, one
    cell of its robustness suite (``disturbance``, ``level``), the plant ``plant`` (its
    own when None), no grid, design or frontier, then ``overrides`` (``--set`` items).

    Raises:
        ScenarioError: an unknown cell or plant, or what loading the scenario says.
    """
    raw = _raw(source)
    raw["controllers"] = [{"type": "policy", "label": "agent"}]
    for key in ("grid", "design", "frontier"):
        raw.pop(key, None)
    if isinstance(raw.get("report"), dict):
        raw["report"] = {**raw["report"], "primary": None}
    raw["record"] = {"enabled": False}
    suite = raw.get("suite")
    if isinstance(suite, dict):
        levels = suite.get(disturbance)
        cell = levels.get(level) if isinstance(levels, dict) else None
        if cell is None:
            cells = ", ".join(f"{c}/{lv}" for c, levels in suite.items() for lv in levels)
            raise ScenarioError(f"no suite cell {disturbance}/{level}; the scenario has: {cells}")
        raw["suite"] = {disturbance: {level: cell}}
    elif (disturbance, level) != ("nominal", "none"):
        raise ScenarioError(f"the scenario has no suite, so no cell {disturbance}/{level}")
    if plant is not None and (raw.get("plant") or {}).get("type") != plant:
        raw["plant"] = {"type": plant}
    return api.load(raw, list(overrides))


def run_starts(scenario: Scenario, runs: np.ndarray) -> np.ndarray:
    """The start of each run: its own draw for random starts (any index), else the
    scenario's start table, whose rows repeat."""
    starts = scenario.model.starts
    if isinstance(starts, RandomStarts):
        return starts.draw(scenario.model.seed, runs, scenario.goal_sequence()[0])
    table = scenario.start_poses()
    return table[runs % len(table)]


# ------------------------------------------------------------------ the closed loop, split


class StepLoop(ClosedLoop):
    """The closed loop of a batch of episodes, each period split at its action.

    :meth:`observe_now` is a period's first half, :meth:`finish` the rest, in the order
    of :meth:`ClosedLoop.period`; the policy controller's callable returns the agent's
    action, so the controller's clip and signals are a haic-mj run's.
    """

    def __init__(self, scenario: Scenario, runs: Sequence[int]):
        super().__init__(scenario, 0, np.asarray(runs, dtype=np.int64))
        self.action = np.zeros((len(self.runs), 2))
        self.ctrl.fn = lambda obs: self.action  # type: ignore[attr-defined]

    def _start_poses(self, scenario: Scenario) -> np.ndarray:
        """Each run's start from :func:`run_starts`, so a run index need not be below the
        scenario's ``repeats``."""
        return run_starts(scenario, self.runs)

    def observe_now(self) -> np.ndarray:
        """Goals, world disturbances and the sensor of period k: the observations (L1)."""
        active = ~self.done
        self.goal = self.goals_now(self.k, active)
        self.z_g, self.o = self.observe(self.k, self.goal, active)
        return observation(checked_pose(Observation.first(self.o)))

    def finish(self, action: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The rest of period k with the agent's ``action`` ``(B, 2)``.

        Returns:
            ``(reward, terminated, truncated)``, each ``(B,)``; 0 and False for runs that
            had ended before.
        """
        k, active = self.k, ~self.done
        self.action = np.array(action, dtype=float).reshape(len(self.runs), 2)
        u = self.act(k, self.o, active)
        bad = self.health(u, self.goal, active)
        z = to_goal_frame(self.z_g, self.goal)
        self.record(k, self.goal, self.z_g, z, self.o, u, active)
        reached, ended = self.rule.judge(self.metrics, active, z, u, bad)
        timed_out = self.metrics.steps >= self.rule.timeout
        self.drive(u, active)
        self.end_attempts(ended, reached, bad)
        self.k += 1
        over = self.done & active
        reward = np.where(active, -np.sum(stage_cost(z, u), axis=0), 0.0)
        truncated = over & timed_out & ~bad
        return reward, over & ~truncated, truncated

    def reached(self, i: int) -> bool:
        """The scenario's verdict on run ``i``'s episode: every goal attempt reached."""
        return all(r["reached"] for r in self.rows if r["run"] == int(self.runs[i]))


def _run(seed: int | None, rng: np.random.Generator) -> int:
    return int(seed) if seed is not None else int(rng.integers(RUNS))


# ------------------------------------------------------------------ the environments


class CodyPoseEnv(gymnasium.Env):
    """One Cody robot driving to the goals of a scenario (see the module docstring).

    Args:
        plant: ``"unicycle"`` or ``"mujoco"`` (or any registered plant); None: the
            scenario's own.
        scenario: a shipped scenario's name, a YAML file or a mapping: its task
            distribution (starts, goals, stop rule, sensor, ``dt``); default the
            robustness suite.
        disturbance, level: the suite cell whose disturbances act (default none).
        overrides: ``--set`` items applied last (``["seed=1000", "stop.timeout=30"]``).
    """

    metadata: dict[str, Any] = {"render_modes": []}  # noqa: RUF012 (Gymnasium's attribute)

    def __init__(self, plant: str | None = None, scenario: Any = "robustness",
                 disturbance: str = "nominal", level: str = "none",
                 overrides: Sequence[str] = ()) -> None:  # fmt: skip
        self.scenario = _scenario(scenario, plant, disturbance, level, overrides)
        self.observation_space = OBSERVATION_SPACE
        self.action_space = ACTION_SPACE

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        self.loop = StepLoop(self.scenario, [_run(seed, self.np_random)])
        return self.loop.observe_now()[0], {"run": int(self.loop.runs[0])}

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        reward, terminated, truncated = self.loop.finish(np.reshape(action, (1, 2)))
        obs = self.loop.observe_now()[0]
        info: dict[str, Any] = {"run": int(self.loop.runs[0])}
        if self.loop.done[0]:
            info["reached"] = self.loop.reached(0)
        return obs, float(reward[0]), bool(terminated[0]), bool(truncated[0]), info


def _scenario(scenario: Any, plant, disturbance, level, overrides) -> Scenario:
    """The env's scenario; loaded once per distinct name and options (a SyncVectorEnv of
    32 envs loads it once)."""
    if isinstance(scenario, str):
        return _cached(scenario, plant, disturbance, level, tuple(overrides))
    return task_scenario(scenario, plant, disturbance, level, overrides)


class CodyPoseVectorEnv(VectorEnv):
    """``num_envs`` Cody runs in one lockstep batch, next-step autoreset.

    The arguments are those of :class:`CodyPoseEnv`. ``reset(seed=s)`` gives sub-env i
    the seed ``s + i`` (a list gives each its own), as Gymnasium's vector envs do.
    """

    metadata: dict[str, Any] = {"autoreset_mode": AutoresetMode.NEXT_STEP}  # noqa: RUF012

    def __init__(self, num_envs: int = 1, plant: str | None = None, scenario: Any = "robustness",
                 disturbance: str = "nominal", level: str = "none",
                 overrides: Sequence[str] = ()) -> None:  # fmt: skip
        self.num_envs = num_envs
        self.scenario = _scenario(scenario, plant, disturbance, level, overrides)
        self.single_observation_space = OBSERVATION_SPACE
        self.single_action_space = ACTION_SPACE
        self.observation_space = batch_space(OBSERVATION_SPACE, num_envs)
        self.action_space = batch_space(ACTION_SPACE, num_envs)
        self.batches: list[tuple[StepLoop, np.ndarray]] = []

    def reset(self, *, seed: int | Sequence[int | None] | None = None, options: dict | None = None):
        n = self.num_envs
        seeds = [seed + i for i in range(n)] if isinstance(seed, int) else seed or [None] * n
        if len(seeds) != n:
            raise ValueError(f"reset: {len(seeds)} seeds for {n} sub-environments")
        self.rngs = [seeding.np_random(s)[0] for s in seeds]
        self.obs, self.runs = np.zeros((n, OBS_DIM)), np.zeros(n, dtype=np.int64)
        self.batches = []
        self._start(np.arange(n), seeds)
        self.ended = np.zeros(n, dtype=bool)
        return self.obs.copy(), self._info()

    def _start(self, slots: np.ndarray, seeds: Sequence[int | None]) -> None:
        """New episodes for the sub-envs ``slots``, one batch, their first observation."""
        runs = [_run(s, self.rngs[i]) for i, s in zip(slots, seeds, strict=True)]
        loop = StepLoop(self.scenario, runs)
        self.obs[slots] = loop.observe_now()
        self.runs[slots] = runs
        self.batches.append((loop, slots.copy()))

    def step(self, actions):
        n = self.num_envs
        actions = np.asarray(actions, dtype=float).reshape(n, 2)
        reward, reached = np.zeros(n), np.zeros(n, dtype=bool)
        terminated, truncated = np.zeros((2, n), dtype=bool)
        restart = np.flatnonzero(self.ended)
        for _, slots in self.batches:  # a sub-env that is reset now leaves its old batch
            slots[np.isin(slots, restart)] = -1
        self.batches = [(loop, slots) for loop, slots in self.batches if (slots >= 0).any()]
        for loop, slots in self.batches:
            live = slots >= 0
            r, te, tr = loop.finish(np.where(live[:, None], actions[np.maximum(slots, 0)], 0.0))
            obs = loop.observe_now()
            mine = slots[live]
            reward[mine], terminated[mine], truncated[mine] = r[live], te[live], tr[live]
            self.obs[mine] = obs[live]
            for j in np.flatnonzero(live & (te | tr)):
                reached[slots[j]] = loop.reached(int(j))
        if len(restart):
            self._start(restart, [None] * len(restart))
        self.ended = terminated | truncated
        info = self._info()
        info["reached"], info["_reached"] = reached, self.ended.copy()
        return self.obs.copy(), reward, terminated, truncated, info

    def _info(self) -> dict[str, np.ndarray]:
        """Each sub-env's run index (Gymnasium's vector info: a value and a mask per key)."""
        return {"run": self.runs.copy(), "_run": np.ones(self.num_envs, dtype=bool)}
