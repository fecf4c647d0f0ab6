"""I/O throughput next to a bare reference measured in the same run; prints JSON.

    .venv/bin/python benchmarks/io.py [--quick]

- osc: VMC frames/s with 52 shapes: sink.osc's encoder + sendto, and the whole graph
  (source.sine -> sink.osc); reference: python-osc's own builders + SimpleUDPClient.
- zmq: packets/s over tcp loopback (one PUB, one SUB thread) for a 52-weight packet and a
  640x480 frame with facegraph's msgpack codec; reference: the same bytes sizes sent raw.
- maya: lock-step commands/s (52 setAttr calls each) to the fake command port; reference: a bare
  socket sending the same command text and reading the reply. The fake evaluates in Python, as
  Maya does, but Maya's main-thread scheduling is not modelled: real Maya is slower.
- livelink / ifacialmocap: frames/s sink.livelink and sink.ifacialmocap encode and send (52 ARKit
  shapes with a pose and gaze, to a loopback socket; ifacialmocap after a real request), and the whole
  graph source.sine -> sink; reference: a bare struct.pack of the same Live Link layout + sendto, and
  a plain f-string join of the same iFacialMocap text + sendto.
- vtubestudio: frames/s of VTube Studio InjectParameterDataRequests (19 default parameters from 52
  shapes, pose and gaze): encoding alone, encode + send + read the answer in lock-step as the sink's
  helper thread does (to tests/fakes/vtubestudio_server.py), and the graph source.sine -> sink; reference:
  a bare websockets client sending the same pre-encoded text and reading each answer.
- video: decode frames/s of a 640x480 MJPG file through source.video (graph into sink.null)
  versus a plain cv2.VideoCapture read loop.
"""

from __future__ import annotations

import argparse
import json
import socket
import struct
import sys
import tempfile
import threading
import time
from pathlib import Path

import cv2
import numpy as np
import zmq

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))  # tests.fakes.maya_server

from _reference import python_osc_vmc_bundle  # noqa: E402
from facegraph.engine import build_graph  # noqa: E402
from facegraph.values.weights import Weights  # noqa: E402
from facegraph.plugins.net.maya_port import CommandPort, pack_commands, weight_calls  # noqa: E402
from facegraph.plugins.sinks.osc import OscSink  # noqa: E402
from facegraph.plugins.net.wire import decode_message, encode_packet  # noqa: E402
from tests.fakes.maya_server import FakeMayaServer  # noqa: E402
from tests.support import ARKIT  # noqa: E402


def rate(count: int, seconds: float) -> float:
    return round(count / seconds, 1) if seconds > 0 else float("inf")


def weights52() -> Weights:
    return Weights(tuple(ARKIT), np.linspace(0, 1, 52, dtype=np.float32))


# --- OSC ---------------------------------------------------------------------------------------
def bench_osc(frames: int) -> dict:
    from pythonosc.udp_client import SimpleUDPClient

    sink_socket = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sink_socket.bind(("127.0.0.1", 0))  # nobody reads: the kernel drops overflow, senders never block
    port = sink_socket.getsockname()[1]
    w = weights52()

    node = OscSink("osc", OscSink.config_schema.validate({"port": port}))
    node.open(None)
    start = time.perf_counter()
    for _ in range(frames):
        for gram in node.datagrams(w):
            node.peer.send(gram)
    node_s = time.perf_counter() - start
    node.close()

    client = SimpleUDPClient("127.0.0.1", port)
    start = time.perf_counter()
    for _ in range(frames):
        client.send(python_osc_vmc_bundle(w.names, w.values.tolist()))
    ref_s = time.perf_counter() - start

    spec = {"version": 1, "mode": "offline", "nodes": [
        {"id": "sine", "type": "source.sine", "config": {"names": ARKIT, "fps": 0, "count": frames}},
        {"id": "osc", "type": "sink.osc", "inputs": {"weights": "sine.weights"}, "config": {"port": port}}]}
    result = build_graph(spec).run()
    sink_socket.close()
    return {"shapes": 52, "frames": frames, "datagram_bytes": len(node.datagrams(w)[0]),
            "sink_osc_frames_per_s": rate(frames, node_s),
            "graph_sine_to_osc_frames_per_s": rate(frames, result.stats.seconds),
            "reference_python_osc_frames_per_s": rate(frames, ref_s)}


