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
without the file position; the scenario loader adds file, line and key. A plugin that does
not import, or whose name two installed distributions claim, is an error only where it is
named.

Worker processes are spawned: each imports the main module again and knows only the
components registered on import. :func:`spawn_problem` says, before they start, when the
main module would run the scenario again in each of them (no ``__main__`` guard), or when
a component the scenario names was registered in this process only.
"""

from __future__ import annotations

import ast
import functools
import importlib
import importlib.metadata
import inspect
import sys
from collections.abc import Iterable
from pathlib import Path
from types import ModuleType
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
#: ``(kind, name)`` of the registrations a spawned worker process does not make again.
_PARENT_ONLY: set[tuple[str, str]] = set()


def register(kind: Kind, name: str, target: str | type) -> None:
    """Make ``target`` (a class or ``"package.module:Class"``) available as ``type: name``.

    Made at the top level of an importable module (or of the main script, outside its
    ``if __name__ == "__main__":`` block), it is made again in every worker process;
    anywhere else it lives in this process only, and a run with workers refuses it.

    Raises:
        ComponentError: for an unknown kind, a name with ``:`` in it, or a name already
            registered to something else.
    """
    _add(kind, name, target)
    if _unguarded_main_line() is None:
        _PARENT_ONLY.add((kind, name))
    else:
        _PARENT_ONLY.discard((kind, name))


def _add(kind: Kind, name: str, target: str | type) -> None:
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


def _entry_points(kind: str) -> dict[str, list[importlib.metadata.EntryPoint]]:
    """Each entry-point name of the kind's group, with every installed claim to it (read
    from the distributions' metadata: nothing is imported)."""
    out: dict[str, list[importlib.metadata.EntryPoint]] = {}
    for ep in importlib.metadata.entry_points(group=GROUPS[kind]):
        out.setdefault(ep.name, []).append(ep)
    return out


def _dist(ep: importlib.metadata.EntryPoint) -> str:
    return ep.dist.name if ep.dist is not None else "?"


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
    claims = _entry_points(kind).get(name)
    if claims is not None:
        return f"entry point ({', '.join(sorted({_dist(ep) for ep in claims}))})"
    return "dotted path"


def hidden(kind: Kind, name: str) -> list[str]:
    """The installed entry points that claim ``name`` although it is registered here (a
    built-in's name): the registered one wins, so each is reached only by its dotted path
    (``type: package.module:Class``); ``"<dist> (<value>)"`` for each."""
    if name not in _REGISTERED[kind]:
        return []
    return sorted(f"{_dist(ep)} ({ep.value})" for ep in _entry_points(kind).get(name, []))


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
        claims = _entry_points(kind).get(name)
        if claims is None:
            allowed = ", ".join(names(kind))
            raise ComponentError(
                f"unknown {noun} {name!r}; allowed: {allowed}, or a dotted path "
                f"'package.module:Class'"
            )
        cls = _load_entry_point(claims, noun, name)
    check_contract(kind, cls, name)
    _RESOLVED[key] = cls
    return cls


def _first_line(err: BaseException) -> str:
    text = str(err).strip()
    return text.splitlines()[0] if text else ""


def _load_entry_point(claims: list[importlib.metadata.EntryPoint], noun: str, name: str) -> type:
    """The class of the one distribution that claims ``name``; two claims are an error,
    since which one would win depends on the order of ``sys.path``."""
    dists = {_dist(ep): ep.value for ep in claims}
    if len(dists) > 1:
        both = " and ".join(f"{d!r} ({v})" for d, v in sorted(dists.items()))
        raise ComponentError(
            f"{noun} {name!r}: entry point claimed by {len(dists)} installed distributions, "
            f"{both}; uninstall one, or name the class by its dotted path"
        )
    ep = claims[0]
    try:
        obj = ep.load()
    except Exception as err:  # a plugin's import error is the user's to see, in one line
        raise ComponentError(
            f"{noun} {name!r}: entry point {ep.value} does not import "
            f"({type(err).__name__}: {_first_line(err)})"
        ) from None
    if not isinstance(obj, type):
        raise ComponentError(f"{noun} {name!r}: entry point {ep.value} is not a class")
    return obj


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
        _check_period_field(label, cls.Params)
    elif not (isinstance(cls.Params, type) and issubclass(cls.Params, BaseModel)):
        raise ComponentError(f"{label}: Params must be a pydantic model class")
    for attr in ("signal_specs", "diagnostic_specs"):
        if attr in _REQUIRED[kind] and not _is_specs(getattr(cls, attr)):
            raise ComponentError(f"{label}: {attr} must be a tuple of SignalSpec")
    for attr in ("capabilities", "requires"):
        if attr in _REQUIRED[kind] and not isinstance(getattr(cls, attr), frozenset):
            raise ComponentError(f"{label}: {attr} must be a frozenset of names")
    if kind == "disturbances" and cls.stage not in ("world", "sensor"):
        raise ComponentError(f"{label}: stage must be 'world' or 'sensor', got {cls.stage!r}")


