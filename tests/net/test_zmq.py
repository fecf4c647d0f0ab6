"""sink.zmq / source.zmq: the msgpack schema, every value type, bad messages, a two-process round trip."""

import json
import socket

import msgpack
import numpy as np
import pytest
import zmq

from facegraph.engine import build_graph
from facegraph.engine.errors import GraphError
from facegraph.values.face import Expression, Face, FaceExpression, FaceLandmarks, Faces, Landmarks, Pose
from facegraph.engine.testing import TESTING_TYPES, Running, collect, run_graph, source
from facegraph.values.weights import Weights
from facegraph.plugins.net.wire import WireError, decode_message, encode_end, encode_packet
from tests.support import finished, free_port, start_facegraph, write_graph_file


def roundtrip(value, **kw):
    return decode_message(encode_packet(value, 7, 1.5, "cam", **kw))


def sample_values():
    pose = Pose(np.eye(3), [1, 2, 3], 10.0, -5.0, 2.5)
    return {
        "Weights": Weights(("jawOpen", "eyeBlinkLeft"), np.array([0.25, 1.0], np.float32), face=False),
        "Faces": Faces((Face([1, 2, 30, 40], np.arange(12).reshape(6, 2), 0.9, 3),), (640, 480)),
        "Landmarks": Landmarks((FaceLandmarks(np.arange(15).reshape(5, 3) * 0.5, 0.8, 1),), (64, 48)),
        "Expression": Expression((FaceExpression(("a", "b"), [0.1, 0.2], pose, 2, {"id": np.arange(3.0)}),
                                  FaceExpression(("a",), [0.3])), "deng", (224, 224)),
    }


def test_message_layout_is_the_documented_schema_v1():
    w = sample_values()["Weights"]
    message = msgpack.unpackb(encode_packet(w, 7, 1.5, "cam"), raw=False)
    assert message == {"v": 1, "kind": "packet", "seq": 7, "t": 1.5, "source": "cam", "type": "Weights",
                       "payload": {"names": ["jawOpen", "eyeBlinkLeft"], "face": False,
                                   "values": {"dtype": "<f4", "shape": [2], "data": w.values.tobytes()}}}
    assert msgpack.unpackb(encode_end("snd"), raw=False) == {"v": 1, "kind": "end", "source": "snd"}


@pytest.mark.parametrize("kind", ["Weights", "Faces", "Landmarks", "Expression"])
def test_value_classes_round_trip_to_the_same_class(kind):
    value = sample_values()[kind]
    message = roundtrip(value)
    assert message["type"] == kind and message["seq"] == 7 and message["t"] == 1.5
    back = message["value"]
    assert type(back) is type(value)
    assert json.dumps(back.to_json(), sort_keys=True) == json.dumps(value.to_json(), sort_keys=True)
    if kind == "Expression":
        assert back.regressor == "deng" and back.image_size == (224, 224)
        np.testing.assert_array_equal(back.faces[0].pose.rotation, np.eye(3))
        np.testing.assert_array_equal(back.faces[0].meta["id"], np.arange(3.0))
        assert back.faces[1].pose is None
    if kind == "Weights":
        assert back.face is False and back.values.dtype == np.float32


def test_frames_raw_exact_and_jpeg_close():
    frame = np.random.default_rng(0).integers(0, 255, (48, 64, 3), dtype=np.uint8)
    raw = roundtrip(frame)["value"]
    assert raw.dtype == np.uint8 and np.array_equal(raw, frame) and not raw.flags.writeable
    smooth = np.zeros((48, 64, 3), np.uint8)
    smooth[:, :, 2] = 200  # red in BGR
    jpeg = roundtrip(smooth, jpeg_quality=90)
    assert "jpeg" in msgpack.unpackb(encode_packet(smooth, 0, 0.0, "s", 90), raw=False)["payload"]
    assert jpeg["value"].shape == (48, 64, 3) and abs(int(jpeg["value"][..., 2].mean()) - 200) <= 3


def test_plain_values_and_arrays():
    value = {"k": [1, 2.5, "x"], "a": np.arange(6, dtype=np.int16).reshape(2, 3)}
    back = roundtrip(value)["value"]
    assert back["k"] == [1, 2.5, "x"] and back["a"].dtype == np.int16
    np.testing.assert_array_equal(back["a"], value["a"])


def _weights_message(names, values) -> bytes:
    return msgpack.packb({"v": 1, "kind": "packet", "seq": 1, "t": 0.0, "source": "s", "type": "Weights",
                          "payload": {"names": names, "values": {"dtype": "<f4", "shape": [len(values)],
                                                                 "data": np.asarray(values, "<f4").tobytes()}}})


@pytest.mark.parametrize("names, values, message", [
    (["a", "b"], [0.5, float("nan")], "1 NaN or infinite"),
    (["a", "b"], [float("inf"), 0.0], "1 NaN or infinite"),
    ([1, 2], [0.0, 0.0], "expected a list of strings"),
    (["a", "a"], [0.0, 0.0], "appears twice"),
    ("ab", [0.0, 0.0], "expected a list of strings"),
])
def test_peer_values_are_validated_at_the_source(names, values, message):
    with pytest.raises(WireError, match=message):
        decode_message(_weights_message(names, values))


