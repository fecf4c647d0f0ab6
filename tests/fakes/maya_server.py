"""A fake Maya command port that frames, evaluates and replies as Maya's CommandPort.py does.

Behaviour (see /work/notes/protocols.md, section 1; read from Maya's own
maya/app/general/CommandPort.py, Python 2 version, Maya ~2015-2020; same structure in 2022-2025):

- TCP on 127.0.0.1; ONE client served at a time (a plain TCPServer), others wait in the backlog.
- No request terminator: one message = one recv(buffer_size); while a chunk is exactly
  buffer_size long, more is read (1.5 s timeout) and appended. Trailing NULs are stripped; an empty
  message closes the connection. `strict=True` (the documented rule) closes the connection without
  a reply when a message is longer than buffer_size.
- python mode: a single line is eval()'d; if that raises or returns None it is exec()'d again
  (Maya's double execution); an exception's reply is str(exception) only.
- Every reply is str(result) + "\\n\\x00".

`cmds` is a FakeCmds recording setAttr/setKeyframe on known blendShape nodes; unknown plugs raise
ValueError("No object matches name: X") like Maya. Hooks: reply_delay (a busy Maya),
close_after (drop the connection after N messages), stop()/start()/restart() on the same port.
"""

from __future__ import annotations

import re
import socket
import threading
import time
from collections.abc import Mapping, Sequence

from tests.fakes.restartable import Restartable

RESP_TERM = b"\n\x00"
_INDEXED = re.compile(r"^(w|weight)\[(\d+)\]$")


class FakeCmds:
    """The part of maya.cmds the Maya sink uses, on blendShape nodes with named weight aliases."""

    def __init__(self, nodes: Mapping[str, Sequence[str]]):
        self.nodes = {node: list(aliases) for node, aliases in nodes.items()}
        self.attrs: dict[str, float] = {}
        self.keys: list[tuple[str, str, float, float]] = []
        self.calls: list[tuple] = []
        self.lock = threading.Lock()

    def _attr(self, node: str, attr: str) -> str:
        aliases = self.nodes.get(node)
        if aliases is None:
            raise ValueError(f"No object matches name: {node}.{attr}")
        indexed = _INDEXED.match(attr)
        if indexed and int(indexed.group(2)) < len(aliases):
            return aliases[int(indexed.group(2))]
        if attr not in aliases:
            raise ValueError(f"No object matches name: {node}.{attr}")
        return attr

    def setAttr(self, plug, *values, **flags):  # noqa: N802 (Maya's name)
        node, _, attr = str(plug).partition(".")
        alias = self._attr(node, attr)
        if len(values) != 1 or not isinstance(values[0], (int, float)):
            raise RuntimeError(f"setAttr: expected one number for {plug}")
        with self.lock:
            self.attrs[f"{node}.{alias}"] = float(values[0])
            self.calls.append(("setAttr", f"{node}.{alias}", float(values[0])))
        return None

    def setKeyframe(self, node, attribute=None, time=None, value=None, **flags):  # noqa: N802
        alias = self._attr(str(node), str(attribute))
        with self.lock:
            self.keys.append((str(node), alias, float(time), float(value)))
            self.calls.append(("setKeyframe", f"{node}.{alias}", float(time), float(value)))
        return 1

    def getAttr(self, plug):  # noqa: N802
        node, _, attr = str(plug).partition(".")
        return self.attrs.get(f"{node}.{self._attr(node, attr)}", 0.0)

    def objExists(self, name):  # noqa: N802
        return str(name).partition(".")[0] in self.nodes


