"""The closed loop: the only place where plant, sensor, controller and metrics meet.

Each control period ``k`` of a batch of runs (docs/architecture.md, data flow) is one call
of :meth:`ClosedLoop.period`, one method per step::

    goals → observe → act → health → record → judge → drive → end attempts

A *batch* is one variant × a chunk of its runs, stepped together with numpy. Every run
owns its random generators (:func:`~haic_mj.runner.rng.run_rng`) and no computation mixes
runs, so a run's results are bitwise the same whatever batch or worker it lands in.

The loop knows no component by name: what a controller or plant emits, and which
per-attempt columns it declares, comes from their specs (:mod:`haic_mj.metrics`); where a
disturbance acts comes from its registered class's ``stage``.

Faults are contained per batch (docs/reliability.md): what a component does wrong — it
raises, returns another shape than ``(B, 2)`` or a pose than ``(B, 3)``, leaves out a
declared signal or returns an undeclared one — ends the batch's unfinished runs with the
status ``error: <one line>`` naming the component (:func:`describe_fault`), and the
batch comes back with :attr:`~haic_mj.runner.results.BatchResult.error` set, its
traceback beside it; a non-finite input ends only its own run that way. Nothing of it
reaches another batch, so every other variant's runs are what they would have been.

A run *diverges* (status ``diverged: ...``, its attempt ends, not reached) when its pose
becomes non-finite, when its cost ``c[k]`` does, or when its position leaves the disc of
radius :data:`DIVERGENCE_FACTOR` × (:data:`DIVERGENCE_FLOOR_M` + R) around the origin,
R the farthest of its start and the scenario's goals from the origin: 2 km for a start
and goals within 1 m. Each run's bound is its own (batch-independent), and far beyond
anything a controller that drives to its goals reaches.
"""

from __future__ import annotations

import time
import traceback
from collections.abc import Callable
from functools import partial
from typing import TYPE_CHECKING, Protocol

import numpy as np

from haic_mj import registry
from haic_mj.controllers.base import Observation
from haic_mj.disturbances.base import Event
from haic_mj.disturbances.schedule import DisturbanceSchedule
from haic_mj.frames import to_goal_frame
from haic_mj.metrics import (
    AttemptMetrics,
    AttemptRows,
    DeclaredColumns,
    StopRule,
    stage_cost,
)
from haic_mj.plants.base import Plant
from haic_mj.registry import controller_class, make_controller
from haic_mj.runner.parts import Part, in_parts, joined, with_plant_threads
from haic_mj.runner.results import BatchResult
from haic_mj.runner.rng import SENSOR_FAULTS, SENSOR_NOISE, WORLD, run_rngs
from haic_mj.scenario.errors import ScenarioError
from haic_mj.scenario.limits import printable
from haic_mj.scenario.tasks import FIRST_ENTRY_PART, DrawnEntry
from haic_mj.sensors.faults import SensorFaults
from haic_mj.sensors.pose import PoseSensor
from haic_mj.signals import SignalSpec
from haic_mj.testing import ContractError, first_use

if TYPE_CHECKING:
    from haic_mj.scenario import Scenario, Variant

#: A run diverges beyond this many times (DIVERGENCE_FLOOR_M + the farthest of its start
#: and the goals) from the origin (module docstring).
DIVERGENCE_FACTOR = 1000.0
DIVERGENCE_FLOOR_M = 1.0
#: The longest fault line (runs.csv's status, the summary line).
FAULT_CHARS = 240


class Observer(Protocol):
    """Watches a batch as it runs (the live Rerun stream uses it); it must not change data.

    ``on_period`` gets the same named arrays that go to record.npz (``t, attempt, goal,
    pose, pose_goal_frame, obs_goal_frame, u, c, ctrl.<signal>, plant.<diagnostic>``),
    each ``(B, ...)``, plus the ``active`` mask; ``on_event`` each disturbance as it fires;
    ``on_attempt`` the runs.csv rows of the attempts that ended in that period.
    """

    def on_batch(self, scenario: Scenario, vi: int, runs: np.ndarray) -> None: ...

    def on_period(self, k: int, frame: dict[str, np.ndarray], active: np.ndarray) -> None: ...

    def on_event(self, k: int, run: int, text: str) -> None: ...

    def on_attempt(self, rows: list[dict]) -> None: ...


def make_plant(cfg) -> Plant:
    """Build the plant a variant's ``plant`` section names (imported only when asked for)."""
    cls = registry.get("plants", cfg.type)
    return cls.from_params(cfg)


