"""The ``haic-mj`` command line's arguments: every subcommand, flag and its help text.

Apart from :mod:`haic_mj.cli` (which runs the commands) so that each stays one concern
and under the module size limit. A usage error is one line on stderr and exit code 2.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import NoReturn

from haic_mj.api import DEFAULT_SCENARIO
from haic_mj.runner.dask_executor import EXECUTORS
from haic_mj.version import __version__
from haic_mj.viz import ALL_RUNS_UP_TO, DEFAULT_URL, FIRST_RUNS

EXIT_BAD_INPUT = 2
#: A run that failed while it ran (a batch whose Dask worker kept dying), not bad input.
EXIT_FAILED = 1
#: Where the viewer ``haic-mj view`` starts listens unless ``--bind`` says otherwise.
VIEW_BIND = "127.0.0.1"
#: What ``haic-mj --help`` says the program is (the first line of :mod:`haic_mj.cli`'s docstring).
DESCRIPTION = (
    "``haic-mj`` command line: run scenarios, list them, report on results, view recordings."
)


class _Parser(argparse.ArgumentParser):
    """argparse that reports a usage error in one line (and exit code 2)."""

    def error(self, message: str) -> NoReturn:
        self.exit(EXIT_BAD_INPUT, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def parser() -> argparse.ArgumentParser:
    """The argument parser of ``haic-mj`` and all its subcommands."""
    p = _Parser(prog="haic-mj", description=DESCRIPTION)
    p.add_argument("--version", action="version", version=f"haic-mj {__version__}")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)

    run = sub.add_parser("run", help="run a scenario and write its results directory")
    run.add_argument("scenario", nargs="?", help=f"YAML file or shipped name ({DEFAULT_SCENARIO})")
    run.add_argument("--out", type=Path, help="results directory (default results/<name>)")
    run.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a scenario key, e.g. --set stop.timeout=50 "
        "--set controllers.0.grid.eps=[0.05]",
    )
    run.add_argument("--workers", type=int, default=None, help="processes (default: cores)")
    run.add_argument(
        "--executor",
        choices=EXECUTORS,
        default="local",
        help="where the batches run: local (a process pool, the default) or dask (a new "
        "local Dask cluster of --workers processes, or the cluster at --scheduler)",
    )
    run.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="with --executor dask: the scheduler of a running Dask cluster, e.g. "
        "tcp://10.0.0.5:8786 (its workers need haic-mj installed); --workers then only "
        "sets how many batches to plan for (default: the cluster's threads)",
    )
    run.add_argument(
        "--resume",
        type=Path,
        metavar="DIR",
        help="finish an interrupted run in DIR (its scenario and --set are kept there)",
    )
    run.add_argument(
        "--overwrite",
        action="store_true",
        help="replace the results already in --out (files the run did not write are kept)",
    )
    run.add_argument(
        "--force",
        action="store_true",
        help="run beyond the work limit (runs x control periods); the memory limit stays",
    )
    run.add_argument("--quiet", action="store_true", help="no progress bar, no table")
    run.add_argument("--report", action="store_true", help="also write the report figures")
    run.add_argument(
        "--rerun",
        choices=("save", "spawn", "connect"),
        help="Rerun recording: save DIR/recording.rrd, spawn a live viewer, or connect to a "
        "running one (off by default)",
    )
    run.add_argument(
        "--rerun-url",
        metavar="URL",
        help=f"viewer for --rerun connect (default {DEFAULT_URL})",
    )
    run.add_argument(
        "--rerun-runs",
        metavar="SPEC",
        help=f"runs (per variant) with their own entity subtree: 'all' or e.g. 0,5,10-20 "
        f"(default: all runs up to {ALL_RUNS_UP_TO}, else the first {FIRST_RUNS})",
    )

    sub.add_parser("list", help="list the shipped scenarios")

    init = sub.add_parser("init", help="write a commented starter scenario to FILE")
    init.add_argument("file", type=Path, help="the new scenario file (e.g. my.yaml)")

    comp = sub.add_parser(
        "components",
        help="list every controller, plant and disturbance, with its parameters",
    )
    comp.add_argument(
        "kind",
        nargs="?",
        choices=("controllers", "plants", "disturbances"),
        help="only this kind",
    )

    view = sub.add_parser("view", help="open DIR/recording.rrd in the Rerun viewer")
    view.add_argument("dir", type=Path, help="results directory of a run with --rerun save")
    view.add_argument(
        "--screenshot",
        type=Path,
        metavar="PNG",
        help="render headless into PNG instead of opening a window (needs a Vulkan driver, "
        "e.g. Mesa's lavapipe)",
    )
    view.add_argument(
        "--time", type=float, metavar="S", help="sim_time of the screenshot (default: the end)"
    )
    view.add_argument(
        "--bind",
        default=VIEW_BIND,
        metavar="ADDR",
        help=f"IP address the viewer's server listens on (default {VIEW_BIND}: this machine "
        "only; 0.0.0.0 opens it to the network)",
    )

    rep = sub.add_parser("report", help="print tables and write figures for a results dir")
    rep.add_argument("dir", type=Path)
    rep.add_argument("--no-figures", action="store_true", help="tables only")
    return p
