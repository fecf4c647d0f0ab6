"""regressor.deep3d and regressor.tddfa with small stand-in ONNX models.

The stand-ins have the real models' input/output signatures but RANDOM or CONSTANT
weights: these tests check the pre-processing (alignment, crops), the post-processing
(coefficient slices, pose, de-normalisation) and the plumbing, not the models' accuracy.
"""

from __future__ import annotations

import json
import math

import cv2
import numpy as np
import pytest

from facegraph.engine import build_graph
from facegraph.engine.errors import FacegraphError
from facegraph.plugins.face import regressor_deep3d as deep3d, regressor_tddfa as tddfa
from facegraph.plugins.face.mediapipe.pipeline import FaceLandmarker
from facegraph.engine.testing import run_graph, source, stamped
from tests.support.face import model_ready, on_canvas, portrait, stand_in


@pytest.fixture(scope="module", autouse=True)
def model():
    return model_ready()


def landmarks_of(frame):
    return FaceLandmarker(tracking=False, blendshapes=False, pose=False).process(frame)[0].landmarks \
        * (frame.shape[1], frame.shape[0], frame.shape[1])


def test_deep3d_alignment_is_invariant_to_where_the_face_is():
    image = portrait()
    moved = on_canvas(cv2.resize(image, (440, 440), interpolation=cv2.INTER_AREA), (640, 480), (150, 30))
    crop = deep3d.align(image, landmarks_of(image))
    assert crop.shape == (1, 3, 224, 224) and crop.dtype == np.float32 and 0 <= crop.min() and crop.max() <= 1

    def aligned_five(frame):
        points = landmarks_of(frame)
        m = deep3d.alignment_matrix(frame.shape, points)
        return deep3d.five_points(points) @ m[:, :2].T + m[:, 2]

    a, b = aligned_five(image), aligned_five(moved)
    np.testing.assert_allclose(a, b, atol=2.5)          # same place in the crop, whatever the frame
    eyes_y, mouth_y = a[:2, 1].mean(), a[3:, 1].mean()
    assert 80 < eyes_y < 120 < mouth_y < 170 and abs(a[:, 0].mean() - 112) < 10   # centred, upright


def test_deep3d_coefficients_and_pose_from_a_constant_model(tmp_path):
    bias = np.zeros(257, np.float32)
    bias[:80] = 1.0
    bias[80:144] = np.linspace(-1, 1, 64)
    bias[224:227] = [0.1, -0.3, 0.2]          # x (pitch), y (yaw), z (roll) radians
    bias[254:257] = [0.5, -0.5, 9.0]
    path = stand_in(tmp_path / "d3d.onnx", 224, 257, weight=np.zeros((3, 257), np.float32), bias=bias)
    nodes = [{"id": "mesh", "type": "landmarks.facemesh", "inputs": {"frame": "src.out"}},
             {"id": "reg", "type": "regressor.deep3d", "config": {"model": path},
              "inputs": {"frame": "src.out", "landmarks": "mesh.landmarks"}}]
    run = run_graph([source("src", stamped([portrait()]), "Frame"), *nodes], "reg.expression")
    (expr,) = run.values
    face = expr.faces[0]
    assert expr.regressor == "deep3d.exp64" and face.names[0] == "exp_00" and len(face.names) == 64
    np.testing.assert_allclose(face.values, bias[80:144], atol=1e-6)
    assert (face.pose.pitch, face.pose.yaw, face.pose.roll) == pytest.approx(
        (math.degrees(0.1), math.degrees(-0.3), math.degrees(0.2)), abs=1e-4)
    np.testing.assert_allclose(face.pose.rotation, deep3d.rotation_xyz(bias[224:227]), atol=1e-6)
    np.testing.assert_allclose(face.pose.translation, [0.5, -0.5, 9.0], atol=1e-6)
    assert face.meta["identity"].shape == (80,) and face.meta["lighting"].shape == (27,)


def test_deep3d_random_weights_run_per_face(tmp_path):
    path = stand_in(tmp_path / "d3d.onnx", 224, 257)
    nodes = [{"id": "mesh", "type": "landmarks.facemesh", "inputs": {"frame": "src.out"}},
             {"id": "reg", "type": "regressor.deep3d", "config": {"model": path},
              "inputs": {"frame": "src.out", "landmarks": "mesh.landmarks"}}]
    blank = np.full((300, 300, 3), 90, np.uint8)
    run = run_graph([source("src", stamped([portrait(), blank]), "Frame"), *nodes], "reg.expression")
    values = run.values
    assert [len(v.faces) for v in values] == [1, 0]
    assert np.isfinite(values[0].faces[0].values).all() and run.stats.nodes["reg"].errors == 0


