"""Robustness frontiers: the bisection on synthetic success curves, a real search on the
unicycle (frontier.csv, figures, resume after an interruption gives the same bytes), and
bad ``frontier:`` sections refused in one line."""

from __future__ import annotations

import importlib.util
import json
import math
import re

import pytest

from haic_mj.frontier.search import Axis, bracket, brackets, next_probes
from haic_mj.scenario import ScenarioError, load_scenario
from tests.conftest import run_cli

LEVELS = [0.95, 0.5]


def search(axis: Axis, rate_at, trials: int = 8, levels=LEVELS) -> dict[float, tuple[int, int]]:
    """Run the search to its end on a synthetic curve: each probe gets round(p * trials)."""
    counts: dict[float, tuple[int, int]] = {}
    for _ in range(100):
        probes = next_probes(axis, counts, levels)
        if not probes:
            return counts
        for m in probes:
            assert m not in counts, "a magnitude is probed twice"
            counts[m] = (round(rate_at(m) * trials), trials)
    raise AssertionError("the search did not end")


def step_at(threshold: float, worse: str = "increasing"):
    if worse == "increasing":
        return lambda m: 1.0 if m < threshold else 0.0
    return lambda m: 1.0 if m > threshold else 0.0


@pytest.mark.parametrize(
    ("axis", "threshold"),
    [
        (Axis(0.0, 20.0), 7.3),
        (Axis(0.0, 20.0), 0.4),
        (Axis(0.0, 20.0), 19.6),
        (Axis(0.02, 1.0, worse="decreasing"), 0.37),
        (Axis(0.01, 1.0, worse="decreasing", log=True), 0.031),
        (Axis(1e-4, 0.3, log=True, tolerance=0.02, max_probes=12), 0.0042),
    ],
)
def test_step_curve_bracket_holds_the_step_and_is_within_tolerance(axis, threshold):
    worse = axis.worse
    counts = search(axis, step_at(threshold, worse))
    for b in brackets(axis, counts, LEVELS):
        assert b.status == "found", b
        assert b.m_pass is not None and b.m_fail is not None
        lo, hi = sorted((b.m_pass, b.m_fail))
        assert lo <= threshold <= hi
        assert abs(axis.severity(b.m_fail) - axis.severity(b.m_pass)) <= axis.tolerance
        assert lo <= b.estimate <= hi
    assert len(counts) <= axis.max_probes


def test_logistic_curve_each_level_is_bracketed_where_the_curve_crosses_it():
    mid, width = 6.0, 1.5

    def p(m: float) -> float:
        return 1.0 / (1.0 + math.exp((m - mid) / width))

    axis = Axis(0.0, 20.0, tolerance=0.02, max_probes=16)
    counts = search(axis, p, trials=1000)
    for b in brackets(axis, counts, LEVELS):
        crossing = mid + width * math.log(1 / b.level - 1)  # p(crossing) = level
        assert b.status == "found"
        assert b.m_pass <= crossing <= b.m_fail
        assert abs(b.estimate - crossing) < 20 * 0.02


def test_integer_class_probes_whole_numbers_and_ends_on_neighbours():
    axis = Axis(0.0, 30.0, integer=True, tolerance=0.01, max_probes=16)
    counts = search(axis, step_at(11.5))
    assert all(m == int(m) for m in counts)
    for b in brackets(axis, counts, LEVELS):
        assert b.status == "found" and (b.m_pass, b.m_fail) == (11.0, 12.0)


def test_probe_budget_bounds_the_search_and_is_reported():
    axis = Axis(0.0, 1.0, tolerance=1e-4, max_probes=5)
    counts = search(axis, step_at(0.3141))
    assert len(counts) == 5
    b = bracket(axis, counts, 0.5)
    assert b.status == "max_probes" and b.m_pass <= 0.3141 <= b.m_fail


def test_above_and_below_the_range_close_after_the_two_ends():
    axis = Axis(0.0, 10.0)
    always = search(axis, lambda m: 1.0)
    never = search(axis, lambda m: 0.0)
    assert sorted(always) == sorted(never) == [0.0, 10.0]
    assert {b.status for b in brackets(axis, always, LEVELS)} == {"above"}
    assert {b.status for b in brackets(axis, never, LEVELS)} == {"below"}


