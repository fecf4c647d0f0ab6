"""Pose and gaze reach the sinks: decoded by python-osc, Python's csv module and the fake Maya port.

Conventions checked against a known rotation, never against our own encoder run backwards: a
pose of +20 degrees yaw (the subject turns to their left) must turn a Unity avatar's forward
(0, 0, 1) toward its own left (-x), a Live Link Face take must hold 20 degrees in radians, Maya's
rotateY 20.
"""

from __future__ import annotations

import csv
import math

import numpy as np
import pytest
from pythonosc.osc_bundle import OscBundle
from pythonosc.osc_message import OscMessage

from facegraph.engine import Packet
from facegraph.engine.errors import GraphError
from facegraph.values.face import Expression, FaceExpression, Gaze, Pose
from facegraph.engine.testing import run_node, stamped
from facegraph.values.weights import Weights
from facegraph.plugins.mappers.vrm import VrmMapper
from facegraph.plugins.sinks.vmc_avatar import STANDARD
from tests.fakes.maya_server import FakeMayaServer
from tests.fakes.osc_receiver import OscReceiver, datagrams
from tests.support import ARKIT, free_port, rotate
from tests.support.filters import pose


def w(pose_=None, gaze=None, face=True, names=("jawOpen",), values=(0.5,)):
    return Weights(tuple(names), np.asarray(values, np.float32), face, {}, pose_, gaze)


def nan_pose() -> Pose:
    return Pose(np.full((3, 3), np.nan), np.zeros(3), math.nan, 0.0, 0.0)


def vmc_frames(sock, items, **config):
    result = run_node("sink.osc", {"port": sock.getsockname()[1], **config}, items, input_type="Weights")
    assert result.exit_code == 0 and result.stats.nodes["node"].errors == 0
    return [[(m.address, list(m.params)) for m in OscBundle(g)] for g in datagrams(sock)]


def bones(frame):
    return {p[0]: p[1:] for a, p in frame if a == "/VMC/Ext/Bone/Pos"}


# --- VMC ----------------------------------------------------------------------------------------

@pytest.mark.parametrize("angles, vector, expected", [
    ((20, 0, 0), (0, 0, 1), (-math.sin(math.radians(20)), 0, math.cos(math.radians(20)))),  # turns to its left
    ((0, 10, 0), (0, 0, 1), (0, -math.sin(math.radians(10)), math.cos(math.radians(10)))),  # nods down
    ((0, 0, 10), (0, 1, 0), (math.sin(math.radians(10)), math.cos(math.radians(10)), 0)),   # tilts to its right
])
def test_vmc_head_bone_in_unity_axes(udp, angles, vector, expected):
    frame, = vmc_frames(udp, [w(pose(*angles))])
    head = bones(frame)["Head"]
    np.testing.assert_allclose(head[:3], STANDARD["Head"], atol=1e-6)   # its rest position, never the neck's origin
    assert len(head) == 7
    q = head[3:]
    assert math.isclose(np.linalg.norm(q), 1.0, abs_tol=1e-5) and q[3] > 0
    np.testing.assert_allclose(rotate(q, vector), expected, atol=1e-5)


def test_vmc_frame_order_status_and_eyes(udp):
    gaze = Gaze(15.0, 0.0, 15.0, -10.0)   # both eyes toward the subject's left, the right one also up
    frames = vmc_frames(udp, [Packet(w(pose(), gaze), i, 50.0 + i / 30, "s") for i in range(2)], neck=False)
    first = frames[0]
    addresses = [a for a, _ in first]
    assert addresses[:2] == ["/VMC/Ext/OK", "/VMC/Ext/T"] and addresses[-1] == "/VMC/Ext/Blend/Apply"
    assert first[0][1] == [1, 3, 0, 1]                         # loaded, calibrated, normal mode, tracking
    assert [frames[1][1][1][0] - first[1][1][0]] == [pytest.approx(1 / 30, abs=1e-4)]   # /VMC/Ext/T in seconds
    eyes = bones(first)
    left = rotate(eyes["LeftEye"][3:], (0, 0, 1))
    right = rotate(eyes["RightEye"][3:], (0, 0, 1))
    assert left[0] == pytest.approx(-math.sin(math.radians(15)), abs=1e-5) and abs(left[1]) < 1e-6
    assert right[1] == pytest.approx(math.sin(math.radians(10)), abs=1e-4) and right[0] < 0   # up is +y in Unity
    assert "Neck" not in eyes


def test_vmc_neck_shares_the_rotation(udp):
    frame, = vmc_frames(udp, [w(pose(30, 10, 0))], neck=True)
    b = bones(frame)
    neck, head = b["Neck"][3:], b["Head"][3:]
    np.testing.assert_allclose(neck, head, atol=1e-6)
    once = rotate(neck, rotate(head, (0, 0, 1)))
    whole, = vmc_frames(udp, [w(pose(30, 10, 0))])
    np.testing.assert_allclose(once, rotate(bones(whole)["Head"][3:], (0, 0, 1)), atol=1e-5)


