"""Helpers for ZeroMQ tests with real sockets: a receiving graph writing JSON lines, raw peers."""

from __future__ import annotations

import json
import socket
import time
from pathlib import Path

import zmq

from facegraph.engine.testing import Running
from tests.support import free_port


class Receiver(Running):
    """source.zmq (config `rx`) -> sink.jsonl, running in the background (engine/testing.py's Running);
    `seqs()` reads what arrived."""

    def __init__(self, path: Path, rx: dict, mode: str = "live"):
        self.path = path
        super().__init__({"version": 1, "mode": mode, "nodes": [
            {"id": "rx", "type": "source.zmq", "config": rx},
            {"id": "out", "type": "sink.jsonl", "inputs": {"in": {"from": "rx.out", "policy": "block"}},
             "config": {"path": str(path)}}]})

    def lines(self) -> list[dict]:
        if not self.path.exists():
            return []
        return [json.loads(line) for line in self.path.read_text().splitlines() if line.endswith("}")]

    def seqs(self) -> list[int]:
        return [line["seq"] for line in self.lines()]

    def errors(self) -> int:
        return self.stats("rx").errors

    def wait_for(self, condition, timeout: float = 20.0) -> None:
        """Running.wait_for, saying what arrived when the condition is not reached."""
        try:
            super().wait_for(condition, timeout)
        except AssertionError:
            raise AssertionError(f"condition not reached; received {self.seqs()}") from None


def publisher(endpoint: str, bind: bool = False, keys: tuple[bytes, bytes] | None = None,
              server_key: bytes | None = None, curve_server: bool = False):
    """A raw XPUB peer (it sees subscriptions): plaintext, or a CURVE client/server with `keys`."""
    pub = zmq.Context.instance().socket(zmq.XPUB)
    pub.setsockopt(zmq.XPUB_VERBOSE, 1)
    pub.linger = 0
    if keys is not None:
        pub.curve_publickey, pub.curve_secretkey = keys
        if server_key is not None:
            pub.curve_serverkey = server_key
        if curve_server:   # setting it to 0 would turn CURVE off again (libzmq resets the mechanism)
            pub.curve_server = True
    (pub.bind if bind else pub.connect)(endpoint)
    return pub


def wait_subscribed(pub, timeout_ms: int = 10000) -> bool:
    """True once a subscription (b'\\x01') arrived at an XPUB within the timeout."""
    deadline = time.monotonic() + timeout_ms / 1000
    while (left := deadline - time.monotonic()) > 0:
        if pub.poll(int(left * 1000)) and pub.recv()[:1] == b"\x01":
            return True
    return False


def tcp_endpoint() -> str:
    """A loopback TCP endpoint nothing listens on right now."""
    return f"tcp://127.0.0.1:{free_port(socket.SOCK_STREAM)}"
