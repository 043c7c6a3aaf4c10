"""One registry for every swappable stage implementation and every plain config section.

``@register(kind, name, params=Model)`` records an implementation together with its pydantic
parameter model; ``register_section(name, Model)`` records a plain section (``robot``, ``replay`` ...).
The same tables feed Hydra's config groups (``lfd.composition``) and the validation of the composed config
(``lfd.config``), so registering is all it takes to make ``filter=NAME`` selectable.

The built-ins are the modules of ``BUILTIN_MODULES`` (the one list; ``load_builtins`` imports them).
Where an implementation comes from (its ``origin``) is read from the module that defines it: lfd's
own and any in-process code are built-in, a plugin file's module names its file, a module of an
installed ``lfd.plugins`` entry point names that entry point.

Each kind has an interface (``INTERFACES``, defined in ``lfd.kinds``): the methods the pipeline calls on it. A class
missing one is refused when it registers, with one line naming it, so a plugin fails before anything runs.

Implementations are constructed with ``build(kind, section)``: the validated parameter model is
handed to the registered class (or factory) as its only argument.
"""

from __future__ import annotations

import importlib
import importlib.metadata
import importlib.util
import inspect
import pickle
import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, ValidationError, create_model

from lfd import plugin_checks
from lfd.errors import ConfigError
from lfd.kinds import INTERFACES as INTERFACES  # documented here (docs/plugins.md)
from lfd.kinds import KINDS, PARAMS_BASES, required_methods
from lfd.validation import format_validation_error

ENTRY_POINT_GROUP = "lfd.plugins"
DEFAULT_PLUGIN_DIR = "plugins"  # the config's default plugin_dirs (GlobalConfig); may be missing without an error
PLUGIN_MODULE_PREFIX = "lfd_plugin_"  # the module name a plugin file is imported under
PLUGIN_FILE_ATTR = "__lfd_plugin_file__"  # the plugin file as the config names it, on its module
# The modules whose import registers the built-in implementations and config sections (the one list).
BUILTIN_MODULES = (
    "lfd.control.controllers",
    "lfd.control.variable_impedance",
    "lfd.control.adaptation",
    "lfd.control.wrench_servo",
    "lfd.control.rim_recovery",
    "lfd.control.search",
    "lfd.calibration.methods",
    "lfd.sim.config",
    "lfd.world.task",
    "lfd.world.tasks.box_in_box",
    "lfd.world.tasks.peg_in_hole",
    "lfd.world.tasks.file_task",
    "lfd.world.robot_error",
    "lfd.world.ft_sensor",
    "lfd.world.markers",
    "lfd.synth.demos",
    "lfd.analysis.report",
    "lfd.kinematics.robots",
    "lfd.kinematics.costs",
    "lfd.kinematics.pmp",
    "lfd.placement.optimisers",
    "lfd.stats.regressors",
    "lfd.stats.primitive_regressors",
    "lfd.stats.tpgmm",
    "lfd.stats.oracle",
    "lfd.mocap.filters",
    "lfd.mocap.readers.sources",
)


