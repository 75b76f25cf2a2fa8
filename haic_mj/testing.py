"""The component contract as functions a plugin author can run: ``haic_mj.testing``.

:func:`check_controller`, :func:`check_plant` and :func:`check_disturbance` put one class
through every rule the runner relies on, the way Gymnasium's ``check_env`` does for an
environment, and ``haic-mj check TYPE`` runs them from the command line. They return the
names of the rules passed; the first rule broken raises :class:`ContractError`, one line
naming the component and the rule, so a test or a terminal shows the cause, not a
traceback. tests/test_contract.py runs them over every built-in component.

A controller is closed around the exact unicycle from fixed starts (a goal change half way
for the odd runs), a plant driven with fixed random inputs, a world disturbance fired on
the first built-in plant that has what it requires; docs/extending.md lists the rules.

``quick=True`` is the short version the runner applies on first use of a component that is
not shipped (:func:`first_use`): a batch of 4 for a few periods against each run alone.
It builds its own instances and draws from its own generators, so a run's results are the
same with or without it.
"""

from __future__ import annotations

import re
from collections.abc import Callable
from typing import Any

import numpy as np
from pydantic import BaseModel, ValidationError

from haic_mj import registry
from haic_mj.controllers.base import Controller, Observation
from haic_mj.disturbances.base import Disturbance, WorldContext, WorldDisturbance
from haic_mj.frames import to_goal_frame
from haic_mj.metrics import CORE_COLUMNS, TAIL_COLUMNS, component_columns
from haic_mj.plants.base import CAPABILITIES, Plant
from haic_mj.plants.unicycle import Unicycle
from haic_mj.sensors.faults import SensorFaultParams

#: The control period of a check (a scenario's own ``dt`` on first use).
T = 0.1
#: Runs in a batch of the full check, and the run compared alone.
B, PROBE = 8, 5
#: Runs in a batch of the quick check; each is also run alone.
QUICK_B = 4
#: Periods a controller is stepped: (full, quick) for batched and for unbatched ones.
STEPS = {True: (20, 5), False: (4, 2)}
#: Each capability's methods, read from the plant contract's own table.
CAPABILITY_METHODS = {
    cap: re.findall(r"(\w+)\s*[/(]", text.split(":")[0]) for cap, text in CAPABILITIES.items()
}

Rule = tuple[str, Callable[[], None]]


class ContractError(registry.ComponentError):
    """A rule of the component contract broken: ``<component>: <rule>: <what>``, one line."""


class _Broken(Exception):
    """Inside a rule: what is wrong, without the component and the rule's name."""


def need(ok: Any, what: str) -> None:
    if not ok:
        raise _Broken(what)


def _first_line(err: BaseException) -> str:
    return f"{type(err).__name__}: {registry._first_line(err)}"


def call(what: str, fn: Callable, *args: Any) -> Any:
    """``fn(*args)``; an exception becomes a broken rule that says which call raised."""
    try:
        return fn(*args)
    except _Broken:
        raise
    except Exception as err:
        raise _Broken(f"{what} raised {_first_line(err)}") from None


def run_rules(label: str, rules: list[Rule]) -> list[str]:
    """Check ``rules`` in order; the names of those passed, or the first broken one."""
    passed = []
    for name, rule in rules:
        try:
            with np.errstate(all="ignore"):  # a broken rule says it in one line, not warnings
                rule()
        except _Broken as err:
            raise ContractError(f"{label}: {name}: {err}") from None
        except registry.ComponentError as err:  # the registry's own words, already labelled
            raise ContractError(f"{label}: {name}: {str(err).removeprefix(label + ': ')}") from None
        except Exception as err:  # a declaration the rule could not even read
            raise ContractError(f"{label}: {name}: {_first_line(err)}") from None
        passed.append(name)
    return passed


def starts(n: int = B) -> np.ndarray:
    """Fixed global starts around the goal, the goal ahead, aside and behind."""
    rng = np.random.default_rng(1234)
    xy = rng.uniform(-1.5, 1.5, (n, 2))
    th = rng.uniform(-np.pi, np.pi, n)
    return np.column_stack([xy, th])


