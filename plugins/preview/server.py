"""The preview's HTTP + WebSocket server: websockets' sync server, one thread per connection.

GET /            the page (static/index.html), GET /static/... its scripts and three.js,
GET /rig/NAME    the rig's glTF and buffers (rig_asset.py), GET /ws the WebSocket.
Every response comes from bytes held in memory; nothing the page sends names a file.
Each viewer has its own sender thread and bounded queue (viewer.py), so a tab that stops
reading only fills its own queue (drops counted) and never holds up `broadcast`.
Messages from the page are JSON objects `{"type": ...}` handed to `on_command`; anything else
(binary, not JSON, unknown type, over 4 KB) is ignored and counted in `malformed`.
"""

from __future__ import annotations

import base64
import errno
import hashlib
import json
import logging
import re
import socket
import threading
import time
from collections.abc import Callable
from email.utils import formatdate
from pathlib import Path

from websockets.datastructures import Headers
from websockets.exceptions import ConnectionClosed
from websockets.http11 import Response
from websockets.sync.server import serve

from facegraph.plugins.preview.guard import Guard
from facegraph.plugins.preview.rig_asset import TYPES, RigAsset
from facegraph.plugins.preview.viewer import Viewer

log = logging.getLogger("facegraph")
# websockets logs every HTTP answer at INFO ("connection rejected (200 OK)"); keep only its warnings
_ws_log = logging.getLogger("facegraph.preview.websockets")
_ws_log.setLevel(logging.WARNING)

STATIC = Path(__file__).with_name("static")
CONTENT_TYPES = {".html": "text/html; charset=utf-8", ".js": "text/javascript; charset=utf-8",
                 ".css": "text/css; charset=utf-8", "": "text/plain; charset=utf-8", **TYPES}
MAX_COMMAND = 4096      # a command is a few dozen bytes; longer ones are ignored (counted)
MAX_FRAME = 64 * 1024   # websockets closes a connection whose message exceeds this (code 1009)
STATS_INTERVAL = 1.0   # seconds between a viewer's own stats messages (its drops)
_IMPORTMAP = re.compile(r'<script type="importmap">(.*?)</script>', re.S)


MAX_CONNECTIONS = 32     # a page load takes ~6 (each file, then the WebSocket); 400 idle ones made 800 threads
OPEN_TIMEOUT = 5.0       # seconds a connection may take to send its request (idle ones are closed)
_OUT_OF_RESOURCES = {errno.EMFILE, errno.ENFILE, errno.ENOBUFS, errno.ENOMEM}


class _Listener(socket.socket):
    """The listening socket, made to keep serving: websockets' accept loop ends for good on the first
    failed accept(), so running out of descriptors (a flood under `ulimit -n`) stopped the page for the
    rest of the run. Here that waits for descriptors to come back; a connection over `limit()` open
    ones is closed at once, so a flood of idle connections costs no thread each."""

    limit = staticmethod(lambda: False)

    def accept(self):
        while True:
            try:
                connection, address = super().accept()
            except OSError as exc:
                if exc.errno in _OUT_OF_RESOURCES and self.fileno() != -1:
                    time.sleep(0.1)
                    continue
                raise
            if self.limit():
                connection.close()
                continue
            return connection, address


def _listen(host: str, port: int) -> _Listener:
    base = socket.create_server((host, port), family=socket.AF_INET6 if ":" in host else socket.AF_INET)
    return _Listener(base.family, base.type, base.proto, fileno=base.detach())


def _static_files() -> dict[str, bytes]:
    """{url path: bytes} of every file under static/ (the page, its script, three.js and licence)."""
    return {"/static/" + p.relative_to(STATIC).as_posix(): p.read_bytes()
            for p in sorted(STATIC.rglob("*")) if p.is_file()}


