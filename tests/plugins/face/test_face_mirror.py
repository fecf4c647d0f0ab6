"""The face mesh's mirror averaging: the left-right pairing, flip equivariance, the flag on packets."""

from __future__ import annotations

import logging

import numpy as np
import pytest

from facegraph.values.face import Expression, FaceExpression, FaceLandmarks, Landmarks
from facegraph.engine.testing import run_graph, run_node, source
from facegraph.plugins.face.mediapipe import bundle
from facegraph.plugins.face.mediapipe.crops import NormRect
from facegraph.plugins.face.mediapipe.facemesh import FaceMesh
from facegraph.plugins.face.mediapipe.mirror_pairs import mirror_index
from facegraph.plugins.face.regressor_geometry import SET_NAME
from facegraph.plugins.net.wire import WireError, decode_payload, encode_payload
from tests.support import FACS50
from tests.support.face import model_ready, portrait


@pytest.fixture(scope="module", autouse=True)
def model():
    return model_ready()


def test_the_pairing_swaps_left_and_right_and_keeps_the_midline():
    pairs = mirror_index()
    assert (pairs[pairs] == np.arange(478)).all()
    for left, right in ((33, 263), (133, 362), (61, 291), (468, 473), (234, 454)):   # eyes, mouth, iris, cheeks
        assert pairs[left] == right and pairs[right] == left
    for midline in (0, 1, 4, 10, 152, 168):   # lip, nose tip, forehead, chin, nose bridge
        assert pairs[midline] == midline


def test_the_pairing_is_how_the_model_reads_a_mirrored_face():
    """The model's reading of the mirrored portrait, flipped back with the pairing, lands on its reading of the
    portrait; the same without renaming the points, or with the irises paired in order, does not."""
    from facegraph.plugins.face.mediapipe.blazeface import BlazeFace
    from facegraph.plugins.face.mediapipe.crops import detection_roi

    image = np.ascontiguousarray(portrait())
    flipped = np.ascontiguousarray(image[:, ::-1])
    h, w = image.shape[:2]
    detector = BlazeFace(bundle.load("", bundle.DETECTOR, 1))
    mesh = FaceMesh(bundle.load("", bundle.LANDMARKS, 1))
    a, _ = mesh(image, detection_roi(detector.detect(image)[0].box, detector.detect(image)[0].keypoints, w, h))
    b, _ = mesh(flipped, detection_roi(detector.detect(flipped)[0].box, detector.detect(flipped)[0].keypoints, w, h))
    b[:, 0] = 1 - b[:, 0]

    def apart(pairs, points=slice(None)):
        return float(np.linalg.norm((a[points] - b[pairs][points])[:, :2] * (w, h), axis=1).mean())

    pairs = mirror_index()
    in_order = pairs.copy()
    in_order[468:] = [473, 474, 475, 476, 477, 468, 469, 470, 471, 472]
    assert apart(pairs) < 2.0                                   # px, on a 512-px portrait
    assert apart(np.arange(478)) > 5 * apart(pairs)
    iris = slice(468, 478)
    assert apart(in_order, iris) > 2 * apart(pairs, iris)


def flipped_reading(mesh: FaceMesh) -> tuple[np.ndarray, np.ndarray]:
    """(reading of the portrait, reading of the mirrored portrait flipped back), normalised."""
    image = np.ascontiguousarray(portrait())
    roi = NormRect(0.42, 0.3, 0.5, 0.5, 0.1)
    a, _ = mesh(image, roi)
    b, _ = mesh(np.ascontiguousarray(image[:, ::-1]), NormRect(1 - 0.42, 0.3, 0.5, 0.5, -0.1))
    b = b[mirror_index()]
    b[:, 0] = 1 - b[:, 0]
    return a, b


def test_a_mirror_averaged_reading_of_a_flipped_image_is_the_flipped_reading():
    """The model alone reads a face and its mirror image several pixels apart; averaging both makes the
    reading equivariant to the flip, up to the crop's resampling."""
    model = bundle.load("", bundle.LANDMARKS, 1, "auto")
    plain = np.abs(np.subtract(*flipped_reading(FaceMesh(model))))[:, :2] * 512
    mirrored = np.abs(np.subtract(*flipped_reading(FaceMesh(model, mirror_index()))))[:, :2] * 512
    assert plain.mean() > 1.0
    assert mirrored.mean() < 0.3 and mirrored.max() < 1.0
    # and the average is a reading of the same face, not just a symmetric one
    a, _ = flipped_reading(FaceMesh(model))
    averaged, _ = flipped_reading(FaceMesh(model, mirror_index()))
    assert np.abs(averaged - a)[:, :2].mean() * 512 < 0.6 * plain.mean()


