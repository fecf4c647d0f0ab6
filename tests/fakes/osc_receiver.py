"""A python-osc server that records what a sink sends, and a reader of raw datagrams (loopback only)."""

from __future__ import annotations

import socket
import threading

from pythonosc.dispatcher import Dispatcher
from pythonosc.osc_server import BlockingOSCUDPServer


class OscReceiver:
    """A python-osc UDP server recording (address, args) in arrival order."""

    def __init__(self):
        self.received = []
        self.done = threading.Condition()
        dispatcher = Dispatcher()
        dispatcher.set_default_handler(self._handle)
        # one thread, so arrival order is handling order (a thread per datagram reordered frames under load,
        # and the order tests failed now and then); a large buffer so a burst is not lost meanwhile
        self.server = BlockingOSCUDPServer(("127.0.0.1", 0), dispatcher)
        self.server.socket.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4 * 1024 * 1024)
        self.port = self.server.server_address[1]
        threading.Thread(target=self.server.serve_forever, daemon=True).start()

    def _handle(self, address, *args):
        with self.done:
            self.received.append((address, args))
            self.done.notify_all()

    def wait(self, count, timeout=10):
        with self.done:
            assert self.done.wait_for(lambda: len(self.received) >= count, timeout), self.received[-3:]
        return self.received

    def close(self):
        self.server.shutdown()
        self.server.server_close()


def datagrams(sock):
    out = []
    sock.settimeout(0.5)
    try:
        while True:
            out.append(sock.recv(65536))
    except socket.timeout:
        return out
