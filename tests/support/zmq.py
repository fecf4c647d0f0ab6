"""Helpers for ZeroMQ tests with real sockets: a receiving graph writing JSON lines, raw peers."""

from __future__ import annotations

import json
import socket
import threading
import time
from pathlib import Path

import zmq

from facegraph.engine import build_graph
from facegraph.engine.runtime import Runtime


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Receiver:
    """source.zmq (config `rx`) -> sink.jsonl, running in a thread; `seqs()` reads what arrived."""

    def __init__(self, path: Path, rx: dict, mode: str = "live"):
        self.path = path
        spec = {"version": 1, "mode": mode, "nodes": [
            {"id": "rx", "type": "source.zmq", "config": rx},
            {"id": "out", "type": "sink.jsonl", "inputs": {"in": {"from": "rx.out", "policy": "block"}},
             "config": {"path": str(path)}}]}
        self.runtime = Runtime(build_graph(spec))
        self.result = None
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.thread.start()

    def _run(self):
        self.result = self.runtime.run()

    def lines(self) -> list[dict]:
        if not self.path.exists():
            return []
        return [json.loads(line) for line in self.path.read_text().splitlines() if line.endswith("}")]

    def seqs(self) -> list[int]:
        return [line["seq"] for line in self.lines()]

    def errors(self) -> int:
        return self.runtime.runners["rx"].stats.errors

    def wait_for(self, condition, timeout: float = 20.0) -> None:
        """A generous safety timeout, not a measurement."""
        deadline = time.monotonic() + timeout
        while not condition():
            assert time.monotonic() < deadline, f"condition not reached; received {self.seqs()}"
            time.sleep(0.02)

    def stop(self):
        self.runtime.request_stop()
        self.thread.join(10)
        assert not self.thread.is_alive()
        return self.result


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
