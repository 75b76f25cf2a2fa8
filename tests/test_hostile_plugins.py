"""Outside code that breaks the contract during a run costs only its own batch's runs.

Each broken component below is a small class named by dotted path, run beside a healthy
variant (``polar`` on the unicycle, or the nominal suite cell on the same plant). For
each: how the run ends (the API's :class:`~haic_mj.runner.executors.RunFailed`, or the
command line's exit code and its one line, without a traceback), the one line naming the
component and what it broke, the broken batch's status ``error: ...`` (or ``diverged:
...``), and the healthy variant's rows complete and byte-identical to a run without the
broken one. The tracebacks go to errors.log (``--debug`` prints them); ``--resume`` after
the fix finishes the run. docs/reliability.md says it in prose.

Containment is what is tested here, so the runs go through
:func:`haic_mj.api.run_into` (what ``haic_mj.run`` does once its checks passed): the
quick check of a plugin on first use would refuse some of these components before the
run. The command-line cases use a component that breaks late in the run, after any
quick check. Short runs (dt 0.1, 2 s, 2 runs) on the unicycle keep this file fast.
"""

from __future__ import annotations

import csv
import io
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

import haic_mj
from haic_mj.api import run_into
from haic_mj.controllers.base import Controller
from haic_mj.disturbances.base import DisturbanceParams, WorldDisturbance
from haic_mj.params import ControllerParams
from haic_mj.plants.unicycle import Unicycle
from haic_mj.record import ResultsWriter
from haic_mj.runner.dask_executor import open_executor
from haic_mj.runner.executors import Executor, RunFailed
from haic_mj.runner.loop import FAULT_CHARS
from haic_mj.signals import SignalSpec
from tests.conftest import REPO

HERE = "tests.test_hostile_plugins"
#: Set (to anything) to make the components that break "fixed", for --resume.
FIXED = "HAIC_MJ_TEST_FIXED"

# ------------------------------------------------------------------ the components


class _Params(ControllerParams):
    pass


class Plugin(Controller):
    """A well-behaved plugin: drives x and θ of the goal frame to zero."""

    Params = _Params
    batched = True
    signal_specs = (SignalSpec("speed", unit="m/s"),)

    def __init__(self, params):
        self.B = 0
        self.steps = 0

    def reset(self, obs):
        self.B = len(obs.pose)

    def step(self, obs):
        self.steps += 1
        return np.column_stack([-0.5 * obs.pose[:, 0], -0.5 * obs.pose[:, 2]])

    def signals(self):
        return {"speed": np.zeros(self.B)}


class WideInput(Plugin):
    def step(self, obs):
        return np.zeros((self.B, 3))


class Raises(Plugin):
    """Raises from its 12th period on (unless fixed)."""

    def step(self, obs):
        u = super().step(obs)
        if self.steps >= 12 and not os.environ.get(FIXED):
            raise RuntimeError("the plugin broke")
        return u


class LacksSignal(Plugin):
    def signals(self):
        return {}


class ExtraSignal(Plugin):
    def signals(self):
        return {"speed": np.zeros(self.B), "secret": np.ones(self.B)}


class CountsJ(Plugin):
    """A counter signal named like runs.csv's core column J."""

    signal_specs = (SignalSpec("J", kind="counter"),)

    def signals(self):
        return {"J": np.zeros(self.B)}


class Mixes(Plugin):
    """Every run gets the batch's mean input: runs are not independent."""

    def step(self, obs):
        u = super().step(obs)
        return np.broadcast_to(u.mean(axis=0), u.shape).copy()


class Transposed(Plugin):
    """``np.stack`` where ``np.column_stack`` was meant: (2, B), which is (B, 2) for B = 2,
    so run 1 drives at run 0's turn rate, which grows with the distance."""

    def step(self, obs):
        rho, th = np.hypot(obs.pose[:, 0], obs.pose[:, 1]), obs.pose[:, 2]
        return np.stack([-2.0 * rho * np.cos(th), -2.0 * th * (1.0 + rho)])


