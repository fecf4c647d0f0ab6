"""Training a mapper on a user-supplied stage 1 (regressor.deep3d / regressor.tddfa).

The ONNX files are small stand-ins with the real models' signatures and RANDOM weights:
these tests check that the trainer runs the nodes' own preprocessing and slices, and that
the mapper it writes is accepted by mapper.mlp wired after the same node (and refused after
another) — not the accuracy of any model.
"""

from __future__ import annotations

import numpy as np
import onnxruntime as ort
import pytest

from facegraph.engine import build_graph
from facegraph.engine.errors import FacegraphError, GraphError
from facegraph.plugins.face import regressor_deep3d as deep3d, regressor_tddfa as tddfa
from facegraph.plugins.mappers.mapper_files import load_onnx_mapper
from facegraph.plugins.rigs.render import Renderer
from facegraph.plugins.training.stage1 import Stage1, resolve
from tests.support import FACS50
from tests.support.face import model_ready, stand_in


@pytest.fixture(scope="module", autouse=True)
def model():
    return model_ready()


def test_deep3d_stage1_gives_the_expression_slice_of_the_node(tmp_path, rig):
    path = stand_in(tmp_path / "d.onnx", 224, 257, seed=3)
    info = resolve("deep3d", model=path)
    assert info.coefficient_set == deep3d.SET_NAME and info.names == deep3d.NAMES
    stage1 = Stage1(info)
    frame = Renderer.for_rig(rig, 256).render(np.zeros(len(rig.names), np.float32))
    got = stage1.from_image(frame)
    assert got.shape == (64,)
    # the same frame through the graph node: identical coefficients
    h, w = frame.shape[:2]
    points = stage1.tracker.process(frame)[0].landmarks * np.array([w, h, w], np.float32)
    net = ort.InferenceSession(path, providers=["CPUExecutionProvider"])
    expected = net.run(None, {"x": deep3d.align(frame, points)})[0].reshape(-1)[80:144]
    np.testing.assert_allclose(got, expected, rtol=1e-5, atol=1e-6)


def test_tddfa_stage1_denormalises_like_the_node(tmp_path, rig):
    path = stand_in(tmp_path / "t.onnx", 120, 62, weight=np.zeros((3, 62), np.float32), bias=np.linspace(-1, 1, 62))
    stats = tmp_path / "ms.npz"
    np.savez(stats, mean=np.full(62, 0.5), std=np.full(62, 2.0))
    stage1 = Stage1(resolve("tddfa", model=path, mean_std=str(stats)))
    frame = Renderer.for_rig(rig, 256).render(np.zeros(len(rig.names), np.float32))
    np.testing.assert_allclose(stage1.from_image(frame), (np.linspace(-1, 1, 62) * 2.0 + 0.5)[52:62], rtol=1e-5)
    assert stage1.from_image(np.full((256, 256, 3), 128, np.uint8)) is None  # no face


def test_train_on_deep3d_writes_a_mapper_only_deep3d_can_feed(tmp_path, cli):
    path = stand_in(tmp_path / "d.onnx", 224, 257, seed=4)
    out = tmp_path / "m.onnx"
    code, _, err = cli("rig", "train", FACS50, "--regressor", "deep3d", "--regressor-model", path,
                       "--samples", "40", "--workers", "1", "--epochs", "5", "--size", "192", "--out", out, "--quiet")
    assert code == 0, err
    mapper = load_onnx_mapper(str(out))
    assert mapper.regressor == deep3d.SET_NAME and tuple(mapper.input_names) == deep3d.NAMES
    nodes = lambda regressor: {"version": 1, "nodes": [  # noqa: E731
        {"id": "src", "type": "source.image", "config": {"path": "graphs/media/astronaut.jpg"}},
        {"id": "mesh", "type": "landmarks.facemesh", "inputs": {"frame": "src.frame"}},
        regressor,
        {"id": "map", "type": "mapper.mlp", "config": {"model": str(out)}, "inputs": {"expression": "reg.expression"}},
        {"id": "out", "type": "sink.null", "inputs": {"in": "map.weights"}}]}
    build_graph(nodes({"id": "reg", "type": "regressor.deep3d", "config": {"model": path},
                       "inputs": {"frame": "src.frame", "landmarks": "mesh.landmarks"}}))
    with pytest.raises(GraphError, match="deep3d.exp64.*mediapipe.blendshapes52|mediapipe.blendshapes52.*deep3d.exp64"):
        build_graph(nodes({"id": "reg", "type": "regressor.blendshapes", "inputs": {"landmarks": "mesh.landmarks"}}))


@pytest.mark.parametrize("args, message", [
    (["--regressor", "deep3d"], "needs --regressor-model"),
    (["--regressor", "tddfa", "--regressor-model", "MODEL"], "needs --mean-std"),
    (["--regressor", "deep3d", "--regressor-model", "/no/such.onnx"], "no such file /no/such.onnx"),
    (["--regressor", "deep3d", "--regressor-model", "MODEL", "--renderer", "geometric"], "reads pixels"),
])
def test_user_regressor_mistakes_are_one_line(tmp_path, cli, args, message):
    path = stand_in(tmp_path / "d.onnx", 224, 257)
    args = [path if a == "MODEL" else a for a in args]
    code, _, err = cli("rig", "train", FACS50, *args, "--samples", "5", "--out", tmp_path / "m.onnx", "--quiet")
    assert code == 1 and message in err and "Traceback" not in err
    assert len(err.strip().splitlines()) == 1


def test_a_model_of_the_wrong_shape_is_refused_before_rendering(tmp_path):
    with pytest.raises(FacegraphError, match=r"--regressor deep3d: .*x.onnx: expected one input of shape \?x3x224x224"):
        resolve("deep3d", model=stand_in(tmp_path / "x.onnx", 120, 62))
    assert tddfa.SET_NAME == "tddfa.exp10"