def bitwise_equal(a: Any, b: Any) -> bool:
    """Same shape, dtype and bytes (NaN equals NaN, −0.0 differs from 0.0)."""
    a, b = np.asarray(a), np.asarray(b)
    return a.shape == b.shape and a.dtype == b.dtype and a.tobytes() == b.tobytes()


def _frames_equal(frames: list[dict], other: list[dict], rows: slice, what: str) -> None:
    """``rows`` of every named array of ``frames`` bitwise equal to ``other``'s, per period."""
    for k, (f, g) in enumerate(zip(frames, other, strict=True)):
        for key in f:
            need(bitwise_equal(np.asarray(f[key])[rows], g.get(key)), f"{key} {what} at period {k}")


def _alone(i: int, n: int) -> tuple[slice, str]:
    return slice(i, i + 1), f"of run {i} differs alone and in a batch of {n}"


class _Global:
    """numpy's global random state around a rollout: it must not move."""

    def __init__(self) -> None:
        self.moved: list[str] = []

    def watch(self, what: str, fn: Callable[..., Any], *args: Any) -> Any:
        before: Any = np.random.get_state()  # noqa: NPY002 (what it checks)
        out = fn(*args)
        after: Any = np.random.get_state()  # noqa: NPY002 (what it checks)
        if not (bitwise_equal(before[1], after[1]) and before[2:] == after[2:]):
            self.moved.append(what)
        return out

    def rule(self) -> None:
        first = self.moved[0] if self.moved else ""
        need(not first, f"{first} changed np.random's global state; use a generator of its own")


def _shape(what: str, value: Any, want: tuple) -> None:
    need(np.shape(value) == want, f"{what} has shape {np.shape(value)}, expected {want}")


def _names(names: list[str]) -> str:
    return ", ".join(map(repr, names))


def _label(kind: str, cls: type, name: str) -> str:
    return f"{registry.NOUN[kind]} {name or cls.__name__!r}"


def _declared(kind: str, cls: Any, specs: tuple) -> None:
    """Names unique and runs.csv columns scalar and not a core column."""
    names = [s.name for s in specs]
    need(len(names) == len(set(names)), f"signal names repeat: {names}")
    for column in call("runs.csv columns", component_columns, kind, cls):
        need(
            column not in CORE_COLUMNS + TAIL_COLUMNS,
            f"runs.csv column {column!r} is a core column",
        )


def _unknown_parameter(model: type[BaseModel], extra: dict) -> None:
    try:
        model.model_validate({**extra, "no_such_parameter": 1.0})
    except ValidationError as err:
        need("no_such_parameter" in str(err), "Params rejects an unknown key without naming it")
        return
    raise _Broken("Params accepts an unknown key; derive it from haic_mj.params.StrictModel")


# --------------------------------------------------------------------------- controllers


def closed_loop(cls: type[Controller], params: Any, ids: np.ndarray, steps: int):
    """Run ``cls`` around the unicycle from ``starts()[ids]``: its inputs and signals.

    The goal is the origin; at ``steps // 2`` the runs with an odd id get a new goal (and
    ``goal_changed``), as a goal sequence or a ``goal_change`` disturbance does.
    """
    z0 = starts()[ids]
    ctrl = call("the constructor", cls, params)
    plant = Unicycle()
    plant.reset(z0)
    n, dt = len(z0), float(params.T)
    goal = np.zeros((n, 3))
    odd = ids % 2 == 1
    changed = np.zeros(n, dtype=bool)
    inputs, signals = [], []
    for k in range(steps):
        if k == steps // 2:
            goal[odd] = (0.3, -0.2, 0.5)
            changed = odd.copy()
        o = to_goal_frame(plant.pose, goal)
        if k == 0:
            call("reset()", ctrl.reset, Observation.first(o))
        u = call("step()", ctrl.step, Observation(pose=o, goal_changed=changed))
        changed = np.zeros(n, dtype=bool)
        inputs.append(np.array(u, copy=True))
        got = call("signals()", ctrl.signals)
        signals.append({key: np.array(v, copy=True) for key, v in got.items()})
        _shape("step()'s input", u, (n, 2))
        plant.apply(np.asarray(u, dtype=float), dt)
    return inputs, signals


