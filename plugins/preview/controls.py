"""The page's two controls, sent to the nodes' own OSC endpoints (the same path as any OSC tool).

- neutral capture: one OSC message to the trigger of regressor.geometry or filter.calibrate
  (`osc_port`, address /facegraph/neutral or /facegraph/calibrate; plugins/calibration/trigger.py);
- mapper swap: `/facegraph/mapper/<node>/load PATH` to a mapper's `control_port`
  (mappers/control.py), whose reply (`loaded` or `error` with the one-line reason) is
  passed back to the page word for word.
Only the mapper files listed in the config can be chosen; the page never sends a path.
- calibration: `/facegraph/mapper/<node>/calibrate NAME` once the page's routine has saved NAME.
"""

from __future__ import annotations

import socket

from pythonosc.osc_message import OscMessage
from pythonosc.osc_message_builder import OscMessageBuilder

from facegraph.plugins.mappers.control import address as mapper_address


def _message(address: str, *args: str) -> bytes:
    builder = OscMessageBuilder(address)
    for arg in args:
        builder.add_arg(arg)
    return builder.build().dgram


def send_neutral(host: str, port: int, address: str) -> str:
    """Send the capture trigger; the text shown in the page."""
    with socket.socket(socket.AF_INET6 if ":" in host else socket.AF_INET, socket.SOCK_DGRAM) as sock:
        sock.sendto(_message(address), (host, port))
    return f"neutral capture requested ({address} to {host}:{port})"


def load_mapper(host: str, port: int, node: str, path: str, timeout: float) -> tuple[bool, str]:
    """Ask the mapper node to load `path`: (ok, its reply text or why there was none)."""
    ok, text = _ask_mapper(host, port, node, "load", path, timeout)
    return ok, f"now mapping with {text}" if ok else text


def calibrate_mapper(host: str, port: int, node: str, name: str, timeout: float) -> tuple[bool, str]:
    """Ask mapper.mlp to apply performer `name`'s saved calibration: (ok, its reply text)."""
    return _ask_mapper(host, port, node, "calibrate", name, timeout)


def _ask_mapper(host: str, port: int, node: str, verb: str, argument: str, timeout: float) -> tuple[bool, str]:
    with socket.socket(socket.AF_INET6 if ":" in host else socket.AF_INET, socket.SOCK_DGRAM) as sock:
        sock.settimeout(timeout)
        sock.sendto(_message(mapper_address(node, verb), argument), (host, port))
        try:
            data, _ = sock.recvfrom(65536)
        except TimeoutError:
            return False, f"no answer from mapper '{node}' at {host}:{port} within {timeout:g} s"
        except OSError as exc:   # ICMP port unreachable: nothing listens there
            return False, f"mapper '{node}' at {host}:{port} is not listening ({exc.strerror or exc})"
    try:
        reply = OscMessage(data)
    except Exception:   # python-osc raises ParseError and friends for a bad datagram
        return False, f"mapper '{node}' sent an unreadable reply"
    text = str(reply.params[0]) if reply.params else ""
    return reply.address == mapper_address(node, "loaded"), text