def test_levels_between_the_rates_are_found_separately():
    """A curve at 100 % up to 4, 75 % up to 9, then 0 %: the 95 % and 50 % frontiers differ."""
    axis = Axis(0.0, 16.0, tolerance=0.01, max_probes=20)
    counts = search(axis, lambda m: 1.0 if m < 4 else 0.75 if m < 9 else 0.0)
    b95, b50 = brackets(axis, counts, LEVELS)
    assert b95.m_pass <= 4 <= b95.m_fail and b95.m_fail - b95.m_pass <= 0.16
    assert b50.m_pass <= 9 <= b50.m_fail and b50.m_fail - b50.m_pass <= 0.16


def test_a_lucky_pass_beyond_the_first_failure_does_not_move_the_frontier():
    axis = Axis(0.0, 10.0)
    counts = {0.0: (8, 8), 2.5: (8, 8), 5.0: (2, 8), 7.5: (8, 8), 10.0: (0, 8)}
    b = bracket(axis, counts, 0.5)
    assert (b.m_pass, b.m_fail) == (2.5, 5.0)


def test_next_probes_depend_on_results_only_not_on_their_order():
    axis = Axis(0.0, 10.0)
    counts = {0.0: (8, 8), 10.0: (0, 8), 5.0: (8, 8)}
    again = dict(reversed(list(counts.items())))
    assert next_probes(axis, counts, LEVELS) == next_probes(axis, again, LEVELS) == [7.5]


# --------------------------------------------------------------------- a real search

UNICYCLE = """
description: tiny unicycle frontier
plant: {type: unicycle}
controllers:
  - type: haic
    params: {eps: 0.001}
  - type: robust_haic
starts: {type: poses, poses: [[0.5, 0.5, 0.5]]}
goals: [[0, 0, 0]]
sensor: {sigma_xy: 1.0e-6, sigma_theta: 1.0e-6}
stop: {rule: duration, timeout: 60, x_tol: 0.05, theta_tol: 0.2, v_tol: 0.05,
       omega_tol: 0.2, hold: 1.0}
record: {enabled: false}
report: {figures: [frontier]}
frontier:
  seeds_per_probe: 2
  max_seeds: 2                # no top-ups here (tests/test_frontier_search.py has them)
  max_probes: 3
  classes:
    kidnap:
      disturbance: {type: kidnap, at: 40, offset: ["-$m", 0, 0], spread: [0.01, 0.01, 0.02]}
      range: [0, 3]
    latency:
      disturbance: {type: sensor, latency: $m}
      range: [0, 20]
      integer: true
"""


def _files(d) -> dict[str, bytes]:
    """Every file of a frontier results directory that must not depend on interruptions."""
    out = {p.relative_to(d).as_posix(): p.read_bytes()
           for p in sorted(d.rglob("*.csv")) if p.name != "timing.csv"}  # fmt: skip
    summary = json.loads((d / "summary.json").read_text())
    summary.pop("wall_s")
    out["summary.json"] = json.dumps(summary, sort_keys=True).encode()
    return out


