"""mapper.rename (names + gains) and mapper.linear (matrix + bias from a file, clamped)."""

import json

import numpy as np
import pytest

from facegraph.engine.errors import GraphError
from facegraph.engine.testing import run_node
from facegraph.plugins.mappers.linear import LinearMapper
from facegraph.plugins.mappers.rename import RenameMapper
from tests.support.mappers import COEFFS, expression, mapper_graph


def test_rename_maps_names_with_gains_and_clamps():
    x = np.array([0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.9], np.float32)
    config = {"map": {"c7": {"to": "JawOpen", "gain": 1.5}, "c0": "EyeBlink_L", "c3": {"gain": 0.5}}}
    out = run_node(RenameMapper, config, [expression(x), expression(np.zeros((0, 8)))], input_type="Expression").values
    assert out[0].names == ("JawOpen", "EyeBlink_L", "c3")
    np.testing.assert_allclose(out[0].values, [1.0, 0.1, 0.2])       # 0.9 * 1.5 clamped to 1
    assert out[1].face is False and out[1].names == out[0].names


def test_rename_face_largest_uses_meta_scale():
    from facegraph.values.face import Expression, FaceExpression

    small = FaceExpression(COEFFS, np.zeros(8), track_id=1, meta={"scale": 0.5})
    big = FaceExpression(COEFFS, np.ones(8), track_id=2, meta={"scale": 2.0})
    out = run_node(RenameMapper, {"map": {"c0": "a"}}, [Expression((small, big), "x")], input_type="Expression").values
    assert out[0].values.tolist() == [1.0]


@pytest.mark.parametrize("config, message", [
    ({"map": {}}, "config 'map': expected at least one"),
    ({"map": {"c0": "a", "c1": "a"}}, "two coefficients map to 'a'"),
    ({"map": {"c0": {"to": "a", "gain": "x"}}}, "config 'map.c0.gain': expected a finite number"),
    ({"map": {"c0": {"too": "a"}}}, "config 'map.c0': expected a target name"),
    ({"map": {"c0": "a"}, "face": "biggest"}, "config 'face': expected largest, left, right, first or a track id"),
    ({"preset": "arkitt"}, "config 'preset': unknown preset 'arkitt'; did you mean 'arkit'? (known: arkit)"),
    ({"preset": "arkit", "map": {"jawOpen": "mouthClose"}}, "two coefficients map to 'mouthClose'"),
])
def test_rename_config_mistakes(config, message):
    with pytest.raises(GraphError, match="node 'm'") as info:
        mapper_graph("mapper.rename", config, "m")
    assert message in str(info.value)


def test_arkit_preset_is_the_identity_of_the_51_arkit_names_and_map_overrides_it():
    from facegraph.values.arkit import NAMES

    arkit = NAMES[1:]                                      # MediaPipe's 52 minus _neutral
    assert len(arkit) == 51 and "tongueOut" not in arkit
    x = np.linspace(0.0, 1.0, 52, dtype=np.float32)
    scores = expression(x, names=NAMES)
    out = run_node(RenameMapper, {"preset": "arkit"}, [scores], input_type="Expression").values[0]
    assert out.names == arkit
    np.testing.assert_array_equal(out.values, x[1:])
    tuned = {"preset": "arkit", "map": {"mouthSmileLeft": {"gain": 0.5}, "jawOpen": "JawOpen"}}
    out = run_node(RenameMapper, tuned, [scores], input_type="Expression").values[0]
    assert len(out.names) == 51 and out.names[arkit.index("jawOpen")] == "JawOpen"
    smile = arkit.index("mouthSmileLeft")
    np.testing.assert_allclose(out.values[smile], 0.5 * x[1 + smile])


def _linear_file(tmp_path, **overrides):
    data = {"inputs": ["c0", "c1"], "outputs": ["a", "b", "c"], "matrix": [[1, 0], [0, 2], [1, -1]],
            "bias": [0, 0.1, 0.5], "regressor": "mediapipe.blendshapes52"}
    data.update(overrides)
    path = tmp_path / "lin.json"
    path.write_text(json.dumps(data))
    return path


def test_linear_matrix_bias_clamp_json_and_npz(tmp_path):
    path = _linear_file(tmp_path)
    e = expression(np.array([0.3, 0.4, 0, 0, 0, 0, 0, 0]))
    out = run_node(LinearMapper, {"path": str(path)}, [e], input_type="Expression").values[0]
    np.testing.assert_allclose(out.values, [0.3, 0.9, 0.4], atol=1e-6)
    raw = run_node(LinearMapper, {"path": str(path), "clamp": False},
                    [expression(np.array([2.0, 0, 0, 0, 0, 0, 0, 0]))], input_type="Expression").values[0]
    np.testing.assert_allclose(raw.values, [2.0, 0.1, 2.5], atol=1e-6)
    npz = tmp_path / "lin.npz"
    np.savez(npz, inputs=np.array(["c0", "c1"]), outputs=np.array(["a", "b", "c"]),
             matrix=np.array([[1, 0], [0, 2], [1, -1]], np.float32), bias=np.array([0, 0.1, 0.5], np.float32))
    out2 = run_node(LinearMapper, {"path": str(npz)}, [e], input_type="Expression").values[0]
    np.testing.assert_allclose(out2.values, out.values, atol=1e-6)


@pytest.mark.parametrize("overrides, message", [
    ({"matrix": [[1, 0], [0, 2]]}, r"'matrix' is \(2, 2\), expected \(3, 2\) \(outputs x inputs\)"),
    ({"bias": [0]}, r"'bias' has shape \(1,\), expected \(3,\)"),
    ({"outputs": "a"}, r"'outputs': expected a JSON list of names"),
])
def test_linear_file_mistakes_are_validation_errors(tmp_path, overrides, message):
    path = _linear_file(tmp_path, **overrides)
    with pytest.raises(GraphError, match=r"node 'm' \(mapper.linear\) config 'path': .*lin.json: " + message):
        mapper_graph("mapper.linear", {"path": str(path)}, "m")


def test_linear_with_a_regressor_refines_its_input_type(tmp_path):
    path = _linear_file(tmp_path, regressor="tddfa.bfm_expression10")
    types = LinearMapper.input_types(LinearMapper.config_schema.validate({"path": str(path)}))
    assert str(types["expression"]) == "Expression[tddfa.bfm_expression10]"


@pytest.mark.parametrize("node_type, config", [("mapper.rename", {"map": {"c0": "a"}}), ("mapper.linear", None)])
def test_nan_or_missing_coefficients_are_counted_errors(tmp_path, node_type, config):
    config = config or {"path": str(_linear_file(tmp_path))}
    nan = expression(np.full(8, np.nan))
    missing = expression(np.zeros(2), names=("x", "y"))
    good = expression(np.full(8, 0.2))
    run = run_node(node_type, config, [nan, missing, good], input_type="Expression")
    assert run.exit_code == 0 and run.stats.to_dict()["nodes"]["node"]["errors"] == 2
    assert len(run.values) == 1   # only the good frame came out
