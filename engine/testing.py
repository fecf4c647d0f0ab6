"""In-memory source and sink, so any node can be tested without I/O (as bytewax's testing module).

    from facegraph.engine.testing import ListSource, CollectSink, Pause, run_nodes
    items = run_nodes(MyFilter, {"gain": 2}, [w1, w2])   # -> the values MyFilter emitted

`ListSource` emits its `items` (a `Pause(seconds)` item waits instead of emitting; a
`Packet` item is sent with its own seq/t); `CollectSink` appends every Packet it receives
to `CollectSink.buckets[bucket]`.
"""

from __future__ import annotations

import itertools
import time
from dataclasses import dataclass
from typing import Any, ClassVar

from .config import Field, Schema
from .errors import ConfigError
from .node import Input, Node, Output, Sink, Source
from .packet import Packet
from .ports import ANY, port_type_named, port_type_names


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
        period = 1.0 / self.config.fps if self.config.fps else 0.0
        for item in self.config.items:
            if isinstance(item, Pause):
                if not self.ctx.sleep(item.seconds):
                    return
                continue
            if period and seq and not self.ctx.sleep(period):
                return
            yield item if isinstance(item, Packet) else self.packet(item, seq)
            seq += 1


class CollectSink(Sink):
    """Appends every received Packet to `CollectSink.buckets[bucket]`."""

    type_name = "testing.collect"
    inputs = {"in": Input(ANY, "anything")}
    config_schema = Schema(bucket=Field(str, "default", "name of the list to append to"),
                           ms=Field(float, 0.0, "sleep per packet (a slow consumer)", min=0))
    buckets: ClassVar[dict[str, list[Packet]]] = {}

    def open(self, ctx):
        super().open(ctx)
        self.items = CollectSink.buckets.setdefault(self.config.bucket, [])

    def process(self, packets):
        if self.config.ms:
            time.sleep(self.config.ms / 1000)
        self.items.append(packets["in"])


TESTING_TYPES = [ListSource, CollectSink]
_bucket_ids = itertools.count()


def run_nodes(node_cls: type[Node], config: dict[str, Any] | None, items: list[Any],
              input_type: str = "Any", mode: str = "offline", port: str | None = None) -> list[Any]:
    """Run `items` through one node (input `port`, default its first) and return what it emitted."""
    from .graph import build_graph

    bucket = f"run_nodes-{next(_bucket_ids)}"
    in_port = port or next(iter(node_cls.inputs))
    out_port = next(iter(node_cls.outputs))
    spec = {"version": 1, "mode": mode, "nodes": [
        {"id": "src", "type": "testing.list", "config": {"items": items, "type": input_type}},
        {"id": "node", "type": node_cls.type_name, "config": config or {}, "inputs": {in_port: "src.out"}},
        {"id": "sink", "type": "testing.collect", "config": {"bucket": bucket}, "inputs": {"in": f"node.{out_port}"}},
    ]}
    result = build_graph(spec, extra_types=[*TESTING_TYPES, node_cls]).run()
    if result.exit_code != 0:
        raise RuntimeError(result.message)
    return [p.value for p in CollectSink.buckets.pop(bucket, [])]
