"""How a report writes a number with its uncertainty, and how it lays out a table.

Every rate is written with its 95 % Wilson interval in percent, ``100 % [84, 100]``, and
every median with its 95 % bootstrap interval, ``0.130 [0.121, 0.142]`` (both from
:mod:`haic_mj.stats`). Tables are markdown (pipes, a header rule) with every column
padded to one width, so the text reads as a table in a terminal and pastes into a README.

Imports only :mod:`haic_mj.stats` and ``report.data`` (``fmt``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from haic_mj.report.data import fmt
from haic_mj.stats import bootstrap_median, wilson

#: What the brackets mean, said once under every table that has them.
INTERVAL_LEGEND = (
    "[a, b]: 95 % interval; Wilson score interval (in %) on a rate, percentile bootstrap "
    "(2000 resamples, fixed seed) on a median; a median shown without one rests on a "
    "single run"
)


def rate_cell(k: int, n: int, ci: Sequence[float] | None = None, counts: bool = False) -> str:
    """``100 % [84, 100]`` (with ``counts``: ``20/20 100 % [84, 100]``); ``-`` without trials.

    ``ci`` is the interval as fractions (summary.json's ``*_ci95``); without it the Wilson
    interval of ``k`` of ``n`` is computed here.
    """
    if n <= 0:
        return f"{k}/{n}" if counts else "-"
    lo, hi = ci if ci is not None else wilson(k, n) or (0.0, 1.0)
    text = f"{100 * k / n:.0f} % [{100 * lo:.0f}, {100 * hi:.0f}]"
    return f"{k}/{n} {text}" if counts else text


def median_cell(value: float | None, ci: Sequence[float] | None, spec: str | None = None) -> str:
    """``0.130 [0.121, 0.142]``; the bare median where there is no interval; ``-`` for none.

    The median and its bounds share one format, ``spec`` or else :func:`number_format`'s
    choice for the median, so that the three read alike (``7.90 [7.70, 8.00]``). Bounds
    that differ get up to three more digits rather than print alike: ``[0.008, 0.008]``
    would claim an outcome shown to be deterministic.
    """
    if value is None:
        return "-"
    spec = spec or number_format(value)
    if ci is None:
        return fmt(value, spec)
    spec = _apart(ci[0], ci[1], spec)
    return f"{fmt(value, spec)} [{fmt(ci[0], spec)}, {fmt(ci[1], spec)}]"


def _apart(lo: float, hi: float, spec: str) -> str:
    """``spec`` with up to three more decimals, until ``lo`` and ``hi`` read apart."""
    kind, digits = spec[-1], spec[1:-1]
    if lo == hi or kind not in "fe" or not digits.isdigit():
        return spec
    for more in range(4):
        wider = f".{int(digits) + more}{kind}"
        if fmt(lo, wider) != fmt(hi, wider):
            return wider
    return wider


def number_format(value: float) -> str:
    """Three significant digits of ``value`` as fixed decimals; powers of ten outside 1e-3..1e5."""
    a = abs(value)
    if a == 0 or not math.isfinite(a):
        return ".3g"
    if a < 1e-3 or a >= 1e5:
        return ".2e"
    return f".{max(0, 2 - math.floor(math.log10(a)))}f"


def median_of(values: Sequence[float | None]) -> tuple[float | None, tuple[float, float] | None]:
    """The median of the finite ``values`` and its bootstrap interval; ``(None, None)`` if none."""
    x = np.asarray([v for v in values if v is not None], dtype=float)
    x = x[np.isfinite(x)]
    if x.size == 0:
        return None, None
    return float(np.median(x)), bootstrap_median(list(x))


def markdown_table(head: Sequence[str], rows: Sequence[Sequence[str]], left: int = 1) -> str:
    """A markdown table, every column padded to its widest cell.

    The first ``left`` columns (names) are left-aligned, the others (numbers) right-aligned,
    in the text and in the header rule (``---:``). A ``|`` inside a cell is escaped.
    """
    table = [[str(c).replace("|", "\\|") for c in r] for r in (head, *rows)]
    widths = [max(3, *(len(r[i]) for r in table)) for i in range(len(head))]

    def line(cells: Sequence[str]) -> str:
        padded = [c.ljust(w) if i < left else c.rjust(w)
                  for i, (c, w) in enumerate(zip(cells, widths, strict=True))]  # fmt: skip
        return "| " + " | ".join(padded) + " |"

    rule = ["-" * w if i < left else "-" * (w - 1) + ":" for i, w in enumerate(widths)]
    return "\n".join([line(table[0]), line(rule), *(line(r) for r in table[1:])])
