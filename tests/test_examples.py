"""The example plugin package (examples/haic_mj_examples), installed as a user installs it.

The package is installed into a fresh virtual environment that sees this environment's
packages (tests/child_venv.py: haic-mj and its dependencies come from here, whether this
is a venv, a conda environment or a system Python), with
``pip install --no-deps --no-build-isolation``, and its scenario is run through that
environment's interpreter and the ``haic-mj`` command line. Nothing under ``haic_mj/``
names the plugins: the registry finds them through their entry points.

Checked on the results: the controller's counters are runs.csv columns, its signals are in
record.npz as ``ctrl.<name>`` and in the Rerun recording (read back with Rerun's own
reader), and the wind's firing is in events.csv. Also checked: the two plugins' science
(the Lyapunov function of the Aicardi law decreases; the wind pushes the robot), and that
a component that cannot be used — a dotted path that does not import, a class that does
not meet the contract, a disturbance on a plant without the capability it needs — is an
exit code 2 with one line naming the file, the line and the key.
"""

from __future__ import annotations

import csv
import os
import re
import shutil
import subprocess
import sys
from collections import defaultdict
from pathlib import Path

import numpy as np
import pytest

from tests import child_venv
from tests.conftest import REPO

EXAMPLES = REPO / "examples" / "haic_mj_examples"
SCENARIO = EXAMPLES / "scenarios" / "aicardi_wind.yaml"
#: The signals Aicardi declares, in its order, and the counters among them.
SIGNALS = ("e", "theta", "alpha", "V", "sat_periods", "reversals")
COUNTERS = ("sat_periods", "reversals")


def env(*paths: Path) -> dict[str, str]:
    """This environment, with this checkout's haic_mj (and ``paths``) first on the path."""
    out = os.environ.copy()
    parts = [str(REPO), *map(str, paths), out.get("PYTHONPATH", "")]
    out["PYTHONPATH"] = os.pathsep.join(p for p in parts if p)
    return out


def run(python: Path | str, *args: str, cwd: Path, extra: tuple[Path, ...] = ()):
    return subprocess.run(
        [str(python), *args], capture_output=True, text=True, cwd=cwd, env=env(*extra),
        timeout=600,
    )  # fmt: skip


def one_line_error(proc: subprocess.CompletedProcess) -> str:
    assert proc.returncode == 2, proc.stdout + proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    return lines[0]


# ----------------------------------------------------------------------------- installing


@pytest.fixture
def examples_on_path(monkeypatch):
    monkeypatch.syspath_prepend(str(EXAMPLES))


def _builds_wheels(python: Path, cwd: Path) -> bool:
    """Whether ``python`` has a setuptools that builds wheels (>= 70.1, or the wheel package)."""
    code = (
        "try:\n    import setuptools.command.bdist_wheel\n"
        "except ImportError:\n    import wheel.bdist_wheel\n"
    )
    return run(python, "-c", code, cwd=cwd).returncode == 0


@pytest.fixture(scope="module")
def venv(tmp_path_factory) -> Path:
    """The interpreter of a new venv with haic-mj-examples installed (not editable)."""
    root = tmp_path_factory.mktemp("plugin")
    # Built from a copy: setuptools writes build/ and *.egg-info beside the sources.
    src = root / "haic_mj_examples"
    shutil.copytree(EXAMPLES, src, ignore=shutil.ignore_patterns("build", "*.egg-info", "__py*"))
    python = child_venv.make(root / "venv")
    pip = ("-m", "pip", "install", "--quiet", "--disable-pip-version-check")
    if not _builds_wheels(python, root):
        # Python 3.11's own setuptools (65) cannot build a wheel without the wheel package;
        # only without build isolation does that matter, so give the venv a newer one.
        got = run(python, *pip, "setuptools>=70.1", cwd=root)
        if got.returncode != 0:
            pytest.skip(f"no setuptools that builds wheels, none installable: {got.stderr[-200:]}")
    got = run(python, *pip, "--no-deps", "--no-build-isolation", "--no-index", str(src), cwd=root)
    assert got.returncode == 0, got.stderr
    return python


