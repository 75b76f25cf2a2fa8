"""The saved recording (``.rrd``) of finished results, sent in columns.

Each entity of each run is one ``send_columns`` call, straight from the arrays that
record.npz holds. Runs whose series were not kept (``record.enabled: false``) are
simulated again with :func:`haic_mj.runner.replay`, which is bitwise the run of runs.csv.
"""

from __future__ import annotations

import threading
from collections.abc import Iterable, Sequence
from pathlib import Path

import numpy as np
import rerun as rr

from haic_mj.runner import ScenarioResults as Results
from haic_mj.runner import replay
from haic_mj.viz.blueprint import make_blueprint
from haic_mj.viz.events import attempt_events, change_events, disturbance_events
from haic_mj.viz.geometry import Z_LINE
from haic_mj.viz.layout import SIM_TIME, STEP, SWEEP_METRICS, Layout, RunRef
from haic_mj.viz.scene import log_run_static, log_scene, new_stream, send_events, yaw_quats

Fired = dict[int, list[tuple[int, str]]]


def _results_events(results: Results, vi: int) -> Fired | None:
    """Disturbance events of variant ``vi`` that ``results`` carry, by run; None if unknown.

    ``results.events`` holds the rows of events.csv (``variant, run, t, event``); items
    shaped like ``runner.Event`` (``k, run, text`` and a ``variant``) are read too. Results
    without an ``events`` attribute give None, and the caller simulates the runs again.
    """
    found = getattr(results, "events", None)
    if found is None:
        return None
    dt = results.scenario.model.dt
    name = results.scenario.variants[vi].name
    out: Fired = {}
    for e in found:
        if isinstance(e, dict):
            variant, run, k, text = e["variant"], e["run"], round(e["t"] / dt), e["event"]
        else:
            variant, run, k, text = getattr(e, "variant", name), e.run, e.k, e.text
        if variant in (vi, name):
            out.setdefault(int(run), []).append((int(k), str(text)))
    return out


def series_for(
    results: Results, vi: int, runs: np.ndarray | Sequence[int]
) -> tuple[dict[str, np.ndarray], Fired]:
    """The record.npz series of variant ``vi`` for ``runs``, and their disturbance events.

    Args:
        results: finished results; ``series[vi]`` rows are the variant's runs in order.
        vi: variant index.
        runs: run indices (a subset of the variant's runs), sorted.

    Returns:
        ``(series, events)``: name -> ``(len(runs), K, ...)``, and run -> ``[(k, text)]``.
        What the results do not hold is simulated again (:func:`haic_mj.runner.replay`).
    """
    runs = np.asarray(runs, dtype=np.int64)
    variant = results.scenario.variants[vi]
    series = results.series[vi] if vi < len(results.series) else {}
    events = _results_events(results, vi)
    if len(runs) == 0:
        return {}, {}
    if series and (events is not None or not variant.disturbances):
        have = np.array(sorted({r["run"] for r in results.rows if r["variant"] == variant.name}))
        rows = np.searchsorted(have, runs)
        n_rows = len(next(iter(series.values())))
        if len(have) != n_rows or np.any(have[np.minimum(rows, len(have) - 1)] != runs):
            raise ValueError(f"variant {variant.name!r}: record.npz rows and runs.csv disagree")
        return {key: value[rows] for key, value in series.items()}, events or {}
    batch = replay(results.scenario, vi, runs)
    k_used = int(batch.lengths.max()) if len(batch.lengths) else 0
    fired: Fired = {}
    for e in batch.events:
        fired.setdefault(int(e.run), []).append((int(e.k), str(e.text)))
    return {key: value[:, :k_used] for key, value in batch.series.items()}, fired


def _time(k: np.ndarray, dt: float) -> list[rr.TimeColumn]:
    return [rr.TimeColumn(SIM_TIME, duration=k * dt), rr.TimeColumn(STEP, sequence=k)]


def _send_motion(rec: rr.RecordingStream, ref: RunRef, k: np.ndarray, d: dict, dt: float):
    """The robot's pose, the segment driven in each period, and the goal when it changes."""
    pose = d["pose"]
    flat = np.c_[pose[:, :2], np.zeros(len(k))]
    rec.send_columns(f"{ref.path}/robot", indexes=_time(k, dt),
                     columns=rr.Transform3D.columns(translation=flat,
                                                    quaternion=yaw_quats(pose[:, 2])))  # fmt: skip
    if len(k) > 1:
        lifted = flat + np.array([0.0, 0.0, Z_LINE])
        segments = np.stack([lifted[:-1], lifted[1:]], axis=1)
        rec.send_columns(f"{ref.path}/trajectory", indexes=_time(k[1:], dt),
                         columns=rr.LineStrips3D.columns(strips=segments))  # fmt: skip
    goal = d["goal"]
    change = np.r_[True, np.any(goal[1:] != goal[:-1], axis=1)]
    rec.send_columns(
        f"{ref.path}/goal",
        indexes=_time(k[change], dt),
        columns=rr.Transform3D.columns(
            translation=np.c_[goal[change, :2], np.zeros(int(change.sum()))],
            quaternion=yaw_quats(goal[change, 2]),
        ),
    )


