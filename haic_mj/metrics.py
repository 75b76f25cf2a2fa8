"""Performance metrics of the thesis, per goal attempt, the stop rule, and the runs.csv row.

* ``c[k] = zᵀQz + uᵀRu`` with ``Q = diag(1, 1, 1/π²)``, ``R = I`` (4-3): ``z[k]`` is the true
  goal-frame pose at period ``k`` and ``u[k]`` the input applied over that period;
* ``J = Σ_{k=0..N} c[k] = J_xy + J_θ + J_u`` (4-4), N the convergence step, or the last
  step of the attempt when it never converged;
* converged at the first ``k`` with ``|x|, |ẋ|, |θ|, |θ̇|`` all below ``conv_tol`` (1e-3),
  ``ẋ = v cosθ`` and ``θ̇ = ω`` in the goal frame; y is left out on purpose: HAIC keeps a
  y offset that grows with ε (section 3-4);
* optionally ``|y| < conv_y_tol`` as well (``metrics.conv_y_tol``; off by default);
* reached: the attempt's stop rule (not its timeout) ended it (:class:`StopRule`, the
  scenario's ``stop`` section); with ``stop.rho_tol`` the rule judges the whole pose;
* reached by the thesis rule: the same test with |x| < ``x_tol`` for the position and y
  left out, as the thesis judged (``reached_thesis_rule``; tolerance and duration rules).
  It shows beside ``reached`` what a y offset does to a verdict: HAIC at ε = 0.05 parks
  ~13 cm beside the goal and passes the thesis rule;
* settled: ``|θ| < settle_theta`` at every period of the final ``settle_window`` seconds of
  the attempt — the report's reading of "θ settles" in section 4-2 (Figures 4-14 to 4-17).

Beside these core columns, runs.csv holds the per-attempt columns that components declare
(:class:`DeclaredColumns`): a controller's ``counter`` signals (MPC's failed solves) as
their increase over the attempt, and a plant's diagnostic reductions (MuJoCo's wheel slip)
as the mean or peak over the attempt's periods. No component or column name is written
here: :func:`declared_columns` reads them from the registry and the components' specs.

Imports only the leaf modules and :mod:`haic_mj.registry`; the scenario objects it reads
(a variant, its ``stop`` section) are passed in.
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from haic_mj import registry

#: Q = diag(1, 1, 1/π²) of (4-3): normalises the largest starting error of every dimension to 1.
Q_THETA = 1.0 / np.pi**2

#: runs.csv's own columns, in order, before the columns the components declare.
CORE_COLUMNS = (
    "variant", "controller", "disturbance", "level", "run", "lap", "goal",
    "start_x", "start_y", "start_theta", "reached", "t_reached", "reached_thesis_rule",
    "converged", "t_conv",
    "J", "J_xy", "J_theta", "J_u", "c_N", "x_N", "y_N", "theta_N",
    "x_end", "y_end", "theta_end", "settled",
)  # fmt: skip
#: ... and the last ones, after them.
TAIL_COLUMNS = ("steps", "status")
#: The columns of runs.csv that hold text (the others are numbers or booleans).
TEXT_COLUMNS = frozenset({"variant", "controller", "disturbance", "level", "status"})


def stage_cost(z: np.ndarray, u: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The three terms of ``c[k]`` (4-4): ``(x² + y², θ²/π², v² + ω²)``, each ``(B,)``."""
    c_xy = z[:, 0] * z[:, 0] + z[:, 1] * z[:, 1]
    c_th = Q_THETA * (z[:, 2] * z[:, 2])
    c_u = u[:, 0] * u[:, 0] + u[:, 1] * u[:, 1]
    return c_xy, c_th, c_u


def is_converged(
    z: np.ndarray, u: np.ndarray, tol: float, y_tol: float | None = None
) -> np.ndarray:
    """The thesis' convergence test (section 4-1), per run.

    ``y_tol`` adds ``|y| < y_tol``. The thesis leaves y out, which makes a start such as
    ``[0, 1, 0]`` at rest "converged" at k = 0 — ``aic_limit.yaml`` needs the bound.
    """
    xdot = u[:, 0] * np.cos(z[:, 2])
    ok = (
        (np.abs(z[:, 0]) < tol)
        & (np.abs(xdot) < tol)
        & (np.abs(z[:, 2]) < tol)
        & (np.abs(u[:, 1]) < tol)
    )
    if y_tol is not None:
        ok &= np.abs(z[:, 1]) < y_tol
    return ok


