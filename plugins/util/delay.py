"""util.delay: passes packets on after a fixed sleep (simulates a slow stage)."""

from __future__ import annotations

import time

from facegraph.engine import Field, Input, Node, Output, Schema
from facegraph.engine.ports import SameAs


class DelayNode(Node):
    """Sleeps `ms` per packet, then passes it on unchanged."""

    type_name = "util.delay"
    inputs = {"in": Input(doc="any packet")}
    outputs = {"out": Output(SameAs("in"), "the same packet")}
    config_schema = Schema(ms=Field(float, 0.0, "milliseconds to sleep per packet", min=0))

    @property
    def chainable(self) -> bool:
        """Only as a hop that costs nothing (ms: 0); a slow stage keeps its own thread, as it would."""
        return self.config.ms == 0

    def process(self, packets):
        if self.config.ms > 0:
            time.sleep(self.config.ms / 1000.0)
        return packets["in"].value
