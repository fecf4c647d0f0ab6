"""Write a trained mapper (blendshape solve and/or MLP) as an ONNX file carrying the metadata mapper.mlp checks."""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
import onnx
from onnx import TensorProto, helper, numpy_helper

from facegraph.plugins.training.blend_solve import BlendSolve
from facegraph.plugins.training.mlp_fit import LEAKY_SLOPE, MLP

OPSET = 17


def _mlp_nodes(model: MLP, source: str, target: str) -> tuple[list, list]:
    """Gemm -> (Leaky)Relu -> Gemm [-> Clip(0, 1)] from `source` to `target`."""
    inits = [numpy_helper.from_array(np.asarray(a, np.float32), name) for a, name in
             ((model.w1, "w1"), (model.b1, "b1"), (model.w2, "w2"), (model.b2, "b2"))]
    act = (helper.make_node("Relu", ["z1"], ["h"]) if model.activation == "relu"
           else helper.make_node("LeakyRelu", ["z1"], ["h"], alpha=LEAKY_SLOPE))
    nodes = [helper.make_node("Gemm", [source, "w1", "b1"], ["z1"]), act]
    if model.clamp:
        inits += [numpy_helper.from_array(np.float32(0.0), "lo"), numpy_helper.from_array(np.float32(1.0), "hi")]
        nodes += [helper.make_node("Gemm", ["h", "w2", "b2"], ["raw"]),
                  helper.make_node("Clip", ["raw", "lo", "hi"], [target])]
    else:
        nodes.append(helper.make_node("Gemm", ["h", "w2", "b2"], [target]))
    return nodes, inits


def mapper_to_onnx(model: MLP | None, input_names: Sequence[str], output_names: Sequence[str],
                   metadata: Mapping[str, str], solve: BlendSolve | None = None,
                   graph_name: str = "facegraph_rig_mapper") -> onnx.ModelProto:
    """Input 'coefficients' [N, in] -> [blendshape solve ->] [MLP ->] 'weights' [N, out]."""
    if model is None and solve is None:
        raise ValueError("a mapper needs a solve, an MLP or both")
    n_in, n_out = len(input_names), len(output_names)
    first_in = solve.to_rhs.shape[0] if solve is not None else model.w1.shape[0]
    last_out = model.w2.shape[1] if model is not None else solve.step.shape[0]
    if first_in != n_in or last_out != n_out:
        raise ValueError(f"model is {first_in} -> {last_out}, names are {n_in} -> {n_out}")
    nodes, inits = [], []
    source = "coefficients"
    if solve is not None:
        target = "solved" if model is not None else "weights"
        nodes, inits = solve.onnx_nodes(source, target)
        source = target
    if model is not None:
        more_nodes, more_inits = _mlp_nodes(model, source, "weights")
        nodes, inits = nodes + more_nodes, inits + more_inits
    graph = helper.make_graph(
        nodes, graph_name,
        [helper.make_tensor_value_info("coefficients", TensorProto.FLOAT, ["N", n_in])],
        [helper.make_tensor_value_info("weights", TensorProto.FLOAT, ["N", n_out])], initializer=inits)
    proto = helper.make_model(graph, opset_imports=[helper.make_opsetid("", OPSET)], producer_name="facegraph")
    proto.ir_version = 8  # readable by every onnxruntime of the last few years
    props = {"input_names": json.dumps(list(input_names)), "output_names": json.dumps(list(output_names)),
             **metadata}
    helper.set_model_props(proto, {k: str(v) for k, v in props.items()})
    onnx.checker.check_model(proto)
    return proto


def mlp_to_onnx(model: MLP, input_names: Sequence[str], output_names: Sequence[str], metadata: Mapping[str, str],
                graph_name: str = "facegraph_rig_mapper") -> onnx.ModelProto:
    """The paper's mapper alone: Gemm -> (Leaky)Relu -> Gemm [-> Clip(0, 1)]."""
    return mapper_to_onnx(model, input_names, output_names, metadata, graph_name=graph_name)


def save_mapper(model: MLP | None, path: str | Path, input_names: Sequence[str], output_names: Sequence[str],
                metadata: Mapping[str, str], solve: BlendSolve | None = None) -> Path:
    """Export and write; returns the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    onnx.save(mapper_to_onnx(model, input_names, output_names, metadata, solve), str(path))
    return path


def save_mlp(model: MLP, path: str | Path, input_names: Sequence[str], output_names: Sequence[str],
             metadata: Mapping[str, str]) -> Path:
    """An MLP-only mapper file (as `rig train --model mlp` writes)."""
    return save_mapper(model, path, input_names, output_names, metadata)
