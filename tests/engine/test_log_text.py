"""Text a peer controls reaches the log escaped: no terminal escape sequence passes through raw."""

from __future__ import annotations

import logging
import socket

from facegraph.engine.log_text import printable


def test_control_characters_become_visible_escapes():
    assert printable("GET /\x1b[2J\x1b]0;owned\x07 ok\tand\nnext") == "GET /\\x1b[2J\\x1b]0;owned\\x07 ok\tand\nnext"
    assert printable("caf\u00e9 \u9854") == "caf\u00e9 \u9854"      # text is text


def test_an_osc_address_with_escape_codes_is_logged_escaped(caplog):
    from pythonosc.osc_message_builder import OscMessageBuilder

    from facegraph.plugins.calibration.trigger import OscTrigger

    trigger = OscTrigger("127.0.0.1", 0, "/facegraph/\x1b\x07neutral", "t")
    try:
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s, caplog.at_level(logging.INFO, "facegraph"):
            s.sendto(OscMessageBuilder("/facegraph/\x1b\x07neutral").build().dgram, ("127.0.0.1", trigger.port))
            assert trigger.event.wait(5)
    finally:
        trigger.close()
    lines = [r.getMessage() for r in caplog.records if "received" in r.getMessage()]
    assert lines and "\x1b" not in lines[0] and "\\x1b\\x07neutral" in lines[0]


def test_any_facegraph_log_line_is_escaped(caplog):
    with caplog.at_level(logging.WARNING, "facegraph"):
        logging.getLogger("facegraph").warning("preview: refused a request for %s", "/\x1b[2J\x1b[H")
    assert caplog.records[-1].getMessage() == "preview: refused a request for /\\x1b[2J\\x1b[H"


def test_a_burst_of_triggers_is_a_line_a_second_not_a_line_each(caplog):
    import time

    from pythonosc.osc_message_builder import OscMessageBuilder

    from facegraph.plugins.calibration.trigger import OscTrigger

    trigger = OscTrigger("127.0.0.1", 0, "/facegraph/neutral", "t")
    datagram = OscMessageBuilder("/facegraph/neutral").build().dgram
    try:
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s, caplog.at_level(logging.INFO, "facegraph"):
            for i in range(500):
                s.sendto(datagram, ("127.0.0.1", trigger.port))
                if i % 50 == 49:
                    time.sleep(0.01)   # a loaded machine's receive buffer overflows on one 500-datagram burst
            deadline = time.monotonic() + 10
            while trigger.received < 400 and time.monotonic() < deadline:
                time.sleep(0.01)
    finally:
        trigger.close()
    lines = [r for r in caplog.records if "received" in r.getMessage()]
    assert trigger.received >= 250 and 1 <= len(lines) <= 12