def test_both_readings_in_one_batch_beside_or_in_turn_are_the_same_reading():
    image = np.ascontiguousarray(portrait())
    roi = NormRect(0.42, 0.3, 0.5, 0.5, 0.1)
    pairs = mirror_index()
    single = bundle.load("", bundle.LANDMARKS, 1, "litert")
    in_turn, presence = FaceMesh(single, pairs)(image, roi)
    batched = FaceMesh(single, pairs, paired_model=bundle.load("", bundle.LANDMARKS, 2, "litert", batch=2))
    beside = FaceMesh(single, pairs, bundle.load("", bundle.LANDMARKS, 1, "litert"))
    try:
        for mesh in (batched, beside):
            points, p = mesh(image, roi)
            assert np.abs(points - in_turn)[:, :2].max() * 512 < 1e-3 and p == pytest.approx(presence, abs=1e-6)
    finally:
        beside.close()


def test_the_node_reads_both_in_one_batch_on_litert_and_beside_on_openvino():
    from facegraph.plugins.face.mediapipe.facemesh import load_face_mesh

    litert = load_face_mesh("", 1, "litert", mirror=True, beside=True)
    assert litert.paired_model is not None and litert.flipped_model is None
    assert load_face_mesh("", 1, "litert", mirror=True, beside=False).paired_model is None   # one core: in turn
    if bundle.openvino_available():
        openvino = load_face_mesh("", 1, "openvino", mirror=True, beside=True)
        try:
            assert openvino.paired_model is None and openvino.flipped_model is not None
        finally:
            openvino.close()


def test_the_node_flags_mirrored_landmarks_and_geometry_passes_it_on():
    nodes = [source("src", [portrait()], "Frame"),
             {"id": "mesh", "type": "landmarks.facemesh", "inputs": {"frame": "src.out"},
              "config": {"mirror": True}},
             {"id": "expr", "type": "regressor.geometry", "inputs": {"landmarks": "mesh.landmarks"}}]
    run = run_graph(nodes, ["mesh.landmarks", "expr.expression"])
    (landmarks,), (expression,) = run.at("mesh.landmarks"), run.at("expr.expression")
    assert landmarks.faces[0].mirrored is True
    assert expression.faces[0].meta["mirrored"] is True
    plain = run_graph(nodes[:2] + [{**nodes[1], "id": "one", "config": {}}], ["one.landmarks"])
    assert plain.at("one.landmarks")[0].faces[0].mirrored is False


def test_geometry_reads_its_neutral_image_as_the_landmarks_it_gets(tmp_path):
    """The portrait as its own neutral gives zero offsets whether the face mesh averages or not."""
    import cv2

    neutral = tmp_path / "neutral.png"
    cv2.imwrite(str(neutral), portrait())
    for mirror in (True, False):
        nodes = [source("src", [portrait()], "Frame"),
                 {"id": "mesh", "type": "landmarks.facemesh", "inputs": {"frame": "src.out"},
                  "config": {"mirror": mirror, "running_mode": "image"}},
                 {"id": "expr", "type": "regressor.geometry", "inputs": {"landmarks": "mesh.landmarks"},
                  "config": {"neutral_image": str(neutral), "pose": False}}]
        (expression,) = run_graph(nodes, ["expr.expression"]).values
        face = expression.faces[0]
        assert face.meta["neutral"] == "image" and face.meta["mirrored"] is mirror
        assert np.abs(face.values).max() < 1e-3, mirror   # percent of face size


def test_a_neutral_captured_one_way_warns_once_when_read_the_other(tmp_path, caplog):
    from facegraph.plugins.face.regressor import FaceInput
    from facegraph.plugins.face.regressor_geometry import GeometryRegressor

    face = np.random.default_rng(2).normal(size=(478, 3)) * 30 + 128
    capture = GeometryRegressor(GeometryRegressor.config(pose=False, calibration="bob", dir=str(tmp_path), capture=True,
                                                         frames=2), "video", "geo")
    for _ in range(2):
        capture.run(FaceInput(None, FaceLandmarks(face, 1.0, mirrored=True), None, (256, 256)))
    assert "mirror-averaged" in (tmp_path / "bob.json").read_text()
    again = GeometryRegressor(GeometryRegressor.config(pose=False, calibration="bob", dir=str(tmp_path)), "video", "geo")
    with caplog.at_level(logging.WARNING, logger="facegraph"):
        for mirrored in (True, False, False):
            again.run(FaceInput(None, FaceLandmarks(face, 1.0, mirrored=mirrored), None, (256, 256)))
    warned = [r.getMessage() for r in caplog.records if "calibration 'bob'" in r.getMessage()]
    assert warned == ["node 'geo': calibration 'bob' was captured from landmarks read with mirror averaging, these "
                      "are read without it: capture the neutral again with this graph"]


