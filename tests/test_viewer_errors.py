"""Viewer errors say what to do, never hang, and never leave a traceback or a file behind.

``haic-mj run --rerun spawn|connect`` with a bad ``--rerun-url``, no viewer listening, a
listener that is not a viewer or no display, and ``haic-mj view`` on missing or corrupt
recordings, with bad ``--time``, ``--screenshot`` or ``--bind`` values, no display or no
Vulkan driver: each exits 2 with one line on stderr, and the directory it ran in is
unchanged. Every viewer haic-mj starts listens on 127.0.0.1.
"""

from __future__ import annotations

import http.server
import os
import socket
import threading
import time
from pathlib import Path

import pytest

from tests.conftest import run_cli

SHORT = ["aic_limit", "--set", "stop.timeout=1", "--quiet"]
RRD_HEAD = b"RRF2" + bytes(60)  # a header haic-mj accepts; the viewer never gets to read it


def snapshot(root: Path) -> dict[str, tuple[int, int, int]]:
    """Every path under ``root`` with its size, mtime and mode."""
    out = {}
    for path in sorted(root.rglob("*")):
        st = path.lstat()
        out[str(path.relative_to(root))] = (st.st_size, st.st_mtime_ns, st.st_mode)
    return out


def assert_refused(proc, expect: str, before: dict, root: Path) -> None:
    lines = proc.stderr.strip().splitlines()
    assert proc.returncode == 2, proc.stderr
    assert len(lines) == 1, proc.stderr
    assert "Traceback" not in proc.stderr and "panicked" not in proc.stderr
    assert expect in lines[0], lines[0]
    assert snapshot(root) == before  # nothing written, nothing changed


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture
def silent_listener():
    """A TCP port that accepts connections and never says a word."""
    srv = socket.socket()
    srv.bind(("127.0.0.1", 0))
    srv.listen(8)
    srv.settimeout(0.2)
    held, stop = [], threading.Event()

    def serve():
        while not stop.is_set():
            try:
                held.append(srv.accept()[0])
            except OSError:
                pass

    thread = threading.Thread(target=serve, daemon=True)
    thread.start()
    yield f"rerun+http://127.0.0.1:{srv.getsockname()[1]}/proxy"
    stop.set()
    thread.join()
    for conn in held:
        conn.close()
    srv.close()


@pytest.fixture
def plain_http():
    """An HTTP server that answers everything with 200 and no gRPC headers."""

    class Handler(http.server.BaseHTTPRequestHandler):
        def do_POST(self):
            self.send_response(200)
            self.send_header("content-length", "0")
            self.end_headers()

        def log_message(self, *args):
            pass

    srv = http.server.HTTPServer(("127.0.0.1", 0), Handler)
    thread = threading.Thread(target=srv.serve_forever, daemon=True)
    thread.start()
    yield f"rerun+http://127.0.0.1:{srv.server_address[1]}/proxy"
    srv.shutdown()
    srv.server_close()


BAD_URLS = [
    ("http://127.0.0.1:9876/proxy", "must look like rerun+http://"),
    ("garbage", "must look like"),
    ("", "must look like"),
    ("rerun+http://127.0.0.1:99999/proxy", "the port must be 1..65535"),
    ("rerun+http://127.0.0.1:0/proxy", "the port must be 1..65535"),
    ("rerun+http://127.0.0.1:abc/proxy", "the port must be 1..65535"),
    ("rerun+http://127.0.0.1/proxy", "the port must be 1..65535"),
    ("rerun+http://127.0.0.1:9876/other", "the path must be /proxy"),
    ("rerun+http://127.0.0.1:9876/proxy?x=1", "the path must be /proxy"),
    ("rerun+http://127.0.0.1:9876/proxy#top", "the path must be /proxy"),
    ("rerun+http://:9876/proxy", "must look like"),
    ("rerun+http://127.0.0.1:9876/proxy\n", "must look like"),
    ("rerun+http://a b:9876/proxy", "must look like"),
    ("rerun+http://" + "h" * 3000 + ":1/proxy", "must look like"),
    ("file:///etc/passwd", "must look like"),
]


