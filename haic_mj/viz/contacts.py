"""Contact points and forces in a saved recording (``haic-mj run --rerun save --rerun-contacts``).

Contacts are not part of record.npz (their number changes from step to step, and a
results directory should not grow by them), so the picked runs are simulated again — a
run is bitwise the same in any batch (:func:`haic_mj.runner.loop.replay`) — and after each
control period the plant is asked for its contacts (:meth:`~haic_mj.plants.base.Plant.contacts`;
a plant without any, like the unicycle, gives None and nothing is drawn). The cost is a
second simulation of the picked runs; docs/performance.md has the figure.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import rerun as rr

from haic_mj.plants.base import Contacts
from haic_mj.runner.loop import ClosedLoop
from haic_mj.scenario import Scenario
from haic_mj.viz.layout import RunRef
from haic_mj.viz.scene import send_columns

#: Length (m) of a contact force arrow per newton: a wheel's ~10 N is 0.1 m.
CONTACT_M_PER_N = 0.01
_NORMAL_COLOUR = (40, 200, 90)
_FRICTION_COLOUR = (255, 140, 0)

#: One run's contacts: (period k of the state they belong to, its contacts).
ContactTrack = list[tuple[int, Contacts]]


class _ContactLoop(ClosedLoop):
    """The batch's closed loop, unchanged, asking the plant for contacts after each period."""

    def _init_state(self) -> None:
        super()._init_state()
        self.contacts: dict[int, ContactTrack] = {int(r): [] for r in self.runs}

    def period(self, k: int) -> None:
        active = ~self.done
        super().period(k)
        for i in np.flatnonzero(active):  # driven this period: the state of sample k + 1
            found = self.plant.contacts(int(i))
            if found is not None:
                self.contacts[int(self.runs[i])].append((k + 1, found))


def replay_contacts(
    scenario: Scenario, vi: int, runs: Sequence[int] | np.ndarray
) -> dict[int, ContactTrack]:
    """Simulate runs of variant ``vi`` again and return each run's contacts by period."""
    with np.errstate(over="ignore", invalid="ignore"):  # as in simulate_batch
        loop = _ContactLoop(scenario, vi, np.asarray(runs, dtype=np.int64))
        loop.run()
    return loop.contacts


def send_contacts(rec: rr.RecordingStream, ref: RunRef, track: ContactTrack, dt: float) -> None:
    """Log one run's contacts: ``<run>/contacts/points`` and the ``normal`` and
    ``friction`` force arrows at them (N), per period in columns."""
    if not track:
        return
    k = np.array([kk for kk, _ in track])
    sizes = [len(c.points) for _, c in track]
    points = np.concatenate([c.points for _, c in track])
    base = f"{ref.path}/contacts"
    part = rr.Points3D.columns(positions=points, colors=[_NORMAL_COLOUR] * len(points))
    send_columns(rec, f"{base}/points", k, dt, part.partition(sizes))
    normal = np.concatenate([c.normal for _, c in track])
    friction = np.concatenate([c.friction for _, c in track])
    for name, colour, f in (("normal", _NORMAL_COLOUR, normal),
                            ("friction", _FRICTION_COLOUR, friction)):  # fmt: skip
        force = f * CONTACT_M_PER_N
        cols = rr.Arrows3D.columns(origins=points, vectors=force, colors=[colour] * len(points))
        send_columns(rec, f"{base}/{name}", k, dt, cols.partition(sizes))
