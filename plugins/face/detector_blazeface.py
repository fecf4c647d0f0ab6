"""detector.blazeface: faces in a frame, with stable track ids across frames."""

from __future__ import annotations

import numpy as np

from facegraph.engine import Field, Input, Node, Output, Schema
from facegraph.values.face import Face, Faces
from facegraph.engine.ports import FRAME
from facegraph.values.ports import FACES

from facegraph.plugins.face.mediapipe import bundle
from facegraph.plugins.face.mediapipe.blazeface import BlazeFace
from facegraph.plugins.face.fields import inference_fields
from facegraph.plugins.face.mediapipe.crops import check_frame
from facegraph.plugins.face.track_ids import TrackIds


class BlazeFaceNode(Node):
    """Finds faces (MediaPipe BlazeFace short range): box, 6 keypoints, score, track id.

    Boxes and keypoints are frame pixels. Short range: made for selfie and webcam distances;
    faces narrower than about 1/8 of the frame's long side are found unreliably, as by
    MediaPipe (the bundle has no full-range detector). `track_id`: a face
    overlapping (IoU >= track_iou) a face of the previous frame keeps its id; ids are never
    reused.
    """

    type_name = "detector.blazeface"
    inputs = {"frame": Input(FRAME, "image: BGR, gray or BGRA uint8")}
    outputs = {"faces": Output(FACES, "detections, best score first; empty when none")}
    config_schema = Schema(
        min_score=Field(float, 0.5, "minimum detection confidence", min=0, max=1),
        max_faces=Field(int, 1, "at most this many faces per frame", min=1, max=32),
        nms_threshold=Field(float, 0.5, "IoU above which detections merge (weighted NMS)", min=0, max=1),
        track_iou=Field(float, 0.3, "IoU with last frame's box needed to keep a track id", min=0, max=1),
        **inference_fields(),
    )

    def open(self, ctx):
        super().open(ctx)
        c = self.config
        self.detector = BlazeFace(bundle.load(c.model, bundle.DETECTOR, c.threads, c.backend), c.min_score,
                                  c.nms_threshold, c.max_faces)
        self.ids = TrackIds(c.track_iou)

    def process(self, packets):
        frame = check_frame(packets["frame"].value)
        h, w = frame.shape[:2]
        detections = self.detector.detect(frame)
        ids = self.ids.assign(np.array([d.box for d in detections]).reshape(-1, 4))
        scale = np.array([w, h, w, h])
        return Faces(tuple(Face(d.box * scale, d.keypoints * scale[:2], d.score, track_id)
                           for d, track_id in zip(detections, ids)), (w, h))