class PreviewServer:
    """Serves the page on (host, port); port 0 picks a free one (see `port`, `url`).

    `hello()` gives the first message of each new viewer; `on_command(viewer, message)`
    handles a page's command and returns the reply object (or None). OSError when it cannot bind.
    """

    def __init__(self, host: str, port: int, rig: RigAsset | None, hello: Callable[[], dict],
                 on_command: Callable[[Viewer, dict], dict | None], queue: int = 8,
                 other_rigs: tuple[RigAsset, ...] = ()):
        self.rig, self.hello, self.on_command, self.capacity = rig, hello, on_command, queue
        # every rig the page may show, by path under /rig/ (the configured one and the mappers' own)
        self.rig_files = {path: data for asset in (rig, *other_rigs) if asset is not None
                          for path, data in asset.served().items()}
        self.files = _static_files()
        page = self.files["/static/index.html"]
        importmap = _IMPORTMAP.search(page.decode()).group(1).encode()
        self.script_hash = base64.b64encode(hashlib.sha256(importmap).digest()).decode()
        self.viewers: set[Viewer] = set()
        self.lock = threading.Lock()
        self.refused = 0        # requests refused by the Host/Origin checks
        self.malformed = 0      # page messages ignored
        self.connections = 0
        self.open_connections: dict = {}   # connection -> its Viewer
        self._dropped_closed = 0
        listener = _listen(host, port)
        self.server = serve(self._handle, sock=listener, process_request=self._process_request,
                            compression=None, max_size=MAX_FRAME, close_timeout=1.0, logger=_ws_log,
                            server_header=None, open_timeout=OPEN_TIMEOUT)
        listener.limit = self._full
        self.port = self.server.socket.getsockname()[1]
        self.host = host
        self.guard = Guard(host, self.port)
        shown = f"[{host}]" if ":" in host else ("127.0.0.1" if host == "0.0.0.0" else host)
        self.url = f"http://{shown}:{self.port}/"
        self.thread = threading.Thread(target=self.server.serve_forever, name="fg-preview-http", daemon=True)
        self.thread.start()

    def _full(self) -> bool:
        """MAX_CONNECTIONS are open. websockets keeps every handler thread it ever started (to join them at
        shutdown); the finished ones are let go here, so the set is the open connections."""
        threads = self.server.handler_threads
        with self.server.lock:
            threads.difference_update([t for t in threads if t.ident is not None and not t.is_alive()])
            return len(threads) >= MAX_CONNECTIONS

    # --- HTTP ---------------------------------------------------------------------------------
    def _response(self, status: int, body: bytes, content_type: str, host: str = "") -> Response:
        headers = Headers([
            ("Date", formatdate(usegmt=True)), ("Connection", "close"), ("Content-Length", str(len(body))),
            ("Content-Type", content_type), ("Cache-Control", "no-store"), ("X-Content-Type-Options", "nosniff"),
            ("Referrer-Policy", "no-referrer"), ("Cross-Origin-Resource-Policy", "same-origin"),
            ("Content-Security-Policy",
             f"default-src 'none'; script-src 'self' 'sha256-{self.script_hash}'; style-src 'self'; "
             f"img-src 'self' blob: data:; connect-src 'self' ws://{host}; frame-ancestors 'none'; "
             "base-uri 'none'; form-action 'none'"),
        ])
        phrase = {200: "OK", 403: "Forbidden", 404: "Not Found", 405: "Method Not Allowed"}[status]
        return Response(status, phrase, headers, body)

    def _text(self, status: int, text: str) -> Response:
        return self._response(status, (text + "\n").encode(), CONTENT_TYPES[""])

    def _process_request(self, connection, request) -> Response | None:
        host = request.headers.get("Host")
        path = request.path.split("?", 1)[0]
        websocket = path == "/ws"
        reason = self.guard.refusal(host, request.headers.get("Origin"), websocket)
        if reason is not None:
            with self.lock:
                self.refused += 1
            log.warning("preview: refused a request for %s: %s", path[:80], reason)
            return self._text(403, f"refused: {reason}")
        if websocket:
            return None   # go on with the WebSocket handshake
        if path == "/":
            path = "/static/index.html"
        body = self.files.get(path)
        if body is None and path.startswith("/rig/"):
            body = self.rig_files.get(path[len("/rig/"):])
        if body is None:
            return self._text(404, "not found")
        return self._response(200, body, CONTENT_TYPES.get(Path(path).suffix, "application/octet-stream"), host)

    # --- WebSocket ----------------------------------------------------------------------------
    def _handle(self, connection) -> None:
        viewer = Viewer(self.capacity)
        with self.lock:
            self.viewers.add(viewer)
            self.open_connections[connection] = viewer
            self.connections += 1
        reader = threading.Thread(target=self._read, args=(connection, viewer), name="fg-preview-read", daemon=True)
        next_stats = time.monotonic() + STATS_INTERVAL
        try:
            connection.send(json.dumps(self.hello()))   # always the first message
            reader.start()
            while not viewer.closed:
                item = viewer.take(STATS_INTERVAL)
                now = time.monotonic()
                viewer.sending = True   # a send that does not return means the tab stopped reading
                if now >= next_stats:
                    next_stats = now + STATS_INTERVAL
                    connection.send(json.dumps({"type": "stats", "dropped": viewer.dropped,
                                                "malformed": viewer.malformed, "sent": viewer.sent}))
                if item is not None:
                    for message in item:
                        connection.send(message)
                    viewer.sent += 1
                viewer.sending = False
        except (ConnectionClosed, OSError):
            pass
        finally:
            viewer.close()
            with self.lock:
                if viewer in self.viewers:
                    self._dropped_closed += viewer.dropped
                self.viewers.discard(viewer)
                self.open_connections.pop(connection, None)

    def _read(self, connection, viewer: Viewer) -> None:
        try:
            for message in connection:
                command = _command(message)
                try:
                    if command is None:
                        raise ValueError("not a JSON object with a type")
                    reply = self.on_command(viewer, command)
                except ValueError as exc:
                    viewer.malformed += 1
                    with self.lock:
                        self.malformed += 1
                    log.debug("preview: ignored a malformed message: %s", exc)
                    continue
                if reply is not None:
                    viewer.offer([json.dumps(reply)])
        except (ConnectionClosed, OSError):
            pass
        finally:
            viewer.close()   # the sender thread ends too: a closed tab costs nothing

    # --- graph side ---------------------------------------------------------------------------
    def has_viewers(self) -> bool:
        return bool(self.viewers)

    def broadcast(self, make: Callable[[], list]) -> None:
        """Offer the item `make()` builds to every viewer; never blocks on a viewer.

        When no viewer has room (every tab stalled), `make` is not called and each viewer counts
        a drop: a tab that stopped reading costs no encoding at all.
        """
        with self.lock:
            viewers = list(self.viewers)
        if not any(viewer.has_room() for viewer in viewers):
            for viewer in viewers:
                viewer.count_drop()
            return
        item = make()
        for viewer in viewers:
            viewer.offer(item)

    def dropped_total(self) -> int:
        """Messages dropped for slow viewers, closed ones included."""
        with self.lock:
            return self._dropped_closed + sum(v.dropped for v in self.viewers)

    def close(self) -> None:
        """Stop serving; a tab that stopped reading is cut off, never waited for."""
        with self.lock:
            viewers = list(self.viewers)
            stuck = [c for c, v in self.open_connections.items() if v.sending]
        for viewer in viewers:
            viewer.close()
        # websockets' shutdown sends each tab a close frame and waits for every handler: a tab that
        # stopped reading has a full socket, so that send would block forever. Tabs caught in a send
        # are cut off now; the others get a moment to close cleanly, then are cut off too.
        for connection in stuck:
            _abort(connection)
        closing = threading.Thread(target=self.server.shutdown, name="fg-preview-close", daemon=True)
        closing.start()
        closing.join(timeout=1.0)
        with self.lock:
            connections = list(self.open_connections)
        for connection in connections:
            _abort(connection)
        closing.join(timeout=2.0)
        self.thread.join(timeout=2.0)


def _abort(connection) -> None:
    # a viewer that stopped reading blocks its sender in send(); shutting the socket ends it now
    try:
        connection.socket.shutdown(socket.SHUT_RDWR)
    except OSError:
        pass


def _command(message) -> dict | None:
    """The page's command as a dict with a string `type`, or None for anything malformed."""
    if not isinstance(message, str) or len(message) > MAX_COMMAND:
        return None
    try:
        value = json.loads(message)
    except (ValueError, RecursionError):
        return None
    if not isinstance(value, dict) or not isinstance(value.get("type"), str):
        return None
    return value
