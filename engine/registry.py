"""Plugin registry: built-in modules and `facegraph` entry points, loaded through one hook."""

from __future__ import annotations

import importlib
import importlib.metadata
import os
import sys
from dataclasses import dataclass, field

import pluggy

from facegraph.engine import hookspecs
from facegraph.engine.errors import FacegraphError, did_you_mean
from facegraph.engine.model_spec import ModelSpec
from facegraph.engine.node import Node
from facegraph.engine.ports import PortType, port_type_named, register_port_type

# The one list of built-ins: the engine's commands, the shared value types, then the plugin families. Each is a package
# whose __init__.py implements that family's hooks (node types, regressors, port types, models,
# commands), registered exactly like third-party plugins.
BUILTIN_PLUGINS: tuple[str, ...] = ("facegraph.engine.cli", "facegraph.values") + tuple(f"facegraph.plugins.{family}" for family in (
    "sources", "util", "sinks", "face", "filters", "mappers", "preview", "net", "training", "blender",
))

ENTRY_POINT_GROUP = "facegraph"
PLUGINS_ENV = "FACEGRAPH_PLUGINS"       # "name,name": load only these entry points (built-ins always load)
TRACE_ENV = "FACEGRAPH_TRACE_HOOKS"     # set (not empty or 0): print every hook call and its result to stderr


class PluginError(FacegraphError):
    """A plugin is broken: duplicate type names, bad hook result."""


@dataclass
class FailedPlugin:
    name: str
    package: str
    reason: str


@dataclass
class Registry:
    """Node types by `type_name`, with the plugin each came from."""

    types: dict[str, type[Node]] = field(default_factory=dict)
    origin: dict[str, str] = field(default_factory=dict)
    regressors: dict[str, type] = field(default_factory=dict)   # stage 1 by short name (rig train --regressor)
    models: dict[str, object] = field(default_factory=dict)     # plugins' model-store entries (ModelSpec) by name
    failed: list[FailedPlugin] = field(default_factory=list)

    def add(self, node_cls: type[Node], plugin: str) -> None:
        name = getattr(node_cls, "type_name", "")
        if not (isinstance(node_cls, type) and issubclass(node_cls, Node)):
            raise PluginError(f"plugin '{plugin}': facegraph_node_types returned {node_cls!r}, "
                              "expected Node subclasses")
        if not name or "." not in name:
            raise PluginError(f"plugin '{plugin}': {node_cls.__name__} has type_name {name!r}, "
                              "expected 'family.name'")
        if name in self.types:
            raise PluginError(f"node type '{name}' is defined twice: by plugin '{self.origin[name]}' "
                              f"and by plugin '{plugin}'")
        self.types[name] = node_cls
        self.origin[name] = plugin

    def add_regressor(self, regressor_cls: type, plugin: str) -> None:
        """A stage-1 regressor: its node `regressor.<name>` and its `rig train --regressor` entry."""
        # The engine knows regressors only by this contract (the base is plugins/face/regressor.py):
        # a class with a `name` and a `node_type()` that makes its graph node.
        if not (isinstance(regressor_cls, type) and callable(getattr(regressor_cls, "node_type", None))):
            raise PluginError(f"plugin '{plugin}': facegraph_regressors returned {regressor_cls!r}, "
                              "expected Regressor subclasses (facegraph.plugins.face.regressor)")
        name = getattr(regressor_cls, "name", "")
        if not name or not name.replace("_", "").isalnum():
            raise PluginError(f"plugin '{plugin}': {regressor_cls.__name__} has name {name!r}, "
                              "expected a word such as 'blendshapes'")
        try:
            node_cls = regressor_cls.node_type()
        except TypeError as exc:
            raise PluginError(f"plugin '{plugin}': {exc}") from None
        self.add(node_cls, plugin)
        self.regressors[name] = regressor_cls

    def add_port_type(self, port_type: PortType, plugin: str) -> None:
        """A plugin's port type, registered for every graph (names are global, like node types)."""
        if not isinstance(port_type, PortType):
            raise PluginError(f"plugin '{plugin}': facegraph_port_types returned {port_type!r}, expected PortType")
        known = port_type_named(port_type.name)
        if known is not None and known is not port_type:
            raise PluginError(f"plugin '{plugin}': port type '{port_type.name}' is already defined differently")
        register_port_type(port_type)

    def add_model(self, entry, plugin: str) -> None:
        """A plugin's model-store entry (a ModelSpec): `facegraph models install NAME` fetches and verifies it."""
        if not isinstance(entry, ModelSpec):
            raise PluginError(f"plugin '{plugin}': facegraph_models returned {entry!r}, expected ModelSpec")
        if entry.name in self.models:
            raise PluginError(f"plugin '{plugin}': model '{entry.name}' is already in the model store's catalogue")
        self.models[entry.name] = entry

    def regressor(self, name: str) -> type:
        """The regressor called `name` (or `regressor.name`); FacegraphError naming the known ones."""
        short = name.removeprefix("regressor.")
        if short not in self.regressors:
            raise FacegraphError(f"--regressor: unknown stage 1 '{name}'{did_you_mean(short, self.regressors)} "
                                 f"(known: {', '.join(sorted(self.regressors))})")
        return self.regressors[short]

    def get(self, type_name: str) -> type[Node] | None:
        return self.types.get(type_name)

    def unknown_type_message(self, type_name: str) -> str:
        """Why `type_name` is not available: a near name, and any plugin that failed to load."""
        message = f"unknown node type '{type_name}'{did_you_mean(type_name, self.types)}"
        for failed in self.failed:
            message += (f"; plugin '{failed.name}' (package {failed.package}) failed to load: "
                        f"{failed.reason}")
        return message


