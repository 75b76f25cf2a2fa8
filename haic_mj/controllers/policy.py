"""Any learned policy as a controller: a Python callable ``obs → action``, or an ONNX file.

A policy trained anywhere (stable-baselines3, CleanRL, JAX, the CMA-ES example under
``examples/``) then runs in every scenario, the robustness suite and its frontiers,
beside HAIC, on the same seeds. It sees exactly what the Gymnasium environment
``haic_mj/CodyPose-v0`` (:mod:`haic_mj.envs`) gives a learner, so a policy trained there
runs here unchanged:

    obs = (x, y, cos θ, sin θ)                                              (L1)

the observed pose in the current goal's frame (the goal is the origin, heading 0), θ as
its cosine and sine so the observation has no jump at θ = ±π. The action is
``a = (v, ω)``; what the plant gets is ``a`` clipped to the robot's limits

    |v| ≤ V_MAX = r ω_wheel = 1 m/s,   |ω| ≤ OMEGA_MAX = 2 r ω_wheel / b ≈ 7.41 rad/s   (L2)

(wheel radius r = 0.05 m, track b = 0.27 m, wheel-speed command range ±20 rad/s:
models/cody/README.md), the bounds of the environment's action space.

Batched or not, detected once, at the first step: the callable is given the whole batch
``(B, 4)``; if it returns an array of shape ``(B, 2)`` it is batched from then on, else
(it raised, or returned another shape) it is called once per run with one observation
``(4,)`` and must return ``(2,)``. A batched callable must not mix runs: a matrix
product over the batch (``obs @ W.T``) may round differently with the batch size, which
breaks the rule that a run is bitwise the same in any batch (docs/extending.md); write
the sums out, or leave the policy unbatched.

An ONNX file (``onnx: policy.onnx``) runs through ``onnxruntime``, the optional extra
``pip install "haic-mj[onnx]"``: its first input takes float32 ``(n, 4)``, its first
output is ``(n, 2)``. onnxruntime is imported only when such a controller is built.

Two small policies are written into the scenario itself, their weights in the YAML:
``linear``, ``a = W (obs, 1)``, and ``mlp``, one tanh hidden layer of H units whose
output is squashed into the limits (L2),

    h = tanh(W₁ (obs, 1)),   a = (V_MAX, OMEGA_MAX) · tanh(W₂ (h, 1))                  (L3)

Both write their sums out, one weight column at a time over the batch, and use only
element-wise numpy, so a run is bitwise the same in any batch; ``examples/train_cma.py``
trains either with CMA-ES.

Signals (after each :meth:`Policy.step`, leading axis B):

===========  ==========================================================  ===========
name         meaning                                                     source
===========  ==========================================================  ===========
observation  what the policy saw, (x, y, cos θ, sin θ)                    (L1)
action       what it returned, before the clip to the robot's limits      (L2), (L3)
===========  ==========================================================  ===========
"""

from __future__ import annotations

import importlib
import importlib.util
from collections.abc import Callable
from pathlib import Path
from typing import Annotated, Any, ClassVar

import numpy as np
from pydantic import field_validator, model_validator

from haic_mj.controllers.base import Controller, Observation, checked_pose
from haic_mj.params import GAIN_MAX, ControllerParams, Real, StrictModel, in_range
from haic_mj.signals import Panel, SignalSpec

#: (L2): the wheel-speed command range, rad/s, the wheel radius and the track, m.
WHEEL_SPEED_MAX, WHEEL_RADIUS, TRACK = 20.0, 0.05, 0.27
V_MAX = WHEEL_RADIUS * WHEEL_SPEED_MAX
OMEGA_MAX = 2.0 * WHEEL_RADIUS * WHEEL_SPEED_MAX / TRACK
#: The bounds of an action (v, ω), (L2).
ACTION_LOW, ACTION_HIGH = np.array([-V_MAX, -OMEGA_MAX]), np.array([V_MAX, OMEGA_MAX])
OBS_DIM = 4
#: The parameters that name a policy's source, at most one given.
SOURCES = ("callable", "onnx", "linear", "mlp")
#: Longest dotted path or file name a scenario may give.
_MAX_NAME = 1000


def observation(pose: np.ndarray) -> np.ndarray:
    """(L1) of goal-frame poses ``(B, 3)``: ``(B, 4)`` = (x, y, cos θ, sin θ)."""
    x, y, th = pose[:, 0], pose[:, 1], pose[:, 2]
    return np.stack([x, y, np.cos(th), np.sin(th)], axis=1)


def _dotted(value: str) -> bool:
    module, sep, attr = value.partition(":")
    names = [*module.split("."), *attr.split(".")]
    return bool(sep) and len(value) <= _MAX_NAME and all(n.isidentifier() for n in names)


