"""Everything a command needs to make a Rerun recording, from one import.

The command line imports this module (in a background thread while a scenario loads, so
that the Rerun SDK's import overlaps other work); the code lives in the modules of
:mod:`haic_mj.viz` by concern, and this module only gathers their public names.
"""

from __future__ import annotations

from haic_mj.viz.blueprint import make_blueprint
from haic_mj.viz.layout import Layout, RunRef
from haic_mj.viz.live import LiveObserver, close_live, open_live
from haic_mj.viz.saved import SaveJob, log_run_series, log_sweep, save_recording, series_for
from haic_mj.viz.scene import log_run_static, log_scene, new_stream
from haic_mj.viz.screenshot import screenshot

__all__ = [
    "Layout",
    "LiveObserver",
    "RunRef",
    "SaveJob",
    "close_live",
    "log_run_series",
    "log_run_static",
    "log_scene",
    "log_sweep",
    "make_blueprint",
    "new_stream",
    "open_live",
    "save_recording",
    "screenshot",
    "series_for",
]
