"""source.zmq: receives the packets sink.zmq publishes, typed by config `type`."""

from __future__ import annotations

import logging

import zmq

from facegraph.engine import ConfigError, Field, Output, Schema, Source
from facegraph.engine.hookspecs import hookimpl
from facegraph.engine.ports import ANY, port_type_named, port_type_names
from facegraph.plugins.net.zmq_endpoint import attach, check_endpoint
from facegraph.plugins.wire import WireError, decode_message

log = logging.getLogger("facegraph")


class ZmqSource(Source):
    """Receives sink.zmq's msgpack messages on a SUB socket; the output's type is config `type`.

    `seq` and `t` are the sender's (t is the sender's monotonic clock: comparable on one
    machine, not across machines). A malformed, oversized or wrongly typed message is
    dropped and counted as an error. An `end` message from the sender stops this source
    when `stop_on_end` is true.
    """

    type_name = "source.zmq"
    outputs = {"out": Output(ANY, "the received values, of port type `type`")}
    config_schema = Schema(
        endpoint=Field(str, "tcp://127.0.0.1:5555", "ZeroMQ endpoint of the sender"),
        bind=Field(bool, False, "bind instead of connect (when the sender connects)"),
        type=Field(str, "Weights", "port type of the received values (Weights, Frame, Faces, ...)"),
        conflate=Field(bool, False, "keep only the newest message (live)"),
        hwm=Field(int, 1000, "receive high-water mark", min=1),
        max_bytes=Field(int, 64 * 1024 * 1024, "larger messages are dropped and counted", min=64),
        stop_on_end=Field((bool, str), "auto", "stop when the sender says it closed: true, false, or auto (true in "
                          "offline graphs; false in live ones, where any peer's end message would stop the show)",
                          choices=[True, False, "auto"]),
    )

    @classmethod
    def check_config(cls, config) -> None:
        check_endpoint(config.endpoint)
        if port_type_named(config.type) is None:
            raise ConfigError("type", f"unknown port type {config.type!r} (known: {', '.join(port_type_names())})")

    @classmethod
    def output_types(cls, config):
        return {"out": port_type_named(config.type)}

    def open(self, ctx):
        super().open(ctx)
        cfg = self.config
        self.socket = zmq.Context.instance().socket(zmq.SUB)
        self.socket.setsockopt(zmq.RCVHWM, cfg.hwm)
        self.socket.setsockopt(zmq.LINGER, 0)
        if cfg.conflate:
            self.socket.setsockopt(zmq.CONFLATE, 1)
        self.socket.setsockopt(zmq.SUBSCRIBE, b"")
        attach(self.socket, cfg.endpoint, cfg.bind)
        self.received = 0
        self._stop_on_end = cfg.stop_on_end is True or (cfg.stop_on_end == "auto" and ctx.mode != "live")

    def _decode(self, data: bytes):
        """The message, or None after counting why it was dropped."""
        if len(data) > self.config.max_bytes:
            self.ctx.count_error(WireError(f"message of {len(data)} bytes exceeds max_bytes "
                                           f"{self.config.max_bytes}; dropped"))
            return None
        try:
            return decode_message(data, self.config.type)
        except WireError as exc:
            self.ctx.count_error(WireError(f"message dropped: {exc}"))
        except Exception as exc:  # any other failure of a peer's bytes: a source never dies of a message
            self.ctx.count_error(WireError(f"message dropped: {type(exc).__name__}: {exc}"))
        return None

    def produce(self):
        poller = zmq.Poller()
        poller.register(self.socket, zmq.POLLIN)
        while not self.ctx.stop_requested():
            if not poller.poll(100):  # wake up regularly to notice a stop request
                continue
            message = self._decode(self.socket.recv())
            if message is None:
                continue
            if message["kind"] == "end":
                if self._stop_on_end:
                    log.info("node '%s': sender '%s' ended after %d packets received", self.id,
                             message.get("source"), self.received)
                    return
                continue
            self.received += 1
            # the sender's capture time on the same machine's monotonic clock (the wire has no flag)
            yield self.packet(message["value"], message["seq"], float(message["t"]), captured=True)

    def close(self):
        socket = getattr(self, "socket", None)
        if socket is not None:
            socket.close(0)


@hookimpl
def facegraph_node_types():
    return [ZmqSource]