class Params(BaseModel):
    """Base of every parameter model (nested ones too): unknown keys are errors, and so are nan and
    inf, which no physical setting means (they would surface as a traceback deep in a stage)."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)


@dataclass(frozen=True)
class Entry:
    kind: str
    name: str
    impl: Callable[..., Any]
    params: type[BaseModel]  # the user's model plus a ``name: Literal[name]`` discriminator
    origin: str  # "builtin", "entry point <dist>", or the plugin file
    file: str | None = None  # the source file of a plugin's implementation (None: built-in)


class PluginError(ConfigError):
    """A plugin that cannot be used (already a one-line message naming it)."""


_REGISTRY: dict[str, dict[str, Entry]] = {k: {} for k in KINDS}
_SECTIONS: dict[str, type[BaseModel]] = {}  # plain config sections: name -> model
_SEARCHED: list[str] = []  # where discovery looked, for error messages


def _missing(kind: str, obj: Any) -> list[str]:
    """The interface methods ``obj`` (a class or an instance) does not define."""
    cls = obj if inspect.isclass(obj) else type(obj)
    return [m for m in required_methods(kind) if not any(m in vars(k) for k in cls.__mro__ if k is not object)]


def _origin(impl) -> str:
    """``builtin``, the plugin file, or ``entry point <value>``: read from the module defining ``impl``."""
    mod = getattr(impl, "__module__", None) or ""
    if mod == "lfd" or mod.startswith("lfd."):
        return "builtin"
    if mod.startswith(PLUGIN_MODULE_PREFIX):
        return str(getattr(sys.modules.get(mod), PLUGIN_FILE_ATTR, mod))
    top = mod.split(".")[0]
    for ep in importlib.metadata.entry_points(group=ENTRY_POINT_GROUP):
        if ep.module.split(".")[0] == top:
            return f"entry point {ep.value}"
    return "builtin"  # registered in-process (a notebook, a test)


def _where(impl) -> str:
    origin = _origin(impl)
    if origin != "builtin":
        return origin
    try:
        return inspect.getsourcefile(impl) or impl.__module__
    except (TypeError, OSError):  # defined in a REPL or ``python -c``
        return getattr(impl, "__module__", "?")


def _source_file(impl) -> str | None:
    try:
        return inspect.getsourcefile(impl)
    except (TypeError, OSError):
        return None


def plugin_entries() -> list[Entry]:
    """Every registered implementation that is not built-in."""
    return [e for kind in _REGISTRY.values() for e in kind.values() if e.origin != "builtin"]


def _interface_error(kind: str, name: str, impl, missing: list[str], where: str) -> PluginError:
    want = ", ".join(required_methods(kind))
    return PluginError(
        f"plugin {where}: {kind} {name!r} ({getattr(impl, '__qualname__', impl)}) lacks "
        f"{', '.join(missing)}; a {kind} implements {want}"
    )


def params_base(kind: str) -> type[BaseModel]:
    """The model a ``kind``'s parameters must extend (``lfd.kinds.PARAMS_BASES``, else ``Params``)."""
    if kind not in PARAMS_BASES:
        return Params
    mod, cls = PARAMS_BASES[kind][0].split(":")
    return getattr(importlib.import_module(mod), cls)


def _params_error(kind: str, name: str, impl, params, where: str) -> PluginError | None:
    base = params_base(kind)
    if inspect.isclass(params) and issubclass(params, base):
        return None
    got = getattr(params, "__qualname__", repr(params))
    why = f" ({PARAMS_BASES[kind][1]})" if kind in PARAMS_BASES else " (unknown keys and nan refused)"
    return PluginError(
        f"plugin {where}: {kind} {name!r} ({getattr(impl, '__qualname__', impl)}): its params {got} "
        f"must extend {base.__module__}.{base.__qualname__}{why}"
    )


def register(kind: str, name: str, params: type[BaseModel] = Params):
    """Class/function decorator registering an implementation of ``kind`` under ``name``.

    A class is checked against the kind's interface here, and ``params`` against the kind's base
    (``params_base``); what a factory function returns is checked when it is built.
    """
    if kind not in _REGISTRY:
        raise ValueError(f"unknown registry kind {kind!r}; kinds are {', '.join(KINDS)}")

    def deco(impl):
        if inspect.isclass(impl) and (missing := _missing(kind, impl)):
            raise _interface_error(kind, name, impl, missing, _where(impl))
        if (bad := _params_error(kind, name, impl, params, _where(impl))) is not None:
            raise bad
        model = create_model(
            f"{kind}.{name}",
            __base__=params,
            name=(Literal[name], name),  # type: ignore[valid-type]
        )
        origin = _origin(impl)
        model.__reduce__ = _reduce_params  # picklable although made here: a worker gets the typed section
        old = _REGISTRY[kind].get(name)
        file = None if origin == "builtin" else _source_file(impl)
        # the same name from anywhere else (a copied __qualname__ too) would replace it and share its cache hash
        if old is not None and (
            old.impl.__qualname__ != impl.__qualname__ or old.origin != origin or old.file != file or _IMPORTING
        ):  # a plugin file being imported replaces nothing, whatever it claims to be
            who = "a built-in" if old.origin == "builtin" else old.origin
            raise ValueError(f"{kind} {name!r} registered twice: {who} and {origin}; give yours another name")
        _REGISTRY[kind][name] = Entry(kind, name, impl, model, origin, file)
        return impl

    return deco


