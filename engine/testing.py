"""The test harness: run any node or graph on your own lists, get the values and the run's stats back.

As bytewax's TestingSource/TestingSink, without I/O and without global state::

    from facegraph.engine.testing import run_node, stamped
    run = run_node("filter.ema", {"alpha": 0.5}, [w1, w2, w3])
    assert run.exit_code == 0 and run.values == [...]
    run.stats.nodes["node"].errors              # the node under test has id "node"

    run = run_node(MyJoin, inputs={"a": [1, 2], "b": [10, 20]})       # several inputs, joined by seq
    run = run_node("filter.hold", cfg, stamped(values, times=[0, .1, .5]))   # stamps of your choosing

Items are plain values (stamped seq 0, 1, ... and t = emit time), `Packet`s (sent with their
own stamps; see `stamped`) or `Pause(seconds)`. `run_graph(nodes, taps)` runs a graph you
write (the `source()` / `collect()` node dicts help) and returns what reached each tap;
`Running` runs one in the background; `open_node` opens one node by hand with a test clock
for its timers.
"""

from __future__ import annotations

import os
import threading
import time
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from typing import Any

from facegraph.engine.config import Field, Schema
from facegraph.engine.errors import ConfigError
from facegraph.engine.node import Input, Node, NodeContext, Output, Sink, Source
from facegraph.engine.packet import Packet
from facegraph.engine.ports import ANY, PortType, port_type_named, port_type_names
from facegraph.engine.stats import GraphStats
from facegraph.engine.timers import Timers


@dataclass(frozen=True)
class Pause:
    """A ListSource item that waits `seconds` instead of emitting."""

    seconds: float


class ListSource(Source):
    """Emits the Python values in `items`, seq 0, 1, ...; `t` is the time each is emitted."""

    type_name = "testing.list"
    outputs = {"out": Output(ANY, "the items")}
    config_schema = Schema(
        items=Field(list, [], "values to emit (Pause items wait; Packet items keep their stamps)"),
        type=Field(str, "Any", "port type of the output"),
        fps=Field(float, 0.0, "items per second; 0 = as fast as downstream accepts", min=0),
    )

    @classmethod
    def check_config(cls, config) -> None:
        if port_type_named(config.type) is None:
            raise ConfigError("type", f"unknown port type {config.type!r} (known: {', '.join(port_type_names())})")

    @classmethod
    def output_types(cls, config):
        return {"out": port_type_named(config.type)}

    def total(self) -> int | None:
        return sum(not isinstance(item, Pause) for item in self.config.items)

    def produce(self):
        seq = 0
        pace = self.ctx.pacer(self.config.fps)
        for item in self.config.items:
            if isinstance(item, Pause):
                if not self.ctx.sleep(item.seconds):
                    return
                continue
            if not pace.wait(seq):
                return
            yield item if isinstance(item, Packet) else self.packet(item, seq)
            seq += 1


class CollectSink(Sink):
    """Keeps every received Packet in its own `received` list (the harness reads it after the run)."""

    type_name = "testing.collect"
    inputs = {"in": Input(ANY, "anything")}
    config_schema = Schema(ms=Field(float, 0.0, "sleep per packet (a slow consumer)", min=0))

    def __init__(self, node_id, config):
        super().__init__(node_id, config)
        self.received: list[Packet] = []

    def process(self, packets):
        if self.config.ms:
            time.sleep(self.config.ms / 1000)
        self.received.append(packets["in"])


TESTING_TYPES = [ListSource, CollectSink]


def stamped(values: Iterable[Any], times: Iterable[float] | None = None, fps: float = 30.0,
            first_seq: int = 0, source: str = "src") -> list[Packet]:
    """Packets seq first_seq.., t = `times` (or seq / fps): a file's clock, so timing-dependent nodes are deterministic."""
    values = list(values)
    times = list(times) if times is not None else [i / fps for i in range(len(values))]
    if len(times) != len(values):
        raise ValueError(f"stamped: {len(values)} values but {len(times)} times")
    return [Packet(v, first_seq + i, t, source) for i, (v, t) in enumerate(zip(values, times))]


def source(node_id: str, items: list, type: str | PortType = "Any", fps: float = 0.0) -> dict:
    """A testing.list node for a graph dict: emits `items` (values, Packets, Pauses) on `<node_id>.out`."""
    return {"id": node_id, "type": "testing.list",
            "config": {"items": items, "type": str(type), "fps": fps}}