def _controller_params(cls: Any, params: Any, dt: float) -> Any:
    """``params`` as they are, or validated with the period ``dt`` unless they give ``T``."""
    return (
        params
        if isinstance(params, BaseModel)
        else cls.Params.model_validate({"T": dt, **(params or {})})
    )


def check_controller(
    cls: type[Controller],
    params: Any = None,
    *,
    name: str = "",
    dt: float = T,
    quick: bool = False,
) -> list[str]:
    """Check controller class ``cls``; the names of the rules it passed, in order.

    Args:
        params: its ``Params``, or a mapping of values for them (default: the defaults;
            ``T`` is ``dt`` unless given).
        name: what to call it in messages (default: the class name).
        quick: the short check of a first use (a batch of 4, a few periods).

    Raises:
        ContractError: the first rule broken, one line.
    """
    label = _label("controllers", cls, name)
    run_rules(label, [("contract", lambda: registry.check_contract("controllers", cls, name))])
    full, short = STEPS[bool(cls.batched)]
    steps, n = (short, QUICK_B) if quick else (full, B)
    glob = _Global()
    got: dict[Any, Any] = {}

    def loop(ids: np.ndarray) -> tuple[list, list]:
        return glob.watch("a run", closed_loop, cls, got["p"], ids, steps)

    def declarations() -> None:
        need(isinstance(cls.batched, bool), "batched must be a bool")
        need(all(s.kind in ("state", "counter") for s in cls.signal_specs), "kind: state|counter")
        _declared("controllers", cls, cls.signal_specs)
        drawn = [s for s in cls.signal_specs if s.record] + list(cls.plot_overlays)
        groups = {g for s in drawn for g in s.panels() if g}
        unused = {pn.group for pn in cls.panels} - groups
        need(not unused, f"panels no signal is drawn in: {sorted(unused)}")

    def build() -> None:
        got["p"] = _controller_params(cls, params, dt)
        got["a"] = loop(np.arange(n))

    def shapes() -> None:
        for u in got["a"][0]:
            need(np.issubdtype(u.dtype, np.floating), f"step() gave dtype {u.dtype}, not float")
            need(np.isfinite(u).all(), "step() gave a non-finite input")

    def signals() -> None:
        specs = cls.signal_specs
        names = [s.name for s in specs]
        for sig in got["a"][1]:
            missing = [s for s in names if s not in sig]
            need(not missing, f"signals() lacks the declared signal {_names(missing)}")
            extra = [s for s in sig if s not in names]
            need(not extra, f"signals() returns the undeclared signal {_names(extra)}")
            need(list(sig) == names, "signals() must follow the order of signal_specs")
            for s in specs:
                _shape(f"signal {s.name!r}", sig[s.name], (n, *s.shape))

    def counters() -> None:
        for s in (s for s in cls.signal_specs if s.kind == "counter"):
            series = np.stack([sig[s.name] for sig in got["a"][1]])
            need(
                np.issubdtype(series.dtype, np.integer) or np.all(series == np.round(series)),
                f"counter {s.name!r} is not a whole number",
            )
            need((np.diff(series, axis=0) >= 0).all(), f"counter {s.name!r} decreased")

    def mixing() -> None:
        for i in range(n) if quick else [PROBE]:
            alone = loop(np.array([i]))
            for batch, one in zip(_frames(got["a"]), _frames(alone), strict=True):
                _frames_equal(batch, one, *_alone(i, n))

    def determinism() -> None:
        for a, b in zip(_frames(got["a"]), _frames(loop(np.arange(n))), strict=True):
            _frames_equal(a, b, slice(None), "differs between two runs from the same inputs")

    rules: list[Rule] = [("declarations", declarations)]
    if not quick:
        rules.append(("unknown parameter", lambda: _unknown_parameter(cls.Params, {"T": dt})))
    rules += [
        ("runs", build),
        ("global RNG", glob.rule),
        ("input dtype and finiteness", shapes),
        ("declared signals", signals),
        ("counters", counters),
        ("no mixing", mixing),
    ]
    if not quick:
        rules.append(("determinism", determinism))
    return ["contract", *run_rules(label, rules)]


