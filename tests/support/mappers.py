"""Small mapper files written by tests. The weights are random: these files test plumbing, not quality."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import onnx
from onnx import TensorProto, helper, numpy_helper

from facegraph.values.face import Expression, FaceExpression

REGRESSOR = "mediapipe.blendshapes52"
COEFFS = tuple(f"c{i}" for i in range(8))
RIG = ("jaw", "smile", "blink")


def random_mlp(path: Path, inputs=COEFFS, outputs=RIG, regressor=REGRESSOR, hidden: int = 16, seed: int = 0,
               clamp: bool = True, in_dim: int | None = None, metadata: dict | None = None) -> dict:
    """Write Gemm -> LeakyRelu -> Gemm [-> Clip] with random weights; returns the arrays for a reference."""
    rng = np.random.default_rng(seed)
    n_in = in_dim or len(inputs)
    w1, b1 = rng.normal(0, 0.5, (n_in, hidden)).astype(np.float32), rng.normal(0, 0.1, hidden).astype(np.float32)
    w2, b2 = rng.normal(0, 0.5, (hidden, len(outputs))).astype(np.float32), rng.normal(0.5, 0.1, len(outputs)).astype(np.float32)
    inits = [numpy_helper.from_array(a, n) for a, n in ((w1, "w1"), (b1, "b1"), (w2, "w2"), (b2, "b2"))]
    nodes = [helper.make_node("Gemm", ["x", "w1", "b1"], ["z"]), helper.make_node("LeakyRelu", ["z"], ["h"], alpha=0.01)]
    if clamp:
        inits += [numpy_helper.from_array(np.float32(0), "lo"), numpy_helper.from_array(np.float32(1), "hi")]
        nodes += [helper.make_node("Gemm", ["h", "w2", "b2"], ["r"]), helper.make_node("Clip", ["r", "lo", "hi"], ["y"])]
    else:
        nodes.append(helper.make_node("Gemm", ["h", "w2", "b2"], ["y"]))
    graph = helper.make_graph(nodes, "mapper", [helper.make_tensor_value_info("x", TensorProto.FLOAT, ["N", n_in])],
                              [helper.make_tensor_value_info("y", TensorProto.FLOAT, ["N", len(outputs)])], inits)
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 17)])
    model.ir_version = 8
    props = {"input_names": json.dumps(list(inputs)), "output_names": json.dumps(list(outputs)), "regressor": regressor}
    if metadata is not None:
        props = metadata
    helper.set_model_props(model, props)
    onnx.save(model, str(path))
    return {"w1": w1, "b1": b1, "w2": w2, "b2": b2, "clamp": clamp}


def reference(arrays: dict, x: np.ndarray) -> np.ndarray:
    z = x @ arrays["w1"] + arrays["b1"]
    y = np.where(z > 0, z, 0.01 * z) @ arrays["w2"] + arrays["b2"]
    return np.clip(y, 0, 1) if arrays["clamp"] else y


def expression(values, names=COEFFS, regressor=REGRESSOR, track_ids=(0,)) -> Expression:
    values = np.atleast_2d(np.asarray(values, np.float32))
    faces = tuple(FaceExpression(names, v, track_id=t) for v, t in zip(values, track_ids))
    return Expression(faces, regressor, (640, 480))


# the preset names as the VRM specifications spell them (typed here, not imported)
SPEC_VRM0 = ["Blink", "Blink_L", "Blink_R", "A", "I", "U", "E", "O", "Joy", "Angry", "Sorrow", "Fun"]


def mapper_graph(type_name: str, config: dict, node_id: str = "rig"):
    """An Expression source -> `type_name` (id `node_id`, `config`), built: a mapper's config and file mistakes
    are checked as a graph's (GraphError)."""
    from facegraph.engine import build_graph
    from facegraph.engine.testing import TESTING_TYPES, source

    return build_graph({"version": 1, "nodes": [
        source("src", [], "Expression"),
        {"id": node_id, "type": type_name, "inputs": {"expression": "src.out"}, "config": config}]},
        extra_types=TESTING_TYPES)
