"""matplotlib for the report's figures: pyplot on the Agg backend, imported on the first
figure only (about 0.4 s that ``haic-mj run`` and a worker never pay), and one way to
save a figure. Used by report/ and frontier/; imports nothing of haic_mj."""

from __future__ import annotations

from pathlib import Path
from typing import Any


def pyplot() -> Any:
    """matplotlib's pyplot with the Agg backend (files, no display)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save(fig: Any, path: Path, dpi: int = 110) -> Path:
    """Write ``fig`` to ``path`` with a tight layout, close it, and return ``path``."""
    fig.tight_layout()
    fig.savefig(path, dpi=dpi)
    pyplot().close(fig)
    return path