def _frames(loop: tuple[list, list]) -> tuple[list[dict], list[dict]]:
    """A closed loop's inputs and signals as per-period frames of named arrays."""
    return [{"u": u} for u in loop[0]], loop[1]


# --------------------------------------------------------------------------- plants


def plant_rollout(
    cls: type[Plant], params: Any, ids: np.ndarray, dt: float = T, periods: int = 5
) -> list[dict]:
    """Drive ``cls`` from ``starts()[ids]`` with fixed random inputs (per run id).

    Returns the pose, ``ok`` and the diagnostics after every period.
    """
    plant = call("from_params()", cls.from_params, params)
    call("reset()", plant.reset, starts()[ids])
    rng = np.random.default_rng(7)
    u_all = np.stack([rng.uniform(-0.3, 0.3, (B, periods)), rng.uniform(-1, 1, (B, periods))], -1)
    u_all = u_all[ids]
    out = []
    for k in range(periods):
        call("apply()", plant.apply, u_all[:, k], dt)
        diag = call("diagnostics", lambda: plant.diagnostics)
        out.append(
            {
                "pose": np.array(plant.pose, copy=True),
                "ok": np.array(plant.ok, copy=True),
                **{f"diag.{key}": np.array(v, copy=True) for key, v in diag.items()},
            }
        )
    return out


def check_plant(
    cls: type[Plant], params: Any = None, *, name: str = "", dt: float = T, quick: bool = False
) -> list[str]:
    """Check plant class ``cls``; the names of the rules it passed, in order.

    Args:
        params: its ``Params``, or a mapping of values for them (default: the defaults).
        name, dt, quick: as for :func:`check_controller`.

    Raises:
        ContractError: the first rule broken, one line.
    """
    label = _label("plants", cls, name)
    run_rules(label, [("contract", lambda: registry.check_contract("plants", cls, name))])
    n = min(QUICK_B if quick else B, cls.max_batch or B)  # a plant may cap its batch
    glob = _Global()
    got: dict[Any, Any] = {}

    def declarations() -> None:
        need(isinstance(cls.batched, bool), "batched must be a bool")
        unknown = cls.capabilities - set(CAPABILITIES)
        need(not unknown, f"unknown capabilities {sorted(unknown)}; known: {list(CAPABILITIES)}")
        _declared("plants", cls, cls.diagnostic_specs)

    def capabilities() -> None:
        for cap in sorted(cls.capabilities):
            for method in CAPABILITY_METHODS[cap]:
                need(
                    callable(getattr(cls, method, None)),
                    f"declares {cap!r} but has no method {method}()",
                )

    def build() -> None:
        model: Any = cls.Params
        got["p"] = params if isinstance(params, BaseModel) else model.model_validate(params or {})
        plant = call("from_params()", cls.from_params, got["p"])
        call("check_period()", plant.check_period, dt)

    def runs() -> None:
        got["a"] = glob.watch("a run", plant_rollout, cls, got["p"], np.arange(n), dt)

    def shapes() -> None:
        for f in got["a"]:
            _shape("pose", f["pose"], (n, 3))
            need(np.isfinite(f["pose"]).all(), "pose is not finite")
            need(np.all(np.abs(f["pose"][:, 2]) <= np.pi), "pose's θ is not wrapped to (−π, π]")
            need(np.shape(f["ok"]) == (n,) and f["ok"].all(), f"ok is not ({n},) all True")

    def diagnostics() -> None:
        specs = {s.name: s for s in cls.diagnostic_specs}
        for f in got["a"]:
            diag = {key.removeprefix("diag."): v for key, v in f.items() if key[:5] == "diag."}
            missing = sorted(set(specs) - set(diag))
            need(not missing, f"diagnostics lacks the declared diagnostic {_names(missing)}")
            extra = sorted(set(diag) - set(specs))
            need(not extra, f"diagnostics holds the undeclared diagnostic {_names(extra)}")
            for key, s in specs.items():
                _shape(f"diagnostic {key!r}", diag[key], (n, *s.shape))

    def mixing() -> None:
        for i in range(n) if quick else [min(PROBE, n - 1)]:
            alone = glob.watch("a run", plant_rollout, cls, got["p"], np.array([i]), dt)
            _frames_equal(got["a"], alone, *_alone(i, n))

    def determinism() -> None:
        again = plant_rollout(cls, got["p"], np.arange(n), dt)
        _frames_equal(got["a"], again, slice(None), "differs between two runs from the same inputs")

    def set_pose() -> None:
        plant = cls.from_params(got["p"])
        z0 = starts()[:n]
        plant.reset(z0)
        mask = np.arange(n) % 3 == 0
        target = z0 + np.array([0.2, -0.1, 0.4])
        target[:, 2] = np.angle(np.exp(1j * target[:, 2]))
        call("set_pose()", plant.set_pose, mask, target)
        pose = np.asarray(plant.pose)
        need(np.allclose(pose[mask], target[mask], 1e-7, 1e-6), "set_pose() missed the target")
        need(np.allclose(pose[~mask], z0[~mask], 1e-7, 1e-6), "set_pose() moved unmasked runs")

    rules: list[Rule] = [("declarations", declarations), ("capabilities", capabilities)]
    if not quick:
        rules.append(("unknown parameter", lambda: _unknown_parameter(cls.Params, {})))
    rules += [
        ("builds", build),
        ("runs", runs),
        ("global RNG", glob.rule),
        ("pose shape and finiteness", shapes),
        ("declared diagnostics", diagnostics),
        ("no mixing", mixing),
    ]
    if not quick:
        rules += [("determinism", determinism), ("set_pose", set_pose)]
    return ["contract", *run_rules(label, rules)]


