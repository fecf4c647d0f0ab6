"""sink.preview's server without a browser: Host/Origin checks, malformed messages, a stalled viewer,
the rig it serves, its config errors and `facegraph preview`'s wiring."""

from __future__ import annotations

import http.client
import json
import logging
import socket
from pathlib import Path

import pytest
from websockets.exceptions import InvalidStatus
from websockets.sync.client import connect

from facegraph.engine.errors import GraphError
from facegraph.engine.graph import build_graph
from facegraph.engine.spec import load_spec
from facegraph.plugins.preview.guard import Guard
from facegraph.plugins.preview.insert import PreviewOptions, insert_preview
from facegraph.plugins.preview.rig_asset import load_rig_asset
from facegraph.plugins.rigs.rig import RigError

from tests.support import REPO, start_facegraph
from tests.support.preview import Running, Steered, raw_websocket, wait_for
from tests.support.rigs import write_gltf_rig, write_obj_rig


def preview_spec(bucket: str, mode: str = "live", source: dict | None = None, **config) -> dict:
    return {"version": 1, "mode": mode, "nodes": [
        {"id": "src", "type": "testing.steered", "config": {"bucket": bucket, **(source or {})}},
        {"id": "pv", "type": "sink.preview", "inputs": {"frame": "src.frame", "weights": "src.weights"},
         "config": config}]}


def get(port: int, path: str = "/", host: str | None = None, origin: str | None = None) -> tuple[int, bytes, dict]:
    conn = http.client.HTTPConnection("127.0.0.1", port, timeout=10)
    headers = {"Host": host or f"127.0.0.1:{port}"}
    if origin:
        headers["Origin"] = origin
    conn.request("GET", path, headers=headers)
    response = conn.getresponse()
    return response.status, response.read(), dict(response.getheaders())


def messages_until(ws, kind: str, limit: int = 500) -> dict:
    for _ in range(limit):
        message = ws.recv(timeout=10)
        if isinstance(message, str) and json.loads(message)["type"] == kind:
            return json.loads(message)
    raise AssertionError(f"no {kind} message")


def test_guard_accepts_only_its_own_host_and_origin():
    guard = Guard("127.0.0.1", 8080)
    assert guard.refusal("127.0.0.1:8080", None, websocket=False) is None
    assert guard.refusal("localhost:8080", "http://localhost:8080", websocket=True) is None
    assert "Host" in guard.refusal("evil.example:8080", None, websocket=False)        # DNS rebinding
    assert "Host" in guard.refusal("127.0.0.1:9999", None, websocket=False)
    assert "Host" in guard.refusal(None, None, websocket=False)
    assert "Origin" in guard.refusal("127.0.0.1:8080", "http://evil.example", websocket=True)
    assert "Origin" in guard.refusal("127.0.0.1:8080", "http://127.0.0.1:8080.evil.example", websocket=False)
    assert "Origin" in guard.refusal("127.0.0.1:8080", None, websocket=True)          # not a browser page
    wildcard = Guard("0.0.0.0", 8080)
    assert wildcard.refusal("192.168.1.20:8080", None, websocket=False) is None
    assert "Host" in wildcard.refusal("rebound.example:8080", None, websocket=False)


def test_http_and_websocket_refuse_a_foreign_host_or_origin():
    with Running(preview_spec("guard")) as run:
        port = run.preview.server.port
        status, body, headers = get(port)
        assert status == 200 and b"facegraph preview" in body
        assert "frame-ancestors 'none'" in headers["Content-Security-Policy"]
        assert get(port, host=f"localhost:{port}")[0] == 200
        assert get(port, "/static/three/three.module.min.js")[0] == 200
        assert get(port, "/static/three/LICENSE")[0] == 200
        assert get(port, host=f"evil.example:{port}")[0] == 403
        assert get(port, origin="http://evil.example")[0] == 403
        assert get(port, "/static/../node.py")[0] == 404
        assert get(port, "/rig/x")[0] == 404   # no rig configured
        with pytest.raises(InvalidStatus) as refused:
            connect(f"ws://127.0.0.1:{port}/ws", origin="http://evil.example", open_timeout=10)
        assert refused.value.response.status_code == 403
        for host, origin in ((f"evil.example:{port}", f"http://evil.example:{port}"), (f"127.0.0.1:{port}", None)):
            sock, status_line = raw_websocket(port, host, origin)
            sock.close()
            assert " 403 " in status_line, (host, origin, status_line)
        assert run.preview.server.refused == 5
        with connect(f"ws://127.0.0.1:{port}/ws", origin=f"http://127.0.0.1:{port}", open_timeout=10) as ws:
            hello = json.loads(ws.recv(timeout=10))
            assert hello["type"] == "hello" and hello["inputs"] == ["frame", "weights"]


