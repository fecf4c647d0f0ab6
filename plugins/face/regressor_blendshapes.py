"""regressor.blendshapes: the 52-score stage 1 (MediaPipe's blendshapes) and head pose from landmarks."""

from __future__ import annotations

import numpy as np

from facegraph.engine import Field, Schema
from facegraph.values.face import FaceExpression, Pose

from facegraph.plugins.face.mediapipe import bundle
from facegraph.plugins.face.mediapipe.blendshapes import Blendshapes
from facegraph.values.arkit import NAMES, SET_NAME
from facegraph.plugins.face.fields import inference_fields
from facegraph.plugins.face.mediapipe.canonical_face import parse_canonical_face
from facegraph.plugins.face.mediapipe.geometry_pipeline import PoseSolver, euler_degrees
from facegraph.plugins.face.regressor import VIDEO, FaceInput, Regressor


def pose_from_matrix(matrix: np.ndarray) -> tuple[Pose, float]:
    """Pose (unit rotation, translation in cm, yaw/pitch/roll) and the scale of a 4x4 [sR | t]."""
    scale = float(np.linalg.norm(matrix[:3, 0]))
    rotation = matrix[:3, :3] / scale
    yaw, pitch, roll = euler_degrees(rotation)
    return Pose(rotation, matrix[:3, 3], yaw, pitch, roll), scale


class BlendshapesRegressor(Regressor):
    """52 ARKit-style blendshape scores (MediaPipe's model) and head pose per face, from landmarks.

    The model reads 146 of the 478 landmarks, not pixels. Pose: the canonical face fitted
    to the landmarks (weighted Procrustes, MediaPipe's geometry pipeline); yaw/pitch/roll
    in degrees decompose R = Rz(roll) Ry(yaw) Rx(pitch); translation in cm.
    """

    name = "blendshapes"
    needs = ("landmarks",)
    coefficient_set = SET_NAME
    config_schema = Schema(
        pose=Field(bool, True, "also fit the head pose"),
        **inference_fields(),
    )

    @classmethod
    def names_for(cls, config) -> tuple[str, ...]:
        return tuple(NAMES)

    def __init__(self, config, mode=VIDEO, node_id=""):
        super().__init__(config, mode, node_id)
        self.model = Blendshapes(bundle.load(config.model, bundle.BLENDSHAPES, config.threads, config.backend))
        self.pose = HeadPose(config.model) if config.pose else None

    def run(self, face: FaceInput) -> FaceExpression:
        points = face.landmarks.points
        if points.shape[0] != 478:
            raise ValueError(f"expected 478 landmarks, found {points.shape[0]}")
        scores = self.model.scores(points)
        pose, meta = self.pose(points, face.image_size) if self.pose is not None else (None, {})
        meta = {**meta, "mirrored": face.landmarks.mirrored}   # mapper.mlp checks it against its training reading
        return FaceExpression(NAMES, scores, pose, face.track_id, meta)


class HeadPose:
    """Head pose of pixel landmarks: the canonical face fitted by MediaPipe's geometry pipeline."""

    def __init__(self, model: str = ""):
        self.solver = PoseSolver(parse_canonical_face(bundle.member(model, bundle.GEOMETRY)))

    def __call__(self, points: np.ndarray, image_size: tuple[int, int]) -> tuple[Pose, dict]:
        """(Pose, {"scale": s}) for (478, 3) pixel landmarks of a (width, height) image."""
        w, h = image_size
        normalised = np.asarray(points, np.float64) / (w, h, w)
        pose, scale = pose_from_matrix(self.solver.matrix(normalised, w, h))
        return pose, {"scale": scale}
