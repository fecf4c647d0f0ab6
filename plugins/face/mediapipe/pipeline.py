"""The whole MediaPipe-equivalent face pipeline as one library object (benchmarks, scripts).

    tracker = FaceLandmarker(threads=1, tracking=True)     # model from the store
    faces = tracker.process(frame_bgr)                     # [FaceResult], one per face
    # any stage 1 on top, the very object its graph node runs (plugins/face/regressor.py):
    geometry = GeometryRegressor(GeometryRegressor.config(neutral_image="me.png"), "video")
    faces = FaceLandmarker(regressor=geometry).process(frame_bgr)    # faces[0].expression

The graph nodes use the same pieces (BlazeFace, FaceTracker, Blendshapes, PoseSolver);
this class just calls them in sequence without threads, which is what a per-frame latency
measurement against MediaPipe's own FaceLandmarker needs.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from facegraph.values.face import FaceExpression, FaceLandmarks

from facegraph.plugins.face.mediapipe import bundle
from facegraph.plugins.face.mediapipe.blazeface import BlazeFace
from facegraph.plugins.face.mediapipe.blendshapes import Blendshapes
from facegraph.plugins.face.mediapipe.crops import check_frame
from facegraph.plugins.face.mediapipe.facemesh import FaceTracker, load_face_mesh
from facegraph.plugins.face.mediapipe.canonical_face import parse_canonical_face
from facegraph.plugins.face.mediapipe.geometry_pipeline import PoseSolver
from facegraph.plugins.face.regressor import FaceInput, Regressor


@dataclass(frozen=True)
class FaceResult:
    track_id: int
    landmarks: np.ndarray          # (478, 3) normalised, as MediaPipe's NormalizedLandmark x, y, z
    presence: float
    blendshapes: np.ndarray | None  # (52,)
    matrix: np.ndarray | None       # (4, 4) facial transformation matrix
    expression: FaceExpression | None = None   # the `regressor`'s reading, when one is given


class FaceLandmarker:
    """Detector + tracked face mesh + blendshapes + pose, called frame by frame."""

    def __init__(self, model: str = "", threads: int = 1, max_faces: int = 1, tracking: bool = True,
                 min_score: float = 0.5, min_presence: float = 0.5, blendshapes: bool = True, pose: bool = True,
                 smoothing: bool = True, backend: str = "auto", regressor: Regressor | None = None,
                 mirror: bool = False, mirror_beside: bool = False):
        self.detector = BlazeFace(bundle.load(model, bundle.DETECTOR, threads, backend), min_score, max_faces=max_faces)
        # mirror_beside: the flipped reading on a thread of its own, with a second model instance (FaceMesh)
        self.tracker = FaceTracker(load_face_mesh(model, threads, backend, mirror, mirror_beside), max_faces,
                                   min_presence, tracking, smoothing=smoothing)
        self.blendshapes = Blendshapes(bundle.load(model, bundle.BLENDSHAPES, threads, backend)) if blendshapes else None
        self.pose = PoseSolver(parse_canonical_face(bundle.member(model, bundle.GEOMETRY))) if pose else None
        if regressor is not None and "faces" in type(regressor).needs:
            raise ValueError(f"{type(regressor).__name__} reads detection boxes, not landmarks: run it on "
                             "detector results (see plugins/training/stage1.py)")
        self.regressor = regressor

    def close(self) -> None:
        """End the flipped reading's thread (mirror_beside); the object reads in turn afterwards."""
        self.tracker.mesh.close()

    def __enter__(self) -> "FaceLandmarker":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def process(self, frame: np.ndarray, t: float | None = None) -> list[FaceResult]:
        """The faces of one frame; `t` (seconds) enables the tracking mode's landmark smoothing."""
        frame = check_frame(frame)
        h, w = frame.shape[:2]
        faces = self.tracker.step(frame, lambda: self.detector.detect(frame), t)
        out = []
        for face in faces:
            scores = matrix = None
            if self.blendshapes is not None:
                scores = self.blendshapes.scores(face.points[:, :2] * (w, h))
            if self.pose is not None:
                matrix = self.pose.matrix(face.points, w, h)
            expression = None
            if self.regressor is not None:   # it reads pixel landmarks, as its node gets them
                landmarks = FaceLandmarks(face.points * (w, h, w), face.presence, face.track_id,
                                          self.tracker.mesh.mirror)
                expression = self.regressor.run(FaceInput(frame, landmarks, None, (w, h)))
            out.append(FaceResult(face.track_id, face.points, face.presence, scores, matrix, expression))
        return out
