"""VMC bones carry their rest positions: from the user's .vrm (0.x and 1.0) or .glb, else a standard humanoid."""

from __future__ import annotations

import json
import logging
import struct

import numpy as np
import pytest
from pythonosc.osc_bundle import OscBundle

from facegraph.engine.errors import GraphError
from facegraph.engine.testing import run_node
from facegraph.values.weights import Weights
from facegraph.plugins.sinks.vmc_avatar import STANDARD, AvatarError, rest_positions
from tests.fakes.osc_receiver import datagrams
from tests.support.filters import pose

EYE_VRM1 = [0.03, 0.05, 0.07]     # the avatar's left eye: +X in glTF when facing +Z (VRM 1.0)
EYE_VRM0 = [-0.03, 0.05, -0.07]   # the same eye of a VRM 0.x model, which faces -Z


def glb(path, doc: dict) -> str:
    """A GLB (a .vrm is one) holding only a JSON chunk."""
    data = json.dumps(doc).encode()
    data += b" " * (-len(data) % 4)
    path.write_bytes(struct.pack("<4sII", b"glTF", 2, 12 + 8 + len(data)) + struct.pack("<II", len(data), 0x4E4F534A)
                     + data)
    return str(path)


def nodes():
    return [{"name": "J_Bip_C_Neck", "translation": [0, 0.12, -0.01]}, {"name": "J_Bip_C_Head", "translation": [0, 0.08, 0.02]},
            {"name": "J_Adj_L_FaceEye", "translation": EYE_VRM1}, {"name": "J_Adj_R_FaceEye", "translation": [-0.03, 0.05, 0.07]}]


def vrm1(path):
    bones = {"neck": {"node": 0}, "head": {"node": 1}, "leftEye": {"node": 2}, "rightEye": {"node": 3}}
    return glb(path, {"asset": {"version": "2.0"}, "nodes": nodes(), "extensions": {"VRMC_vrm": {"humanoid": {"humanBones": bones}}}})


def vrm0(path):
    n = nodes()
    for node in n:   # the same bones of a model facing -Z
        x, y, z = node["translation"]
        node["translation"] = [-x, y, -z]
    bones = [{"bone": "neck", "node": 0}, {"bone": "head", "node": 1}, {"bone": "leftEye", "node": 2},
             {"bone": "rightEye", "node": 3}]
    return glb(path, {"asset": {"version": "2.0"}, "nodes": n, "extensions": {"VRM": {"humanoid": {"humanBones": bones}}}})


def test_vrm_1_and_0_give_the_same_unity_positions(tmp_path):
    one, note1 = rest_positions(vrm1(tmp_path / "a.vrm"))
    zero, note0 = rest_positions(vrm0(tmp_path / "b.vrm"))
    assert "VRM 1.0" in note1 and "VRM 0.x" in note0
    for bone in ("Neck", "Head", "LeftEye", "RightEye"):
        np.testing.assert_allclose(one[bone], zero[bone], atol=1e-9)
    assert one["LeftEye"] == pytest.approx((-0.03, 0.05, 0.07))   # Unity: the avatar faces +Z, its left at -X
    assert one["Head"] == pytest.approx((0.0, 0.08, 0.02))


def test_a_glb_is_read_by_node_names_and_missing_bones_come_from_the_standard(tmp_path):
    path = glb(tmp_path / "a.glb", {"asset": {"version": "2.0"}, "nodes": [{"name": "Head", "translation": [0, 0.1, 0]}]})
    positions, note = rest_positions(path)
    assert positions["Head"] == pytest.approx((0.0, 0.1, 0.0)) and positions["LeftEye"] == STANDARD["LeftEye"]
    assert "glTF" in note and "Neck, LeftEye, RightEye from a standard humanoid" in note
    with pytest.raises(AvatarError, match="no Neck, Head, LeftEye or RightEye bone"):
        rest_positions(glb(tmp_path / "b.glb", {"asset": {"version": "2.0"}, "nodes": [{"name": "Hips"}]}))


def frame_bones(tmp_path, udp_port_sock, **config):
    items = [Weights(("jawOpen",), np.array([0.5], np.float32), True, {}, pose(10, 0, 0), None)]
    result = run_node("sink.osc", {"port": udp_port_sock.getsockname()[1], "neck": True, **config}, items,
                      input_type="Weights")
    assert result.exit_code == 0
    (gram,) = datagrams(udp_port_sock)
    return {m.params[0]: list(m.params[1:4]) for m in OscBundle(gram) if m.address == "/VMC/Ext/Bone/Pos"}


def test_the_sink_sends_the_avatar_s_positions_and_says_where_they_came_from(tmp_path, udp, caplog):
    caplog.set_level(logging.INFO, logger="facegraph")
    sent = frame_bones(tmp_path, udp, avatar=vrm1(tmp_path / "me.vrm"))
    np.testing.assert_allclose(sent["Head"], (0.0, 0.08, 0.02), atol=1e-6)
    np.testing.assert_allclose(sent["Neck"], (0.0, 0.12, -0.01), atol=1e-6)
    assert "bone rest positions from me.vrm (VRM 1.0)" in caplog.text
    sent = frame_bones(tmp_path, udp)
    np.testing.assert_allclose(sent["Head"], STANDARD["Head"], atol=1e-6)
    assert "standard humanoid" in caplog.text


def test_a_bad_avatar_is_one_line_naming_the_field(tmp_path):
    (tmp_path / "x.vrm").write_bytes(b"not a glb")
    with pytest.raises(Exception, match="config 'avatar'") as err:
        run_node("sink.osc", {"avatar": str(tmp_path / "x.vrm")}, [], input_type="Weights")
    assert "\n" not in str(err.value)
