"""The OSC listeners (calibration/neutral trigger, mapper control port) on malformed datagrams.

Every datagram goes through python-osc's parser and our handlers exactly as the listener thread
runs them; then a real UDP burst checks the listener still answers and prints no traceback.
"""

from __future__ import annotations

import socket
import struct
import time

from hypothesis import given, strategies as st
from pythonosc.osc_message_builder import OscMessageBuilder

from facegraph.engine.errors import FacegraphError
from facegraph.plugins.calibration.trigger import OscTrigger
from facegraph.plugins.mappers.control import ControlServer

from tests.support.fuzz import FUZZ, no_hang

TRIGGER = "/facegraph/neutral"
LOAD = "/facegraph/mapper/rig/load"
IN_AN_HOUR = int(time.time() + 2_208_988_800 + 3600) << 32   # an OSC (NTP) time tag an hour from now


def osc_string(text: bytes) -> bytes:
    return text + b"\0" * (4 - len(text) % 4)


# OSC-shaped datagrams: a real address, a type tag string of any letters, arguments of any bytes
messages = st.builds(lambda address, tags, body: osc_string(address) + osc_string(b"," + tags) + body,
                     st.sampled_from([TRIGGER.encode(), LOAD.encode(), b"/facegraph/mapper/rig/x", b"/", b"/a"]),
                     st.binary(max_size=12).map(lambda b: bytes(c for c in b if c)),   # no NUL inside the tags
                     st.binary(max_size=64))


def built(address: str, args: list) -> bytes:
    builder = OscMessageBuilder(address)
    for arg in args:
        builder.add_arg(arg)
    try:
        return builder.build().dgram
    except Exception:   # python-osc cannot build every string it is given (it re-parses what it wrote)
        return osc_string(address.encode()) + osc_string(b",")


# well-formed messages with any arguments: what a confused or hostile client would send
valid = st.builds(built, st.sampled_from([TRIGGER, LOAD, "/facegraph/mapper/rig/x"]),
                  st.lists(st.one_of(st.text(st.characters(blacklist_characters="\0"), max_size=30), st.integers(-2**31, 2**31 - 1), st.floats(width=32),
                                     st.booleans(), st.none(), st.binary(min_size=1, max_size=16)), max_size=3))
bundles = st.builds(lambda when, parts: b"#bundle\0" + struct.pack(">Q", when)
                    + b"".join(struct.pack(">i", len(p)) + p for p in parts),
                    st.one_of(st.integers(0, 2**64 - 1), st.just(IN_AN_HOUR)), st.lists(st.one_of(messages, valid), max_size=3))
datagrams = st.one_of(st.binary(max_size=256), messages, valid, bundles,
                      st.binary(max_size=64).map(lambda b: b"#bundle\0" + b))


def refusing_loader(path: str) -> str:
    raise FacegraphError(f"{path}: not a mapper")


def serve(listener, data: bytes) -> None:
    """What python-osc's UDP handler does with one datagram, on this thread."""
    with no_hang(5.0):   # a bundle's time tag must not make the listener sleep
        for reply in listener.server.dispatcher.call_handlers_for_packet(data, ("127.0.0.1", 9)):
            assert reply is None


@FUZZ
@given(datagrams)
def test_the_trigger_survives_any_datagram(data):
    trigger = TRIGGER_LISTENER
    serve(trigger.listener, data)


@FUZZ
@given(datagrams)
def test_the_mapper_control_port_survives_any_datagram(data):
    serve(CONTROL.listener, data)


def test_a_real_burst_of_garbage_then_a_trigger_still_fires(capfd):
    with no_hang(30.0):   # a listener asleep on a time tag would also hang close()
        burst_then_trigger()
    assert "Traceback" not in capfd.readouterr().err


def burst_then_trigger():
    trigger = OscTrigger("127.0.0.1", 0, TRIGGER, label="fuzz")
    sender = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        future = b"#bundle\0" + struct.pack(">Q", IN_AN_HOUR) + struct.pack(">i", 24) + osc_string(TRIGGER.encode()) \
            + osc_string(b",")
        for data in [future, b"#bundle\0\xff", osc_string(TRIGGER.encode()) + b",\xff\xff\0", b"/" * 4000, b"\0" * 9]:
            sender.sendto(data, ("127.0.0.1", trigger.port))
        trigger.take()
        sender.sendto(OscMessageBuilder(TRIGGER).build().dgram, ("127.0.0.1", trigger.port))
        deadline = time.monotonic() + 10
        while not trigger.take():
            assert time.monotonic() < deadline, "the trigger no longer answers"
            time.sleep(0.01)
    finally:
        sender.close()
        trigger.close()


def setup_module():
    global TRIGGER_LISTENER, CONTROL
    TRIGGER_LISTENER = OscTrigger("127.0.0.1", 0, TRIGGER, label="fuzz")
    CONTROL = ControlServer("rig", "127.0.0.1", 0, refusing_loader)


def teardown_module():
    TRIGGER_LISTENER.close()
    CONTROL.close()


def test_python_osc_warnings_a_sender_controls_are_logged_once(caplog):
    bad_type = osc_string(TRIGGER.encode()) + osc_string(b",Q")   # an argument type python-osc does not know
    with caplog.at_level("WARNING"):
        for _ in range(50):
            serve(TRIGGER_LISTENER.listener, bad_type)
    assert len([r for r in caplog.records if "pythonosc" in r.pathname]) == 1