# --------------------------------------------------------------------------- disturbances


def check_disturbance(
    cls: type[Disturbance],
    params: Any = None,
    *,
    name: str = "",
    dt: float = T,
    quick: bool = False,
) -> list[str]:
    """Check disturbance class ``cls``; the names of the rules it passed, in order.

    Its declarations always; with ``params`` (or defaults that validate) and unless
    ``quick``, a world disturbance also fires on a batch of 4 against each run alone,
    on the first built-in plant that has what it requires.

    Raises:
        ContractError: the first rule broken, one line.
    """
    label = _label("disturbances", cls, name)

    def stage() -> None:  # a world one fires itself; the sensor model applies a sensor one
        world = cls.stage == "world"
        of, base = (cls, WorldDisturbance) if world else (cls.Params, SensorFaultParams)
        need(issubclass(of, base), f"{of.__name__} must derive from {base.__name__} ({cls.stage})")

    def requires() -> None:
        unknown = cls.requires - set(CAPABILITIES)
        need(not unknown, f"requires unknown capabilities {sorted(unknown)}")
        need("at" in cls.Params.model_fields, "every disturbance fires at a run time 'at'")

    rules: list[Rule] = [
        ("contract", lambda: registry.check_contract("disturbances", cls, name)),
        ("stage", stage),
        ("requires", requires),
    ]
    if not quick:
        rules.append(("unknown parameter", lambda: _unknown_parameter(cls.Params, {})))
    passed = run_rules(label, rules)
    if quick or cls.stage != "world":
        return passed
    try:
        p = params if isinstance(params, BaseModel) else cls.Params.model_validate(params or {})
    except ValidationError:
        return [*passed, "fires: skipped (its Params need values: pass params)"]
    return [*passed, *run_rules(label, _firing_rules(cls, p, dt))]


