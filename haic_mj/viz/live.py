"""The live stream: each control period logged to a spawned or running viewer.

:class:`LiveObserver` is a :class:`haic_mj.runner.Observer`: ``run_scenario(...,
observer=...)`` calls it in-process, period by period, and it only reads the arrays it is
handed, so results are the same with and without it. It shows the panels, events and
sweep of a saved recording (:mod:`haic_mj.viz.saved`), one row at a time.
"""

from __future__ import annotations

import numpy as np
import rerun as rr

from haic_mj.scenario import Scenario
from haic_mj.viz import DEFAULT_URL
from haic_mj.viz.blueprint import make_blueprint
from haic_mj.viz.events import (
    change_events,
    converged_event,
    disturbance_events,
    end_event,
    goal_text,
)
from haic_mj.viz.geometry import Z_LINE
from haic_mj.viz.layout import SIM_TIME, STEP, SWEEP_METRICS, Layout, RunRef
from haic_mj.viz.scene import log_run_static, log_scene, new_stream, send_events, yaw_quats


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
        self._runs = np.zeros(0, dtype=np.int64)
        self._vi = 0
        self._k = 0
        self._prev: dict[int, dict[str, np.ndarray]] = {}
        self._attempt_start: dict[int, int] = {}
        self._sweep_rows: dict[tuple[int, int], list[dict]] = {}
        self._sweep_timeline, self._sweep_index = layout.sweep_index()
        if layout.n_runs > 1:
            for vi, s in enumerate(layout.slugs):
                for m in SWEEP_METRICS:
                    names = layout.sweep_labels(m, vi)
                    rec.log(f"sweep/{s}/{m}", rr.SeriesLines(names=names), static=True)

    def on_batch(self, scenario: Scenario, vi: int, runs: np.ndarray) -> None:
        """Start a batch: remember which of its rows are picked runs."""
        self._vi = vi
        self._sel = [
            (i, self._refs[(vi, int(r))]) for i, r in enumerate(runs) if (vi, int(r)) in self._refs
        ]
        self._prev = {}
        self._attempt_start = {}
        self._runs = np.asarray(runs)

    def on_period(self, k: int, frame: dict[str, np.ndarray], active: np.ndarray) -> None:
        """Log period ``k`` of every active picked run."""
        self._k = k
        live = [(i, ref) for i, ref in self._sel if active[i]]
        if not live:
            return
        dt = self.layout.scenario.model.dt
        self.rec.set_time(SIM_TIME, duration=k * dt)
        self.rec.set_time(STEP, sequence=k)
        rows = np.array([i for i, _ in live])
        sub = {key: np.asarray(v)[rows] for key, v in frame.items()}
        plots = self.layout.plots[self._vi]
        values = {p.group: p.values(sub, len(rows)) for p in plots.panels}
        for j, (i, ref) in enumerate(live):
            now = {key: v[j] for key, v in sub.items()}
            self._log_run(k, i, ref, now)
            for group, v in values.items():
                self.rec.log(f"{ref.path}/plots/{group}", rr.Scalars(v[j]))
            self._prev[i] = now

    def _log_run(self, k: int, i: int, ref: RunRef, now: dict[str, np.ndarray]) -> None:
        """The robot, trajectory, goal and events of one run in period ``k``."""
        rec, prev = self.rec, self._prev.get(i)
        plots = self.layout.plots[self._vi]
        if prev is None:
            log_run_static(rec, ref, self.layout.geoms[self._vi], plots.panels)
        x, y, th = now["pose"]
        quat = rr.Quaternion(xyzw=yaw_quats(th))
        rec.log(f"{ref.path}/robot", rr.Transform3D(translation=[x, y, 0.0], quaternion=quat))
        if prev is not None:
            px, py, _ = prev["pose"]
            segment = [[[px, py, Z_LINE], [x, y, Z_LINE]]]
            rec.log(f"{ref.path}/trajectory", rr.LineStrips3D(segment))
        goal = now["goal"]
        if prev is None or np.any(prev["goal"] != goal):
            quat = rr.Quaternion(xyzw=yaw_quats(goal[2]))
            goal_tf = rr.Transform3D(translation=[goal[0], goal[1], 0.0], quaternion=quat)
            rec.log(f"{ref.path}/goal", goal_tf)
        if prev is None or prev["attempt"] != now["attempt"]:
            self._attempt_start[i] = k
            n_goals = len(self.layout.scenario.model.goals)
            text = goal_text(int(now["attempt"]), n_goals, goal)
            rec.log(f"{ref.path}/events", rr.TextLog(text, level="INFO"))
        if prev is not None:
            pair = {s.key: np.stack([prev[s.key], now[s.key]]) for s in plots.events
                    if s.key in now}  # fmt: skip
            for _, level, text in change_events(np.array([k - 1, k]), pair, plots.events,
                                                plots.event_group):  # fmt: skip
                rec.log(f"{ref.path}/events", rr.TextLog(text, level=level))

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
                i = int(np.flatnonzero(self._runs == run)[0])
                k0 = self._attempt_start.get(i, self._k - row["steps"] + 1)
                events = [converged_event(row, k0, dt)] if row["converged"] else []
                events.append(end_event(row, self._k))
                send_events(self.rec, f"{ref.path}/events", events, dt)
            key = (self._vi, run)
            self._sweep_rows.setdefault(key, []).append(row)
            if len(self._sweep_rows[key]) == self.layout.n_attempts or row["status"] != "ok":
                self._log_sweep_run(run, self._sweep_rows.pop(key))

    def _log_sweep_run(self, run: int, rows: list[dict]) -> None:
        if self.layout.n_runs < 2:
            return
        for m in SWEEP_METRICS:
            v = self.layout.attempt_values(rows, m)
            self.rec.send_columns(
                f"sweep/{self.layout.slugs[self._vi]}/{m}",
                indexes=[rr.TimeColumn(self._sweep_timeline, sequence=[self._sweep_index[run]])],
                columns=rr.Scalars.columns(scalars=v).partition([len(v)]),
            )