def resolve(path: str) -> Callable[[np.ndarray], Any]:
    """The callable a dotted path ``package.module:name`` names, imported.

    Raises:
        ValueError: one line, when it does not import or is not callable.
    """
    module, _, attr = path.partition(":")
    try:
        obj: Any = importlib.import_module(module)
        for part in attr.split("."):
            obj = getattr(obj, part)
    except Exception as err:
        raise ValueError(f"cannot import {path!r} ({type(err).__name__}: {err})") from None
    if not callable(obj):
        raise ValueError(f"{path!r} is not callable")
    return obj


def stand_still(obs: np.ndarray) -> np.ndarray:
    """The zero action for every observation, batched or not."""
    return np.zeros((*np.shape(obs)[:-1], 2))


def _onnx_file(value: str) -> bool:
    return len(value) <= _MAX_NAME and value.endswith(".onnx") and Path(value).is_file()


#: A weight of a linear or MLP policy: finite, at most GAIN_MAX; a row holds one per
#: input, then the bias.
Weight = Annotated[Real, in_range(-GAIN_MAX, GAIN_MAX)]
Weights = tuple[Weight, Weight, Weight, Weight, Weight]
#: Most hidden units of an ``mlp`` policy.
HIDDEN_MAX = 64


def affine(weights: np.ndarray, x: np.ndarray) -> np.ndarray:
    """``W (x, 1)`` for ``(…, n)`` inputs and ``W`` of shape ``(m, n + 1)``: ``(…, m)``.

    The sum over the n inputs is written out, one input at a time in the same order for
    every element, so no reduction spans the batch and its size cannot change the rounding.
    """
    n = weights.shape[1] - 1
    return sum(weights[:, j] * x[..., j, None] for j in range(n)) + weights[:, n]


def linear_policy(weights: Any) -> Callable[[np.ndarray], np.ndarray]:
    """``a = W (obs, 1)`` for ``(…, 4)`` observations, batch-safe (:func:`affine`)."""
    W = np.array(weights, dtype=float)
    return lambda obs: affine(W, obs)


def mlp_policy(hidden: Any, out: Any) -> Callable[[np.ndarray], np.ndarray]:
    """(L3) for ``(…, 4)`` observations: ``hidden`` is W₁ ``(H, 5)``, ``out`` W₂ ``(2, H + 1)``;
    batch-safe (:func:`affine`, and ``tanh`` element by element)."""
    W1, W2 = np.array(hidden, dtype=float), np.array(out, dtype=float)
    return lambda obs: ACTION_HIGH * np.tanh(affine(W2, np.tanh(affine(W1, obs))))


class MLPWeights(StrictModel):
    """The weights of an ``mlp`` policy (L3), each row a unit's weights, then its bias.

    Attributes:
        hidden: W₁, one row of five per tanh unit: its weights on (x, y, cos θ, sin θ),
            then its bias; 1 to 64 rows.
        out: W₂, two rows (v, ω) of H + 1: the weights on the H hidden units, then the
            bias; the row's tanh is scaled to the limits (L2).
    """

    hidden: tuple[tuple[Weight, ...], ...]
    out: tuple[tuple[Weight, ...], tuple[Weight, ...]]

    @model_validator(mode="after")
    def _shapes(self) -> MLPWeights:
        units = len(self.hidden)
        if not 1 <= units <= HIDDEN_MAX:
            raise ValueError(f"hidden: 1 to {HIDDEN_MAX} rows, got {units}")
        short = [i for i, row in enumerate(self.hidden) if len(row) != 5]
        if short:
            raise ValueError(f"hidden: each row holds 5 numbers (the weights on x, y, cos θ, "
                             f"sin θ, then the bias); row {short[0]} holds "
                             f"{len(self.hidden[short[0]])}")  # fmt: skip
        if any(len(row) != units + 1 for row in self.out):
            raise ValueError(f"out: each row holds {units + 1} numbers ({units} hidden units "
                             f"and the bias), got {[len(row) for row in self.out]}")  # fmt: skip
        return self


class PolicyParams(ControllerParams):
    """Where the policy comes from: at most one of ``callable``, ``onnx``, ``linear`` and
    ``mlp``;
    none is :func:`stand_still`, the zero action, the floor a learned policy must beat.

    Attributes:
        T: control period in s; the policy is static and does not use it.
        callable: a dotted path ``package.module:name`` to a callable obs → action,
            importable from the interpreter (a module beside the scenario: run with
            ``PYTHONPATH=.``); it is imported when the scenario is validated.
        onnx: an existing ``.onnx`` file (relative to the working directory), run with
            onnxruntime (the extra ``haic-mj[onnx]``).
        linear: the weights ``W`` of a linear policy ``a = W (x, y, cos θ, sin θ, 1)``,
            two rows (v, ω) of five numbers: a small policy written into the scenario
            itself (:func:`linear_policy`; ``examples/train_cma.py`` trains one).
        mlp: the weights of a one-hidden-layer tanh policy (L3), ``{hidden: W₁, out:
            W₂}`` (:class:`MLPWeights`; ``train_cma.py --policy mlp`` trains one).
    """

    callable: str | None = None
    onnx: str | None = None
    linear: tuple[Weights, Weights] | None = None
    mlp: MLPWeights | None = None

    @field_validator("callable")
    @classmethod
    def _dotted_path(cls, value: str | None) -> str | None:
        if value is not None and not _dotted(value):
            raise ValueError(f"must be a dotted path 'package.module:name', got {value!r}")
        return value

    @field_validator("onnx")
    @classmethod
    def _existing_file(cls, value: str | None) -> str | None:
        if value is not None and not _onnx_file(value):
            raise ValueError(f"must be an existing .onnx file, got {value!r}")
        return value

    @model_validator(mode="after")
    def _one_source(self) -> PolicyParams:
        given = [k for k in SOURCES if getattr(self, k) is not None]
        if len(given) > 1:
            raise ValueError(f"PolicyParams: give one of 'callable', 'onnx', 'linear' and 'mlp', "
                             f"not {' and '.join(given)}")  # fmt: skip
        if self.callable is not None:
            resolve(self.callable)
        elif self.onnx is not None and importlib.util.find_spec("onnxruntime") is None:
            raise ValueError('onnx needs onnxruntime: pip install "haic-mj[onnx]"')
        return self