@pytest.mark.slow  # 17-29 s: CI reached 916 s of its 900 (session 8)
def test_unicycle_search_writes_frontier_and_resumes_to_the_same_bytes(
    tmp_path, write_scenario, monkeypatch
):
    from haic_mj import record
    from haic_mj.api import run
    from haic_mj.frontier.tables import read_frontier_csv
    from haic_mj.record import read_runs
    from haic_mj.report import extra_tables, figures

    path = write_scenario(UNICYCLE, "uni_frontier.yaml")
    sc = load_scenario(path)
    whole = tmp_path / "whole"  # through the command line, 2 workers
    proc = run_cli("run", str(path), "--out", str(whole), "--workers", "2", "--quiet")
    assert proc.returncode == 0, proc.stderr
    proc = run_cli("run", "--resume", str(whole), "--quiet")
    assert proc.returncode == 0 and "nothing to resume" in proc.stderr

    table = read_frontier_csv(whole / "frontier.csv")
    assert len(table) == 2 * 2 * 2  # classes x controllers x levels
    assert {r["status"] for r in table} <= {"found", "above", "below", "max_probes"}
    assert all(r["probes"] <= 3 for r in table)
    rows = read_runs(whole)
    assert {r["disturbance"] for r in rows} == {"kidnap", "latency"}
    assert all(r["run"] in (0, 1) for r in rows)  # a probe's seeds: runs 0..n-1
    # the time-limit check: bracket ends again, 1.5 x the scenario's 60 s (no settle here)
    assert {r["timeout"] for r in rows} == {60.0, 90.0}
    assert {r["timeout"] for r in rows if r["longer"]} == {90.0}
    assert any(r["round"] == 1 for r in rows), "the search went on past the range ends"
    latency = [r["magnitude"] for r in rows if r["disturbance"] == "latency"]
    assert all(m == int(m) for m in latency)
    # each row's success counts in the table: recount the bracket ends
    for t in table:
        if t["m_fail"] is not None:
            mine = [r for r in rows if r["disturbance"] == t["class"]
                    and r["variant"].startswith(t["controller"] + " ")
                    and r["magnitude"] == t["m_fail"] and not r["longer"]]  # fmt: skip
            assert len(mine) == t["fail_trials"] == 2
            assert sum(r["reached"] for r in mine) == t["fail_successes"]
    summary = json.loads((whole / "summary.json").read_text())
    assert summary["complete"] and summary["frontier"]["runs"] == len(rows)
    assert re.search(r"\| kidnap +\| haic +\|", extra_tables(whole))  # an aligned table
    assert {p.name for p in figures(whole)} == {"frontier_kidnap.png", "frontier_latency.png"}

    # In this process with 1 worker (one batch per probe), interrupted after 5 of round
    # 0's 8 batches, then after its last 3 and the first of round 1's; resumed: the same
    # files, byte for byte, as the uninterrupted 2-worker run.
    assert len({r["variant"] for r in rows if r["round"] == 0}) == 8
    assert len({r["variant"] for r in rows if r["round"] == 1}) >= 2
    original_add = record.ResultsWriter.add
    cut = tmp_path / "cut"
    for stop_after in (5, 4):
        added = {"n": 0}

        def add(self, part, stop_after=stop_after, added=added):
            original_add(self, part)
            added["n"] += 1
            if added["n"] == stop_after:
                raise KeyboardInterrupt

        monkeypatch.setattr(record.ResultsWriter, "add", add)
        with pytest.raises(KeyboardInterrupt):
            run(sc, cut, workers=1, resume=True)  # a new directory, then resumed
        assert not json.loads((cut / "summary.json").read_text())["complete"]
    monkeypatch.setattr(record.ResultsWriter, "add", original_add)
    run(out=cut, resume=True, workers=1)
    assert _files(cut) == _files(whole)
    if importlib.util.find_spec("distributed") is not None:  # every round on one cluster
        on_dask = tmp_path / "dask"
        proc = run_cli("run", str(path), "--out", str(on_dask), "--workers", "2", "--quiet",
                       "--executor", "dask")  # fmt: skip
        assert proc.returncode == 0, proc.stderr
        assert _files(on_dask) == _files(whole)
    events = (whole / "events.csv").read_text()
    assert events.startswith("variant,") and "kidnap:3.0" in events  # every round's events
    assert (whole / "timing.csv").read_text().count("\n") == 1 + len({r["variant"] for r in rows})
    assert not (cut / "parts").exists()


def test_shipped_frontier_scenario_loads_with_its_seven_classes():
    sc = load_scenario("scenarios/robustness_frontier.yaml")
    fr = sc.model.frontier
    assert fr is not None and len(fr.classes) == 7
    assert fr.classes["latency"].integer and fr.classes["floor"].worse == "decreasing"


# ------------------------------------------------------------------------ bad input

BAD = [
    ("disturbance: {type: kidnap, at: 40, offset: [1, 0, 0]}", "placeholder"),
    ("range: [3, 0]", "lo must be < hi"),
    ("range: [0, 3]\n      log: true", "lo > 0"),
    ("range: [0, 2.5]\n      integer: true", "whole ends"),
    ("range: [0, 3]\n      worse: up", "worse"),
    ("range: [0, 3]\n      colour: red", "colour"),
    ("disturbance: {type: sensor, noise: $m}", "noise"),  # a variance of 3 m² at the end
    ('disturbance: {type: friction, scale: "$m + 1"}', "capability"),  # unicycle: none
    ("disturbance: {type: nosuch, x: $m}", "nosuch"),
]