class HugeInput(Plugin):
    """A finite input too large to square: the cost c[k] is not finite."""

    def step(self, obs):
        return np.full((self.B, 2), 1e200)


class NaNMidRun(Plugin):
    """Run 1's input turns NaN at the 5th period."""

    def step(self, obs):
        u = super().step(obs)
        if self.steps == 5:
            u[1] = np.nan
        return u


class RaisesAt5(Plugin):
    """Raises in its 5th period, while the runs drive to their second goal."""

    def step(self, obs):
        u = super().step(obs)
        if self.steps == 5 and not os.environ.get(FIXED):
            raise ValueError("period 5")
        return u


class FixedIntoMixing(RaisesAt5):
    """Raises in its 5th period; its "fix" gives every run the batch's mean input."""

    def step(self, obs):
        u = super().step(obs)
        return np.broadcast_to(u.mean(axis=0), u.shape).copy() if os.environ.get(FIXED) else u


class BrokenInit(Plugin):
    def __init__(self, params):
        raise KeyError("gain")


class Exits(Plugin):
    def step(self, obs):
        sys.exit(3)


class Noisy(Plugin):
    """An error message with a terminal escape, a newline and 10 000 more characters."""

    def step(self, obs):
        raise RuntimeError("red \x1b[31m\nnext line \u202e" + "x" * 10_000)


class NoPush(Unicycle):
    """Declares the push capability without a push method."""

    capabilities = frozenset({"push"})


class LosesItsPose(Unicycle):
    """Run 0's pose turns NaN after the 3rd period."""

    @property
    def pose(self):
        pose = super().pose.copy()
        if self.steps_done >= 3:
            pose[0] = np.nan
        return pose

    def apply(self, u, T, active=None):
        self.steps_done += 1
        super().apply(u, T, active)

    def reset(self, pose0):
        self.steps_done = 0
        super().reset(pose0)


class ApplyRaises(Unicycle):
    def apply(self, u, T, active=None):
        if self.steps_done == 3:
            raise FloatingPointError("wheel model")
        self.steps_done += 1
        super().apply(u, T, active)

    def reset(self, pose0):
        self.steps_done = 0
        super().reset(pose0)


class _BoomParams(DisturbanceParams):
    pass


class Boom(WorldDisturbance):
    """A world disturbance whose fire() raises."""

    Params = _BoomParams

    def fire(self, ctx, idx):
        raise OSError("the disturbance broke")


class GlobalRandom(Plugin):
    """Draws from numpy's global generator: its runs depend on what ran before."""

    def step(self, obs):
        return super().step(obs) + 0.01 * np.random.standard_normal((self.B, 2))  # noqa: NPY002


class _SensorParams(DisturbanceParams):
    pass


class SensorStaged(WorldDisturbance):
    """Says it acts on the sensor, which only the sensor model's faults can."""

    Params = _SensorParams
    stage = "sensor"

    def fire(self, ctx, idx):
        pass


# ------------------------------------------------------------------ scenarios and runs

STARTS = {"type": "poses", "poses": [[1, 0.5, 0], [-0.5, 1, 1]]}


def scenario(*controllers: str, **keys) -> dict:
    """polar, then each of ``controllers`` (a class of this file, labelled ``broken``)."""
    entries = [{"type": "polar"}] + [
        {"type": f"{HERE}:{c}", "label": "broken"} for c in controllers
    ]
    return {"description": "hostile plugins", "plant": {"type": "unicycle"}, "dt": 0.1,
            "controllers": entries, "starts": STARTS, "stop": {"timeout": 2}, **keys}  # fmt: skip


def run(mapping: dict, out: Path, executor: Executor | None = None) -> RunFailed | None:
    """Run ``mapping`` into ``out`` (in this process, or on ``executor``) as
    ``haic_mj.run`` does once its checks passed; the RunFailed it raised, or None."""
    try:
        run_into(ResultsWriter.create(out, haic_mj.load(mapping)), executor)
    except RunFailed as err:
        return err
    return None