def _firing_rules(cls: Any, params: Any, dt: float) -> list[Rule]:
    """Fire on a batch of :data:`QUICK_B` and on each run alone: no mixing, no global RNG."""
    plant_cls = next(
        c
        for c in (registry.get("plants", nm) for nm in ("unicycle", "mujoco"))
        if cls.requires <= c.capabilities
    )
    glob = _Global()
    got: dict[Any, Any] = {}

    def fire(ids: np.ndarray) -> list[dict]:
        d = call("the constructor", cls, params, dt)
        plant = plant_cls.from_params(plant_cls.Params())
        plant.reset(starts()[ids])
        n, k0 = len(ids), d.k0
        rngs = [np.random.default_rng([99, int(i)]) for i in ids]
        ctx = WorldContext(k0, k0 * dt, dt, plant, np.zeros((n, 3)), rngs)
        call("fire()", d.fire, ctx, np.arange(n))
        plant.apply(np.zeros((n, 2)), dt)
        call("tick()", d.tick, ctx)
        need(np.shape(ctx.goal) == (n, 3), f"fire() left a goal of shape {np.shape(ctx.goal)}")
        events = ctx.events
        need(
            all(isinstance(t, str) and 0 <= i < n for i, t in events),
            "ctx.events must be (batch row, text) pairs",
        )
        got["events", n] = [[t for j, t in events if j == i] for i in range(n)]
        return [{"pose": np.array(plant.pose), "goal": ctx.goal}]

    def runs() -> None:
        got["a"] = glob.watch("fire()", fire, np.arange(QUICK_B))
        text = call("describe()", cls(params, dt).describe)
        need(isinstance(text, str), "describe() must return a str")

    def mixing() -> None:
        for i in range(QUICK_B):
            alone = glob.watch("fire()", fire, np.array([i]))
            _frames_equal(got["a"], alone, *_alone(i, QUICK_B))
            need(
                got["events", QUICK_B][i] == got["events", 1][0], f"events {_alone(i, QUICK_B)[1]}"
            )

    return [("fires", runs), ("global RNG", glob.rule), ("no mixing", mixing)]


# --------------------------------------------------------------------------- by name


def check(type_name: str) -> tuple[str, list[str]]:
    """The full check of what a scenario's ``type: type_name`` names, of any kind.

    Returns its label and the rules passed. Raises :class:`registry.ComponentError` for a
    name that resolves to nothing, :class:`ContractError` for a broken rule.
    """
    kinds = [k for k in registry.KINDS if type_name in registry.names(k)]
    if not kinds and ":" not in type_name:
        raise registry.ComponentError(
            f"unknown component {type_name!r}: no registered name, "
            "nor a dotted path package.module:Class"
        )
    kind: Any = kinds[0] if kinds else None
    if kind is not None:
        cls: Any = registry.get(kind, type_name)
    else:  # a dotted path: its base class says its kind
        cls = registry._load(type_name, "component", type_name)
        kind = next((k for k, base in BASES.items() if issubclass(cls, base)), None)
        if kind is None:
            raise ContractError(
                f"component {type_name!r}: derives from none of Controller, "
                "Plant or Disturbance (see docs/extending.md)"
            )
    return _label(kind, cls, type_name), CHECKS[kind](cls, name=type_name)


BASES: dict[str, type] = {"controllers": Controller, "plants": Plant, "disturbances": Disturbance}
CHECKS: dict[str, Callable[..., list[str]]] = {
    "controllers": check_controller,
    "plants": check_plant,
    "disturbances": check_disturbance,
}

#: The classes that passed a first-use check in this process.
_CHECKED: set[type] = set()


def first_use(scenario: Any) -> None:
    """The quick check of every component ``scenario`` uses that haic-mj does not ship.

    Each class once per process, with the parameters and period of the first variant that
    uses it; shipped components (classes under ``haic_mj.``) are not checked.

    Raises:
        ContractError: the first rule broken, one line naming the component.
    """
    dt = scenario.model.dt
    for v in scenario.variants:
        uses: list[tuple[Any, str, Any]] = [
            ("controllers", v.controller, v.params),
            ("plants", v.plant.type, v.plant),
        ]
        uses += [("disturbances", d.type, None) for d in v.disturbances]
        for kind, name, params in uses:
            cls = registry.get(kind, name)
            if cls in _CHECKED or cls.__module__.split(".")[0] == "haic_mj":
                continue
            CHECKS[kind](cls, params, name=name, dt=dt, quick=True)
            _CHECKED.add(cls)