def plugin_manager(builtins: tuple[str, ...], entry_points: bool = True) -> tuple[pluggy.PluginManager,
                                                                               list[FailedPlugin]]:
    """A plugin manager with the built-in modules, then the `facegraph` entry points, registered.

    FACEGRAPH_PLUGINS=name,name loads only those entry points. A plugin that fails to import is
    returned in the list (name, package, reason), not fatal; a hook implementation whose name is
    not a facegraph hook (a misspelling) is a PluginError naming the plugin and the hook.
    """
    pm = pluggy.PluginManager("facegraph")
    pm.add_hookspecs(hookspecs)
    failed: list[FailedPlugin] = []
    for module_name in builtins:
        _register(pm, importlib.import_module(module_name), module_name)  # a broken built-in is a bug: let it raise
    wanted = {n.strip() for n in os.environ.get(PLUGINS_ENV, "").split(",") if n.strip()} or None
    if entry_points:
        for ep in importlib.metadata.entry_points(group=ENTRY_POINT_GROUP):
            if wanted is not None and ep.name not in wanted:
                continue
            package = ep.dist.name if ep.dist is not None else "?"
            try:
                plugin = ep.load()
            except Exception as exc:  # any import-time failure of someone else's code
                failed.append(FailedPlugin(ep.name, package, f"{type(exc).__name__}: {exc}"))
                continue
            if not pm.is_registered(plugin):
                _register(pm, plugin, f"{ep.name} ({package})")
    _check_hook_names(pm)
    return pm, failed


def hook_results(hook) -> list[tuple[str, list]]:
    """(plugin name, list it returned) for each implementation of `hook`, in pluggy's call order.

    A result that is not a list is a PluginError naming the plugin; FACEGRAPH_TRACE_HOOKS prints
    each call and its result to stderr (one line each).
    """
    trace = os.environ.get(TRACE_ENV, "") not in ("", "0")
    results = []
    for impl in hook.get_hookimpls():
        result = impl.function()
        if trace:
            print(f"facegraph: hook {hook.name} of plugin '{impl.plugin_name}' -> {result!r}", file=sys.stderr)
        if not isinstance(result, (list, tuple)):
            raise PluginError(f"plugin '{impl.plugin_name}': {hook.name} returned "
                              f"{type(result).__name__}, expected a list")
        results.append((impl.plugin_name, list(result)))
    return results


def _register(pm: pluggy.PluginManager, plugin, name: str) -> None:
    try:
        pm.register(plugin, name=name)
    except pluggy.PluginValidationError as exc:   # e.g. a hook implementation taking arguments its spec lacks
        raise PluginError(f"plugin '{name}': {exc}") from None


def _check_hook_names(pm: pluggy.PluginManager) -> None:
    """Every hook implementation must name a hook of hookspecs.py (pluggy's check_pending, one line)."""
    specs = [name for name in dir(hookspecs) if name.startswith("facegraph_")]
    for name, caller in vars(pm.hook).items():
        if not caller.has_spec():
            impl = caller.get_hookimpls()[0]
            raise PluginError(f"plugin '{impl.plugin_name}': '{name}' is not a facegraph hook"
                              f"{did_you_mean(name, specs)} (hooks: {', '.join(specs)})")
    pm.check_pending()


def load_registry(builtins: tuple[str, ...] = BUILTIN_PLUGINS, entry_points: bool = True) -> Registry:
    """Import the built-in plugin modules, then every `facegraph` entry point, and collect what they provide.

    A plugin that fails to import is recorded (name, package, reason), not fatal:
    only a graph that needs one of its types fails, naming it.
    """
    pm, failed = plugin_manager(builtins, entry_points)
    registry = Registry(failed=failed)
    for hook, add in ((pm.hook.facegraph_port_types, registry.add_port_type),
                      (pm.hook.facegraph_node_types, registry.add),
                      (pm.hook.facegraph_regressors, registry.add_regressor),
                      (pm.hook.facegraph_models, registry.add_model)):
        for plugin, result in hook_results(hook):
            for item in result:
                add(item, plugin)
    return registry
