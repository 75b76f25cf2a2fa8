"""Broken plugins, installed for real, and the messages that say what is wrong.

Each plugin is a distribution as ``importlib.metadata`` reads one after ``pip install``: a
``<name>-1.0.dist-info`` directory with ``METADATA`` and ``entry_points.txt`` in a
directory on ``PYTHONPATH``, with its module beside it; ``haic-mj`` runs in a fresh
interpreter that sees them (as tests/test_package.py lists a plugin). Installed together:

* ``broken-wind``: a controller, a plant and a disturbance whose module does not import;
* ``wind-a`` and ``wind-b``: both claim the disturbance name ``breeze``;
* ``odd-parts``: an entry point that is a function, a plant that lacks most of its
  contract, and a controller whose ``Params`` drops ``T``;
* ``copycat``: a controller named ``polar``, like a built-in, which the built-in hides.

With all of them installed a scenario of built-ins runs, ``haic-mj components`` lists
each broken one with its error in one line, and a scenario that names one is exit 2 with
one line naming the file, the line, the key and the component (or both distributions).

The messages: a run with worker processes from a script without a ``__main__`` guard, or
of a component registered only in the script's process, is refused in one line before
the workers start (they used to die, and the run said "killed by a signal, or by the
out-of-memory killer"); a ``settle_window`` no duration run is longer than is refused at
its key.
"""

from __future__ import annotations

import csv
import os
import subprocess
import sys
from pathlib import Path

import pytest

from haic_mj.api import shipped_scenarios
from haic_mj.scenario import load_scenario
from tests.conftest import REPO

#: The module of the ``odd-parts`` distribution.
ODD_PARTS = '''
from typing import ClassVar

from haic_mj.controllers.polar import Polar
from haic_mj.params import StrictModel


def make_controller():
    """Not a class: an entry point must name one."""


class HalfPlant:
    """A plant with parameters and nothing else."""

    class Params(StrictModel):
        mass: float = 1.0


class NoPeriod(Polar):
    """The polar law with a Params that drops the control period T."""

    class Params(Polar.Params):
        T: ClassVar[float] = 0.1


class PlainParams(Polar):
    """The polar law with parameters that are not ControllerParams (so have no T)."""

    class Params(StrictModel):
        k_rho: float = 1.0
'''

#: Entry points of each distribution.
DISTRIBUTIONS = {
    "broken-wind": "[haic_mj.disturbances]\ngust = broken_wind:Gust\n\n"
    "[haic_mj.controllers]\nghost = broken_wind:Ghost\n\n"
    "[haic_mj.plants]\nwreck = broken_wind:Wreck\n",
    "wind-a": "[haic_mj.disturbances]\nbreeze = wind_a:Breeze\n",
    "wind-b": "[haic_mj.disturbances]\nbreeze = wind_b:Breeze\n",
    "odd-parts": "[haic_mj.controllers]\nfactory = odd_parts:make_controller\n"
    "no_period = odd_parts:NoPeriod\n\n[haic_mj.plants]\nhalf = odd_parts:HalfPlant\n",
    "copycat": "[haic_mj.controllers]\npolar = odd_parts:PlainParams\n",
}

#: A run of built-ins only (a built-in disturbance included: the disturbance union is
#: built for every file), about a second.
TINY = """description: built-ins beside broken plugins
controllers:
  - type: polar
starts: {type: poses, poses: [[0, 0.5, 0]]}
stop: {timeout: 1}
record: {enabled: false}
disturbances:
  - {type: sensor, latency: 1}
"""


@pytest.fixture(scope="module")
def site(tmp_path_factory) -> Path:
    """A directory that holds every distribution above, as ``pip install`` leaves them."""
    site = tmp_path_factory.mktemp("site")
    for dist, entry_points in DISTRIBUTIONS.items():
        info = site / f"{dist.replace('-', '_')}-1.0.dist-info"
        info.mkdir()
        (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {dist}\nVersion: 1.0\n")
        (info / "entry_points.txt").write_text(entry_points)
    (site / "broken_wind.py").write_text('raise ImportError("no wind today")\n')
    (site / "odd_parts.py").write_text(ODD_PARTS)
    return site


def python(site: Path | None, *args: str, cwd: Path) -> subprocess.CompletedProcess:
    """A fresh interpreter with this checkout's haic_mj (and the plugins of ``site``)."""
    paths = [str(REPO)] + ([str(site)] if site is not None else [])
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(paths)}
    return subprocess.run([sys.executable, *args], capture_output=True, text=True, cwd=cwd,
                          env=env, timeout=600)  # fmt: skip


def one_line(proc: subprocess.CompletedProcess, code: int = 2) -> str:
    """The one line on stderr of a process that ended with ``code`` and no traceback."""
    assert proc.returncode == code, proc.stdout + proc.stderr
    assert "Traceback" not in proc.stderr, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    return lines[0]


# ------------------------------------------------------------------ broken entry points