def table(out: Path) -> tuple[list[str], list[list[str]]]:
    """runs.csv's header and its rows as text cells."""
    header, *rows = list(csv.reader(io.StringIO((out / "runs.csv").read_text())))
    return header, rows


def rows_of(out: Path, variant: str, columns: list[str] | None = None) -> list[list[str]]:
    """The cells of ``variant``'s rows, in ``columns`` (default: the file's header)."""
    header, rows = table(out)
    pick = [header.index(c) for c in (columns or header)]
    return [[r[i] for i in pick] for r in rows if r[0] == variant]


def statuses(out: Path, variant: str = "broken") -> list[str]:
    header, rows = table(out)
    return [r[header.index("status")] for r in rows if r[0] == variant]


@pytest.fixture(scope="module")
def healthy(tmp_path_factory) -> Path:
    """polar alone: what its rows must be beside any broken variant."""
    out = tmp_path_factory.mktemp("healthy") / "r"
    assert run(scenario(), out) is None
    return out


def assert_healthy_kept(out: Path, healthy: Path, variant: str = "polar") -> None:
    """``variant``'s rows are complete and, cell for cell, those of the healthy run."""
    columns = table(healthy)[0]
    want = rows_of(healthy, variant)
    assert want and rows_of(out, variant, columns) == want


def assert_contained(err: RunFailed | None, out: Path, healthy: Path, says: str) -> str:
    """The run failed in the broken batch alone, with one line that ``says`` it."""
    assert isinstance(err, RunFailed), err
    line = str(err)
    assert "\n" not in line and says in line, line
    assert all(s == statuses(out)[0] and s.startswith("error: ") and says in s
               for s in statuses(out)), statuses(out)  # fmt: skip
    assert statuses(out)
    assert_healthy_kept(out, healthy)
    summary = haic_mj.read(out).summary
    assert summary["complete"] is False and summary["runs_done"] == 2  # polar's two runs
    assert says in (out / "errors.log").read_text()
    return line


def cli(*args: str, fixed: bool = False) -> subprocess.CompletedProcess:
    env = dict(os.environ, PYTHONPATH=str(REPO))
    if fixed:
        env[FIXED] = "1"
    return subprocess.run([sys.executable, "-m", "haic_mj", *args], capture_output=True,
                          text=True, cwd=REPO, env=env, timeout=600)  # fmt: skip


def write(tmp_path: Path, mapping: dict) -> Path:
    path = tmp_path / "s.yaml"
    path.write_text(yaml.safe_dump(mapping))
    return path


# ------------------------------------------------------------------ contained faults


def test_a_wrong_input_shape_ends_its_batch_alone(tmp_path, healthy):
    err = run(scenario("WideInput"), tmp_path / "r")
    says = f"controller '{HERE}:WideInput': step() returned shape (2, 3), expected (2, 2)"
    assert_contained(err, tmp_path / "r", healthy, says)


def test_a_raising_step_is_one_line_and_exit_1_with_the_others_written(tmp_path, healthy):
    """Through the command line, on the local pool: no traceback, one line, exit 1."""
    out = tmp_path / "r"
    proc = cli("run", str(write(tmp_path, scenario("Raises"))), "--out", str(out), "--quiet",
               "--workers", "2")  # fmt: skip
    assert proc.returncode == 1 and "Traceback" not in proc.stderr, proc.stderr
    (line,) = proc.stderr.strip().splitlines()
    says = f"controller '{HERE}:Raises': step() raised RuntimeError: the plugin broke"
    assert says in line and f"--resume {out}" in line, line
    assert statuses(out) == [f"error: {says}"] * 2
    assert_healthy_kept(out, healthy)
    assert "Traceback" in (out / "errors.log").read_text()


