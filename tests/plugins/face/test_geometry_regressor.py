"""regressor.geometry (aligned landmark offsets), image mode for stills, and the neutral references."""

from __future__ import annotations

import json
import math
import time

import cv2
import numpy as np
import pytest
from pythonosc.udp_client import SimpleUDPClient

from facegraph.engine import build_graph
from facegraph.engine.errors import GraphError
from facegraph.values.face import FaceLandmarks, Landmarks
from facegraph.engine.testing import TESTING_TYPES, run_graph, source
from facegraph.plugins.face.alignment import STABLE_POINTS, CanonicalFrame, similarity
from facegraph.plugins.face.regressor_geometry import OFFSET_NAMES, SET_NAME, WITH_SCORES, GeometryRegressor
from facegraph.plugins.face.regressor import FaceInput
from facegraph.plugins.rigs.render import Renderer
from tests.support.face import portrait


def rotation(yaw: float, pitch: float, roll: float) -> np.ndarray:
    from facegraph.plugins.rigs.view import View

    return View(yaw=yaw, pitch=pitch, roll=roll).rotation()


@pytest.fixture(scope="module")
def renders(rig, tmp_path_factory):
    """A folder of four different stills: the rig neutral, a jaw drop, a smile and the portrait."""
    folder = tmp_path_factory.mktemp("stills")
    renderer = Renderer.for_rig(rig, 256)
    shapes = [{}, {"AU26": 1.0}, {"AU12_L": 1.0, "AU12_R": 1.0}]
    for i, mapping in enumerate(shapes):
        cv2.imwrite(str(folder / f"{i}.png"), renderer.render(rig.weights_vector(mapping)))
    cv2.imwrite(str(folder / "3.png"), portrait())
    return folder


# --- alignment ------------------------------------------------------------------------------------

def test_similarity_recovers_a_known_pose_scale_and_shift():
    rng = np.random.default_rng(1)
    source = rng.normal(size=(40, 3))
    r = rotation(20, -10, 5)
    target = 2.5 * source @ r.T + [3.0, -1.0, 0.5]
    scale, got, shift = similarity(source, target)
    assert scale == pytest.approx(2.5) and np.allclose(got, r) and np.allclose(shift, [3.0, -1.0, 0.5])


def test_a_turned_scaled_copy_of_the_neutral_has_zero_offsets():
    neutral = np.random.default_rng(2).normal(size=(478, 3)) * 40 + 128
    frame = CanonicalFrame(neutral)
    moved = 0.7 * (neutral - 128) @ rotation(15, 10, -8).T + [140, 120, 3]
    assert np.abs(frame.offsets(moved)).max() < 1e-9
    # an expression moves points off the neutral: the offsets show exactly that motion, in face-size units
    expressive = neutral.copy()
    expressive[14, 1] += 10.0                       # lower lip down 10 px, not a stable point
    assert 14 not in STABLE_POINTS
    offsets = frame.offsets(expressive)
    assert offsets[14, 1] > 0 and np.abs(np.delete(offsets, 14, 0)).max() < 1e-9


@pytest.mark.parametrize("points, message", [
    (np.full((478, 3), np.nan), "NaN"),
    (np.zeros((478, 3)), "zero spread"),
    (np.outer(np.arange(478), [1.0, 2.0, 0.5]), "collinear"),
    (np.zeros((468, 3)), "expected 478 landmarks"),
])
def test_bad_landmarks_are_refused(points, message):
    frame = CanonicalFrame(np.random.default_rng(3).normal(size=(478, 3)))
    with pytest.raises(ValueError, match=message):
        frame.offsets(points)


# --- the node -------------------------------------------------------------------------------------

def face_graph(path: str, regressor: dict | None = None, mesh: dict | None = None) -> list[dict]:
    return [{"id": "src", "type": "source.image", "config": {"path": path}},
            {"id": "mesh", "type": "landmarks.facemesh", "inputs": {"frame": "src.frame"}, "config": mesh or {}},
            {"id": "geo", "type": "regressor.geometry", "inputs": {"landmarks": "mesh.landmarks"},
             "config": regressor or {}}]


@pytest.mark.requires_model
def test_stills_are_read_each_alone_in_image_mode(renders):
    run = run_graph(face_graph(str(renders)), "geo.expression")
    assert run.exit_code == 0 and len(run.values) == 4
    graph = build_graph({"version": 1, "nodes": face_graph(str(renders))}, extra_types=TESTING_TYPES)
    assert graph.running_modes["mesh"] == "image" and graph.running_modes["geo"] == "image"
    for i, value in enumerate(run.values):
        alone = run_graph(face_graph(str(renders / f"{i}.png")), "geo.expression").values
        assert value.regressor == SET_NAME and len(value.faces) == 1
        np.testing.assert_array_equal(value.faces[0].values, alone[0].faces[0].values)
        assert value.faces[0].meta["neutral"] == "fitted"   # image mode keeps no estimate across stills


