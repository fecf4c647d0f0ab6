"""Build a runnable Graph from a GraphSpec: instantiate nodes, check config, wiring, types, cycles."""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field
from pathlib import Path
from types import SimpleNamespace

from facegraph.engine.errors import ConfigError, GraphError, GraphErrors, did_you_mean
from facegraph.engine.node import Node, Source
from facegraph.engine.ports import ANY, PortType, SameAs
from facegraph.engine.registry import Registry, load_registry
from facegraph.engine.runtime import Runtime
from facegraph.engine.spec import GraphSpec, InputSpec, NodeSpec, apply_overrides, load_spec, spec_from_dict


@dataclass
class Graph:
    """A validated graph: node instances in topological order, resolved port types."""

    spec: GraphSpec
    nodes: dict[str, Node]
    order: list[str]
    port_types: dict[tuple[str, str], PortType] = field(default_factory=dict)
    running_modes: dict[str, str] = field(default_factory=dict)   # node id -> "image" | "video"

    @property
    def mode(self) -> str:
        return self.spec.mode

    def run(self, handle_signals: bool = False, drain_timeout: float = 1.5, progress: bool = False):
        """Run to completion (or until stopped); returns a RunResult with exit code and stats.

        `progress`: a progress line on stderr when every source knows its length (engine/run_progress.py).
        """
        return Runtime(self, drain_timeout=drain_timeout).run(handle_signals=handle_signals, progress=progress)


def load_graph(path: str | Path, overrides: list[str] | None = None,
               registry: Registry | None = None, mode: str | None = None) -> Graph:
    """Load, override and validate a graph file. Raises GraphError/GraphErrors on mistakes."""
    spec = load_spec(path)
    apply_overrides(spec, overrides or [])
    if mode is not None:
        spec.mode = mode
    return build_graph(spec, registry)


def build_graph(spec: GraphSpec | dict, registry: Registry | None = None,
                extra_types: list[type[Node]] | None = None) -> Graph:
    """Validate a spec (or a graph dict in the YAML format) and instantiate its nodes.

    `extra_types` adds node classes for this graph only (in-code graphs, tests).
    """
    if isinstance(spec, dict):
        spec = spec_from_dict(spec, "<graph>")
    registry = registry or load_registry()
    types = dict(registry.types)
    for cls in extra_types or []:
        types[cls.type_name] = cls
    file = spec.file
    errors: list[GraphError] = []
    classes: dict[str, type[Node]] = {}
    configs: dict[str, SimpleNamespace] = {}

    for node in spec.nodes:
        cls = types.get(node.type)
        if cls is None:
            message = registry.unknown_type_message(node.type)
            errors.append(GraphError(f"'type': {message}", file=file, node=node.id))
            continue
        classes[node.id] = cls
        try:
            config = cls.config_schema.validate(node.config)
            cls.check_config(config)
            configs[node.id] = config
        except ConfigError as exc:
            errors.append(GraphError(f"({node.type}) {exc}", file=file, node=node.id))

    for node in spec.nodes:
        if node.id in classes:
            errors.extend(_check_inputs(spec, node, classes))
    if errors:
        raise GraphErrors(errors) if len(errors) > 1 else errors[0]

    order = _topological_order(spec, classes, file)
    port_types = _resolve_types(spec, order, classes, configs, errors)
    if errors:
        raise GraphErrors(errors) if len(errors) > 1 else errors[0]
    nodes = {node_id: classes[node_id](node_id, configs[node_id]) for node_id in order}
    return Graph(spec=spec, nodes=nodes, order=order, port_types=port_types,
                 running_modes=_running_modes(spec, order, classes))


def _running_modes(spec: GraphSpec, order: list[str], classes: dict[str, type[Node]]) -> dict[str, str]:
    """"image" for a node whose every upstream source emits stills, else "video" (one video source is enough)."""
    modes: dict[str, str] = {}
    nodes = {n.id: n for n in spec.nodes}
    for node_id in order:
        cls = classes[node_id]
        if issubclass(cls, Source):
            modes[node_id] = getattr(cls, "running_mode", "video")
            continue
        upstream = [modes.get(w.node, "video") for p, w in nodes[node_id].inputs.items() if not cls.inputs[p].side]
        modes[node_id] = "image" if upstream and all(m == "image" for m in upstream) else "video"
    return modes