def test_debug_prints_the_traceback_and_resume_after_the_fix_finishes(tmp_path, healthy):
    out = tmp_path / "r"
    proc = cli("run", str(write(tmp_path, scenario("Raises"))), "--out", str(out), "--quiet",
               "--workers", "1", "--debug")  # fmt: skip
    assert proc.returncode == 1 and "Traceback" in proc.stderr and "in step" in proc.stderr
    assert proc.stderr.strip().splitlines()[-1].startswith("haic-mj: error: ")
    proc = cli("run", "--resume", str(out), "--quiet", "--workers", "1", fixed=True)
    assert proc.returncode == 0, proc.stderr
    assert haic_mj.read(out).complete and statuses(out) == ["ok", "ok"]
    assert not (out / "errors.log").exists()
    assert_healthy_kept(out, healthy)


def test_a_missing_declared_signal_ends_its_batch_alone(tmp_path, healthy):
    err = run(scenario("LacksSignal"), tmp_path / "r")
    says = f"controller '{HERE}:LacksSignal': signals() lacks the declared signal 'speed'"
    assert_contained(err, tmp_path / "r", healthy, says)


def test_an_undeclared_signal_is_refused_not_recorded(tmp_path, healthy):
    err = run(scenario("ExtraSignal"), tmp_path / "r")
    assert_contained(err, tmp_path / "r", healthy, "returned the undeclared signal 'secret'")


def test_a_counter_named_like_a_core_column_is_refused_before_the_run(tmp_path):
    out = tmp_path / "r"
    proc = cli("run", str(write(tmp_path, scenario("CountsJ"))), "--out", str(out), "--quiet")
    assert proc.returncode == 2 and "Traceback" not in proc.stderr, proc.stderr
    (line,) = proc.stderr.strip().splitlines()
    assert f"'{HERE}:CountsJ'" in line and "'J'" in line and "core column" in line, line
    assert not out.exists()


def test_a_plant_declaring_push_without_the_method(tmp_path):
    """(A contract check may refuse it before the run.) Contained, the line names the
    plant and the method it lacks, and the nominal cell on the same plant is kept."""
    plant = {"type": f"{HERE}:NoPush"}
    suite = {
        "nominal": {"none": []},
        "push": {"on": [{"type": "push", "at": 0.3, "impulse": [0, 0.5], "duration": 0.2}]},
    }
    base = run(scenario(plant=plant, suite={"nominal": suite["nominal"]}), tmp_path / "base")
    assert base is None
    err = run(scenario(plant=plant, suite=suite), tmp_path / "r")
    assert isinstance(err, RunFailed)
    line = str(err)
    assert f"plant '{HERE}:NoPush': has no attribute 'push'" in line, line
    nominal = [v for v in haic_mj.read(tmp_path / "base").variants]
    assert nominal
    for v in nominal:
        assert rows_of(tmp_path / "r", v) == rows_of(tmp_path / "base", v)


def test_a_raising_disturbance_ends_its_cell_alone(tmp_path):
    suite = {"nominal": {"none": []}, "boom": {"on": [{"type": f"{HERE}:Boom", "at": 0.3}]}}
    assert run(scenario(suite={"nominal": suite["nominal"]}), tmp_path / "base") is None
    err = run(scenario(suite=suite), tmp_path / "r")
    assert isinstance(err, RunFailed)
    says = f"disturbance '{HERE}:Boom': fire() raised OSError: the disturbance broke"
    assert says in str(err), str(err)
    (healthy_variant,) = haic_mj.read(tmp_path / "base").variants
    broken = [v for v in haic_mj.read(tmp_path / "r").variants if v != healthy_variant]
    assert statuses(tmp_path / "r", broken[0]) == [f"error: {says}"] * 2
    columns = table(tmp_path / "base")[0]
    assert rows_of(tmp_path / "r", healthy_variant, columns) == rows_of(
        tmp_path / "base", healthy_variant
    )


def test_a_plant_whose_apply_raises_mid_run(tmp_path):
    mapping = scenario(plant={"type": f"{HERE}:ApplyRaises"})
    err = run(mapping, tmp_path / "r")
    assert isinstance(err, RunFailed)
    says = f"plant '{HERE}:ApplyRaises': apply() raised FloatingPointError: wheel model"
    assert says in str(err)
    # the plant is the scenario's: the only variant's batch fails, at its 4th period
    assert statuses(tmp_path / "r", "polar") == [f"error: {says}"] * 2
    header, rows = table(tmp_path / "r")
    assert [r[header.index("steps")] for r in rows] == ["4", "4"]
    assert haic_mj.read(tmp_path / "r").summary["runs_done"] == 0