def test_the_flag_survives_the_wire():
    value = Landmarks((FaceLandmarks(np.zeros((478, 3)), 0.9, 2, True),), (640, 480))
    assert decode_payload(*encode_payload(value)).faces[0].mirrored is True
    plain = Landmarks((FaceLandmarks(np.zeros((478, 3)), 0.9, 2),), (640, 480))
    assert decode_payload(*encode_payload(plain)).faces[0].mirrored is False
    kind, payload = encode_payload(value)
    payload["faces"][0]["mirrored"] = "false"     # a peer's string is not taken for true
    with pytest.raises(WireError, match="'mirrored': expected true or false, found str"):
        decode_payload(kind, payload)


def expression(mirrored: bool) -> Expression:
    """A reading of the committed facs50 mapper's stage 1 (regressor.appearance)."""
    from facegraph.plugins.face.regressor_appearance import LOOK_NAMES, SET_NAME as APPEARANCE
    from facegraph.plugins.face.regressor_geometry import OFFSET_NAMES

    names = OFFSET_NAMES + LOOK_NAMES
    face = FaceExpression(names, np.zeros(len(names), np.float32), meta={"mirrored": mirrored})
    return Expression((face,), APPEARANCE, (256, 256))


def test_a_mapper_trained_on_mirrored_readings_warns_once_when_fed_plain_ones(caplog):
    mapper = str(FACS50.parent / "mapper.onnx")
    with caplog.at_level(logging.WARNING, logger="facegraph"):
        run = run_node("mapper.mlp", {"model": mapper}, [expression(False)] * 3)
    assert len(run.values) == 3
    warnings = [r.getMessage() for r in caplog.records if "mirror" in r.getMessage()]
    assert len(warnings) == 1 and "set mirror: true on the landmarks.facemesh node" in warnings[0]
    caplog.clear()
    with caplog.at_level(logging.WARNING, logger="facegraph"):
        run_node("mapper.mlp", {"model": mapper}, [expression(True)] * 2)
    assert not [r for r in caplog.records if "mirror" in r.getMessage()]


def test_a_bundle_without_a_mirror_pairing_is_a_one_line_start_error(monkeypatch):
    import facegraph.plugins.face.mediapipe.mirror_pairs as pairing

    def asymmetric(model=""):
        raise ValueError("the canonical face's mirror pairing is not one-to-one")

    monkeypatch.setattr(pairing, "mirror_index", asymmetric)
    nodes = [source("src", [portrait()], "Frame"),
             {"id": "mesh", "type": "landmarks.facemesh", "inputs": {"frame": "src.out"}, "config": {"mirror": True}}]
    from facegraph.engine.runtime import StartError

    with pytest.raises(StartError) as raised:
        run_graph(nodes, ["mesh.landmarks"])
    message = str(raised.value)
    assert message == ("<graph>: node 'mesh' (landmarks.facemesh): config 'mirror': the canonical face's mirror "
                       "pairing is not one-to-one")


@pytest.mark.parametrize("cores", [1, 2])
def test_the_node_reads_as_the_library_does_with_the_flipped_reading_beside_or_in_turn(monkeypatch, cores):
    """With a second core the flipped reading runs on its own thread; the landmarks are the same."""
    import facegraph.plugins.face.landmarks_facemesh as node_module
    from facegraph.engine.testing import open_node
    from facegraph.plugins.face.mediapipe.pipeline import FaceLandmarker

    monkeypatch.setattr(node_module, "usable_cores", lambda: cores)
    node, _ = open_node(node_module.FaceMeshNode, {"mirror": True, "running_mode": "image"})
    try:
        assert (node.tracker.mesh._beside is not None) == (cores > 1)
    finally:
        node.close()
    assert node.tracker.mesh._beside is None
    image = portrait()
    nodes = [source("src", [image], "Frame"),
             {"id": "mesh", "type": "landmarks.facemesh", "inputs": {"frame": "src.out"},
              "config": {"mirror": True, "running_mode": "image"}}]
    (landmarks,) = run_graph(nodes, ["mesh.landmarks"]).values
    (face,) = FaceLandmarker(tracking=False, smoothing=False, blendshapes=False, pose=False, mirror=True).process(image)
    h, w = image.shape[:2]
    np.testing.assert_array_equal(landmarks.faces[0].points, (face.landmarks * (w, h, w)).astype(np.float32))