@pytest.mark.parametrize("node_type, size, outputs, wrong, message", [
    ("regressor.deep3d", 112, 257, "input", "expected one input of shape ?x3x224x224, found ?x3x112x112"),
    ("regressor.deep3d", 224, 62, "output", "expected an output of shape ?x257, found ?x62"),
    ("regressor.tddfa", 120, 257, "output", "expected an output of shape ?x62, found ?x257"),
])
def test_a_model_of_the_wrong_shape_is_a_validation_error(tmp_path, node_type, size, outputs, wrong, message):
    path = stand_in(tmp_path / "m.onnx", size, outputs)
    stats = tmp_path / "ms.json"
    stats.write_text(json.dumps({"mean": [0] * 62, "std": [1] * 62}))
    config = {"model": path, **({"mean_std": str(stats)} if node_type == "regressor.tddfa" else {})}
    inputs = {"frame": "src.out", ("landmarks" if node_type == "regressor.deep3d" else "faces"): "up.out"}
    spec = {"version": 1, "nodes": [{"id": "src", "type": "source.sine"}, {"id": "up", "type": "source.sine"},
                                    {"id": "reg", "type": node_type, "config": config, "inputs": inputs}]}
    with pytest.raises(FacegraphError) as info:   # other wiring errors of this stub graph may come too
        build_graph(spec)
    assert "node 'reg'" in str(info.value) and message in str(info.value)


def test_tddfa_crop_follows_the_face_box():
    image = portrait()
    box = np.array([170.0, 60.0, 270.0, 180.0])
    a = tddfa.crop_input(image, tddfa.roi_from_box(box))
    moved = on_canvas(image, (700, 600), (100, 50))
    b = tddfa.crop_input(moved, tddfa.roi_from_box(box + [100, 50, 100, 50]))
    assert a.shape == (1, 3, 120, 120) and np.abs(a - b).max() < 1e-6
    edge = tddfa.crop_input(image, tddfa.roi_from_box(np.array([-60.0, -60.0, 40.0, 40.0])))
    assert edge[0, :, 0, 0].tolist() == [-127.5 / 128] * 3   # zero padding outside the frame


def test_tddfa_crop_of_gray_and_bgra_frames_equals_the_bgr_crop():
    image = portrait()
    roi = tddfa.roi_from_box(np.array([-20.0, 60.0, 270.0, 180.0]))   # partly outside: padding too
    gray = cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
    np.testing.assert_array_equal(tddfa.crop_input(gray, roi), tddfa.crop_input(cv2.cvtColor(gray, cv2.COLOR_GRAY2BGR), roi))
    bgra = np.dstack([image, np.full(image.shape[:2], 9, np.uint8)])
    np.testing.assert_array_equal(tddfa.crop_input(bgra, roi), tddfa.crop_input(image, roi))


def test_tddfa_denormalises_and_decodes_pose(tmp_path):
    yaw = math.radians(25)
    r = np.array([[math.cos(yaw), 0, -math.sin(yaw)], [0, 1, 0], [math.sin(yaw), 0, math.cos(yaw)]])
    params = np.zeros(62)
    params[:12] = np.hstack([0.002 * r, [[60.0], [70.0], [0.0]]]).ravel()
    params[52:62] = np.arange(10) / 10
    mean, std = np.full(62, 0.5), np.full(62, 2.0)
    raw = (params - mean) / std                       # what the network outputs before de-normalising
    path = stand_in(tmp_path / "t.onnx", 120, 62, weight=np.zeros((3, 62), np.float32), bias=raw)
    stats = tmp_path / "ms.npz"
    np.savez(stats, mean=mean, std=std)
    nodes = [{"id": "det", "type": "detector.blazeface", "inputs": {"frame": "src.out"}},
             {"id": "reg", "type": "regressor.tddfa", "config": {"model": path, "mean_std": str(stats)},
              "inputs": {"frame": "src.out", "faces": "det.faces"}}]
    (expr,) = run_graph([source("src", stamped([portrait()]), "Frame"), *nodes], "reg.expression").values
    face = expr.faces[0]
    assert expr.regressor == "tddfa.exp10" and len(face.names) == 10
    np.testing.assert_allclose(face.values, params[52:62], atol=1e-5)
    assert (face.pose.yaw, face.pose.pitch, face.pose.roll) == pytest.approx((25, 0, 0), abs=1e-3)
    np.testing.assert_allclose(face.pose.translation, [60, 70, 0], atol=1e-3)
    assert face.meta["scale"] == pytest.approx(0.002, rel=1e-3)


def test_tddfa_mean_std_must_be_62_values_and_never_a_pickle(tmp_path):
    bad = tmp_path / "ms.json"
    bad.write_text(json.dumps({"mean": [0] * 10, "std": [1] * 10}))
    with pytest.raises(Exception, match="expected 62 means"):
        tddfa.load_mean_std(str(bad))
    pickle_file = tmp_path / "param_mean_std_62d_120x120.pkl"
    pickle_file.write_bytes(b"\x80\x04")
    with pytest.raises(Exception, match="convert 3DDFA_V2's pickle"):
        tddfa.load_mean_std(str(pickle_file))