def test_a_controller_that_mixes_runs_leaves_the_others_alone(tmp_path, healthy):
    """Mixing runs is caught by the quick check on first use, before a run; here only
    what containment promises: the healthy variant is untouched."""
    out = tmp_path / "r"
    assert run(scenario("Mixes"), out) is None
    assert_healthy_kept(out, healthy)
    assert len(statuses(out)) == 2


def test_a_transposed_input_with_two_runs_diverges(tmp_path, healthy):
    """(2, B) passes the shape check for B = 2, and the runs feed each other: a robot
    leaves its bound (2.1 km here) and its run ends 'diverged', not 'ok' far away."""
    out = tmp_path / "r"
    assert run(scenario("Transposed", stop={"timeout": 60}), out) is None
    res = haic_mj.read(out)
    assert res.complete
    broken = [r for r in res.runs if r["variant"] == "broken"]
    assert any(r["status"].startswith("diverged: position beyond") for r in broken), broken
    assert all(r["status"] == "ok" or r["status"].startswith("diverged: ") for r in broken)
    assert all(np.isfinite(r["J"]) and not r["reached"] for r in broken
               if r["status"] != "ok")  # fmt: skip
    polar = [r for r in res.runs if r["variant"] == "polar"]
    assert len(polar) == 2 and all(r["status"] == "ok" for r in polar)


def test_a_non_finite_cost_or_pose_is_diverged_not_ok(tmp_path):
    out = tmp_path / "cost"
    assert run(scenario("HugeInput"), out) is None
    assert statuses(out) == ["diverged: non-finite cost"] * 2
    out = tmp_path / "pose"
    assert run(scenario(plant={"type": f"{HERE}:LosesItsPose"}), out) is None
    header, rows = table(out)
    cells = [(r[header.index("status")], r[header.index("steps")]) for r in rows]
    assert cells == [("diverged: non-finite pose", "4"), ("ok", "20")], cells  # seen in the 4th


def test_a_non_finite_input_mid_run_ends_that_run_alone(tmp_path, healthy):
    out = tmp_path / "r"
    err = run(scenario("NaNMidRun"), out)
    assert isinstance(err, RunFailed) and "step() returned a non-finite input (run 1)" in str(err)
    header, rows = table(out)
    broken = {r[header.index("run")]: r for r in rows if r[0] == "broken"}
    assert broken["0"][header.index("status")] == "ok"
    assert broken["0"][header.index("steps")] == "20"
    assert broken["1"][header.index("status")] == (
        f"error: controller '{HERE}:NaNMidRun': step() returned a non-finite input"
    )
    assert broken["1"][header.index("steps")] == "5"
    assert_healthy_kept(out, healthy)


def test_a_fault_in_the_5th_period_keeps_the_attempts_before_and_resume_reruns(
    tmp_path, monkeypatch
):
    """Two goals of 3 periods: the first attempts end ok, the second ones break at the
    5th period. Their rows stay in runs.csv, but the batch is not done: --resume after
    the fix runs it again, to the bytes of a run that never broke."""
    goals = {"goals": [[0, 0, 0], [0.5, 0, 0]], "stop": {"timeout": 0.3, "hold": 0.1}}
    out = tmp_path / "r"
    err = run(scenario("RaisesAt5", **goals), out)
    assert isinstance(err, RunFailed) and "step() raised ValueError: period 5" in str(err)
    header, rows = table(out)
    broken = [(r[header.index("goal")], r[header.index("steps")], r[header.index("status")])
              for r in rows if r[0] == "broken"]  # fmt: skip
    assert [b[:2] for b in broken] == [("1", "3"), ("2", "1"), ("1", "3"), ("2", "1")], broken
    assert [b[2] for b in broken][::2] == ["ok", "ok"]
    assert all(b[2].startswith("error: ") for b in broken[1::2])
    monkeypatch.setenv(FIXED, "1")
    res = haic_mj.run(None, out=out, workers=1, resume=True)
    assert res.complete and not (out / "errors.log").exists()
    assert run(scenario("RaisesAt5", **goals), tmp_path / "fresh") is None
    assert (out / "runs.csv").read_bytes() == (tmp_path / "fresh" / "runs.csv").read_bytes()