@pytest.mark.parametrize(("url", "expect"), BAD_URLS, ids=[u[:40] for u, _ in BAD_URLS])
def test_bad_rerun_url(tmp_path, url, expect):
    before = snapshot(tmp_path)
    proc = run_cli("run", *SHORT, "--out", str(tmp_path / "r"), "--rerun", "connect",
                   "--rerun-url", url, cwd=tmp_path)  # fmt: skip
    assert_refused(proc, f"--rerun-url: {expect}", before, tmp_path)


def _connect(tmp_path, url):
    before = snapshot(tmp_path)
    t0 = time.monotonic()
    proc = run_cli("run", *SHORT, "--out", str(tmp_path / "r"), "--rerun", "connect",
                   "--rerun-url", url, cwd=tmp_path)  # fmt: skip
    return proc, before, time.monotonic() - t0


def test_connect_refused(tmp_path):
    proc, before, _ = _connect(tmp_path, f"rerun+http://127.0.0.1:{_free_port()}/proxy")
    assert_refused(proc, "--rerun connect: no Rerun viewer at", before, tmp_path)
    assert "start one with `rerun` first, or check --rerun-url" in proc.stderr


def test_connect_unresolvable_host(tmp_path):
    proc, before, _ = _connect(tmp_path, "rerun+http://no-such-host.invalid:9876/proxy")
    assert_refused(proc, "no Rerun viewer at", before, tmp_path)


def test_connect_to_a_silent_listener_gives_up(tmp_path, silent_listener):
    """Rerun's own client waits for ever here; the probe gives up after its timeout."""
    from haic_mj.viz.viewer import PROBE_TIMEOUT_S

    proc, before, took = _connect(tmp_path, silent_listener)
    assert_refused(proc, "did not answer within", before, tmp_path)
    assert took < PROBE_TIMEOUT_S + 20


def test_connect_to_a_server_that_is_not_a_viewer(tmp_path, plain_http):
    proc, before, _ = _connect(tmp_path, plain_http)
    assert_refused(proc, "is not a Rerun viewer", before, tmp_path)


def _no_display(monkeypatch):
    for var in ("DISPLAY", "WAYLAND_DISPLAY", "WAYLAND_SOCKET"):
        monkeypatch.delenv(var, raising=False)


def test_spawn_without_a_display(tmp_path, monkeypatch):
    from haic_mj.viz.viewer import SPAWN_PORT, probe

    if probe(f"rerun+http://127.0.0.1:{SPAWN_PORT}/proxy", timeout=1.0) is None:
        pytest.skip("a viewer listens on the spawn port: spawn would reuse it")
    _no_display(monkeypatch)
    before = snapshot(tmp_path)
    proc = run_cli("run", *SHORT, "--out", str(tmp_path / "r"), "--rerun", "spawn", cwd=tmp_path)
    assert_refused(proc, "--rerun spawn: no display here", before, tmp_path)
    assert "--rerun save" in proc.stderr and "haic-mj view" in proc.stderr


def test_spawn_with_a_display_that_does_not_open(tmp_path, monkeypatch):
    """A DISPLAY that names no X server: the viewer fails; its error, not its log, shows."""
    import shutil

    from haic_mj.viz.viewer import SPAWN_PORT, probe

    if shutil.which("rerun") is None or Path("/tmp/.X11-unix/X97").exists():
        pytest.skip("no rerun executable, or an X server on :97")
    if probe(f"rerun+http://127.0.0.1:{SPAWN_PORT}/proxy", timeout=1.0) is None:
        pytest.skip("a viewer listens on the spawn port: spawn would reuse it")
    _no_display(monkeypatch)
    monkeypatch.setenv("DISPLAY", ":97")
    before = snapshot(tmp_path)
    proc = run_cli("run", *SHORT, "--out", str(tmp_path / "r"), "--rerun", "spawn", cwd=tmp_path)
    assert_refused(proc, "--rerun spawn: the viewer did not start", before, tmp_path)
    assert "WARN" not in proc.stderr and "INFO" not in proc.stderr  # the viewer's log stays out


