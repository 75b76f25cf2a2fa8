"""What a component emits, declared: the signal spec every consumer reads.

A controller declares its signals (:attr:`Controller.signal_specs`), a plant its
diagnostics (:attr:`Plant.diagnostic_specs`). The runner, record.npz, the Rerun layout and
the report are built from these declarations, so no module outside a component needs to
know its name or the names of its signals (docs/architecture.md, "Contracts").

A leaf module: it imports nothing from ``haic_mj``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

#: How a per-period value reduces to one number per goal attempt (a runs.csv column).
How = Literal["mean", "peak"]


@dataclass(frozen=True)
class Reduction:
    """A per-attempt runs.csv column computed from a signal.

    ``mean`` averages the signal over the attempt's periods, ``peak`` takes its maximum
    (NaN-ignoring); the column is empty for an attempt with no periods.
    """

    column: str
    how: How


@dataclass(frozen=True)
class SignalSpec:
    """One named per-run array a component emits each control period.

    Attributes:
        name: key in ``signals()`` / ``diagnostics``; record.npz stores it as
            ``ctrl.<name>`` (controllers) or ``plant.<name>`` (plants).
        shape: per-run shape (``()`` for a scalar, ``(3,)`` for a pose-like vector).
        unit: SI unit or ``""`` for dimensionless.
        kind: ``state`` — a value of this period; ``counter`` — a running count (failed
            solves): the runner writes its increase over each goal attempt into the
            runs.csv column ``name`` and sums it in summary.json.
        group: the plot panel it belongs in; a tuple gives each component of a vector its
            own panel (``None`` skips that component). ``""``: a panel of its own.
        labels: series name of each component (default: ``name`` or ``name[j]``).
        reduce: per-attempt runs.csv columns computed from it (:class:`Reduction`).
        record: False for signals that duplicate what the loop records itself (the
            observation and the input): kept out of record.npz and the plots.
        doc: one line: what it is, with the thesis equation where there is one.
    """

    name: str
    shape: tuple[int, ...] = ()
    unit: str = ""
    kind: Literal["state", "counter"] = "state"
    group: str | tuple[str | None, ...] = ""
    labels: tuple[str, ...] = ()
    reduce: tuple[Reduction, ...] = ()
    record: bool = True
    doc: str = ""

    def panels(self) -> tuple[str | None, ...]:
        """The panel of each component (one entry per component of ``shape``)."""
        if isinstance(self.group, tuple):
            return self.group
        return (self.group or self.name,) * math.prod(self.shape)

    def series_labels(self) -> tuple[str, ...]:
        """The series name of each component."""
        n = math.prod(self.shape)
        if len(self.labels) == n:
            return self.labels
        return (self.name,) if n == 1 else tuple(f"{self.name}[{j}]" for j in range(n))


@dataclass(frozen=True)
class Panel:
    """A plot panel a component contributes: its group key and its title."""

    group: str
    title: str


@dataclass(frozen=True)
class Tint:
    """Diagnostics a viewer paints along the driven path (the MuJoCo plant's wheel slip).

    Attributes:
        signals: names in the plant's ``diagnostic_specs``; a sample's value is the largest
            of them.
        full: the value drawn at full strength (and above it).
        label: what it is, with its unit, for the viewer's entity.
    """

    signals: tuple[str, ...]
    full: float
    label: str


@dataclass(frozen=True)
class ReferenceLine:
    """A constant drawn in a panel beside the signals (HAIC's ε beside n)."""

    group: str
    label: str
    value: float