@pytest.mark.parametrize(("change", "needle"), BAD)
def test_bad_frontier_class_is_one_located_error(write_scenario, change, needle):
    text = UNICYCLE
    if change.startswith("disturbance"):
        text = text.replace(
            'disturbance: {type: kidnap, at: 40, offset: ["-$m", 0, 0], spread: '
            "[0.01, 0.01, 0.02]}",
            change,
        )
    else:
        text = text.replace("range: [0, 3]", change, 1)
    with pytest.raises(ScenarioError) as err:
        load_scenario(write_scenario(text))
    msg = str(err.value)
    assert "\n" not in msg and "frontier" in msg and needle in msg, msg


@pytest.mark.parametrize(
    ("change", "needle"),
    [
        ("seeds_per_probe: 2", "seeds_per_probe: 100000"),
        ("max_probes: 3", "max_probes: 1"),
        ("max_probes: 3", "levels: [0.5, 1.5]"),
        ("max_probes: 3", "tolerance: 1.5"),
        ("report: {figures: [frontier]}", "suite: {a: {b: []}}"),
    ],
)
def test_bad_frontier_settings_are_refused(write_scenario, change, needle):
    with pytest.raises(ScenarioError) as err:
        load_scenario(write_scenario(UNICYCLE.replace(change, needle)))
    assert "\n" not in str(err.value)


def test_too_many_classes_is_refused(write_scenario):
    from haic_mj.scenario.limits import MAX_FRONTIER_CLASSES

    classes = "".join(
        f"    c{i}:\n      disturbance: {{type: sensor, latency: $m}}\n"
        "      range: [0, 3]\n      integer: true\n"
        for i in range(MAX_FRONTIER_CLASSES + 1)
    )
    text = UNICYCLE.split("  classes:\n")[0] + "  classes:\n" + classes
    with pytest.raises(ScenarioError, match="at most"):
        load_scenario(write_scenario(text))


def test_cli_bad_frontier_exits_2_in_one_line(write_scenario, tmp_path):
    path = write_scenario(UNICYCLE.replace("range: [0, 3]", "range: [3, 0]"))
    proc = run_cli("run", str(path), "--out", str(tmp_path / "x"))
    assert proc.returncode == 2
    assert proc.stderr.count("\n") == 1 and "frontier" in proc.stderr
    assert "Traceback" not in proc.stderr


def test_work_limit_counts_every_probe_a_search_may_run(write_scenario):
    from haic_mj.runner.batches import check_budget, estimate
    from haic_mj.scenario.limits import MAX_RUN_PERIODS

    sc = load_scenario(write_scenario(UNICYCLE))
    work, _ = estimate(sc)
    # variants x classes x max_probes x seeds x (periods of a run + of the time-limit
    # check's 1.5 times longer rerun)
    assert work == 2 * 2 * 3 * 2 * (600 + 900)
    topped = load_scenario(write_scenario(UNICYCLE.replace("max_seeds: 2", "max_seeds: 16")))
    assert estimate(topped)[0] == 2 * 2 * 3 * 16 * (600 + 900)  # every probe topped up
    big = (
        UNICYCLE.replace("seeds_per_probe: 2", "seeds_per_probe: 1000")
        .replace("max_seeds: 2", "max_seeds: 1000")
        .replace("max_probes: 3", "max_probes: 64")
        .replace("timeout: 60", "timeout: 10000")
    )
    sc = load_scenario(write_scenario(big))
    assert estimate(sc)[0] > MAX_RUN_PERIODS
    with pytest.raises(ScenarioError, match="control periods"):
        check_budget(sc)


# ------------------------------------------------------- the smallest search, by the CLI