#: How long (s) one probe of a viewer's address may take (``--rerun connect``).
PROBE_TIMEOUT_S = 5.0
#: How long (s) ``--rerun spawn`` waits for the spawned viewer to answer.
SPAWN_WAIT_S = 10.0
#: How long (s) the first flush of a live stream may take before the run gives up.
CONNECT_WAIT_S = 20.0
#: The address every viewer haic-mj starts listens on (``--bind`` of ``rerun``): this
#: machine only. A viewer for other machines is one you start yourself (``rerun --bind
#: 0.0.0.0``) and reach with ``--rerun connect --rerun-url``.
LOCAL_BIND = "127.0.0.1"
#: The port of the viewer ``--rerun spawn`` starts (or reuses, when one listens there).
SPAWN_PORT = 9876
#: The longest ``--rerun-url`` accepted.
MAX_URL_CHARS = 2000
_SCHEMES = {"rerun://": "https", "rerun+http://": "http", "rerun+https://": "https"}


class LiveError(ConnectionError):
    """No live stream: ``str(err)`` is the one-line message, saying what to do instead.

    ``stuck`` is true when a Rerun call is still blocked in a thread of this process: the
    caller should end the process (``os._exit``) rather than wait for it at exit.
    """

    def __init__(self, message: str, stuck: bool = False):
        super().__init__(message)
        self.stuck = stuck


def check_url(url: str) -> tuple[str, str, int, str]:
    """``(http scheme, host, port, path)`` of a ``--rerun-url``, or :class:`LiveError`.

    The form Rerun accepts, with the port spelled out (1..65535) and at most
    :data:`MAX_URL_CHARS` characters, no spaces or control characters.
    """
    from urllib.parse import urlsplit

    allowed = "rerun+http://HOST:PORT/proxy (or rerun+https://, rerun://)"
    scheme = next((v for k, v in _SCHEMES.items() if url.startswith(k)), None)
    if scheme is None or any(c.isspace() or ord(c) < 32 for c in url) or len(url) > MAX_URL_CHARS:
        raise LiveError(f"--rerun-url: must look like {allowed}, got {url[:80]!r}")
    parts = urlsplit("http://" + url.split("://", 1)[1])
    try:
        port = parts.port if parts.port is not None else 0
    except ValueError:
        raise LiveError(f"--rerun-url: the port must be 1..65535, got {url[:80]!r}") from None
    if not 1 <= port <= 65535:
        raise LiveError(f"--rerun-url: the port must be 1..65535, got {url[:80]!r}")
    if not parts.hostname:
        raise LiveError(f"--rerun-url: must look like {allowed}, got {url[:80]!r}")
    if parts.path != "/proxy" or parts.query or parts.fragment:
        raise LiveError(f"--rerun-url: the path must be /proxy ({allowed}), got {url[:80]!r}")
    return scheme, parts.hostname, port, parts.path