def _reduce_params(section: BaseModel):
    """Pickle a validated section of a registered kind by (kind, name, plugin file) and its state: the
    class ``register`` made is not importable, so unpickling (a spawned replay worker) looks it up in
    the registry, loading the built-ins or the plugin file first; the state is set as it was
    validated, not validated again."""
    entry = next((e for k in _REGISTRY.values() for e in k.values() if e.params is type(section)), None)
    if entry is None:  # its registration was undone (a test's isolated registry): no name to send it by
        raise pickle.PicklingError(f"{type(section).__name__}: a section whose kind and name are no longer registered")
    return (
        _registered_section,
        (entry.kind, entry.name, entry.file if entry.origin != "builtin" else None),
        section.__getstate__(),
    )


def _registered_section(kind: str, name: str, plugin_file: str | None) -> BaseModel:
    """An empty instance of the registered params model of (kind, name), for pickle to set the state of."""
    load_builtins()
    if plugin_file is not None and name not in _REGISTRY[kind]:
        _load_file(Path(plugin_file))
    model = get(kind, name).params
    return model.__new__(model)


def register_section(name: str, model: type[BaseModel]) -> type[BaseModel]:
    """Register a plain (non-kind) config section, e.g. ``robot`` -> RobotConfig: its model gives every
    default, and the root config validates the section against it."""
    if name in _REGISTRY:
        raise ValueError(f"section {name!r}: a registry kind of that name exists; pick another name")
    old = _SECTIONS.get(name)
    if old is not None and old.__qualname__ != model.__qualname__:
        raise ValueError(
            f"section {name!r} registered twice: {old.__module__}.{old.__qualname__} and "
            f"{model.__module__}.{model.__qualname__}"
        )
    _SECTIONS[name] = model
    return model


def sections() -> dict[str, type[BaseModel]]:
    """The registered plain sections, name -> model."""
    return dict(_SECTIONS)


def entries(kind: str) -> dict[str, Entry]:
    return dict(_REGISTRY[kind])


def options(kind: str) -> list[str] | None:
    """The registered names of a kind; None when ``kind`` is not a registry kind."""
    return sorted(_REGISTRY[kind]) if kind in _REGISTRY else None


def searched() -> str:
    return ", ".join(_SEARCHED) if _SEARCHED else "built-ins only (discover() not run)"


def get(kind: str, name: str) -> Entry:
    try:
        return _REGISTRY[kind][name]
    except KeyError:
        avail = ", ".join(sorted(_REGISTRY[kind])) or "none"
        raise ConfigError(
            f"{kind}: unknown implementation {name!r}; available: {avail} (plugins searched in: {searched()})"
        ) from None


def build(kind: str, section: BaseModel | dict) -> Any:
    """Instantiate the implementation chosen by a (validated or raw) config section."""
    name = section["name"] if isinstance(section, dict) else section.name
    entry = get(kind, name)
    params = section if isinstance(section, entry.params) else validate_section(kind, section)
    obj = entry.impl(params)
    if not inspect.isclass(entry.impl) and (missing := _missing(kind, obj)):
        raise _interface_error(kind, name, entry.impl, missing, entry.origin)
    return obj if entry.origin == "builtin" else plugin_checks.checked(entry, obj)


