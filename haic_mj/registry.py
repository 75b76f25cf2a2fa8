"""One registry for every component: controllers, plants and disturbances.

A scenario names a component by its ``type``, which is one of

1. a registered name — the built-ins below, or anything registered with :func:`register`;
2. the name of an entry point in the group ``haic_mj.controllers``, ``haic_mj.plants`` or
   ``haic_mj.disturbances`` of an installed distribution (a plugin package);
3. a dotted path ``package.module:Class`` to a class importable from the current
   interpreter (a file beside a notebook, a package under development).

The built-ins are registered here by dotted path, exactly as outside code registers its
own, and imported only when a scenario names them: a HAIC scenario never imports CasADi
(MPC) and a unicycle scenario never imports MuJoCo.

What a component class must provide is checked by :func:`check_contract` when it is first
resolved; docs/extending.md says it in prose. Errors are :class:`ComponentError`, one line
without the file position; the scenario loader adds file, line and key.
"""

from __future__ import annotations

import functools
import importlib
import importlib.metadata
from typing import TYPE_CHECKING, Any, Literal, overload

from pydantic import BaseModel, ValidationError, create_model

from haic_mj.controllers.base import Controller
from haic_mj.params import ControllerParams, ParamError
from haic_mj.plants.base import Plant
from haic_mj.signals import SignalSpec

if TYPE_CHECKING:
    from typing import TypeAlias

    from haic_mj.disturbances.base import Disturbance

    #: A component class of a kind not known statically (:func:`get` with a ``Kind``).
    ComponentClass: TypeAlias = type[Controller] | type[Plant] | type[Disturbance]

Kind = Literal["controllers", "plants", "disturbances"]
KINDS: tuple[Kind, ...] = ("controllers", "plants", "disturbances")
#: Entry-point group of each kind.
GROUPS: dict[str, str] = {k: f"haic_mj.{k}" for k in KINDS}
#: Singular noun of each kind, for messages.
NOUN: dict[str, str] = {k: k.removesuffix("s") for k in KINDS}


class ComponentError(ValueError):
    """A component that cannot be found, imported or used; ``str(err)`` is one line."""


#: kind -> name -> a class, or its dotted path (imported on first use).
_REGISTERED: dict[str, dict[str, Any]] = {k: {} for k in KINDS}
_RESOLVED: dict[tuple[str, str], type] = {}


def register(kind: Kind, name: str, target: str | type) -> None:
    """Make ``target`` (a class or ``"package.module:Class"``) available as ``type: name``.

    Raises:
        ComponentError: for an unknown kind, a name with ``:`` in it, or a name already
            registered to something else.
    """
    if kind not in _REGISTERED:
        raise ComponentError(f"unknown component kind {kind!r}; allowed: {', '.join(KINDS)}")
    if not name or ":" in name:
        raise ComponentError(f"{NOUN[kind]} name {name!r}: must be non-empty without ':'")
    old = _REGISTERED[kind].get(name)
    if old is not None and old != target:
        raise ComponentError(f"{NOUN[kind]} {name!r} is already registered ({_target(old)})")
    _REGISTERED[kind][name] = target
    _RESOLVED.pop((kind, name), None)


def _target(t: Any) -> str:
    return t if isinstance(t, str) else f"{t.__module__}:{t.__qualname__}"


def _entry_points(kind: str) -> dict[str, importlib.metadata.EntryPoint]:
    eps = importlib.metadata.entry_points(group=GROUPS[kind])
    return {ep.name: ep for ep in eps}


def names(kind: Kind) -> list[str]:
    """Every name ``type:`` accepts without a dotted path: registered, then entry points."""
    own = list(_REGISTERED[kind])
    return own + sorted(n for n in _entry_points(kind) if n not in _REGISTERED[kind])


def is_builtin(kind: Kind, name: str) -> bool:
    """True for a component haic-mj itself registers (its target is under ``haic_mj.``)."""
    target = _REGISTERED[kind].get(name)
    return target is not None and _target(target).startswith("haic_mj.")


def source(kind: Kind, name: str) -> str:
    """Where ``name`` comes from: ``built-in``, ``entry point (<dist>)`` or ``dotted path``."""
    if name in _REGISTERED[kind]:
        target = _target(_REGISTERED[kind][name])
        return "built-in" if is_builtin(kind, name) else f"registered ({target})"
    ep = _entry_points(kind).get(name)
    if ep is not None:
        dist = ep.dist.name if ep.dist is not None else "?"
        return f"entry point ({dist})"
    return "dotted path"


