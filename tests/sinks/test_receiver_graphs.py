"""graphs/webcam_livelink.yaml and graphs/webcam_ifacialmocap.yaml run with the camera swapped for the sample
portrait: a Live Link Face datagram decoder and a fake iFacialMocap receiver (both from tests of the sinks,
written from the published formats) read the tracked face."""

from __future__ import annotations

import math

import pytest

from facegraph.engine import build_graph
from facegraph.engine.spec import apply_overrides
from facegraph.engine.testing import Running
from tests.fakes.ifacialmocap_receiver import FakeReceiver
from tests.fakes.livelink_decoder import decode
from tests.fakes.osc_receiver import datagrams
from tests.support import free_port
from tests.support.face import webcam_spec


@pytest.mark.requires_model
def test_webcam_livelink_sends_the_portraits_face(udp):
    spec = webcam_spec("webcam_livelink.yaml", 5)
    spec.mode = "offline"
    assert spec.node("ll").config["port"] == 11111
    apply_overrides(spec, [f"ll.port={udp.getsockname()[1]}"])
    result = build_graph(spec).run()
    assert result.exit_code == 0, result.message
    frames = [decode(data) for data in datagrams(udp)]
    assert len(frames) == 5 and all(f["subject"] == "facegraph" and f["rate"] == (60, 1) for f in frames)
    values = frames[-1]["values"]
    assert values is not None and all(math.isfinite(v) for v in values.values())
    assert max(values[n] for n in ("EyeBlinkLeft", "MouthSmileLeft", "JawOpen", "BrowInnerUp")) > 0.01
    assert abs(values["HeadYaw"]) < math.radians(45) and values["TongueOut"] == 0.0   # MediaPipe has none


@pytest.mark.requires_model
def test_webcam_ifacialmocap_answers_a_request_with_the_portraits_face():
    phone = free_port()
    receiver = FakeReceiver(phone)
    spec = webcam_spec("webcam_ifacialmocap.yaml", 60)
    assert spec.node("imc").config["port"] == 49983
    apply_overrides(spec, [f"imc.port={phone}", f"imc.reply_port={receiver.port}"])
    answers = []

    def answered() -> bool:                           # ask until the "phone" answers, as the apps do
        receiver.request()
        try:
            answers.append(receiver.sock.recv(65536))
            return True
        except TimeoutError:
            return False

    try:
        with Running(build_graph(spec)) as run:
            receiver.sock.settimeout(0.1)
            run.wait_for(answered, timeout=30)
            receiver.sock.settimeout(5)
            frames = receiver.frames(3)
    finally:
        receiver.close()
    assert run.result.exit_code == 0, run.result.message
    first = answers[0]
    assert first.endswith(b"|") and b"=head#" in first
    for frame in frames:
        assert len(frame["shapes"]) == 52 and max(frame["shapes"].values()) > 0
        assert all(math.isfinite(v) for v in frame["head"] + frame["leftEye"] + frame["rightEye"])
        assert abs(frame["head"][1]) < 45
