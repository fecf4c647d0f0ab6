"""Talking to Maya's command port (sourceType="python"): safe command text and a lock-step client.

What Maya does (maya/app/general/CommandPort.py; see README "Maya"): a message is whatever one
recv(bufferSize) returns, with no terminator; a single-line message is eval()'d and, when that
returns None or raises, exec()'d again; the reply is str(result) + "\\n\\x00" and an error reply
is only str(exception). So the client sends one command, waits for its reply, then sends the
next; every command is one expression tuple ending in the sentinel 'fg:ok' (non-None, so never
run twice), and is kept shorter than bufferSize.
"""

from __future__ import annotations

import math
import re
import socket
from collections.abc import Iterable

SENTINEL = "fg:ok"
REPLY_END = b"\n\x00"
MAX_REPLY = 1024 * 1024   # a reply is a short str(result); a peer that never sends the NUL must not grow memory
MAX_NAME = 128

# A DAG path or node name with optional namespaces: |grp|ns:node, blendShape1, ns:face_bs.
NODE_NAME = re.compile(r"^\|?[A-Za-z_]\w*(:[A-Za-z_]\w*)*(\|[A-Za-z_]\w*(:[A-Za-z_]\w*)*)*$", re.ASCII)
# A blendShape weight: its alias (an identifier) or the plain index form w[3] / weight[3].
ATTR_NAME = re.compile(r"^([A-Za-z_]\w*|(w|weight)\[\d{1,5}\])$", re.ASCII)


class MayaUnavailable(ConnectionError):
    """The command port is closed, refused, reset or did not answer in time."""


def valid_node(name: str) -> bool:
    return len(name) <= MAX_NAME and bool(NODE_NAME.fullmatch(name))


def valid_attr(name: str) -> bool:
    return len(name) <= MAX_NAME and bool(ATTR_NAME.fullmatch(name))


def number(value: float) -> str:
    """A finite float as Python source; NaN/inf raise (Maya would see a NameError)."""
    value = float(value)
    if not math.isfinite(value):
        raise ValueError(f"refusing non-finite value {value}")
    return format(value, ".6g")


def weight_calls(node: str, attrs: Iterable[str], values: Iterable[float], key_time: int | None) -> list[str]:
    """One cmds call per weight; `node` and `attrs` must already be validated."""
    if key_time is None:
        return [f"cmds.setAttr('{node}.{a}',{number(v)})" for a, v in zip(attrs, values)]
    return [f"cmds.setKeyframe('{node}',attribute='{a}',time={int(key_time)},value={number(v)})"
            for a, v in zip(attrs, values)]


def pack_commands(calls: list[str], buffer_size: int) -> list[str]:
    """Join calls into as few sentinel commands as fit, each strictly shorter than buffer_size bytes."""
    limit = buffer_size - 1
    tail = f",'{SENTINEL}')[-1]"
    commands: list[str] = []
    current = ""
    for call in calls:
        candidate = f"{current},{call}" if current else f"({call}"
        if len((candidate + tail).encode()) <= limit:
            current = candidate
            continue
        if not current:
            raise ValueError(f"a single call is longer than buffer_size {buffer_size}: {call[:80]}...")
        commands.append(current + tail)
        current = f"({call}"
        if len((current + tail).encode()) > limit:
            raise ValueError(f"a single call is longer than buffer_size {buffer_size}: {call[:80]}...")
    if current:
        commands.append(current + tail)
    return commands


class CommandPort:
    """One persistent TCP connection to Maya, strictly one command in flight."""

    def __init__(self, host: str, port: int, reply_timeout: float, connect_timeout: float = 1.0):
        self.host, self.port = host, port
        self.reply_timeout = reply_timeout
        self.connect_timeout = connect_timeout
        self.sock: socket.socket | None = None
        self._buffer = b""

    @property
    def connected(self) -> bool:
        return self.sock is not None

    def connect(self) -> None:
        self.close()
        try:
            sock = socket.create_connection((self.host, self.port), timeout=self.connect_timeout)
        except OSError as exc:
            raise MayaUnavailable(f"cannot connect to {self.host}:{self.port}: {exc.strerror or exc}") from None
        sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        sock.settimeout(self.reply_timeout)
        self.sock, self._buffer = sock, b""

    def close(self) -> None:
        if self.sock is not None:
            try:
                self.sock.close()
            except OSError:
                pass
        self.sock, self._buffer = None, b""

    def execute(self, command: str) -> str:
        """Send one command and return Maya's reply text ('' from a noreturn port)."""
        if self.sock is None:
            raise MayaUnavailable("not connected")
        try:
            self.sock.sendall(command.encode("utf-8"))
            while b"\x00" not in self._buffer:
                chunk = self.sock.recv(65536)
                if not chunk:
                    raise MayaUnavailable("Maya closed the connection")
                self._buffer += chunk
                if len(self._buffer) > MAX_REPLY and b"\x00" not in self._buffer:
                    raise MayaUnavailable(f"a reply of over {MAX_REPLY:,} bytes without its NUL terminator: "
                                          "not Maya's command port?")
        except MayaUnavailable:
            self.close()
            raise
        except socket.timeout:
            self.close()  # a late reply would desynchronise lock-step: start over on a new connection
            raise MayaUnavailable(f"no reply within {self.reply_timeout} s (Maya busy?)") from None
        except OSError as exc:
            self.close()
            raise MayaUnavailable(f"connection lost: {exc.strerror or exc}") from None
        frame, _, self._buffer = self._buffer.partition(b"\x00")
        return frame.removesuffix(b"\n").decode("utf-8", errors="replace")