@overload
def get(kind: Literal["controllers"], name: str) -> type[Controller]: ...
@overload
def get(kind: Literal["plants"], name: str) -> type[Plant]: ...
@overload
def get(kind: Literal["disturbances"], name: str) -> type[Disturbance]: ...
@overload
def get(kind: Kind, name: str) -> ComponentClass: ...


def get(kind: Kind, name: str) -> Any:
    """The component class ``type: name`` stands for, imported and checked.

    Raises:
        ComponentError: unknown name, a dotted path that does not import, or a class that
            does not meet the contract of its kind.
    """
    key = (kind, name)
    if key in _RESOLVED:
        return _RESOLVED[key]
    noun = NOUN[kind]
    if name in _REGISTERED[kind]:
        cls = _load(_REGISTERED[kind][name], noun, name)
    elif ":" in name:  # a dotted path package.module:Class
        cls = _load(name, noun, name)
    else:
        ep = _entry_points(kind).get(name)
        if ep is None:
            allowed = ", ".join(names(kind))
            raise ComponentError(
                f"unknown {noun} {name!r}; allowed: {allowed}, or a dotted path "
                f"'package.module:Class'"
            )
        try:
            cls = ep.load()
        except Exception as err:  # a plugin's import error is the user's to see, in one line
            raise ComponentError(
                f"{noun} {name!r}: entry point {ep.value} does not import "
                f"({type(err).__name__}: {_first_line(err)})"
            ) from None
    check_contract(kind, cls, name)
    _RESOLVED[key] = cls
    return cls


def _first_line(err: BaseException) -> str:
    text = str(err).strip()
    return text.splitlines()[0] if text else ""


def _load(target: Any, noun: str, name: str) -> type:
    if not isinstance(target, str):
        return target
    module, sep, attr = target.partition(":")
    if not sep or not module or not attr:
        raise ComponentError(f"{noun} {name!r}: a dotted path needs the form package.module:Class")
    try:
        obj: Any = importlib.import_module(module)
    except Exception as err:
        raise ComponentError(
            f"{noun} {name!r}: cannot import module {module!r} "
            f"({type(err).__name__}: {_first_line(err)})"
        ) from None
    for part in attr.split("."):
        if not hasattr(obj, part):
            raise ComponentError(f"{noun} {name!r}: module {module!r} has no attribute {attr!r}")
        obj = getattr(obj, part)
    if not isinstance(obj, type):
        raise ComponentError(f"{noun} {name!r}: {target} is not a class")
    return obj


# --------------------------------------------------------------------------- contracts

#: What each kind must define: attribute -> what it must be (for the error message).
_REQUIRED: dict[str, dict[str, str]] = {
    "controllers": {
        "Params": "its parameter model, a subclass of haic_mj.params.ControllerParams",
        "batched": "a bool: computes a whole batch with array operations",
        "signal_specs": "a tuple of haic_mj.signals.SignalSpec",
        "reset": "a method reset(obs)",
        "step": "a method step(obs) -> u",
        "signals": "a method signals() -> dict of arrays",
    },
    "plants": {
        "Params": "its parameter model (a pydantic model)",
        "from_params": "a classmethod from_params(params) -> plant",
        "batched": "a bool: steps a whole batch with array operations",
        "capabilities": "a frozenset of the physical disturbances it supports",
        "diagnostic_specs": "a tuple of haic_mj.signals.SignalSpec",
        "reset": "a method reset(pose0)",
        "apply": "a method apply(u, T) (optionally apply(u, T, active=None))",
        "set_pose": "a method set_pose(mask, pose)",
    },
    "disturbances": {
        "Params": "its parameter model (a pydantic model)",
        "requires": "a frozenset of the plant capabilities it needs",
        "stage": "'world' (acts on the plant before a period) or 'sensor' (on the observation)",
    },
}


#: The base class a kind's components must subclass (its optional attributes' defaults).
_BASES: dict[str, type] = {"controllers": Controller, "plants": Plant}