#: One controller, one class, one seed per probe and no top-ups, 15 s runs: a few rounds
#: in seconds (the time-limit check's 22.5 s runs of the bracket ends the last).
SMALLEST = """
description: the smallest frontier search
plant: {type: unicycle}
controllers:
  - type: polar
starts: {type: poses, poses: [[0.5, 0.5, 0.5]]}
goals: [[0, 0, 0]]
stop: {rule: duration, timeout: 15, x_tol: 0.05, theta_tol: 0.2, v_tol: 0.05,
       omega_tol: 0.2, hold: 0.5}
record: {enabled: false}
frontier:
  seeds_per_probe: 1
  max_seeds: 1                # no top-ups: the smallest search
  max_probes: 4
  classes:
    latency:
      disturbance: {type: sensor, latency: $m}
      range: [0, 20]
      integer: true
"""


def test_frontier_writes_its_files_through_records_public_atomic_write(
    write_scenario, tmp_path, monkeypatch
):
    """frontier.csv and the merged runs.csv and summary.json go through record.atomic_write
    (a reader never sees half a file); the spy writes for real."""
    from haic_mj import cli, record

    written: list[str] = []
    real = record.atomic_write

    def spy(path, data):
        written.append("/".join(path.relative_to(tmp_path).parts[1:]))  # out/ or its staging
        real(path, data)

    monkeypatch.setattr(record, "atomic_write", spy)
    path = write_scenario(SMALLEST)
    assert cli.main(["run", str(path), "--out", str(tmp_path / "out"), "--quiet"]) == 0
    top = {w for w in written if "/" not in w}
    assert {"frontier.csv", "runs.csv", "summary.json", "timing.csv", "events.csv"} <= top
    assert record.csv_text(["a", "b"], [{"a": 1.5, "b": None}]) == "a,b\n1.5,\n"


def test_no_module_imports_a_private_name_of_record():
    """record's helpers that other modules use are public (atomic_write, csv_text); a
    private name is record's own, free to change."""
    import ast
    from pathlib import Path

    from haic_mj import record

    assert not hasattr(record, "_atomic_write") and not hasattr(record, "_csv_text")
    root = Path(record.__file__).parent.parent
    for py in [*(root / "haic_mj").rglob("*.py"), *(root / "tests").rglob("*.py")]:
        for node in ast.walk(ast.parse(py.read_text())):
            if isinstance(node, ast.ImportFrom) and node.module == "haic_mj.record":
                private = [a.name for a in node.names if a.name.startswith("_")]
                assert not private, f"{py}: imports {private} from haic_mj.record"
            if (isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name)
                    and node.value.id == "record" and node.attr.startswith("_")
                    and not node.attr.startswith("__")):  # fmt: skip
                raise AssertionError(f"{py}:{node.lineno}: record.{node.attr}")


def test_frontier_progress_is_one_bar_per_round_with_its_true_total(
    write_scenario, tmp_path, monkeypatch
):
    """Each round's bar is labelled ``round k`` and its total is the attempts the round
    runs (runs.csv's rows of that round), counted to the end; none before round 0."""
    import os
    import sys
    from collections import Counter

    from haic_mj import api
    from haic_mj.api import run_into
    from haic_mj.record import ResultsWriter, read_runs

    class Seen(api.Progress):
        """The real bar, noting each round's label, total and the attempts counted."""

        def __init__(self, scenario):
            self.rounds: list[list] = []
            super().__init__(scenario)

        def start_round(self, index, total):
            super().start_round(index, total)
            self.rounds.append([self._bar.desc, self._bar.total, 0])

        def __call__(self, n):
            super().__call__(n)
            self.rounds[-1][2] += n

    master, slave = os.openpty()  # stderr a terminal: tqdm draws (disable=None)
    with os.fdopen(slave, "w") as tty:
        monkeypatch.setattr(sys, "stderr", tty)
        sc = load_scenario(write_scenario(SMALLEST))
        bar = Seen(sc)
        assert bar._bar is None, "a bar before the first round is planned"
        run_into(ResultsWriter.create(tmp_path / "out", sc), progress=bar)
        bar.close()
        plain = api.Progress(load_scenario(write_scenario(SMALLEST.split("frontier:")[0])))
        assert plain._bar.total == 1 and plain._bar.desc == ""  # one run, one goal: one bar
        plain.close()
    monkeypatch.undo()
    os.close(master)
    per_round = Counter(r["round"] for r in read_runs(tmp_path / "out"))
    assert len(per_round) >= 3, per_round
    assert bar.rounds == [[f"round {k}", n, n] for k, n in sorted(per_round.items())]


