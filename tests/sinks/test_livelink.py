"""sink.livelink: datagrams decoded by a reader written here from the published Live Link Face UDP layout.

The decoder below is struct.unpack of the big-endian layout (u8 version, i32-prefixed UTF-8 device id
and subject, i32 frame, f32 sub-frame, i32/i32 rate, u8 count, count f32) with its own table of
Unreal's EARFaceBlendShape order typed out by hand, never the sink's encoder or its name table.
"""

from __future__ import annotations

import math
import socket
import struct
import time

import numpy as np
import pytest

from facegraph.engine import Packet, build_graph
from facegraph.engine.errors import GraphError
from facegraph.values.face import Gaze, Pose
from facegraph.engine.testing import TESTING_TYPES, Running, source
from facegraph.values.weights import Weights

from tests.fakes.livelink_decoder import decode
from tests.support import ARKIT, free_port
from tests.support.filters import pose


def received(sock) -> list[dict]:
    out = []
    sock.settimeout(0.3)
    try:
        while True:
            out.append(decode(sock.recv(65536)))
    except TimeoutError:
        return out


def run(items, mode="offline", **config):
    spec = {"version": 1, "mode": mode, "nodes": [
        source("src", items, "Weights"),
        {"id": "ll", "type": "sink.livelink", "inputs": {"weights": "src.out"}, "config": config}]}
    return build_graph(spec, extra_types=TESTING_TYPES).run()


def w(names=("jawOpen",), values=(0.5,), face=True, pose_=None, gaze=None):
    return Weights(tuple(names), np.asarray(values, np.float32), face, {}, pose_, gaze)


def test_52_arkit_names_land_at_unreal_indices_including_the_jaw_and_mouth_trap(udp):
    values = np.linspace(0.01, 0.52, 52, dtype=np.float32)
    result = run([w(ARKIT, values)], port=udp.getsockname()[1], subject="Face1", device_id="dev-1", rate=30)
    assert result.exit_code == 0 and result.stats.nodes["ll"].errors == 0
    (frame,) = received(udp)
    assert frame["version"] == 6 and frame["subject"] == "Face1" and frame["device"] == "dev-1"
    assert frame["rate"] == (30, 1) and 0.0 <= frame["sub"] < 1.0
    got = frame["values"]
    for name, v in zip(ARKIT, values.tolist()):
        assert got[name[0].upper() + name[1:]] == pytest.approx(v, abs=1e-7), name
    # the order trap: UDP index 15 JawLeft, 16 JawRight, 21 MouthLeft, 22 MouthRight
    data = encode_one(w(["jawLeft", "jawRight", "mouthLeft", "mouthRight"], [0.15, 0.16, 0.21, 0.22]))
    raw = struct.unpack(">61f", data[-244:])
    assert data[-245] == 61
    assert [round(raw[i], 2) for i in (15, 16, 21, 22)] == [0.15, 0.16, 0.21, 0.22]
    # Unreal's receiver ignores datagrams of at most 1 + 16 (frame time) + 1 + 61 * 4 + 2 + 2 bytes
    assert len(data) > 1 + 16 + 1 + 61 * 4 + 2 + 2


def test_longest_names_still_fit_unreals_receive_buffer(udp):
    run([w()], port=udp.getsockname()[1], subject="s" * 255, device_id="d" * 255)
    data = udp.recv(65536)
    assert decode(data)["subject"] == "s" * 255
    assert len(data) <= 1 + 16 + 1 + 61 * 4 + 2 * 256 + 2 * 256   # MAX_BLEND_SHAPE_PACKET_SIZE, 2-byte TCHAR


def encode_one(weights) -> bytes:
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(("127.0.0.1", 0))
    sock.settimeout(2)
    try:
        run([weights], port=sock.getsockname()[1])
        return sock.recv(65536)
    finally:
        sock.close()