def within_tolerance(z: np.ndarray, u: np.ndarray, stop) -> np.ndarray:
    """The ``tolerance`` stop rule's test (the scenario's ``stop`` section), per run."""
    if stop.rho_tol is None:
        ok = within_thesis_rule(z, u, stop)
        return ok & (np.abs(z[:, 1]) < stop.y_tol) if stop.y_tol is not None else ok
    return _at_rest(z, u, stop) & (np.hypot(z[:, 0], z[:, 1]) < stop.rho_tol)


def within_thesis_rule(z: np.ndarray, u: np.ndarray, stop) -> np.ndarray:
    """The tolerance test with y left out, as the thesis judged convergence (4-3)."""
    return _at_rest(z, u, stop) & (np.abs(z[:, 0]) < stop.x_tol)


def _at_rest(z: np.ndarray, u: np.ndarray, stop) -> np.ndarray:
    """Heading, speed and turn rate within the stop rule's bounds."""
    return (
        (np.abs(z[:, 2]) < stop.theta_tol)
        & (np.abs(u[:, 0]) < stop.v_tol)
        & (np.abs(u[:, 1]) < stop.omega_tol)
    )


def periods(seconds: float, dt: float) -> int:
    """A duration as a whole number of control periods (at least one)."""
    return max(1, round(seconds / dt))


def lap_goal(attempt: int, n_goals: int) -> tuple[int, int]:
    """runs.csv's ``lap`` and ``goal`` (both from 1) of goal attempt ``attempt`` (from 0)."""
    return attempt // n_goals + 1, attempt % n_goals + 1


def attempt_index(lap: int, goal: int, n_goals: int) -> int:
    """The goal attempt (from 0) of runs.csv's ``lap`` and ``goal``: :func:`lap_goal` undone."""
    return (lap - 1) * n_goals + goal - 1


class AttemptMetrics:
    """Running metrics of the current goal attempt of each of ``B`` runs.

    The runner calls :meth:`begin` with the pose each attempt starts from, :meth:`update`
    once per period for the runs that are active, and :meth:`restart` for the runs that
    begin a new attempt.
    """

    def __init__(
        self, B: int, conv_tol: float, settle_theta: float, conv_y_tol: float | None = None
    ):
        self.conv_tol = float(conv_tol)
        self.conv_y_tol = conv_y_tol
        self.settle_theta = float(settle_theta)
        self.J_xy = np.zeros(B)
        self.J_theta = np.zeros(B)
        self.J_u = np.zeros(B)
        self.steps = np.zeros(B, dtype=np.int64)  # periods done in this attempt
        self.N = np.full(B, -1, dtype=np.int64)  # convergence step, -1 while not converged
        self.c_N = np.full(B, np.nan)
        self.z_N = np.full((B, 3), np.nan)
        self.z_start = np.full((B, 3), np.nan)  # global pose the attempt started from
        self.z_end = np.full((B, 3), np.nan)  # latest pose of the attempt
        self.theta_streak = np.zeros(B, dtype=np.int64)  # periods in a row with |θ| small
        self.tol_streak = np.zeros(B, dtype=np.int64)  # periods in a row within the stop rule
        self.thesis_streak = np.zeros(B, dtype=np.int64)  # ... within it with y left out

    def begin(self, mask: np.ndarray, pose: np.ndarray) -> None:
        """Note the global pose the attempts in ``mask`` start from (runs.csv ``start_*``)."""
        self.z_start[mask] = pose[mask]

    def restart(self, mask: np.ndarray) -> None:
        """Start the attempts in ``mask`` afresh: every array back to its initial value."""
        counts = (self.steps, self.theta_streak, self.tol_streak, self.thesis_streak)
        for arr in (self.J_xy, self.J_theta, self.J_u, *counts):
            arr[mask] = 0
        for values in (self.c_N, self.z_N, self.z_start, self.z_end):
            values[mask] = np.nan
        self.N[mask] = -1

    def update_tolerance(
        self, active: np.ndarray, within: np.ndarray, within_thesis: np.ndarray
    ) -> np.ndarray:
        """Count periods in a row within the stop rule (and the thesis rule); returns the
        stop rule's streak lengths."""
        self.thesis_streak = _streak(active, within_thesis, self.thesis_streak)
        self.tol_streak = _streak(active, within, self.tol_streak)
        return self.tol_streak

    def update(self, active: np.ndarray, z: np.ndarray, u: np.ndarray) -> np.ndarray:
        """Account period ``k`` of the active runs; returns the mask of runs converging now.

        Cost accumulates up to and including the convergence step N; afterwards only the
        final pose (for runs that go on, e.g. the ``duration`` stop rule) is tracked.
        """
        c_xy, c_th, c_u = stage_cost(z, u)
        counting = active & (self.N < 0)
        self.J_xy += np.where(counting, c_xy, 0.0)
        self.J_theta += np.where(counting, c_th, 0.0)
        self.J_u += np.where(counting, c_u, 0.0)
        now = counting & is_converged(z, u, self.conv_tol, self.conv_y_tol)
        self.N[now] = self.steps[now]
        # c_N and z_N: at convergence, or (for unconverged runs) the latest period.
        track = counting
        self.c_N[track] = (c_xy + c_th + c_u)[track]
        self.z_N[track] = z[track]
        self.z_end[active] = z[active]
        small = np.abs(z[:, 2]) < self.settle_theta
        streak = np.where(small, self.theta_streak + 1, 0)
        self.theta_streak = np.where(active, streak, self.theta_streak)
        self.steps += active
        return now

    @property
    def J(self) -> np.ndarray:
        return self.J_xy + self.J_theta + self.J_u