def test_a_scenario_of_built_ins_runs_beside_broken_plugins(site, tmp_path):
    path = tmp_path / "tiny.yaml"
    path.write_text(TINY)
    out = tmp_path / "results"
    proc = python(site, "-m", "haic_mj", "run", str(path), "--out", str(out), "--quiet",
                  "--workers", "1", cwd=tmp_path)  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    assert "Traceback" not in proc.stderr, proc.stderr
    with open(out / "runs.csv") as f:
        rows = list(csv.DictReader(f))
    assert [r["status"] for r in rows] == ["ok"]


#: A scenario naming one broken component: the text, ``:line: key``, and what is wrong.
NAMED = {
    "disturbance_does_not_import": (
        TINY.replace("type: sensor, latency: 1", "type: gust, at: 1"),
        ":8: disturbances[0].type: disturbance 'gust':",
        "entry point broken_wind:Gust does not import (ImportError: no wind today)",
    ),
    "controller_does_not_import": (
        TINY.replace("type: polar", "type: ghost"),
        ":3: controllers[0].type: controller 'ghost':",
        "entry point broken_wind:Ghost does not import (ImportError: no wind today)",
    ),
    "plant_does_not_import": (
        TINY + "plant: {type: wreck}\n",
        ":9: plant.type: plant 'wreck':",
        "entry point broken_wind:Wreck does not import (ImportError: no wind today)",
    ),
    "two_distributions_claim_a_name": (
        TINY.replace("type: sensor, latency: 1", "type: breeze, at: 1"),
        ":8: disturbances[0].type: disturbance 'breeze':",
        "claimed by 2 installed distributions, 'wind-a' (wind_a:Breeze) and 'wind-b' "
        "(wind_b:Breeze); uninstall one",
    ),
    "entry_point_not_a_class": (
        TINY.replace("type: polar", "type: factory"),
        ":3: controllers[0].type: controller 'factory':",
        "entry point odd_parts:make_controller is not a class",
    ),
    "plant_lacks_its_contract": (
        TINY + "plant: {type: half}\n",
        ":9: plant.type: plant 'half':",
        "odd_parts:HalfPlant does not meet the plant contract: it has no 'from_params'",
    ),
    "controller_params_drop_T": (
        TINY.replace("type: polar", "type: no_period"),
        ":3: controllers[0].type: controller 'no_period':",
        "Params has no field T, which is required (the control period, which the "
        "scenario's dt sets)",
    ),
    "controller_params_are_not_controller_params": (
        TINY.replace("type: polar", 'type: "odd_parts:PlainParams"'),
        ":3: controllers[0].type: controller 'odd_parts:PlainParams':",
        "Params must be a subclass of haic_mj.params.ControllerParams, which brings the "
        "required field T (the control period, which the scenario's dt sets)",
    ),
}


@pytest.mark.parametrize("case", sorted(NAMED))
def test_a_scenario_naming_a_broken_component_is_one_line(site, tmp_path, case):
    text, where, what = NAMED[case]
    path = tmp_path / f"{case}.yaml"
    path.write_text(text)
    out = tmp_path / "results"
    proc = python(site, "-m", "haic_mj", "run", str(path), "--out", str(out), "--quiet",
                  "--workers", "1", cwd=tmp_path)  # fmt: skip
    line = one_line(proc)
    assert f"{path}{where}" in line and what in line, line
    assert proc.stdout == "" and not out.exists()


