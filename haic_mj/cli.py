"""``haic-mj`` command line: run scenarios, list them, report on results, view recordings.

Also ``haic-mj init FILE`` (a commented starter scenario), ``haic-mj components`` (every
controller, plant and disturbance the registry knows, with its parameters) and
``haic-mj --version``; ``python -m haic_mj`` is the same program. The scenario, run and
results logic is :mod:`haic_mj.api`'s, shared with scripts and notebooks: ``haic-mj run``
parses its flags (:func:`parser`: every subcommand, flag and help text), calls
:func:`haic_mj.api.run` with a :class:`Printer` and prints.

Bad input (a scenario that does not validate, a missing file, a bad flag) prints one
line to stderr and exits with code 2, before anything is written.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys
import threading
from pathlib import Path
from typing import Any, NoReturn

from haic_mj import registry, report, testing
from haic_mj.api import DEFAULT_SCENARIO, RunObserver, load, run, scenario_path, shipped_scenarios
from haic_mj.data import DATA_DIR
from haic_mj.ownership import CLI_NAMES
from haic_mj.params import describe
from haic_mj.record import atomic_path, read_runs, read_summary
from haic_mj.runner.dask_executor import EXECUTORS
from haic_mj.runner.executors import BatchLost, RunFailed
from haic_mj.scenario import ScenarioError, load_scenario
from haic_mj.version import __version__
from haic_mj.viz import (
    ALL_RUNS_UP_TO,
    DEFAULT_URL,
    FIRST_RUNS,
    LiveError,
    RunSpecError,
    first_event_time,
    parse_run_spec,
    view_problem,
)

EXIT_BAD_INPUT = 2
#: A run that failed while it ran (a component that broke, a batch whose worker kept
#: dying), not bad input.
EXIT_FAILED = 1
#: Where the viewer ``haic-mj view`` starts listens unless ``--bind`` says otherwise.
VIEW_BIND = "127.0.0.1"
#: What ``haic-mj --help`` says the program is: the first line of this module's docstring.
DESCRIPTION = (__doc__ or "").splitlines()[0]


#: The commented scenario ``haic-mj init`` writes.
STARTER = DATA_DIR / "starter.yaml"


def _fail(message: str) -> int:
    print(f"haic-mj: error: {message}", file=sys.stderr)
    return EXIT_BAD_INPUT


class Printer(RunObserver):
    """What ``haic-mj run`` prints of a run (:func:`haic_mj.api.run`'s observer), and the
    Rerun recording it streams or keeps; what it saw makes the lines after the run."""

    names = CLI_NAMES

    def __init__(self, args: argparse.Namespace):
        self.args = args
        self.periods = args.rerun in ("spawn", "connect")  # a live stream: periods here
        self.picked = None  # the runs that get a Rerun subtree
        self.live = None  # the live Rerun stream, closed by cmd_run
        self.never_settles: str | None = None  # why its runs cannot settle, if they cannot

    def scenario(self, scenario, out):
        super().scenario(scenario, out)
        if self.args.rerun is not None and scenario.model.frontier is not None:
            raise ScenarioError(_rerun_frontier(self.args.rerun, out))

    def complete(self, out):
        print(f"haic-mj: {out} is complete; nothing to resume", file=sys.stderr)

    def checked(self, scenario):
        args = self.args
        if self.periods and args.executor != "local":
            raise ScenarioError(f"--rerun {args.rerun}: streams the periods from this "
                                "process, so it needs --executor local (--rerun save works "
                                f"with --executor {args.executor})")  # fmt: skip
        self.picked = _rerun_runs(args, scenario)
        self.never_settles = scenario.model.settle_problem()  # the 20 s default: said

    def writing(self, writer):
        super().writing(writer)
        if self.never_settles:  # said once the run starts, not beside a refusal
            note = f"haic-mj: note: {self.never_settles}; its 'settled' column will be false"
            _notes([note], self.args.quiet)

    def period_observer(self, scenario):
        args = self.args
        if args.rerun == "save":
            # Import the Rerun SDK (about 0.3 s) while the workers simulate.
            threading.Thread(target=importlib.import_module, args=("haic_mj.viz.saved",),
                             daemon=True).start()  # fmt: skip
        if not self.periods:
            return None
        from haic_mj.viz.live import open_live  # the Rerun SDK: only when streaming

        self.live, notes = open_live(scenario, self.picked, args.rerun, args.rerun_url)
        _notes(notes, args.quiet)
        return self.live


def cmd_run(args) -> int:
    if args.resume is not None and (args.scenario or args.overrides or args.out or args.overwrite):
        return _fail("--resume DIR takes its scenario and overrides from DIR: "
                     "give no scenario, --set, --out or --overwrite")  # fmt: skip
    printer = Printer(args)
    try:
        code = _run(args, printer)
    finally:
        if printer.live is not None:
            printer.live.close()
    if code is not None or printer.results is None:  # stopped, or complete: nothing ran
        return code or 0
    out, results = printer.out, printer.results
    assert out is not None and results is not None
    if args.rerun == "save":
        try:
            _notes(_save_recording(out, results, printer.picked, args.rerun_contacts), args.quiet)
        except OSError as err:  # the results are complete; only the recording is missing
            return _fail(f"cannot write {err.filename or out}: {err.strerror}; the results "
                         f"in {out} are complete, without recording.rrd")  # fmt: skip
    if not args.quiet:
        print(report.table(read_summary(out)))
        where = "" if args.executor == "local" else f", dask {args.scheduler or 'local cluster'}"
        print(f"results: {out}  ({results.wall_s:.2f} s, {printer.workers} worker(s){where})")
    if args.report:
        for fig in report.figures(out):
            if not args.quiet:
                print(wrote(fig))
    return 0


def _run(args, printer: Printer) -> int | None:
    """:func:`haic_mj.api.run` for ``haic-mj run``: None when it finished, else the exit
    code of the one line printed for what stopped it."""
    out = args.resume or args.out
    try:
        scenario = None if args.resume is not None else load(scenario_path(args.scenario),
                                                             args.overrides)  # fmt: skip
        run(scenario, out, args.workers, resume=args.resume is not None, progress=not args.quiet,
            overwrite=args.overwrite, force=args.force, executor=args.executor,
            scheduler=args.scheduler, observer=printer)  # fmt: skip
    except ScenarioError as err:  # bad input, or the lock: another run writes the directory
        return _fail(str(err))
    except LiveError as err:  # no live stream (before OSError: it is a ConnectionError)
        code = _fail(str(err))
        if err.stuck:  # a Rerun call still blocks a thread:
            sys.stderr.flush()  # do not wait for it (or for Rerun's flush at exit)
            os._exit(code)
        return code
    except OSError as err:  # a full disk, no permission: name the path, keep what was there
        return _fail(_write_failed(err, printer.out or Path(out or "."), printer.writer))
    except BatchLost as err:  # a runtime failure: what finished is on disk, resumable
        print(f"haic-mj: error: {err}; the results written so far are kept in {printer.out}; "
              f"continue with: haic-mj run --resume {printer.out}", file=sys.stderr)  # fmt: skip
        return EXIT_FAILED
    except RunFailed as err:  # a component broke: the other batches are written, resumable
        if args.debug:
            print("".join(err.traces), end="", file=sys.stderr)
        print(f"haic-mj: error: {err}; the other runs are in {printer.out} (tracebacks in "
              f"{err.log}, or with --debug); once it is fixed, finish with: haic-mj run "
              f"--resume {printer.out}", file=sys.stderr)  # fmt: skip
        return EXIT_FAILED
    except KeyboardInterrupt:
        if printer.writer is None:  # nothing written yet: main's one line
            raise
        print(f"haic-mj: interrupted; the {len(printer.writer.done())} finished run(s) are in "
              f"{printer.out}; finish with: haic-mj run --resume {printer.out}",
              file=sys.stderr)  # fmt: skip
        return 130
    return None


#: What a file the report writes is, by its suffix: the figure sets write images, and some
#: a table beside them (the calibration map's ``calibration.md``).
WRITTEN_KINDS = {".png": "figure", ".svg": "figure", ".pdf": "figure", ".md": "table",
                 ".csv": "table"}  # fmt: skip


def wrote(path: Path) -> str:
    """The line that names a file the report wrote: ``figure: …png``, ``table: …md``."""
    return f"{WRITTEN_KINDS.get(Path(path).suffix, 'file')}: {path}"


def _write_failed(err: OSError, out: Path, writer) -> str:
    """One line for a failed write: the path, the reason, and what is left in ``out``."""
    path = err.filename or out
    what = err.strerror or type(err).__name__
    if writer is not None and not writer.dropped and (out / "summary.json").exists():
        left = (f"the {len(writer.done())} finished run(s) are kept in {out} "
                f"(haic-mj run --resume {out} once it can be written)")  # fmt: skip
    else:
        left = f"{out} is as it was" if out.exists() else f"nothing was written to {out}"
    return f"cannot write {path}: {what}; {left}"


def _rerun_frontier(mode: str, out: Path) -> str:
    """Why ``--rerun`` is refused for a frontier search, and what records its runs instead.

    A search's runs are rounds of probe scenarios planned as it goes, each its own results
    directory under ``rounds/``; the search scenario's own variants never run, so a
    recording of them would hold nothing. A round's scenario.yaml is an ordinary scenario
    and records as any other.
    """
    return (f"--rerun {mode}: a frontier search runs rounds of probes, each its own results "
            f"directory ({out}/rounds/NNN/), so it has no recording of its own; run it "
            f"without --rerun, then record a round: haic-mj run "
            f"{out}/rounds/NNN/scenario.yaml --rerun {mode}")  # fmt: skip


def _rerun_runs(args, scenario):
    """The runs that get a Rerun subtree (None without ``--rerun``).

    Raises:
        ScenarioError: a bad ``--rerun-*`` flag, in one line.
    """
    if args.rerun_contacts and args.rerun != "save":
        raise ScenarioError("--rerun-contacts needs --rerun save (the contacts come from "
                            "simulating the recorded runs again after the run)")  # fmt: skip
    if args.rerun is None:
        if args.rerun_runs is not None or args.rerun_url is not None:
            flag = "--rerun-runs" if args.rerun_runs is not None else "--rerun-url"
            raise ScenarioError(f"{flag} needs --rerun save, spawn or connect")
        return None
    if args.rerun_url is not None and args.rerun != "connect":
        raise ScenarioError("--rerun-url needs --rerun connect")
    try:
        picked, note = parse_run_spec(args.rerun_runs, len(scenario.start_poses()))
    except RunSpecError as err:
        raise ScenarioError(str(err)) from None
    if note:
        _notes([note], args.quiet)
    return picked


def _save_recording(out: Path, results, picked, contacts: bool = False) -> list[str]:
    """Write ``out/recording.rrd`` beside the finished results.

    The recording goes to a hidden temporary file in ``out`` and is renamed into place
    (:func:`haic_mj.record.atomic_path`), so a crash leaves either no recording or a
    whole one, never a truncated file.
    """
    from haic_mj.viz.saved import save_recording  # the Rerun SDK: only for a recording

    with atomic_path(out / "recording.rrd") as tmp:
        return save_recording(tmp, results, picked, contacts)


def _notes(notes: list[str], quiet: bool) -> None:
    if not quiet:
        for note in notes:
            print(note, file=sys.stderr)


def cmd_list(_args) -> int:
    for path in shipped_scenarios():
        try:
            desc = load_scenario(path).model.description.strip().splitlines()[0]
        except ScenarioError as err:
            desc = f"(invalid: {err})"
        print(f"{path.stem:<22} {desc}")
    return 0


def cmd_init(args) -> int:
    """Write the starter scenario; never over an existing file."""
    path: Path = args.file
    if path.exists():
        return _fail(f"{path}: exists; not overwriting it (give a new file name)")
    if path.suffix not in (".yaml", ".yml"):
        return _fail(f"{path}: a scenario file ends in .yaml or .yml")
    if not path.parent.is_dir():
        return _fail(f"{path.parent}: no such directory")
    text = STARTER.read_text().replace("FILE", str(path), 1)
    with open(path, "x") as f:  # "x": fails rather than replace a file created meanwhile
        f.write(text)
    print(f"wrote {path}; run it with: haic-mj run {path}")
    return 0


def cmd_components(args) -> int:
    """Every registered component of ``args.kind`` (default: all kinds), with its parameters.

    Built-ins and the entry points of installed plugins alike: name, where it comes from
    (``registry.source``), its class, what it is (the first line of its docstring), a
    plant's capabilities or a disturbance's requirements, and each parameter with its
    type, default, unit and description (:func:`haic_mj.params.describe`). A component
    that fails to import is listed with the reason instead of ending the listing.
    """
    lines: list[str] = []
    for k in registry.KINDS:
        if args.kind is not None and k != args.kind:
            continue
        lines.append(f"{k}:")
        for name in registry.names(k):
            try:
                cls = registry.get(k, name)
            except registry.ComponentError as err:
                lines += [f"  {name}  [{registry.source(k, name)}]", f"    error: {err}"]
                continue
            where = f"{cls.__module__}:{cls.__qualname__}"
            lines.append(f"  {name}  [{registry.source(k, name)}: {where}]")
            lines += [
                f"    hidden: the entry point {name!r} of {claim}, named like this one; "
                "this one wins, so a scenario reaches it by its dotted path"
                for claim in registry.hidden(k, name)
            ]
            lines += _component_lines(k, cls)
        lines.append("")
    print("\n".join(lines), end="")
    return 0


def _component_lines(kind: str, cls: Any) -> list[str]:
    """What ``haic-mj components`` prints under a component's name."""
    lines = []
    doc = (cls.__doc__ or "").strip().splitlines()
    if doc:
        lines.append(f"    {doc[0]}")
    if kind == "plants":  # what a plant offers, what a disturbance needs of it
        lines.append(f"    capabilities: {', '.join(sorted(cls.capabilities)) or '-'}")
    elif kind == "disturbances":
        lines.append(f"    requires: {', '.join(sorted(cls.requires)) or '-'}")
    rows = describe(cls.Params)
    width = max((len(r.name) for r in rows), default=0)
    for r in rows:
        default = "(required)" if r.default == "(required)" else f"= {r.default!r}"
        unit = f" [{r.unit}]" if r.unit else ""
        doc_ = f"  {r.doc}" if r.doc else ""
        lines.append(f"    {r.name:<{width}}  {r.type} {default}{unit}{doc_}")
    return lines


def cmd_check(args) -> int:
    """The full contract check of one component (:func:`haic_mj.testing.check`).

    A line per rule passed and exit 0, or one line naming the rule broken and exit 2.
    """
    try:
        label, passed = testing.check(args.type)
    except registry.ComponentError as err:
        return _fail(str(err))
    print("\n".join(f"{label}: {rule}" + ("" if "skipped" in rule else ": ok") for rule in passed))
    return 0


def cmd_report(args) -> int:
    if not (args.dir / "runs.csv").exists():
        return _fail(f"{args.dir}: not a results directory (no runs.csv)")
    try:  # damaged results are one line (haic_mj/reader.py checks every file it reads)
        read_runs(args.dir)  # checked even when no figure set reads it
        text = f"{report.table(read_summary(args.dir))}\n{report.extra_tables(args.dir)}"
        figs = [] if args.no_figures else report.figures(args.dir)
    except ScenarioError as err:
        return _fail(str(err))
    print(text)
    for fig in figs:
        print(wrote(fig))
    return 0


def cmd_view(args) -> int:
    problem = view_problem(args.dir, args.time, args.screenshot, args.bind)
    if problem:
        return _fail(problem)
    rrd = args.dir / "recording.rrd"
    if args.screenshot is not None:
        from haic_mj.viz.screenshot import ScreenshotError, screenshot  # the Rerun SDK

        try:
            print(f"screenshot: {screenshot(rrd, args.screenshot, at=args.time)}")
        except ScreenshotError as err:
            return _fail(str(err))
        except Exception as err:  # the viewer process: crashed, timed out
            return _fail(f"--screenshot: the headless Rerun viewer failed ({err})")
        return 0
    from haic_mj.viz.viewer import has_display, run_viewer  # imports the Rerun SDK

    instead = (
        f"render a picture with haic-mj view {args.dir} --screenshot PNG, or copy {rrd} to a "
        "machine with a display and open it there"
    )
    if not has_display():
        return _fail(f"view: no display here (DISPLAY and WAYLAND_DISPLAY are unset); {instead}")
    at = args.time if args.time is not None else first_event_time(args.dir)
    failed = run_viewer(rrd, args.bind, args.verbose, at)
    if failed:
        display = os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")
        return _fail(f"view: the viewer could not open a window on {display} ({failed}); {instead}")
    return 0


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
    run.add_argument(
        "--debug",
        action="store_true",
        help="print the traceback of a component that broke during the run (always "
        "written to DIR/errors.log)",
    )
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
        "--rerun-contacts",
        action="store_true",
        help="with --rerun save: also the recorded runs' contact points with their normal "
        "and friction forces (MuJoCo; simulated again, about the run's cost once more)",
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

    check = sub.add_parser("check", help="put a controller, plant or disturbance through the "
                           "contract checks of haic_mj.testing")  # fmt: skip
    check.add_argument("type", help="a registered name or a dotted path package.module:Class")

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
        "--time",
        type=float,
        metavar="S",
        help="sim_time to open at (default: the first disturbance in events.csv; for "
        "--screenshot, the end)",
    )
    view.add_argument(
        "--bind",
        default=VIEW_BIND,
        metavar="ADDR",
        help=f"IP address the viewer's server listens on (default {VIEW_BIND}: this machine "
        "only; 0.0.0.0 opens it to the network)",
    )
    view.add_argument("--verbose", action="store_true", help="show the viewer's own log")

    rep = sub.add_parser("report", help="print tables and write figures for a results dir")
    rep.add_argument("dir", type=Path)
    rep.add_argument("--no-figures", action="store_true", help="tables only")
    return p


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    handlers = {
        "run": cmd_run,
        "list": cmd_list,
        "init": cmd_init,
        "components": cmd_components,
        "check": cmd_check,
        "report": cmd_report,
        "view": cmd_view,
    }
    try:
        return handlers[args.command](args)
    except KeyboardInterrupt:
        print("haic-mj: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # e.g. `haic-mj report DIR | head`: the reader left, fine
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())

__all__ = ["main"]