def _streak(active: np.ndarray, within: np.ndarray, streak: np.ndarray) -> np.ndarray:
    """Periods in a row with ``within``, counted for the active runs only."""
    return np.where(active, np.where(within, streak + 1, 0), streak)


@dataclass(frozen=True)
class StopRule:
    """When a goal attempt ends, in control periods (the scenario's ``stop`` section).

    ``converged`` ends it at the convergence step N, ``tolerance`` once the tolerances
    have held for ``hold`` periods, ``duration`` only at ``timeout`` (reached when the
    tolerance held over the final ``hold`` periods); every rule ends it at ``timeout``.
    """

    stop: Any  # the scenario's Stop: rule and tolerances
    timeout: int  # periods per attempt
    hold: int  # periods the tolerance must hold
    settle_n: int  # periods of the 'settled' window (duration rule only; 0: not assessed)

    @classmethod
    def of(cls, stop, settle_window: float, dt: float) -> StopRule:
        """The rule of a variant's ``stop`` section and the scenario's ``settle_window``."""
        settle_n = periods(settle_window, dt) if stop.rule == "duration" else 0
        return cls(stop, periods(stop.timeout, dt), periods(stop.hold, dt), settle_n)

    def judge(
        self, metrics: AttemptMetrics, active: np.ndarray, z: np.ndarray, u: np.ndarray,
        bad: np.ndarray,
    ) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
        """Account period ``z, u`` and decide which attempts end with it.

        ``bad`` marks runs that end now for their health (never *reached*).

        Returns:
            ``(reached, ended)``, each a ``(B,)`` bool mask.
        """
        converged_now = metrics.update(active, z, u)
        within, thesis = within_tolerance(z, u, self.stop), within_thesis_rule(z, u, self.stop)
        streak = metrics.update_tolerance(active, within, thesis)
        held = active & (streak >= max(self.hold, 1))
        timed_out = metrics.steps >= self.timeout
        if self.stop.rule == "converged":
            reached = converged_now
        elif self.stop.rule == "tolerance":
            reached = held
        else:  # duration: judged at the end, on the final `hold` periods
            reached = held & timed_out
        reached &= ~bad
        return reached, active & (reached | timed_out | bad)


# ---------------------------------------------------------------- declared columns


def component_columns(kind: str, cls: Any) -> dict[str, str]:
    """The per-attempt runs.csv columns a component class declares: column -> how.

    A controller's ``counter`` signals give a column of the same name (``"counter"``); a
    plant's diagnostics give one column per :class:`~haic_mj.signals.Reduction`
    (``"mean"`` or ``"peak"``).

    Raises:
        ComponentError: for a column declared on a signal that is not one number per run.
    """
    if kind == "controllers":
        pairs = [(s, s.name, "counter") for s in cls.signal_specs if s.kind == "counter"]
    elif kind == "plants":
        pairs = [(s, r.column, r.how) for s in cls.diagnostic_specs for r in s.reduce]
    else:
        return {}
    for spec, column, _ in pairs:
        if spec.shape != ():
            raise registry.ComponentError(
                f"{registry.NOUN[kind]} {cls.__name__}: runs.csv column {column!r} needs a "
                f"scalar signal, but {spec.name!r} has shape {spec.shape}"
            )
    return {column: how for _, column, how in pairs}


