"""sink.ifacialmocap against a fake receiver that does what VSeeFace/VMagicMirror do: send the app's request
to UDP 49983 of the "phone", then parse the text stream with a parser written here from the grammar
on iFacialMocap's developer page (name-value|...|=head#rx,ry,rz,tx,ty,tz|rightEye#rx,ry,rz|leftEye#...|).
"""

from __future__ import annotations

import logging
import math
import re
import socket
import sys
import time

import numpy as np
import pytest

from facegraph.engine import Packet, build_graph
from facegraph.engine.errors import GraphError
from facegraph.values.face import Gaze, Pose
from facegraph.engine.runtime import StartError
from facegraph.engine.testing import TESTING_TYPES, Running, source
from facegraph.values.weights import Weights

from tests.fakes.ifacialmocap_receiver import REQUEST, FakeReceiver
from tests.support import ARKIT, free_port
from tests.support.filters import pose


def arkit_to_wire(name: str) -> str:
    """The page's names: ARKit's with Left/Right as _L/_R, but jawLeft, mouthRight ... stay."""
    if name in ("jawLeft", "jawRight", "mouthLeft", "mouthRight"):
        return name
    return re.sub(r"Left$", "_L", re.sub(r"Right$", "_R", name))


def live_graph(**config):
    return Running([{"id": "sine", "type": "source.sine", "config": {"names": ARKIT, "fps": 60, "count": 0}},
                    {"id": "imc", "type": "sink.ifacialmocap", "inputs": {"weights": "sine.weights"},
                     "config": config}], "sine.weights", mode="live")


@pytest.fixture
def phone_port():
    return free_port()


def test_handshake_then_60fps_stream_of_all_52_names(phone_port):
    receiver = FakeReceiver(phone_port)
    running = live_graph(port=phone_port, reply_port=receiver.port)
    try:
        running.wait_for(lambda: len(running.packets) >= 5)
        receiver.request()
        first = receiver.frames(1)[0]
        start = time.monotonic()
        frames = receiver.frames(20)
        elapsed = time.monotonic() - start
    finally:
        result = running.stop()
        receiver.close()
    assert set(first["shapes"]) == {arkit_to_wire(n) for n in ARKIT} and len(first["shapes"]) == 52
    assert {"eyeBlink_L", "mouthSmile_R", "jawLeft", "mouthRight", "browInnerUp"} <= set(first["shapes"])
    assert len(frames) == 20 and elapsed > 0   # no wall-clock bound here: the rate is benchmarks/io.py's
    assert result.stats.nodes["imc"].errors == 0


def w(names=("jawOpen",), values=(0.5,), face=True, pose_=None, gaze=None):
    return Weights(tuple(names), np.asarray(values, np.float32), face, {}, pose_, gaze)


def list_graph(items: list, sink_config: dict, fps: float = 60) -> Running:
    """A live graph: testing.list of `items` at `fps` -> sink.ifacialmocap with `sink_config`, running."""
    return Running([source("src", items, "Weights", fps),
                    {"id": "imc", "type": "sink.ifacialmocap", "inputs": {"weights": "src.out"},
                     "config": sink_config}], "src.out", mode="live")


def stream(item, request: bytes = REQUEST, separator="-", expect: int = 1, **config):
    """A live graph sending `item` at 60 fps; the fake receiver requests, then reads `expect` frames
    (0: checks that nothing comes for half a second). Returns (frames, RunResult)."""
    phone = free_port()
    receiver = FakeReceiver(phone)
    running = list_graph([item] * 600, {"port": phone, "reply_port": receiver.port, **config}, fps=60)
    frames = []
    try:
        running.wait_for(lambda: len(running.packets) >= 3)
        receiver.request(request)
        if expect:
            frames = receiver.frames(expect, separator)
        else:
            receiver.sock.settimeout(0.5)
            with pytest.raises(TimeoutError):
                receiver.sock.recv(65536)
    finally:
        result = running.stop()
        receiver.close()
    return frames, result


def test_values_are_rounded_percentages_under_the_sided_names():
    names = ["eyeBlinkLeft", "mouthSmileRight", "jawLeft", "jawRight", "mouthLeft", "mouthRight", "jawOpen",
             "tongueOut", "cheekPuff"]
    values = [0.123, 0.876, 0.15, 0.16, 0.21, 0.22, 1.7, -0.2, 0.005]
    (frame,), _ = stream(w(names, values))
    s = frame["shapes"]
    assert [s["eyeBlink_L"], s["mouthSmile_R"], s["jawLeft"], s["jawRight"], s["mouthLeft"], s["mouthRight"]] == \
        [12, 88, 15, 16, 21, 22]
    assert s["jawOpen"] == 100 and s["tongueOut"] == 0 and s["cheekPuff"] in (0, 1)   # clamped, rounded
    assert s["eyeBlink_R"] == 0                                    # not given upstream: 0


