"""A tiny OSC listener that sets an Event when one address arrives (python-osc, UDP, 127.0.0.1)."""

from __future__ import annotations

import logging
import threading
import time

from pythonosc.dispatcher import Dispatcher

from facegraph.plugins.net.osc_listener import OscListener

log = logging.getLogger("facegraph")

LOG_EVERY = 1.0   # seconds between two "received" lines


class OscTrigger:
    """Listens on (host, port) in a daemon thread; every message to `address` sets `event`.

    Port 0 picks a free port (see `port` after start). Raises OSError when it cannot bind.
    """

    def __init__(self, host: str, port: int, address: str, label: str = "osc"):
        self.event = threading.Event()
        self.label = label
        self.received, self._logged_count, self._logged_at = 0, 0, -LOG_EVERY
        dispatcher = Dispatcher()
        dispatcher.map(address, self._on_message)
        self.listener = OscListener(host, port, dispatcher, name=f"fg-{label}-osc")
        self.port = self.listener.port

    def _on_message(self, address: str, *args) -> None:
        # a burst (2,000 triggers from a script or a stranger) is one line a second, with its count
        now = time.monotonic()
        self.received += 1
        if now - self._logged_at >= LOG_EVERY:
            more = self.received - self._logged_count - 1
            log.info("%s: %s received%s", self.label, address, f" ({more} more since the last line)" if more else "")
            self._logged_at, self._logged_count = now, self.received
        self.event.set()

    def take(self) -> bool:
        """True once per trigger received since the last call."""
        if self.event.is_set():
            self.event.clear()
            return True
        return False

    def close(self) -> None:
        self.listener.close()