def test_malformed_messages_are_ignored_and_counted():
    Steered.state["malformed"] = {"jawOpen": 0.25}
    with Running(preview_spec("malformed")) as run:
        port = run.preview.server.port
        with connect(f"ws://127.0.0.1:{port}/ws", origin=f"http://127.0.0.1:{port}", open_timeout=10) as ws:
            for bad in (b"\x00binary", "not json", "[]", '{"type": 5}', '{"type": "reboot"}',
                        '{"type": "mapper", "index": "../../etc/passwd"}', '{"type": "mapper", "index": 0}',
                        json.dumps({"type": "neutral", "pad": "x" * 5000})):
                ws.send(bad)
            ws.send('{"type": "neutral"}')
            reply = messages_until(ws, "reply")
            assert reply == {"type": "reply", "command": "neutral", "ok": False,
                             "text": "no neutral trigger in this graph"}
            state = messages_until(ws, "state")
            assert state["names"] == ["jawOpen"] and state["values"] == [0.25]
        assert run.preview.server.malformed == 8


def test_a_viewer_that_never_reads_does_not_hold_up_the_graph():
    """A stalled tab fills its own queue (drops counted) while the graph and another tab go on."""
    source = {"fps": 200, "width": 640, "height": 480, "noise": True}
    run = Running(preview_spec("stalled", source=source, jpeg_width=640, jpeg_quality=100, jpeg_fps=60,
                               rate=100, queue=2))
    try:
        port = run.preview.server.port
        stalled, status_line = raw_websocket(port, f"127.0.0.1:{port}", f"http://127.0.0.1:{port}")
        assert " 101 " in status_line
        server = run.preview.server
        wait_for(lambda: len(server.viewers) == 1, "the stalled viewer did not register")
        stalled_viewer = next(iter(server.viewers))
        wait_for(lambda: stalled_viewer.dropped > 20, "the stalled viewer never overflowed its queue")
        sink = run.runtime.runners["pv"].stats
        before = sink.packets_in
        with connect(f"ws://127.0.0.1:{port}/ws", origin=f"http://127.0.0.1:{port}", open_timeout=10,
                     max_size=None) as ws:
            first = messages_until(ws, "state")["seq"]
            later = [messages_until(ws, "state")["seq"] for _ in range(5)]
            assert later[-1] > first
        wait_for(lambda: sink.packets_in > before + 50, "the graph stopped moving")
        wait_for(lambda: len(server.viewers) == 1, "a closed tab stayed registered")   # only the stalled one
        result = run.stop()   # with the stalled tab still connected: it is cut off, not waited for
        stalled.close()
    finally:
        run.runtime.request_stop()
    assert result.exit_code == 0
    assert server.dropped_total() >= 20


def test_config_mistakes_are_one_line_errors(tmp_path):
    def error(**config) -> str:
        with pytest.raises(GraphError) as caught:
            build_graph(preview_spec("config", **config), extra_types=[Steered])
        assert "\n" not in str(caught.value)
        return str(caught.value)

    assert "0.0.0.0 is not a loopback address; set remote: true" in error(host="0.0.0.0")
    assert "'mappers': a mapper menu needs mapper_port" in error(mappers=["a.onnx"])
    assert "'mapper_node': mapper_port needs the id" in error(mapper_port=9000)
    assert "node 'pv'" in error(rig=str(tmp_path / "none.yaml")) and "'rig'" in error(rig=str(tmp_path / "none.yaml"))
    menu = dict(mapper_node="map", mapper_port=9000, mappers=["a.onnx"])
    assert "'mapper_rigs': 2 rig files for 1 mappers" in error(**menu, mapper_rigs=["", ""])
    missing = error(**menu, mapper_rigs=[str(tmp_path / "none.yaml")])
    assert "'mapper_rigs'" in missing and "none.yaml" in missing
    build_graph(preview_spec("config", host="0.0.0.0", remote=True), extra_types=[Steered])


