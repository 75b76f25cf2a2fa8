"""The saved recording (``.rrd``) of finished results, sent in columns.

Each entity of each run is one ``send_columns`` call, straight from the arrays that
record.npz holds. Runs whose series were not kept (``record.enabled: false``) are
simulated again with :func:`haic_mj.runner.loop.replay`, which is bitwise the run of runs.csv.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from pathlib import Path

import numpy as np
import rerun as rr

from haic_mj.disturbances.base import Disturbance
from haic_mj.runner.loop import replay
from haic_mj.runner.results import ScenarioResults
from haic_mj.viz.blueprint import make_blueprint
from haic_mj.viz.contacts import replay_contacts, send_contacts
from haic_mj.viz.events import (
    attempt_events,
    disturbance_events,
    marks_of,
    run_disturbances,
    run_event,
)
from haic_mj.viz.layout import Layout, RunRef
from haic_mj.viz.scene import (
    log_run_static,
    log_scene,
    log_sweep_names,
    new_stream,
    send_events,
    send_marks,
    send_samples,
    send_sweep,
    track_of,
)

Fired = dict[int, list[tuple[int, str]]]


def _by_run(fired: Iterable[tuple[int, int, str]]) -> Fired:
    """``(run, k, text)`` triples as run -> ``[(k, text)]``."""
    out: Fired = {}
    for run, k, text in fired:
        out.setdefault(int(run), []).append((int(k), str(text)))
    return out


def series_for(
    results: ScenarioResults, vi: int, runs: np.ndarray | Sequence[int]
) -> tuple[dict[str, np.ndarray], Fired]:
    """The record.npz series of variant ``vi`` for ``runs``, and their disturbance events.

    Args:
        results: finished results; ``series[vi]`` rows are the variant's runs in order.
        vi: variant index.
        runs: run indices (a subset of the variant's runs), sorted.

    Returns:
        ``(series, events)``: name -> ``(len(runs), K, ...)``, and run -> ``[(k, text)]``.
        What the results do not hold is simulated again (:func:`haic_mj.runner.loop.replay`).
    """
    runs = np.asarray(runs, dtype=np.int64)
    variant, dt = results.scenario.variants[vi], results.scenario.model.dt
    series = results.series[vi]
    if len(runs) == 0:
        return {}, {}
    if series:
        have = np.array(sorted({r["run"] for r in results.rows if r["variant"] == variant.name}))
        rows = np.searchsorted(have, runs)
        n_rows = len(next(iter(series.values())))
        if len(have) != n_rows or np.any(have[np.minimum(rows, len(have) - 1)] != runs):
            raise ValueError(f"variant {variant.name!r}: record.npz rows and runs.csv disagree")
        mine = [e for e in results.events if e["variant"] == variant.name]
        fired = _by_run((e["run"], round(e["t"] / dt), e["event"]) for e in mine)
        return {key: value[rows] for key, value in series.items()}, fired
    batch = replay(results.scenario, vi, runs)
    k_used = int(batch.lengths.max()) if len(batch.lengths) else 0
    fired = _by_run((e.run, e.k, e.text) for e in batch.events)
    return {key: value[:, :k_used] for key, value in batch.series.items()}, fired


def log_run_series(
    rec: rr.RecordingStream,
    layout: Layout,
    ref: RunRef,
    d: dict[str, np.ndarray],
    rows: list[dict],
    fired: Iterable[tuple[int, str]] = (),
    entries: Sequence[Disturbance] = (),
) -> None:
    """Send one finished run in columns: one ``send_columns`` call per entity.

    Args:
        rec: the stream.
        layout: the recording's layout.
        ref: the run.
        d: the run's series (record.npz arrays of this run, samples on the first axis);
            samples after the run's end (NaN ``t``) are dropped.
        rows: the run's runs.csv rows (for goal-change and attempt-end events).
        fired: the run's disturbance events, ``(k, text)``.
        entries: the run's disturbances (:func:`~haic_mj.viz.events.run_disturbances`),
            whose marks are drawn.
    """
    sc, dt = layout.scenario, layout.scenario.model.dt
    valid = np.isfinite(d["t"])
    d = {key: np.asarray(v)[valid] for key, v in d.items()}
    if not valid.any():
        return
    k = np.rint(d["t"] / dt).astype(np.int64)
    track = track_of(k, d)
    marks = marks_of(entries, track)
    changes = send_samples(rec, layout, ref, k, d, marks=marks)
    send_marks(rec, ref, marks, track, dt)
    goals = sc.goal_sequence()
    events = [run_event(ref.label, entries)]
    events += attempt_events(rows, goals, len(sc.model.goals), dt) + changes
    send_events(rec, f"{ref.path}/events", events + disturbance_events(fired), dt)


def log_sweep(
    rec: rr.RecordingStream, layout: Layout, rows: dict[tuple[str, int], list[dict]]
) -> None:
    """J, t_conv and c_N of every run (not only the picked ones) against φ or the run index.

    ``rows`` are runs.csv's rows by (variant, run). One row per run that the variant ran
    (``runs_every`` thins some variants out), one value per goal attempt; t_conv is NaN (a
    gap) where an attempt did not converge.
    """
    if layout.n_runs < 2:
        return
    for vi, variant in enumerate(layout.scenario.variants):
        runs = sorted(run for name, run in rows if name == variant.name)
        if runs:
            log_sweep_names(rec, layout, vi)
            send_sweep(rec, layout, vi, {run: rows[(variant.name, run)] for run in runs})


def save_recording(
    path: str | Path, results: ScenarioResults, picked: np.ndarray, contacts: bool = False
) -> list[str]:
    """Write the recording of finished ``results`` to ``path`` (an ``.rrd`` file).

    Args:
        path: the file to write (replaced if it exists).
        results: what :func:`runner.run_scenario` returned.
        picked: run indices that get their own subtree.
        contacts: also the picked runs' contact points and forces, simulated again
            (:mod:`haic_mj.viz.contacts`).

    Returns:
        Notes for the user (e.g. scene geoms left out), one line each.
    """
    layout = Layout(results.scenario, picked)
    mine = {vi: [ref for ref in layout.refs if ref.vi == vi] for vi in range(len(layout.slugs))}
    series, fired = {}, {}
    for vi, refs in mine.items():
        series[vi], fired[vi] = series_for(results, vi, [ref.run for ref in refs])
    rows: dict[tuple[str, int], list[dict]] = {}
    for row in results.rows:
        rows.setdefault((row["variant"], row["run"]), []).append(row)
    rec = new_stream()
    t_end = max((float(np.nanmax(s["t"])) for s in series.values() if s), default=None)
    tracks = {ref.path: series[vi]["pose"][j, :, :2] for vi, refs in mine.items() if series[vi]
              for j, ref in enumerate(refs)}  # fmt: skip
    rec.save(str(path), default_blueprint=make_blueprint(layout, t_end, tracks))
    try:
        log_scene(rec, layout)
        for vi, refs in mine.items():
            touching = {}
            if contacts:
                touching = replay_contacts(results.scenario, vi, [r.run for r in refs])
            for j, ref in enumerate(refs):
                send_contacts(rec, ref, touching.get(ref.run, []), results.scenario.model.dt)
                entries = run_disturbances(results.scenario, vi, ref.run)
                log_run_static(rec, layout, ref, entries)
                if series[vi]:
                    run_d = {key: v[j] for key, v in series[vi].items()}
                    log_run_series(rec, layout, ref, run_d, rows.get((ref.variant, ref.run), []),
                                   fired[vi].get(ref.run, ()), entries)  # fmt: skip
        log_sweep(rec, layout, rows)
        rec.flush()
    finally:
        rec.disconnect()
    return layout.notes
