"""Shared by the preview tests: a live source the test steers, a graph running in a thread, Chromium."""

from __future__ import annotations

import base64
import os
import shutil
import socket
import threading
import time
from typing import ClassVar

import numpy as np
import pytest

from facegraph.engine import Field, Output, Schema, Source, testing
from facegraph.values.face import Expression, FaceExpression
from facegraph.engine.ports import FRAME
from facegraph.values.ports import EXPRESSION, WEIGHTS
from facegraph.values.weights import Weights

CHROMIUM = os.environ.get("FACEGRAPH_CHROMIUM", "/usr/bin/chromium")
# Playwright drives the system Chromium (no `playwright install`); SwiftShader gives WebGL without a GPU
CHROMIUM_ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                 "--disable-background-networking", "--disable-component-update", "--disable-sync",
                 "--use-angle=swiftshader", "--enable-unsafe-swiftshader"]


class Steered(Source):
    """Emits the weights (and an Expression of them) in `Steered.state[bucket]` with a frame whose
    colour changes every packet, `fps` a second, after `Steered.gates[bucket]` is set (when there is one)."""

    type_name = "testing.steered"
    outputs = {"frame": Output(FRAME), "weights": Output(WEIGHTS), "expression": Output(EXPRESSION)}
    config_schema = Schema(bucket=Field(str, "default"), fps=Field(float, 30.0, min=0),
                           count=Field(int, 0, min=0), width=Field(int, 160), height=Field(int, 120),
                           noise=Field(bool, False, "random pixels (large JPEGs) instead of one colour"))
    state: ClassVar[dict[str, dict[str, float]]] = {}
    gates: ClassVar[dict[str, threading.Event]] = {}
    regressor: ClassVar[str] = "test.set"

    def produce(self):
        cfg = self.config
        gate = self.gates.get(cfg.bucket)
        while gate is not None and not gate.wait(0.05):
            if self.ctx.stop_requested():
                return
        period = 1.0 / cfg.fps if cfg.fps else 0.0
        image = np.zeros((cfg.height, cfg.width, 3), np.uint8)
        if cfg.noise:
            image = np.random.default_rng(0).integers(0, 256, image.shape, np.uint8)
        n = 0
        while not cfg.count or n < cfg.count:
            if period and n and not self.ctx.sleep(period):
                return
            values = dict(self.state.get(cfg.bucket, {"x": 0.0}))
            frame = image.copy()
            if not cfg.noise:
                frame[:] = ((n * 40) % 256, 128, 255 - (n * 40) % 256)
            weights = Weights.from_dict(values)
            expression = Expression((FaceExpression(tuple(values), list(values.values())),), self.regressor)
            yield {"frame": self.packet(frame, n), "weights": self.packet(weights, n),
                   "expression": self.packet(expression, n)}
            n += 1


class Running(testing.Running):
    """The harness's live graph (engine/testing.py) with the Steered source, once the preview's page is up."""

    def __init__(self, spec: dict, preview: str = "pv"):
        super().__init__(spec, extra_types=[Steered])
        node = self.runtime.graph.nodes[preview]
        wait_for(lambda: hasattr(node, "url") or not self.thread.is_alive(), "the preview never opened")
        assert self.thread.is_alive(), f"the graph stopped: {self.result and self.result.message}"
        self.url = node.url
        self.preview = node


def wait_for(condition, message: str, timeout: float = 30.0) -> None:
    """A generous safety timeout, not a measurement."""
    deadline = time.monotonic() + timeout
    while not condition():
        assert time.monotonic() < deadline, message
        time.sleep(0.02)


def browser_or_skip():
    """Playwright's Chromium (the system package); skipped when absent unless FACEGRAPH_REQUIRE_BROWSER=1 (CI)."""
    required = os.environ.get("FACEGRAPH_REQUIRE_BROWSER") == "1"
    problem = None
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        problem = "the playwright package is not installed (pip install -e '.[test]')"
    if problem is None and not (os.path.exists(CHROMIUM) or shutil.which("chromium")):
        problem = f"no Chromium at {CHROMIUM} (apt-get install chromium; README set-up)"
    if problem:
        if required:
            pytest.fail(f"FACEGRAPH_REQUIRE_BROWSER=1 but {problem}")
        pytest.skip(problem)
    playwright = sync_playwright().start()
    executable = CHROMIUM if os.path.exists(CHROMIUM) else shutil.which("chromium")
    return playwright, playwright.chromium.launch(executable_path=executable, args=CHROMIUM_ARGS)


def raw_websocket(port: int, host: str, origin: str | None) -> tuple[socket.socket, str]:
    """A WebSocket handshake by hand (any Host, no Origin); returns the socket and the status line."""
    sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)   # before connecting: a small window, soon full
    sock.settimeout(10)
    sock.connect(("127.0.0.1", port))
    key = base64.b64encode(os.urandom(16)).decode()
    lines = [f"GET /ws HTTP/1.1", f"Host: {host}", "Upgrade: websocket", "Connection: Upgrade",
             f"Sec-WebSocket-Key: {key}", "Sec-WebSocket-Version: 13"] + ([f"Origin: {origin}"] if origin else [])
    sock.sendall(("\r\n".join(lines) + "\r\n\r\n").encode())
    head = b""
    while b"\r\n\r\n" not in head:
        chunk = sock.recv(1)
        if not chunk:
            break
        head += chunk
    return sock, head.split(b"\r\n", 1)[0].decode()