def test_a_remote_bind_needs_the_option_and_warns(caplog):
    with caplog.at_level(logging.WARNING, logger="facegraph"):
        with Running(preview_spec("remote", host="0.0.0.0", remote=True)) as run:
            port = run.preview.server.port
            assert get(port)[0] == 200
            assert get(port, host=f"rebound.example:{port}")[0] == 403
    assert any("anyone who can reach this machine" in r.getMessage() for r in caplog.records)


def test_the_rigs_are_served_from_their_own_files_or_exported(tmp_path):
    facs50 = load_rig_asset(str(REPO / "graphs/rigs/facs50/rig.yaml"))
    assert set(facs50.files) == {"facs50.gltf", "facs50.bin"}
    assert facs50.alias["jawOpen"] == ["AU26"] and "AU26" not in facs50.alias
    assert facs50.files["facs50.bin"] == (REPO / "graphs/rigs/facs50/facs50.bin").read_bytes()
    obj = load_rig_asset(str(write_obj_rig(tmp_path)))
    doc = json.loads(obj.files[obj.entry])
    assert doc["meshes"][0]["extras"]["targetNames"] == ["lift", "widen"]
    assert doc["buffers"][0]["uri"] in obj.files
    assert not list(tmp_path.glob("*.gltf"))   # exported in memory, nothing left in the rig folder
    (tmp_path / "gltf").mkdir()
    rig = write_gltf_rig(tmp_path / "gltf")
    gltf = rig.parent / "quad.gltf"
    doc = json.loads(gltf.read_text())
    doc["buffers"][0]["uri"] = "../secret.bin"
    gltf.write_text(json.dumps(doc))
    with pytest.raises(RigError, match="serves buffers next to the glTF only"):
        load_rig_asset(str(rig))


def test_the_preview_command_wires_frame_landmarks_expression_and_the_weights_a_sink_gets():
    spec = load_spec(REPO / "graphs/webcam_rig_vmc.yaml")
    graph = build_graph(spec)
    to_osc = spec.node("osc").inputs["weights"]   # what the avatar gets (after smoothing and hold)
    node = insert_preview(spec, graph, PreviewOptions())
    assert {p: f"{w.node}.{w.output}" for p, w in node.inputs.items()} == {
        "frame": "cam.frame", "landmarks": "mesh.landmarks", "expression": "expr.expression",
        "weights": f"{to_osc.node}.{to_osc.output}"}
    assert node.config["rig"].endswith("graphs/rigs/facs50/rig.yaml")
    assert node.config["mappers"][0] == "graphs/rigs/facs50/mapper.onnx"
    assert any(m.endswith("ict52/mapper.onnx") for m in node.config["mappers"])
    # each mapper's own rig, for the 3D view to switch to when it is loaded
    assert node.config["mapper_rigs"] == [str(Path(m).parent / "rig.yaml") for m in node.config["mappers"]]
    assert node.config["mapper_node"] == "rig" and node.config["mapper_port"] == spec.node("rig").config["control_port"]
    assert "neutral_port" not in node.config   # expr has no calibration name
    build_graph(spec)   # the result validates


def test_the_preview_command_refuses_another_host_without_remote(cli):
    code, out, err = cli("preview", REPO / "graphs/webcam_rig_vmc.yaml", "--host", "0.0.0.0")
    assert code == 1 and out == ""
    assert err.strip() == ("facegraph: --host 0.0.0.0: not a loopback address; add --remote to serve other "
                           "machines (whoever reaches it sees the camera)")