def test_head_and_eyes_in_degrees_with_a_known_yaw():
    (frame,), _ = stream(w(pose_=pose(20, 10, -5), gaze=Gaze(12.0, -6.0, 8.0, 4.0)))
    rx, ry, rz, tx, ty, tz = frame["head"]
    assert (rx, ry, rz) == (pytest.approx(10, abs=1e-4), pytest.approx(20, abs=1e-4), pytest.approx(-5, abs=1e-4))
    assert ry > 0                                                  # turned toward the performer's left
    assert (tx, ty, tz) == (pytest.approx(0.001), 0.0, pytest.approx(0.005))   # filter_support's cm, in m
    assert frame["leftEye"] == [pytest.approx(-6), pytest.approx(12), 0.0]
    assert frame["rightEye"] == [pytest.approx(4), pytest.approx(8), 0.0]


def test_v2_request_gets_ampersand_separators():
    (frame,), _ = stream(w(), request=REQUEST + b"|sendDataVersion=v2", separator="&")
    assert frame["shapes"]["jawOpen"] == 50


def nan_pose():
    return Pose(np.full((3, 3), np.nan), np.zeros(3), math.nan, 0.0, 0.0)


@pytest.mark.parametrize("item", [w(face=False), w(values=(math.nan,)), w(pose_=nan_pose()),
                                  w(gaze=Gaze(0, math.nan, 0, 0))])
def test_no_face_or_a_nan_sends_nothing(item):
    _, result = stream(item, expect=0)
    assert result.stats.nodes["imc"].errors == 0


def test_malformed_requests_are_logged_once_and_ignored(caplog):
    phone = free_port()
    receiver = FakeReceiver(phone)
    with caplog.at_level(logging.WARNING, logger="facegraph"):
        running = list_graph([w()] * 600, {"port": phone, "reply_port": receiver.port})
        try:
            running.wait_for(lambda: len(running.packets) >= 3)
            for junk in (b"hello", b"\xff\xfe", REQUEST + b"x", b""):
                receiver.request(junk)
            receiver.sock.settimeout(0.4)
            with pytest.raises(TimeoutError):
                receiver.sock.recv(65536)                          # no stream for junk
            receiver.request()
            (frame,) = receiver.frames(1)
        finally:
            result = running.stop()
            receiver.close()
    assert frame["shapes"]["jawOpen"] == 50
    assert len([r for r in caplog.records if "malformed request" in r.getMessage()]) == 1
    assert result.stats.nodes["imc"].errors == 0


def test_a_restarted_receiver_gets_the_stream_again(phone_port, caplog):
    caplog.set_level(logging.INFO, logger="facegraph")
    receiver = FakeReceiver(phone_port)
    running = live_graph(port=phone_port, reply_port=receiver.port)
    try:
        running.wait_for(lambda: len(running.packets) >= 3)
        receiver.request()
        receiver.frames(3)
        port = receiver.port
        receiver.close()                                            # the app quits: its host refuses the stream
        running.wait_for(lambda: f"stopped streaming to 127.0.0.1:{port}" in caplog.text, timeout=5)
        receiver = FakeReceiver(phone_port, port)                   # and starts again on its port
        receiver.request()
        frames = receiver.frames(5)
    finally:
        result = running.stop()
        receiver.close()
    assert len(frames) == 5 and result.exit_code == 0


def test_rate_limits_the_frames_sent():
    phone = free_port()
    receiver = FakeReceiver(phone)
    items = [Packet(w(), i, 10.0 + i / 120, "s") for i in range(240)]   # 120 fps for 2 s of stamps
    running = list_graph(items, {"port": phone, "reply_port": receiver.port, "rate": 30}, fps=120)
    try:
        running.wait_for(lambda: len(running.packets) >= 2)
        receiver.request()
        running.thread.join(15)
        got = 0
        receiver.sock.settimeout(0.3)
        try:
            while True:
                receiver.sock.recv(65536)
                got += 1
        except TimeoutError:
            pass
    finally:
        result = running.stop()
        receiver.close()
    seen = result.stats.nodes["imc"].packets_in
    assert seen > 100 and 10 <= got <= 240 / 4 + 1                  # at most 30 of every 120 stamps


