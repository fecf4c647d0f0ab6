"""Graph files: YAML (safe_load only) -> GraphSpec, with `--set node.key=value` overrides."""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from facegraph.engine.errors import GraphError, GraphErrors, did_you_mean
from facegraph.engine.files import MB, read_text_limited
from facegraph.engine.yaml_text import load_yaml, scalar

MODES = ("live", "offline")
POLICIES = ("latest", "block")
GRAPH_KEYS = ("version", "mode", "nodes", "description", "chain")
NODE_KEYS = ("id", "type", "config", "inputs", "on_error", "description")
INPUT_KEYS = ("from", "policy", "capacity")
ON_ERROR = ("continue", "stop")


@dataclass
class InputSpec:
    """One wired input: `port: node.output` or `port: {from: node.output, policy, capacity}`."""

    port: str
    node: str
    output: str
    policy: str | None = None
    capacity: int | None = None


@dataclass
class NodeSpec:
    id: str
    type: str
    config: dict[str, Any] = field(default_factory=dict)
    inputs: dict[str, InputSpec] = field(default_factory=dict)
    on_error: str = "continue"


@dataclass
class GraphSpec:
    nodes: list[NodeSpec]
    mode: str = "offline"
    file: str | None = None
    chain: bool = True   # cheap nodes run on the thread of the node before them (docs/graphs.md "Threads")

    _index: dict | None = field(default=None, init=False, repr=False, compare=False)

    def node(self, node_id: str) -> NodeSpec | None:
        """The node called `node_id`, or None; a dict lookup (validation asks once per wire)."""
        if self._index is None or len(self._index) != len(self.nodes):
            self._index = {n.id: n for n in self.nodes}
        return self._index.get(node_id)


def load_spec(path: str | Path) -> GraphSpec:
    """Read and structurally check a graph file (types and wiring are checked later)."""
    path = Path(path)
    name = str(path)
    try:
        text = read_text_limited(path, 4 * MB, "graph file")
    except FileNotFoundError:
        raise GraphError("no such graph file" + _shipped_hint(path), file=name) from None
    except (OSError, UnicodeDecodeError) as exc:
        raise GraphError(f"cannot read graph file: {exc}", file=name) from None
    return parse_spec(text, name)


def _shipped_hint(path: Path) -> str:
    """When `path` names a shipped graph (`webcam_rig_vmc`, graphs/demo.yaml outside a checkout): how to get it."""
    from facegraph.engine.samples import shipped_graphs

    try:
        names = shipped_graphs()
    except (ModuleNotFoundError, OSError):   # a bare checkout on sys.path without the package installed
        return ""
    if path.stem not in names:
        return ""
    return (f" ('{path.stem}' is a shipped graph: `facegraph init DIR` copies the samples, then run "
            f"`facegraph run graphs/{path.stem}.yaml` in DIR)")