def probe(url: str, timeout: float = PROBE_TIMEOUT_S) -> str | None:
    """Why no Rerun viewer answers at ``url`` (``None``: one does), within ``timeout`` s.

    A Rerun viewer's gRPC server also speaks gRPC-web over HTTP/1.1: a POST to ``/proxy``
    is answered with a ``grpc-status`` header. Anything else (no listener, a listener that
    never answers, another kind of server) is not a viewer, and the Rerun SDK would wait
    for it for ever.
    """
    import http.client

    scheme, host, port, path = check_url(url)
    cls = http.client.HTTPSConnection if scheme == "https" else http.client.HTTPConnection
    conn = cls(host, port, timeout=timeout)
    try:
        conn.request("POST", path, body=b"", headers={"content-type": "application/grpc-web"})
        resp = conn.getresponse()
        resp.read()
        kind = resp.getheader("content-type") or ""
        if resp.getheader("grpc-status") is None and not kind.startswith("application/grpc"):
            return f"{host}:{port} answers, but it is not a Rerun viewer (HTTP {resp.status})"
        return None
    except TimeoutError:
        return f"{host}:{port} did not answer within {timeout:g} s"
    except (OSError, http.client.HTTPException) as err:
        reason = getattr(err, "strerror", None) or str(err) or type(err).__name__
        return f"{host}:{port}: {reason}"
    finally:
        conn.close()


def has_display() -> bool:
    """Whether a viewer window can open here (on Linux: X11 or Wayland is set)."""
    import os
    import sys

    if not sys.platform.startswith("linux"):
        return True
    return any(os.environ.get(v) for v in ("DISPLAY", "WAYLAND_DISPLAY", "WAYLAND_SOCKET"))


def spawn_local(
    port: int, *, headless: bool = False, log: str | None = None, extra: list[str] | None = None
) -> int | None:
    """Start a ``rerun`` viewer listening on :data:`LOCAL_BIND`:``port``; its pid.

    ``rr.spawn`` and ``ViewerClient.spawn`` start one that listens on every interface
    (``rerun``'s ``--bind`` defaults to 0.0.0.0); this passes ``--bind``. The viewer's
    stderr (and the SDK's while it waits) goes to the file ``log`` (default: discarded),
    so a viewer that cannot start prints no Rust panic into the user's terminal.
    """
    import os

    import rerun_bindings

    fd = os.open(log or os.devnull, os.O_WRONLY | os.O_CREAT | os.O_APPEND, 0o600)
    saved = os.dup(2)
    os.dup2(fd, 2)
    try:
        return rerun_bindings.spawn(
            port=port,
            memory_limit="75%",
            server_memory_limit="1GiB",
            hide_welcome_screen=headless,
            detach_process=not headless,
            executable_name="rerun",
            executable_path=None,
            extra_args=["--bind", LOCAL_BIND, *(extra or [])],
            extra_env=[("RERUN_APP_ONLY", "true")],
            headless=headless,
        )
    finally:
        os.dup2(saved, 2)
        os.close(saved)
        os.close(fd)


def _wait_for(url: str, seconds: float, log: str | None = None) -> str | None:
    """Probe ``url`` until a viewer answers (``None``), the viewer's ``log`` reports an
    error, or ``seconds`` pass; the reason it did not answer."""
    import time

    deadline = time.monotonic() + seconds
    while True:
        failed = _last_line(log) if log else ""
        if failed:
            return failed
        why = probe(url, timeout=min(PROBE_TIMEOUT_S, max(0.5, deadline - time.monotonic())))
        if why is None or time.monotonic() >= deadline:
            return why
        time.sleep(0.25)


