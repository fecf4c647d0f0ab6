"""Who may talk to the preview server: the Host header (DNS rebinding) and the Origin (other sites).

A page on another site can make a browser open ws://127.0.0.1:PORT or, through DNS
rebinding, make evil.example resolve to 127.0.0.1. Both are refused here: the Host header
must name the bound address itself (or `localhost` for a loopback bind), and an Origin, when
the browser sends one, must be the page's own (`http://` + that Host). A WebSocket without an
Origin is refused too: browsers always send one, so only a non-browser client lacks it.
"""

from __future__ import annotations

import ipaddress
import re

_HOST = re.compile(r"^(\[[0-9a-fA-F:.]+\]|[A-Za-z0-9.-]+)(?::(\d{1,5}))?$")


def is_loopback(host: str) -> bool:
    """True for 127.0.0.0/8, ::1 and `localhost`."""
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host.strip("[]")).is_loopback
    except ValueError:
        return False


def _is_ip(name: str) -> bool:
    try:
        ipaddress.ip_address(name.strip("[]"))
        return True
    except ValueError:
        return False


class Guard:
    """Checks requests against the bound `host` and `port`; `refusal(...)` says why one is refused."""

    def __init__(self, host: str, port: int):
        self.host, self.port = host, port
        self.wildcard = host in ("0.0.0.0", "::")
        bound = f"[{host}]" if ":" in host else host
        self.names = {bound.lower()}
        if is_loopback(host):
            self.names.add("localhost")

    def host_ok(self, header: str | None) -> bool:
        """The Host header names this server: the bound address (any IP literal on a wildcard bind)."""
        match = _HOST.match(header or "")
        if not match:
            return False
        name, port = match.group(1).lower(), match.group(2)
        if port is not None and int(port) != self.port:
            return False
        if port is None and self.port != 80:
            return False
        # On 0.0.0.0 the page is reached by this machine's addresses; an IP literal cannot be
        # rebound, a domain name can, so only literals (and localhost) pass.
        return name in self.names or (self.wildcard and (_is_ip(name) or name == "localhost"))

    def refusal(self, host: str | None, origin: str | None, websocket: bool) -> str | None:
        """None when the request may proceed, else a short reason (sent back with 403)."""
        if not self.host_ok(host):
            return f"Host {host!r} is not this preview server"
        if origin is None:
            return "a WebSocket needs the page's Origin" if websocket else None
        if origin.lower() != f"http://{host}".lower():
            return f"Origin {origin!r} is not this preview page"
        return None