@pytest.mark.parametrize("data", [
    b"\xc1garbage",
    msgpack.packb({"v": 2, "kind": "packet"}),
    msgpack.packb([1, 2, 3]),
    msgpack.packb({"v": 1, "kind": "packet", "seq": 1, "t": 0.0, "source": "s", "type": "Weights",
                   "payload": {"names": ["a"], "values": {"dtype": "<f4", "shape": [3], "data": b"\0" * 4}}}),
    msgpack.packb({"v": 1, "kind": "packet", "seq": 1, "t": 0.0, "source": "s", "type": "Frame",
                   "payload": {"dtype": "|O", "shape": [1], "data": b"\0" * 8}}),
    msgpack.packb({"v": 1, "kind": "packet", "seq": 1, "t": 0.0, "source": "s", "type": "Faces", "payload": 5}),
])
def test_malformed_messages_raise_wire_error(data):
    with pytest.raises(WireError):
        decode_message(data)


def _nested(depth: int, make):
    """A value `depth` levels deep, built without recursion."""
    top = inner = make()
    for _ in range(depth - 1):
        child = make()
        if isinstance(inner, list):
            inner.append(child)
        else:
            inner["a"] = child
        inner = child
    return top


def test_a_payload_nested_a_thousand_deep_is_a_wire_error_not_a_recursion_error():
    deep_list = msgpack.packb({"v": 1, "kind": "packet", "seq": 1, "t": 0.0, "source": "s", "type": "Any",
                               "payload": _nested(1000, list)})
    assert len(deep_list) < 2000
    with pytest.raises(WireError, match="nested deeper than 32"):
        decode_message(deep_list)
    face = {"names": ["a"], "values": {"dtype": "<f4", "shape": [1], "data": b"\0" * 4}, "track_id": 0,
            "meta": _nested(1000, dict)}
    deep_meta = msgpack.packb({"v": 1, "kind": "packet", "seq": 1, "t": 0.0, "source": "s", "type": "Expression",
                               "payload": {"faces": [face]}})
    with pytest.raises(WireError, match="nested deeper than 32"):
        decode_message(deep_meta)
    # the declared type is checked first: a Weights receiver refuses it without decoding the payload
    with pytest.raises(WireError, match="type Expression on a Weights source"):
        decode_message(deep_meta, "Weights")
    # 32 levels are still fine
    ok = decode_message(msgpack.packb({"v": 1, "kind": "packet", "seq": 1, "t": 0.0, "source": "s", "type": "Any",
                                       "payload": _nested(30, list)}))
    assert isinstance(ok["value"], list)


def test_source_drops_and_counts_bad_messages_and_keeps_going():
    ctx = zmq.Context.instance()
    pub = ctx.socket(zmq.XPUB)
    port = pub.bind_to_random_port("tcp://127.0.0.1")
    try:
        nodes = [{"id": "rx", "type": "source.zmq",
                  "config": {"endpoint": f"tcp://127.0.0.1:{port}", "max_bytes": 1000}}]
        running = Running(nodes, "rx.out")
        assert pub.poll(10000) and pub.recv() == b"\x01"  # the subscription arrived
        good = Weights(("a",), np.array([0.5], np.float32))
        pub.send(b"not msgpack")
        pub.send(encode_packet(np.zeros((8, 8, 3), np.uint8), 1, 0.0, "s"))  # a Frame on a Weights source
        pub.send(encode_packet(good, 3, 2.0, "s"))
        pub.send(encode_end("s"))
        result = finished(running, 10)
        assert result.exit_code == 0
        assert [(p.seq, p.t, p.value.as_dict()) for p in running.packets] == [(3, 2.0, {"a": 0.5})]
        assert result.stats.nodes["rx"].errors == 2   # over max_bytes: tests/net/test_zmq_limits.py
    finally:
        pub.close(0)


def test_an_untyped_source_survives_a_message_nested_a_thousand_deep():
    ctx = zmq.Context.instance()
    pub = ctx.socket(zmq.XPUB)
    port = pub.bind_to_random_port("tcp://127.0.0.1")
    try:
        nodes = [{"id": "rx", "type": "source.zmq", "config": {"endpoint": f"tcp://127.0.0.1:{port}", "type": "Any"}}]
        running = Running(nodes, "rx.out")
        assert pub.poll(10000) and pub.recv() == b"\x01"
        pub.send(msgpack.packb({"v": 1, "kind": "packet", "seq": 1, "t": 0.0, "source": "s", "type": "Any",
                                "payload": _nested(1000, list)}))           # 1 KB that used to kill the source
        pub.send(encode_packet([1, 2], 2, 1.0, "s"))
        pub.send(encode_end("s"))
        result = finished(running, 10)
        assert result.exit_code == 0
        assert [p.value for p in running.packets] == [[1, 2]]
        assert result.stats.nodes["rx"].errors == 1
    finally:
        pub.close(0)


