"""sink.zmq: publishes packets as versioned msgpack messages (see facegraph.plugins.net.wire)."""

from __future__ import annotations

import logging

import zmq

from facegraph.engine import Field, Input, Schema, Sink
from facegraph.plugins.net import zmq_curve
from facegraph.plugins.net.zmq_endpoint import attach, check_endpoint, warn_if_exposed
from facegraph.plugins.net.wire import encode_end, encode_packet

log = logging.getLogger("facegraph")


class ZmqSink(Sink):
    """Publishes every packet on a ZeroMQ PUB socket as a msgpack message (schema v1).

    Encodes Weights, frames (raw, or JPEG with `jpeg_quality` > 0), Faces, Landmarks,
    Expression and plain values. PUB drops for slow subscribers beyond `hwm` (ZeroMQ's
    rule); `wait_subscribers` holds the first packet until that many subscribers joined,
    so nothing is lost to ZeroMQ's slow-joiner gap. On close an `end` message is sent. With
    `curve_key` only the listed peers can subscribe, and the link is encrypted (docs/security.md).
    """

    type_name = "sink.zmq"
    chainable = True   # cheap, never blocks: may run on the thread of the node before it
    inputs = {"in": Input(doc="any packet")}
    config_schema = Schema(
        endpoint=Field(str, "tcp://127.0.0.1:5555", "ZeroMQ endpoint"),
        bind=Field(bool, True, "bind the endpoint (false: connect to a bound SUB)"),
        conflate=Field(bool, False, "keep only the newest unsent message (live)"),
        hwm=Field(int, 1000, "send high-water mark: messages queued per subscriber", min=1),
        jpeg_quality=Field(int, 0, "JPEG-compress frames at this quality; 0 = raw pixels", min=0, max=100),
        wait_subscribers=Field(int, 0, "before the first packet, wait for this many subscribers", min=0),
        linger=Field(float, 1.0, "seconds to keep sending queued messages at close", min=0),
        **zmq_curve.FIELDS,
    )

    @classmethod
    def check_config(cls, config) -> None:
        check_endpoint(config.endpoint)
        zmq_curve.check_config(config)

    def open(self, ctx):
        super().open(ctx)
        cfg = self.config
        self.socket = zmq.Context.instance().socket(zmq.XPUB)  # a PUB that also sees subscriptions
        self.socket.setsockopt(zmq.XPUB_VERBOSE, 1)
        self.socket.setsockopt(zmq.SNDHWM, cfg.hwm)
        self.socket.setsockopt(zmq.LINGER, int(cfg.linger * 1000))
        if cfg.conflate:
            self.socket.setsockopt(zmq.CONFLATE, 1)
        self._domain = zmq_curve.secure(self.socket, cfg, self.id)
        try:
            attach(self.socket, cfg.endpoint, cfg.bind)
        except Exception:
            zmq_curve.release(self._domain)
            raise
        warn_if_exposed(self.id, cfg.endpoint, cfg.bind, bool(cfg.curve_key))
        self.subscribers = 0
        self.sent = 0

    def _take_subscriptions(self) -> None:
        while True:
            try:
                event = self.socket.recv(zmq.NOBLOCK)
            except zmq.Again:
                return
            if event[:1] == b"\x01":
                self.subscribers += 1
            elif event[:1] == b"\x00":
                self.subscribers = max(0, self.subscribers - 1)

    def process(self, packets):
        packet = packets["in"]
        if self.sent == 0 and self.config.wait_subscribers:
            self._take_subscriptions()
            while self.subscribers < self.config.wait_subscribers and self.ctx.sleep(0.01):
                self._take_subscriptions()
        data = encode_packet(packet.value, packet.seq, packet.t, packet.source, self.config.jpeg_quality)
        self.socket.send(data, copy=len(data) < 65536)
        self.sent += 1

    def close(self):
        socket = getattr(self, "socket", None)
        if socket is None:
            return
        try:
            socket.send(encode_end(self.id), zmq.NOBLOCK)
        except zmq.ZMQError:
            pass  # queue full: receivers will not see the end marker
        socket.close()
        zmq_curve.release(getattr(self, "_domain", None))
        log.info("sink '%s': sent %d packets to %s", self.id, self.sent, self.config.endpoint)