def test_quiet_frontier_prints_nothing_on_a_terminal(write_scenario, tmp_path):
    """--quiet: no bar and no table, even where stderr and stdout are a terminal."""
    import fcntl
    import os
    import struct
    import subprocess
    import sys
    import termios

    from tests.conftest import REPO

    master, slave = os.openpty()  # 120 columns: a bar there would be drawn, and seen
    fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", 40, 120, 0, 0))
    proc = subprocess.run([sys.executable, "-m", "haic_mj", "run", str(write_scenario(SMALLEST)),
                           "--out", str(tmp_path / "out"), "--quiet"],
                          stdout=slave, stderr=slave, cwd=REPO, timeout=120)  # fmt: skip
    os.close(slave)
    os.set_blocking(master, False)
    try:
        shown = os.read(master, 65536)
    except OSError:  # nothing written: EAGAIN, or EIO once the terminal's other end is shut
        shown = b""
    os.close(master)
    assert proc.returncode == 0 and shown == b"", shown


@pytest.mark.parametrize("mode", ["save", "spawn", "connect"])
def test_rerun_is_refused_for_a_frontier_before_anything_runs(write_scenario, tmp_path, mode):
    """A search's runs are its rounds' (each its own results directory): --rerun, which
    would record the search scenario's own variants (none of which ran), is one line, exit
    2, nothing written, no viewer started; the line names what records a round."""
    out = tmp_path / "out"
    proc = run_cli("run", str(write_scenario(SMALLEST)), "--out", str(out), "--rerun", mode)
    lines = proc.stderr.strip().splitlines()
    assert proc.returncode == 2 and len(lines) == 1 and proc.stdout == "", proc.stderr
    assert lines[0].startswith(f"haic-mj: error: --rerun {mode}: a frontier search"), lines[0]
    assert f"haic-mj run {out}/rounds/NNN/scenario.yaml --rerun {mode}" in lines[0]
    assert not out.exists()


@pytest.mark.slow  # 15 s (a whole search to resume): CI reached 845 s of 900 (session 9)
def test_rerun_is_refused_when_resuming_a_frontier(write_scenario, tmp_path):
    from tests.test_results_ownership import snapshot

    out = tmp_path / "out"
    assert (
        run_cli("run", str(write_scenario(SMALLEST)), "--out", str(out), "--quiet").returncode == 0
    )
    before = snapshot(tmp_path)
    proc = run_cli("run", "--resume", str(out), "--rerun", "save")
    assert proc.returncode == 2 and "--rerun save: a frontier search" in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1 and snapshot(tmp_path) == before


def test_a_scan_probes_the_grid_first_and_its_flag_reaches_frontier_csv(write_scenario, tmp_path):
    """With ``frontier.scan: 6`` the first round probes six magnitudes spread over the range
    (the ends included), and frontier.csv and the table carry each bracket's
    ``non_monotone`` flag (synthetic non-monotone responses: tests/test_frontier_search.py)."""
    from haic_mj.frontier.tables import read_frontier_csv
    from haic_mj.record import read_runs
    from haic_mj.report.tables import frontier_markdown

    text = SMALLEST.replace("max_probes: 4", "max_probes: 6\n  scan: 6")
    out = tmp_path / "scan"
    proc = run_cli("run", str(write_scenario(text)), "--out", str(out), "--quiet")
    assert proc.returncode == 0, proc.stderr
    first = sorted({r["magnitude"] for r in read_runs(out) if r["round"] == 0})
    assert len(first) == 6 and first[0] == 0 and first[-1] == 20
    table = read_frontier_csv(out / "frontier.csv")
    assert table and all(isinstance(r["non_monotone"], bool) for r in table)
    assert "(non-monotone): a scan point beyond the first failure" in frontier_markdown(table)


def test_a_scan_longer_than_the_probe_budget_is_refused(write_scenario):
    text = SMALLEST.replace("max_probes: 4", "max_probes: 4\n  scan: 6")
    with pytest.raises(ScenarioError, match=r"scan \(6\) must not exceed max_probes \(4\)"):
        load_scenario(write_scenario(text))
