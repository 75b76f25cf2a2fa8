"""Shared by the benchmark scripts (run as ``python benchmarks/NAME.py``)."""

from __future__ import annotations

import tempfile


def fresh_out() -> str:
    """A results directory of this run's own (a run never writes over another's results)."""
    return tempfile.mkdtemp(prefix="haic_mj_bench_") + "/out"