BAD_RUN_FLAGS = [
    (["--rerun", "save", "--rerun-runs", "x"], "'x' is not a run index"),
    (["--rerun", "save", "--rerun-runs", "5-2"], "runs backwards"),
    (["--rerun", "save", "--rerun-runs", "-1"], "'-1' is not a run index"),
    (["--rerun", "save", "--rerun-runs", ""], "is not a run index"),
    (["--rerun", "save", "--rerun-runs", "0,,0"], "is not a run index"),
    (["--rerun", "save", "--rerun-runs", "1.5"], "'1.5' is not a run index"),
    (["--rerun", "save", "--rerun-runs", "all,0"], "'all' is not a run index"),
    (["--rerun", "save", "--rerun-runs", "0-99999999999999999999"], "does not exist"),
    (
        ["--rerun", "spawn", "--rerun-url", "rerun+http://127.0.0.1:1/proxy"],
        "needs --rerun connect",
    ),
    (["--rerun-url", "rerun+http://127.0.0.1:1/proxy"], "--rerun-url needs --rerun"),
    (["--rerun-contacts"], "--rerun-contacts needs --rerun save"),
    (["--rerun", "spawn", "--rerun-contacts"], "--rerun-contacts needs --rerun save"),
    (["--rerun", "stream"], "invalid choice"),
    (["--rerun"], "expected one argument"),
]


@pytest.mark.parametrize(
    ("args", "expect"), BAD_RUN_FLAGS, ids=[" ".join(a) for a, _ in BAD_RUN_FLAGS]
)
def test_bad_rerun_flags(tmp_path, args, expect):
    before = snapshot(tmp_path)
    proc = run_cli("run", *SHORT, "--out", str(tmp_path / "r"), *args, cwd=tmp_path)
    assert_refused(proc, expect, before, tmp_path)


# haic-mj view ---------------------------------------------------------------------------


def _results(tmp_path: Path, content: bytes | None = RRD_HEAD) -> Path:
    d = tmp_path / "res"
    d.mkdir()
    if content is not None:
        (d / "recording.rrd").write_bytes(content)
    return d


def _view(tmp_path, *args):
    before = snapshot(tmp_path)
    return run_cli("view", *args, cwd=tmp_path), before


def test_view_missing_directory(tmp_path):
    proc, before = _view(tmp_path, str(tmp_path / "nope"))
    assert_refused(proc, "no such directory; make one with haic-mj run", before, tmp_path)


def test_view_a_file_not_a_directory(tmp_path):
    (tmp_path / "f").write_text("x")
    proc, before = _view(tmp_path, str(tmp_path / "f"))
    assert_refused(proc, "not a directory", before, tmp_path)


def test_view_without_a_recording(tmp_path):
    d = _results(tmp_path, None)
    proc, before = _view(tmp_path, str(d))
    assert_refused(proc, "no recording (recording.rrd)", before, tmp_path)


def test_view_recording_is_a_directory(tmp_path):
    d = _results(tmp_path, None)
    (d / "recording.rrd").mkdir()
    proc, before = _view(tmp_path, str(d))
    assert_refused(proc, "no recording (recording.rrd)", before, tmp_path)


@pytest.mark.parametrize(
    "content",
    [b"", b"RR", b"RRF", b"RRFx" + bytes(10), b"PK\x03\x04zipfile", b"\x00" * 100, b"RRD2"],
    ids=["empty", "2-bytes", "magic-only", "no-version", "zip", "zeros", "wrong-magic"],
)
def test_view_corrupt_recording(tmp_path, content):
    d = _results(tmp_path, content)
    proc, before = _view(tmp_path, str(d))
    assert_refused(proc, "not a Rerun recording", before, tmp_path)


BAD_VIEW_FLAGS = [
    (["--screenshot", "p.png", "--time", "nan"], "--time: must be a finite sim_time >= 0"),
    (["--screenshot", "p.png", "--time", "inf"], "--time: must be a finite sim_time >= 0"),
    (["--screenshot", "p.png", "--time=-inf"], "--time: must be a finite sim_time >= 0"),
    (["--screenshot", "p.png", "--time=-1"], "--time: must be a finite sim_time >= 0"),
    (["--screenshot", "p.png", "--time", "abc"], "invalid float value"),
    (["--screenshot", "p.png", "--time"], "expected one argument"),
    (["--time", "nan"], "--time: must be a finite sim_time >= 0"),
    (["--screenshot", "nodir/p.png"], "no such directory"),
    (["--screenshot", "p.jpg"], "must end in .png"),
    (["--screenshot", "p"], "must end in .png"),
    (["--screenshot", "adir.png"], "is a directory"),
    (["--bind", "localhost-ish"], "--bind: must be an IP address"),
    (["--bind", ""], "--bind: must be an IP address"),
    (["--bind", "999.1.1.1"], "--bind: must be an IP address"),
    (["--port", "1"], "unrecognized arguments"),
]


