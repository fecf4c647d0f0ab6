"""mapper.mlp: ONNX metadata contract, refined input type, numpy and onnxruntime backends, face choice.

Every model here has random weights: the tests check plumbing, not mapping quality.
"""

import numpy as np
import pytest

from facegraph.engine import build_graph
from facegraph.engine.errors import GraphError, GraphErrors
from facegraph.engine.testing import TESTING_TYPES, run_node, source
from facegraph.plugins.mappers.mapper_files import load_onnx_mapper
from facegraph.plugins.mappers.mlp import MlpMapper
from tests.support.mappers import COEFFS, RIG, expression, mapper_graph, random_mlp, reference


@pytest.fixture
def model(tmp_path):
    path = tmp_path / "m.onnx"
    return path, random_mlp(path)


@pytest.mark.parametrize("backend", ["numpy", "onnxruntime", "auto"])
def test_backends_compute_the_mlp(model, backend):
    path, arrays = model
    mapper = load_onnx_mapper(path, backend)
    assert mapper.backend == ("numpy" if backend == "auto" else backend)
    assert mapper.input_names == COEFFS and mapper.output_names == RIG and mapper.regressor == "mediapipe.blendshapes52"
    x = np.random.default_rng(3).normal(0, 1, len(COEFFS)).astype(np.float32)
    np.testing.assert_allclose(mapper.run(x), reference(arrays, x[None])[0], atol=1e-5)


def test_numpy_and_onnxruntime_agree_without_clamp(tmp_path):
    path = tmp_path / "m.onnx"
    random_mlp(path, clamp=False, seed=5)
    x = np.random.default_rng(4).normal(0, 2, len(COEFFS)).astype(np.float32)
    np.testing.assert_allclose(load_onnx_mapper(path, "numpy").run(x), load_onnx_mapper(path, "onnxruntime").run(x),
                               atol=1e-5)


def test_node_maps_faces_by_name_and_marks_frames_without_a_face(model):
    path, arrays = model
    x = np.linspace(-1, 1, len(COEFFS)).astype(np.float32)
    reordered = expression(x[::-1], names=COEFFS[::-1])       # same coefficients, another order
    empty = expression(np.zeros((0, len(COEFFS))))
    out = run_node(MlpMapper, {"model": str(path)}, [expression(x), reordered, empty], input_type="Expression").values
    assert [w.face for w in out] == [True, True, False]
    assert out[0].names == RIG
    np.testing.assert_allclose(out[0].values, reference(arrays, x[None])[0], atol=1e-5)
    np.testing.assert_allclose(out[1].values, out[0].values, atol=1e-6)
    np.testing.assert_array_equal(out[2].values, np.zeros(3))


def test_face_choice_by_track_id(model):
    path, arrays = model
    two = expression(np.stack([np.zeros(8), np.ones(8)]), track_ids=(4, 9))
    first, by_id, missing = (run_node(MlpMapper, {"model": str(path), "face": f}, [two], input_type="Expression").values[0]
                             for f in ("first", 9, 5))
    np.testing.assert_allclose(first.values, reference(arrays, np.zeros((1, 8)))[0], atol=1e-5)
    np.testing.assert_allclose(by_id.values, reference(arrays, np.ones((1, 8)))[0], atol=1e-5)
    assert missing.face is False


def test_missing_coefficient_is_a_counted_error_not_a_crash(model):
    path, _ = model
    short = expression(np.zeros(7), names=COEFFS[:7])
    graph = build_graph({"version": 1, "nodes": [
        source("src", [short], "Expression"),
        {"id": "map", "type": "mapper.mlp", "config": {"model": str(path)}, "inputs": {"expression": "src.out"}},
        {"id": "out", "type": "testing.collect", "inputs": {"in": "map.weights"}},
    ]}, extra_types=TESTING_TYPES)
    result = graph.run()
    assert result.exit_code == 0
    assert result.stats.to_dict()["nodes"]["map"]["errors"] == 1


