"""A python-osc UDP server on its own daemon thread: the one listener every OSC-controlled node uses."""

from __future__ import annotations

import logging
import threading

from pythonosc.dispatcher import Dispatcher
from pythonosc.osc_server import BlockingOSCUDPServer

log = logging.getLogger("facegraph")


class _PythonOscOnce(logging.Filter):
    """python-osc logs a root-logger warning for every unknown argument type: a flood a sender controls.

    Each distinct warning passes once; records from elsewhere are untouched.
    """

    def __init__(self):
        super().__init__()
        self.seen: set[str] = set()

    def filter(self, record: logging.LogRecord) -> bool:
        if "pythonosc" not in record.pathname:
            return True
        message = record.getMessage()
        if message in self.seen or len(self.seen) > 100:
            return False
        self.seen.add(message)
        return True


_ONCE = _PythonOscOnce()


class _Guarded:
    """The dispatcher as the server calls it, where no datagram can raise or stall.

    python-osc raises UnicodeDecodeError (and more) for some malformed datagrams, which
    socketserver prints as a traceback; each kind of failure is logged once here instead.
    """

    def __init__(self, dispatcher: Dispatcher, name: str):
        self.dispatcher = dispatcher
        self.name = name
        self.seen: set[str] = set()

    def call_handlers_for_packet(self, data: bytes, client) -> list:
        try:
            return self.dispatcher.call_handlers_for_packet(data, client)
        except Exception as exc:   # a datagram from anyone on the port: never the listener's end
            kind = type(exc).__name__
            if kind not in self.seen:
                self.seen.add(kind)
                log.warning("%s: ignored a malformed OSC datagram from %s:%s (%s: %s); further ones of this kind "
                            "are ignored silently", self.name, client[0], client[1], kind, str(exc)[:120])
            return []


class OscListener:
    """Serves `dispatcher` on (host, port) until `close()`; port 0 picks a free one (see `port`).

    Raises OSError when the address cannot be bound.
    """

    def __init__(self, host: str, port: int, dispatcher: Dispatcher, name: str, poll_interval: float = 0.05):
        # A bundle's time tag would make a strict dispatcher sleep until then: one datagram
        # dated 2**63 froze the listener for good. Messages are handled when they arrive.
        dispatcher._strict_timing = False
        if _ONCE not in logging.getLogger().filters:
            logging.getLogger().addFilter(_ONCE)
        self.server = BlockingOSCUDPServer((host, port), _Guarded(dispatcher, name))
        self.port = self.server.server_address[1]
        self.thread = threading.Thread(target=self.server.serve_forever, kwargs={"poll_interval": poll_interval},
                                       name=name, daemon=True)
        self.thread.start()

    def send(self, dgram: bytes, client) -> None:
        """A reply from the listening socket, so it reaches the sender's own port."""
        self.server.socket.sendto(dgram, client)

    def close(self) -> None:
        self.server.shutdown()
        self.server.server_close()
        self.thread.join(timeout=2.0)