def test_a_missing_browser_skips_but_fails_where_it_is_required(monkeypatch):
    from tests.support import preview as preview_support

    monkeypatch.setattr(preview_support, "CHROMIUM", "/nonexistent/chromium")
    monkeypatch.setattr(preview_support.shutil, "which", lambda name: None)
    monkeypatch.delenv("FACEGRAPH_REQUIRE_BROWSER", raising=False)
    with pytest.raises(pytest.skip.Exception, match="no Chromium at /nonexistent/chromium"):
        preview_support.browser_or_skip()
    monkeypatch.setenv("FACEGRAPH_REQUIRE_BROWSER", "1")
    with pytest.raises(pytest.fail.Exception, match="FACEGRAPH_REQUIRE_BROWSER=1 but no Chromium"):
        preview_support.browser_or_skip()


def test_nothing_is_encoded_for_tabs_whose_queues_are_full():
    from facegraph.plugins.preview.server import PreviewServer
    from facegraph.plugins.preview.viewer import Viewer

    server = PreviewServer("127.0.0.1", 0, None, hello=dict, on_command=lambda viewer, command: None, queue=1)
    try:
        built = []
        make = lambda: built.append(1) or ["message"]   # noqa: E731
        stalled, reading = Viewer(1), Viewer(1)
        server.viewers.update({stalled, reading})
        server.broadcast(make)                    # both have room: built once, offered to both
        assert built == [1] and stalled.dropped == reading.dropped == 0
        assert reading.take(0.1) == ["message"]
        server.broadcast(make)                    # one has room: built; the full one drops its oldest
        assert built == [1, 1] and stalled.dropped == 1 and reading.dropped == 0
        server.broadcast(make)                    # both full: nothing built, each counts a drop
        assert built == [1, 1] and stalled.dropped == 2 and reading.dropped == 1
        assert server.dropped_total() == 3
    finally:
        server.viewers.clear()
        server.close()


def read_port(proc, until: str) -> int:
    """The page's port from `facegraph preview`'s log, read until a line containing `until`."""
    import time

    deadline, port = time.monotonic() + 30, None
    while time.monotonic() < deadline:
        line = proc.stderr.readline()
        assert line, f"facegraph preview ended before saying {until!r}"
        if "http://127.0.0.1:" in line:
            port = int(line.split("http://127.0.0.1:", 1)[1].split("/", 1)[0])
        if until in line:
            return port
    raise AssertionError(f"facegraph preview never said {until!r}")


def test_facegraph_preview_serves_the_page_of_a_graph_until_ctrl_c(tmp_path):
    import signal

    graph = tmp_path / "sine.yaml"
    graph.write_text("version: 1\nmode: live\nnodes:\n"
                     "  - {id: src, type: source.sine, config: {names: [jawOpen], fps: 30}}\n"
                     "  - {id: out, type: sink.null, inputs: {in: src.weights}}\n")
    proc = start_facegraph("preview", graph, stdout=None)
    try:
        port = read_port(proc, "preview at http://127.0.0.1:")
        assert get(port)[0] == 200
        with connect(f"ws://127.0.0.1:{port}/ws", origin=f"http://127.0.0.1:{port}", open_timeout=10) as ws:
            assert json.loads(ws.recv(timeout=10))["inputs"] == ["weights"]   # wired to src.weights
            assert messages_until(ws, "state")["names"] == ["jawOpen"]
        proc.send_signal(signal.SIGINT)
        assert proc.wait(timeout=20) == 130
    finally:
        if proc.poll() is None:
            proc.kill()


def test_a_packet_with_a_nan_time_gives_the_page_valid_json():
    """A NaN latency made the page's JSON.parse reject whole state messages (40 of 65 lost)."""
    import json
    import math

    from facegraph.engine.packet import Packet
    from facegraph.values.weights import Weights
    from facegraph.plugins.preview.sink_preview import PreviewSink

    node = object.__new__(PreviewSink)
    node.fps, node._session = 0.0, None
    for t in (math.nan, math.inf):
        state = node._state({"weights": Packet(Weights.from_dict({"jawOpen": 0.5}), 1, t, "src", True)}, 10.0)
        assert state["latency_ms"] is None
        json.dumps(state, allow_nan=False)


