"""Shared fixtures: a scenario writer and a CLI runner that goes through the real entry point."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from haic_mj.metrics import is_converged
from haic_mj.plants.unicycle import Unicycle

REPO = Path(__file__).resolve().parent.parent


@pytest.fixture
def write_scenario(tmp_path):
    def write(text: str, name: str = "scenario.yaml") -> Path:
        path = tmp_path / name
        path.write_text(text)
        return path

    return write


def run_cli(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess:
    """Run ``haic-mj`` as a user would (``python -m haic_mj`` in a fresh interpreter)."""
    return subprocess.run(
        [sys.executable, "-m", "haic_mj", *args],
        capture_output=True,
        text=True,
        cwd=cwd or REPO,
        timeout=600,
    )


def unicycle_step(z: np.ndarray, u: np.ndarray, dt: float = 0.1) -> np.ndarray:
    """One period of the package's exact-arc unicycle from poses ``z``."""
    plant = Unicycle()
    plant.reset(z)
    plant.apply(u, dt)
    return plant.pose


def converged(z: np.ndarray, u: np.ndarray, tol: float = 1e-3) -> np.ndarray:
    """The thesis' rule (metrics.is_converged): |x|, |v cosθ|, |θ|, |ω| all below tol."""
    return is_converged(z, u, tol)