@pytest.mark.parametrize(
    ("args", "expect"), BAD_VIEW_FLAGS, ids=[" ".join(a) for a, _ in BAD_VIEW_FLAGS]
)
def test_bad_view_flags(tmp_path, args, expect):
    d = _results(tmp_path)
    (tmp_path / "adir.png").mkdir()
    proc, before = _view(tmp_path, str(d), *args)
    assert_refused(proc, expect, before, tmp_path)


def test_view_without_a_display(tmp_path, monkeypatch):
    _no_display(monkeypatch)
    d = _results(tmp_path)
    proc, before = _view(tmp_path, str(d))
    assert_refused(proc, "view: no display here", before, tmp_path)
    assert "--screenshot PNG" in proc.stderr and "machine with a display" in proc.stderr


def test_screenshot_without_vulkan_names_the_package(tmp_path):
    import shutil

    from haic_mj.viz.screenshot import VULKAN_PACKAGE, has_vulkan

    if has_vulkan() or shutil.which("rerun") is None:
        pytest.skip("a Vulkan driver is installed (the screenshot would work)")
    d = _results(tmp_path)
    proc, before = _view(tmp_path, str(d), "--screenshot", str(tmp_path / "p.png"))
    assert_refused(proc, f"apt-get install {VULKAN_PACKAGE}", before, tmp_path)
    assert "transport error" not in proc.stderr and "stack backtrace" not in proc.stderr


def test_spawned_viewers_listen_on_localhost_only(tmp_path):
    """The viewer haic-mj starts (spawn, screenshot) is given ``--bind 127.0.0.1``.

    Checked on a headless viewer: it binds and stays up without a display. A windowed one
    started here without a display raced its own exit: under load it could fail to open
    the window before binding and never print where it listens (seen once in CI). Both
    are started by the same :func:`spawn_local`, with the same ``--bind``."""
    import shutil

    from rerun.experimental import ViewerClient

    from haic_mj.viz.viewer import LOCAL_BIND, spawn_local

    if shutil.which("rerun") is None:
        pytest.skip("no rerun executable")
    port, log = _free_port(), tmp_path / "viewer.log"
    pid = spawn_local(port, headless=True, log=str(log))
    try:
        deadline = time.monotonic() + 20
        while "Listening" not in (log.read_text(errors="replace") if log.exists() else ""):
            assert time.monotonic() < deadline, log.read_text(errors="replace")
            time.sleep(0.2)
    finally:  # through its client, as the screenshot ends it
        url = f"rerun+http://{LOCAL_BIND}:{port}/proxy"
        ViewerClient(url, _pid=pid, _kill_on_exit=True).quit(timeout=5.0)
    text = log.read_text(errors="replace")
    assert f"{LOCAL_BIND}:{port}" in text and "0.0.0.0" not in text


def test_view_passes_bind_to_the_viewer(tmp_path, monkeypatch):
    """``haic-mj view`` runs ``rerun --bind 127.0.0.1 DIR/recording.rrd`` (default)."""
    from haic_mj import cli
    from haic_mj.viz import viewer

    d = _results(tmp_path)
    calls = []

    class Exited:  # the viewer window, closed at once
        def __init__(self, cmd):
            calls.append(cmd)

        def wait(self):
            return 0

    monkeypatch.setenv("DISPLAY", ":0")
    monkeypatch.setattr(viewer.subprocess, "Popen", Exited)
    assert cli.main(["view", str(d)]) == 0
    assert calls[0][-3:] == ["--bind", "127.0.0.1", str(d / "recording.rrd")]
    assert cli.main(["view", str(d), "--bind", "0.0.0.0"]) == 0
    assert calls[1][-3:-1] == ["--bind", "0.0.0.0"]