# --- Live Link Face / iFacialMocap -----------------------------------------------------------------
def weights52_posed() -> Weights:
    from facegraph.values.face import Gaze
    from tests.support.filters import pose

    w = weights52()
    return Weights(w.names, w.values, True, {}, pose(12.0, -5.0, 3.0), Gaze(4.0, 2.0, 3.0, 2.0))


def bench_livelink(frames: int) -> dict:
    from facegraph.engine.packet import Packet
    from facegraph.plugins.sinks.livelink import LiveLinkSink

    sink_socket = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sink_socket.bind(("127.0.0.1", 0))  # nobody reads: the kernel drops overflow, the sink never blocks
    port = sink_socket.getsockname()[1]
    w = weights52_posed()
    node = LiveLinkSink("ll", LiveLinkSink.config_schema.validate({"port": port}))
    node.open(None)
    start = time.perf_counter()
    for i in range(frames):
        node.process({"weights": Packet(w, i, i / 60, "b")})
    node_s = time.perf_counter() - start
    size = len(node.datagram(w, 0.0))
    node.close()

    head = struct.pack(">B", 6) + struct.pack(">i", 36) + b"0" * 36 + struct.pack(">i", 9) + b"facegraph"
    values = w.values.tolist() + [0.2, -0.08, 0.05, 0.07, 0.03, 0.0, 0.05, 0.03, 0.0]
    ref = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    start = time.perf_counter()
    for i in range(frames):
        ref.sendto(head + struct.pack(">ifiiB61f", i, 0.0, 60, 1, 61, *values), ("127.0.0.1", port))
    ref_s = time.perf_counter() - start
    ref.close()

    spec = {"version": 1, "mode": "offline", "nodes": [
        {"id": "sine", "type": "source.sine", "config": {"names": ARKIT, "fps": 0, "count": frames}},
        {"id": "ll", "type": "sink.livelink", "inputs": {"weights": "sine.weights"}, "config": {"port": port}}]}
    result = build_graph(spec).run()
    sink_socket.close()
    return {"shapes": 52, "frames": frames, "datagram_bytes": size,
            "sink_livelink_frames_per_s": rate(frames, node_s),
            "graph_sine_to_livelink_frames_per_s": rate(frames, result.stats.seconds),
            "reference_struct_pack_frames_per_s": rate(frames, ref_s)}


def bench_ifacialmocap(frames: int) -> dict:
    from facegraph.engine.packet import Packet
    from facegraph.plugins.sinks.ifacialmocap import REQUEST, WIRE_NAMES, IFacialMocapSink

    receiver = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    receiver.bind(("127.0.0.1", 0))
    w = weights52_posed()
    node = IFacialMocapSink("imc", IFacialMocapSink.config_schema.validate(
        {"port": _free_port(), "reply_port": receiver.getsockname()[1], "rate": 0}))
    node.open(None)
    receiver.sendto(REQUEST.encode(), node.address)
    deadline = time.monotonic() + 5
    while not node.clients and time.monotonic() < deadline:
        node.poll_requests()
        time.sleep(0.001)
    start = time.perf_counter()
    for i in range(frames):
        node.process({"weights": Packet(w, i, i / 60, "b")})
    node_s = time.perf_counter() - start
    size = len(node.encoder.text(w))
    node.close()

    ref = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    target = receiver.getsockname()
    start = time.perf_counter()
    for _ in range(frames):
        ints = [int(round(v * 100)) for v in w.values.tolist()]
        text = "|".join(f"{n}-{v}" for n, v in zip(WIRE_NAMES, ints)) + "|=head#-5,12,3,0.001,0,0.005|" \
            "rightEye#2,3,0|leftEye#2,4,0|"
        ref.sendto(text.encode("ascii"), target)
    ref_s = time.perf_counter() - start
    ref.close()
    receiver.close()
    return {"shapes": 52, "frames": frames, "datagram_bytes": size,
            "sink_ifacialmocap_frames_per_s": rate(frames, node_s),
            "reference_fstring_join_frames_per_s": rate(frames, ref_s)}


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


