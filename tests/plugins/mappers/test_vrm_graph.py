"""graphs/webcam_vrm_vmc.yaml runs with its camera swapped for the sample portrait: VRM clips and bones arrive."""

from __future__ import annotations

import math

import pytest
from pythonosc.osc_bundle import OscBundle

from facegraph.engine import build_graph
from facegraph.engine.spec import apply_overrides
from tests.fakes.osc_receiver import datagrams
from tests.support.face import webcam_spec
from tests.support.mappers import SPEC_VRM0


@pytest.mark.requires_model
def test_webcam_vrm_vmc_sends_vrm0_clips_head_and_eye_bones(udp):
    spec = webcam_spec("webcam_vrm_vmc.yaml", 5)
    spec.mode = "offline"
    apply_overrides(spec, [f"osc.port={udp.getsockname()[1]}"])
    result = build_graph(spec).run()
    assert result.exit_code == 0, result.message
    grams = datagrams(udp)
    assert len(grams) == 5
    for gram in grams:
        messages = [(m.address, list(m.params)) for m in OscBundle(gram)]
        assert messages[0] == ("/VMC/Ext/OK", [1, 3, 0, 1])
        assert [p[0] for a, p in messages if a == "/VMC/Ext/Blend/Val"] == SPEC_VRM0
        bones = {p[0]: p[1:] for a, p in messages if a == "/VMC/Ext/Bone/Pos"}
        assert set(bones) == {"Head", "LeftEye", "RightEye"}
        assert all(math.isfinite(v) for b in bones.values() for v in b)
        assert messages[-1][0] == "/VMC/Ext/Blend/Apply"