def _is_specs(value: Any) -> bool:
    return isinstance(value, tuple) and all(isinstance(s, SignalSpec) for s in value)


def _check_period_field(label: str, params: Any) -> None:
    """A controller's ``Params`` carries ``T``, the control period, from ControllerParams:
    the scenario's ``dt`` sets it, so controller and runner never disagree about it."""
    why = "the control period, which the scenario's dt sets"
    if not (isinstance(params, type) and issubclass(params, ControllerParams)):
        raise ComponentError(
            f"{label}: Params must be a subclass of haic_mj.params.ControllerParams, which "
            f"brings the required field T ({why})"
        )
    if "T" not in params.model_fields:
        raise ComponentError(
            f"{label}: Params has no field T, which is required ({why}); keep the T that "
            f"haic_mj.params.ControllerParams brings"
        )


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


# --------------------------------------------------------------------------- workers


def spawn_problem(components: Iterable[tuple[str, str]]) -> str | None:
    """Why worker processes spawned now could not run a scenario of these ``(kind, name)``
    components, in one line with the fix; None when they can.

    A spawned worker imports the main module again: with the run outside an
    ``if __name__ == "__main__":`` block it would start the run again (and die, as Python
    forbids it), and it knows only the components registered on import.
    """
    where = _unguarded_main_line()
    if where is not None:
        return (
            f"{where}: a run with worker processes imports this script again in each, which "
            f"would start the run again: call it under 'if __name__ == \"__main__\":' (or "
            f"run with workers=1)"
        )
    for kind, name in components:
        if (kind, name) in _PARENT_ONLY:
            return (
                f"{NOUN[kind]} {name!r} is registered in this process only (register() "
                f"under 'if __name__ == \"__main__\":' or in a function), so worker processes "
                f"do not know it: register it at the top level of an importable module, "
                f"declare it as an entry point, or run with workers=1"
            )
    return None


def _unguarded_main_line() -> str | None:
    """``file:line`` of the main module's top-level statement now running when a spawned
    worker would run it again: it is outside an ``if __name__ == "__main__":`` block, in a
    main module that workers import again (a script, ``python -m package.module``; not a
    package's ``__main__``, an interactive session, a notebook). None otherwise."""
    main = sys.modules.get("__main__")
    if main is None or not _reimported(main):
        return None
    frame = inspect.currentframe()
    while frame is not None and not (
        frame.f_globals is vars(main) and frame.f_code.co_name == "<module>"
    ):
        frame = frame.f_back
    if frame is None:
        return None
    path, line = frame.f_code.co_filename, frame.f_lineno
    try:
        body = ast.parse(Path(path).read_text()).body
    except (OSError, SyntaxError, ValueError):  # no source to read: assume it is guarded
        return None
    stmt = next((s for s in body if s.lineno <= line <= (s.end_lineno or s.lineno)), None)
    return None if stmt is None or _is_main_guard(stmt) else f"{path}:{line}"


def _reimported(main: ModuleType) -> bool:
    """Whether a spawned process runs ``main`` again (as multiprocessing.spawn decides)."""
    spec = main.__spec__
    if spec is not None:
        return not (spec.name == "__main__" or spec.name.endswith(".__main__"))
    file = vars(main).get("__file__")
    return file is not None and Path(file).stem != "ipython"


def _is_main_guard(stmt: ast.stmt) -> bool:
    """``if __name__ == "__main__":`` (either way round)."""
    if not (isinstance(stmt, ast.If) and isinstance(stmt.test, ast.Compare)):
        return False
    test = stmt.test
    sides = [test.left, *test.comparators]
    names = {s.id for s in sides if isinstance(s, ast.Name)}
    values = {s.value for s in sides if isinstance(s, ast.Constant)}
    one_eq = len(test.ops) == 1 and isinstance(test.ops[0], ast.Eq)
    return one_eq and names == {"__name__"} and values == {"__main__"}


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
    _add("controllers", _name, _target_path)
for _name, _target_path in (
    ("unicycle", "haic_mj.plants.unicycle:Unicycle"),
    ("mujoco", "haic_mj.plants.mujoco:MujocoRobot"),
):
    _add("plants", _name, _target_path)
for _name, _target_path in (
    ("kidnap", "haic_mj.disturbances.kidnap:Kidnap"),
    ("push", "haic_mj.disturbances.push:Push"),
    ("goal_change", "haic_mj.disturbances.goal_change:GoalChange"),
    ("friction", "haic_mj.disturbances.friction:Friction"),
    ("drivetrain", "haic_mj.disturbances.drivetrain:Drivetrain"),
    ("caster", "haic_mj.disturbances.caster:Caster"),
    ("sensor", "haic_mj.sensors.faults:SensorFault"),
):
    _add("disturbances", _name, _target_path)
