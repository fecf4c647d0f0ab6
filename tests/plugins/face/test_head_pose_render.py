"""End to end: a facs50 render turned by a known yaw, through the real tracker and a mapper, to VMC and a take.

View(yaw=15) turns the rendered face toward the image's right, the subject's left; the tracker
reads about +10 degrees of it. The VMC Head bone decoded by python-osc must then turn a Unity
avatar's forward toward its own left (-x), and the Live Link Face take must hold a positive
HeadYaw; the frontal render gives near zero in both.
"""

from __future__ import annotations

import csv
import socket

import numpy as np
import pytest
from pythonosc.osc_bundle import OscBundle

from facegraph.engine import build_graph
from facegraph.values.face import Expression, FaceExpression
from facegraph.engine.testing import TESTING_TYPES, source
from facegraph.plugins.rigs.render import Renderer
from facegraph.plugins.rigs.rig import load_rig
from facegraph.plugins.rigs.view import View
from tests.fakes.osc_receiver import datagrams
from tests.support import FACS50, rotate
from tests.support.face import model_ready



@pytest.fixture(scope="module")
def expressions():
    model_ready()
    from facegraph.values.arkit import NAMES
    from facegraph.plugins.face.regressor_blendshapes import pose_from_matrix
    from facegraph.plugins.face.mediapipe.pipeline import FaceLandmarker

    rig = load_rig(FACS50)
    renderer = Renderer.for_rig(rig, 256)
    tracker = FaceLandmarker(threads=1, tracking=False)
    out = []
    for view in (View(), View(yaw=15)):
        face, = tracker.process(renderer.render(rig.weights_vector({}), view))
        pose, _ = pose_from_matrix(face.matrix)
        out.append(Expression((FaceExpression(NAMES, face.blendshapes, pose),), "mediapipe.blendshapes52"))
    return out


def test_a_turned_render_reaches_vmc_and_live_link_face_with_the_right_sign(expressions, tmp_path):
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(("127.0.0.1", 0))
    take = tmp_path / "take.csv"
    spec = {"version": 1, "mode": "offline", "nodes": [
        source("src", expressions, "Expression"),
        {"id": "vrm", "type": "mapper.vrm", "inputs": {"expression": "src.out"}, "config": {"preset": "vrm0"}},
        {"id": "osc", "type": "sink.osc", "inputs": {"weights": "vrm.weights"},
         "config": {"port": sock.getsockname()[1]}},
        {"id": "csv", "type": "sink.csv", "inputs": {"weights": "vrm.weights"},
         "config": {"path": str(take), "format": "livelinkface"}}]}
    try:
        assert build_graph(spec, extra_types=TESTING_TYPES).run().exit_code == 0
        grams = datagrams(sock)
    finally:
        sock.close()
    forward = []
    for gram in grams:
        head, = [m.params[4:] for m in OscBundle(gram) if m.address == "/VMC/Ext/Bone/Pos" and m.params[0] == "Head"]
        forward.append(rotate(head, (0, 0, 1)))
    assert abs(forward[0][0]) < np.sin(np.radians(4))                     # frontal: about straight ahead
    assert -np.sin(np.radians(20)) < forward[1][0] < -np.sin(np.radians(6))   # turned: toward the avatar's left
    with open(take, newline="") as f:
        yaw = [float(r["HeadYaw"]) for r in csv.DictReader(f)]
    assert abs(yaw[0]) < np.radians(4) and np.radians(6) < yaw[1] < np.radians(20)


@pytest.mark.requires_model
def test_gaze_from_iris_offsets_agrees_with_the_eye_look_scores_on_a_rig_looking_sideways():
    """facs50's gazeLeft/gazeRight shapes, read two independent ways: MediaPipe's eyeLook scores
    and the iris centres' offsets from the rig's neutral (regressor.geometry)."""
    from facegraph.values.face import FaceLandmarks
    from facegraph.values.arkit import NAMES
    from facegraph.plugins.face.regressor_geometry import GeometryRegressor
    from facegraph.plugins.face.mediapipe.pipeline import FaceLandmarker
    from facegraph.plugins.face.regressor import FaceInput
    from facegraph.plugins.mappers.gaze import GazeReader

    rig = load_rig(FACS50)
    renderer = Renderer.for_rig(rig, 256)
    tracker = FaceLandmarker(threads=1, tracking=False)
    geometry = GeometryRegressor(GeometryRegressor.config(pose=False), "image", "geo")

    def read(mapping):
        face, = tracker.process(renderer.render(rig.weights_vector(mapping)))
        return FaceInput(None, FaceLandmarks(face.landmarks * 256, 1.0), None, (256, 256)), face.blendshapes

    neutral, _ = read({})
    geometry.use_neutral(neutral)
    for shape, sign in (("gazeLeft", 1), ("gazeRight", -1)):
        landmarks, scores = read({shape: 1.0})
        by_scores = GazeReader()(FaceExpression(NAMES, scores))
        by_iris = GazeReader()(geometry.run(landmarks))
        for gaze in (by_scores, by_iris):
            assert sign * gaze.left_yaw > 15 and sign * gaze.right_yaw > 15, (shape, gaze)
        assert abs(by_scores.left_yaw - by_iris.left_yaw) < 12 and abs(by_scores.right_yaw - by_iris.right_yaw) < 12


@pytest.mark.requires_model
def test_the_face_radius_constant_is_the_canonical_faces():
    from facegraph.plugins.face.mediapipe import bundle
    from facegraph.plugins.face.alignment import STABLE_POINTS
    from facegraph.plugins.face.mediapipe.canonical_face import parse_canonical_face
    from facegraph.plugins.mappers.gaze import FACE_RADIUS_CM

    points = np.asarray(parse_canonical_face(bundle.member("", bundle.GEOMETRY)).vertices)[list(STABLE_POINTS)]
    centred = points - points.mean(0)
    assert np.sqrt((centred ** 2).sum(1).mean()) == pytest.approx(FACE_RADIUS_CM, abs=0.01)
