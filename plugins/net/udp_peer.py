"""UdpPeer: one connected UDP socket per receiver, so a closed port is seen instead of sending into the void.

An unconnected UDP socket never hears the ICMP "port unreachable" a host answers when nothing
listens: `sendto` succeeds frame after frame and the run ends "sent 20 frames". A connected
socket gets that answer as an error on its next send (Linux and macOS: ECONNREFUSED; Windows:
WSAECONNRESET), which the sinks count and report. A host that drops datagrams silently (a
firewall) still cannot be told from one that reads them: UDP has no acknowledgement.
"""

from __future__ import annotations

import socket

from facegraph.engine import NodeError

# What a send raises when the peer's host answered an earlier datagram with "port unreachable".
REFUSALS = (ConnectionRefusedError, ConnectionResetError)


class TargetRefused(ConnectionRefusedError):
    """A datagram not sent: the receiver's host said nothing listens on the port."""


def resolve(host: str, port: int, field: str = "host") -> tuple[int, tuple]:
    """(address family, socket address) of host:port for UDP, or a NodeError naming the config field."""
    try:
        family, _, _, _, address = socket.getaddrinfo(host, port, type=socket.SOCK_DGRAM)[0]
    except socket.gaierror as exc:
        raise NodeError(f"config '{field}': cannot resolve {host!r}: {exc.strerror}") from None
    return family, address


class UdpPeer:
    """A UDP socket connected to one receiver; `send` raises TargetRefused on a refusal.

    Other OSErrors (BlockingIOError for a full buffer of a non-blocking peer, an unreachable
    network) pass through, for the caller to count. `refused` counts the datagrams refusals cost.
    """

    def __init__(self, family: int, address: tuple, blocking: bool = False):
        self.address = address
        self.sock = socket.socket(family, socket.SOCK_DGRAM)
        self.sock.setblocking(blocking)
        if family == socket.AF_INET:
            # a subnet's broadcast address (192.168.1.255) reaches every receiver on it; unicast is unaffected
            self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_BROADCAST, 1)
        try:
            self.sock.connect(address)   # no packet is sent: it fixes the peer, so ICMP errors reach us
        except OSError as exc:
            self.sock.close()
            raise NodeError(f"cannot send to {describe(address)}: {exc.strerror or exc}") from None
        self.refused = 0

    @classmethod
    def to(cls, host: str, port: int, field: str = "host", blocking: bool = False) -> "UdpPeer":
        return cls(*resolve(host, port, field), blocking=blocking)

    def send(self, data: bytes) -> None:
        try:
            self.sock.send(data)
        except REFUSALS:
            self.refused += 1
            raise TargetRefused(f"nothing listens at {describe(self.address)} (the host refused the datagram: "
                                f"is the receiver running and set to this port?)") from None

    def close(self) -> None:
        self.sock.close()

    @property
    def refusals(self) -> str:
        """'' or "N refused: nothing was listening", for a sink's summary line at close."""
        return f"{self.refused} refused: nothing was listening" if self.refused else ""


def describe(address: tuple) -> str:
    """host:port, with IPv6 hosts in brackets."""
    host, port = address[0], address[1]
    return f"[{host}]:{port}" if ":" in host else f"{host}:{port}"


def free_udp_port(host: str = "127.0.0.1") -> int:
    """A UDP port free right now (the OS picks it; a race with another program is possible but rare)."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        sock.bind((host, 0))
        return sock.getsockname()[1]
