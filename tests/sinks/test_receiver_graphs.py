"""graphs/webcam_livelink.yaml and graphs/webcam_ifacialmocap.yaml run with the camera swapped for the sample
portrait: a Live Link Face datagram decoder and a fake iFacialMocap receiver (both from tests of the sinks,
written from the published formats) read the tracked face."""

from __future__ import annotations

import math
import socket
import threading
import time

import pytest

from facegraph.engine import build_graph
from facegraph.engine.runtime import Runtime
from facegraph.engine.spec import apply_overrides, load_spec
from tests.plugins.face_support import PORTRAIT, REPO
from tests.fakes.ifacialmocap_receiver import FakeReceiver
from tests.fakes.livelink_decoder import decode
from tests.support import free_port



def portrait_spec(name: str, repeat: int, fps: float = 30):
    spec = load_spec(REPO / "graphs" / name)
    cam = spec.node("cam")
    assert cam.type == "source.camera"
    cam.type, cam.config = "source.image", {"path": str(PORTRAIT), "fps": fps, "repeat": repeat}
    return spec


@pytest.mark.requires_model
def test_webcam_livelink_sends_the_portraits_face():
    receiver = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    receiver.bind(("127.0.0.1", 0))
    spec = portrait_spec("webcam_livelink.yaml", 5)
    spec.mode = "offline"
    assert spec.node("ll").config["port"] == 11111
    apply_overrides(spec, [f"ll.port={receiver.getsockname()[1]}"])
    try:
        result = build_graph(spec).run()
        assert result.exit_code == 0, result.message
        receiver.settimeout(0.5)
        frames = []
        while True:
            try:
                frames.append(decode(receiver.recv(65536)))
            except TimeoutError:
                break
    finally:
        receiver.close()
    assert len(frames) == 5 and all(f["subject"] == "facegraph" and f["rate"] == (60, 1) for f in frames)
    values = frames[-1]["values"]
    assert values is not None and all(math.isfinite(v) for v in values.values())
    assert max(values[n] for n in ("EyeBlinkLeft", "MouthSmileLeft", "JawOpen", "BrowInnerUp")) > 0.01
    assert abs(values["HeadYaw"]) < math.radians(45) and values["TongueOut"] == 0.0   # MediaPipe has none


@pytest.mark.requires_model
def test_webcam_ifacialmocap_answers_a_request_with_the_portraits_face():
    phone = free_port()
    receiver = FakeReceiver(phone)
    spec = portrait_spec("webcam_ifacialmocap.yaml", 60)
    assert spec.node("imc").config["port"] == 49983
    apply_overrides(spec, [f"imc.port={phone}", f"imc.reply_port={receiver.port}"])
    runtime = Runtime(build_graph(spec))
    box = {}
    thread = threading.Thread(target=lambda: box.setdefault("result", runtime.run()), daemon=True)
    thread.start()
    try:
        receiver.sock.settimeout(0.1)
        deadline = time.monotonic() + 30
        while True:                                   # ask until the "phone" answers, as the apps do
            assert time.monotonic() < deadline and thread.is_alive(), "no stream"
            receiver.request()
            try:
                first = receiver.sock.recv(65536)
                break
            except TimeoutError:
                continue
        receiver.sock.settimeout(5)
        frames = receiver.frames(3)
    finally:
        runtime.request_stop()
        thread.join(20)
        receiver.close()
    assert box["result"].exit_code == 0, box["result"].message
    assert first.endswith(b"|") and b"=head#" in first
    for frame in frames:
        assert len(frame["shapes"]) == 52 and max(frame["shapes"].values()) > 0
        assert all(math.isfinite(v) for v in frame["head"] + frame["leftEye"] + frame["rightEye"])
        assert abs(frame["head"][1]) < 45