def log_run_series(
    rec: rr.RecordingStream,
    layout: Layout,
    ref: RunRef,
    d: dict[str, np.ndarray],
    rows: list[dict],
    fired: Iterable[tuple[int, str]] = (),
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
    """
    sc, dt = layout.scenario, layout.scenario.model.dt
    valid = np.isfinite(d["t"])
    d = {key: np.asarray(v)[valid] for key, v in d.items()}
    n = int(valid.sum())
    if n == 0:
        return
    k = np.rint(d["t"] / dt).astype(np.int64)
    _send_motion(rec, ref, k, d, dt)
    plots = layout.plots[ref.vi]
    for p in plots.panels:
        values = p.values(d, n)
        rec.send_columns(
            f"{ref.path}/plots/{p.group}",
            indexes=_time(k, dt),
            columns=rr.Scalars.columns(scalars=values.reshape(-1)).partition(
                np.full(n, values.shape[1])
            ),
        )
    events = (
        attempt_events(rows, sc.goal_sequence(), len(sc.model.goals), dt)
        + change_events(k, d, plots.events, plots.event_group)
        + disturbance_events(fired)
    )
    send_events(rec, f"{ref.path}/events", events, dt)


def log_sweep(rec: rr.RecordingStream, layout: Layout, rows: list[dict]) -> None:
    """J, t_conv and c_N of every run (not only the picked ones) against φ or the run index.

    One row per run that the variant ran (``runs_every`` thins some variants out), one
    value per goal attempt; t_conv is NaN (a gap) where an attempt did not converge.
    """
    if layout.n_runs < 2:
        return
    timeline, index = layout.sweep_index()
    for vi, variant in enumerate(layout.scenario.variants):
        by_run: dict[int, list[dict]] = {}
        for r in rows:
            if r["variant"] == variant.name:
                by_run.setdefault(r["run"], []).append(r)
        runs = np.array(sorted(by_run), dtype=np.int64)
        if len(runs) == 0:
            continue
        for m in SWEEP_METRICS:
            arr = np.stack([layout.attempt_values(by_run[int(r)], m) for r in runs])
            path = f"sweep/{layout.slugs[vi]}/{m}"
            rec.log(path, rr.SeriesLines(names=layout.sweep_labels(m, vi)), static=True)
            rec.send_columns(
                path,
                indexes=[rr.TimeColumn(timeline, sequence=index[runs])],
                columns=rr.Scalars.columns(scalars=arr.reshape(-1)).partition(
                    np.full(len(runs), arr.shape[1])
                ),
            )


def save_recording(path: str | Path, results: Results, picked: np.ndarray) -> list[str]:
    """Write the recording of finished ``results`` to ``path`` (an ``.rrd`` file).

    Args:
        path: the file to write (replaced if it exists).
        results: what :func:`runner.run_scenario` returned.
        picked: run indices that get their own subtree.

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
    rec.save(str(path), default_blueprint=make_blueprint(layout, t_end))
    try:
        rec.send_recording_name(results.scenario.name)
        log_scene(rec, layout)
        for vi, refs in mine.items():
            for j, ref in enumerate(refs):
                log_run_static(rec, ref, layout.geoms[vi], layout.plots[vi].panels)
                if series[vi]:
                    run_d = {key: v[j] for key, v in series[vi].items()}
                    log_run_series(rec, layout, ref, run_d, rows.get((ref.variant, ref.run), []),
                                   fired[vi].get(ref.run, ()))  # fmt: skip
        log_sweep(rec, layout, results.rows)
        rec.flush()
    finally:
        rec.disconnect()
    return layout.notes


class SaveJob:
    """:func:`save_recording` on a background thread, so it overlaps other work.

    The results directory is written (numpy's zlib releases the GIL) while the recording is
    encoded (Rerun's encoder and file writer are native threads too); :meth:`finish`
    waits for it and re-raises anything that went wrong.

    Args:
        path: the ``.rrd`` file to write.
        results: finished results.
        picked: run indices that get their own subtree.
    """

    def __init__(self, path: str | Path, results: Results, picked: np.ndarray):
        self._notes: list[str] = []
        self._error: BaseException | None = None
        self._thread = threading.Thread(
            target=self._run, args=(path, results, picked), name="rerun-save", daemon=True
        )
        self._thread.start()

    def _run(self, path, results, picked) -> None:
        try:
            self._notes = save_recording(path, results, picked)
        except BaseException as err:  # handed to the caller by finish()
            self._error = err

    def finish(self) -> list[str]:
        """Wait for the recording; returns its notes, or raises what the thread raised."""
        self._thread.join()
        if self._error is not None:
            raise self._error
        return self._notes
