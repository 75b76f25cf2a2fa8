"""A PNG of a saved recording, rendered by a headless Rerun viewer.

Uses Rerun's viewer-control client (``rerun.experimental.ViewerClient``): the native
viewer runs without a window (it needs a Vulkan driver; Mesa's software ``lavapipe``,
Debian package ``mesa-vulkan-drivers``, is enough), opens the recording with its default
blueprint, and paints one frame into the PNG.
"""

from __future__ import annotations

import os
import re
import signal
import sys
import tempfile
import time
from pathlib import Path

from rerun.experimental import ViewerClient

from haic_mj.viz.viewer import SPAWN_WAIT_S, free_port, last_error, open_at, spawn_local, wait_for

#: What to install when the headless viewer finds no graphics adapter.
VULKAN_PACKAGE = "mesa-vulkan-drivers"
#: How long (s) the headless viewer may take to load a recording and settle its picture.
SCREENSHOT_WAIT_S = 60.0
_NO_ADAPTER = re.compile(r"graphics adapter|render context|vulkan|no suitable", re.IGNORECASE)


def has_vulkan() -> bool:
    """Whether a Vulkan driver is installed (its loader's ICD files; not Linux: assumed)."""
    if not sys.platform.startswith("linux"):
        return True
    if os.environ.get("VK_ICD_FILENAMES") or os.environ.get("VK_DRIVER_FILES"):
        return True
    data = os.environ.get("XDG_DATA_DIRS") or "/usr/local/share:/usr/share"
    dirs = ["/etc", str(Path.home() / ".local/share"), *data.split(":")]
    return any(any(Path(d, "vulkan", "icd.d").glob("*.json")) for d in dirs if d)


class ScreenshotError(RuntimeError):
    """The headless viewer could not make the picture; ``str(err)`` is one line."""


def screenshot(
    rrd: str | Path, png: str | Path, *, at: float | None = None, port: int | None = None
) -> Path:
    """Render a saved recording in a headless viewer and write a PNG of the whole window.

    The viewer listens on 127.0.0.1 only (:data:`haic_mj.viz.viewer.LOCAL_BIND`) and its
    stderr goes to a temporary log, so a viewer that cannot start prints no Rust panic.

    Args:
        rrd: the recording.
        png: where to write the picture (its folder must exist).
        at: ``sim_time`` (s) to put the time cursor at; default the end of the recording.
        port: gRPC port of the headless viewer; default a free one.

    Raises:
        ScreenshotError: no graphics adapter (naming the package to install), or the
            viewer failed otherwise; one line.
    """
    port = free_port() if port is None else port
    url = f"rerun+http://127.0.0.1:{port}/proxy"
    with tempfile.TemporaryDirectory(prefix="haic-mj-viewer.") as tmp:
        log = str(Path(tmp) / "viewer.log")

        def failure(err: object) -> ScreenshotError:
            text = last_error(log) or str(err)
            try:
                full = Path(log).read_text(errors="replace")
            except OSError:
                full = ""
            # only its errors: a working software driver's WARN lines name Vulkan too
            full = "\n".join(
                line for line in full.splitlines() if "ERROR" in line or "rror:" in line
            )
            if _NO_ADAPTER.search(text) or _NO_ADAPTER.search(full) or not has_vulkan():
                return ScreenshotError(
                    "--screenshot: the headless Rerun viewer found no graphics adapter (no "
                    f"Vulkan driver); install one, e.g. `apt-get install {VULKAN_PACKAGE}` "
                    "(Mesa's lavapipe), or copy the .rrd to a machine with a display and open "
                    "it with `haic-mj view DIR`"
                )
            return ScreenshotError(f"--screenshot: the headless Rerun viewer failed ({text})")

        try:
            pid = spawn_local(port, headless=True, log=log)
        except (RuntimeError, OSError) as err:  # no `rerun` executable, ...
            raise ScreenshotError(f"--screenshot: could not start `rerun` ({err})") from None
        viewer = None
        try:
            why = wait_for(url, SPAWN_WAIT_S, log)
            if why is not None:
                raise failure(why)
            try:
                viewer = ViewerClient(url, _pid=pid, _kill_on_exit=True)
                data = _take(viewer, rrd, at)
            except Exception as err:  # the viewer process: crashed, timed out, ...
                raise failure(err) from None
        finally:
            _stop(viewer, pid)
    out = Path(png)
    out.write_bytes(data)
    return out


def _stop(viewer, pid: int | None) -> None:
    """End the headless viewer (through its client, else by its pid)."""
    try:
        if viewer is not None:
            viewer.quit(timeout=5.0)
        elif pid is not None:
            os.kill(pid, signal.SIGKILL)
    except Exception:  # it is gone already
        pass


def _take(viewer, rrd: str | Path, at: float | None) -> bytes:
    """Open ``rrd`` in ``viewer``, put the cursor at ``at`` and take a settled picture."""
    deadline = time.monotonic() + SCREENSHOT_WAIT_S
    open_at(viewer, rrd, at, SCREENSHOT_WAIT_S)
    # Chunks reach the views on demand after the index has loaded: wait until two
    # frames a second apart are the same picture.
    data, previous = viewer.take_screenshot(), b""
    while data != previous and time.monotonic() < deadline:
        time.sleep(1.0)
        data, previous = viewer.take_screenshot(), data
    return data