def onnx_policy(path: str) -> Callable[[np.ndarray], np.ndarray]:
    """The ONNX model at ``path`` as a callable ``(n, 4) → (n, 2)``, float64 out."""
    import onnxruntime  # the onnx extra, imported only when an ONNX policy is built

    session = onnxruntime.InferenceSession(path, providers=["CPUExecutionProvider"])
    name = session.get_inputs()[0].name

    def act(obs: np.ndarray) -> np.ndarray:
        batch = np.atleast_2d(obs).astype(np.float32)
        out = np.asarray(session.run(None, {name: batch})[0], dtype=float)
        return out.reshape(*np.shape(obs)[:-1], 2)

    return act


class Policy(Controller):
    """A callable or ONNX policy over a batch of runs (see module docstring)."""

    Params: ClassVar[type[PolicyParams]] = PolicyParams
    batched: ClassVar[bool] = True
    signal_specs: ClassVar[tuple[SignalSpec, ...]] = (
        SignalSpec("observation", shape=(OBS_DIM,), group="policy obs",
                   labels=("x", "y", "cos θ", "sin θ"), doc="what the policy saw, (L1)"),
        SignalSpec("action", shape=(2,), unit="m/s, rad/s", group="policy action",
                   labels=("v", "ω"), doc="what it returned, before the clip, (L2)"),
    )  # fmt: skip
    panels: ClassVar[tuple[Panel, ...]] = (
        Panel("policy obs", "policy observation (x, y, cos θ, sin θ) — (L1)"),
        Panel("policy action", "policy action (v, ω) before the clip — (L2)"),
    )

    def __init__(self, params: PolicyParams) -> None:
        self.params = params
        if params.onnx is not None:
            self.fn = onnx_policy(params.onnx)
        elif params.linear is not None:
            self.fn = linear_policy(params.linear)
        elif params.mlp is not None:
            self.fn = mlp_policy(params.mlp.hidden, params.mlp.out)
        else:
            self.fn = resolve(params.callable) if params.callable else stand_still
        self.batch = 0
        self.per_run: bool | None = None  # decided at the first step

    def reset(self, obs: Observation) -> None:
        self.batch = checked_pose(obs).shape[0]
        self.per_run = None
        self.obs = np.zeros((self.batch, OBS_DIM))
        self.action = np.zeros((self.batch, 2))

    def step(self, obs: Observation) -> np.ndarray:
        """(L1) → the policy → (L2): ``u = (v, ω)``, (B, 2), clipped to the limits."""
        self.obs = observation(checked_pose(obs, self.batch))
        out = None if self.per_run else self._batch_call()
        self.per_run = out is None
        self.action = self._per_run_call() if out is None else out
        return np.clip(self.action, ACTION_LOW, ACTION_HIGH)

    def _batch_call(self) -> np.ndarray | None:
        """The batch's actions, or None at the first step when the callable does not take
        a batch (the detection of the module docstring)."""
        if self.per_run is False:
            return np.asarray(self.fn(self.obs.copy()), dtype=float)
        try:
            out = np.asarray(self.fn(self.obs.copy()), dtype=float)
        except Exception:  # an unbatched policy may fail on a batch in any way
            return None
        return out if out.shape == (self.batch, 2) else None

    def _per_run_call(self) -> np.ndarray:
        rows = [np.asarray(self.fn(o.copy()), dtype=float) for o in self.obs]
        bad = [r.shape for r in rows if r.shape != (2,)]
        if bad:
            source = self.params.onnx or self.params.callable
            raise ValueError(
                f"policy {source}: returned shape {bad[0]} for one observation "
                f"({OBS_DIM},) and no ({self.batch}, 2) for the batch; expected (2,)"
            )
        return np.stack(rows)

    def signals(self) -> dict[str, np.ndarray]:
        return {"observation": self.obs.copy(), "action": self.action.copy()}
