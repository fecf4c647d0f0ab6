"""Live mapper swap over the local OSC control port: a good file takes over, a bad one leaves the old running.

The models have random weights: this tests plumbing (which mapping produced each frame).
"""

import socket
import time

import numpy as np
import pytest
from pythonosc.osc_message import OscMessage
from pythonosc.osc_message_builder import OscMessageBuilder

from facegraph.engine import build_graph
from facegraph.engine.errors import FacegraphError
from facegraph.engine.testing import TESTING_TYPES, Running, source
from facegraph.plugins.mappers.mapper_files import load_onnx_mapper
from tests.support import finished, free_port
from tests.support.mappers import COEFFS, expression, random_mlp


def send(port: int, address: str, *args, timeout: float = 5.0) -> OscMessage:
    """Send one OSC message from a fresh socket and return the reply the server sends back to it."""
    builder = OscMessageBuilder(address)
    for a in args:
        builder.add_arg(a)
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.settimeout(timeout)
        s.sendto(builder.build().dgram, ("127.0.0.1", port))
        data, _ = s.recvfrom(65536)
    return OscMessage(data)


@pytest.fixture
def models(tmp_path):
    paths = {name: tmp_path / f"{name}.onnx" for name in ("a", "b", "other")}
    random_mlp(paths["a"], seed=1)
    random_mlp(paths["b"], seed=2)
    random_mlp(paths["other"], seed=3, regressor="deep3d.bfm09_expression64")
    (tmp_path / "broken.onnx").write_bytes(b"not onnx")
    paths["broken"] = tmp_path / "broken.onnx"
    return paths


def test_swap_good_file_then_refuse_bad_ones(models):
    port = free_port()
    x = np.linspace(-1, 1, len(COEFFS)).astype(np.float32)
    with Running([
        source("src", [expression(x)] * 300, "Expression", 100),
        {"id": "rig", "type": "mapper.mlp", "inputs": {"expression": "src.out"},
         "config": {"model": str(models["a"]), "control_port": port}},
    ], "rig.weights", mode="live") as run:
        got = run.packets
        run.wait_for(lambda: len(got) >= 5, timeout=10)

        before = len(got)
        reply = send(port, "/facegraph/mapper/rig/load", str(models["b"]))
        after = len(got)
        assert reply.address == "/facegraph/mapper/rig/loaded" and reply.params == [str(models["b"])]
        run.wait_for(lambda: len(got) >= after + 5, timeout=10)

        bad = send(port, "/facegraph/mapper/rig/load", str(models["broken"]))
        assert bad.address == "/facegraph/mapper/rig/error" and "not a readable ONNX model" in bad.params[0]
        wrong = send(port, "/facegraph/mapper/rig/load", str(models["other"]))
        assert ("type mismatch: expected Expression[deep3d.bfm09_expression64], found "
                "Expression[mediapipe.blendshapes52]") in wrong.params[0]
        unknown = send(port, "/facegraph/mapper/nobody/load", "x")
        assert unknown.address == "/facegraph/mapper/rig/error" and "unknown address" in unknown.params[0]
        settled = len(got)
        run.wait_for(lambda: len(got) >= settled + 5, timeout=10)
        result = finished(run, 20)

    a = load_onnx_mapper(models["a"], "numpy").run(x)
    b = load_onnx_mapper(models["b"], "numpy").run(x)
    assert not np.allclose(a, b)
    values = [p.value.values for p in got]
    assert all(np.allclose(v, a, atol=1e-6) for v in values[:before])
    assert all(np.allclose(v, b, atol=1e-6) for v in values[after + 1:])   # the bad files changed nothing
    assert sum(not (np.allclose(v, a, atol=1e-6) or np.allclose(v, b, atol=1e-6)) for v in values) == 0
    assert result.exit_code == 0
    assert result.stats.to_dict()["nodes"]["rig"]["errors"] == 2   # the two refused files are counted


def test_control_port_in_use_is_a_start_error(models):
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as busy:
        busy.bind(("127.0.0.1", 0))
        port = busy.getsockname()[1]
        graph = build_graph({"version": 1, "nodes": [
            source("src", [], "Expression"),
            {"id": "rig", "type": "mapper.mlp", "inputs": {"expression": "src.out"},
             "config": {"model": str(models["a"]), "control_port": port}},
        ]}, extra_types=TESTING_TYPES)
        with pytest.raises(FacegraphError, match=f"node 'rig' .*cannot listen on 127.0.0.1:{port}"):
            graph.run()


def test_the_control_port_loads_only_from_the_mappers_folder_and_the_allowed_ones(models, tmp_path, caplog):
    """Whoever reaches the port picks the path: a file elsewhere is refused, however well it would fit."""
    elsewhere = tmp_path.parent / f"{tmp_path.name}-elsewhere"   # beside the mappers' folder, not in it
    elsewhere.mkdir()
    random_mlp(elsewhere / "c.onnx", seed=4)
    (models["a"].parent / "up").symlink_to(elsewhere, target_is_directory=True)
    port = free_port()
    x = np.zeros(len(COEFFS), np.float32)
    with Running([
        source("src", [expression(x)] * 200, "Expression", 100),
        {"id": "rig", "type": "mapper.mlp", "inputs": {"expression": "src.out"},
         "config": {"model": str(models["a"]), "control_port": port, "control_host": "0.0.0.0"}},
    ], "rig.weights", mode="live") as run:
        run.wait_for(lambda: len(run.packets) >= 2, timeout=10)
        for path in (elsewhere / "c.onnx", models["a"].parent / "up" / "c.onnx", "/etc/hostname"):
            reply = send(port, "/facegraph/mapper/rig/load", str(path))
            assert reply.address == "/facegraph/mapper/rig/error"
            assert "outside the folders this mapper may load from" in reply.params[0], reply.params
        assert send(port, "/facegraph/mapper/rig/load", str(models["b"])).address == "/facegraph/mapper/rig/loaded"
        finished(run, 20)
    assert any("listens beyond this machine" in r.getMessage() for r in caplog.records)

    with Running([
        source("src", [expression(x)] * 200, "Expression", 100),
        {"id": "rig", "type": "mapper.mlp", "inputs": {"expression": "src.out"},
         "config": {"model": str(models["a"]), "control_port": port, "control_allow": [str(elsewhere)]}},
    ], mode="live") as run:
        time.sleep(0.2)
        reply = send(port, "/facegraph/mapper/rig/load", str(elsewhere / "c.onnx"))
        assert reply.address == "/facegraph/mapper/rig/loaded"
        finished(run, 20)
