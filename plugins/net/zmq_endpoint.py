"""ZeroMQ endpoint checks shared by sink.zmq and source.zmq."""

from __future__ import annotations

import logging
import re

from facegraph.engine import ConfigError

log = logging.getLogger("facegraph")

_ENDPOINT = re.compile(r"^(tcp://(\*|\[[0-9a-fA-F:.]+\]|[A-Za-z0-9.\-]+):(\*|\d{1,5})|ipc://.+|inproc://.+)$")


def check_endpoint(endpoint: str, field: str = "endpoint") -> None:
    """Raise ConfigError unless `endpoint` looks like tcp://host:port, ipc://path or inproc://name."""
    if not _ENDPOINT.fullmatch(endpoint):
        raise ConfigError(field, f"expected tcp://host:port, ipc://path or inproc://name, found {endpoint!r}")
    port = endpoint.rsplit(":", 1)[-1]
    if endpoint.startswith("tcp://") and port != "*" and not 0 < int(port) < 65536:
        raise ConfigError(field, f"expected a port 1-65535, found {port}")


def attach(socket, endpoint: str, bind: bool) -> None:
    """Bind or connect `socket`; a failure closes it and raises NodeError naming the endpoint."""
    import zmq

    from facegraph.engine import NodeError

    try:
        (socket.bind if bind else socket.connect)(endpoint)
    except zmq.ZMQError as exc:
        socket.close(0)
        raise NodeError(f"config 'endpoint': cannot {'bind' if bind else 'connect'} {endpoint}: {exc}") from None


_LOCAL_HOSTS = {"127.0.0.1", "localhost", "[::1]"}


def is_local(endpoint: str) -> bool:
    """True when only this machine can reach `endpoint`: ipc, inproc, or tcp on the loopback."""
    if not endpoint.startswith("tcp://"):
        return True
    host = endpoint[len("tcp://"):].rsplit(":", 1)[0]
    return host in _LOCAL_HOSTS or host.startswith("127.")


def warn_if_exposed(node_id: str, endpoint: str, bind: bool, secured: bool) -> None:
    """One warning for a plaintext socket bound beyond 127.0.0.1: anyone who reaches it can send or listen."""
    if bind and not secured and not is_local(endpoint):
        log.warning("node '%s': %s is bound beyond this machine without CURVE: anyone who can reach the "
                    "port can send or read its frames (set curve_key; see docs/security.md)", node_id, endpoint)
