"""sink.null: consumes packets and does nothing (measuring, terminating unused outputs)."""

from facegraph.engine import Input, Sink


class NullSink(Sink):
    """Discards every packet (its stats still count them and their latency)."""

    type_name = "sink.null"
    chainable = True   # cheap, never blocks: may run on the thread of the node before it
    inputs = {"in": Input(doc="any packet")}

    def process(self, packets):
        return None
