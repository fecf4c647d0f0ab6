"""The inference layer: one interface over onnxruntime and LiteRT."""

from __future__ import annotations

import numpy as np
import onnx
import pytest
from onnx import TensorProto, helper

from facegraph.engine.inference import ModelLoadError, load_model, openvino_available, shape_matches

# openvino is an optional extra (facegraph[openvino]; `make test` installs it through the test extra)
needs_openvino = pytest.mark.skipif(not openvino_available(), reason="openvino not installed: pip install facegraph[openvino]")


def tiny_onnx(path, scale=2.0):
    """y = x * scale + 1 on a 1x3 float input."""
    graph = helper.make_graph(
        [helper.make_node("Mul", ["x", "s"], ["m"]), helper.make_node("Add", ["m", "one"], ["y"])],
        "tiny", [helper.make_tensor_value_info("x", TensorProto.FLOAT, [1, 3])],
        [helper.make_tensor_value_info("y", TensorProto.FLOAT, [1, 3])],
        [helper.make_tensor("s", TensorProto.FLOAT, [1], [scale]), helper.make_tensor("one", TensorProto.FLOAT, [1], [1.0])])
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 17)])
    model.ir_version = 8
    onnx.save(model, str(path))
    return path


def test_onnx_model_runs_and_reports_shapes(tmp_path):
    model = load_model(tiny_onnx(tmp_path / "t.onnx"), threads=1)
    assert model.inputs[0].shape == (1, 3) and model.outputs[0].name == "y"
    out = model.run(np.array([[1, 2, 3]], np.float64))  # dtype converted to the model's
    np.testing.assert_allclose(out[0], [[3, 5, 7]])


def test_onnx_from_bytes_and_threads_zero(tmp_path):
    data = tiny_onnx(tmp_path / "t.onnx", 3.0).read_bytes()
    model = load_model(data, threads=0)
    np.testing.assert_allclose(model.run(np.ones((1, 3), np.float32))[0], [[4, 4, 4]])


@pytest.mark.requires_model
def test_litert_model_from_the_store():
    from facegraph.plugins.face.mediapipe import bundle
    content = bundle.member("", bundle.DETECTOR)
    model = load_model(content, threads=1)  # 'TFL3' identifier -> LiteRT
    assert type(model).__name__ == "LiteRtModel"
    assert model.inputs[0].shape == (1, 128, 128, 3)
    boxes, scores = model.run(np.zeros((1, 128, 128, 3), np.float32))[:2]
    assert boxes.shape == (1, 896, 16) and scores.shape == (1, 896, 1)


def test_unreadable_files_are_one_line_errors(tmp_path):
    bad = tmp_path / "bad.onnx"
    bad.write_bytes(b"garbage")
    with pytest.raises(ModelLoadError, match="not a loadable ONNX model"):
        load_model(bad)
    bad_tflite = tmp_path / "bad.tflite"
    bad_tflite.write_bytes(b"garbageTFL3garbage")
    with pytest.raises(ModelLoadError, match="not a loadable TFLite model"):
        load_model(bad_tflite)
    with pytest.raises(ModelLoadError, match="cannot read"):
        load_model(tmp_path / "missing.onnx")


def test_shape_matches():
    assert shape_matches((None, 3, 224, 224), (1, 3, 224, 224))
    assert shape_matches((1, 3, 224, 224), (None, 3, 224, 224))
    assert not shape_matches((None, 3, 224, 224), (1, 3, 112, 112))
    assert not shape_matches((None, 257), (1, 257, 1))


@pytest.mark.requires_model
@needs_openvino
def test_openvino_runs_the_landmark_model_like_litert():
    """Same .tflite on both runtimes: same shapes, same output order, numbers equal to ~1e-3 px."""
    from facegraph.plugins.face.mediapipe import bundle
    content = bundle.member("", bundle.LANDMARKS)
    lite, vino = load_model(content, 1, "litert"), load_model(content, 1, "openvino")
    assert type(vino).__name__ == "OpenVinoModel"
    assert [t.shape for t in vino.inputs] == [(1, 256, 256, 3)]   # the dynamic batch became 1
    assert [t.shape for t in vino.outputs] == [t.shape for t in lite.outputs]
    x = np.random.default_rng(0).random((1, 256, 256, 3), dtype=np.float32)
    for a, b in zip(lite.run(x), vino.run(x)):
        np.testing.assert_allclose(a, b, atol=2e-3)          # landmarks in 256-px crop units