def test_components_lists_each_broken_one_with_its_error(site, tmp_path):
    proc = python(site, "-m", "haic_mj", "components", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert "Traceback" not in proc.stdout + proc.stderr, proc.stderr
    lines = proc.stdout.splitlines()
    for name, source, error in [
        ("gust", "broken-wind", "disturbance 'gust': entry point broken_wind:Gust does not import"),
        ("ghost", "broken-wind", "controller 'ghost': entry point broken_wind:Ghost does not"),
        ("wreck", "broken-wind", "plant 'wreck': entry point broken_wind:Wreck does not import"),
        ("breeze", "wind-a, wind-b", "'wind-a' (wind_a:Breeze) and 'wind-b' (wind_b:Breeze)"),
        ("factory", "odd-parts", "entry point odd_parts:make_controller is not a class"),
        ("half", "odd-parts", "does not meet the plant contract"),
        ("no_period", "odd-parts", "Params has no field T, which is required"),
    ]:
        i = lines.index(f"  {name}  [entry point ({source})]")
        assert lines[i + 1].startswith("    error: ") and error in lines[i + 1], lines[i + 1]
        after = lines[i + 2] if i + 2 < len(lines) else ""
        assert not after.startswith("    "), after  # the error is its one line
    i = lines.index("  polar  [built-in: haic_mj.controllers.polar:Polar]")  # as before
    # copycat's polar is hidden by the built-in (TINY, run above, gets the built-in), and
    # the listing says so under the built-in's name, with the way to reach it
    assert lines[i + 1] == (
        "    hidden: the entry point 'polar' of copycat (odd_parts:PlainParams), named like "
        "this one; this one wins, so a scenario reaches it by its dotted path"
    ), lines[i + 1]


# ------------------------------------------------------------------ worker processes

#: A scenario of 4 runs, so that 2 workers get a batch each.
FOUR_RUNS = (
    '{"description": "x", "controllers": [{"type": CONTROLLER}], "stop": {"timeout": 1}, '
    '"starts": {"type": "poses", "poses": [[0, 1, 0], [1, 0, 0], [0, -1, 0], [-1, 0, 1]]}, '
    '"record": {"enabled": False}}'
)

UNGUARDED = f"""import sys

import haic_mj
from haic_mj.scenario import ScenarioError

try:
    haic_mj.run({FOUR_RUNS.replace("CONTROLLER", '"polar"')}, out=sys.argv[1], workers=2)
except ScenarioError as err:
    sys.exit(f"error: {{err}}")
"""

#: ``REGISTER`` and the run at the top level (``GUARD`` = "") or under the guard.
REGISTERED = f"""import sys

import haic_mj
from haic_mj import registry
from haic_mj.controllers.polar import Polar
from haic_mj.scenario import ScenarioError


class Mine(Polar):
    '''The polar law under another name.'''


def main():
    REGISTER
    try:
        haic_mj.run({FOUR_RUNS.replace("CONTROLLER", '"mine"')}, out=sys.argv[1], workers=2)
    except ScenarioError as err:
        sys.exit(f"error: {{err}}")


TOP
if __name__ == "__main__":
    main()
"""

REGISTER = 'registry.register("controllers", "mine", Mine)'


def no_runs(out: Path) -> bool:
    """Nothing ran: the refusal comes when the pool would start, after the results
    directory was opened, which it leaves as an interrupted run of no runs."""
    with open(out / "runs.csv") as f:
        return list(csv.DictReader(f)) == []


def test_an_unguarded_script_is_refused_before_the_workers_start(tmp_path):
    script = tmp_path / "unguarded.py"
    script.write_text(UNGUARDED)
    out = tmp_path / "results"
    line = one_line(python(None, str(script), str(out), cwd=tmp_path), code=1)
    assert line.startswith(f"error: {script}:7: a run with worker processes imports this "
                           "script again"), line  # fmt: skip
    assert "call it under 'if __name__ == \"__main__\":'" in line, line
    assert no_runs(out)


def test_a_component_registered_in_the_script_only_is_refused(tmp_path):
    script = tmp_path / "registered.py"
    script.write_text(REGISTERED.replace("REGISTER", REGISTER).replace("TOP", ""))
    out = tmp_path / "results"
    line = one_line(python(None, str(script), str(out), cwd=tmp_path), code=1)
    assert line.startswith("error: controller 'mine' is registered in this process only"), line
    assert "register it at the top level of an importable module" in line, line
    assert no_runs(out)


def test_a_component_registered_on_import_runs_in_the_workers(tmp_path):
    """The same script with the registration at its top level: the workers make it too."""
    script = tmp_path / "registered.py"
    script.write_text(REGISTERED.replace("REGISTER", "pass").replace("TOP", REGISTER))
    out = tmp_path / "results"
    proc = python(None, str(script), str(out), cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    with open(out / "runs.csv") as f:
        assert [r["status"] for r in csv.DictReader(f)] == ["ok"] * 4


# ------------------------------------------------------------------ settle_window

DURATION = """description: x
controllers:
  - type: polar
starts: {type: poses, poses: [[0, 1, 0]]}
stop: {rule: duration, timeout: 10}
"""


@pytest.mark.parametrize(
    "extra, what",
    [
        ("metrics: {settle_window: 10}\n", "a duration run of 10 s can never be 'settled'"),
        (
            "metrics: {settle_window: 5}\ngrid: {stop.timeout: [20, 4]}\n",
            "a duration run of 4 s can never be 'settled': metrics.settle_window (5 s) must",
        ),
    ],
    ids=["equal", "grid"],
)
def test_a_settle_window_no_run_is_longer_than_is_refused_at_its_key(tmp_path, extra, what):
    path = tmp_path / "s.yaml"
    path.write_text(DURATION + extra)
    out = tmp_path / "results"
    proc = python(None, "-m", "haic_mj", "run", str(path), "--out", str(out), "--quiet",
                  "--workers", "1", cwd=tmp_path)  # fmt: skip
    line = one_line(proc)
    assert f"{path}:6: metrics.settle_window: {what}" in line, line
    assert not out.exists()


def test_the_default_settle_window_is_reported_not_refused(tmp_path):
    """Short duration runs (tests, examples) keep the 20 s default: the scenario says why
    they cannot settle, for the caller to show."""
    path = tmp_path / "s.yaml"
    path.write_text(DURATION)
    assert load_scenario(path).model.settle_problem() == (
        "a duration run of 10 s can never be 'settled': metrics.settle_window (20 s) must "
        "be shorter than the run"
    )
    proc = python(None, "-m", "haic_mj", "run", str(path), "--out", str(tmp_path / "r"),
                  "--workers", "1", cwd=tmp_path)  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    assert "note: a duration run of 10 s can never be 'settled'" in proc.stderr  # said once
    path.write_text(DURATION.replace("timeout: 10", "timeout: 21"))
    assert load_scenario(path).model.settle_problem() is None


def test_no_shipped_scenario_has_a_run_that_cannot_settle():
    for path in shipped_scenarios():
        assert load_scenario(path).model.settle_problem() is None, path