def test_a_forged_request_naming_a_closed_port_costs_a_frame_not_a_stream(phone_port, caplog):
    # What a spoofed request does: it names a machine (here: a port) where no receiver runs.
    caplog.set_level(logging.INFO, logger="facegraph")
    victim = free_port()                                            # nothing listens there
    asker = FakeReceiver(phone_port)
    running = live_graph(port=phone_port, reply_port=victim)
    try:
        running.wait_for(lambda: len(running.packets) >= 3)
        asker.request()
        running.wait_for(lambda: f"stopped streaming to 127.0.0.1:{victim}" in caplog.text, timeout=5)
        streamed = len(running.packets)
        running.wait_for(lambda: len(running.packets) >= streamed + 30)   # half a second more of frames
    finally:
        result = running.stop()
        asker.close()
    (summary,) = [r.getMessage() for r in caplog.records if "frames to" in r.getMessage()]
    sent = int(re.search(r"sent (\d+) frames", summary).group(1))
    assert sent <= 3 and "1 refused" in summary and result.exit_code == 0, summary


@pytest.mark.parametrize("allow, streamed", [(["10.0.0.0/8", "192.168.1.20"], False), (["127.0.0.0/8"], True)])
def test_allow_names_who_may_ask(caplog, allow, streamed):
    frames, result = stream(w(), expect=3 if streamed else 0, allow=allow)
    assert result.exit_code == 0 and len(frames) == (3 if streamed else 0)
    assert ("`allow` does not name" in caplog.text) != streamed


@pytest.mark.parametrize("config, field", [({"bind": "localhost:1"}, "bind"), ({"port": 0}, "port"),
                                           ({"rate": -1}, "rate"), ({"allow": ["the office"]}, "allow")])
def test_config_errors_are_one_line(config, field):
    spec = {"version": 1, "nodes": [
        source("src", [], "Weights"),
        {"id": "imc", "type": "sink.ifacialmocap", "inputs": {"weights": "src.out"}, "config": config}]}
    with pytest.raises(GraphError, match=f"config '{field}'") as err:
        build_graph(spec, extra_types=TESTING_TYPES)
    assert "\n" not in str(err.value)


def test_binding_all_interfaces_warns(caplog):
    with caplog.at_level(logging.WARNING, logger="facegraph"):
        spec = {"version": 1, "nodes": [
            source("src", [w()], "Weights"),
            {"id": "imc", "type": "sink.ifacialmocap", "inputs": {"weights": "src.out"},
             "config": {"bind": "0.0.0.0", "port": free_port()}}]}
        assert build_graph(spec, extra_types=TESTING_TYPES).run().exit_code == 0
    assert any("any machine that can reach it" in r.getMessage() for r in caplog.records)


def test_port_in_use_is_one_line():
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as taken:
        taken.bind(("127.0.0.1", 0))
        spec = {"version": 1, "nodes": [
            source("src", [w()], "Weights"),
            {"id": "imc", "type": "sink.ifacialmocap", "inputs": {"weights": "src.out"},
             "config": {"port": taken.getsockname()[1]}}]}
        with pytest.raises(StartError, match="cannot listen on 127.0.0.1") as err:
            build_graph(spec, extra_types=TESTING_TYPES).run()
    assert "\n" not in str(err.value)


def test_a_request_for_our_own_address_is_refused_with_a_warning(caplog):
    phone = free_port()
    asker = FakeReceiver(phone)
    with caplog.at_level(logging.WARNING, logger="facegraph"):
        running = list_graph([w()] * 600, {"port": phone, "reply_port": phone})   # 127.0.0.1:phone is the sink itself
        try:
            running.wait_for(lambda: len(running.packets) >= 3)
            asker.request()
            running.wait_for(lambda: any("where facegraph itself listens" in r.getMessage() for r in caplog.records),
                             timeout=5)
            time.sleep(0.2)
        finally:
            result = running.stop()
            asker.close()
    assert result.stats.nodes["imc"].errors == 0
    assert not any("malformed" in r.getMessage() for r in caplog.records)   # it never streamed to itself


@pytest.mark.skipif(sys.platform != "linux", reason="binds 127.0.0.2-9 as other hosts (Linux loopback)")
def test_strangers_requesting_the_stream_never_evict_a_receiver(phone_port, caplog):
    receiver = FakeReceiver(phone_port)
    running = live_graph(port=phone_port, reply_port=receiver.port)
    strangers = []
    try:
        running.wait_for(lambda: len(running.packets) >= 3)
        receiver.request()
        receiver.frames(2)
        for k in range(2, 11):                       # nine other hosts ask, more than there are places
            s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            s.bind((f"127.0.0.{k}", 0))
            s.sendto(REQUEST, ("127.0.0.1", phone_port))
            strangers.append(s)
        time.sleep(0.3)
        frames = receiver.frames(10)                 # still streamed to
    finally:
        result = running.stop()
        receiver.close()
        for s in strangers:
            s.close()
    assert len(frames) == 10 and result.exit_code == 0
    assert any("already streaming to 8 receivers" in r.getMessage() for r in caplog.records)
