"""A Rerun viewer process on this machine: start one, and ask whether one answers.

The live stream (:mod:`haic_mj.viz.live`), the headless screenshot
(:mod:`haic_mj.viz.screenshot`) and ``haic-mj view`` all start the ``rerun`` viewer
installed with this Python, its binary itself (:func:`rerun_command`), listening on this
machine only (:data:`LOCAL_BIND`), with its output in a log of its own (:func:`quiet`), so its Rust
log never reaches the terminal and a viewer left running holds none of the run's output
pipes; every wait for it is bounded.
"""

from __future__ import annotations

import contextlib
import http.client
import os
import re
import shutil
import socket
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import cast
from urllib.parse import urlsplit

import rerun_bindings
from rerun.experimental import ViewerClient

from haic_mj.viz import LiveError
from haic_mj.viz.layout import SIM_TIME

#: How long (s) one probe of a viewer's address may take (``--rerun connect``).
PROBE_TIMEOUT_S = 5.0
#: How long (s) ``--rerun spawn`` waits for the spawned viewer to answer.
SPAWN_WAIT_S = 10.0
#: The address every viewer haic-mj starts listens on (``--bind`` of ``rerun``): this
#: machine only. A viewer for other machines is one you start yourself (``rerun --bind
#: 0.0.0.0``) and reach with ``--rerun connect --rerun-url``.
LOCAL_BIND = "127.0.0.1"
#: The port of the viewer ``--rerun spawn`` starts (or reuses, when one listens there).
SPAWN_PORT = 9876
#: The longest ``--rerun-url`` accepted.
MAX_URL_CHARS = 2000
_SCHEMES = {"rerun://": "https", "rerun+http://": "http", "rerun+https://": "https"}


def check_url(url: str) -> tuple[str, str, int, str]:
    """``(http scheme, host, port, path)`` of a ``--rerun-url``, or :class:`LiveError`.

    The form Rerun accepts, with the port spelled out (1..65535) and at most
    :data:`MAX_URL_CHARS` characters, no spaces or control characters.
    """
    allowed = "rerun+http://HOST:PORT/proxy (or rerun+https://, rerun://)"
    malformed = LiveError(f"--rerun-url: must look like {allowed}, got {url[:80]!r}")
    scheme = next((v for k, v in _SCHEMES.items() if url.startswith(k)), None)
    if scheme is None or any(c.isspace() or ord(c) < 32 for c in url) or len(url) > MAX_URL_CHARS:
        raise malformed
    parts = urlsplit("http://" + url.split("://", 1)[1])
    try:
        port = parts.port or 0
    except ValueError:  # not a number, or out of range
        port = 0
    if not 1 <= port <= 65535:
        raise LiveError(f"--rerun-url: the port must be 1..65535, got {url[:80]!r}")
    if not parts.hostname:
        raise malformed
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
        strerror = err.strerror if isinstance(err, OSError) else None
        reason = strerror or str(err) or type(err).__name__
        return f"{host}:{port}: {reason}"
    finally:
        conn.close()


def has_display() -> bool:
    """Whether a viewer window can open here (on Linux: X11 or Wayland is set)."""
    if not sys.platform.startswith("linux"):
        return True
    return any(os.environ.get(v) for v in ("DISPLAY", "WAYLAND_DISPLAY", "WAYLAND_SOCKET"))


def rerun_command() -> list[str]:
    """How to start the viewer: the viewer binary of the installed ``rerun_cli`` package
    (:func:`viewer_binary`), else the ``rerun`` beside ``sys.executable`` (a venv's, found
    whether or not its ``bin`` is on PATH), else the one on PATH, else ``python -m
    rerun_cli``."""
    binary = viewer_binary()
    if binary is not None:
        return [binary]
    beside = Path(sys.executable).with_name("rerun")
    if beside.is_file() and os.access(beside, os.X_OK):
        return [str(beside)]
    exe = shutil.which("rerun")
    return [exe] if exe else [sys.executable, "-m", "rerun_cli"]


def viewer_binary() -> str | None:
    """The viewer binary that the ``rerun`` script of the ``rerun_cli`` package starts
    (``RERUN_CLI_PATH`` if set, as the script reads it), or None.

    Started directly, the pid haic-mj holds is the viewer's own: the script only runs the
    binary as its child and waits, so ending the script's pid (the fallback when a
    headless viewer cannot be reached to be told to quit) left the viewer running."""
    try:
        import rerun_cli  # type: ignore[import-untyped]
    except ImportError:
        return None
    here = Path(rerun_cli.__file__).parent
    found = [Path(os.environ["RERUN_CLI_PATH"])] if "RERUN_CLI_PATH" in os.environ else []
    found += [here / "Rerun.app" / "Contents" / "MacOS" / "Rerun", here / "rerun",
              here / "rerun.exe"]  # fmt: skip
    return next((str(b) for b in found if b.is_file() and os.access(b, os.X_OK)), None)