@functools.cache
def _builtins() -> tuple[tuple[registry.Kind, str], ...]:
    """``(kind, name)`` of every built-in plant, then controller, in registration order.

    Cached: the built-ins are registered once, when the registry is imported, and looking
    through the installed distributions' entry points on every call would cost more than
    a short batch.
    """
    kinds: tuple[registry.Kind, ...] = ("plants", "controllers")
    return tuple((k, n) for k in kinds for n in registry.names(k) if registry.is_builtin(k, n))


def declared_columns(scenario=None) -> dict[str, str]:
    """runs.csv's declared columns (column -> ``counter``, ``mean`` or ``peak``), in order.

    Those of every built-in component come first, plants then controllers in registration
    order, so every runs.csv has the same header and files from different scenarios
    concatenate; then those of the other components ``scenario`` uses (plugins), in the
    order its variants name them.

    Raises:
        ComponentError: for a plugin column that is one of the core columns.
    """
    pairs = list(_builtins())
    variants = scenario.variants if scenario is not None else ()
    pairs += [("plants", v.plant.type) for v in variants]
    pairs += [("controllers", v.controller) for v in variants]
    out: dict[str, str] = {}
    for kind, name in dict.fromkeys(pairs):
        for column, how in component_columns(kind, registry.get(kind, name)).items():
            if column in CORE_COLUMNS or column in TAIL_COLUMNS:
                raise registry.ComponentError(
                    f"{registry.NOUN[kind]} {name!r}: runs.csv column {column!r} is a core column"
                )
            out.setdefault(column, how)
    return out


def run_columns(scenario=None) -> tuple[str, ...]:
    """runs.csv's header: the core columns, the declared columns, then ``steps, status``."""
    return CORE_COLUMNS + tuple(declared_columns(scenario)) + TAIL_COLUMNS


class DeclaredColumns:
    """The per-attempt columns one variant's controller and plant declare, accumulated.

    A counter's column is its increase over the attempt (its value when the attempt ends
    minus its value when it began; counters start at 0 at ``reset``). A reduction's
    column is the mean (sum, then divided by the number of periods) or the NaN-ignoring
    peak of its diagnostic over the attempt's periods, empty when there were none.
    """

    def __init__(self, B: int, controller: Any, plant: Any):
        self.counters = tuple(component_columns("controllers", controller))
        self.reductions = tuple(
            (s.name, r.column, r.how) for s in plant.diagnostic_specs for r in s.reduce
        )
        both = set(self.counters) & {column for _, column, _ in self.reductions}
        if both:
            raise registry.ComponentError(
                f"runs.csv column {sorted(both)[0]!r} is declared by both "
                f"{controller.__name__} and {plant.__name__}"
            )
        self._at_start = {name: np.zeros(B) for name in self.counters}
        self._acc = {c: np.zeros(B) if how == "mean" else np.full(B, np.nan)
                     for _, c, how in self.reductions}  # fmt: skip
        self._periods = np.zeros(B, dtype=np.int64)

    @property
    def names(self) -> tuple[str, ...]:
        """The columns, counters first."""
        return (*self.counters, *(column for _, column, _ in self.reductions))

    @property
    def reduces(self) -> bool:
        """True when the plant's diagnostics are needed each period."""
        return bool(self.reductions)

    def restart(self, mask: np.ndarray) -> None:
        """Start the reductions afresh for the runs in ``mask`` (a new attempt)."""
        for _, column, how in self.reductions:
            self._acc[column][mask] = 0.0 if how == "mean" else np.nan
        self._periods[mask] = 0

    def accumulate(self, active: np.ndarray, diagnostics: dict[str, np.ndarray]) -> None:
        """Add a driven period's diagnostics to the active runs' reductions."""
        for name, column, how in self.reductions:
            acc = self._acc[column]
            if how == "mean":
                acc += np.where(active, diagnostics[name], 0.0)
            else:
                self._acc[column] = np.where(active, np.fmax(acc, diagnostics[name]), acc)
        self._periods += active

    def take(
        self, ended: np.ndarray, signals: Callable[[], dict[str, np.ndarray]]
    ) -> dict[int, dict[str, Any]]:
        """The columns of each ended attempt, by run position; its counters then begin anew.

        ``signals`` is the controller's ``signals`` method, called only if it has counters.
        """
        idx = [int(i) for i in np.flatnonzero(ended)]
        out: dict[int, dict[str, Any]] = {i: {} for i in idx}
        values = signals() if self.counters and idx else {}
        for name in self.counters:
            value, start = values[name], self._at_start[name]
            for i in idx:
                out[i][name] = int(value[i] - start[i])
            start[ended] = value[ended]
        for i in idx:
            n = self._periods[i]
            for _, column, how in self.reductions:
                acc = self._acc[column][i]
                out[i][column] = None if not n else float(acc / n if how == "mean" else acc)
        return out