def test_a_flood_of_idle_connections_costs_no_thread_each_and_the_page_comes_back():
    """400 idle TCP connections grew threads 22 -> 822 and, under `ulimit -n`, ended the page for good."""
    import threading

    from facegraph.plugins.preview.server import MAX_CONNECTIONS

    with Running(preview_spec("flood")) as run:
        port = run.preview.server.port
        before = threading.active_count()
        idle = [socket.create_connection(("127.0.0.1", port)) for _ in range(200)]
        try:
            wait_for(lambda: len(run.preview.server.server.handler_threads) >= MAX_CONNECTIONS - 1, "no handler ran")
            # each open connection is websockets' handler thread and its reader: two, for at most 32
            assert threading.active_count() - before <= 2 * MAX_CONNECTIONS + 2
        finally:
            for s in idle:
                s.close()
        wait_for(lambda: get(port)[0] == 200, "the page was not served again after the flood", timeout=30)


def test_running_out_of_descriptors_waits_instead_of_ending_the_server(monkeypatch):
    """accept() failing with EMFILE ended websockets' accept loop for the rest of the run."""
    import errno

    from facegraph.plugins.preview import server as server_module

    listener = server_module._listen("127.0.0.1", 0)
    calls = {"n": 0}
    real = socket.socket.accept

    def failing(self):
        calls["n"] += 1
        if calls["n"] <= 2:
            raise OSError(errno.EMFILE, "Too many open files")
        return real(self)

    monkeypatch.setattr(socket.socket, "accept", failing)
    client = socket.create_connection(listener.getsockname())
    try:
        connection, _ = listener.accept()
        connection.close()
    finally:
        client.close()
        listener.close()
    assert calls["n"] == 3


def test_hold_keeps_the_page_of_a_finished_graph_up_with_its_last_frame(tmp_path):
    import signal
    import time

    graph = tmp_path / "short.yaml"
    graph.write_text("version: 1\nmode: live\nnodes:\n"
                     "  - {id: src, type: source.sine, config: {names: [jawOpen], fps: 30, count: 5}}\n"
                     "  - {id: out, type: sink.null, inputs: {in: src.weights}}\n")
    proc = start_facegraph("preview", graph, "--hold", stdout=None)
    try:
        port = read_port(proc, "the page stays up")   # 5 frames take 0.2 s: the graph ends first
        time.sleep(0.3)
        assert proc.poll() is None and get(port)[0] == 200           # served after the graph's end
        with connect(f"ws://127.0.0.1:{port}/ws", origin=f"http://127.0.0.1:{port}", open_timeout=10) as ws:
            state = messages_until(ws, "state")                     # a tab opened now sees the last frame
            assert state["names"] == ["jawOpen"] and state["seq"] == 4
        proc.send_signal(signal.SIGINT)
        assert proc.wait(timeout=20) == 0                           # Ctrl-C ended the hold, not the run
    finally:
        if proc.poll() is None:
            proc.kill()


def test_arkit_named_weights_without_a_rig_show_the_arkit_sample_rig(caplog):
    caplog.set_level("INFO", logger="facegraph")
    spec = load_spec(REPO / "graphs/webcam_vmc.yaml")   # MediaPipe's 52 renamed to ARKit: no rig of its own
    node = insert_preview(spec, build_graph(spec), PreviewOptions())
    assert node.config["rig"].endswith("graphs/rigs/facs50/arkit52.yaml")
    assert "ARKit sample rig" in caplog.text and "--rig" in caplog.text
    build_graph(spec)
    chosen = load_spec(REPO / "graphs/webcam_vmc.yaml")
    node = insert_preview(chosen, build_graph(chosen), PreviewOptions(rig=str(REPO / "graphs/rigs/ict52/rig.yaml")))
    assert node.config["rig"].endswith("ict52/rig.yaml")   # --rig wins
