"""UdpPeer: a connected UDP socket hears the host's "port unreachable"; what each platform raises for it."""

from __future__ import annotations

import socket

import pytest

from facegraph.engine import NodeError
from facegraph.plugins.net.udp_peer import REFUSALS, TargetRefused, UdpPeer, describe
from tests.support import free_port


def test_a_closed_port_is_refused_on_the_next_send():
    peer = UdpPeer.to("127.0.0.1", free_port(), blocking=True)   # nothing listens there
    try:
        peer.send(b"frame 1")            # goes out; the host answers "port unreachable"
        with pytest.raises(TargetRefused, match=r"nothing listens at 127\.0\.0\.1:\d+"):
            peer.send(b"frame 2")        # the answer comes back as this send's error
    finally:
        peer.close()
    assert peer.refused == 1


def test_a_listening_receiver_gets_every_datagram():
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as receiver:
        receiver.bind(("127.0.0.1", 0))
        receiver.settimeout(5)
        peer = UdpPeer.to("127.0.0.1", receiver.getsockname()[1])
        try:
            for i in range(3):
                peer.send(b"frame %d" % i)
            assert [receiver.recv(100) for _ in range(3)] == [b"frame 0", b"frame 1", b"frame 2"]
        finally:
            peer.close()
    assert peer.refused == 0


def test_platform_errors_that_mean_refused():
    # Linux and macOS report ECONNREFUSED; Windows reports WSAECONNRESET (ConnectionResetError) for the
    # same ICMP answer on a connected UDP socket: both are a refusal, nothing else is.
    assert ConnectionRefusedError in REFUSALS and ConnectionResetError in REFUSALS
    assert not issubclass(BlockingIOError, REFUSALS) and not issubclass(TimeoutError, REFUSALS)


def test_an_unresolvable_host_is_one_line_naming_the_field():
    with pytest.raises(NodeError, match="config 'host': cannot resolve 'no-such-host.invalid'") as err:
        UdpPeer.to("no-such-host.invalid", 9000)
    assert "\n" not in str(err.value)


def test_ipv6_addresses_are_bracketed():
    assert describe(("::1", 9000, 0, 0)) == "[::1]:9000" and describe(("127.0.0.1", 9000)) == "127.0.0.1:9000"