def check_contract(kind: str, cls: Any, name: str = "") -> None:
    """Raise :class:`ComponentError` naming the first thing ``cls`` lacks for its kind.

    A controller must also subclass :class:`~haic_mj.controllers.base.Controller` (the
    defaults of its optional attributes) with ``Params`` a
    :class:`~haic_mj.params.ControllerParams`, and a plant
    :class:`~haic_mj.plants.base.Plant`; that is checked after the attributes, so a class
    that has none is told which one it lacks first.
    """
    noun = NOUN[kind]
    label = f"{noun} {name or cls.__name__!r}"
    for attr, what in _REQUIRED[kind].items():
        if not hasattr(cls, attr):
            raise ComponentError(_lacks(label, cls, noun, attr, what))
    base = _BASES.get(kind)
    if base is not None and not issubclass(cls, base):
        raise ComponentError(
            f"{label}: {_target(cls)} does not meet the {noun} contract: it does not "
            f"subclass {base.__module__}.{base.__name__} (see docs/extending.md)"
        )
    if kind == "controllers":
        abstract = sorted(cls.__abstractmethods__)  # methods the base only declares
        if abstract:
            raise ComponentError(
                _lacks(label, cls, noun, abstract[0], _REQUIRED[kind][abstract[0]])
            )
        if not (isinstance(cls.Params, type) and issubclass(cls.Params, ControllerParams)):
            raise ComponentError(f"{label}: Params must be a subclass of ControllerParams")
    for attr in ("signal_specs", "diagnostic_specs"):
        if attr in _REQUIRED[kind] and not all(
            isinstance(s, SignalSpec) for s in getattr(cls, attr)
        ):
            raise ComponentError(f"{label}: {attr} must be a tuple of SignalSpec")
    for attr in ("capabilities", "requires"):
        if attr in _REQUIRED[kind] and not isinstance(getattr(cls, attr), frozenset):
            raise ComponentError(f"{label}: {attr} must be a frozenset of names")
    if kind == "disturbances" and cls.stage not in ("world", "sensor"):
        raise ComponentError(f"{label}: stage must be 'world' or 'sensor', got {cls.stage!r}")


def _lacks(label: str, cls: type, noun: str, attr: str, what: str) -> str:
    return (
        f"{label}: {_target(cls)} does not meet the {noun} contract: it has no "
        f"{attr!r} ({what}; see docs/extending.md)"
    )


@functools.cache
def typed_params(kind: Kind, name: str) -> type[BaseModel]:
    """A component's parameter model with its ``type: name`` tag, as the schema holds it.

    The component declares its parameters without the tag (``Kidnap.Params``); the
    scenario's discriminated unions need it, so it is added here, once per name.

    Raises:
        ComponentError: unknown name, an import error, or a broken contract.
    """
    base = get(kind, name).Params
    tag: Any = Literal[name]  # a type made at run time: mypy >= 2 refuses the bare form here
    return create_model(base.__name__, __base__=base, __module__=base.__module__, type=(tag, ...))


# --------------------------------------------------------------------------- controllers


def controller_class(name: str) -> type[Controller]:
    """The class a scenario's controller ``type`` names (built-in, entry point, dotted path)."""
    return get("controllers", name)


def controller_params(name: str, values: dict[str, Any], dt: float) -> ControllerParams:
    """Validate ``values`` into the params model of controller ``name``.

    The control period ``T`` is the scenario's ``dt`` and cannot be set per controller,
    so controller and runner can never disagree about it.

    Raises:
        ParamError: naming the bad key (as data and in its text) and what is allowed.
    """
    params_cls = controller_class(name).Params
    if "T" in values:
        raise ParamError("T", "the control period is the scenario's 'dt', not a controller key")
    try:
        return params_cls.model_validate({**values, "T": float(dt)})
    except ValidationError as err:
        raise ParamError.first(err, params_cls) from None


def make_controller(name: str, params: Any) -> Controller:
    """Instantiate controller ``name`` (any name the registry resolves) with its ``params``."""
    return controller_class(name)(params)


# --------------------------------------------------------------------------- built-ins

for _name, _target_path in (
    ("aic", "haic_mj.controllers.aic:AIC"),
    ("haic", "haic_mj.controllers.haic:HAIC"),
    ("robust_haic", "haic_mj.controllers.haic:RobustHAIC"),
    ("mpc", "haic_mj.controllers.mpc:MPC"),
    ("mpc_deployable", "haic_mj.controllers.mpc_deployable:MPCDeployable"),
    ("polar", "haic_mj.controllers.polar:Polar"),
    ("policy", "haic_mj.controllers.policy:Policy"),
):
    register("controllers", _name, _target_path)
for _name, _target_path in (
    ("unicycle", "haic_mj.plants.unicycle:Unicycle"),
    ("mujoco", "haic_mj.plants.mujoco:MujocoRobot"),
):
    register("plants", _name, _target_path)
for _name, _target_path in (
    ("kidnap", "haic_mj.disturbances.kidnap:Kidnap"),
    ("push", "haic_mj.disturbances.push:Push"),
    ("goal_change", "haic_mj.disturbances.goal_change:GoalChange"),
    ("friction", "haic_mj.disturbances.friction:Friction"),
    ("drivetrain", "haic_mj.disturbances.drivetrain:Drivetrain"),
    ("caster", "haic_mj.disturbances.caster:Caster"),
    ("sensor", "haic_mj.sensors.faults:SensorFault"),
):
    register("disturbances", _name, _target_path)
