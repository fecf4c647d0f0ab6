"""graphs/webcam_vrm_vmc.yaml runs with its camera swapped for the sample portrait: VRM clips and bones arrive."""

from __future__ import annotations

import math
import socket

import pytest
from pythonosc.osc_bundle import OscBundle

from facegraph.engine import build_graph
from facegraph.engine.spec import apply_overrides, load_spec
from tests.plugins.face_support import PORTRAIT, REPO
from tests.plugins.mapper_helpers import SPEC_VRM0



@pytest.mark.requires_model
def test_webcam_vrm_vmc_sends_vrm0_clips_head_and_eye_bones():
    receiver = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    receiver.bind(("127.0.0.1", 0))
    spec = load_spec(REPO / "graphs" / "webcam_vrm_vmc.yaml")
    cam = spec.node("cam")
    cam.type, cam.config = "source.image", {"path": str(PORTRAIT), "fps": 30, "repeat": 5}
    spec.mode = "offline"
    apply_overrides(spec, [f"osc.port={receiver.getsockname()[1]}"])
    try:
        result = build_graph(spec).run()
        assert result.exit_code == 0, result.message
        receiver.settimeout(0.5)
        grams = []
        while True:
            try:
                grams.append(receiver.recv(65536))
            except TimeoutError:
                break
    finally:
        receiver.close()
    assert len(grams) == 5
    for gram in grams:
        messages = [(m.address, list(m.params)) for m in OscBundle(gram)]
        assert messages[0] == ("/VMC/Ext/OK", [1, 3, 0, 1])
        assert [p[0] for a, p in messages if a == "/VMC/Ext/Blend/Val"] == SPEC_VRM0
        bones = {p[0]: p[1:] for a, p in messages if a == "/VMC/Ext/Bone/Pos"}
        assert set(bones) == {"Head", "LeftEye", "RightEye"}
        assert all(math.isfinite(v) for b in bones.values() for v in b)
        assert messages[-1][0] == "/VMC/Ext/Blend/Apply"