def _bounded(call, seconds: float) -> BaseException | None:
    """Run ``call()`` in a daemon thread; its exception, or :class:`TimeoutError`."""
    import threading

    box: list[BaseException | None] = []

    def target() -> None:
        try:
            call()
            box.append(None)
        except BaseException as err:  # handed to the caller
            box.append(err)

    thread = threading.Thread(target=target, name="haic-mj-live-connect", daemon=True)
    thread.start()
    thread.join(seconds)
    return box[0] if box else TimeoutError(f"no answer within {seconds:g} s")


_DO_INSTEAD = (
    "run with --rerun save and open the recording with `haic-mj view DIR` on a machine "
    "with a display"
)


def open_live(
    scenario: Scenario, picked: np.ndarray, mode: str, url: str | None = None
) -> tuple[LiveObserver, list[str]]:
    """Open a live stream (``spawn`` a viewer, or ``connect`` to one) and its observer.

    Every wait is bounded (:data:`SPAWN_WAIT_S`, :data:`PROBE_TIMEOUT_S`,
    :data:`CONNECT_WAIT_S`); a spawned viewer listens on :data:`LOCAL_BIND` only.

    Raises:
        LiveError: no viewer (no display to spawn one, nothing answering at ``url``), in
            one line that says what to do instead.
    """
    import tempfile
    from pathlib import Path

    if mode == "spawn":
        url = f"rerun+http://127.0.0.1:{SPAWN_PORT}/proxy"
        if probe(url, timeout=1.0) is not None:  # no viewer there yet: start one
            if not has_display():
                raise LiveError(
                    "--rerun spawn: no display here (DISPLAY and WAYLAND_DISPLAY are unset), "
                    f"so no viewer window can open; {_DO_INSTEAD}, or start a viewer "
                    "elsewhere and use --rerun connect --rerun-url URL"
                )
            with tempfile.TemporaryDirectory(prefix="haic-mj-viewer.") as tmp:
                log = str(Path(tmp) / "viewer.log")
                try:
                    spawn_local(SPAWN_PORT, log=log)
                except (RuntimeError, OSError) as err:  # no `rerun` executable, ...
                    raise LiveError(f"--rerun spawn: could not start `rerun` ({err})") from None
                why = _wait_for(url, SPAWN_WAIT_S, log)
                if why is not None:
                    raise LiveError(
                        f"--rerun spawn: the viewer did not start ({why}); {_DO_INSTEAD}"
                    )
    elif mode == "connect":
        url = DEFAULT_URL if url is None else url
        why = probe(url)
        if why is not None:
            raise LiveError(
                f"--rerun connect: no Rerun viewer at {url} ({why}); start one with `rerun` "
                "first, or check --rerun-url"
            )
    else:
        raise ValueError(f"live mode must be 'spawn' or 'connect', got {mode!r}")
    layout = Layout(scenario, picked)
    blueprint = make_blueprint(layout)
    rec = new_stream()

    def connect() -> None:
        rec.connect_grpc(url, default_blueprint=blueprint)
        rec.send_recording_name(scenario.name)
        log_scene(rec, layout)
        rec.flush(timeout_sec=CONNECT_WAIT_S / 2)

    failed = _bounded(connect, CONNECT_WAIT_S)
    if failed is not None:
        stuck = isinstance(failed, TimeoutError)
        if not stuck:
            rec.disconnect()
        raise LiveError(
            f"--rerun {mode}: the viewer at {url} stopped answering ({failed}); {_DO_INSTEAD}",
            stuck=stuck,
        ) from None
    return LiveObserver(rec, layout), layout.notes


def _last_line(path: str) -> str:
    """The last line of a viewer's log that reports an error, shortened; "" if none."""
    import re

    try:
        with open(path, errors="replace") as f:
            lines = [re.sub(r"\x1b\[[0-9;]*m", "", line).strip() for line in f]
    except OSError:
        return ""
    errors = [line for line in lines if line.startswith("Error") or "panicked" in line]
    if not errors:
        return ""
    line = re.sub(r"^.*\.rs:\d+(:\d+)?:\s*", "", errors[-1])  # drop the Rust source place
    return line[:200]


def close_live(observer: LiveObserver) -> None:
    """Flush what is still buffered and close the stream."""
    try:
        observer.rec.flush(timeout_sec=30.0)
    except RuntimeError:
        pass  # the viewer went away; the results directory is written regardless
    finally:
        observer.rec.disconnect()
