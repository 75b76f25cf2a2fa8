"""The component contract, checked on every registered controller, plant and disturbance.

Modelled on dm_control's ``suite_test.py``: one parametrised test per kind, run over
every component the registry knows (built-ins, installed entry points) and the example
plugin's components by dotted path. The rules themselves are shipped, in
:mod:`haic_mj.testing` (a plugin author runs the same ones); here every built-in must
pass every one of them, none skipped:

* determinism — two runs from the same inputs are bitwise equal;
* batch independence — a run is bitwise the same alone (batch of 1) and in a batch of 8;
* shapes — ``step`` gives a finite float ``(B, 2)``; ``pose`` is a finite ``(B, 3)``;
* declared outputs — ``signals()`` holds exactly the declared specs, in their order and
  shapes, and a counter never decreases; ``diagnostics`` holds exactly the declared ones;
* validation — an unknown parameter is rejected;
* no use of numpy's global random state; a plant's capabilities have their methods.

Disturbances are checked for their declarations (the stage, the capabilities they need, a
firing time ``at``, unknown parameters rejected) and, for the world stage, fired on a
batch of 4 against each run alone. tests/test_testing.py shows that each rule catches a
class that breaks it.
"""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

from haic_mj import registry, testing
from haic_mj.registry import controller_params
from tests.conftest import REPO

EXAMPLES = REPO / "examples" / "haic_mj_examples"
if str(EXAMPLES) not in sys.path:
    sys.path.insert(0, str(EXAMPLES))

#: The example plugin's components, named the way a scenario can without installing them.
EXAMPLE_CONTROLLER = "haic_mj_examples.aicardi:Aicardi"
EXAMPLE_DISTURBANCE = "haic_mj_examples.wind:Wind"

CONTROLLERS = [*registry.names("controllers"), EXAMPLE_CONTROLLER]
PLANTS = registry.names("plants")
DISTURBANCES = [*registry.names("disturbances"), EXAMPLE_DISTURBANCE]

#: Every rule of each kind's full check, in order: a built-in passes all of them.
CONTROLLER_RULES = [
    "contract", "declarations", "unknown parameter", "runs", "global RNG",
    "input dtype and finiteness", "declared signals", "counters", "no mixing", "determinism",
]  # fmt: skip
PLANT_RULES = [
    "contract", "declarations", "capabilities", "unknown parameter", "builds", "runs",
    "global RNG", "pose shape and finiteness", "declared diagnostics", "no mixing",
    "determinism", "set_pose",
]  # fmt: skip
DISTURBANCE_RULES = ["contract", "stage", "requires", "unknown parameter"]
FIRING_RULES = ["fires", "global RNG", "no mixing"]
#: Values for the disturbances whose parameters have no defaults.
DISTURBANCE_PARAMS = {
    "push": {"force": (20.0, 5.0), "duration": 0.2},
    "goal_change": {"goal": (0.5, -0.3, 1.0)},
    EXAMPLE_DISTURBANCE: {"force": (2.0, -1.0)},
}


def test_the_example_components_are_covered():
    assert EXAMPLE_CONTROLLER in CONTROLLERS
    for builtin in ("aic", "haic", "robust_haic", "mpc", "polar"):
        assert builtin in CONTROLLERS
    assert {"unicycle", "mujoco"} <= set(PLANTS)
    assert EXAMPLE_DISTURBANCE in DISTURBANCES


@pytest.mark.parametrize("name", CONTROLLERS)
def test_controller_meets_the_contract(name):
    cls = registry.get("controllers", name)
    assert testing.check_controller(cls, name=name) == CONTROLLER_RULES


@pytest.mark.parametrize("name", CONTROLLERS)
def test_controller_rejects_an_unknown_parameter(name):
    with pytest.raises(ValueError, match="no_such_parameter"):
        controller_params(name, {"no_such_parameter": 1.0}, testing.T)


@pytest.mark.parametrize("name", PLANTS)
def test_plant_meets_the_contract(name):
    cls = registry.get("plants", name)
    assert testing.check_plant(cls, name=name) == PLANT_RULES


@pytest.mark.parametrize("name", DISTURBANCES)
def test_disturbance_meets_the_contract(name):
    cls = registry.get("disturbances", name)
    got = testing.check_disturbance(cls, DISTURBANCE_PARAMS.get(name), name=name)
    fired = FIRING_RULES if cls.stage == "world" else []
    assert got == DISTURBANCE_RULES + fired


def test_the_quick_check_passes_every_builtin():
    """What a first use would run, on the built-ins (which it skips in a run)."""
    for kind, check in testing.CHECKS.items():
        for name in registry.names(kind):
            cls = registry.get(kind, name)
            got = check(cls, DISTURBANCE_PARAMS.get(name), name=name, quick=True)
            assert got[-1] == ("requires" if kind == "disturbances" else "no mixing"), name


def test_the_example_package_tests_use_the_shipped_checks():
    """examples/haic_mj_examples/tests, run as its author runs them (pytest in that folder)."""
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(REPO), str(EXAMPLES)])}
    proc = subprocess.run(
        [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "tests"],
        cwd=EXAMPLES, env=env, capture_output=True, text=True, timeout=600,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "2 passed" in proc.stdout
    assert "haic_mj.testing" in (EXAMPLES / "tests" / "test_contract.py").read_text()