def test_in_process_frames_and_expression_round_trip():
    port = free_port(socket.SOCK_STREAM)
    values = [sample_values()["Expression"]] * 3
    rx_nodes = [{"id": "rx", "type": "source.zmq",
                 "config": {"endpoint": f"tcp://127.0.0.1:{port}", "type": "Expression"}}]
    running = Running(rx_nodes, "rx.out")
    tx = {"version": 1, "nodes": [
        source("src", values, "Expression"),
        {"id": "tx", "type": "sink.zmq", "inputs": {"in": "src.out"},
         "config": {"endpoint": f"tcp://127.0.0.1:{port}", "wait_subscribers": 1}}]}
    assert build_graph(tx, extra_types=TESTING_TYPES).run().exit_code == 0
    finished(running, 10)
    assert [p.seq for p in running.packets] == [0, 1, 2]
    assert all(isinstance(p.value, Expression) and p.value.faces[0].names == ("a", "b") for p in running.packets)


def test_round_trip_between_two_processes(tmp_path):
    port = free_port(socket.SOCK_STREAM)
    out = tmp_path / "received.jsonl"
    receiver = write_graph_file(tmp_path / "rx.yaml", [
        {"id": "rx", "type": "source.zmq", "config": {"endpoint": f"tcp://127.0.0.1:{port}"}},
        {"id": "out", "type": "sink.jsonl", "inputs": {"in": "rx.out"}, "config": {"path": str(out)}}])
    proc = start_facegraph("run", receiver)
    try:
        tx = {"version": 1, "nodes": [
            {"id": "sine", "type": "source.sine", "config": {"names": ["p", "q"], "fps": 0, "count": 50}},
            {"id": "tx", "type": "sink.zmq", "inputs": {"in": "sine.weights"},
             "config": {"endpoint": f"tcp://127.0.0.1:{port}", "wait_subscribers": 1}}]}
        result = build_graph(tx).run()
        assert result.exit_code == 0
        _, err = proc.communicate(timeout=30)
    finally:
        proc.kill()
    assert proc.returncode == 0, err
    rows = [json.loads(line) for line in out.read_text().splitlines()]
    assert [r["seq"] for r in rows] == list(range(50))
    expected = [0.5 + 0.5 * np.sin(2 * np.pi * 0.5 * n / 30 + np.array([0, np.pi / 4])) for n in (0, 49)]
    np.testing.assert_allclose([rows[0]["value"]["p"], rows[0]["value"]["q"]], expected[0], atol=1e-6)
    np.testing.assert_allclose([rows[49]["value"]["p"], rows[49]["value"]["q"]], expected[1], atol=1e-6)


def test_config_errors():
    for config, field in [({"endpoint": "http://x"}, "endpoint"), ({"type": "Weight"}, "type")]:
        with pytest.raises(GraphError, match=f"config '{field}'"):
            run_graph([{"id": "rx", "type": "source.zmq", "config": config}], "rx.out")


def test_frame_typed_source_feeds_a_frame_input():
    graph = build_graph({"version": 1, "nodes": [{"id": "rx", "type": "source.zmq", "config": {"type": "Frame"}},
                                                 collect("c", "rx.out")]}, extra_types=TESTING_TYPES)
    assert str(graph.port_types[("rx", "out")]) == "Frame"


@pytest.mark.parametrize("endpoint", ["tcp://127.0.0.1:5555\n", "tcp://127.0.0.1:99999", "udp://x:1"])
def test_endpoint_check_refuses_malformed_endpoints(endpoint):
    from facegraph.engine import ConfigError
    from facegraph.plugins.net.zmq_endpoint import check_endpoint

    with pytest.raises(ConfigError):
        check_endpoint(endpoint)
    check_endpoint("tcp://127.0.0.1:5555")   # the default passes


def test_a_live_receiver_is_not_stopped_by_a_peers_end_message():
    """A spoofed {kind: end} must not end a live show; offline (or stop_on_end: true) it still finishes a take."""
    ctx = zmq.Context.instance()
    pub = ctx.socket(zmq.XPUB)
    port = pub.bind_to_random_port("tcp://127.0.0.1")
    try:
        nodes = [{"id": "rx", "type": "source.zmq", "config": {"endpoint": f"tcp://127.0.0.1:{port}"}}]
        running = Running(nodes, "rx.out", mode="live")
        assert pub.poll(10000) and pub.recv() == b"\x01"
        pub.send(encode_end("intruder"))
        good = Weights(("a",), np.array([0.5], np.float32))
        pub.send(encode_packet(good, 1, 1.0, "s"))
        running.wait_for(lambda: len(running.packets) == 1)
        assert running.thread.is_alive()                              # still receiving after the end message
        assert running.stop().exit_code == 0
    finally:
        pub.close(0)