# --- VTube Studio ------------------------------------------------------------------------------
def bench_vtubestudio(frames: int) -> dict:
    from websockets.sync.client import connect

    from facegraph.plugins.net.vtubestudio_api import Session, TokenStore, envelope
    from facegraph.plugins.sinks.vtubestudio import ScoreReader, inject_data, parameters
    from tests.fakes.vtubestudio_server import FakeVTubeStudio

    w = weights52_posed()
    reader = ScoreReader()
    start = time.perf_counter()
    for _ in range(frames):
        json.dumps(envelope("InjectParameterDataRequest", "fg-inject-1", inject_data(*parameters(w, reader(w)))),
                   separators=(",", ":"), allow_nan=False)
    encode_s = time.perf_counter() - start
    with tempfile.TemporaryDirectory() as tmp, FakeVTubeStudio() as server:
        url = f"ws://127.0.0.1:{server.port}"
        session = Session(url, "facegraph", "facegraph", TokenStore(Path(tmp) / "t.json", "facegraph", "facegraph"),
                          reply_timeout=5.0, approval_timeout=5.0)
        session.connect()
        session.authenticate()
        start = time.perf_counter()
        for _ in range(frames):  # what the sink's helper thread does per frame: encode, send, read the answer
            session.request("InjectParameterDataRequest", inject_data(*parameters(w, reader(w))), prefix="inject")
        sink_s = time.perf_counter() - start
        session.close()
        text = json.dumps(envelope("InjectParameterDataRequest", "ref", inject_data(*parameters(w, reader(w)))))
        token = json.loads((Path(tmp) / "t.json").read_text())["authenticationToken"]
        with connect(url, compression=None) as ws:  # reference: the same text, pre-encoded, bare client
            ws.send(json.dumps(envelope("AuthenticationRequest", "a", {
                "pluginName": "facegraph", "pluginDeveloper": "facegraph", "authenticationToken": token})))
            ws.recv()
            start = time.perf_counter()
            for _ in range(frames):
                ws.send(text)
                ws.recv()
            ref_s = time.perf_counter() - start
        spec = {"version": 1, "mode": "offline", "nodes": [
            {"id": "sine", "type": "source.sine", "config": {"names": ARKIT, "fps": 0, "count": frames}},
            {"id": "vts", "type": "sink.vtubestudio", "inputs": {"weights": "sine.weights"},
             "config": {"port": server.port, "token_file": str(Path(tmp) / "t.json"), "rate": 0}}]}
        graph = build_graph(spec)
        result = graph.run()
        node = graph.nodes["vts"]
    return {"parameters": 19, "frames": frames, "message_bytes": len(text),
            "encode_frames_per_s": rate(frames, encode_s),
            "sink_vtubestudio_encode_send_answer_frames_per_s": rate(frames, sink_s),
            "graph_sine_to_vtubestudio_frames_per_s": rate(frames, result.stats.seconds),
            "graph_sent": node.sent, "graph_dropped_latest_wins": node.dropped,
            "reference_bare_websockets_client_frames_per_s": rate(frames, ref_s),
            "note": "lock-step to the fake server in Python on the same machine; the graph never waits on it "
                    "(frames it outruns are dropped, latest wins)"}


# --- ZeroMQ ------------------------------------------------------------------------------------
def _pubsub(count: int, make, decode) -> float:
    """Seconds to deliver `count` messages PUB -> SUB over tcp loopback: make(i) on the sending
    thread, decode(bytes) on the receiving thread."""
    ctx = zmq.Context.instance()
    pub, sub = ctx.socket(zmq.XPUB), ctx.socket(zmq.SUB)
    for s in (pub, sub):
        s.setsockopt(zmq.LINGER, 0)
    pub.setsockopt(zmq.SNDHWM, 0)  # unbounded: measure throughput, not drops
    sub.setsockopt(zmq.RCVHWM, 0)
    port = pub.bind_to_random_port("tcp://127.0.0.1")
    sub.setsockopt(zmq.SUBSCRIBE, b"")
    sub.connect(f"tcp://127.0.0.1:{port}")
    pub.recv()  # the subscription: no slow-joiner loss

    def receive():
        for _ in range(count):
            decode(sub.recv(copy=False).buffer)

    thread = threading.Thread(target=receive)
    start = time.perf_counter()
    thread.start()
    for i in range(count):
        m = make(i)
        pub.send(m, copy=len(m) < 65536)
    thread.join()
    seconds = time.perf_counter() - start
    pub.close()
    sub.close()
    return seconds