def _check_inputs(spec: GraphSpec, node: NodeSpec, classes: dict[str, type[Node]]) -> list[GraphError]:
    cls = classes[node.id]
    errors = []
    file = spec.file
    for port, wire in node.inputs.items():
        if port not in cls.inputs:
            has = ", ".join(cls.inputs) or "no inputs"
            errors.append(GraphError(f"input '{port}': {cls.type_name} has no input '{port}'"
                                     f"{did_you_mean(port, cls.inputs)} (it has: {has})", file=file, node=node.id))
            continue
        upstream = spec.node(wire.node)
        if upstream is None:
            errors.append(GraphError(f"input '{port}': no node '{wire.node}'"
                                     f"{did_you_mean(wire.node, [n.id for n in spec.nodes])}",
                                     file=file, node=node.id))
            continue
        up_cls = classes.get(upstream.id)
        if up_cls is None:
            continue  # its unknown type is already reported
        if wire.output not in up_cls.outputs:
            has = ", ".join(up_cls.outputs) or "no outputs"
            errors.append(GraphError(f"input '{port}': no output '{wire.node}.{wire.output}'"
                                     f"{did_you_mean(wire.output, up_cls.outputs)}; '{wire.node}' "
                                     f"({up_cls.type_name}) has: {has}", file=file, node=node.id))
    for port, declared in cls.inputs.items():
        if port not in node.inputs and not declared.side and not declared.optional:
            errors.append(GraphError(f"input '{port}': not connected; {cls.type_name} needs "
                                     f"'{port}' ({declared.type})", file=file, node=node.id))
    if not issubclass(cls, Source) and cls.inputs and not any(
            p in node.inputs for p, d in cls.inputs.items() if not d.side):
        errors.append(GraphError(f"'inputs': {cls.type_name} needs at least one input connected",
                                 file=file, node=node.id))
    return errors


def _topological_order(spec: GraphSpec, classes: dict[str, type[Node]], file: str | None) -> list[str]:
    """Kahn's order over non-side edges; a cycle is reported with the nodes on it."""
    deps: dict[str, set[str]] = {n.id: set() for n in spec.nodes}
    for node in spec.nodes:
        cls = classes[node.id]
        for port, wire in node.inputs.items():
            if not cls.inputs[port].side:
                deps[node.id].add(wire.node)
    dependants: dict[str, list[str]] = {n.id: [] for n in spec.nodes}
    for node_id, needs in deps.items():
        for upstream in needs:
            dependants[upstream].append(node_id)
    waiting = {k: len(v) for k, v in deps.items()}
    ready = deque(n.id for n in spec.nodes if not deps[n.id])
    order: list[str] = []
    while ready:   # Kahn's algorithm over reverse edges: linear in nodes + wires
        current = ready.popleft()
        order.append(current)
        for node_id in dependants[current]:
            waiting[node_id] -= 1
            if waiting[node_id] == 0:
                ready.append(node_id)
    if len(order) != len(spec.nodes):
        cycle = _find_cycle({k: v for k, v in deps.items() if k not in order})
        raise GraphError(f"cycle in the graph: {' -> '.join(cycle)}; break it, or declare the feedback "
                         "input as a side input", file=file)
    return order


def _find_cycle(deps: dict[str, set[str]]) -> list[str]:
    start = next(iter(deps))
    path, node = [start], start
    while True:
        node = next(d for d in sorted(deps[node]) if d in deps)
        if node in path:
            return path[path.index(node):] + [node]
        path.append(node)


def _resolve_types(spec: GraphSpec, order: list[str], classes: dict[str, type[Node]],
                   configs: dict[str, SimpleNamespace], errors: list[GraphError]) -> dict[tuple[str, str], PortType]:
    """Resolve each output's type in order (SameAs follows its input) and check every wire."""
    resolved: dict[tuple[str, str], PortType] = {}
    nodes = {n.id: n for n in spec.nodes}
    for node_id in order:
        cls = classes[node_id]
        node = nodes[node_id]
        for port, declared in cls.output_types(configs[node_id]).items():
            if isinstance(declared, SameAs):
                wire = node.inputs.get(declared.port)
                declared = resolved.get((wire.node, wire.output), ANY) if wire else ANY
            resolved[(node_id, port)] = declared
    for node in spec.nodes:
        cls = classes[node.id]
        expected_types = cls.input_types(configs[node.id])
        for port, wire in node.inputs.items():
            expected = expected_types[port]
            found = resolved[(wire.node, wire.output)]
            if not expected.accepts(found):
                errors.append(GraphError(
                    f"input '{port}': type mismatch: expected {expected}, found {found} from "
                    f"'{wire.node}.{wire.output}' ({classes[wire.node].type_name})", file=spec.file, node=node.id))
    return resolved


def input_spec(node: Node, graph: Graph, port: str) -> InputSpec | None:
    """The wiring of `port` on `node`, or None when unconnected."""
    return graph.spec.node(node.id).inputs.get(port)
