"""source.zmq: receives the packets sink.zmq publishes, typed by config `type`."""

from __future__ import annotations

import logging
import time

import zmq
from zmq.utils.monitor import recv_monitor_message

from facegraph.engine import ConfigError, Field, Output, Schema, Source
from facegraph.engine.ports import ANY, port_type_named, port_type_names
from facegraph.plugins.net import zmq_curve
from facegraph.plugins.net.zmq_endpoint import attach, check_endpoint, is_local, warn_if_exposed
from facegraph.plugins.net.wire import WireError, decode_message

log = logging.getLogger("facegraph")


class ZmqSource(Source):
    """Receives sink.zmq's msgpack messages on a SUB socket; the output's type is config `type`.

    `seq` and `t` are the sender's (t is the sender's monotonic clock: comparable on one
    machine, not across machines). A malformed, oversized or wrongly typed message is
    dropped and counted as an error; a message over `max_bytes` is dropped by libzmq before it
    is read, and the connection that carried it closed (a connecting source reconnects). An
    `end` message stops this source when `stop_on_end` is true. With `curve_key` the link is
    authenticated and encrypted (CURVE; docs/security.md).
    """

    type_name = "source.zmq"
    outputs = {"out": Output(ANY, "the received values, of port type `type`")}
    config_schema = Schema(
        endpoint=Field(str, "tcp://127.0.0.1:5555", "ZeroMQ endpoint of the sender"),
        bind=Field(bool, False, "bind instead of connect (when the sender connects)"),
        type=Field(str, "Weights", "port type of the received values (Weights, Frame, Faces, ...)"),
        conflate=Field(bool, False, "keep only the newest message (live)"),
        hwm=Field(int, 1000, "receive high-water mark", min=1),
        max_bytes=Field(int, 64 * 1024 * 1024, "larger messages are dropped by libzmq (ZMQ_MAXMSGSIZE) and "
                        "their connection closed", min=64),
        stop_on_end=Field((bool, str), "auto", "stop when the sender says it closed: true, false, or auto (true "
                          "with CURVE, or in an offline graph on a local endpoint; false otherwise: an "
                          "unauthenticated peer's end message would stop the show)", choices=[True, False, "auto"]),
        **zmq_curve.FIELDS,
    )

    @classmethod
    def check_config(cls, config) -> None:
        check_endpoint(config.endpoint)
        if port_type_named(config.type) is None:
            raise ConfigError("type", f"unknown port type {config.type!r} (known: {', '.join(port_type_names())})")
        zmq_curve.check_config(config)
        if config.conflate and config.bind and config.curve_key:
            raise ConfigError("conflate", "not available on a binding CURVE source (libzmq conflates only a "
                                          "SUB, which loses CURVE peers); connect to the sender, or set hwm: 1")

    @classmethod
    def output_types(cls, config):
        return {"out": port_type_named(config.type)}

    def open(self, ctx):
        super().open(ctx)
        cfg = self.config
        # A bound SUB that is a CURVE server loses its subscription to peers that join later
        # (libzmq 4.3.5: nothing ever arrives); an XSUB resends it after each handshake instead.
        self._resubscribe = bool(cfg.bind and cfg.curve_key)
        self.socket = zmq.Context.instance().socket(zmq.XSUB if self._resubscribe else zmq.SUB)
        self.socket.setsockopt(zmq.RCVHWM, cfg.hwm)
        self.socket.setsockopt(zmq.LINGER, 0)
        if cfg.conflate:
            self.socket.setsockopt(zmq.CONFLATE, 1)
        if not self._resubscribe:
            self.socket.setsockopt(zmq.SUBSCRIBE, b"")
        self.socket.setsockopt(zmq.MAXMSGSIZE, cfg.max_bytes)   # libzmq drops it unread: no 1 GB buffer first
        self._domain = zmq_curve.secure(self.socket, cfg, self.id)
        self._monitor = self.socket.get_monitor_socket(_WATCHED | zmq.EVENT_HANDSHAKE_SUCCEEDED)
        try:
            attach(self.socket, cfg.endpoint, cfg.bind)
        except Exception:
            self._monitor.close(0)
            zmq_curve.release(self._domain)
            raise
        if self._resubscribe:
            self.socket.send(b"\x01")
        warn_if_exposed(self.id, cfg.endpoint, cfg.bind, bool(cfg.curve_key))
        self.received = 0
        self._reconnect_at = None
        self._logged_at = -1e9
        trusted = bool(cfg.curve_key) or (ctx.mode != "live" and is_local(cfg.endpoint))
        self._stop_on_end = cfg.stop_on_end is True or (cfg.stop_on_end == "auto" and trusted)

    def _decode(self, data: bytes):
        """The message, or None after counting why it was dropped."""
        try:
            return decode_message(data, self.config.type)
        except WireError as exc:
            self.ctx.count_error(WireError(f"message dropped: {exc}"))
        except Exception as exc:  # any other failure of a peer's bytes: a source never dies of a message
            self.ctx.count_error(WireError(f"message dropped: {type(exc).__name__}: {exc}"))
        return None

    def _watch(self) -> None:
        """Socket events: a failed handshake is a counted error; a closed connection is reopened.

        libzmq closes a connection for a message over max_bytes (or a protocol error) and, on the
        connecting side, never reopens it: the source reconnects itself, 0.5 s later.
        """
        event = recv_monitor_message(self._monitor)
        kind = event["event"]
        if kind == zmq.EVENT_HANDSHAKE_SUCCEEDED:
            if self._resubscribe:
                self.socket.send(b"\x01")
            return
        if kind in _HANDSHAKE_FAILED:
            why = "keys refused" if kind == zmq.EVENT_HANDSHAKE_FAILED_AUTH else "a plaintext or mismatched peer"
            self.ctx.count_error(WireError(f"handshake with a peer on {self.config.endpoint} failed ({why}); "
                                           f"nothing it sends is received"))
        if not self.config.bind:
            self._reconnect_at = time.monotonic() + 0.5
            if kind == zmq.EVENT_DISCONNECTED and time.monotonic() - self._logged_at > 5.0:
                self._logged_at = time.monotonic()
                log.info("node '%s': connection to %s closed (the sender stopped, or sent a message over "
                         "max_bytes); reconnecting", self.id, self.config.endpoint)

    def _reconnect(self) -> None:
        self._reconnect_at = None
        try:
            self.socket.disconnect(self.config.endpoint)
        except zmq.ZMQError:
            pass   # libzmq already dropped the endpoint
        self.socket.connect(self.config.endpoint)

    def produce(self):
        poller = zmq.Poller()
        poller.register(self.socket, zmq.POLLIN)
        poller.register(self._monitor, zmq.POLLIN)
        while not self.ctx.stop_requested():
            ready = dict(poller.poll(100))  # wake up regularly to notice a stop request
            if self._monitor in ready:
                self._watch()
            if self._reconnect_at is not None and time.monotonic() >= self._reconnect_at:
                self._reconnect()
            if self.socket not in ready:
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
        if socket is None or socket.closed:
            return
        monitor = getattr(self, "_monitor", None)
        if monitor is not None:
            socket.disable_monitor()
            monitor.close(0)
        socket.close(0)
        zmq_curve.release(getattr(self, "_domain", None))


_HANDSHAKE_FAILED = (zmq.EVENT_HANDSHAKE_FAILED_NO_DETAIL, zmq.EVENT_HANDSHAKE_FAILED_PROTOCOL,
                     zmq.EVENT_HANDSHAKE_FAILED_AUTH)
_WATCHED = zmq.EVENT_DISCONNECTED | _HANDSHAKE_FAILED[0] | _HANDSHAKE_FAILED[1] | _HANDSHAKE_FAILED[2]