def bench_zmq(weights_count: int, frame_count: int) -> dict:
    out = {}
    frame = np.random.default_rng(0).integers(0, 256, (480, 640, 3), dtype=np.uint8)
    frame = cv2.GaussianBlur(frame, (0, 0), 3)  # camera-like content: noise is JPEG's worst case
    for label, value, count, quality in [("weights52", weights52(), weights_count, 0),
                                         ("frame640x480_raw", frame, frame_count, 0),
                                         ("frame640x480_jpeg90", frame, frame_count, 90)]:
        def make(i):
            return encode_packet(value, i, 0.0, "bench", quality)

        size = len(make(0))
        raw = bytes(size)
        _pubsub(max(10, count // 10), make, decode_message)  # warm up sockets and caches
        ref_s = _pubsub(count, lambda i: raw, lambda data: None)
        fg_s = _pubsub(count, make, lambda data: decode_message(bytes(data)))
        out[label] = {"packets": count, "message_bytes": size,
                      "facegraph_packets_per_s": rate(count, fg_s),
                      "reference_raw_bytes_packets_per_s": rate(count, ref_s)}
    return out


# --- Maya --------------------------------------------------------------------------------------
def bench_maya(commands: int) -> dict:
    w = weights52()
    with FakeMayaServer({"blendShape1": ARKIT}) as server:
        port = CommandPort("127.0.0.1", server.port, reply_timeout=5)
        port.connect()
        start = time.perf_counter()
        for i in range(commands):
            for command in pack_commands(weight_calls("blendShape1", w.names, w.values.tolist(), None), 4096):
                assert port.execute(command) == "fg:ok"
        sink_s = time.perf_counter() - start
        port.close()
        text = pack_commands(weight_calls("blendShape1", w.names, w.values.tolist(), None), 4096)[0].encode()
        time.sleep(0.1)  # the fake serves one client at a time: let it notice the close
        with socket.create_connection(("127.0.0.1", server.port)) as s:
            start = time.perf_counter()
            for _ in range(commands):
                s.sendall(text)
                reply = b""
                while not reply.endswith(b"\n\x00"):
                    reply += s.recv(4096)
            ref_s = time.perf_counter() - start
    return {"shapes": 52, "commands": commands, "command_bytes": len(text),
            "sink_maya_commands_per_s": rate(commands, sink_s),
            "reference_bare_socket_commands_per_s": rate(commands, ref_s),
            "note": "fake port evaluates in Python; real Maya adds main-thread scheduling"}


# --- video -------------------------------------------------------------------------------------
def bench_video(frames: int) -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        path = str(Path(tmp) / "bench.avi")
        writer = cv2.VideoWriter(path, cv2.VideoWriter_fourcc(*"MJPG"), 30, (640, 480))
        rng = np.random.default_rng(0)
        base = rng.integers(0, 256, (480, 640, 3), dtype=np.uint8)
        for i in range(frames):
            writer.write(np.roll(base, i, axis=1))
        writer.release()
        cap = cv2.VideoCapture(path)
        start = time.perf_counter()
        read = 0
        while cap.read()[0]:
            read += 1
        ref_s = time.perf_counter() - start
        cap.release()
        spec = {"version": 1, "mode": "offline", "nodes": [
            {"id": "src", "type": "source.video", "config": {"path": path}},
            {"id": "out", "type": "sink.null", "inputs": {"in": "src.frame"}}]}
        result = build_graph(spec).run()
        got = result.stats.nodes["out"].packets_in
    return {"frames": frames, "size": "640x480", "codec": "MJPG",
            "source_video_graph_frames_per_s": rate(got, result.stats.seconds),
            "reference_cv2_videocapture_frames_per_s": rate(read, ref_s)}


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description="facegraph I/O benchmarks (JSON on stdout)")
    parser.add_argument("--quick", action="store_true", help="fewer iterations (a smoke run)")
    args = parser.parse_args(argv)
    scale = 0.1 if args.quick else 1.0
    n = lambda count: max(10, int(count * scale))  # noqa: E731
    report = {
        "osc_vmc": bench_osc(n(3000)),
        "livelink": bench_livelink(n(5000)),
        "ifacialmocap": bench_ifacialmocap(n(5000)),
        "vtubestudio": bench_vtubestudio(n(3000)),
        "zmq": bench_zmq(n(20000), n(300)),
        "maya": bench_maya(n(2000)),
        "video": bench_video(n(600)),
        "machine": {"cpus": __import__("os").cpu_count(), "opencv": cv2.__version__, "pyzmq": zmq.__version__},
    }
    print(json.dumps(report, indent=2))


if __name__ == "__main__":
    main()
