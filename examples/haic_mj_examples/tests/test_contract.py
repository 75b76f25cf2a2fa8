"""The plugins against haic-mj's shipped contract checks, as their author runs them.

``pytest tests/`` in this folder needs only haic-mj and this package (installed, or on
``PYTHONPATH``). Each check raises one line naming the rule a class breaks.
"""

from haic_mj_examples.aicardi import Aicardi
from haic_mj_examples.wind import Wind

from haic_mj.testing import check_controller, check_disturbance


def test_aicardi_meets_the_controller_contract():
    passed = check_controller(Aicardi)
    assert {"no mixing", "determinism", "declared signals", "global RNG"} <= set(passed)


def test_wind_meets_the_disturbance_contract():
    passed = check_disturbance(Wind, {"force": (2.0, -1.0), "at": 0.0})
    assert {"requires", "fires", "no mixing"} <= set(passed)