def test_head_yaw_sign_and_radians_from_a_known_pose(udp):
    run([w(pose_=pose(20, 10, -5), gaze=Gaze(12.0, -6.0, 8.0, 4.0))], port=udp.getsockname()[1])
    (frame,) = received(udp)
    v = frame["values"]
    assert v["HeadYaw"] == pytest.approx(math.radians(20), abs=1e-6)      # > 0: toward the performer's left
    assert v["HeadPitch"] == pytest.approx(math.radians(10), abs=1e-6)    # > 0: nods down
    assert v["HeadRoll"] == pytest.approx(math.radians(-5), abs=1e-6)
    assert v["LeftEyeYaw"] == pytest.approx(math.radians(12), abs=1e-6)
    assert v["RightEyePitch"] == pytest.approx(math.radians(4), abs=1e-6)
    assert v["LeftEyeRoll"] == 0.0 and v["JawOpen"] == 0.5


def nan_pose():
    return Pose(np.full((3, 3), np.nan), np.zeros(3), math.nan, 0.0, 0.0)


@pytest.mark.parametrize("item", [w(face=False), w(values=(math.nan,)), w(pose_=nan_pose()),
                                  w(gaze=Gaze(math.nan, 0, 0, 0))])
def test_no_face_or_any_nan_goes_out_without_values(udp, item):
    run([item], port=udp.getsockname()[1], subject="S")
    (frame,) = received(udp)
    assert frame["values"] is None and frame["subject"] == "S"


def test_frame_time_counts_frames_at_the_rate(udp):
    items = [Packet(w(), i, 100.0 + i / 60, "s") for i in range(3)]
    run(items, port=udp.getsockname()[1], rate=60)
    frames = received(udp)
    steps = [b["frame"] + b["sub"] - (a["frame"] + a["sub"]) for a, b in zip(frames, frames[1:])]
    assert steps == [pytest.approx(1.0, abs=1e-2)] * 2


def test_default_device_id_is_stable_on_this_machine(udp):
    run([w()], port=udp.getsockname()[1])
    run([w()], port=udp.getsockname()[1])
    a, b = received(udp)
    assert a["device"] == b["device"] and len(a["device"]) == 36


@pytest.mark.parametrize("field, value", [("subject", ""), ("subject", "bad\nname"), ("device_id", "x" * 300),
                                          ("subject", "tab\there")])
def test_names_that_do_not_fit_are_refused_in_one_line(field, value):
    with pytest.raises(GraphError, match=f"config '{field}'") as err:
        run([], **{field: value})
    assert "\n" not in str(err.value)


def test_unicode_subject_is_utf8_with_its_byte_length(udp):
    run([w()], port=udp.getsockname()[1], subject="Gesicht_ü")
    (frame,) = received(udp)
    assert frame["subject"] == "Gesicht_ü"


def test_live_60fps_with_nobody_listening_then_a_receiver_appearing(caplog):
    port = free_port()
    running = Running([{"id": "sine", "type": "source.sine", "config": {"names": ARKIT, "fps": 60, "count": 0}},
                       {"id": "ll", "type": "sink.livelink", "inputs": {"weights": "sine.weights"},
                        "config": {"port": port}}], "sine.weights", mode="live")
    try:
        running.wait_for(lambda: len(running.packets) >= 30)   # half a second with nobody there
        receiver = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        receiver.bind(("127.0.0.1", port))                   # the receiver (re)starts on the port
        receiver.settimeout(5)
        try:
            first = decode(receiver.recv(65536))
            start = time.monotonic()
            count = 1
            while time.monotonic() - start < 0.5:
                decode(receiver.recv(65536))
                count += 1
        finally:
            receiver.close()
    finally:
        result = running.stop()
    assert first["values"] is not None and count >= 15         # ~60 fps reached it
    stats = result.stats.nodes["ll"]
    # while nobody listened, the host's refusals were counted: frames lost, said, the run went on
    assert stats.errors >= 5 and stats.packets_in >= 45
    assert f"nothing listens at 127.0.0.1:{port}" in caplog.text


def test_a_refused_target_is_a_counted_drop_not_fatal():
    port = free_port()
    result = run([w() for _ in range(3)], port=port)   # nothing listens: frame 1's refusal fails frame 2
    assert result.exit_code == 3 and result.stats.nodes["ll"].errors >= 1   # ran to the end; 3: a sink lost packets