def split_disturbances(specs, seed: int, runs: np.ndarray) -> tuple[list, list]:
    """A variant's disturbances by stage: ``(world, sensor)``, each in the file's order.

    An entry with distributions (:class:`~haic_mj.scenario.tasks.DrawnEntry`, world only)
    becomes the list of its parameters drawn for each run of the batch, entry j from task
    part ``FIRST_ENTRY_PART + j`` of each run: the same draw in every variant and batch.
    """
    stage = {d.type: registry.get("disturbances", d.type).stage for d in specs}
    world = [
        d.for_runs(seed, runs, FIRST_ENTRY_PART + j) if isinstance(d, DrawnEntry) else d
        for j, d in enumerate(specs)
        if stage[d.type] == "world"
    ]
    return world, [d for d in specs if stage[d.type] == "sensor"]


class Recorder:
    """The time series of a batch: every ``every``-th period of each active run.

    Arrays are ``(B, samples, ...)``, created at a name's first sample, NaN where a run
    had ended; ``lengths`` counts each run's recorded samples.
    """

    def __init__(self, B: int, k_max: int, every: int, enabled: bool):
        self.B = B
        self.every = every
        self.samples = (k_max + every - 1) // every if enabled else 0
        self.series: dict[str, np.ndarray] = {}
        self.lengths = np.zeros(B, dtype=np.int64)

    def due(self, k: int) -> bool:
        return bool(self.samples) and k % self.every == 0

    def add(self, k: int, frame: dict[str, np.ndarray], active: np.ndarray) -> None:
        j = k // self.every
        for name, value in frame.items():
            arr = self.series.get(name)
            if arr is None:
                arr = np.full((self.B, self.samples, *np.shape(value)[1:]), np.nan)
                self.series[name] = arr
            arr[active, j] = np.asarray(value, dtype=float)[active]
        self.lengths[active] = j + 1