@pytest.mark.requires_model
@needs_openvino
def test_openvino_converts_inputs_it_must_copy_and_keeps_them_alive():
    from facegraph.plugins.face.mediapipe import bundle
    content = bundle.member("", bundle.BLENDSHAPES)
    lite, vino = load_model(content, 1, "litert"), load_model(content, 1, "openvino")
    points = np.random.default_rng(1).random((1, 146, 4)) * 200        # float64
    strided = points[:, :, ::2]                                          # and not contiguous
    expected = lite.run(strided.astype(np.float32).copy())[0]
    for _ in range(3):                                                   # freed memory would differ run to run
        np.testing.assert_allclose(vino.run(strided)[0], expected, atol=1e-4)


@needs_openvino
def test_openvino_errors_are_one_line(tmp_path):
    bad = tmp_path / "bad.tflite"
    bad.write_bytes(b"garbageTFL3garbage")
    with pytest.raises(ModelLoadError, match="OpenVINO cannot read it as a TFLite model"):
        load_model(bad, backend="openvino")


def test_openvino_asked_for_without_the_package_is_one_line(tmp_path, monkeypatch):
    import sys

    bad = tmp_path / "bad.tflite"
    bad.write_bytes(b"garbageTFL3garbage")
    monkeypatch.setitem(sys.modules, "openvino", None)          # as on a machine without it
    assert not openvino_available()
    with pytest.raises(ModelLoadError, match=r"needs the openvino package \(pip install facegraph\[openvino\]\)"):
        load_model(bad, backend="openvino")


@pytest.mark.requires_model
def test_auto_without_openvino_loads_litert_quietly(monkeypatch, caplog):
    import sys

    from facegraph.plugins.face.mediapipe import bundle
    monkeypatch.setitem(sys.modules, "openvino", None)          # as after `pip install facegraph`
    model = bundle.load("", bundle.LANDMARKS, 1)                # auto
    assert type(model).__name__ == "LiteRtModel" and caplog.text == ""
    with pytest.raises(ModelLoadError, match="needs the openvino package"):
        bundle.load("", bundle.LANDMARKS, 1, "openvino")     # asked for by name: no fallback


def test_auto_backend_picks_openvino_for_landmarks_only_when_installed(monkeypatch):
    from facegraph.plugins.face.mediapipe import bundle
    monkeypatch.setattr(bundle, "openvino_available", lambda: True)
    assert bundle.backend_for(bundle.LANDMARKS) == "openvino"
    assert bundle.backend_for(bundle.BLENDSHAPES) == bundle.backend_for(bundle.DETECTOR) == "litert"
    assert bundle.backend_for(bundle.BLENDSHAPES, "openvino") == "openvino"
    monkeypatch.setattr(bundle, "openvino_available", lambda: False)
    assert bundle.backend_for(bundle.LANDMARKS) == "litert"


@pytest.mark.requires_model
def test_auto_backend_falls_back_to_litert_when_openvino_fails(monkeypatch, caplog):
    from facegraph.engine import inference
    from facegraph.plugins.face.mediapipe import bundle
    def broken(*args, **kwargs):
        raise ModelLoadError("face_landmarks_detector.tflite: OpenVINO cannot compile it: no CPU plugin")

    monkeypatch.setattr(bundle, "openvino_available", lambda: True)   # installed but broken
    monkeypatch.setattr(inference, "OpenVinoModel", broken)
    model = bundle.load("", bundle.LANDMARKS, 1)                      # auto
    assert type(model).__name__ == "LiteRtModel"
    assert "running it on LiteRT instead" in caplog.text
    with pytest.raises(ModelLoadError, match="no CPU plugin"):
        bundle.load("", bundle.LANDMARKS, 1, "openvino")               # asked for by name: no fallback
