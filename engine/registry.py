"""Plugin registry: built-in modules and `facegraph` entry points, loaded through one hook."""

from __future__ import annotations

import importlib
import importlib.metadata
from dataclasses import dataclass, field

import pluggy

from . import hookspecs
from .errors import FacegraphError, did_you_mean
from .node import Node
from .regressor import Regressor, regressor_node

# Built-in node modules; registered exactly like third-party plugins.
BUILTIN_PLUGINS: tuple[str, ...] = (
    "facegraph.plugins.sources.sine",
    "facegraph.plugins.util.delay",
    "facegraph.plugins.sinks.jsonl",
    "facegraph.plugins.sinks.null",
    "facegraph.plugins.sources.image",
    "facegraph.plugins.sources.video",
    "facegraph.plugins.sources.camera",
    "facegraph.plugins.sources.zmq_source",
    "facegraph.plugins.sinks.zmq_sink",
    "facegraph.plugins.sinks.osc",
    "facegraph.plugins.sinks.csv_take",
    "facegraph.plugins.sinks.maya",
    "facegraph.plugins.sinks.vtubestudio",
    "facegraph.plugins.sinks.livelink",
    "facegraph.plugins.sinks.ifacialmocap",
    "facegraph.plugins.face.detector_node",
    "facegraph.plugins.face.facemesh_node",
    "facegraph.plugins.face.blendshapes_node",
    "facegraph.plugins.face.deep3d",
    "facegraph.plugins.face.tddfa",
    "facegraph.plugins.face.geometry_regressor",
    "facegraph.plugins.filters.one_euro",
    "facegraph.plugins.filters.ema",
    "facegraph.plugins.filters.remap",
    "facegraph.plugins.filters.calibrate",
    "facegraph.plugins.filters.mirror",
    "facegraph.plugins.filters.hold",
    "facegraph.plugins.animate.peak",
    "facegraph.plugins.mappers.rename",
    "facegraph.plugins.mappers.linear",
    "facegraph.plugins.mappers.mlp",
    "facegraph.plugins.mappers.vrm",
)

ENTRY_POINT_GROUP = "facegraph"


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
        if not (isinstance(regressor_cls, type) and issubclass(regressor_cls, Regressor)):
            raise PluginError(f"plugin '{plugin}': facegraph_regressors returned {regressor_cls!r}, "
                              "expected Regressor subclasses")
        name = getattr(regressor_cls, "name", "")
        if not name or not name.replace("_", "").isalnum():
            raise PluginError(f"plugin '{plugin}': {regressor_cls.__name__} has name {name!r}, "
                              "expected a word such as 'blendshapes'")
        try:
            node_cls = regressor_node(regressor_cls)
        except TypeError as exc:
            raise PluginError(f"plugin '{plugin}': {exc}") from None
        self.add(node_cls, plugin)
        self.regressors[name] = regressor_cls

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


def _plugin_manager() -> pluggy.PluginManager:
    pm = pluggy.PluginManager("facegraph")
    pm.add_hookspecs(hookspecs)
    return pm


def load_registry(builtins: tuple[str, ...] = BUILTIN_PLUGINS, entry_points: bool = True) -> Registry:
    """Import the built-in plugin modules, then every `facegraph` entry point, and collect types.

    A plugin that fails to import is recorded (name, package, reason), not fatal:
    only a graph that needs one of its types fails, naming it.
    """
    pm = _plugin_manager()
    registry = Registry()
    for module_name in builtins:
        module = importlib.import_module(module_name)  # a broken built-in is a bug: let it raise
        pm.register(module, name=module_name)
    if entry_points:
        for ep in importlib.metadata.entry_points(group=ENTRY_POINT_GROUP):
            package = ep.dist.name if ep.dist is not None else "?"
            try:
                plugin = ep.load()
            except Exception as exc:  # any import-time failure of someone else's code
                registry.failed.append(FailedPlugin(ep.name, package, f"{type(exc).__name__}: {exc}"))
                continue
            if pm.is_registered(plugin):
                continue
            pm.register(plugin, name=f"{ep.name} ({package})")
    for hook, add in ((pm.hook.facegraph_node_types, registry.add),
                      (pm.hook.facegraph_regressors, registry.add_regressor)):
        for impl in hook.get_hookimpls():
            result = impl.function()
            if not isinstance(result, (list, tuple)):
                raise PluginError(f"plugin '{impl.plugin_name}': {hook.name} returned "
                                  f"{type(result).__name__}, expected a list of classes")
            for cls in result:
                add(cls, impl.plugin_name)
    return registry