@pytest.mark.parametrize("item", [w(None, None, face=False), w(nan_pose(), Gaze(math.nan, 0, 0, 0))])
def test_vmc_no_face_or_nan_pose_is_tracking_lost_never_nan(udp, item):
    frame, = vmc_frames(udp, [item])
    assert dict(frame)["/VMC/Ext/OK"] == [1, 3, 0, 0]
    assert not bones(frame)
    assert all(math.isfinite(p) for _, params in frame for p in params if isinstance(p, float))


def test_vmc_switches_turn_each_part_off(udp):
    frame, = vmc_frames(udp, [w(pose(10), Gaze(5, 5, 5, 5))], head=False, eyes=False, status=False)
    assert [a for a, _ in frame] == ["/VMC/Ext/Blend/Val", "/VMC/Ext/Blend/Apply"]


def test_vmc_name_case(udp):
    frame, = vmc_frames(udp, [w(names=("eyeBlinkLeft", "Joy"), values=(0.1, 0.2))], name_case="pascal")
    assert [p[0] for a, p in frame if a == "/VMC/Ext/Blend/Val"] == ["EyeBlinkLeft", "Joy"]
    frame, = vmc_frames(udp, [w(names=("EyeBlinkLeft",), values=(0.1,))], name_case="camel")
    assert [p[0] for a, p in frame if a == "/VMC/Ext/Blend/Val"] == ["eyeBlinkLeft"]


def test_unknown_name_case_is_one_line_with_the_nearest():
    with pytest.raises(GraphError, match="did you mean 'pascal'") as err:
        run_node("sink.osc", {"name_case": "pascall"}, [w()], input_type="Weights")
    assert "\n" not in str(err.value)


def test_no_receiver_is_counted_and_raises_nothing():
    port = free_port()  # nobody listens there
    result = run_node("sink.osc", {"port": port}, [w(pose(10), Gaze(1, 2, 3, 4)) for _ in range(50)], input_type="Weights")
    stats = result.stats.nodes["node"]
    assert stats.packets_in == 50 and not any(stats.input_drops.values())
    # the host's "port unreachable" comes back as the next send's error: those frames are lost and
    # counted (exit 3 offline), the rest go out, nothing is raised
    assert result.exit_code == 3 and 1 <= stats.errors < 50


def test_arkit_layout_sends_head_and_eye_degrees():
    receiver = OscReceiver()
    try:
        items = [w(pose(12, -4, 3), Gaze(6, 7, 8, 9)), w(None, None, face=False)]
        assert run_node("sink.osc", {"protocol": "arkit", "port": receiver.port}, items, input_type="Weights").exit_code == 0
        got = receiver.wait(1 + 7 + 1)
    finally:
        receiver.close()
    sent = dict(got[:8])
    assert sent["/face/headYaw"][0] == pytest.approx(12) and sent["/face/headPitch"][0] == pytest.approx(-4)
    assert sent["/face/headRoll"][0] == pytest.approx(3)
    assert [sent[f"/face/{n}"][0] for n in ("leftEyeYaw", "leftEyePitch", "rightEyeYaw", "rightEyePitch")] == [6, 7, 8, 9]
    assert [a for a, _ in got[8:]] == ["/face/jawOpen"]       # no face: no head messages at all


# --- Live Link Face CSV -------------------------------------------------------------------------

def test_live_link_face_columns_hold_the_pose_in_radians(tmp_path):
    path = tmp_path / "take.csv"
    items = [Packet(Weights(tuple(ARKIT), np.zeros(52, np.float32), True, {}, pose(20, -10, 5),
                            Gaze(15, 5, -3, 5)), 0, 0.0, "s"),
             Packet(Weights(tuple(ARKIT), np.zeros(52, np.float32), False), 1, 1 / 60, "s"),
             Packet(Weights(tuple(ARKIT), np.zeros(52, np.float32), True, {}, nan_pose()), 2, 2 / 60, "s")]
    result = run_node("sink.csv", {"path": str(path), "format": "livelinkface"}, items, input_type="Weights")
    assert result.exit_code == 0
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    r = math.radians
    expect = {"HeadYaw": r(20), "HeadPitch": r(-10), "HeadRoll": r(5), "LeftEyeYaw": r(15), "LeftEyePitch": r(5),
              "LeftEyeRoll": 0.0, "RightEyeYaw": r(-3), "RightEyePitch": r(5), "RightEyeRoll": 0.0}
    for column, value in expect.items():
        assert float(rows[0][column]) == pytest.approx(value, abs=1e-6), column
        assert float(rows[1][column]) == 0.0 and float(rows[2][column]) == 0.0   # no face / NaN pose: forward


# --- Maya ---------------------------------------------------------------------------------------

