"""The texts of a run's event log: goal attempts, declared signal changes, disturbances.

Every event is ``(k, level, text)``: the control period it happened in, a Rerun text-log
level name (:data:`INFO`, ...) and one line. They come from three places:

* attempts — runs.csv rows: the goal an attempt drives to, its convergence, its end.
  Attempts follow each other without a gap: attempt ``a`` starts at the period after
  attempt ``a − 1`` ended and lasts ``steps`` periods, so the times follow from runs.csv
  alone and are exact whatever ``record.every`` is;
* changes of the signals a controller lists in ``event_signals`` (scalars holding a
  mode, such as HAIC's switch precisions (3-36)): one event per sample where any of them
  changes, naming each one's old and new value, prefixed with the first one's plot group;
* disturbances — the runner's events (events.csv).

A run's log opens with the run itself: its seed and the disturbances as drawn for it
(:func:`run_event`). What the 3D view and the timeline draw of each disturbance is
what its component declares (``marks``, :mod:`haic_mj.disturbances.base`):
:func:`run_disturbances` builds a run's entries as the runner does, with their drawn
parameters, and :func:`active` says when each is on.

No Rerun import: the levels are the names Rerun's ``TextLogLevel`` accepts.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence

import numpy as np

from haic_mj import registry
from haic_mj.disturbances.base import Disturbance, Mark, Track
from haic_mj.runner.loop import split_disturbances
from haic_mj.scenario import Scenario
from haic_mj.viz.layout import Series, attempt_of

INFO, WARN, ERROR, DEBUG = "INFO", "WARN", "ERROR", "DEBUG"

Event = tuple[int, str, str]


def goal_text(a: int, n_goals: int, goal: Iterable[float]) -> str:
    """``goal z<g> (lap <l>): drive to x = ..., y = ..., θ = ...°`` for attempt ``a``."""
    x, y, th = (float(v) for v in goal)
    return (
        f"goal z{a % n_goals + 1} (lap {a // n_goals + 1}): drive to x = {x:.4g}, "
        f"y = {y:.4g}, θ = {math.degrees(th):.4g}°"
    )


def attempt_events(rows: list[dict], goals: np.ndarray, n_goals: int, dt: float) -> list[Event]:
    """Goal changes, convergence and attempt ends of one run, from its runs.csv ``rows``.

    Args:
        rows: the run's rows, in any order.
        goals: the scenario's goal sequence ``(A, 3)`` (goals × laps).
        n_goals: goals per lap.
        dt: the control period (s).
    """
    events, k0 = [], 0
    for row in sorted(rows, key=lambda r: (r["lap"], r["goal"])):
        a = attempt_of(row, n_goals)
        events.append((k0, INFO, goal_text(a, n_goals, goals[min(a, len(goals) - 1)])))
        if row["converged"]:
            events.append(converged_event(row, k0, dt))
        events.append(end_event(row, k0 + row["steps"] - 1))
        k0 += row["steps"]
    return events


def converged_event(row: dict, k0: int, dt: float) -> Event:
    """The moment attempt ``row`` (started at period ``k0``) met the convergence rule."""
    text = f"goal z{row['goal']} (lap {row['lap']}): converged, t_conv = {row['t_conv']:g} s"
    return (k0 + round(row["t_conv"] / dt), INFO, text)


def end_event(row: dict, k: int) -> Event:
    """The end of attempt ``row`` at period ``k``: ERROR when a failure ended the run,
    WARN when the attempt did not converge."""
    if row["status"] != "ok":
        level = ERROR
    else:
        level = INFO if row["converged"] else WARN
    conv = f"converged at {row['t_conv']:g} s" if row["converged"] else "not converged"
    settled = {True: ", settled", False: ", not settled", None: ""}[row.get("settled")]
    if row.get("reached") is not None:
        settled += ", reached" if row["reached"] else ", not reached"
    text = (
        f"goal z{row['goal']} (lap {row['lap']}) ended ({row['status']}, {row['steps']} "
        f"periods): {conv}{settled}; J = {row['J']:.4g}, c_N = {row['c_N']:.3g}"
    )
    return (k, level, text)


def change_events(
    k: np.ndarray, d: dict[str, np.ndarray], watched: Sequence[Series], prefix: str = ""
) -> list[Event]:
    """One DEBUG event per sample at which a ``watched`` signal changed.

    Args:
        k: the period of each sample ``(N,)``.
        d: record.npz-like arrays, N samples on the first axis.
        watched: the signals (:func:`haic_mj.viz.layout.event_series`).
        prefix: the text's start (the signals' plot group).

    A change is a difference between two consecutive finite samples; the text gives every
    watched signal's value before and after, e.g. ``switch: σ_oT⁻¹ 0 → 1, σ_μr⁻¹ 1 → 0``.
    """
    cols = [np.asarray(d[s.key], dtype=float).reshape(len(k), -1)[:, 0] for s in watched
            if s.key in d]  # fmt: skip
    if not cols or len(k) < 2:
        return []
    v = np.stack(cols, axis=1)
    finite = np.isfinite(v[1:]).all(axis=1) & np.isfinite(v[:-1]).all(axis=1)
    moved = np.flatnonzero(finite & np.any(v[1:] != v[:-1], axis=1)) + 1
    labels = [s.label for s in watched if s.key in d]
    head = f"{prefix}: " if prefix else ""
    out = []
    for j in moved:
        parts = [f"{name} {a:g} → {b:g}" for name, a, b in zip(labels, v[j - 1], v[j], strict=True)]
        out.append((int(k[j]), DEBUG, head + ", ".join(parts)))
    return out


def disturbance_events(fired: Iterable[tuple[int, str]]) -> list[Event]:
    """The disturbances that fired in a run, from its ``(k, text)`` pairs."""
    return [(int(k), WARN, f"disturbance: {text}") for k, text in fired]


def run_disturbances(scenario: Scenario, vi: int, run: int) -> list[Disturbance]:
    """Run ``run``'s disturbance entries of variant ``vi``, world then sensor, each built
    from the parameters drawn for that run (the runner's own split and draw)."""
    world, faults = split_disturbances(scenario.variants[vi].disturbances, scenario.model.seed,
                                       np.array([run]))  # fmt: skip
    specs = [s[0] if isinstance(s, list) else s for s in world + faults]
    return [registry.get("disturbances", s.type)(s, scenario.model.dt) for s in specs]


def run_event(label: str, entries: Sequence[Disturbance]) -> Event:
    """The first line of a run's log: which run it is and what its disturbances drew."""
    drawn = "; ".join(f"{type(d).__name__.lower()} at {d.params.at:g} s: {d.describe()}"
                      for d in entries)  # fmt: skip
    return (0, INFO, f"{label}; disturbances: {drawn or 'none'}")


def marks_of(entries: Sequence[Disturbance], track: Track) -> list[list[Mark]]:
    """Each entry's marks in the run ``track``."""
    return [d.marks(track) for d in entries]


def active(marks: Sequence[Sequence[Mark]], k: np.ndarray) -> np.ndarray:
    """``(len(k), entries)``: 1 where one of an entry's marks is on at period ``k``, else 0."""
    out = np.zeros((len(k), len(marks)))
    for j, ms in enumerate(marks):
        for m in ms:
            out[:, j] += (k >= m.k0) & (k < (m.k1 if m.k1 is not None else np.inf))
    return np.minimum(out, 1.0)