def validate_section(kind: str, section: BaseModel | dict, path: str | None = None) -> BaseModel:
    """Validate one section (e.g. a nested cost term) against the registry, with a one-line error."""
    raw = section.model_dump() if isinstance(section, BaseModel) else dict(section)
    entry = get(kind, raw.get("name", "<missing name>"))
    try:
        return entry.params.model_validate(raw)
    except ValidationError as e:
        raise ConfigError(
            format_validation_error(
                e, prefix=path or kind, raw=raw, model=entry.params, options=options, searched=searched()
            )
        ) from None


def started_by_plugin(thread) -> bool:
    """Whether ``thread`` runs code of a plugin file (its target, or the ``run`` of its class)."""
    run = getattr(thread, "_target", None) or type(thread).run
    return str(getattr(run, "__module__", "") or "").startswith(PLUGIN_MODULE_PREFIX)


_IMPORTING: list[Path] = []  # the plugin file being imported now (its registrations may not replace any)


def _load_file(path: Path) -> None:
    modname = f"{PLUGIN_MODULE_PREFIX}{path.stem}_{abs(hash(str(path.resolve()))) % 10**8}"
    if modname in sys.modules:
        return
    spec = importlib.util.spec_from_file_location(modname, path)
    assert spec and spec.loader
    module = importlib.util.module_from_spec(spec)
    setattr(module, PLUGIN_FILE_ATTR, str(path))
    sys.modules[modname] = module
    _IMPORTING.append(path)
    try:
        spec.loader.exec_module(module)
    except PluginError:
        del sys.modules[modname]
        raise
    except SystemExit as e:  # would end the run with its code (often 0) before any stage ran
        del sys.modules[modname]
        raise PluginError(
            f"plugin {path}: called {getattr(e, 'call', 'sys.exit')}({e.code!r}) while being imported; "
            f"a plugin module may only define and register implementations"
        ) from None
    except (
        BaseException
    ) as e:  # a broken plugin names itself, and the line in it (KeyboardInterrupt, its own BaseException)
        del sys.modules[modname]
        raise PluginError(f"plugin {path}{_line_in(e, path)}: failed to import: {type(e).__name__}: {e}") from e
    finally:
        _IMPORTING.remove(path)


def _line_in(e: BaseException, path: Path) -> str:
    """``:LINE`` of the innermost frame of ``e`` inside ``path`` (a SyntaxError's own line)."""
    if isinstance(e, SyntaxError) and e.lineno:
        return f":{e.lineno}"
    target = path.resolve()
    lines = [ln for code, ln in plugin_checks._frames(e.__traceback__) if Path(code.co_filename).resolve() == target]
    return f":{lines[-1]}" if lines else ""


def load_builtins() -> None:
    """Import the built-in modules (idempotent): every built-in implementation and section registered."""
    for mod in BUILTIN_MODULES:
        importlib.import_module(mod)


def discover(plugin_dirs: list[str | Path]) -> None:
    """Import built-ins, installed ``lfd.plugins`` entry points and ``*.py`` in ``plugin_dirs``
    (the config's ``plugin_dirs``; its default is ``GlobalConfig``'s).

    Idempotent; safe to call in every (Hydra/joblib) worker process.
    """
    load_builtins()
    where = ["built-ins", f"entry points '{ENTRY_POINT_GROUP}'"]
    for ep in importlib.metadata.entry_points(group=ENTRY_POINT_GROUP):
        try:
            ep.load()
        except PluginError:
            raise
        except BaseException as e:  # SystemExit, KeyboardInterrupt, a BaseException of its own
            raise PluginError(f"plugin entry point {ep.name} ({ep.value}): failed to import: {e}") from e
    for d in plugin_dirs:
        d = Path(d).expanduser()
        where.append(f"{d}/")
        if d.is_dir():
            for f in sorted(d.glob("*.py")):
                if not f.name.startswith("_"):
                    _load_file(f)
        elif d.exists():
            raise ConfigError(f"plugin_dirs: {str(d)!r} is not a folder; expected folders of plugin *.py files")
        elif d != Path(DEFAULT_PLUGIN_DIR):
            raise ConfigError(f"plugin_dirs: folder {str(d)!r} does not exist")
    _SEARCHED[:] = where
