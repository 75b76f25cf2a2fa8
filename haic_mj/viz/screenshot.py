"""A PNG of a saved recording, rendered by a headless Rerun viewer.

Uses Rerun's viewer-control client (``rerun.experimental.ViewerClient``): the native
viewer runs without a window (it needs a Vulkan driver; Mesa's software ``lavapipe``,
Debian package ``mesa-vulkan-drivers``, is enough), opens the recording with its default
blueprint, and paints one frame into the PNG.
"""

from __future__ import annotations

import socket
import time
from pathlib import Path
from typing import cast

from haic_mj.viz.layout import SIM_TIME


def screenshot(
    rrd: str | Path, png: str | Path, *, at: float | None = None, port: int | None = None
) -> Path:
    """Render a saved recording in a headless viewer and write a PNG of the whole window.

    Args:
        rrd: the recording.
        png: where to write the picture.
        at: ``sim_time`` (s) to put the time cursor at; default the end of the recording.
        port: gRPC port of the headless viewer; default a free one.
    """
    from rerun.experimental import ViewerClient

    if port is None:
        with socket.socket() as s:
            s.bind(("127.0.0.1", 0))
            port = s.getsockname()[1]
    viewer = ViewerClient.spawn(headless=True, port=port, hide_welcome_screen=True)
    try:
        viewer.open(str(Path(rrd).resolve()))
        deadline = time.monotonic() + 60.0
        while viewer.get_state().loading and time.monotonic() < deadline:
            time.sleep(0.2)
        state = viewer.get_state()
        if at is None:
            timelines = {t.name: t for rec in state.recordings for t in rec.timelines}
            end = timelines.get(SIM_TIME)
            at = cast(int, end.end) / 1e9 if end is not None else 0.0  # it has rows: an end
        viewer.set_time(SIM_TIME, duration=float(at), play_state="paused")
        # Chunks reach the views on demand after the index has loaded: wait until two
        # frames a second apart are the same picture.
        data, previous = viewer.take_screenshot(), b""
        while data != previous and time.monotonic() < deadline:
            time.sleep(1.0)
            data, previous = viewer.take_screenshot(), data
    finally:
        viewer.quit()
    out = Path(png)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_bytes(data)
    return out
