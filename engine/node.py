"""The node API: a class with a type name, typed ports, a config schema and a lifecycle.

A node is written as::

    class Scale(Node):
        \"\"\"Multiplies weights by a gain.\"\"\"
        type_name = "util.scale"
        inputs = {"in": Input(WEIGHTS)}
        outputs = {"out": Output(WEIGHTS)}
        config_schema = Schema(gain=Field(float, 1.0, "multiplier", min=0))

        def process(self, packets):
            w = packets["in"].value
            return w.replace(w.values * self.config.gain)

`process` gets {input port: Packet} joined by `seq` and returns the value for the single
output (stamped like its input), a {port: value} dict for several outputs, or None to emit
nothing. `self.emit(port, value, seq, t)` sends extra packets with their own stamps, from the
node's own thread only (process, or a `ctx.after` / `ctx.every` timer: engine/timers.py).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass, field
from types import SimpleNamespace
from typing import Any, ClassVar

from facegraph.engine.config import Schema
from facegraph.engine.packet import Packet
from facegraph.engine.ports import ANY, PortType, SameAs
from facegraph.engine.timers import Pacer, Timer, Timers


@dataclass(frozen=True)
class Input:
    """An input port. `side=True` marks a non-joining input that holds the latest packet seen.

    Side inputs never block and are not joined by seq; they close feedback loops
    (a back edge, as in MediaPipe graphs) and are left out of cycle checks.
    `optional=True` lets the graph leave it unconnected. `policy`/`capacity` override
    the graph mode's default queue for this input (YAML can override again).
    """

    type: PortType = ANY
    doc: str = ""
    side: bool = False
    optional: bool = False
    policy: str | None = None
    capacity: int | None = None


@dataclass(frozen=True)
class Output:
    """An output port; `type` may be SameAs('in') for pass-through nodes."""

    type: PortType | SameAs = ANY
    doc: str = ""


@dataclass
class NodeContext:
    """What the runtime hands to `open` (and sets as `node.ctx`): graph mode, stop flag, sleeps, timers."""

    node_id: str
    mode: str
    stop_requested: Callable[[], bool]
    sleep: Callable[[float], bool]
    graph_file: str | None = None
    # Count (and log, rate-limited) an error the node handled itself, e.g. a source skipping an
    # unreadable file or a corrupt message: count_error(exc, seq=None). No-op outside a runtime.
    count_error: Callable[..., None] = lambda exc, seq=None: None
    # The input ports wired in this graph, e.g. to tell an optional input's absence at open()
    connected: frozenset[str] = frozenset()
    # "image" when every source upstream emits unrelated stills (source.image), else "video":
    # MediaPipe's running modes; a node keeps no state from one still to the next in image mode
    running_mode: str = "video"
    # This node's timers, run on its own thread by the runtime; a test may drive them itself
    timers: Timers = field(default_factory=Timers)
    # Ask the graph to stop as if its sources had ended (exit 0): a sink whose job is done (a routine)
    request_stop: Callable[[], None] = lambda: None

    def after(self, delay: float, fn: Callable[[], object]) -> Timer:
        """Call `fn()` on the node's thread once, `delay` s from now (also after the inputs end)."""
        return self.timers.after(delay, fn)

    def every(self, period: float, fn: Callable[[], object]) -> Timer:
        """Call `fn()` on the node's thread every `period` s, until cancelled or the inputs end."""
        return self.timers.every(period, fn)

    def sleep_until(self, t: float) -> bool:
        """Sleep until monotonic time `t` (now if past); False once the graph is stopping."""
        delay = t - time.monotonic()
        return delay <= 0 or self.sleep(delay)

    def pacer(self, fps: float) -> Pacer:
        """A source's frame clock at `fps` (0 = unpaced): `pacer.wait(n)` before yielding frame n."""
        return Pacer(self.sleep, fps)


