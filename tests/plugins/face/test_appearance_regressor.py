"""regressor.appearance: the aligned crop, its HOG against the neutral's, and the neutral's precedence."""

from __future__ import annotations

import json
import logging

import cv2
import numpy as np
import pytest

from facegraph.engine import build_graph
from facegraph.engine.errors import GraphError
from facegraph.engine.testing import TESTING_TYPES, run_graph
from facegraph.plugins.face.appearance import DIMENSIONS, LBP_DIMENSIONS, AlignedCrop, describe, describe_lbp
from facegraph.plugins.face.regressor_appearance import LBP_SET, SET_NAME, AppearanceRegressor
from facegraph.plugins.face.regressor_geometry import OFFSET_NAMES, GeometryRegressor
from facegraph.plugins.rigs.render import Renderer
from facegraph.plugins.training.stage1 import Stage1

pytestmark = pytest.mark.requires_model
OFFSETS = len(OFFSET_NAMES)


@pytest.fixture(scope="module")
def renderer(rig):
    return Renderer.for_rig(rig, 256)


@pytest.fixture(scope="module")
def stage1():
    return Stage1.create("appearance")


def image(rig, renderer, **weights):
    return renderer.render(rig.weights_vector(weights))


def test_the_crop_removes_roll_scale_and_position(rig, renderer, stage1):
    """The same face turned in the image plane, smaller and moved gives (nearly) the same crop."""
    frame = image(rig, renderer, AU12_L=0.8, AU12_R=0.8)
    points = stage1.face_input(frame).landmarks.points
    turn = cv2.getRotationMatrix2D((128, 128), 12, 0.8)
    turn[:, 2] += (10, -6)
    moved = cv2.warpAffine(frame, turn, (256, 256), borderMode=cv2.BORDER_REPLICATE)
    moved_points = points.copy()
    moved_points[:, :2] = points[:, :2] @ turn[:, :2].T + turn[:, 2]
    crop = AlignedCrop()
    a, b = crop.cut(frame, points).astype(float), crop.cut(moved, moved_points).astype(float)
    other = crop.cut(image(rig, renderer, AU26=1.0), stage1.face_input(image(rig, renderer, AU26=1.0))
                     .landmarks.points).astype(float)
    assert np.abs(a - b).mean() < 0.25 * np.abs(a - other).mean()
    assert describe(crop.cut(frame, points)).shape == (DIMENSIONS,)
    assert describe_lbp(crop.cut(frame, points)).shape == (LBP_DIMENSIONS,)


def test_offsets_then_appearance_against_the_neutral(rig, renderer, stage1):
    stage1.use_neutral(image(rig, renderer))
    rest = stage1.from_image(image(rig, renderer))
    jaw = stage1.from_image(image(rig, renderer, AU26=1.0))
    assert rest.shape == jaw.shape == (OFFSETS + DIMENSIONS,)
    assert np.abs(rest).max() < 1e-6                       # the neutral itself: nothing moved, nothing changed
    assert np.abs(jaw[OFFSETS:]).mean() > 0.05             # the open mouth shows in the texture


def test_no_neutral_gives_no_appearance_change_in_image_mode(rig, renderer):
    regressor = AppearanceRegressor(AppearanceRegressor.config(pose=False), "image", "app")
    face = Stage1.create("appearance").face_input(image(rig, renderer, AU26=1.0))
    result = regressor.run(face)
    assert result.meta["neutral"] == "fitted"
    assert np.abs(result.values[:OFFSETS]).max() > 1 and np.abs(result.values[OFFSETS:]).max() == 0


def test_a_face_without_its_frame_is_a_value_error(rig, renderer):
    regressor = AppearanceRegressor(AppearanceRegressor.config(pose=False), "image", "app")
    face = Stage1.create("appearance").face_input(image(rig, renderer))
    with pytest.raises(ValueError, match="reads the frame"):
        regressor.run(type(face)(None, face.landmarks, None, face.image_size))


def test_a_captured_neutral_keeps_its_appearance(rig, renderer, tmp_path):
    face = Stage1.create("appearance").face_input(image(rig, renderer, AU12_L=0.6))
    capture = AppearanceRegressor(AppearanceRegressor.config(pose=False, calibration="bo", dir=str(tmp_path),
                                                             capture=True, frames=3), "video", "app")
    labels = [capture.run(face).meta["neutral"] for _ in range(4)]
    assert labels[-1] == "captured"
    saved = json.loads((tmp_path / "bo.json").read_text())
    assert len(saved["names"]) == OFFSETS + DIMENSIONS and saved["names"][OFFSETS] == "h0000"
    again = AppearanceRegressor(AppearanceRegressor.config(pose=False, calibration="bo", dir=str(tmp_path)),
                                "image", "app")
    result = again.run(face)
    assert result.meta["neutral"] == "captured" and np.abs(result.values).max() < 1e-3
    # regressor.geometry reads the offsets of the same file and refuses nothing
    geometry = GeometryRegressor(GeometryRegressor.config(pose=False, calibration="bo", dir=str(tmp_path)),
                                 "image", "geo")
    assert geometry.fixed[0] == "captured"


def test_a_landmarks_only_capture_loads_with_a_warning(rig, renderer, tmp_path, caplog):
    face = Stage1.create("appearance").face_input(image(rig, renderer))
    geometry = GeometryRegressor(GeometryRegressor.config(pose=False, calibration="cy", dir=str(tmp_path),
                                                          capture=True, frames=2), "video", "geo")
    for _ in range(3):
        geometry.run(face)
    with caplog.at_level(logging.WARNING, "facegraph"):
        regressor = AppearanceRegressor(AppearanceRegressor.config(pose=False, calibration="cy",
                                                                   dir=str(tmp_path)), "video", "app")
    assert "holds the neutral's landmarks only" in caplog.text
    assert regressor.fixed[0] == "captured" and regressor.fixed_look is None


def test_the_node_reads_frame_and_landmarks_and_names_its_set(rig, renderer, tmp_path):
    cv2.imwrite(str(tmp_path / "jaw.png"), image(rig, renderer, AU26=1.0))
    cv2.imwrite(str(tmp_path / "neutral.png"), image(rig, renderer))
    nodes = [{"id": "src", "type": "source.image", "config": {"path": str(tmp_path / "jaw.png")}},
             {"id": "mesh", "type": "landmarks.facemesh", "inputs": {"frame": "src.frame"}},
             {"id": "expr", "type": "regressor.appearance", "config": {"neutral_image": str(tmp_path / "neutral.png")},
              "inputs": {"frame": "src.frame", "landmarks": "mesh.landmarks"}},
             {"id": "lbp", "type": "regressor.appearance", "config": {"descriptor": "lbp"},
              "inputs": {"frame": "src.frame", "landmarks": "mesh.landmarks"}}]
    hog = run_graph(nodes, "expr.expression")
    lbp = run_graph(nodes, "lbp.expression")
    assert hog.exit_code == 0 and lbp.exit_code == 0
    face = hog.values[0].faces[0]
    assert hog.values[0].regressor == SET_NAME and lbp.values[0].regressor == LBP_SET
    assert face.meta["neutral"] == "image" and len(face.values) == OFFSETS + DIMENSIONS
    assert np.abs(face.values[OFFSETS:]).mean() > 0.05
    del nodes[2]["inputs"]["frame"]
    with pytest.raises(GraphError, match="'expr'.*frame"):
        build_graph({"version": 1, "nodes": nodes[:3]}, extra_types=TESTING_TYPES)