class ClosedLoop:
    """One batch: variant ``vi`` of ``scenario`` for the run indices ``runs``.

    :meth:`run` steps it to the end; each :meth:`period` reads like the data flow.
    """

    def __init__(
        self,
        scenario: Scenario,
        vi: int,
        runs: np.ndarray,
        progress: Callable[[int], None] | None = None,
        observer: Observer | None = None,
        part: Part | None = None,
    ):
        m = scenario.model
        self.variant = v = scenario.variants[vi]
        self.vi, self.runs, self.dt = vi, runs, m.dt
        self.progress, self.observer = progress, observer
        self.part = part or Part()  # alone, a batch is a part of one: its lock uncontended
        self.goals = scenario.goal_sequence()
        self.rule = StopRule.of(v.stop, m.metrics.settle_window, m.dt)
        self.k_max = len(self.goals) * self.rule.timeout
        if observer is not None:
            observer.on_batch(scenario, vi, runs)
        self._build(scenario)
        # Only this variant's own columns: the writer leaves the header's others empty, so
        # a worker imports no component its batch does not use.
        self.rows_of = AttemptRows(v, len(m.goals), m.dt, self.rule, self.columns.names)
        self.recorder = Recorder(len(runs), self.k_max, m.record.every, m.record.enabled)
        self._init_state()

    def _build(self, scenario: Scenario) -> None:
        """Plant, sensor, disturbances, controller and metrics of the batch."""
        m, v, runs = scenario.model, self.variant, self.runs
        B = len(runs)
        starts = self._start_poses(scenario)
        self.plant = make_plant(v.plant)
        self.plant.reset(starts)
        reach = np.maximum(np.hypot(starts[:, 0], starts[:, 1]),
                           np.hypot(self.goals[:, 0], self.goals[:, 1]).max())  # fmt: skip
        self.bound2 = (DIVERGENCE_FACTOR * (DIVERGENCE_FLOOR_M + reach)) ** 2  # squared: m²
        self.sensor = PoseSensor(v.sensor.variances(), run_rngs(m.seed, runs, SENSOR_NOISE))
        world, faults = split_disturbances(v.disturbances, m.seed, runs)
        self.schedule = DisturbanceSchedule(world, run_rngs(m.seed, runs, WORLD), m.dt)
        self.faults = SensorFaults(faults, B, run_rngs(m.seed, runs, SENSOR_FAULTS), m.dt)
        self.ctrl = make_controller(v.controller, v.params)
        ctrl_cls = controller_class(v.controller)
        self.unrecorded = {s.name for s in ctrl_cls.signal_specs if not s.record}
        self.metrics = AttemptMetrics(B, m.metrics.conv_tol, m.metrics.settle_theta,
                                      m.metrics.conv_y_tol)  # fmt: skip
        plant_cls = registry.get("plants", v.plant.type)
        self.columns = DeclaredColumns(B, ctrl_cls, plant_cls)

    def _start_poses(self, scenario: Scenario) -> np.ndarray:
        """Each run's start pose ``(B, 3)``: the scenario's, by run index."""
        return scenario.start_poses()[self.runs]

    def _init_state(self) -> None:
        B = len(self.runs)
        self.k = 0
        self.g = np.zeros(B, dtype=np.int64)  # attempt index into `goals`
        self.done = np.zeros(B, dtype=bool)
        self.changed = np.zeros(B, dtype=bool)  # the goal (frame) changed before this period
        self.fresh = np.ones(B, dtype=bool)  # an attempt begins this period
        self.override = np.full((B, 3), np.nan)  # a goal_change's goal, until its attempt ends
        self.status = np.array(["ok"] * B, dtype=object)
        self.error: str | None = None  # the batch's first fault, one line
        self.trace: str | None = None
        self.rows: list[dict] = []
        self.events: list[Event] = []
        self.step_s = np.zeros(self.k_max)

    def run(self) -> BatchResult:
        """Step every period until each run has done its goals (or the last timeout); a
        component's fault ends the runs still going (:meth:`fail`)."""
        try:
            while self.k < self.k_max and not self.done.all():
                if self.part.stop.is_set():
                    raise KeyboardInterrupt  # the batch's other part was interrupted
                self.period(self.k)
                self.k += 1
        except (Exception, SystemExit) as err:  # a component's fault: this batch's alone
            self.fail(describe_fault(err, culprits(self.variant)), _trace(err))
        rec = self.recorder
        return BatchResult(self.vi, self.runs, self.rows, rec.series, rec.lengths,
                           self.step_s[: self.k], events=self.events, error=self.error,
                           trace=self.trace)  # fmt: skip

    def fail(self, line: str, trace: str | None) -> None:
        """End every run still going with the status ``error: line``: a row for its
        attempt so far (the rows of attempts that ended before stay as they were)."""
        self.error, self.trace = self.error or line, self.trace or trace
        for i in np.flatnonzero(~self.done):
            self.status[i] = f"error: {line}"
            self.rows.append(self._row(int(i), False, {}))
        self.done[:] = True

    def period(self, k: int) -> None:
        """One control period of every active run."""
        active = ~self.done
        goal = self.goals_now(k, active)
        z_g, o = self.observe(k, goal, active)
        u = self.act(k, o, active)
        bad = self.health(u, goal, active)
        z = to_goal_frame(z_g, goal)
        self.record(k, goal, z_g, z, o, u, active)
        reached, ended = self.rule.judge(self.metrics, active, z, u, bad)
        self.drive(u, active)
        self.end_attempts(ended, reached, bad)

    # ------------------------------------------------------------------ the steps

    def goals_now(self, k: int, active: np.ndarray) -> np.ndarray:
        """Each run's global goal this period, after the world disturbances due now."""
        goal = self.goals[np.minimum(self.g, len(self.goals) - 1)]
        moved = ~np.isnan(self.override[:, 0])
        goal = np.where(moved[:, None], self.override, goal)
        new_goal, evs = self.schedule.before_period(k, self.plant, goal, active)
        self._note(k, evs)
        if new_goal is not None:
            jump = np.any(new_goal != goal, axis=1)
            self.override[jump] = new_goal[jump]
            goal = new_goal
            self.changed = self.changed | jump
        return goal

    def observe(
        self, k: int, goal: np.ndarray, active: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """The true global pose, and what the controller sees of it in the goal frame."""
        z_g = self.plant.pose
        if np.shape(z_g) != (len(self.runs), 3):
            raise registry.ComponentError(
                f"plant {self.variant.plant.type!r}: pose has shape {np.shape(z_g)}, "
                f"expected ({len(self.runs)}, 3)"
            )
        self.metrics.begin(self.fresh, z_g)
        o_g, evs = self.faults(k, self.sensor.observe(z_g), active)
        self._note(k, evs)
        return z_g, to_goal_frame(o_g, goal)

    def act(self, k: int, o: np.ndarray, active: np.ndarray) -> np.ndarray:
        """The controller's input for this period (zero for runs that are done)."""
        with self.part.turns:  # the parts' controllers take turns (runner/parts.py)
            if k == 0:
                self.ctrl.reset(Observation.first(o))
            t0 = time.perf_counter()
            u = self.ctrl.step(Observation(pose=o, goal_changed=self.changed, active=active))
            self.step_s[k] = time.perf_counter() - t0
        self._check_input(u)
        if k == 0:
            self._check_signals(self.ctrl.signals())
        return np.where(active[:, None], u, 0.0)

    def _check_input(self, u: np.ndarray) -> None:
        """Every step's input must be ``(B, 2)``: a plugin that returns another shape is
        told so by name here, instead of failing deep in the metrics."""
        B, name = len(self.runs), self.variant.controller
        if np.shape(u) != (B, 2):
            raise registry.ComponentError(
                f"controller {name!r}: step() returned shape {np.shape(u)}, expected ({B}, 2)"
            )

    def _check_signals(self, got: dict[str, np.ndarray]) -> None:
        """The signals (checked at the first step and whenever they are recorded) must be
        those the controller declares, in their shapes: a left-out one would silently lose
        a series, an undeclared one be silently written."""
        B, name = len(self.runs), self.variant.controller
        specs: tuple[SignalSpec, ...] = controller_class(name).signal_specs
        for spec in specs:
            if spec.name not in got:
                raise registry.ComponentError(
                    f"controller {name!r}: signals() lacks the declared signal {spec.name!r}"
                )
            if np.shape(got[spec.name]) != (B, *spec.shape):
                raise registry.ComponentError(
                    f"controller {name!r}: signal {spec.name!r} has shape "
                    f"{np.shape(got[spec.name])}, declared ({B}, *{spec.shape})"
                )
        extra = sorted(map(str, set(got) - {s.name for s in specs}))
        if extra:
            raise registry.ComponentError(f"controller {name!r}: signals() returned the "
                                          f"undeclared signal {extra[0]!r}")  # fmt: skip

    def health(self, u: np.ndarray, goal: np.ndarray, active: np.ndarray) -> np.ndarray:
        """Runs that end now, their status saying why; their input is zeroed.

        In this order: a diverged pose (non-finite, or beyond the run's bound), a
        non-finite input (the controller's fault: ``error``), a sick plant, a non-finite
        cost ``c[k]``: with a finite pose within its bound, that is an input too large to
        square or a non-finite goal.
        """
        x, y, theta = self.plant.pose.T
        gone = active & ~((x * x + y * y <= self.bound2) & np.isfinite(theta))
        for i in np.flatnonzero(gone):
            finite = np.isfinite([x[i], y[i], theta[i]]).all()
            why = f"position beyond {np.sqrt(self.bound2[i]):.3g} m of the origin"
            self.status[i] = f"diverged: {why if finite else 'non-finite pose'}"
        nan_u = active & ~gone & ~np.isfinite(u).all(axis=1)
        for i in np.flatnonzero(nan_u):
            line = f"controller {self.variant.controller!r}: step() returned a non-finite input"
            self.status[i] = f"error: {line}"
            self.error = self.error or f"{line} (run {int(self.runs[i])})"
        sick = active & ~gone & ~nan_u & ~self.plant.ok
        for i in np.flatnonzero(sick):
            warnings = "; ".join(self.plant.warnings(int(i)))
            self.status[i] = printable(f"plant: {warnings}")
        bad = gone | nan_u | sick
        cost_ok = np.isfinite(u[:, 0] * u[:, 0] + u[:, 1] * u[:, 1]) & np.isfinite(goal).all(1)
        huge = active & ~bad & ~cost_ok
        self.status[huge] = "diverged: non-finite cost"
        bad |= huge
        u[bad] = 0.0
        return bad

    def record(self, k, goal, z_g, z, o, u, active) -> None:
        """This period's named arrays to the series (every ``record.every``) and observer."""
        recording = self.recorder.due(k)
        if not recording and self.observer is None:
            return
        B = len(self.runs)
        frame = {
            "t": np.full(B, k * self.dt),
            "attempt": self.g.astype(float),
            "goal": goal,
            "pose": z_g,
            "pose_goal_frame": z,
            "obs_goal_frame": o,
            "u": u,
            "c": np.sum(stage_cost(z, u), axis=0),
        }
        signals = self.ctrl.signals()
        self._check_signals(signals)
        for name, value in signals.items():
            if name not in self.unrecorded:
                frame[f"ctrl.{name}"] = value
        for name, value in self.plant.diagnostics.items():
            frame[f"plant.{name}"] = value
        if recording:
            self.recorder.add(k, frame, active)
        if self.observer is not None:
            self.observer.on_period(k, frame, active)

    def drive(self, u: np.ndarray, active: np.ndarray) -> None:
        """Hold ``u`` over the period; what the plant reports of it joins the attempt."""
        if self.plant.skips_inactive:  # declared: it leaves the finished runs standing
            self.plant.apply(u, self.dt, active)
        else:
            self.plant.apply(u, self.dt)
        if self.columns.reduces:
            self.columns.accumulate(active, self.plant.diagnostics)

    def end_attempts(self, ended: np.ndarray, reached: np.ndarray, bad: np.ndarray) -> None:
        """Rows for the attempts that ended; their runs go on to the next goal or stop."""
        if ended.any():
            own = self.columns.take(ended, self.ctrl.signals)
            new = [self._row(i, bool(reached[i]), values) for i, values in own.items()]
            self.rows += new
            if self.progress is not None:
                self.progress(len(new))
            if self.observer is not None:
                self.observer.on_attempt(new)
        self.g[ended] += 1
        finished = ended & ((self.g >= len(self.goals)) | bad)
        self.done |= finished
        self.changed = ended & ~finished
        self.fresh = self.changed
        self.override[ended] = np.nan
        self.metrics.restart(self.changed)
        self.columns.restart(self.changed)

    def _row(self, i: int, reached: bool, own: dict) -> dict:
        run, attempt = int(self.runs[i]), int(self.g[i])
        return self.rows_of.row(self.metrics, i, run=run, attempt=attempt, reached=reached,
                                status=self.status[i], own=own)  # fmt: skip

    def _note(self, k: int, evs: list[tuple[int, str]]) -> None:
        """Keep the disturbances that fired (run position, text) and tell the observer."""
        for i, text in evs:
            self.events.append(Event(k, int(self.runs[i]), text))
            if self.observer is not None:
                self.observer.on_event(k, int(self.runs[i]), text)


def simulate_batch(
    scenario: Scenario,
    vi: int,
    runs: np.ndarray,
    progress: Callable[[int], None] | None = None,
    observer: Observer | None = None,
    part: Part | None = None,
) -> BatchResult:
    """Run variant ``vi`` for the given run indices as one numpy batch: with a plant's
    ``threads`` > 1 and no ``observer``, in that many parts on threads
    (:mod:`~haic_mj.runner.parts`), with the same results; with ``part``, as one of them
    (on this thread, not cut again)."""
    threads = int(getattr(scenario.variants[vi].plant, "threads", 1))
    if part is None and observer is None and threads > 1 and len(runs) > 1:
        one_thread = with_plant_threads(scenario, vi, 1)
        parts = np.array_split(runs, min(threads, len(runs)))
        return joined(vi, in_parts(partial(simulate_batch, one_thread, vi), parts, progress))
    # A diverging controller ends its run with status 'diverged'; numpy's overflow
    # warnings on the way there would only repeat that on stderr.
    with np.errstate(over="ignore", invalid="ignore"):
        try:
            loop = ClosedLoop(scenario, vi, runs, progress, observer, part)
        except (Exception, SystemExit) as err:  # a component that cannot be built
            return _unbuilt(scenario, vi, runs, err)
        return loop.run()


def _unbuilt(scenario: Scenario, vi: int, runs: np.ndarray, err: BaseException) -> BatchResult:
    """The result of a batch whose components could not be built: an error row per run."""
    m, v = scenario.model, scenario.variants[vi]
    line = describe_fault(err, culprits(v))
    rule = StopRule.of(v.stop, m.metrics.settle_window, m.dt)
    rows_of = AttemptRows(v, len(m.goals), m.dt, rule, ())
    metrics = AttemptMetrics(len(runs), m.metrics.conv_tol, m.metrics.settle_theta)
    rows = [rows_of.row(metrics, i, run=int(r), attempt=0, reached=False,
                        status=f"error: {line}", own={}) for i, r in enumerate(runs)]  # fmt: skip
    return BatchResult(vi, runs, rows, {}, np.zeros(len(runs), dtype=np.int64), np.zeros(0),
                       error=line, trace=_trace(err))  # fmt: skip


# ------------------------------------------------------------------ faults in words


def culprits(variant: Variant) -> dict[type, str]:
    """The classes of a variant's components (and of its disturbances' parameters), each
    with the name a fault line calls it by; empty when one does not resolve (its own
    error then names it)."""
    try:
        plant = variant.plant.type
        found = {controller_class(variant.controller): f"controller {variant.controller!r}",
                 registry.get("plants", plant): f"plant {plant!r}"}  # fmt: skip
        for d in variant.disturbances:
            cls = registry.get("disturbances", d.type)
            found.setdefault(cls, f"disturbance {d.type!r}")
            found.setdefault(cls.Params, f"disturbance {d.type!r}")
    except registry.ComponentError:
        return {}
    return found


def _label(obj: object, found: dict[type, str]) -> str | None:
    """The name of the component ``obj`` is (or whose class it is), None for another."""
    for cls, label in found.items():
        if isinstance(obj, cls) or (isinstance(obj, type) and issubclass(obj, cls)):
            return label
    return None


def describe_fault(err: BaseException, found: dict[type, str]) -> str:
    """One line for a fault: the component that broke and what it did.

    A check's own :class:`~haic_mj.registry.ComponentError` already names it. Otherwise
    the component is the outermost frame of the traceback that is a method of one of
    ``found`` (the loop's call into it, e.g. ``step()``); an attribute that a component
    lacks names that component, whoever looked it up (a plant declaring ``push`` without
    the method). With no component frame the line says where it broke.
    """
    if isinstance(err, registry.ComponentError):
        return _fault_line(str(err))
    what = f"{type(err).__name__}: {err}" if str(err) else type(err).__name__
    frames = [f for f, _ in traceback.walk_tb(err.__traceback__)]
    label, frame = None, frames[-1] if frames else None
    for f in frames:
        name = _label(f.f_locals.get("self", f.f_locals.get("cls")), found)
        if name is not None:
            label, frame = name, f
            break
    method = f"{frame.f_code.co_name}()" if frame is not None else "?"
    if isinstance(err, AttributeError):
        owner = _label(err.obj, found)
        if owner is not None and owner != label:
            by = label or "the runner"
            return _fault_line(f"{owner}: has no attribute {err.name!r}, which {by} {method} uses")
    if label is None:
        module = frame.f_globals.get("__name__", "?") if frame is not None else "?"
        return _fault_line(f"{what} (in {method} of {module})")
    return _fault_line(f"{label}: {method} raised {what}")


def _fault_line(text: str, limit: int = FAULT_CHARS) -> str:
    """``text`` as one printable line of at most ``limit`` characters (non-printables as
    ``?``, cut with ``...``): a status cell. Not :func:`haic_mj.scenario.errors.one_line`,
    which escapes them, whole, for an error line that must keep every character."""
    text = printable(" ".join(text.split()))
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _trace(err: BaseException) -> str:
    return "".join(traceback.format_exception(type(err), err, err.__traceback__))


def replay(
    scenario: Scenario, vi: int, runs: np.ndarray, observer: Observer | None = None
) -> BatchResult:
    """Simulate runs of variant ``vi`` again, recording their time series.

    For viewers of results whose series were not kept (``record.enabled: false``, as in
    the sweep): a run is bitwise deterministic whatever batch it is in, so the replayed
    run is exactly the run of runs.csv — with its series and disturbance events.
    """
    record = scenario.model.record.model_copy(update={"enabled": True})
    model = scenario.model.model_copy(update={"record": record})
    return simulate_batch(scenario.model_copy(update={"model": model}), vi, runs, None, observer)


def preflight(scenario: Scenario) -> None:
    """Build every distinct plant once and check the control period against it, then put
    each component that haic-mj does not ship through the quick contract check.

    What only a plant knows (a missing scene file, a period that is not a whole number
    of physics steps), or a plugin that breaks the contract (a wrong shape, runs that mix,
    a missing signal: :func:`haic_mj.testing.first_use`), then fails before any results
    directory exists. The check builds its own instances and generators: it changes no
    run's results.

    Raises:
        ScenarioError: one line naming the scenario and the problem.
    """
    seen = []
    where = scenario.path or scenario.name
    for v in scenario.variants:
        if v.plant in seen:
            continue
        seen.append(v.plant)
        try:
            make_plant(v.plant).check_period(scenario.model.dt)
        except (FileNotFoundError, ValueError) as err:
            raise ScenarioError(f"{where}: plant: {err}") from None
    try:
        first_use(scenario)
    except ContractError as err:
        raise ScenarioError(f"{where}: {err}") from None
