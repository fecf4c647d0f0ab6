"""Mapper files made to hang, explode or crash the loader: each is one line, within the limits."""

from __future__ import annotations

import io
import zipfile

import numpy as np
import pytest
from onnx import TensorProto, helper, numpy_helper

from facegraph.plugins.mappers.mapper_files import MAX_MAPPER_BYTES, MapperFileError, load_linear, load_onnx_mapper


def _save(path, nodes, inits, n_in=2, n_out=2, metadata=None):
    graph = helper.make_graph(nodes, "m", [helper.make_tensor_value_info("x", TensorProto.FLOAT, ["N", n_in])],
                              [helper.make_tensor_value_info("y", TensorProto.FLOAT, ["N", n_out])], inits)
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 17)])
    model.ir_version = 8
    helper.set_model_props(model, metadata or {"input_names": '["a", "b"]', "output_names": '["p", "q"]',
                                               "regressor": "test.set"})
    path.write_bytes(model.SerializeToString())
    return str(path)


def test_a_loop_of_a_trillion_iterations_is_refused_before_it_runs(tmp_path):
    body = helper.make_graph([helper.make_node("Identity", ["c"], ["c_out"])], "body",
                             [helper.make_tensor_value_info("i", TensorProto.INT64, []),
                              helper.make_tensor_value_info("c", TensorProto.BOOL, [])],
                             [helper.make_tensor_value_info("c_out", TensorProto.BOOL, [])])
    inits = [numpy_helper.from_array(np.array(10 ** 12, np.int64), "trips"), numpy_helper.from_array(np.array(True), "go")]
    nodes = [helper.make_node("Loop", ["trips", "go"], [], body=body), helper.make_node("Identity", ["x"], ["y"])]
    path = _save(tmp_path / "loop.onnx", nodes, inits)
    with pytest.raises(MapperFileError, match="op Loop: a mapper may not hold control flow"):
        load_onnx_mapper(path, "onnxruntime")


def test_a_model_that_fails_when_run_is_one_line(tmp_path):
    inits = [numpy_helper.from_array(np.array([3, 5], np.int64), "shape")]
    path = _save(tmp_path / "reshape.onnx", [helper.make_node("Reshape", ["x", "shape"], ["y"])], inits)
    with pytest.raises(MapperFileError, match="the model fails on a zero input") as info:
        load_onnx_mapper(path, "onnxruntime")
    assert "\n" not in str(info.value)


def test_names_nested_a_hundred_thousand_deep_are_one_line(tmp_path):
    deep = "[" * 100_000 + "]" * 100_000
    path = _save(tmp_path / "deep.onnx", [helper.make_node("Identity", ["x"], ["y"])], [],
                 metadata={"input_names": deep, "output_names": '["p", "q"]', "regressor": "test.set"})
    with pytest.raises(MapperFileError, match="nested too deep"):
        load_onnx_mapper(path)
    linear = tmp_path / "deep.json"
    linear.write_text('{"inputs": ' + deep + "}")
    with pytest.raises(MapperFileError, match="nested too deep"):
        load_linear(str(linear))


def test_an_npz_that_inflates_past_the_limit_is_refused_unread(tmp_path):
    """A few MB on disk that would inflate past the mapper limit (declared in the zip's own header)."""
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w", zipfile.ZIP_DEFLATED) as archive:
        archive.writestr("inputs.npy", b"\0" * (MAX_MAPPER_BYTES // 2 + 1))
        archive.writestr("matrix.npy", b"\0" * (MAX_MAPPER_BYTES // 2 + 1))
    path = tmp_path / "bomb.npz"
    path.write_bytes(buffer.getvalue())
    assert path.stat().st_size < 2 * 1024 * 1024
    with pytest.raises(MapperFileError, match="inflates to .* over the .*-byte limit"):
        load_linear(str(path))


def test_a_sound_npz_still_loads(tmp_path):
    path = tmp_path / "ok.npz"
    np.savez(path, inputs=np.array(["a", "b"]), outputs=np.array(["p"]), matrix=np.ones((1, 2)), bias=np.zeros(1))
    assert load_linear(str(path)).run(np.array([0.25, 0.25], np.float32)).tolist() == [0.5]
