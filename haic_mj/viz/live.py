"""The live stream: each control period logged to a spawned or running viewer.

:class:`LiveObserver` is a :class:`haic_mj.runner.loop.Observer`: ``run_scenario(...,
observer=...)`` calls it in-process, period by period, and it only reads the arrays it is
handed, so results are the same with and without it. It shows the panels, events and
sweep of a saved recording (:mod:`haic_mj.viz.saved`), one row at a time.
"""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np
import rerun as rr

from haic_mj.disturbances.base import Disturbance
from haic_mj.runner.executors import bounded
from haic_mj.scenario import Scenario
from haic_mj.viz import DEFAULT_URL, LiveError
from haic_mj.viz.blueprint import make_blueprint
from haic_mj.viz.events import (
    INFO,
    converged_event,
    disturbance_events,
    end_event,
    goal_text,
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
from haic_mj.viz.viewer import (
    SPAWN_PORT,
    SPAWN_WAIT_S,
    has_display,
    last_error,
    probe,
    spawn_local,
    wait_for,
)

#: How long (s) the first flush of a live stream may take before the run gives up.
CONNECT_WAIT_S = 20.0


class LiveObserver:
    """A :class:`runner.Observer` that streams each control period to a viewer.

    Args:
        rec: an open stream (spawned viewer, ``connect_grpc`` or even a file).
        layout: which runs get a subtree.
    """

    def __init__(self, rec: rr.RecordingStream, layout: Layout):
        self.rec, self.layout = rec, layout
        self._refs = {(ref.vi, ref.run): ref for ref in layout.refs}
        self._sel: list[tuple[int, RunRef]] = []  # (row in the batch, run) of picked runs
        self._entries: dict[int, list[Disturbance]] = {}  # row -> its disturbances
        self._vi = 0
        self._k = 0
        self._prev: dict[int, dict[str, np.ndarray]] = {}
        self._attempt_start: dict[int, int] = {}
        self._sweep_rows: dict[tuple[int, int], list[dict]] = {}
        if layout.n_runs > 1:
            for vi in range(len(layout.slugs)):
                log_sweep_names(rec, layout, vi)

    def close(self) -> None:
        """Flush what is still buffered and close the stream."""
        try:
            self.rec.flush(timeout_sec=30.0)
        except RuntimeError:
            pass  # the viewer went away; the results directory is written regardless
        finally:
            self.rec.disconnect()

    def on_batch(self, scenario: Scenario, vi: int, runs: np.ndarray) -> None:
        """Start a batch: remember which of its rows are picked runs."""
        self._vi = vi
        self._sel = [
            (i, self._refs[(vi, int(r))]) for i, r in enumerate(runs) if (vi, int(r)) in self._refs
        ]
        self._prev = {}
        self._attempt_start = {}
        self._entries = {i: run_disturbances(scenario, vi, ref.run) for i, ref in self._sel}

    def on_period(self, k: int, frame: dict[str, np.ndarray], active: np.ndarray) -> None:
        """Log period ``k`` of every active picked run: one sample of :func:`send_samples`."""
        self._k = k
        n_goals, dt = len(self.layout.scenario.model.goals), self.layout.scenario.model.dt
        for i, ref in self._sel:
            if not active[i]:
                continue
            now = {key: np.asarray(v)[i] for key, v in frame.items()}
            prev, entries = self._prev.get(i), self._entries[i]
            if prev is None:
                log_run_static(self.rec, self.layout, ref, entries)
            # the marks of what acts now, from this period and the one before
            two = [now] if prev is None else [prev, now]
            both = {
                key: np.stack([s[key] for s in two]) for key in ("pose", "goal", "obs_goal_frame")
            }
            track = track_of(np.arange(k + 1 - len(two), k + 1), both)
            marks = marks_of(entries, track)
            one = {key: v[None] for key, v in now.items()}
            events = send_samples(self.rec, self.layout, ref, np.array([k]), one, prev, marks)
            send_marks(self.rec, ref, marks, track, dt, since=k)
            if prev is None or prev["attempt"] != now["attempt"]:
                self._attempt_start[ref.run] = k
                events.insert(0, (k, INFO, goal_text(int(now["attempt"]), n_goals, now["goal"])))
            if prev is None:
                events.insert(0, run_event(ref.label, entries))
            send_events(self.rec, f"{ref.path}/events", events, dt)
            self._prev[i] = now

    def on_event(self, k: int, run: int, text: str) -> None:
        """Log a disturbance that fired at period ``k`` in ``run`` (the runner's hook)."""
        ref = self._refs.get((self._vi, int(run)))
        if ref is not None:
            dt = self.layout.scenario.model.dt
            send_events(self.rec, f"{ref.path}/events", disturbance_events([(k, text)]), dt)

    def on_attempt(self, rows: list[dict]) -> None:
        """Log convergence and the end of each attempt; a finished run's sweep point."""
        dt = self.layout.scenario.model.dt
        for row in rows:
            run = row["run"]
            ref = self._refs.get((self._vi, run))
            if ref is not None:
                k0 = self._attempt_start.get(run, self._k - row["steps"] + 1)
                events = [converged_event(row, k0, dt)] if row["converged"] else []
                events.append(end_event(row, self._k))
                send_events(self.rec, f"{ref.path}/events", events, dt)
            if self.layout.n_runs < 2:
                continue
            mine = self._sweep_rows.setdefault((self._vi, run), [])
            mine.append(row)
            if len(mine) == self.layout.n_attempts or row["status"] != "ok":
                send_sweep(self.rec, self.layout, self._vi, {run: mine})
                del self._sweep_rows[(self._vi, run)]


_DO_INSTEAD = (
    "run with --rerun save and open the recording with `haic-mj view DIR` on a machine "
    "with a display"
)


def _spawn_viewer(url: str, log: str) -> None:
    """Start a viewer on the spawn port unless one answers there; wait until it does."""
    if probe(url, timeout=1.0) is None:  # a viewer is there already: reuse it
        return
    if not has_display():
        raise LiveError(
            "--rerun spawn: no display here (DISPLAY and WAYLAND_DISPLAY are unset), "
            f"so no viewer window can open; {_DO_INSTEAD}, or start a viewer "
            "elsewhere and use --rerun connect --rerun-url URL"
        )
    try:
        spawn_local(SPAWN_PORT, log=log)
    except (RuntimeError, OSError) as err:  # no `rerun` executable, ...
        raise LiveError(f"--rerun spawn: could not start `rerun` ({err})") from None
    why = wait_for(url, SPAWN_WAIT_S, log)
    if why is not None:
        raise LiveError(f"--rerun spawn: the viewer did not start ({why}); {_DO_INSTEAD}")


def open_live(
    scenario: Scenario, picked: np.ndarray, mode: str, url: str | None = None
) -> tuple[LiveObserver, list[str]]:
    """Open a live stream (``spawn`` a viewer, or ``connect`` to one) and its observer.

    Every wait is bounded (:mod:`~haic_mj.viz.viewer`'s ``SPAWN_WAIT_S`` and
    ``PROBE_TIMEOUT_S``, :data:`CONNECT_WAIT_S`); a spawned viewer listens on
    ``LOCAL_BIND`` only.

    Raises:
        LiveError: no viewer (no display to spawn one, nothing answering at ``url``), in
            one line that says what to do instead.
    """
    with tempfile.TemporaryDirectory(prefix="haic-mj-viewer.") as tmp:
        log = str(Path(tmp) / "viewer.log")  # a spawned viewer's output, read if it dies
        if mode == "spawn":
            url = f"rerun+http://127.0.0.1:{SPAWN_PORT}/proxy"
            _spawn_viewer(url, log)
        elif mode == "connect":
            url = DEFAULT_URL if url is None else url
            why = probe(url)
            if why is not None:
                raise LiveError(
                    f"--rerun connect: no Rerun viewer at {url} ({why}); start one with "
                    "`rerun` first, or check --rerun-url"
                )
        else:
            raise ValueError(f"live mode must be 'spawn' or 'connect', got {mode!r}")
        layout = Layout(scenario, picked)
        blueprint = make_blueprint(layout)
        rec = new_stream()

        def connect() -> None:
            rec.connect_grpc(url, default_blueprint=blueprint)
            log_scene(rec, layout)
            rec.flush(timeout_sec=CONNECT_WAIT_S / 2)

        failed = bounded(connect, CONNECT_WAIT_S, "haic-mj-live-connect")
        if failed is not None:
            stuck = isinstance(failed, TimeoutError)
            if not stuck:
                rec.disconnect()
            # A viewer that cannot open its window may answer the probe first, then die:
            # its log, not the lost connection, says why.
            died = last_error(log) if mode == "spawn" else ""
            if died:
                raise LiveError(
                    f"--rerun spawn: the viewer did not start ({died}); {_DO_INSTEAD}",
                    stuck=stuck,
                ) from None
            raise LiveError(
                f"--rerun {mode}: the viewer at {url} stopped answering ({failed}); {_DO_INSTEAD}",
                stuck=stuck,
            ) from None
    return LiveObserver(rec, layout), layout.notes
