"""landmarks.facemesh: 478 points, tracking with detection on demand, wired detector, track ids."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from facegraph.values.face import Landmarks
from facegraph.plugins.face.mediapipe import bundle
from facegraph.plugins.face.mediapipe.blazeface import BlazeFace
from facegraph.plugins.face.mediapipe.facemesh import FaceMesh, FaceTracker
from facegraph.engine.testing import run_graph, source, stamped
from tests.support.face import (inter_ocular, model_ready, on_canvas, portrait,
                                        two_faces)


@pytest.fixture(scope="module", autouse=True)
def model():
    return model_ready()


def mesh_nodes(wired: bool, **config):
    nodes = [{"id": "mesh", "type": "landmarks.facemesh", "inputs": {"frame": "src.out"}, "config": config}]
    if wired:
        nodes.insert(0, {"id": "det", "type": "detector.blazeface", "inputs": {"frame": "src.out"},
                         "config": {"max_faces": config.get("max_faces", 1)}})
        nodes[1]["inputs"]["faces"] = "det.faces"
    return nodes


def shifted_sequence(n=6):
    image = portrait()
    return [on_canvas(image, (640, 480), (64 + 6 * i, -20 + 3 * i)) for i in range(n)]


def test_portrait_gives_478_pixel_points_inside_the_face():
    run = run_graph([source("src", stamped([portrait()]), "Frame"), *mesh_nodes(False)], "mesh.landmarks")
    (lm,) = run.values
    assert isinstance(lm, Landmarks) and lm.image_size == (512, 512) and len(lm.faces) == 1
    face = lm.faces[0]
    assert face.points.shape == (478, 3) and face.presence > 0.9
    nose, eye_a, eye_b = face.points[1], face.points[33], face.points[263]
    assert 200 < nose[0] < 250 and 100 < nose[1] < 160
    assert eye_a[0] < nose[0] < eye_b[0] and 30 < inter_ocular(face.points) < 60


def test_tracking_skips_the_detector_and_matches_fresh_detection():
    model = ""
    detector = BlazeFace(bundle.load(model, bundle.DETECTOR, 1))
    mesh = FaceMesh(bundle.load(model, bundle.LANDMARKS, 1))
    tracker, fresh = FaceTracker(mesh), FaceTracker(mesh, tracking=False)
    frames = shifted_sequence()
    for frame in frames:
        tracked = tracker.step(frame, lambda: detector.detect(frame))
        detected = fresh.step(frame, lambda: detector.detect(frame))
        error = np.linalg.norm((tracked[0].points - detected[0].points)[:, :2] * (640, 480), axis=1).mean()
        assert error < 0.03 * inter_ocular(detected[0].points * (640, 480, 640))
    assert tracker.detector_calls == 1 and fresh.detector_calls == len(frames)


def test_wired_detector_gives_the_same_landmarks_as_detection_on_demand():
    frames = shifted_sequence(4)
    own = run_graph([source("src", stamped(frames), "Frame"), *mesh_nodes(False)], "mesh.landmarks").values
    wired = run_graph([source("src", stamped(frames), "Frame"), *mesh_nodes(True)], "mesh.landmarks").values
    assert len(own) == len(wired) == 4
    for a, b in zip(own, wired):
        # detections pass through float32 pixel boxes on the wired path: hundredths of a pixel apart
        np.testing.assert_allclose(a.faces[0].points, b.faces[0].points, atol=0.05)


@pytest.mark.skipif(not bundle.openvino_available(), reason="openvino not installed: pip install facegraph[openvino]")
def test_litert_and_openvino_backends_track_the_same_landmarks():
    frames = shifted_sequence(4)
    lite = run_graph([source("src", stamped(frames), "Frame"), *mesh_nodes(False, backend="litert")], "mesh.landmarks").values
    vino = run_graph([source("src", stamped(frames), "Frame"), *mesh_nodes(False, backend="openvino")], "mesh.landmarks").values
    for a, b in zip(lite, vino):
        np.testing.assert_allclose(a.faces[0].points, b.faces[0].points, atol=0.1)   # pixels


def test_auto_backend_without_openvino_tracks_like_litert(monkeypatch):
    import sys

    frames = shifted_sequence(3)
    lite = run_graph([source("src", stamped(frames), "Frame"), *mesh_nodes(False, backend="litert")], "mesh.landmarks").values
    monkeypatch.setitem(sys.modules, "openvino", None)          # as after `pip install facegraph`
    auto = run_graph([source("src", stamped(frames), "Frame"), *mesh_nodes(False)], "mesh.landmarks").values
    assert len(auto) == len(lite) == 3
    for a, b in zip(lite, auto):
        np.testing.assert_array_equal(a.faces[0].points, b.faces[0].points)   # the same runtime: same numbers


@pytest.mark.parametrize("wired", [False, True])
def test_lost_face_gives_an_empty_packet_then_recovers(wired):
    blank = np.full((480, 640, 3), 90, np.uint8)
    frames = [shifted_sequence(1)[0], blank, blank, shifted_sequence(1)[0]]
    run = run_graph([source("src", stamped(frames), "Frame"), *mesh_nodes(wired)], "mesh.landmarks")
    values = run.values
    assert [len(v.faces) for v in values] == [1, 0, 0, 1]
    assert run.stats.nodes["mesh"].errors == 0


@pytest.mark.parametrize("wired", [False, True])
def test_two_faces_keep_their_track_ids(wired):
    frames = [two_faces(s) for s in (0, 6, 12, 18, 4)]
    values = run_graph([source("src", stamped(frames), "Frame"), *mesh_nodes(wired, max_faces=2)], "mesh.landmarks").values
    sides = [{("left" if f.points[1, 0] < 280 else "right"): f.track_id for f in v.faces} for v in values]
    assert len(sides[0]) == 2 and sides[0]["left"] != sides[0]["right"]
    assert all(s == sides[0] for s in sides)


def test_gray_and_bgra_frames_and_a_counted_bad_packet():
    image = portrait()
    frames = [cv2.cvtColor(image, cv2.COLOR_BGR2GRAY), np.zeros((5, 5, 3), np.float64),
              cv2.cvtColor(image, cv2.COLOR_BGR2BGRA)]
    run = run_graph([source("src", stamped(frames), "Frame"), *mesh_nodes(False, tracking=False)], "mesh.landmarks")
    values = run.values
    assert [len(v.faces) for v in values] == [1, 1]
    np.testing.assert_allclose(values[0].faces[0].points[1, :2], values[1].faces[0].points[1, :2], atol=3)
    assert run.stats.nodes["mesh"].errors == 1


def test_missing_bundle_file_is_a_start_error(tmp_path):
    from facegraph.engine.runtime import StartError

    with pytest.raises(StartError, match="config 'model': no such file"):
        run_graph([source("src", stamped([portrait()]), "Frame"), *mesh_nodes(False, model=str(tmp_path / "none.task"))], "mesh.landmarks")


def test_smoothing_lags_motion_and_is_off_without_tracking():
    frames = [on_canvas(portrait(), (640, 480), (64 + 12 * i, 0)) for i in range(5)]
    smooth = run_graph([source("src", stamped(frames), "Frame"), *mesh_nodes(False)], "mesh.landmarks").values
    raw = run_graph([source("src", stamped(frames), "Frame"), *mesh_nodes(False, smoothing=False)], "mesh.landmarks").values
    np.testing.assert_allclose(smooth[0].faces[0].points, raw[0].faces[0].points, atol=1e-3)  # first: as is
    lag = raw[-1].faces[0].points[:, 0].mean() - smooth[-1].faces[0].points[:, 0].mean()
    assert 0.05 < lag < 12          # moving right: the smoothed face trails behind, by less than a step