@pytest.fixture(scope="module")
def wind_run(venv, tmp_path_factory) -> Path:
    """The results directory of the example scenario, run with ``--rerun save``."""
    out = tmp_path_factory.mktemp("aicardi_wind") / "out"
    proc = run(venv, "-m", "haic_mj.cli", "run", str(SCENARIO), "--out", str(out),
               "--rerun", "save", "--quiet", cwd=out.parent)  # fmt: skip
    assert proc.returncode == 0, proc.stdout + proc.stderr
    return out


def test_the_plugins_come_from_their_entry_points(venv, tmp_path):
    code = (
        "from haic_mj import registry\n"
        "import haic_mj_examples\n"
        "print(registry.source('controllers', 'aicardi'))\n"
        "print(registry.source('disturbances', 'wind'))\n"
        "print(registry.get('controllers', 'aicardi').__module__)\n"
        "print(haic_mj_examples.__file__)\n"
    )
    proc = run(venv, "-c", code, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    ctrl, dist, module, where = proc.stdout.splitlines()
    assert ctrl == dist == "entry point (haic-mj-examples)"
    assert module == "haic_mj_examples.aicardi"
    # The installed copy, not the sources in this checkout.
    assert "site-packages" in where and not Path(where).is_relative_to(REPO)


@pytest.mark.parametrize(
    "path", sorted((EXAMPLES / "scenarios").glob("*.yaml")), ids=lambda p: p.stem
)
def test_every_example_scenario_validates(venv, tmp_path, path):
    code = f"from haic_mj.scenario import load_scenario; load_scenario({str(path)!r})"
    proc = run(venv, "-c", code, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr


# ----------------------------------------------------------------------------- results


def read_csv(path: Path) -> list[dict[str, str]]:
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def test_counters_are_runs_csv_columns(wind_run):
    rows = read_csv(wind_run / "runs.csv")
    assert len(rows) == 4  # 2 seeds x 2 goals
    for name in COUNTERS:
        assert name in rows[0], f"no runs.csv column for the counter {name!r}"
        assert all(int(r[name]) >= 0 for r in rows)
    # v_max bounds the drive to each goal: every attempt starts saturated.
    assert all(int(r["sat_periods"]) > 0 for r in rows)


def test_counter_columns_are_the_increase_over_each_attempt(wind_run):
    rec = np.load(wind_run / "record.npz")
    (prefix,) = {k.rsplit("/", 1)[0] for k in rec.files if k.endswith("/ctrl.sat_periods")}
    rows = read_csv(wind_run / "runs.csv")
    for j, run_index in enumerate(rec[f"{prefix}/run"]):
        attempt = rec[f"{prefix}/attempt"][j]
        for name in COUNTERS:
            series = rec[f"{prefix}/ctrl.{name}"][j]
            for row in (r for r in rows if int(r["run"]) == run_index):
                g = int(row["goal"]) - 1
                inside = series[attempt == g]
                before = series[attempt == g - 1][-1] if g > 0 else 0
                assert int(row[name]) == int(inside[-1] - before), (name, run_index, g)


def test_signals_are_in_record_npz(wind_run):
    rec = np.load(wind_run / "record.npz")
    for name in SIGNALS:
        keys = [k for k in rec.files if k.endswith(f"/ctrl.{name}")]
        assert len(keys) == 1, f"ctrl.{name} missing from record.npz"
        assert rec[keys[0]].shape[0] == 2 and np.isfinite(rec[keys[0]][:, 0]).all()


def test_wind_event_is_in_events_csv(wind_run):
    events = read_csv(wind_run / "events.csv")
    wind = [e for e in events if "wind" in e["event"]]
    assert sorted(int(e["run"]) for e in wind) == [0, 1]
    assert all(float(e["t"]) == pytest.approx(3.0) for e in wind)


def read_rrd_plots(path: Path) -> dict[int, list[tuple[str, np.ndarray]]]:
    """Per run, every series under its ``plots/`` entities: (name, values in step order).

    A series is one component of a Scalars entity, named by the entity's SeriesLines.
    """
    import rerun as rr

    rows: dict[str, dict] = defaultdict(lambda: {"step": [], "scalars": [], "names": None})
    for chunk in rr.chunk.RrdReader(path).stream():
        entity = chunk.entity_path.lstrip("/")
        if not re.fullmatch(r"runs/[^/]+/\d+/plots/.+", entity):
            continue
        batch = chunk.to_record_batch().to_pydict()
        ent = rows[entity]
        if chunk.is_static:
            names = batch.get("SeriesLines:names")
            if names:
                ent["names"] = names[0]
            continue
        if "Scalars:scalars" in batch:
            ent["step"] += batch["step"]
            ent["scalars"] += batch["Scalars:scalars"]
    out: dict[int, list[tuple[str, np.ndarray]]] = defaultdict(list)
    for entity, ent in rows.items():
        if not ent["step"]:
            continue
        run = int(entity.split("/")[2])
        order = np.argsort(ent["step"], kind="stable")
        values = np.array([ent["scalars"][i] for i in order], dtype=float).reshape(len(order), -1)
        names = ent["names"] or [f"{entity}[{j}]" for j in range(values.shape[1])]
        out[run] += [(str(names[j]), values[:, j]) for j in range(values.shape[1])]
    return out


def test_signals_are_in_the_recording(wind_run, examples_on_path):
    """Every Aicardi signal is drawn, in each run's plots, with record.npz's values."""
    from haic_mj_examples.aicardi import Aicardi

    labels = {s.name: {s.name, *s.series_labels()} for s in Aicardi.signal_specs}
    rec = np.load(wind_run / "record.npz")
    (prefix,) = {k.rsplit("/", 1)[0] for k in rec.files if k.endswith("/ctrl.e")}
    plots = read_rrd_plots(wind_run / "recording.rrd")
    for j, run_index in enumerate(rec[f"{prefix}/run"]):
        n = int(np.sum(~np.isnan(rec[f"{prefix}/t"][j])))
        series = plots[int(run_index)]
        assert series, f"run {run_index} has no plots in the recording"
        for name in SIGNALS:
            want = rec[f"{prefix}/ctrl.{name}"][j, :n]
            # a legend entry is the series name, then its unit: "e (m)"
            drawn = [
                got for label, got in series if label.split(" (")[0].split()[-1] in labels[name]
            ]
            assert drawn, f"no series of run {run_index} is named for ctrl.{name}"
            same = [len(got) == n and np.allclose(got, want, rtol=1e-6, atol=1e-9) for got in drawn]
            assert any(same), f"ctrl.{name} of run {run_index}: values differ from record.npz"


# ----------------------------------------------------------------------------- errors


BAD = """\
description: "a component that cannot be used"
plant: {{type: {plant}}}
dt: 0.1
controllers:
  - type: {controller}
starts: {{type: poses, poses: [[0, 0, 0]]}}
goals: [[0.5, 0, 0]]
disturbances: {disturbances}
stop: {{rule: converged, timeout: 1}}
"""


def write_bad(tmp_path: Path, **fields: str) -> Path:
    values = {"plant": "unicycle", "controller": "polar", "disturbances": "[]", **fields}
    (tmp_path / "not_a_controller.py").write_text(
        "class NoSignals:\n"
        "    Params = dict\n"
        "    batched = True\n"
        "    def reset(self, obs): ...\n"
        "    def step(self, obs): ...\n"
        "    def signals(self): return {}\n"
    )
    path = tmp_path / "bad.yaml"
    path.write_text(BAD.format(**values))
    return path


@pytest.mark.parametrize(
    ("fields", "line", "key", "why"),
    [
        ({"controller": "no_such_package.sub:Thing"}, 5, "controllers[0].type",
         "cannot import module 'no_such_package.sub'"),
        ({"controller": "not_a_controller:NoSignals"}, 5, "controllers[0].type",
         "does not meet the controller contract: it has no 'signal_specs'"),
        ({"disturbances": "[{type: no_such_package:Gust, at: 1}]"}, 8, "disturbances[0]",
         "cannot import module 'no_such_package'"),
    ],
)  # fmt: skip
def test_unusable_component_is_exit_2_and_one_line(tmp_path, fields, line, key, why):
    path = write_bad(tmp_path, **fields)
    proc = run(sys.executable, "-m", "haic_mj.cli", "run", str(path), "--out",
               str(tmp_path / "out"), cwd=tmp_path, extra=(tmp_path,))  # fmt: skip
    message = one_line_error(proc)
    assert f"{path}:{line}:" in message and key in message and why in message, message
    assert not (tmp_path / "out").exists()


def test_wind_on_a_plant_without_push_is_exit_2_and_one_line(venv, tmp_path):
    path = write_bad(tmp_path, disturbances="[{type: wind, at: 1, force: [1, 0]}]")
    proc = run(venv, "-m", "haic_mj.cli", "run", str(path), "--out", str(tmp_path / "out"),
               cwd=tmp_path)  # fmt: skip
    message = one_line_error(proc)
    assert f"{path}:8:" in message and "wind" in message, message
    assert "push" in message and "unicycle" in message, message


# ----------------------------------------------------------------------------- science


def test_aicardi_lyapunov_function_decreases(examples_on_path):
    """(A8): V̇ = −λγe²cos²α − kα² ≤ 0, so V decreases along the closed loop.

    With a period much shorter than the dynamics (1 ms against time constants of 0.5 s
    and more) the zero-order hold is close to the continuous law, and V must fall in
    every period, from starts all round the goal, facing every way; and it reaches the goal.
    """
    from haic_mj_examples.aicardi import Aicardi, AicardiParams

    from haic_mj.controllers.base import Observation
    from haic_mj.plants.unicycle import Unicycle

    rng = np.random.default_rng(3)
    n = 64
    z0 = np.column_stack([rng.uniform(-2, 2, (n, 2)), rng.uniform(-np.pi, np.pi, n)])
    T = 1e-3
    ctrl, plant = Aicardi(AicardiParams(T=T)), Unicycle()
    plant.reset(z0)
    ctrl.reset(Observation.first(plant.pose))
    V = []
    for _ in range(round(15.0 / T)):
        u = ctrl.step(Observation.first(plant.pose))
        V.append(ctrl.signals()["V"])
        plant.apply(u, T)
    V = np.array(V)
    assert (np.diff(V, axis=0) <= 1e-12).all()
    assert np.abs(plant.pose).max() < 1e-3


def test_aicardi_law_matches_the_closed_loop_it_is_designed_for(examples_on_path):
    """(A7): the polar errors of one short unicycle step move as the closed loop says."""
    from haic_mj_examples.aicardi import AicardiParams, aicardi_law, polar_errors

    from haic_mj.plants.unicycle import Unicycle

    p = AicardiParams()
    rng = np.random.default_rng(5)
    z = np.column_stack([rng.uniform(-2, 2, (32, 2)), rng.uniform(-3, 3, 32)])
    e, th, a = polar_errors(z)
    u, w = aicardi_law(e, th, a, p)
    h = 1e-6
    plant = Unicycle()
    plant.reset(z)
    plant.apply(np.column_stack([u, w]), h)
    e1, th1, a1 = polar_errors(plant.pose)
    sa, ca = np.sin(a), np.cos(a)
    np.testing.assert_allclose((e1 - e) / h, -p.gamma * e * ca**2, atol=1e-4)
    np.testing.assert_allclose((th1 - th) / h, p.gamma * ca * sa, atol=1e-4)
    np.testing.assert_allclose((a1 - a) / h, -p.k * a - p.gamma * p.h * th * ca * sa / a, atol=1e-4)


def test_wind_pushes_the_robot(examples_on_path):
    """The wind's force reaches the chassis, in the world frame, and lasts."""
    from haic_mj_examples.wind import Wind, WindParams

    from haic_mj.disturbances.base import WorldContext
    from haic_mj.plants.mujoco import MujocoRobot

    plant = MujocoRobot()
    # Facing +x: a wind along +y is across the wheels; facing +y it is along them.
    plant.reset(np.array([[0.0, 0.0, 0.0], [0.0, 0.0, np.pi / 2], [0.0, 0.0, np.pi / 2]]))
    wind = Wind(WindParams(at=0.0, force=(0.0, 6.0)), 0.1)
    ctx = WorldContext(0, 0.0, 0.1, plant, np.zeros((3, 3)), [])
    wind.fire(ctx, np.array([0, 1]))
    assert [i for i, _ in ctx.events] == [0, 1] and "wind" in ctx.events[0][1]
    for _ in range(20):
        plant.apply(np.zeros((3, 2)), 0.1)
    dy = plant.pose[:, 1]
    # Along the wheels it rolls the robot downwind; across them the tyres hold it;
    # the run without wind stays put.
    assert dy[1] > 0.005 and abs(dy[0]) < 0.2 * dy[1] and abs(dy[2]) < 1e-4, dy