@pytest.mark.requires_model
def test_video_mode_is_kept_when_asked_for(renders):
    graph = build_graph({"version": 1, "nodes": face_graph(str(renders), mesh={"running_mode": "video"})},
                        extra_types=TESTING_TYPES)
    assert graph.nodes["mesh"].config.running_mode == "video"
    mixed = face_graph(str(renders)) + [
        source("live", [1]),
        {"id": "both", "type": "util.delay", "inputs": {"in": "live.out"}},
    ]
    graph = build_graph({"version": 1, "nodes": mixed}, extra_types=TESTING_TYPES)
    assert graph.running_modes["live"] == "video" and graph.running_modes["both"] == "video"
    assert graph.running_modes["geo"] == "image"


@pytest.mark.requires_model
def test_the_rig_neutral_as_reference_gives_zero_offsets_on_itself_and_the_jaw_moves_the_chin(renders):
    config = {"neutral_image": str(renders / "0.png")}
    run = run_graph(face_graph(str(renders), config), "geo.expression")
    assert run.exit_code == 0
    neutral, jaw = run.values[0].faces[0], run.values[1].faces[0]
    assert neutral.meta["neutral"] == "image" and np.abs(neutral.values).max() < 1e-4
    offsets = jaw.values.reshape(478, 3)
    assert offsets[152, 1] > 5.0          # the chin (point 152) is lower by over 5 % of the face size
    assert np.abs(offsets[list(STABLE_POINTS)]).mean() < 1.0
    assert jaw.pose is not None and abs(jaw.pose.yaw) < 10


@pytest.mark.requires_model
def test_scores_append_the_blendshapes_and_change_the_set(renders):
    run = run_graph(face_graph(str(renders / "1.png"), {"scores": True}), "geo.expression")
    face = run.values[0].faces[0]
    assert run.values[0].regressor == WITH_SCORES and face.names[-52:][25] == "jawOpen"
    assert len(face.values) == len(OFFSET_NAMES) + 52 and face.values[len(OFFSET_NAMES) + 25] > 0.2


def test_nan_landmarks_are_a_counted_error_and_no_packet():
    good = np.random.default_rng(4).normal(size=(478, 3)) * 30 + 128
    bad = good.copy()
    bad[5] = np.nan
    items = [Landmarks((FaceLandmarks(p, 1.0),), (256, 256)) for p in (good, bad, good)]
    run = run_graph([
        source("src", items, "Landmarks"),
        {"id": "geo", "type": "regressor.geometry", "inputs": {"landmarks": "src.out"}, "config": {"pose": False}}],
        "geo.expression")
    assert run.exit_code == 0 and len(run.values) == 2
    assert run.stats.nodes["geo"].errors == 1
    assert all(np.isfinite(v.faces[0].values).all() for v in run.values)


def test_a_running_estimate_replaces_the_generic_neutral_in_video_mode(monkeypatch):
    rng = np.random.default_rng(5)
    performer = rng.normal(size=(478, 3)) * 30 + 128
    regressor = GeometryRegressor(GeometryRegressor.config(pose=False), "video", "geo")
    labels = []
    for i in range(40):
        points = performer + rng.normal(scale=0.05, size=performer.shape)
        if i % 3 == 0:
            points[14, 1] += 8.0          # now and then an expression
        face = regressor.run(FaceInput(None, FaceLandmarks(points, 1.0), None, (256, 256)))
        labels.append(face.meta["neutral"])
    # one face in four is kept; the 8th kept (frame 29) starts the estimate
    assert labels[:28] == ["fitted"] * 28 and labels[28:] == ["estimated"] * 12
    # the estimate is the resting face: a resting frame reads near zero, the expression does not
    rest = regressor.run(FaceInput(None, FaceLandmarks(performer, 1.0), None, (256, 256))).values.reshape(478, 3)
    assert np.abs(rest).max() < 0.5
    image_mode = GeometryRegressor(GeometryRegressor.config(pose=False), "image", "geo")
    for _ in range(40):
        last = image_mode.run(FaceInput(None, FaceLandmarks(performer, 1.0), None, (256, 256)))
    assert last.meta["neutral"] == "fitted"


