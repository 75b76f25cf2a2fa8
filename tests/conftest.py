"""Shared fixtures: a scenario writer and a CLI runner that goes through the real entry point."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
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


def alive(pid: int) -> bool:
    """Whether process ``pid`` runs (a zombie does not): for the process-hygiene tests."""
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except (OSError, IndexError):
        return False
    return state not in ("Z", "X")


def survivors(pids: list[int], seconds: float) -> list[int]:
    """The processes of ``pids`` still alive after waiting up to ``seconds`` for them to end."""
    deadline = time.monotonic() + seconds
    while any(alive(p) for p in pids) and time.monotonic() < deadline:
        time.sleep(0.1)
    return [p for p in pids if alive(p)]


def reap(pids: list[int]) -> None:
    """SIGKILL whatever of ``pids`` a failed test left running."""
    for pid in pids:
        if alive(pid):
            os.kill(pid, signal.SIGKILL)
