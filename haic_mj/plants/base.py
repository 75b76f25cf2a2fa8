"""The plant contract: the ideal unicycle and the MuJoCo robot are interchangeable.

A plant is batched over a leading run axis ``B`` and knows nothing about controllers,
goals or scenario files (docs/architecture.md: simulator and controller meet only in the runner).

* ``reset(pose0)``: place every run at its global pose ``(B, 3)`` = ``[x, y, θ]``, at rest;
* ``apply(u, T)``: hold ``u = (v, ω)`` of shape ``(B, 2)`` for ``T`` seconds;
* ``pose``: the true global pose ``(B, 3)``, θ wrapped to (−π, π];
* ``diagnostics``: named ``(B, …)`` arrays from the last ``apply`` (wheel slip, warnings);
* ``ok``: ``(B,)`` bool, False once a run's simulation is no longer trustworthy (a MuJoCo
  warning, a non-finite state); ``warnings(i)`` says why, and the runner ends that run
  with the reason in runs.csv's ``status`` column — never silently continued;
* ``set_pose(mask, pose)``: move the runs in ``mask`` (``(B,)`` bool) to the matching rows of
  ``pose`` (``(B, 3)``, global), at rest (a kidnap); the other runs are untouched.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np


class Plant(Protocol):
    """Structural type of every plant (see module docstring)."""

    def reset(self, pose0: np.ndarray) -> None: ...

    def apply(self, u: np.ndarray, T: float) -> None: ...

    @property
    def pose(self) -> np.ndarray: ...

    @property
    def diagnostics(self) -> dict[str, np.ndarray]: ...

    @property
    def ok(self) -> np.ndarray: ...

    def warnings(self, i: int) -> list[str]: ...

    def set_pose(self, mask: np.ndarray, pose: np.ndarray) -> None: ...