def test_a_neutral_captured_on_an_osc_trigger_is_saved_and_used_next_run(tmp_path):
    rng = np.random.default_rng(6)
    performer = rng.normal(size=(478, 3)) * 30 + 128
    config = GeometryRegressor.config(pose=False, calibration="alice", dir=str(tmp_path), osc_port=0, frames=5,
                                      estimate=False)
    regressor = GeometryRegressor(config, "video", "geo")
    try:
        face = FaceInput(None, FaceLandmarks(performer, 1.0), None, (256, 256))
        assert regressor.run(face).meta["neutral"] == "fitted"
        SimpleUDPClient("127.0.0.1", regressor.trigger.port).send_message("/facegraph/neutral", [])
        deadline = time.monotonic() + 5
        while not regressor.trigger.event.is_set() and time.monotonic() < deadline:
            time.sleep(0.01)
        labels = [regressor.run(face).meta["neutral"] for _ in range(6)]
    finally:
        regressor.close()
    assert labels[:4] == ["fitted"] * 4 and labels[-1] == "captured"
    saved = json.loads((tmp_path / "alice.json").read_text())
    assert saved["names"][:3] == ["p000x", "p000y", "p000z"] and saved["frames"] == 5
    again = GeometryRegressor(GeometryRegressor.config(pose=False, calibration="alice", dir=str(tmp_path)),
                              "image", "geo")
    result = again.run(face)
    assert result.meta["neutral"] == "captured" and np.abs(result.values).max() < 1e-3


def test_capture_needs_a_name_and_the_neutral_image_must_exist(tmp_path):
    cv2.imwrite(str(tmp_path / "a.png"), portrait())
    nodes = face_graph(str(tmp_path), {"capture": True})
    with pytest.raises(GraphError, match="'calibration': a capture .* needs a calibration name"):
        build_graph({"version": 1, "nodes": nodes}, extra_types=TESTING_TYPES)
    nodes = face_graph(str(tmp_path), {"neutral_image": str(tmp_path / "none.png")})
    with pytest.raises(GraphError, match="'neutral_image': no such file"):
        build_graph({"version": 1, "nodes": nodes}, extra_types=TESTING_TYPES)


@pytest.mark.requires_model
def test_a_generic_neutral_reads_a_face_as_a_face():
    """The canonical face in landmark axes: a real face's landmarks fit it closely (identity aside)."""
    from facegraph.plugins.face.neutral import generic_neutral
    from facegraph.plugins.face.mediapipe.pipeline import FaceLandmarker

    image = portrait()
    faces = FaceLandmarker(tracking=False, blendshapes=False, pose=False).process(image)
    points = faces[0].landmarks * np.array([512, 512, 512])
    generic = CanonicalFrame(generic_neutral())
    offsets = generic.offsets(points)
    # identity and the portrait's smile show (mouth corners ~0.22 of the face size), but on average a
    # point is within a tenth of the face size, and the iris sits in the eye
    assert np.abs(offsets).max() < 0.3 and np.abs(offsets).mean() < 0.1
    assert np.argmax(np.abs(offsets).max(1)) in (61, 291, 306, 76, 308, 62, 292)   # the mouth corners
    assert math.dist(generic.neutral[468, :2], generic.neutral[[33, 133], :2].mean(0)) < 0.05


def test_a_mapper_of_another_stage1_is_refused_after_the_geometric_one(tmp_path, renders):
    from facegraph.values.arkit import NAMES, SET_NAME as SCORES
    from facegraph.plugins.training.export import save_mlp
    from facegraph.plugins.training.mlp_fit import MLP, MLPConfig

    path = tmp_path / "scores_mapper.onnx"
    save_mlp(MLP.initialise(52, 2, MLPConfig(hidden=4)), path, NAMES, ("a", "b"),
             {"regressor": SCORES, "stage1": "regressor.blendshapes"})
    nodes = face_graph(str(renders))[:3] + [
        {"id": "rig", "type": "mapper.mlp", "inputs": {"expression": "geo.expression"}, "config": {"model": str(path)}}]
    with pytest.raises(GraphError, match=f"expected Expression\\[{SCORES}\\], found Expression\\[{SET_NAME}\\]"):
        build_graph({"version": 1, "nodes": nodes}, extra_types=TESTING_TYPES)


@pytest.mark.requires_model
def test_the_python_api_runs_the_same_regressor_object_as_the_node(renders):
    """FaceLandmarker(regressor=...) gives what regressor.geometry gives in a graph on the same still."""
    from facegraph.plugins.face.mediapipe.pipeline import FaceLandmarker

    config = {"neutral_image": str(renders / "0.png"), "pose": False}
    regressor = GeometryRegressor(GeometryRegressor.config(**config), "image")
    faces = FaceLandmarker(tracking=False, smoothing=False, regressor=regressor).process(cv2.imread(str(renders / "1.png")))
    values = run_graph(face_graph(str(renders / "1.png"), config), "geo.expression").values
    np.testing.assert_allclose(faces[0].expression.values, values[0].faces[0].values, atol=1e-4)
    assert faces[0].expression.meta["neutral"] == "image"