def test_a_controller_that_cannot_be_built_gives_an_error_row_per_run(tmp_path, healthy):
    err = run(scenario("BrokenInit"), tmp_path / "r")
    says = f"controller '{HERE}:BrokenInit': __init__() raised KeyError: 'gain'"
    assert_contained(err, tmp_path / "r", healthy, says)
    header, rows = table(tmp_path / "r")
    assert [r[header.index("steps")] for r in rows if r[0] == "broken"] == ["0", "0"]


def test_sys_exit_in_a_component_is_contained(tmp_path, healthy):
    err = run(scenario("Exits"), tmp_path / "r")
    says = f"controller '{HERE}:Exits': step() raised SystemExit: 3"
    assert_contained(err, tmp_path / "r", healthy, says)


def test_a_fault_line_is_one_bounded_printable_line(tmp_path, healthy):
    err = run(scenario("Noisy"), tmp_path / "r")
    line = assert_contained(err, tmp_path / "r", healthy, "step() raised RuntimeError: red ?[31m")
    (status,) = set(statuses(tmp_path / "r"))
    assert len(status) <= len("error: ") + FAULT_CHARS and status.endswith("...")
    assert all(ch.isprintable() for ch in status + line), repr(status)


def test_the_dask_executor_contains_a_fault_too(tmp_path, healthy):
    pytest.importorskip("distributed")
    with open_executor("dask", 2) as ex:
        err = run(scenario("Raises"), tmp_path / "r", ex)
    says = f"controller '{HERE}:Raises': step() raised RuntimeError: the plugin broke"
    assert_contained(err, tmp_path / "r", healthy, says)


# ------------------------------------------------------------------ refused before the run

#: Breaks a short run on four runs catches before anything is written (haic_mj.testing's
#: first-use check): the whole command refuses, exit 2, one line naming the component.
REFUSED = {
    "mixes runs": (scenario("Mixes"), "no mixing"),
    "global random state": (scenario("GlobalRandom"), "global"),
    "a disturbance staged 'sensor'": (
        {**scenario(), "disturbances": [{"type": f"{HERE}:SensorStaged"}]},
        f"{HERE}:SensorStaged",
    ),
}


@pytest.mark.parametrize("case", list(REFUSED))
def test_what_a_short_check_catches_is_refused_before_the_run(case, tmp_path):
    mapping, says = REFUSED[case]
    out = tmp_path / "r"
    proc = cli("run", str(write(tmp_path, mapping)), "--out", str(out), "--quiet")
    assert proc.returncode == 2 and "Traceback" not in proc.stderr, proc.stderr
    (line,) = proc.stderr.strip().splitlines()
    assert says in line and HERE in line, line
    assert not out.exists()


def test_resume_checks_a_plugin_again_before_it_runs(tmp_path):
    """A resumed run puts a plugin through the first-use check again: a fix that broke its
    contract is refused in one line before anything runs, the directory as it was."""
    goals = {"goals": [[0, 0, 0], [0.5, 0, 0]], "stop": {"timeout": 0.3, "hold": 0.1}}
    out = tmp_path / "r"
    assert isinstance(run(scenario("FixedIntoMixing", **goals), out), RunFailed)
    before = {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()}
    proc = cli("run", "--resume", str(out), "--quiet", fixed=True)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr, proc.stderr
    (line,) = proc.stderr.strip().splitlines()
    assert "no mixing" in line and f"{HERE}:FixedIntoMixing" in line, line
    assert {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()} == before