@contextmanager
def quiet(log: str | None) -> Iterator[None]:
    """This process's stdout and stderr (file descriptors 1 and 2, so also those of what
    it starts meanwhile) into the file ``log`` (default: discarded), restored after."""
    sys.stdout.flush()
    sys.stderr.flush()
    fd = os.open(log or os.devnull, os.O_WRONLY | os.O_CREAT | os.O_APPEND, 0o600)
    saved = [os.dup(1), os.dup(2)]
    os.dup2(fd, 1)
    os.dup2(fd, 2)
    try:
        yield
    finally:
        for target, old in zip((1, 2), saved, strict=True):
            os.dup2(old, target)
            os.close(old)
        os.close(fd)


def spawn_local(
    port: int, *, headless: bool = False, log: str | None = None, extra: list[str] | None = None
) -> int | None:
    """Start a ``rerun`` viewer listening on :data:`LOCAL_BIND`:``port``; its pid.

    ``rr.spawn`` and ``ViewerClient.spawn`` start one that listens on every interface
    (``rerun``'s ``--bind`` defaults to 0.0.0.0); this passes ``--bind``. The viewer's
    stdout and stderr (and the SDK's while it waits) go to the file ``log`` (default:
    discarded), so a viewer that cannot start prints no Rust panic into the user's
    terminal, and one that outlives the run keeps none of its output pipes open.
    """
    cmd = rerun_command()
    with quiet(log):
        return rerun_bindings.spawn(
            port=port,
            memory_limit="75%",
            server_memory_limit="1GiB",
            hide_welcome_screen=headless,
            detach_process=not headless,
            executable_name="rerun",
            executable_path=cmd[0] if len(cmd) == 1 else None,
            extra_args=["--bind", LOCAL_BIND, *(extra or [])],
            extra_env=[("RERUN_APP_ONLY", "true")],
            headless=headless,
        )


def free_port() -> int:
    """A TCP port free on this machine now (for a viewer haic-mj starts)."""
    with socket.socket() as s:
        s.bind((LOCAL_BIND, 0))
        return s.getsockname()[1]


def open_at(viewer: ViewerClient, rrd: str | Path, at: float | None, wait: float) -> None:
    """Open ``rrd`` in a running ``viewer`` and put its time cursor, paused, at ``sim_time``
    ``at`` (None: the recording's end), once it has loaded (at most ``wait`` s)."""
    viewer.open(str(Path(rrd).resolve()))
    deadline = time.monotonic() + wait
    while viewer.get_state().loading and time.monotonic() < deadline:
        time.sleep(0.2)
    if at is None:
        state = viewer.get_state()
        timelines = {t.name: t for rec in state.recordings for t in rec.timelines}
        end = timelines.get(SIM_TIME)
        at = cast(int, end.end) / 1e9 if end is not None else 0.0  # it has rows: an end
    viewer.set_time(SIM_TIME, duration=float(at), play_state="paused")


def run_viewer(
    rrd: str | Path, bind: str, verbose: bool = False, at: float | None = None
) -> str | None:
    """Open ``rrd`` in a viewer window until it is closed; why it failed, in one line
    (None: it ran). Its own log goes to the terminal only when ``verbose``.

    With ``at``, the viewer starts empty, listening on ``bind`` at a free port, and is
    told through its control client to open the recording with the time cursor at
    ``sim_time`` ``at`` (the viewer's command line cannot set the cursor).
    """
    port = free_port() if at is not None else None
    cmd = [*rerun_command(), "--bind", bind]
    cmd += [str(rrd)] if port is None else ["--port", str(port)]
    with tempfile.TemporaryDirectory(prefix="haic-mj-viewer.") as tmp:
        log = None if verbose else str(Path(tmp) / "viewer.log")
        with quiet(log) if log else contextlib.nullcontext():
            proc = subprocess.Popen(cmd)
        why = None if port is None else _seek(proc, port, rrd, at, log)
        status = proc.wait()
        if why is None and status == 0:
            return None
        return why or (last_error(log) if log else "") or f"the viewer exited with status {status}"


def _seek(proc: subprocess.Popen, port: int, rrd: str | Path, at, log: str | None) -> str | None:
    """Open ``rrd`` at ``at`` in the viewer ``proc`` listening on ``port``; why not (it
    is then stopped), or None."""
    url = f"rerun+http://{LOCAL_BIND}:{port}/proxy"
    why = wait_for(url, SPAWN_WAIT_S, log)
    if why is None:
        try:
            open_at(ViewerClient(url), rrd, at, SPAWN_WAIT_S)
        except Exception as err:  # the viewer process: closed or crashed meanwhile
            why = f"could not open the recording in it ({err})"
    if why is not None:
        proc.kill()
    return why


def wait_for(url: str, seconds: float, log: str | None = None) -> str | None:
    """Probe ``url`` until a viewer answers (``None``), the viewer's ``log`` reports an
    error, or ``seconds`` pass; the reason it did not answer."""
    deadline = time.monotonic() + seconds
    while True:
        failed = last_error(log) if log else ""
        if failed:
            return failed
        why = probe(url, timeout=min(PROBE_TIMEOUT_S, max(0.5, deadline - time.monotonic())))
        if why is None or time.monotonic() >= deadline:
            return why
        time.sleep(0.25)


def last_error(path: str) -> str:
    """The last line of a viewer's log that reports an error, shortened; "" if none."""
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