class Node:
    """Base of every node type; subclasses set the class attributes below."""

    type_name: ClassVar[str] = ""
    inputs: ClassVar[Mapping[str, Input]] = {}
    outputs: ClassVar[Mapping[str, Output]] = {}
    config_schema: ClassVar[Schema] = Schema()
    # Cheap (well under a millisecond a packet) and never blocking: with one input, the runtime may run
    # it on the thread of the node before it instead of a thread of its own (docs/graphs.md "Threads").
    chainable: ClassVar[bool] = False

    def __init__(self, node_id: str, config: SimpleNamespace):
        self.id = node_id
        self.config = config
        self._emit: Callable[[str, Packet], None] | None = None

    # --- class-level contract ---------------------------------------------------------
    @classmethod
    def description(cls) -> str:
        """The one-line doc shown by `facegraph nodes`."""
        doc = (cls.__doc__ or "").strip()
        return doc.splitlines()[0] if doc else ""

    @classmethod
    def check_config(cls, config: SimpleNamespace) -> None:
        """Extra validation of config values beyond the schema; raise ConfigError."""

    @classmethod
    def input_types(cls, config: SimpleNamespace) -> dict[str, PortType]:
        """Input port types for this config (override to refine, e.g. a model's expected input)."""
        return {name: port.type for name, port in cls.inputs.items()}

    @classmethod
    def output_types(cls, config: SimpleNamespace) -> dict[str, PortType | SameAs]:
        """Output port types for this config (override when config picks a type)."""
        return {name: port.type for name, port in cls.outputs.items()}

    # --- lifecycle ------------------------------------------------------------------
    def open(self, ctx: NodeContext) -> None:
        """Acquire resources (files, sockets, models). Raise NodeError for user mistakes.

        The runtime has set `self.ctx = ctx` before calling it.
        """

    def process(self, packets: dict[str, Packet]) -> Any:
        """Handle one joined input set; see the module docstring for return values."""
        raise NotImplementedError

    def close(self) -> None:
        """Release resources; sinks flush here. Always called, also after errors."""

    # --- emitting -------------------------------------------------------------------
    def emit(self, port: str, value: Any, seq: int, t: float, source: str | None = None,
             captured: bool = False) -> None:
        """Send a packet with explicit stamps (for nodes that make their own clock).

        `captured` only when `t` is a capture time (see Packet); an own clock is not one.
        Call it from the node's own thread (process, or a ctx.after / ctx.every timer); it
        goes out with the rest of the batch. From any other thread it stops the graph with
        an error: a helper thread hands its values to the node instead (docs/plugins.md).
        """
        assert self._emit is not None, "emit() called before the graph started"
        self._emit(port, Packet(value, seq, t, source or self.id, captured))


class Source(Node):
    """A node without inputs: `produce` yields Packets (use `self.packet`) until exhausted.

    The runtime stops pulling when the graph is asked to stop; waits inside `produce` use
    `self.ctx.sleep(seconds)`, `ctx.sleep_until(t)` or a `ctx.pacer(fps)`, which return False
    once stopping (timers are for nodes with inputs).
    `running_mode` "image" declares that successive packets are unrelated stills.
    """

    running_mode: ClassVar[str] = "video"

    def produce(self) -> Iterator[Packet | dict[str, Packet]]:
        raise NotImplementedError

    def total(self) -> int | None:
        """How many packets `produce` will yield, when known after open() (the run's progress line); else None."""
        return None

    def packet(self, value: Any, seq: int, t: float | None = None, captured: bool | None = None) -> Packet:
        """A packet from this source; `t` defaults to now (monotonic), which is a capture time.

        An explicit `t` is a capture time only with `captured=True` (see Packet).
        """
        if t is None:
            return Packet(value, seq, time.monotonic(), self.id, captured is not False)
        return Packet(value, seq, t, self.id, bool(captured))


class Sink(Node):
    """A node without outputs; its end-to-end latency is measured from the `t` of captured packets."""


def is_sink(node: Node) -> bool:
    """A Sink, or any node without outputs (it ends a branch of the graph)."""
    return isinstance(node, Sink) or not type(node).outputs

