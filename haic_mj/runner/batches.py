"""How a scenario's variants × runs are split into batches for the workers."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from haic_mj import registry
from haic_mj.controllers.base import controller_class

if TYPE_CHECKING:
    from haic_mj.scenario import Scenario


def plan_batches(
    scenario: Scenario, workers: int, skip: set[tuple[int, int]] | frozenset = frozenset()
) -> list[tuple[int, np.ndarray]]:
    """Split variants × runs into batches for ``workers`` processes.

    Batched controllers on batched plants (HAIC, AIC, polar on the unicycle or on MuJoCo,
    whose runs step in lockstep) get one batch per variant, or a few to feed the workers,
    and no more runs a batch than the plant's ``max_batch`` (MuJoCo: 32), so an
    interruption loses little. A controller or plant that loops over runs
    (``batched = False``: MPC) gains nothing from big batches, so each run is a batch —
    the pool balances them, and each finished run is written to disk at once.
    Runs in ``skip`` — ``(variant, run)`` pairs already on disk — are left out
    (``--resume``); a variant with ``runs_every = n`` runs only every n-th run.
    """
    V = len(scenario.variants)
    batches = []
    for vi, variant in enumerate(scenario.variants):
        todo = [r for r in scenario.variant_runs(variant) if (vi, r) not in skip]
        if not todo:
            continue
        plant = registry.get("plants", variant.plant.type)
        plant_batched = plant.batched
        per_run = not (plant_batched and controller_class(variant.controller).batched)
        if per_run:
            n = len(todo)
        else:
            n = 1 if workers <= 1 else max(1, math.ceil(2 * workers / V))
            limit = getattr(plant, "max_batch", None)
            if limit:
                n = max(n, math.ceil(len(todo) / limit))
        batches += [(vi, c) for c in np.array_split(np.array(todo), min(n, len(todo)))]
    return batches