def parse_spec(text: str, file: str = "<graph>") -> GraphSpec:
    """Parse YAML text into a GraphSpec, reporting every structural mistake found."""
    try:
        doc = load_yaml(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f"{file}:{mark.line + 1}:{mark.column + 1}" if mark else file
        problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        raise GraphError(f"YAML syntax error: {problem}", file=where) from None
    except (ValueError, RecursionError) as exc:   # a 5,000-digit number, nesting beyond the parser's depth
        raise GraphError(f"YAML value not readable: {type(exc).__name__}: {str(exc)[:120]}", file=file) from None
    return spec_from_dict(doc, file)


def spec_from_dict(doc: Any, file: str = "<graph>") -> GraphSpec:
    """Build a GraphSpec from already-parsed data (a dict as in the YAML format)."""
    if not isinstance(doc, Mapping):
        raise GraphError(f"expected a mapping with 'version' and 'nodes', found {type(doc).__name__}",
                         file=file)
    errors: list[GraphError] = []
    for key in doc:
        if key not in GRAPH_KEYS:
            errors.append(GraphError(f"unknown top-level key '{key}'{did_you_mean(str(key), GRAPH_KEYS)}",
                                     file=file))
    version = doc.get("version")
    if version != 1:
        errors.append(GraphError(f"'version': expected 1, found {version!r}", file=file))
    mode = doc.get("mode", "offline")
    if mode not in MODES:
        errors.append(GraphError(f"'mode': expected live or offline, found {mode!r}"
                                 + did_you_mean(str(mode), MODES), file=file))
    chain = doc.get("chain", True)
    if not isinstance(chain, bool):
        errors.append(GraphError(f"'chain': expected true or false, found {chain!r}", file=file))
    raw_nodes = doc.get("nodes")
    if not isinstance(raw_nodes, list) or not raw_nodes:
        errors.append(GraphError("'nodes': expected a non-empty list of nodes", file=file))
        raw_nodes = []
    nodes: list[NodeSpec] = []
    seen: set[str] = set()
    for index, raw in enumerate(raw_nodes):
        node = _parse_node(raw, index, file, errors)
        if node is None:
            continue
        if node.id in seen:
            errors.append(GraphError(f"duplicate node id '{node.id}' (node #{index + 1}); ids must be unique",
                                     file=file))
            continue
        seen.add(node.id)
        nodes.append(node)
    if errors:
        raise GraphErrors(errors) if len(errors) > 1 else errors[0]
    return GraphSpec(nodes=nodes, mode=mode, file=file, chain=chain)


def _parse_node(raw: Any, index: int, file: str, errors: list[GraphError]) -> NodeSpec | None:
    label = f"#{index + 1}"
    if not isinstance(raw, Mapping):
        errors.append(GraphError(f"nodes[{index}]: expected a mapping with id and type, found "
                                 f"{type(raw).__name__}", file=file))
        return None
    node_id = raw.get("id")
    if not isinstance(node_id, str) or not node_id or "." in node_id:
        errors.append(GraphError(f"nodes[{index}] 'id': expected a name without dots, found {node_id!r}",
                                 file=file))
        return None
    label = node_id
    ok = True
    for key in raw:
        if key not in NODE_KEYS:
            errors.append(GraphError(f"unknown key '{key}'{did_you_mean(str(key), NODE_KEYS)}",
                                     file=file, node=label))
            ok = False
    node_type = raw.get("type")
    if not isinstance(node_type, str) or not node_type:
        errors.append(GraphError(f"'type': expected a node type such as source.sine, found {node_type!r}",
                                 file=file, node=label))
        ok = False
    config = raw.get("config") or {}
    if not isinstance(config, Mapping):
        errors.append(GraphError(f"'config': expected a mapping, found {type(config).__name__}",
                                 file=file, node=label))
        ok = False
    on_error = raw.get("on_error", "continue")
    if on_error not in ON_ERROR:
        errors.append(GraphError(f"'on_error': expected continue or stop, found {on_error!r}",
                                 file=file, node=label))
        ok = False
    inputs = _parse_inputs(raw.get("inputs") or {}, file, label, errors)
    if not ok or inputs is None:
        return None
    return NodeSpec(node_id, node_type, dict(config), inputs, on_error)


def _parse_inputs(raw: Any, file: str, node: str, errors: list[GraphError]) -> dict[str, InputSpec] | None:
    if not isinstance(raw, Mapping):
        errors.append(GraphError(f"'inputs': expected a mapping of port: node.output, found "
                                 f"{type(raw).__name__}", file=file, node=node))
        return None
    inputs: dict[str, InputSpec] = {}
    for port, ref in raw.items():
        policy = capacity = None
        if isinstance(ref, Mapping):
            for key in ref:
                if key not in INPUT_KEYS:
                    errors.append(GraphError(f"input '{port}': unknown key '{key}'"
                                             f"{did_you_mean(str(key), INPUT_KEYS)}", file=file, node=node))
                    return None
            policy, capacity, ref = ref.get("policy"), ref.get("capacity"), ref.get("from")
            if policy is not None and policy not in POLICIES:
                errors.append(GraphError(f"input '{port}' 'policy': expected latest or block, found {policy!r}",
                                         file=file, node=node))
                return None
            if capacity is not None and (not isinstance(capacity, int) or isinstance(capacity, bool)
                                         or capacity < 1):
                errors.append(GraphError(f"input '{port}' 'capacity': expected an int >= 1, found {capacity!r}",
                                         file=file, node=node))
                return None
        if not isinstance(ref, str) or ref.count(".") != 1 or ref.startswith(".") or ref.endswith("."):
            errors.append(GraphError(f"input '{port}': expected 'node_id.output_port', found {ref!r}",
                                     file=file, node=node))
            return None
        src_node, src_port = ref.split(".")
        inputs[str(port)] = InputSpec(str(port), src_node, src_port, policy, capacity)
    return inputs


def apply_overrides(spec: GraphSpec, overrides: Iterable[str]) -> None:
    """Apply `node_id.key=value` overrides (value parsed as a YAML scalar) to config in place."""
    for item in overrides:
        target, sep, text = item.partition("=")
        node_id, dot, key = target.partition(".")
        if not sep or not dot or not node_id or not key:
            raise GraphError(f"--set {item!r}: expected node_id.key=value", file=spec.file)
        node = spec.node(node_id)
        if node is None:
            raise GraphError(f"--set {item!r}: no node '{node_id}'"
                             + did_you_mean(node_id, [n.id for n in spec.nodes]), file=spec.file)
        node.config[key] = scalar(text)   # YAML 1.2: 12:30 stays a string, a bare - is '-' (stdout)