def test_view_opens_at_the_first_disturbance(tmp_path):
    """Without ``--time``, ``haic-mj view`` puts the cursor at the first event in
    events.csv; a missing, empty or unreadable events.csv leaves the viewer's own start."""
    from haic_mj.viz import first_event_time as _first_event

    d = _results(tmp_path)
    assert _first_event(d) is None
    (d / "events.csv").write_text("variant,run,t,event\n")
    assert _first_event(d) is None
    (d / "events.csv").write_text("variant,run,t,event\na,1,54.1,push\na,0,12.5,kidnap\n")
    assert _first_event(d) == 12.5
    (d / "events.csv").write_text("variant,run,t,event\na,0,abc,push\n")
    assert _first_event(d) is None


def test_the_viewer_beside_this_python_comes_first(tmp_path, monkeypatch):
    """A venv's ``rerun`` is found though its bin is not on PATH (issue 24): its package's
    binary, else the script beside this Python."""
    import sys

    from haic_mj.viz import viewer

    monkeypatch.setenv("PATH", str(tmp_path))
    beside = Path(sys.executable).with_name("rerun")
    if not beside.is_file():
        pytest.skip("no rerun beside this Python")
    binary = viewer.viewer_binary()
    assert binary is not None and Path(binary).parent.name == "rerun_cli"
    assert viewer.rerun_command() == [binary]
    monkeypatch.setattr(viewer, "viewer_binary", lambda: None)
    assert viewer.rerun_command() == [str(beside)]


def test_a_killed_headless_viewer_leaves_no_process(tmp_path):
    """The pid haic-mj holds is the viewer itself, so the screenshot's fallback kill ends
    it (the venv's script would have left its child binary running)."""
    import signal
    import time

    from haic_mj.viz.viewer import free_port, spawn_local, viewer_binary

    binary = viewer_binary()
    if binary is None or not Path("/proc").is_dir():
        pytest.skip("no rerun_cli binary, or no /proc to look at processes with")
    pid = spawn_local(free_port(), headless=True, log=str(tmp_path / "viewer.log"))
    assert pid is not None
    try:
        assert Path(f"/proc/{pid}/exe").resolve() == Path(binary).resolve()
        family = {pid, *_children(pid)}  # read before the kill, which orphans them
    finally:
        os.kill(pid, signal.SIGKILL)
    deadline = time.monotonic() + 10
    while time.monotonic() < deadline and _running(family):
        time.sleep(0.1)
    assert not _running(family)


def _stat(proc: Path) -> tuple[str, int] | None:
    """A process's state letter and parent pid, None when it is gone."""
    try:
        state, ppid = (proc / "stat").read_text().rsplit(")", 1)[1].split()[:2]
    except OSError:
        return None
    return state, int(ppid)


def _children(pid: int) -> list[int]:
    procs = [p for p in Path("/proc").iterdir() if p.name.isdigit()]
    return [int(p.name) for p in procs if (_stat(p) or ("", -1))[1] == pid]


def _running(pids: set[int]) -> bool:
    """Any of ``pids`` (the viewer and the processes it had started) still alive, not a
    zombie waiting to be reaped."""
    return any((_stat(Path(f"/proc/{p}")) or ("Z", 0))[0] != "Z" for p in pids)


def test_view_with_a_dead_display_is_one_line(tmp_path, monkeypatch):
    """A DISPLAY that names no X server: one line naming the display, exit 2, no Rust log."""
    from haic_mj.viz.viewer import rerun_command

    if not Path(rerun_command()[0]).is_file() or Path("/tmp/.X11-unix/X97").exists():
        pytest.skip("no rerun executable, or an X server on :97")
    _no_display(monkeypatch)
    monkeypatch.setenv("DISPLAY", ":97")
    d = _results(tmp_path)
    proc, before = _view(tmp_path, str(d))
    assert_refused(proc, "view: the viewer could not open a window on :97", before, tmp_path)
    assert proc.returncode == 2 and len(proc.stderr.strip().splitlines()) == 1
    assert "WARN" not in proc.stderr and "INFO" not in proc.stderr