def collect(node_id: str, tap: str, policy: str | None = None, capacity: int | None = None, ms: float = 0.0) -> dict:
    """A testing.collect node for a graph dict, fed from `tap` ('node.port'); optional queue policy/capacity."""
    wire: str | dict = tap
    if policy is not None or capacity is not None:
        wire = {"from": tap, **({"policy": policy} if policy else {}), **({"capacity": capacity} if capacity else {})}
    return {"id": node_id, "type": "testing.collect", "config": {"ms": ms} if ms else {}, "inputs": {"in": wire}}


@dataclass
class Run:
    """What a test run left: exit code, message, stats, and the packets that reached each tap."""

    exit_code: int
    message: str | None
    stats: GraphStats
    outputs: dict[str, list[Packet]] = field(default_factory=dict)

    @property
    def packets(self) -> list[Packet]:
        """The packets at the first tap."""
        return next(iter(self.outputs.values()), [])

    @property
    def values(self) -> list[Any]:
        """The values at the first tap."""
        return [p.value for p in self.packets]

    def at(self, tap: str) -> list[Any]:
        """The values at `tap` ('node.port', or a port of the node under test)."""
        return [p.value for p in self.outputs[tap]]


def _graph_with_taps(nodes: list[dict] | dict, taps: str | Iterable[str], mode: str,
                     extra_types: Iterable[type[Node]], policy: str | None = None, capacity: int | None = None,
                     ms: float = 0.0):
    """Build the graph plus one collector per tap: (graph, {tap or collect node id: its received list})."""
    from facegraph.engine.graph import build_graph

    spec = dict(nodes) if isinstance(nodes, dict) else {"version": 1, "mode": mode, "nodes": list(nodes)}
    taps = [taps] if isinstance(taps, str) else list(taps)
    sinks = {tap: f"collect{i}" for i, tap in enumerate(taps)}
    spec["nodes"] = [*spec["nodes"], *(collect(sink, tap, policy, capacity, ms) for tap, sink in sinks.items())]
    graph = build_graph(spec, extra_types=[*TESTING_TYPES, *extra_types])
    received = {tap: graph.nodes[sink].received for tap, sink in sinks.items()}
    for node_id, node in graph.nodes.items():   # testing.collect nodes the caller wrote, by id
        if isinstance(node, CollectSink) and node_id not in sinks.values():
            received[node_id] = node.received
    return graph, received


def run_graph(nodes: list[dict] | dict, taps: str | Iterable[str] = (), mode: str = "offline",
              extra_types: Iterable[type[Node]] = (), policy: str | None = None) -> Run:
    """Run graph node dicts (or a whole graph dict) to completion; collects each tap ('node.port').

    `run.outputs` has one list per tap and one per testing.collect node the graph already has
    (by its id); `run.packets` / `run.values` are the first of them.
    """
    graph, received = _graph_with_taps(nodes, taps, mode, extra_types, policy)
    result = graph.run()
    return Run(result.exit_code, result.message, result.stats, received)


def run_node(node: str | type[Node], config: Mapping[str, Any] | None = None,
             items: list | None = None, *, inputs: Mapping[str, list] | None = None,
             input_type: str | PortType | None = None, mode: str = "offline", on_error: str = "continue",
             extra_types: Iterable[type[Node]] = ()) -> Run:
    """Run one node (a type name or a Node class; id "node") on your lists and collect all its outputs.

    `items` feeds its first input, `inputs` {port: items} several (joined by seq; use `stamped`
    for stamps of your choosing). Each source's port type is `input_type`, or else the type the
    input port declares. The Run's outputs are keyed by the node's output port names
    (`run.values`: the first output's values).
    """
    from facegraph.engine.registry import load_registry

    extra = list(extra_types)
    if isinstance(node, type):
        extra.append(node)
        cls = node
    else:
        cls = load_registry().get(node)
        if cls is None:
            raise ValueError(f"run_node: {load_registry().unknown_type_message(node)}")
    if inputs is None:
        if not cls.inputs:
            raise ValueError(f"run_node: {cls.type_name} has no inputs; use run_graph")
        inputs = {next(iter(cls.inputs)): items or []}
    elif items is not None:
        raise ValueError("run_node: give items (first input) or inputs ({port: items}), not both")
    nodes = []
    for port, port_items in inputs.items():
        if port not in cls.inputs:
            raise ValueError(f"run_node: {cls.type_name} has no input '{port}' (inputs: {', '.join(cls.inputs)})")
        declared = cls.inputs[port].type
        kind = input_type if input_type is not None else (declared if port_type_named(str(declared)) else ANY)
        nodes.append(source(f"src_{port}", port_items, kind))
    nodes.append({"id": "node", "type": cls.type_name, "config": dict(config or {}), "on_error": on_error,
                  "inputs": {port: f"src_{port}.out" for port in inputs}})
    taps = [f"node.{port}" for port in cls.outputs]
    graph, received = _graph_with_taps(nodes, taps, mode, extra, policy="block")   # live mode too: keep all
    result = graph.run()
    return Run(result.exit_code, result.message, result.stats,
               {tap.removeprefix("node."): packets for tap, packets in received.items()})