def test_maya_keys_the_head_rotation_on_a_named_transform():
    server = FakeMayaServer({"blendShape1": ["jawOpen"], "head_ctrl": ["rotateX", "rotateY", "rotateZ"]}).start()
    try:
        items = [w(pose(20, -10, 5)), w(nan_pose()), w(pose(1, 2, 3), face=False)]
        result = run_node("sink.maya", {"port": server.port, "blendshape": "blendShape1",
                                                             "head": "head_ctrl", "keyframe": True}, items, input_type="Weights")
    finally:
        server.stop()
    assert result.exit_code == 0 and result.stats.nodes["node"].errors == 0
    head = [(k[1], k[2], k[3]) for k in server.cmds.keys if k[0] == "head_ctrl"]
    assert head == [("rotateX", 0.0, pytest.approx(-10, abs=1e-4)), ("rotateY", 0.0, pytest.approx(20, abs=1e-4)),
                    ("rotateZ", 0.0, pytest.approx(5, abs=1e-4))]


@pytest.mark.parametrize("name", ["head ctrl", "head');import os;('", "1head"])
def test_maya_head_names_are_validated(name):
    with pytest.raises(GraphError, match="config 'head'"):
        run_node("sink.maya", {"blendshape": "blendShape1", "head": name}, [w()], input_type="Weights")


# --- through mappers and filters ----------------------------------------------------------------

def expression(values: dict, head: Pose | None):
    names = tuple(ARKIT)
    return Expression((FaceExpression(names, [values.get(n, 0.0) for n in names], head),), "mediapipe.blendshapes52")


def test_mapper_keeps_the_pose_and_reads_gaze_from_eye_look_scores():
    head = pose(12, 3, -2)
    scores = {"eyeLookOutLeft": 0.5, "eyeLookInRight": 0.5, "eyeLookDownLeft": 0.2, "eyeLookUpRight": 0.4}
    out = run_node(VrmMapper, {}, [expression(scores, head), Expression((), "x")], input_type="Expression").values
    got = out[0]
    assert got.pose is head
    assert got.gaze.as_tuple() == pytest.approx((15.0, 5.0, 15.0, -10.0))
    assert out[1].face is False and out[1].pose is None


def test_filters_smooth_repair_and_mirror_the_kept_pose():
    items = [w(pose(0.0)), w(pose(30.0)), w(nan_pose())]
    out = run_node("filter.one_euro", {"pose": True, "pose_beta": 0.0, "pose_min_cutoff": 1.0}, stamped(items), input_type="Weights").packets
    yaws = [p.value.pose.yaw for p in out]
    assert yaws[0] == 0.0 and 0.0 < yaws[1] < 30.0            # smoothed
    assert math.isfinite(yaws[2])                              # a NaN pose is replaced by the last good one
    out = run_node("filter.mirror", {}, stamped([w(pose(20, 5, 10), Gaze(10, 1, 4, 2))]), input_type="Weights").packets
    m = out[0].value
    assert (m.pose.yaw, m.pose.pitch, m.pose.roll) == pytest.approx((-20, 5, -10))
    assert m.gaze.as_tuple() == pytest.approx((-4, 2, -10, 1))


def test_zmq_wire_carries_pose_and_gaze_of_weights():
    import msgpack

    from facegraph.plugins.net.wire import decode_message, encode_packet

    data = encode_packet(w(pose(20, -5, 3), Gaze(1, 2, 3, 4)), 7, 1.5, "cam")
    raw = msgpack.unpackb(data, raw=False)                 # msgpack's own decoder, not ours
    assert raw["payload"]["pose"]["yaw"] == pytest.approx(20) and raw["payload"]["gaze"] == [1, 2, 3, 4]
    back = decode_message(data)["value"]
    assert (back.pose.yaw, back.pose.pitch, back.pose.roll) == pytest.approx((20, -5, 3))
    np.testing.assert_allclose(back.pose.rotation, pose(20, -5, 3).rotation, atol=1e-6)
    assert back.gaze == Gaze(1.0, 2.0, 3.0, 4.0)
    assert "pose" not in msgpack.unpackb(encode_packet(w(), 0, 0.0, "cam"), raw=False)["payload"]


def test_hold_eases_the_kept_pose_and_gaze_toward_forward():
    items = [w(pose(20.0), Gaze(10, 0, 10, 0))] + [w(None, None, face=False) for _ in range(45)]
    out = run_node("filter.hold", {"hold_ms": 300, "ease_ms": 600, "silence_ms": 10000}, stamped(items), input_type="Weights").packets
    held, last = out[5].value, out[-1].value                     # 0.17 s: held; 1.5 s: eased out
    assert held.pose.yaw == pytest.approx(20.0) and held.gaze.left_yaw == pytest.approx(10.0)
    assert abs(last.pose.yaw) < 1e-6 and abs(last.gaze.left_yaw) < 1e-6


def test_a_nan_weight_next_to_a_pose_takes_the_last_good_value():
    items = [w(pose(10.0), values=(0.4,)), w(pose(12.0), values=(float("nan"),))]
    run = run_node("filter.ema", {"alpha": 1.0}, stamped(items), input_type="Weights")
    assert run.packets[1].value.values.tolist() == [pytest.approx(0.4)] and run.packets[1].value.pose.yaw == pytest.approx(12.0)
    assert run.stats.nodes["node"].errors == 1