def test_wiring_to_another_regressor_fails_validation_naming_both(tmp_path):
    path = tmp_path / "m.onnx"
    random_mlp(path, regressor="deep3d.bfm09_expression64")
    spec = {"version": 1, "nodes": [
        source("src", [], "Expression"),
        {"id": "bs", "type": "fake.blendshapes", "inputs": {"in": "src.out"}},
        {"id": "rig", "type": "mapper.mlp", "inputs": {"expression": "bs.expression"}, "config": {"model": str(path)}},
        {"id": "out", "type": "sink.null", "inputs": {"in": "rig.weights"}}]}
    with pytest.raises((GraphError, GraphErrors)) as info:
        build_graph(spec, extra_types=[*TESTING_TYPES, _fake_regressor("mediapipe.blendshapes52")])
    text = str(info.value)
    assert "node 'rig' input 'expression': type mismatch" in text
    assert "Expression[deep3d.bfm09_expression64]" in text and "Expression[mediapipe.blendshapes52]" in text
    # the same model wired to its own regressor validates
    build_graph(spec, extra_types=[*TESTING_TYPES, _fake_regressor("deep3d.bfm09_expression64")])


def _fake_regressor(coefficient_set):
    from facegraph.engine import Input, Node, Output
    from facegraph.values.ports import EXPRESSION

    class FakeRegressor(Node):
        """Stands in for a stage-1 regressor producing one coefficient set."""

        type_name = "fake.blendshapes"
        inputs = {"in": Input()}
        outputs = {"expression": Output(EXPRESSION.of(coefficient_set))}

    return FakeRegressor


@pytest.mark.parametrize("kwargs, message", [
    ({"in_dim": 9}, r"input shape \['N', 9\] does not match 8 input_names"),
    ({"outputs": ("a", "b")}, None),
    ({"metadata": {"input_names": '["c0"]'}}, r"metadata has no 'output_names'"),
    ({"metadata": {"input_names": "c0,c1", "output_names": "[]", "regressor": "x"}}, r"metadata 'input_names': expected a JSON list"),
])
def test_bad_model_files_are_validation_errors(tmp_path, kwargs, message):
    path = tmp_path / "m.onnx"
    random_mlp(path, **kwargs)
    if message is None:  # a consistent 8 -> 2 model is fine
        assert load_onnx_mapper(path).output_names == ("a", "b")
        return
    with pytest.raises(GraphError, match=r"node 'rig' \(mapper.mlp\) config 'model': .*m.onnx: " + message):
        mapper_graph("mapper.mlp", {"model": str(path)})


def test_output_shape_mismatch_with_output_names(tmp_path):
    path = tmp_path / "m.onnx"
    arrays = random_mlp(path)
    import onnx

    model = onnx.load(str(path))
    model.metadata_props[1].value = '["jaw", "smile"]'
    onnx.save(model, str(path))
    with pytest.raises(Exception, match=r"output shape \['N', 3\] does not match 2 output_names"):
        load_onnx_mapper(path)
    assert arrays


def test_corrupt_or_missing_file(tmp_path):
    (tmp_path / "bad.onnx").write_bytes(b"\x00garbage")
    with pytest.raises(Exception, match="bad.onnx: not a readable ONNX model"):
        load_onnx_mapper(tmp_path / "bad.onnx")
    with pytest.raises(Exception, match="nope.onnx: no such file"):
        load_onnx_mapper(tmp_path / "nope.onnx")


def test_trainer_export_satisfies_the_mapper_contract(tmp_path):
    export = pytest.importorskip("facegraph.plugins.training.export")
    from facegraph.plugins.training.mlp_fit import MLP

    rng = np.random.default_rng(0)
    mlp = MLP(rng.normal(0, 0.3, (8, 16)).astype(np.float32), np.zeros(16, np.float32),
              rng.normal(0, 0.3, (16, 3)).astype(np.float32), np.full(3, 0.5, np.float32))
    path = export.save_mlp(mlp, tmp_path / "t.onnx", COEFFS, RIG, {"regressor": "mediapipe.blendshapes52"})
    numpy_run, ort_run = load_onnx_mapper(path, "numpy"), load_onnx_mapper(path, "onnxruntime")
    x = rng.normal(0, 1, 8).astype(np.float32)
    np.testing.assert_allclose(numpy_run.run(x), ort_run.run(x), atol=1e-5)
    np.testing.assert_allclose(numpy_run.run(x), mlp.predict(x[None])[0], atol=1e-5)