class Running:
    """A graph running in a background thread (live tests); `packets` fills as the tap receives them.

    `graph` is what `run_graph` takes (node dicts or a whole graph dict), a graph file's path
    (with `overrides`, as `facegraph run --set`), or a built Graph::

        with Running("graphs/webcam_rig_vmc.yaml", overrides=["cam.device=clip.mp4"], mode="live") as run:
            run.wait_for(lambda: receiver.count() > 10)
        run.result.exit_code                     # the RunResult, once stopped
    """

    def __init__(self, graph, tap: str | None = None, mode: str | None = None,
                 extra_types: Iterable[type[Node]] = (), capacity: int | None = None, ms: float = 0.0,
                 overrides: Iterable[str] = ()):
        """`capacity` makes the tap's collector a blocking queue of that size; `ms` a slow one.
        `mode` overrides a file's mode (node dicts: default offline); a Graph runs as it was built."""
        from facegraph.engine.graph import Graph, load_graph
        from facegraph.engine.runtime import Runtime

        if isinstance(graph, (str, os.PathLike)):
            graph = load_graph(graph, list(overrides), mode=mode)
        if isinstance(graph, Graph):
            self.packets: list[Packet] = []
        else:
            policy = "block" if capacity is not None else None
            graph, received = _graph_with_taps(graph, [tap] if tap else [], mode or "offline", extra_types, policy,
                                               capacity, ms)
            self.packets = next(iter(received.values()), [])   # no tap: a graph watched some other way
        self.graph = graph
        self.runtime = Runtime(graph)
        self.result = None
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.thread.start()

    def stats(self, node_id: str):
        """The live NodeStats of one node (errors, processed, ...), read while the graph runs."""
        return self.runtime.runners[node_id].stats

    def _run(self):
        self.result = self.runtime.run()

    def wait_for(self, condition: Callable[[], bool], timeout: float = 20.0) -> None:
        """Wait until condition() is true (a generous safety timeout, not a measurement)."""
        deadline = time.monotonic() + timeout
        while not condition():
            if time.monotonic() > deadline or not self.thread.is_alive() and not condition():
                raise AssertionError(f"condition not reached; {len(self.packets)} packets so far")
            time.sleep(0.01)

    def stop(self):
        """Ask the graph to stop and wait for it; returns its RunResult."""
        self.runtime.request_stop()
        self.thread.join(10)
        assert not self.thread.is_alive(), "the graph did not stop within 10 s"
        return self.result

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.stop()


def open_node(node_cls: type[Node], config: Mapping[str, Any] | None = None, mode: str = "offline",
              clock: Callable[[], float] = time.monotonic, **context: Any) -> tuple[Node, list[Packet]]:
    """Open one node by hand, as the runtime would; returns (node, the packets it emits).

    Its timers use `clock` and fire only when the test calls `node.ctx.timers.run_due(now)`;
    `context` sets other NodeContext fields (connected, running_mode, count_error, ...).
    """
    node = node_cls("node", node_cls.config_schema.validate(config))
    emitted: list[Packet] = []
    node._emit = lambda port, packet: emitted.append(packet)
    stop = threading.Event()
    node.ctx = NodeContext("node", mode, stop.is_set, lambda seconds: not stop.wait(seconds),
                           timers=Timers(clock, f"node 'node' ({node_cls.type_name})"), **context)
    node.open(node.ctx)
    return node, emitted
