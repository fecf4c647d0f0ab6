"""A live mapper graph whose control port was fed hostile files still stops cleanly on Ctrl-C (exit 130).

The first red-team pass saw such a graph abort (rc -6) after a Loop model had been loaded over the
port; control flow is refused at load now. This runs the real `facegraph run` in a subprocess.
"""

from __future__ import annotations

import signal
import socket
import time
from pathlib import Path

import numpy as np
from onnx import TensorProto, helper, numpy_helper
from pythonosc.osc_message import OscMessage
from pythonosc.osc_message_builder import OscMessageBuilder

from tests.support import free_port, start_facegraph
from tests.support.mappers import random_mlp


def loop_model(path: Path) -> None:
    """A model with a Loop of 10^12 iterations (what hung the control thread before)."""
    body = helper.make_graph([helper.make_node("Identity", ["c"], ["c_out"])], "body",
                             [helper.make_tensor_value_info("i", TensorProto.INT64, []),
                              helper.make_tensor_value_info("c", TensorProto.BOOL, [])],
                             [helper.make_tensor_value_info("c_out", TensorProto.BOOL, [])])
    inits = [numpy_helper.from_array(np.array(10 ** 12, np.int64), "trips"), numpy_helper.from_array(np.array(True), "go")]
    graph = helper.make_graph([helper.make_node("Loop", ["trips", "go"], [], body=body),
                               helper.make_node("Identity", ["x"], ["y"])], "m",
                              [helper.make_tensor_value_info("x", TensorProto.FLOAT, ["N", 2])],
                              [helper.make_tensor_value_info("y", TensorProto.FLOAT, ["N", 2])], inits)
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 17)])
    model.ir_version = 8
    helper.set_model_props(model, {"input_names": '["a", "b"]', "output_names": '["p", "q"]', "regressor": "test.set"})
    path.write_bytes(model.SerializeToString())


def ask(port: int, path: str) -> OscMessage | None:
    builder = OscMessageBuilder("/facegraph/mapper/rig/load")
    builder.add_arg(path)
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.settimeout(2)
        s.sendto(builder.build().dgram, ("127.0.0.1", port))
        try:
            return OscMessage(s.recvfrom(65536)[0])
        except TimeoutError:
            return None


def test_ctrl_c_after_hostile_loads_exits_130_without_a_traceback(tmp_path):
    random_mlp(tmp_path / "a.onnx", seed=1)
    loop_model(tmp_path / "loop.onnx")
    (tmp_path / "junk.onnx").write_bytes(b"\x08" * 4096)
    control = free_port()
    graph = tmp_path / "g.yaml"
    graph.write_text(f"""version: 1
mode: live
nodes:
  - {{id: rx, type: source.zmq, config: {{endpoint: "tcp://127.0.0.1:{free_port(socket.SOCK_STREAM)}", bind: true, type: Expression}}}}
  - {{id: rig, type: mapper.mlp, inputs: {{expression: rx.out}}, config: {{model: {tmp_path / 'a.onnx'}, control_port: {control}}}}}
  - {{id: out, type: sink.null, inputs: {{in: rig.weights}}}}
""")
    proc = start_facegraph("run", graph)
    try:
        replies, deadline = [], time.monotonic() + 30
        while not replies and time.monotonic() < deadline:   # the port answers once the graph runs
            reply = ask(control, str(tmp_path / "loop.onnx"))
            replies += [reply] if reply is not None else []
        for path in (tmp_path / "junk.onnx", Path("/etc/passwd"), tmp_path / "loop.onnx", tmp_path / "a.onnx"):
            replies.append(ask(control, str(path)))
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=20)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert [r.address.rsplit("/", 1)[1] for r in replies] == ["error"] * 4 + ["loaded"]
    assert "control flow" in replies[0].params[0]
    assert proc.returncode == 130, err
    assert "Traceback" not in err
