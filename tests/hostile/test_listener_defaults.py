"""Every address a node listens on or talks to defaults to this machine.

Driven by the registry, as test_file_fields.py is: a new node type's `host`, `bind`, `*_host` or
`endpoint` field is checked by default, so a listener cannot ship reachable from the LAN.
"""

from __future__ import annotations

import ipaddress
import re

from facegraph.engine.registry import load_registry

ADDRESS_FIELD = re.compile(r"(^|_)(host|bind|endpoint)$")


def loopback(address: str) -> bool:
    """127.0.0.1, ::1, localhost, or a ZeroMQ tcp:// endpoint on one of them."""
    host = address.removeprefix("tcp://").rsplit(":", 1)[0] if address.startswith("tcp://") else address
    host = host.strip("[]")
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def test_every_address_field_defaults_to_this_machine():
    found, bad = [], []
    for type_name, cls in sorted(load_registry().types.items()):
        for name, field in cls.config_schema.fields.items():
            if ADDRESS_FIELD.search(name) and isinstance(field.default, str):
                found.append(f"{type_name}.{name}")
                if not loopback(field.default):
                    bad.append(f"{type_name}.{name} = {field.default!r}")
    assert len(found) >= 16, found          # 16 fields of 14 node types today: listeners, triggers, senders
    assert not bad, bad


def test_the_check_tells_loopback_from_the_lan():
    assert loopback("127.0.0.1") and loopback("::1") and loopback("tcp://127.0.0.1:5555") and loopback("localhost")
    assert not loopback("0.0.0.0") and not loopback("tcp://0.0.0.0:5555") and not loopback("192.168.1.20")
    assert not loopback("tcp://*:5555")