class AttemptRows:
    """Makes the runs.csv rows of one batch of a variant, in the header's column order.

    Args:
        variant: the scenario variant (its names label every row).
        n_goals: goals per lap (``lap`` and ``goal`` from the attempt index).
        dt: the control period, s.
        rule: the variant's :class:`StopRule` (whether ``settled`` is assessed).
        declared: the declared columns of the variant's own components
            (:attr:`DeclaredColumns.names`); the writer leaves the header's others empty.
    """

    def __init__(self, variant, n_goals: int, dt: float, rule: StopRule, declared: Sequence[str]):
        self.labels = {
            "variant": variant.name,
            "controller": variant.controller_name,
            "disturbance": variant.disturbance,
            "level": variant.level,
        }
        self.n_goals = n_goals
        self.dt = dt
        self.settle_n = rule.settle_n
        # The thesis rule is a verdict of the tolerance and duration rules only.
        self.thesis_hold = max(rule.hold, 1) if rule.stop.rule != "converged" else 0
        self.declared = tuple(declared)

    def _thesis(self, m: AttemptMetrics, i: int, status: str) -> bool | None:
        """Whether the y-free rule held over the attempt's final ``hold`` periods."""
        if not self.thesis_hold:
            return None
        return bool(m.thesis_streak[i] >= self.thesis_hold) and status == "ok"

    def row(
        self, m: AttemptMetrics, i: int, *, run: int, attempt: int, reached: bool,
        status: str, own: dict[str, Any],
    ) -> dict[str, Any]:  # fmt: skip
        """The row of run position ``i``'s attempt that ends now.

        ``own`` holds the declared columns of the variant's components
        (:meth:`DeclaredColumns.take`).
        """
        conv = m.N[i] >= 0
        lap, goal = lap_goal(attempt, self.n_goals)
        dt, settle_n = self.dt, self.settle_n
        return {
            **self.labels,
            "run": run,
            "lap": lap,
            "goal": goal,
            **_pose_columns("start_{}", m.z_start[i]),
            "reached": reached,
            # When the tolerance streak that counted began (s into the attempt).
            "t_reached": round(float((m.steps[i] - m.tol_streak[i]) * dt), 9) if reached else None,
            "reached_thesis_rule": self._thesis(m, i, status),
            "converged": bool(conv),
            "t_conv": round(float(m.N[i] * dt), 9) if conv else None,
            "J": m.J[i],
            "J_xy": m.J_xy[i],
            "J_theta": m.J_theta[i],
            "J_u": m.J_u[i],
            "c_N": m.c_N[i],
            **_pose_columns("{}_N", m.z_N[i]),
            # Where the attempt ended (the _N values freeze at convergence).
            **_pose_columns("{}_end", m.z_end[i]),
            # Only meaningful when attempts run their full duration (not cut at convergence).
            "settled": bool(m.theta_streak[i] >= settle_n) if settle_n else None,
            **{c: own.get(c) for c in self.declared},
            "steps": int(m.steps[i]),
            "status": status,
        }


def _pose_columns(name: str, pose: np.ndarray) -> dict[str, Any]:
    """A pose's three runs.csv cells, ``name`` formatted with ``x``, ``y`` and ``theta``."""
    return {name.format(k): v for k, v in zip(("x", "y", "theta"), pose, strict=True)}