class FakeMayaServer(Restartable):
    """A restartable fake command port (python mode, optional minimal MEL mode)."""

    def __init__(self, nodes: Mapping[str, Sequence[str]] | None = None, port: int = 0,
                 buffer_size: int = 4096, strict: bool = True, source_type: str = "python",
                 reply_delay: float = 0.0, close_after: int | None = None, host: str = "127.0.0.1"):
        self.cmds = FakeCmds(nodes or {"blendShape1": ["jawOpen", "smile"]})
        self.host, self.port = host, port
        self.buffer_size = max(16, int(buffer_size))
        self.strict = strict
        self.source_type = source_type
        self.reply_delay = reply_delay
        self.close_after = close_after
        self.messages: list[str] = []      # every message evaluated, in order
        self.replies: list[str] = []
        self.connections = 0
        self.oversized = 0
        self._listener: socket.socket | None = None
        self._conn: socket.socket | None = None
        self._thread: threading.Thread | None = None
        self._stopping = threading.Event()

    # --- lifecycle ---------------------------------------------------------------------------
    def start(self) -> "FakeMayaServer":
        listener = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        listener.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        listener.bind((self.host, self.port))
        listener.listen(5)
        listener.settimeout(0.05)
        self.port = listener.getsockname()[1]
        self._listener = listener
        self._stopping.clear()
        self._thread = threading.Thread(target=self._serve, name="fake-maya", daemon=True)
        self._thread.start()
        return self

    def stop(self) -> None:
        """Close the port and any open connection (Maya quitting or commandPort(close=True))."""
        self._stopping.set()
        if self._thread is not None:
            self._thread.join(5)
        for sock in (self._conn, self._listener):
            if sock is not None:
                try:
                    sock.close()
                except OSError:
                    pass
        self._conn = self._listener = None

    # --- serving -----------------------------------------------------------------------------
    def _serve(self) -> None:
        while not self._stopping.is_set():
            try:
                conn, _ = self._listener.accept()
            except (socket.timeout, OSError):
                continue
            self.connections += 1
            self._conn = conn
            try:
                self._handle(conn)
            except OSError:
                pass
            finally:
                conn.close()
                self._conn = None

    def _receive(self, conn: socket.socket) -> bytes | None:
        """One message as Maya frames it, or None to close the connection."""
        conn.settimeout(0.05)
        while True:
            if self._stopping.is_set():
                return None
            try:
                chunk = conn.recv(self.buffer_size)
                break
            except socket.timeout:
                continue
        if not chunk:
            return None
        data = chunk.rstrip(b"\x00")
        if not data:
            return None
        while len(chunk) == self.buffer_size:
            conn.settimeout(1.5)
            try:
                chunk = conn.recv(self.buffer_size)
            except socket.timeout:
                break
            if not chunk:
                break
            data += chunk
        if self.strict and len(data) > self.buffer_size:
            self.oversized += 1
            return None
        return data

    def _handle(self, conn: socket.socket) -> None:
        handled = 0
        while not self._stopping.is_set():
            data = self._receive(conn)
            if data is None:
                return
            try:
                text = data.strip().decode("utf-8")
            except UnicodeDecodeError:
                return
            self.messages.append(text)
            if self.reply_delay:
                time.sleep(self.reply_delay)
            replies = self._python(text) if self.source_type == "python" else self._mel(text)
            for reply in replies:
                self.replies.append(reply)
                conn.sendall(reply.encode("utf-8") + RESP_TERM)
            handled += 1
            if self.close_after is not None and handled >= self.close_after:
                return

    def _python(self, text: str) -> list[str]:
        namespace = {"__builtins__": {}, "cmds": self.cmds}
        out = None
        if len(text.splitlines()) == 1:
            try:
                out = eval(text, namespace)  # noqa: S307 - a test double of Maya's own eval
            except Exception:
                pass
        if out is None:
            try:
                exec(text, namespace)  # noqa: S102 - Maya runs exec after a None/failed eval
            except Exception as exc:
                out = exc
        return [str(out)]

    def _mel(self, text: str) -> list[str]:
        # Minimal MEL: one reply per line; facegraph does not speak MEL.
        return ["" for _ in text.split("\n")]


def main() -> None:
    """Run a fake port for manual checks: python -m tests.fakes.maya_server --port 7001."""
    import argparse

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--port", type=int, default=7001)
    parser.add_argument("--node", default="blendShape1", help="blendShape node name")
    parser.add_argument("--aliases", default="jawOpen,smile", help="comma-separated weight aliases")
    args = parser.parse_args()
    server = FakeMayaServer({args.node: args.aliases.split(",")}, port=args.port).start()
    print(f"fake Maya command port on 127.0.0.1:{server.port}; Ctrl-C to stop", flush=True)
    seen = 0
    try:
        while True:
            time.sleep(0.5)
            for message in server.messages[seen:]:
                print(message, flush=True)
            seen = len(server.messages)
    except KeyboardInterrupt:
        server.stop()


if __name__ == "__main__":
    main()
